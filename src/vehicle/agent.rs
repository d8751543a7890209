//! [`Agent`]: the common part of every vehicle (arming, modes, setpoints,
//! events) around a kind-specific body.

use crate::env::geodesy::LocalFrame;
use crate::math::{Real, UnitQuaternion, Vector3};
use crate::params::VehicleParams;
use crate::vehicle::boat::BoatBody;
use crate::vehicle::command::AttitudeTarget;
use crate::vehicle::fixed_wing::FixedWingBody;
use crate::vehicle::mission::{
    ItemError, MissionConfig, MissionEvent, MissionExecutor, MissionItem, MissionRequest,
    MissionType,
};
use crate::vehicle::multirotor::MultirotorBody;
use crate::vehicle::rover::RoverBody;
use crate::vehicle::{Command, FlightMode, Outcome, Setpoint, Severity, VehicleKind};

/// Whether the vehicle is on the ground or flying (MAV_LANDED_STATE).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LandedState {
    /// Resting on the ground.
    OnGround,
    /// Flying.
    InAir,
    /// Climbing out in a takeoff.
    Takeoff,
    /// Descending to land.
    Landing,
}

/// Something that happened in a step, for the link to announce.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The mode changed.
    ModeChanged(FlightMode),
    /// Armed or disarmed.
    ArmedChanged(bool),
    /// A message for the operator (STATUSTEXT).
    Text {
        /// How urgent it is.
        severity: Severity,
        /// The text (at most 50 characters travel in one STATUSTEXT).
        text: String,
    },
    /// Mission progress (MISSION_CURRENT, MISSION_ITEM_REACHED).
    Mission(MissionEvent),
    /// The GCS data link was declared lost: no GCS HEARTBEAT for the
    /// data-link loss timeout (only while the failsafe is enabled).
    DatalinkLost,
    /// The data-link loss failsafe switched to this mode.
    DatalinkFailsafe(FlightMode),
    /// A GCS HEARTBEAT arrived after the link had been declared lost.
    DatalinkRegained,
}

/// What the data-link (GCS heartbeat) loss failsafe does when it trips
/// (PX4 `NAV_DLL_ACT`, ArduPilot `FS_GCS_ENABLE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailsafeAction {
    /// No failsafe (the default of PX4 and ArduPilot).
    #[default]
    #[serde(alias = "none")]
    Disabled,
    /// Hold position (PX4 Hold; aircraft hover or loiter, ground vehicles stop).
    Hold,
    /// Return to launch (and land there).
    #[serde(rename = "return", alias = "rtl", alias = "return_to_launch")]
    ReturnToLaunch,
    /// Land where it is (aircraft only).
    Land,
}

impl FailsafeAction {
    /// The mode the action switches to (None when disabled).
    pub fn mode(self) -> Option<FlightMode> {
        match self {
            Self::Disabled => None,
            Self::Hold => Some(FlightMode::Hold),
            Self::ReturnToLaunch => Some(FlightMode::ReturnToLaunch),
            Self::Land => Some(FlightMode::Land),
        }
    }

    /// True when a vehicle of `kind` can carry the action out (only
    /// aircraft land).
    pub fn possible_for(self, kind: VehicleKind) -> bool {
        self != Self::Land || kind.is_aircraft()
    }
}

/// Per-agent settings that are not airframe params.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    /// Spawn position, NED from home, m (z is the start altitude, negative up).
    pub spawn_ned_m: Vector3,
    /// Initial heading, rad.
    pub spawn_yaw_rad: Real,
    /// Guided mode needs a setpoint stream (PX4 OFFBOARD rule) when true.
    pub guided_needs_stream: bool,
    /// Setpoint-stream loss timeout, s (PX4 COM_OF_LOSS_T), counted in
    /// simulated time scaled by the input time scale (see
    /// [`Agent::set_input_time_scale`]).
    pub setpoint_timeout_s: Real,
    /// Data-link loss timeout, s (PX4 COM_DL_LOSS_T, ArduPilot
    /// FS_GCS_TIMEOUT): this long without a GCS HEARTBEAT, counted like
    /// `setpoint_timeout_s`, trips the data-link loss failsafe.
    pub datalink_loss_timeout_s: Real,
    /// What the data-link loss failsafe does (PX4 NAV_DLL_ACT, ArduPilot
    /// FS_GCS_ENABLE; disabled by default).
    pub datalink_loss_action: FailsafeAction,
    /// Default takeoff altitude above home, m (PX4 MIS_TAKEOFF_ALT).
    pub takeoff_alt_m: Real,
    /// Return altitude above home, m (PX4 RTL_RETURN_ALT).
    pub rtl_alt_m: Real,
    /// Disarm after this long armed on the ground without taking off, s
    /// (PX4 COM_DISARM_PRFLT; ≤ 0 disables).
    pub disarm_preflight_s: Real,
    /// Disarm this long after touchdown in LAND, s (PX4 COM_DISARM_LAND).
    pub disarm_land_s: Real,
    /// Mission conventions (home item, end of mission) of the flavor.
    pub mission: MissionConfig,
    /// The mobile base station (agent index of a rover or boat) a
    /// multirotor returns to and lands on in RTL (None: home).
    pub base_index: Option<usize>,
}

/// The data-link loss timeout unless configured otherwise, s (PX4's
/// COM_DL_LOSS_T default; ArduPilot's FS_GCS_TIMEOUT default is 5 s).
pub const DEFAULT_DATALINK_LOSS_TIMEOUT_S: Real = 10.0;

impl Default for AgentConfig {
    fn default() -> Self {
        Self {
            spawn_ned_m: Vector3::zeros(),
            spawn_yaw_rad: 0.0,
            guided_needs_stream: true,
            setpoint_timeout_s: 1.0,
            datalink_loss_timeout_s: DEFAULT_DATALINK_LOSS_TIMEOUT_S,
            datalink_loss_action: FailsafeAction::Disabled,
            takeoff_alt_m: 2.5,
            rtl_alt_m: 30.0,
            disarm_preflight_s: 10.0,
            disarm_land_s: 2.0,
            mission: MissionConfig::default(),
            base_index: None,
        }
    }
}

