//! [`Agent`]: the common part of every vehicle (arming, modes, setpoints,
//! events) around a kind-specific body.

mod battery;
mod bodies;
mod commands;
mod config;
mod core;
mod faults;
mod fence;
mod mission;
mod nav;
mod step;
mod target;

use crate::env::atmosphere::AirState;
use crate::env::geodesy::LocalFrame;
use crate::math::{Real, UnitQuaternion, Vector3};
use crate::params::VehicleParams;
use crate::vehicle::boat::BoatBody;
use crate::vehicle::body::{self, VehicleBody};
use crate::vehicle::fixed_wing::FixedWingBody;
use crate::vehicle::mission::{ItemError, MissionEvent, MissionExecutor, MissionItem, MissionType};
use crate::vehicle::multirotor::MultirotorBody;
use crate::vehicle::rover::RoverBody;
use crate::vehicle::{FlightMode, Outcome, Setpoint, VehicleKind};

pub use config::{
    ADSB_RANGE_RANGE_M, AgentConfig, BaseView, BatteryFailsafe, Collision, CollisionWith,
    DEFAULT_DATALINK_LOSS_TIMEOUT_S, DEFAULT_POSITION_LOSS_TIMEOUT_S, DescentProfile, Event,
    FailsafeAction, FenceAction, FenceConfig, FollowConfig, LandedState, LocalOrigin,
    MAX_RING_SECTORS, Proximity, SENSOR_MIN_RANGE_M, SENSOR_RANGE_RANGE_M, SENSOR_RATE_RANGE_HZ,
    SensorConfig, Traffic,
};
pub(crate) use core::{BatteryWatch, Core, DatalinkWatch, Nav};
pub use faults::MOTOR_FAILURE_DETECT_S;
pub use target::ActiveTarget;

/// A vehicle moving faster than this, m/s, has left physics: it is
/// stopped as crashed.
pub const SANE_SPEED_MPS: Real = 1.0e4;
/// A vehicle turning faster than this, rad/s, is stopped as crashed.
pub const SANE_RATE_RADPS: Real = 1.0e4;

/// One simulated vehicle.
#[derive(Debug, Clone)]
pub struct Agent {
    pub(crate) body: Box<dyn VehicleBody>,
    pub(crate) core: Core,
    pub(crate) mission: MissionExecutor,
    pub(crate) fence: fence::FenceState,
    /// The navigation sensors and the estimate.
    pub(crate) sensors: crate::vehicle::sensors::SensorSuite,
}

