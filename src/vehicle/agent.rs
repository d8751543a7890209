//! [`Agent`]: the common part of every vehicle (arming, modes, setpoints,
//! events) around a kind-specific body.

use crate::math::{Real, UnitQuaternion, Vector3};
use crate::params::VehicleParams;
use crate::vehicle::command::AttitudeTarget;
use crate::vehicle::multirotor::MultirotorBody;
use crate::vehicle::{Command, FlightMode, Outcome, Setpoint, VehicleKind};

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
        /// Severity as MAV_SEVERITY (0 emergency … 7 debug).
        severity: u8,
        /// The text (at most 50 characters travel in one STATUSTEXT).
        text: String,
    },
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
    /// Setpoint-stream loss timeout, s of simulated time (PX4 COM_OF_LOSS_T).
    pub setpoint_timeout_s: Real,
    /// Default takeoff altitude above home, m (PX4 MIS_TAKEOFF_ALT).
    pub takeoff_alt_m: Real,
    /// Return altitude above home, m (PX4 RTL_RETURN_ALT).
    pub rtl_alt_m: Real,
    /// Disarm after this long armed on the ground without taking off, s
    /// (PX4 COM_DISARM_PRFLT; ≤ 0 disables).
    pub disarm_preflight_s: Real,
    /// Disarm this long after touchdown in LAND, s (PX4 COM_DISARM_LAND).
    pub disarm_land_s: Real,
}

impl Default for AgentConfig {
    fn default() -> Self {
        Self {
            spawn_ned_m: Vector3::zeros(),
            spawn_yaw_rad: 0.0,
            guided_needs_stream: true,
            setpoint_timeout_s: 1.0,
            takeoff_alt_m: 2.5,
            rtl_alt_m: 30.0,
            disarm_preflight_s: 10.0,
            disarm_land_s: 2.0,
        }
    }
}

/// The kind-specific part of an agent.
#[derive(Debug, Clone)]
pub(crate) enum Body {
    Multirotor(Box<MultirotorBody>),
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
}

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
}

impl Core {
    pub fn text(&mut self, severity: u8, text: impl Into<String>) {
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
        self.nav
            .setpoint_time_s
            .is_some_and(|t| self.time_s - t <= self.config.setpoint_timeout_s)
    }
}

/// One simulated vehicle.
#[derive(Debug, Clone)]
pub struct Agent {
    pub(crate) body: Body,
    pub(crate) core: Core,
}