/// The kind-specific part of an agent.
#[derive(Debug, Clone)]
pub(crate) enum Body {
    Multirotor(Box<MultirotorBody>),
    Rover(Box<RoverBody>),
    Boat(Box<BoatBody>),
    FixedWing(Box<FixedWingBody>),
}

/// What a multirotor knows of its mobile base in a step: copied in by the
/// world before every tick (so serial and parallel stepping agree).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseView {
    /// The centre of the deck's top, NED m.
    pub deck_ned_m: Vector3,
    /// The base's velocity over ground, NED m/s.
    pub vel_ned_mps: Vector3,
    /// The base's heading, rad.
    pub yaw_rad: Real,
    /// The deck radius, m.
    pub deck_radius_m: Real,
}

/// Navigation state shared by the mode logic of every kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Nav {
    /// Where hold/loiter keeps the vehicle, NED m.
    pub hold_pos_ned_m: Vector3,
    /// Heading held, rad.
    pub hold_yaw_rad: Real,
    /// Takeoff target, NED m.
    pub takeoff_target_ned_m: Vector3,
    /// The latest guided setpoint and when it arrived (sim s).
    pub setpoint: Setpoint,
    pub setpoint_time_s: Option<Real>,
    /// Home (launch) position, NED m.
    pub home_ned_m: Vector3,
    /// RTL phase: 0 climb, 1 return, 2 land.
    pub rtl_phase: u8,
    /// Time the vehicle last touched down or armed on the ground, s.
    pub ground_since_s: Real,
    /// The latest attitude target (guided/offboard attitude control).
    pub attitude_target: Option<AttitudeTarget>,
    /// Cruise speed set by DO_CHANGE_SPEED, m/s (None: airframe default).
    pub cruise_speed_mps: Option<Real>,
    /// True while a mission takeoff item climbs (bodies climb as in a
    /// takeoff towards `takeoff_target_ned_m`).
    pub mission_takeoff: bool,
    /// The mobile base (agent index) a multirotor returns to (None: home).
    pub base_index: Option<usize>,
}

/// The data-link watch: when the last GCS HEARTBEAT arrived and whether the
/// link is considered lost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct DatalinkWatch {
    /// Simulated time of the latest GCS HEARTBEAT, s (None: none yet, so
    /// the timer has not started).
    pub last_heartbeat_s: Option<Real>,
    /// True from the timeout until the next GCS HEARTBEAT.
    pub lost: bool,
    /// True once the failsafe acted (or found nothing to do in the air)
    /// in this loss.
    pub acted: bool,
}

/// Slack on timeout comparisons, s: far below one physics step, above the
/// rounding of summed steps.
const TIME_EPS_S: Real = 1e-9;

/// The kind-independent state of an agent, borrowed by the body in a step.
#[derive(Debug, Clone)]
pub(crate) struct Core {
    pub name: String,
    pub config: AgentConfig,
    pub armed: bool,
    pub mode: FlightMode,
    pub landed: bool,
    pub nav: Nav,
    pub time_s: Real,
    pub events: Vec<Event>,
    /// The base's state at the start of this tick (set by the world).
    pub base: Option<BaseView>,
    /// Simulated seconds per second of the timeouts that watch input
    /// arriving in wall time (the run's speed factor; 1 without a runner).
    pub input_time_scale: Real,
    /// The GCS data-link watch.
    pub datalink: DatalinkWatch,
    /// Stopped because its state stopped being finite or left the world
    /// (see [`Agent::crashed`]).
    pub crashed: bool,
    /// The position at the end of the last sane step.
    pub last_sane_pos_ned_m: Vector3,
}

impl Core {
    pub fn text(&mut self, severity: Severity, text: impl Into<String>) {
        self.events.push(Event::Text {
            severity,
            text: text.into(),
        });
    }

    pub fn set_mode(&mut self, mode: FlightMode) {
        if self.mode != mode {
            self.mode = mode;
            self.events.push(Event::ModeChanged(mode));
        }
    }

    pub fn set_armed(&mut self, armed: bool) {
        if self.armed != armed {
            self.armed = armed;
            self.events.push(Event::ArmedChanged(armed));
            self.nav.ground_since_s = self.time_s;
        }
    }

    /// Called by bodies when ground contact changes.
    pub fn set_landed(&mut self, landed: bool) {
        if landed != self.landed {
            self.landed = landed;
            self.nav.ground_since_s = self.time_s;
        }
    }

    pub fn setpoint_fresh(&self) -> bool {
        let limit = self.config.setpoint_timeout_s * self.input_time_scale;
        self.nav
            .setpoint_time_s
            .is_some_and(|t| self.time_s - t <= limit)
    }
}

/// A vehicle moving faster than this, m/s, has left physics: it is
/// stopped as crashed.
pub const SANE_SPEED_MPS: Real = 1.0e4;
/// A vehicle turning faster than this, rad/s, is stopped as crashed.
pub const SANE_RATE_RADPS: Real = 1.0e4;

/// One simulated vehicle.
#[derive(Debug, Clone)]
pub struct Agent {
    pub(crate) body: Body,
    pub(crate) core: Core,
    pub(crate) mission: MissionExecutor,
}