impl Agent {
    /// A vehicle built from airframe params and per-agent settings. A vehicle
    /// spawned above the ground starts armed, holding position.
    pub fn new(params: &VehicleParams, config: AgentConfig) -> Self {
        let body = body::build(params, &config);
        let airborne = config.spawn_ned_m.z < -0.05 && body.kind().is_aircraft();
        let home = Vector3::new(config.spawn_ned_m.x, config.spawn_ned_m.y, 0.0);
        let mission = MissionExecutor::new(config.mission);
        let kind = body.kind();
        let sensors = crate::vehicle::sensors::SensorSuite::new(params.sensors().resolve());
        let mut a = Self {
            sensors,
            mission,
            fence: fence::FenceState::default(),
            body,
            core: Core {
                name: params.name().to_string(),
                armed: airborne,
                mode: if airborne {
                    FlightMode::Hold
                } else {
                    kind.start_mode(config.start_mode)
                },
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
                    flown: false,
                    sticks: crate::vehicle::Sticks::CENTRED,
                    sticks_time_s: None,
                    sticks_lost: false,
                    orbit: None,
                    follow_target: None,
                    follow_offset_ned_m: None,
                    follow_filtered_ned_m: None,
                    rtl_point_ned_m: None,
                },
                time_s: 0.0,
                events: Vec::new(),
                base: None,
                follow_view: None,
                input_time_scale: 1.0,
                datalink: DatalinkWatch::default(),
                crashed: false,
                last_sane_pos_ned_m: Vector3::zeros(),
                air: AirState::default(),
                air_alt_msl_m: Real::NAN,
                terrain: None,
                proximity: Proximity {
                    time_s: Real::NAN,
                    ..Proximity::default()
                },
                traffic: Vec::new(),
                faults: Default::default(),
                motor_failure_since_s: None,
                battery: {
                    let mut pack = *params.battery();
                    if let Some(d) = config.battery_drain {
                        pack.drain = d;
                    }
                    crate::vehicle::battery::Battery::new(pack, config.battery_soc)
                },
                battery_watch: BatteryWatch::default(),
                step_dt_s: 0.0,
                nav_error_ned_m: Vector3::zeros(),
                position_valid: true,
                position_lost_since_s: None,
                position_failsafe_acted: false,
                origin_ned_m: None,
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
        self.body.place(pos, yaw, armed);
    }

    /// The airframe name.
    #[inline]
    pub fn name(&self) -> &str {
        &self.core.name
    }

    /// The vehicle kind.
    #[inline]
    pub fn kind(&self) -> VehicleKind {
        self.body.kind()
    }

    /// Number of rotors (0 for vehicles without).
    #[inline]
    pub fn rotor_count(&self) -> usize {
        self.body.rotor_count()
    }

    /// The per-agent settings.
    #[inline]
    pub fn config(&self) -> &AgentConfig {
        &self.core.config
    }

    /// Mutable per-agent settings (takeoff altitude, timeouts…).
    #[inline]
    pub fn config_mut(&mut self) -> &mut AgentConfig {
        &mut self.core.config
    }

    /// True when armed.
    #[inline]
    pub fn armed(&self) -> bool {
        self.core.armed
    }

    /// The current mode.
    #[inline]
    pub fn mode(&self) -> FlightMode {
        self.core.mode
    }

    /// Simulated time of this agent, s.
    #[inline]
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
    #[inline]
    pub fn pos_ned_m(&self) -> Vector3 {
        self.body.pos_ned_m()
    }

    /// Velocity, NED, m/s.
    #[inline]
    pub fn vel_ned_mps(&self) -> Vector3 {
        self.body.vel_ned_mps()
    }

    /// The velocity as the body stores it (see
    /// [`crate::model::rigid_body::VelSample`]): a reader that holds the
    /// attitude already rotates it without normalising the quaternion
    /// again, to the same bits as [`Agent::vel_ned_mps`].
    #[inline]
    pub fn vel_sample(&self) -> crate::model::rigid_body::VelSample {
        self.body.vel_sample()
    }

    /// Attitude, body → NED.
    #[inline]
    pub fn attitude(&self) -> UnitQuaternion {
        self.body.attitude()
    }

    /// Body rates, FRD, rad/s.
    #[inline]
    pub fn rates_frd_radps(&self) -> Vector3 {
        self.body.rates_frd_radps()
    }

    /// Collective throttle, 0..1.
    #[inline]
    pub fn throttle(&self) -> Real {
        self.body.throttle()
    }

    /// True airspeed, m/s: the speed through the air (the ground velocity
    /// less the wind at the vehicle; kinds that feel no wind report their
    /// ground speed).
    pub fn airspeed_mps(&self) -> Real {
        if self.fixed_wing().is_some() {
            self.body.airspeed_mps()
        } else {
            (self.vel_ned_mps() - self.wind_ned_mps()).norm()
        }
    }

    /// Home position, NED m.
    #[inline]
    pub fn home_ned_m(&self) -> Vector3 {
        self.core.nav.home_ned_m
    }

    /// The origin of the vehicle's local NED frame, in the world's NED
    /// frame, m ([`AgentConfig::local_origin`]): where it first had a
    /// position (its spawn point, on the ground beneath it; fixed by its
    /// first step), or the world's origin for a fleet frame.
    #[inline]
    pub fn local_origin_ned_m(&self) -> Vector3 {
        match self.core.config.local_origin {
            LocalOrigin::Fleet => Vector3::zeros(),
            LocalOrigin::Vehicle => self.core.origin_ned_m.unwrap_or_else(|| {
                let s = self.core.config.spawn_ned_m;
                Vector3::new(s.x, s.y, self.core.ground_down_m())
            }),
        }
    }

    /// The position in the vehicle's local frame, NED m (the truth; see
    /// [`Agent::local_origin_ned_m`]).
    #[inline]
    pub fn local_pos_ned_m(&self) -> Vector3 {
        self.pos_ned_m() - self.local_origin_ned_m()
    }

    /// Sets the wind the agent feels, NED, m/s, keeping the air it flies
    /// in.
    pub fn set_wind_ned(&mut self, wind_ned_mps: Vector3) {
        let air = self.core.air;
        self.body.set_air(wind_ned_mps, &air);
    }

    /// Sets the wind the agent feels, NED, m/s, and the air it flies in,
    /// computed at `alt_msl_m`.
    pub fn set_air(&mut self, wind_ned_mps: Vector3, air: AirState, alt_msl_m: Real) {
        self.core.air = air;
        self.core.air_alt_msl_m = alt_msl_m;
        self.body.set_air(wind_ned_mps, &air);
    }

    /// The radius of the sphere that stands for the vehicle in collision
    /// checks, m: the configured one, else the kind's default.
    pub fn collision_radius_m(&self) -> Real {
        self.core
            .config
            .collision_radius_m
            .unwrap_or(self.kind().policy().collision_radius_m)
    }

    /// The latest range readings (empty until the world computes them; see
    /// [`AgentConfig::sensors`]).
    #[inline]
    pub fn proximity(&self) -> &Proximity {
        &self.core.proximity
    }

    /// The other fleet vehicles within [`SensorConfig::adsb_range_m`] at
    /// the latest sensor update, in fleet order.
    #[inline]
    pub fn traffic(&self) -> &[Traffic] {
        &self.core.traffic
    }

    /// Stores the readings of a sensor update (the world's job).
    pub(crate) fn set_sensed(&mut self, proximity: Proximity, traffic: Vec<Traffic>) {
        self.core.proximity = proximity;
        self.core.traffic = traffic;
    }

    /// The vehicle's number in the fleet ([`AgentConfig::fleet_id`]).
    #[inline]
    pub fn fleet_id(&self) -> u32 {
        self.core.config.fleet_id
    }

    /// Sets the terrain under the vehicle (`None`: flat ground at home's
    /// height).
    #[inline]
    pub fn set_terrain(&mut self, ground: Option<crate::model::ground::GroundSurface>) {
        self.core.terrain = ground;
    }

    /// The ground under the vehicle as NED down, m (the terrain's, or
    /// home's height).
    #[inline]
    pub fn ground_down_m(&self) -> Real {
        self.core.ground_down_m()
    }

    /// The air at the vehicle (standard sea level until the world sets
    /// it).
    #[inline]
    pub fn air(&self) -> &AirState {
        &self.core.air
    }

    /// The altitude above mean sea level the agent's air was computed
    /// for, m (NaN before the world first set it).
    #[inline]
    pub fn air_alt_msl_m(&self) -> Real {
        self.core.air_alt_msl_m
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

    /// The events since the last [`Agent::drain_events`], without taking
    /// them (a recorder reads them before the link drains them).
    #[inline]
    pub fn pending_events(&self) -> &[Event] {
        &self.core.events
    }

    /// Takes the events since the last call.
    #[inline]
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
    #[inline]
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
    #[inline]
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
        self.body.place(pos_ned_m, yaw_rad, flying);
        self.core.set_landed(pos_ned_m.z >= -0.05);
        self.core.nav.hold_pos_ned_m = pos_ned_m;
        self.core.nav.hold_yaw_rad = yaw_rad;
        self.core.nav.takeoff_target_ned_m = pos_ned_m;
        true
    }
}