impl Agent {
    /// A vehicle built from airframe params and per-agent settings. A vehicle
    /// spawned above the ground starts armed, holding position.
    pub fn new(params: &VehicleParams, config: AgentConfig) -> Self {
        let body = match params {
            VehicleParams::Multirotor(p) => {
                Body::Multirotor(Box::new(MultirotorBody::new(p, &config)))
            }
        };
        let airborne = config.spawn_ned_m.z < -0.05;
        let home = Vector3::new(config.spawn_ned_m.x, config.spawn_ned_m.y, 0.0);
        let mut a = Self {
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
                },
                time_s: 0.0,
                events: Vec::new(),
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
        }
    }

    /// Number of rotors (0 for vehicles without).
    pub fn rotor_count(&self) -> usize {
        match &self.body {
            Body::Multirotor(b) => b.model.rotor_count(),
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
        }
    }

    /// Velocity, NED, m/s.
    pub fn vel_ned_mps(&self) -> Vector3 {
        match &self.body {
            Body::Multirotor(b) => b.state.body.vel_ned_mps(),
        }
    }

    /// Attitude, body → NED.
    pub fn attitude(&self) -> UnitQuaternion {
        match &self.body {
            Body::Multirotor(b) => b.state.body.attitude(),
        }
    }

    /// Body rates, FRD, rad/s.
    pub fn rates_frd_radps(&self) -> Vector3 {
        match &self.body {
            Body::Multirotor(b) => b.state.body.rates_frd_radps,
        }
    }

    /// Collective throttle, 0..1.
    pub fn throttle(&self) -> Real {
        match &self.body {
            Body::Multirotor(b) => b.throttle(),
        }
    }

    /// Home position, NED m.
    pub fn home_ned_m(&self) -> Vector3 {
        self.core.nav.home_ned_m
    }

    /// Moves home (the return point; the ground stays where it is).
    pub fn set_home_ned(&mut self, home_ned_m: Vector3) {
        if home_ned_m.iter().all(|x| x.is_finite()) {
            self.core.nav.home_ned_m =
                Vector3::new(home_ned_m.x, home_ned_m.y, self.core.nav.home_ned_m.z);
        }
    }

    /// The multirotor body, when this is one.
    pub fn multirotor(&self) -> Option<&MultirotorBody> {
        match &self.body {
            Body::Multirotor(b) => Some(b),
        }
    }

    /// The multirotor body, mutable, when this is one.
    pub fn multirotor_mut(&mut self) -> Option<&mut MultirotorBody> {
        match &mut self.body {
            Body::Multirotor(b) => Some(b),
        }
    }

    /// The airframe parameters of this agent: (name, is integer, value).
    pub fn airframe_params(&self) -> Vec<(&'static str, bool, Real)> {
        match &self.body {
            Body::Multirotor(b) => crate::vehicle::param_table::MULTIROTOR
                .iter()
                .map(|s| (s.name, s.int, (s.get)(&b.params)))
                .collect(),
        }
    }

    /// Sets an airframe parameter by name with immediate effect. Returns
    /// false (and changes nothing) for an unknown name or a value the
    /// params validation rejects.
    pub fn set_airframe_param(&mut self, name: &str, value: Real) -> bool {
        if !value.is_finite() {
            return false;
        }
        match &mut self.body {
            Body::Multirotor(b) => {
                let Some(spec) = crate::vehicle::param_table::MULTIROTOR
                    .iter()
                    .find(|s| s.name == name)
                else {
                    return false;
                };
                let mut p = b.params.clone();
                (spec.set)(&mut p, value);
                b.set_params(p).is_ok()
            }
        }
    }

    /// Takes the events since the last call.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, Event> {
        self.core.events.drain(..)
    }

    /// Moves the vehicle to `pos_ned_m` with heading `yaw_rad`, at rest,
    /// and holds there (keeping its mode and arming; a vehicle placed on the
    /// ground counts as landed). Used by the control interface.
    pub fn teleport(&mut self, pos_ned_m: Vector3, yaw_rad: Real) {
        let flying = self.core.armed && pos_ned_m.z < -0.05;
        match &mut self.body {
            Body::Multirotor(b) => b.place(pos_ned_m, yaw_rad, flying),
        }
        self.core.set_landed(pos_ned_m.z >= -0.05);
        self.core.nav.hold_pos_ned_m = pos_ned_m;
        self.core.nav.hold_yaw_rad = yaw_rad;
        self.core.nav.takeoff_target_ned_m = pos_ned_m;
    }

    fn hold_here(&mut self) {
        self.core.nav.hold_pos_ned_m = self.pos_ned_m();
        self.core.nav.hold_yaw_rad = self.attitude().euler_angles().2;
    }

    /// Applies a command and says how it went.
    pub fn command(&mut self, cmd: Command) -> Outcome {
        match cmd {
            Command::Arm => {
                if !self.core.armed {
                    self.core.set_armed(true);
                    self.core.text(6, "Armed");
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
                self.core.text(6, "Disarmed");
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
                self.core.text(6, format!("Takeoff to {alt:.1} m"));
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
            FlightMode::Mission => return Outcome::TemporarilyRejected,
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
                    self.core.text(6, "Landing");
                }
            }
            FlightMode::ReturnToLaunch => {
                if self.core.landed {
                    return Outcome::Denied;
                }
                if self.core.mode != FlightMode::ReturnToLaunch {
                    self.core.nav.rtl_phase = 0;
                    self.hold_here();
                    self.core.text(6, "Returning to launch");
                }
            }
        }
        self.core.set_mode(mode);
        Outcome::Accepted
    }

    /// Advances this agent by one physics tick of `dt_s`. `tick` counts
    /// physics ticks from the start, for controller scheduling.
    pub fn step(&mut self, dt_s: Real, tick: u64) {
        self.core.time_s += dt_s;
        // Offboard loss failsafe (PX4): fall back to Hold.
        if self.core.mode == FlightMode::Guided
            && self.core.config.guided_needs_stream
            && !self.core.setpoint_fresh()
        {
            self.hold_here();
            self.core.set_mode(FlightMode::Hold);
            self.core
                .text(4, "Failsafe: offboard setpoints lost, holding");
        }
        match &mut self.body {
            Body::Multirotor(b) => b.step(&mut self.core, dt_s, tick),
        }
        // Auto-disarm on the ground.
        if self.core.armed && self.core.landed {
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
                    self.core.text(6, "Landed, disarming");
                } else {
                    self.core.text(6, "Disarmed: no takeoff");
                }
                self.core.set_armed(false);
                self.core.set_mode(FlightMode::Hold);
                self.hold_here();
            }
        }
    }
}