impl Agent {
    /// A vehicle built from airframe params and per-agent settings. A vehicle
    /// spawned above the ground starts armed, holding position.
    pub fn new(params: &VehicleParams, config: AgentConfig) -> Self {
        let body = match params {
            VehicleParams::Multirotor(p) => {
                Body::Multirotor(Box::new(MultirotorBody::new(p, &config)))
            }
            VehicleParams::Rover(p) => Body::Rover(Box::new(RoverBody::new(p))),
            VehicleParams::Boat(p) => Body::Boat(Box::new(BoatBody::new(p))),
            VehicleParams::FixedWing(p) => {
                Body::FixedWing(Box::new(FixedWingBody::new(p, &config)))
            }
        };
        let airborne =
            config.spawn_ned_m.z < -0.05 && !matches!(body, Body::Rover(_) | Body::Boat(_));
        let home = Vector3::new(config.spawn_ned_m.x, config.spawn_ned_m.y, 0.0);
        let mission = MissionExecutor::new(config.mission);
        let mut a = Self {
            mission,
            body,
            core: Core {
                name: params.name().to_string(),
                armed: airborne,
                mode: FlightMode::Hold,
                landed: !airborne,
                nav: Nav {
                    hold_pos_ned_m: config.spawn_ned_m,
                    hold_yaw_rad: config.spawn_yaw_rad,
                    takeoff_target_ned_m: config.spawn_ned_m,
                    setpoint: Setpoint::default(),
                    setpoint_time_s: None,
                    home_ned_m: home,
                    rtl_phase: 0,
                    ground_since_s: 0.0,
                    attitude_target: None,
                    cruise_speed_mps: None,
                    mission_takeoff: false,
                    base_index: config.base_index,
                },
                time_s: 0.0,
                events: Vec::new(),
                base: None,
                input_time_scale: 1.0,
                datalink: DatalinkWatch::default(),
                crashed: false,
                last_sane_pos_ned_m: Vector3::zeros(),
                config,
            },
        };
        a.body_reset_to_spawn();
        a
    }

    fn body_reset_to_spawn(&mut self) {
        let (pos, yaw, armed) = (
            self.core.config.spawn_ned_m,
            self.core.config.spawn_yaw_rad,
            self.core.armed,
        );
        match &mut self.body {
            Body::Multirotor(b) => b.place(pos, yaw, armed),
            Body::Rover(b) => b.place(pos, yaw),
            Body::Boat(b) => b.place(pos, yaw),
            Body::FixedWing(b) => b.place(pos, yaw, armed),
        }
    }

    /// The airframe name.
    pub fn name(&self) -> &str {
        &self.core.name
    }

    /// The vehicle kind.
    pub fn kind(&self) -> VehicleKind {
        match self.body {
            Body::Multirotor(_) => VehicleKind::Multirotor,
            Body::Rover(_) => VehicleKind::Rover,
            Body::Boat(_) => VehicleKind::Boat,
            Body::FixedWing(_) => VehicleKind::FixedWing,
        }
    }

    /// Number of rotors (0 for vehicles without).
    pub fn rotor_count(&self) -> usize {
        match &self.body {
            Body::Multirotor(b) => b.model.rotor_count(),
            Body::Rover(_) | Body::Boat(_) => 0,
            Body::FixedWing(_) => 0,
        }
    }

    /// The per-agent settings.
    pub fn config(&self) -> &AgentConfig {
        &self.core.config
    }

    /// Mutable per-agent settings (takeoff altitude, timeouts…).
    pub fn config_mut(&mut self) -> &mut AgentConfig {
        &mut self.core.config
    }

    /// True when armed.
    pub fn armed(&self) -> bool {
        self.core.armed
    }

    /// The current mode.
    pub fn mode(&self) -> FlightMode {
        self.core.mode
    }

    /// Simulated time of this agent, s.
    pub fn time_s(&self) -> Real {
        self.core.time_s
    }

    /// Landed state.
    pub fn landed_state(&self) -> LandedState {
        if self.core.landed {
            LandedState::OnGround
        } else if self.core.mode == FlightMode::Takeoff {
            LandedState::Takeoff
        } else if self.core.mode == FlightMode::Land
            || (self.core.mode == FlightMode::ReturnToLaunch && self.core.nav.rtl_phase == 2)
        {
            LandedState::Landing
        } else {
            LandedState::InAir
        }
    }

    /// Position, NED from home, m.
    pub fn pos_ned_m(&self) -> Vector3 {
        match &self.body {
            Body::Multirotor(b) => b.state.body.pos_ned_m,
            Body::Rover(b) => b.state.pos_ned_m,
            Body::Boat(b) => b.state.pos_ned_m,
            Body::FixedWing(b) => b.state.body.pos_ned_m,
        }
    }

    /// Velocity, NED, m/s.
    pub fn vel_ned_mps(&self) -> Vector3 {
        match &self.body {
            Body::Multirotor(b) => b.state.body.vel_ned_mps(),
            Body::Rover(b) => b.state.vel_ned_mps(),
            Body::Boat(b) => b.vel_ned_mps(),
            Body::FixedWing(b) => b.state.body.vel_ned_mps(),
        }
    }

    /// Attitude, body → NED.
    pub fn attitude(&self) -> UnitQuaternion {
        match &self.body {
            Body::Multirotor(b) => b.state.body.attitude(),
            Body::Rover(b) => b.attitude(),
            Body::Boat(b) => b.attitude(),
            Body::FixedWing(b) => b.state.body.attitude(),
        }
    }

    /// Body rates, FRD, rad/s.
    pub fn rates_frd_radps(&self) -> Vector3 {
        match &self.body {
            Body::Multirotor(b) => b.state.body.rates_frd_radps,
            Body::Rover(b) => b.rates_frd_radps(),
            Body::Boat(b) => b.rates_frd_radps(),
            Body::FixedWing(b) => b.state.body.rates_frd_radps,
        }
    }

    /// Collective throttle, 0..1.
    pub fn throttle(&self) -> Real {
        match &self.body {
            Body::Multirotor(b) => b.throttle(),
            Body::Rover(b) => b.throttle(),
            Body::Boat(b) => b.throttle(),
            Body::FixedWing(b) => b.throttle(),
        }
    }

    /// True airspeed, m/s (a multirotor reports |velocity|: still air).
    pub fn airspeed_mps(&self) -> Real {
        match &self.body {
            Body::Multirotor(b) => b.state.body.vel_ned_mps().norm(),
            Body::FixedWing(b) => b.airspeed_mps(),
            Body::Rover(b) => b.state.vel_ned_mps().norm(),
            Body::Boat(b) => b.vel_ned_mps().norm(),
        }
    }

    /// Home position, NED m.
    pub fn home_ned_m(&self) -> Vector3 {
        self.core.nav.home_ned_m
    }

    /// Sets the wind the agent feels, NED, m/s.
    pub fn set_wind_ned(&mut self, wind_ned_mps: Vector3) {
        match &mut self.body {
            Body::Multirotor(b) => b.env.wind_ned_mps = wind_ned_mps,
            Body::FixedWing(b) => b.env.wind_ned_mps = wind_ned_mps,
            // Ground and surface models take no wind yet.
            Body::Rover(_) | Body::Boat(_) => {}
        }
    }

    /// Shaft power the propulsion draws, W.
    pub fn power_w(&self) -> Real {
        match &self.body {
            Body::Multirotor(b) => b.state.rotor_speed_radps[..b.model.rotor_count()]
                .iter()
                .map(|w| b.model.torque_coeff * w * w * w)
                .sum(),
            // Shaft power: propeller torque times its speed.
            Body::FixedWing(b) => {
                let (omega, _, torque) = b.model.propeller(b.airspeed_mps(), b.throttle());
                (omega * torque).abs()
            }
            // No propulsion power model for ground and surface vehicles yet.
            Body::Rover(_) | Body::Boat(_) => 0.0,
        }
    }

    /// The position the agent is holding or was sent to, when it has one
    /// (Hold and its kin, or a guided position setpoint on all axes).
    pub fn position_target(&self) -> Option<Vector3> {
        match self.core.mode {
            FlightMode::Hold | FlightMode::PosHold | FlightMode::AltHold => {
                Some(self.core.nav.hold_pos_ned_m)
            }
            FlightMode::Guided => {
                let p = self.core.nav.setpoint.pos_ned_m;
                Some(Vector3::new(p[0]?, p[1]?, p[2]?))
            }
            _ => None,
        }
    }

    /// Moves home (the return point; the ground stays where it is).
    pub fn set_home_ned(&mut self, home_ned_m: Vector3) -> bool {
        let ok = crate::env::bounds::check_ned(&home_ned_m).is_ok();
        if ok {
            self.core.nav.home_ned_m =
                Vector3::new(home_ned_m.x, home_ned_m.y, self.core.nav.home_ned_m.z);
        }
        ok
    }

    /// The multirotor body, when this is one.
    pub fn multirotor(&self) -> Option<&MultirotorBody> {
        match &self.body {
            Body::Multirotor(b) => Some(b),
            _ => None,
        }
    }

    /// The fixed-wing body, when this is one.
    pub fn fixed_wing(&self) -> Option<&FixedWingBody> {
        match &self.body {
            Body::FixedWing(b) => Some(b),
            _ => None,
        }
    }

    /// The fixed-wing body, mutable, when this is one.
    pub fn fixed_wing_mut(&mut self) -> Option<&mut FixedWingBody> {
        match &mut self.body {
            Body::FixedWing(b) => Some(b),
            _ => None,
        }
    }

    /// The rover body, when this is one.
    pub fn rover(&self) -> Option<&RoverBody> {
        match &self.body {
            Body::Rover(b) => Some(b),
            _ => None,
        }
    }

    /// The rover body, mutable, when this is one.
    pub fn rover_mut(&mut self) -> Option<&mut RoverBody> {
        match &mut self.body {
            Body::Rover(b) => Some(b),
            _ => None,
        }
    }

    /// The boat body, when this is one.
    pub fn boat(&self) -> Option<&BoatBody> {
        match &self.body {
            Body::Boat(b) => Some(b),
            _ => None,
        }
    }

    /// The boat body, mutable, when this is one.
    pub fn boat_mut(&mut self) -> Option<&mut BoatBody> {
        match &mut self.body {
            Body::Boat(b) => Some(b),
            _ => None,
        }
    }

    /// What a multirotor based on this vehicle sees of it (None unless this
    /// is a rover or a boat).
    pub fn base_view(&self) -> Option<BaseView> {
        let (deck_h, radius) = match &self.body {
            Body::Rover(b) => (b.model.deck_height_m, b.model.deck_radius_m),
            Body::Boat(b) => (b.model.deck_height_m, b.model.deck_radius_m),
            _ => return None,
        };
        Some(BaseView {
            deck_ned_m: self.pos_ned_m() - Vector3::new(0.0, 0.0, deck_h),
            vel_ned_mps: self.vel_ned_mps(),
            yaw_rad: self.attitude().euler_angles().2,
            deck_radius_m: radius,
        })
    }

    /// The base this agent returns to (agent index), if any.
    pub fn base_index(&self) -> Option<usize> {
        self.core.nav.base_index
    }

    /// Sets what the agent sees of its base this tick (the world calls this
    /// before every step).
    pub fn set_base_view(&mut self, view: Option<BaseView>) {
        self.core.base = view;
    }

    /// The multirotor body, mutable, when this is one.
    pub fn multirotor_mut(&mut self) -> Option<&mut MultirotorBody> {
        match &mut self.body {
            Body::Multirotor(b) => Some(b),
            _ => None,
        }
    }

    /// The airframe parameters of this agent: (name, is integer, value).
    /// Multirotors use the curated names of `docs/parameters.md`; the other
    /// kinds generated ones (`mavswarm params AIRFRAME` prints the table).
    pub fn airframe_params(&self) -> Vec<(String, bool, Real)> {
        use crate::params::table::{LeafKind, leaves};
        let generic = |l: Vec<crate::params::table::Leaf>| {
            l.into_iter()
                .map(|l| (l.name, l.kind != LeafKind::Real, l.value))
                .collect()
        };
        match &self.body {
            Body::Multirotor(b) => crate::params::table::MULTIROTOR
                .iter()
                .map(|s| (s.name.to_string(), s.int, (s.get)(&b.params)))
                .collect(),
            Body::FixedWing(b) => generic(leaves(&b.params)),
            Body::Rover(b) => generic(leaves(&b.params)),
            Body::Boat(b) => generic(leaves(&b.params)),
        }
    }

    /// Sets an airframe parameter by name with immediate effect. Returns
    /// false (and changes nothing) for an unknown name or a value the
    /// params validation rejects.
    pub fn set_airframe_param(&mut self, name: &str, value: Real) -> bool {
        use crate::params::table::{leaves, with_leaf};
        if !value.is_finite() {
            return false;
        }
        fn find<T: serde::Serialize + serde::de::DeserializeOwned>(
            p: &T,
            name: &str,
            v: Real,
        ) -> Option<T> {
            let leaf = leaves(p).into_iter().find(|l| l.name == name)?;
            with_leaf(p, &leaf.key, leaf.kind, v)
        }
        match &mut self.body {
            Body::Multirotor(b) => {
                let Some(spec) = crate::params::table::MULTIROTOR
                    .iter()
                    .find(|s| s.name == name)
                else {
                    return false;
                };
                let mut p = (*b.params).clone();
                (spec.set)(&mut p, value);
                b.set_params(p).is_ok()
            }
            Body::FixedWing(b) => find(&b.params, name, value)
                .is_some_and(|p| b.set_params(p, &self.core.config).is_ok()),
            Body::Rover(b) => find(&b.params, name, value).is_some_and(|p| b.set_params(p).is_ok()),
            Body::Boat(b) => find(&b.params, name, value).is_some_and(|p| b.set_params(p).is_ok()),
        }
    }

    /// Takes the events since the last call.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, Event> {
        self.core.events.drain(..)
    }

    /// Sets how many simulated seconds count as one second for the
    /// timeouts that watch input arriving in wall time: the offboard
    /// setpoint stream (`setpoint_timeout_s`) and the GCS heartbeat
    /// (`datalink_loss_timeout_s`). A runner at speed X sets X, as PX4
    /// does in lockstep, so an accelerated run does not trip them by
    /// itself. Values that are not finite and positive are ignored.
    pub fn set_input_time_scale(&mut self, scale: Real) {
        if scale.is_finite() && scale > 0.0 {
            self.core.input_time_scale = scale;
        }
    }

    /// The input time scale (1 unless a runner set its speed).
    pub fn input_time_scale(&self) -> Real {
        self.core.input_time_scale
    }

    /// Notes a GCS HEARTBEAT (MAV_TYPE_GCS, from any peer on any link) at
    /// the agent's current time: the data-link timer starts with the first
    /// one and restarts with every one; a link declared lost is regained.
    pub fn note_gcs_heartbeat(&mut self) {
        let w = &mut self.core.datalink;
        w.last_heartbeat_s = Some(self.core.time_s);
        if w.lost {
            w.lost = false;
            w.acted = false;
            self.core.events.push(Event::DatalinkRegained);
        }
    }

    /// True while the GCS data link is considered lost (the failsafe is
    /// enabled, a GCS HEARTBEAT was seen once, and none came for the
    /// timeout since).
    pub fn datalink_lost(&self) -> bool {
        self.core.datalink.lost
    }

    /// Moves the vehicle to `pos_ned_m` with heading `yaw_rad`, at rest,
    /// and holds there (keeping its mode and arming; a vehicle placed on the
    /// ground counts as landed). Used by the control interface.
    pub fn teleport(&mut self, pos_ned_m: Vector3, yaw_rad: Real) -> bool {
        if crate::env::bounds::check_ned(&pos_ned_m).is_err() || !yaw_rad.is_finite() {
            return false;
        }
        self.core.crashed = false;
        self.core.last_sane_pos_ned_m = pos_ned_m;
        let flying = self.core.armed && pos_ned_m.z < -0.05;
        match &mut self.body {
            Body::Multirotor(b) => b.place(pos_ned_m, yaw_rad, flying),
            Body::FixedWing(b) => b.place(pos_ned_m, yaw_rad, flying),
            Body::Rover(b) => b.place(pos_ned_m, yaw_rad),
            Body::Boat(b) => b.place(pos_ned_m, yaw_rad),
        }
        self.core.set_landed(pos_ned_m.z >= -0.05);
        self.core.nav.hold_pos_ned_m = pos_ned_m;
        self.core.nav.hold_yaw_rad = yaw_rad;
        self.core.nav.takeoff_target_ned_m = pos_ned_m;
        true
    }

    /// True after the vehicle was stopped as crashed: its state stopped
    /// being finite or left the world bound (defence in depth behind the
    /// parameter and command ranges), or a plane hit the ground too hard.
    /// A teleport clears it.
    pub fn crashed(&self) -> bool {
        self.core.crashed || self.fixed_wing().is_some_and(|b| b.crashed)
    }

    /// The position, or None when the state holds a non-finite number, is
    /// outside the world bound, or moves faster than [`SANE_SPEED_MPS`] or
    /// turns faster than [`SANE_RATE_RADPS`] (values no airframe reaches,
    /// and beyond which telemetry in f32 would overflow). One sum and a few
    /// comparisons: cheap enough for every step.
    fn sane_position(&self) -> Option<Vector3> {
        use crate::env::bounds::{ALT_MAX_M, HORIZONTAL_M};
        // The stored state, not the accessors: no rotation or normalising
        // (a rotation keeps the speed, so the body-frame velocity serves).
        let rigid = |s: &crate::model::RigidBodyState| {
            (
                s.pos_ned_m,
                s.vel_frd_mps,
                s.rates_frd_radps,
                s.quat.coords.sum(),
            )
        };
        let (p, v, w, extra) = match &self.body {
            Body::Multirotor(b) => rigid(&b.state.body),
            Body::FixedWing(b) => rigid(&b.state.body),
            Body::Rover(b) => {
                let s = &b.state;
                let v = Vector3::new(s.speed_mps, 0.0, 0.0);
                (
                    s.pos_ned_m,
                    v,
                    Vector3::zeros(),
                    s.yaw_rad + s.steer + s.pitch_rad + s.roll_rad,
                )
            }
            Body::Boat(b) => {
                let s = &b.state;
                let v = Vector3::new(s.nu_rel.x, s.nu_rel.y, 0.0);
                let w = Vector3::new(0.0, 0.0, s.nu_rel.z);
                (s.pos_ned_m, v, w, s.yaw_rad + s.n_radps[0] + s.n_radps[1])
            }
        };
        let sum = p.sum() + v.sum() + w.sum() + extra;
        let sane = sum.is_finite()
            && p.x.abs() <= HORIZONTAL_M
            && p.y.abs() <= HORIZONTAL_M
            && -p.z <= ALT_MAX_M
            && v.norm_squared() <= SANE_SPEED_MPS * SANE_SPEED_MPS
            && w.norm_squared() <= SANE_RATE_RADPS * SANE_RATE_RADPS;
        sane.then_some(p)
    }

    /// What is wrong with a state [`Agent::sane_position`] refused, in a few
    /// words (for the STATUSTEXT, at most 50 characters in all).
    fn insanity(&self) -> String {
        let (p, v, w) = (self.pos_ned_m(), self.vel_ned_mps(), self.rates_frd_radps());
        let q = self.attitude();
        if !(p
            .iter()
            .chain(v.iter())
            .chain(w.iter())
            .chain(q.coords.iter()))
        .all(|x| x.is_finite())
        {
            "is not finite".into()
        } else if v.norm() > SANE_SPEED_MPS {
            format!("moves at {:.1e} m/s", v.norm())
        } else if w.norm() > SANE_RATE_RADPS {
            format!("turns at {:.1e} rad/s", w.norm())
        } else {
            "left the world".into()
        }
    }

    /// Stops a vehicle whose state went bad: disarmed, at rest on the
    /// ground below its last sane position, marked crashed, with an
    /// emergency message the first time.
    fn stop_crashed(&mut self) {
        let why = if self.core.crashed {
            String::new()
        } else {
            self.insanity()
        };
        let last = self.core.last_sane_pos_ned_m;
        let pos = Vector3::new(last.x, last.y, 0.0);
        match &mut self.body {
            Body::Multirotor(b) => b.place(pos, 0.0, false),
            Body::FixedWing(b) => b.place(pos, 0.0, false),
            Body::Rover(b) => b.place(pos, 0.0),
            Body::Boat(b) => b.place(pos, 0.0),
        }
        self.core.set_landed(true);
        self.core.set_armed(false);
        self.core.nav.hold_pos_ned_m = pos;
        if !self.core.crashed {
            self.core.crashed = true;
            self.core
                .text(Severity::Emergency, format!("Crashed: the state {why}"));
        }
    }

    fn hold_here(&mut self) {
        self.core.nav.hold_pos_ned_m = self.pos_ned_m();
        self.core.nav.hold_yaw_rad = self.attitude().euler_angles().2;
    }

    /// Applies a command and says how it went.
    pub fn command(&mut self, cmd: Command) -> Outcome {
        if !cmd.within_bounds() {
            return Outcome::Denied;
        }
        match cmd {
            Command::Arm if self.core.crashed => Outcome::Denied,
            Command::Arm => {
                if !self.core.armed {
                    self.core.set_armed(true);
                    self.core.text(Severity::Info, "Armed");
                    if self.core.landed {
                        self.hold_here();
                    }
                }
                Outcome::Accepted
            }
            Command::Disarm { force } => {
                if !self.core.armed {
                    return Outcome::Accepted;
                }
                if !self.core.landed && !force {
                    return Outcome::Denied;
                }
                self.core.set_armed(false);
                self.core.text(Severity::Info, "Disarmed");
                Outcome::Accepted
            }
            Command::Takeoff { .. } | Command::Land if !self.kind().is_aircraft() => {
                Outcome::Denied
            }
            Command::SetBase { index } => {
                if self.kind() != VehicleKind::Multirotor {
                    return Outcome::Unsupported;
                }
                self.core.nav.base_index = index;
                self.core.base = None;
                match index {
                    Some(i) => self
                        .core
                        .text(Severity::Info, format!("Base set to vehicle {i}")),
                    None => self.core.text(Severity::Info, "Base cleared"),
                }
                Outcome::Accepted
            }
            Command::Takeoff { alt_rel_m } => {
                if !self.core.armed {
                    return Outcome::Denied;
                }
                let alt = alt_rel_m.unwrap_or(self.core.config.takeoff_alt_m);
                if !alt.is_finite() || alt <= 0.0 {
                    return Outcome::Denied;
                }
                let p = self.pos_ned_m();
                self.core.nav.takeoff_target_ned_m =
                    Vector3::new(p.x, p.y, self.core.nav.home_ned_m.z - alt);
                self.core.nav.hold_yaw_rad = self.attitude().euler_angles().2;
                self.core.set_mode(FlightMode::Takeoff);
                self.core
                    .text(Severity::Info, format!("Takeoff to {alt:.1} m"));
                Outcome::Accepted
            }
            Command::Land => {
                if self.core.landed {
                    return if self.core.armed {
                        self.enter(FlightMode::Land)
                    } else {
                        Outcome::Denied
                    };
                }
                self.enter(FlightMode::Land)
            }
            Command::ReturnToLaunch => self.enter(FlightMode::ReturnToLaunch),
            Command::SetMode(m) => self.enter(m),
            Command::Setpoint(sp) => {
                if !sp.is_finite() {
                    return Outcome::Denied;
                }
                self.core.nav.setpoint = sp;
                self.core.nav.attitude_target = None;
                self.core.nav.setpoint_time_s = Some(self.core.time_s);
                Outcome::Accepted
            }
            Command::Attitude(_) if !self.kind().is_aircraft() => {
                // A rover or a boat has no attitude to command: ignored (the
                // link counts it as rejected).
                Outcome::Unsupported
            }
            Command::Attitude(t) => {
                let finite = t.thrust.is_finite()
                    && t.attitude
                        .is_none_or(|q| q.coords.iter().all(|x| x.is_finite()))
                    && t.rates_frd_radps
                        .is_none_or(|r| r.iter().all(|x| x.is_finite()));
                if !finite {
                    return Outcome::Denied;
                }
                self.core.nav.attitude_target = Some(t);
                self.core.nav.setpoint_time_s = Some(self.core.time_s);
                Outcome::Accepted
            }
            Command::Reposition { pos_ned_m, yaw_rad } => {
                if !pos_ned_m.iter().all(|x| x.is_finite())
                    || yaw_rad.is_some_and(|y| !y.is_finite())
                {
                    return Outcome::Denied;
                }
                if !self.core.armed || (self.core.landed && self.kind().is_aircraft()) {
                    return Outcome::Denied;
                }
                self.core.nav.hold_pos_ned_m = pos_ned_m;
                if let Some(y) = yaw_rad {
                    self.core.nav.hold_yaw_rad = y;
                }
                self.core.set_mode(FlightMode::Hold);
                Outcome::Accepted
            }
            Command::ChangeSpeed { speed_mps } => {
                if speed_mps.is_some_and(|v| !v.is_finite() || v <= 0.0) {
                    return Outcome::Denied;
                }
                self.core.nav.cruise_speed_mps = speed_mps;
                Outcome::Accepted
            }
        }
    }

    fn enter(&mut self, mode: FlightMode) -> Outcome {
        match mode {
            FlightMode::Manual | FlightMode::Stabilized => return Outcome::Denied,
            FlightMode::Mission => {
                // As real PX4: no mission mode without a valid mission (or,
                // for ground and surface vehicles, a route set in code).
                let has_route = match &self.body {
                    Body::Rover(b) => b.route.is_some(),
                    Body::Boat(b) => b.route.is_some(),
                    _ => false,
                };
                if !self.mission.is_valid() && !has_route {
                    return Outcome::TemporarilyRejected;
                }
                if self.core.mode != FlightMode::Mission {
                    self.mission.activate(&mut self.core.events);
                }
            }
            FlightMode::Takeoff | FlightMode::Land if !self.kind().is_aircraft() => {
                return Outcome::Denied;
            }
            FlightMode::Guided => {
                if self.core.config.guided_needs_stream && !self.core.setpoint_fresh() {
                    return Outcome::TemporarilyRejected;
                }
            }
            FlightMode::Takeoff => {
                return self.command(Command::Takeoff { alt_rel_m: None });
            }
            FlightMode::Hold | FlightMode::PosHold | FlightMode::AltHold => {
                if self.core.mode != mode {
                    self.hold_here();
                }
            }
            FlightMode::Land => {
                if self.core.mode != FlightMode::Land {
                    self.hold_here();
                    self.core.text(Severity::Info, "Landing");
                }
            }
            FlightMode::ReturnToLaunch => {
                if self.core.landed && self.kind().is_aircraft() {
                    return Outcome::Denied;
                }
                if self.core.mode != FlightMode::ReturnToLaunch {
                    self.core.nav.rtl_phase = 0;
                    self.hold_here();
                    self.core.text(Severity::Info, "Returning to launch");
                }
            }
        }
        self.core.set_mode(mode);
        Outcome::Accepted
    }

    /// Advances this agent by one physics tick of `dt_s`. `tick` counts
    /// physics ticks from the start, for controller scheduling.
    pub fn step(&mut self, dt_s: Real, tick: u64) {
        self.step_begin(dt_s, tick);
        if let Body::Multirotor(b) = &mut self.body {
            b.step_physics();
        }
        self.step_end();
    }

    /// The first part of [`Agent::step`]: the clock, failsafes, mission and
    /// the body's step, except a multirotor's physics (whose caller runs
    /// it: [`MultirotorBody::step_physics`] or the lanes), then
    /// [`Agent::step_end`].
    pub(crate) fn step_begin(&mut self, dt_s: Real, tick: u64) {
        self.core.time_s += dt_s;
        // Offboard loss failsafe (PX4): fall back to Hold.
        if self.core.mode == FlightMode::Guided
            && self.core.config.guided_needs_stream
            && !self.core.setpoint_fresh()
        {
            self.hold_here();
            self.core.set_mode(FlightMode::Hold);
            self.core.text(
                Severity::Warning,
                "Failsafe: offboard setpoints lost, holding",
            );
        }
        self.step_datalink();
        self.step_mission();
        match &mut self.body {
            Body::Multirotor(b) => b.step_control(&mut self.core, dt_s, tick),
            Body::Rover(b) => b.step(&mut self.core, dt_s, tick),
            Body::Boat(b) => b.step(&mut self.core, dt_s, tick),
            Body::FixedWing(b) => b.step(&mut self.core, dt_s, tick),
        }
    }

    /// The last part of [`Agent::step`], after the physics.
    pub(crate) fn step_end(&mut self) {
        if let Body::Multirotor(b) = &mut self.body {
            b.step_finish(&mut self.core);
        }
        match self.sane_position() {
            Some(p) if !self.core.crashed => self.core.last_sane_pos_ned_m = p,
            // A crashed vehicle stays where it stopped until teleported.
            _ => self.stop_crashed(),
        }
        // Auto-disarm on the ground.
        if self.core.armed && self.core.landed && self.kind().is_aircraft() {
            let since = self.core.time_s - self.core.nav.ground_since_s;
            let limit = if self.core.mode == FlightMode::Land
                || self.core.mode == FlightMode::ReturnToLaunch
            {
                self.core.config.disarm_land_s
            } else {
                self.core.config.disarm_preflight_s
            };
            let waiting = !matches!(self.core.mode, FlightMode::Takeoff | FlightMode::Guided);
            if waiting && limit > 0.0 && since >= limit {
                if self.core.mode == FlightMode::Land
                    || self.core.mode == FlightMode::ReturnToLaunch
                {
                    self.core.text(Severity::Info, "Landed, disarming");
                } else {
                    self.core.text(Severity::Info, "Disarmed: no takeoff");
                }
                self.core.set_armed(false);
                self.core.set_mode(FlightMode::Hold);
                self.hold_here();
            }
        }
    }

    /// The data-link loss failsafe: declares the link lost once no GCS
    /// HEARTBEAT came for the timeout (after a first one), then, armed and
    /// flying (ground vehicles: armed), switches once to the action's mode.
    /// A landed aircraft is left alone (as PX4 does); a mode at least as
    /// safe as the action's (Land, or Return for Hold) is kept.
    fn step_datalink(&mut self) {
        let action = self.core.config.datalink_loss_action;
        let Some(target) = action.mode() else {
            return;
        };
        let Some(seen_s) = self.core.datalink.last_heartbeat_s else {
            return;
        };
        if !self.core.datalink.lost {
            let limit = self.core.config.datalink_loss_timeout_s * self.core.input_time_scale;
            if self.core.time_s - seen_s + TIME_EPS_S < limit {
                return;
            }
            self.core.datalink.lost = true;
            self.core.datalink.acted = false;
            self.core.events.push(Event::DatalinkLost);
        }
        let flying = !self.core.landed || !self.kind().is_aircraft();
        if self.core.datalink.acted || !self.core.armed || !flying {
            return;
        }
        self.core.datalink.acted = true;
        let keep = match self.core.mode {
            FlightMode::Land => true,
            FlightMode::ReturnToLaunch => target != FlightMode::Land,
            m => m == target,
        };
        if keep || !action.possible_for(self.kind()) {
            return;
        }
        if self.enter(target) == Outcome::Accepted {
            self.core.events.push(Event::DatalinkFailsafe(target));
        }
    }

    /// Runs the mission executor for this step (before the body computes
    /// its target, so the target of this step is the executor's).
    fn step_mission(&mut self) {
        if self.core.mode != FlightMode::Mission {
            self.mission.deactivate();
            self.core.nav.mission_takeoff = false;
            return;
        }
        if !self.core.armed || self.mission.is_complete() {
            self.core.nav.mission_takeoff = false;
            return;
        }
        let (kind, pos) = (self.kind(), self.pos_ned_m());
        let req = self.mission.update(&mut self.core, kind, pos);
        self.core.nav.mission_takeoff = self.mission.taking_off();
        match req {
            None => {}
            Some(MissionRequest::Land) => {
                let (p, y) = (self.core.nav.hold_pos_ned_m, self.core.nav.hold_yaw_rad);
                self.enter(FlightMode::Land);
                self.core.nav.hold_pos_ned_m = Vector3::new(p.x, p.y, self.pos_ned_m().z);
                self.core.nav.hold_yaw_rad = y;
            }
            Some(MissionRequest::ReturnToLaunch) => {
                self.enter(FlightMode::ReturnToLaunch);
            }
            Some(MissionRequest::Hold(p)) => {
                let y = self.core.nav.hold_yaw_rad;
                self.enter(FlightMode::Hold);
                self.core.nav.hold_pos_ned_m = p;
                self.core.nav.hold_yaw_rad = y;
                self.core.text(Severity::Info, "Mission finished, holding");
            }
        }
    }

    /// The mission, fence and rally lists and the executor's progress.
    pub fn mission(&self) -> &MissionExecutor {
        &self.mission
    }

    /// Replaces a stored list; positions convert through `frame` (the
    /// world's home frame).
    ///
    /// # Errors
    /// The index and error of the first invalid item (nothing is stored).
    pub fn set_mission_items(
        &mut self,
        kind: MissionType,
        items: Vec<MissionItem>,
        frame: &LocalFrame,
    ) -> Result<(), (usize, ItemError)> {
        self.mission.set_items(kind, items, frame)?;
        if kind == MissionType::Mission {
            self.core
                .events
                .push(Event::Mission(MissionEvent::CurrentChanged(
                    self.mission.current(),
                )));
        }
        Ok(())
    }

    /// Empties a stored list.
    pub fn clear_mission_items(&mut self, kind: MissionType) {
        self.mission.clear(kind);
        if kind == MissionType::Mission {
            self.core
                .events
                .push(Event::Mission(MissionEvent::CurrentChanged(
                    self.mission.current(),
                )));
        }
    }

    /// Makes `seq` the current mission item.
    ///
    /// # Errors
    /// When `seq` is out of range (nothing changes).
    pub fn set_mission_current(&mut self, seq: u16) -> Result<(), ItemError> {
        self.mission.set_current(seq, &mut self.core.events)
    }

    /// Starts the mission (MISSION_START): mission mode, restarting a
    /// completed mission from its first item.
    pub fn start_mission(&mut self) -> Outcome {
        if !self.mission.is_valid() {
            return Outcome::TemporarilyRejected;
        }
        if self.core.mode == FlightMode::Mission {
            if self.mission.is_complete() {
                self.mission.activate(&mut self.core.events);
            }
            return Outcome::Accepted;
        }
        self.enter(FlightMode::Mission)
    }
}
