//! The kind-independent state of an agent, which its body reads and writes
//! in a step.

use super::config::{AgentConfig, BaseView, Event};
use crate::env::atmosphere::AirState;
use crate::math::{Real, Vector3};
use crate::model::ground::GroundSurface;
use crate::vehicle::command::AttitudeTarget;
use crate::vehicle::{FlightMode, FollowTarget, Orbit, Setpoint, Severity, Sticks};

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
    /// True once the vehicle left the ground since it was armed (the land
    /// detector tells a touchdown from a vehicle that never took off).
    pub flown: bool,
    /// The latest pilot sticks and when they arrived (sim s).
    pub sticks: Sticks,
    pub sticks_time_s: Option<Real>,
    /// True from the stick-loss timeout until sticks arrive again.
    pub sticks_lost: bool,
    /// The orbit commanded last.
    pub orbit: Option<Orbit>,
    /// The latest follow target and when it arrived (sim s).
    pub follow_target: Option<(FollowTarget, Real)>,
    /// The offset from the target held in follow mode, NED m (None: from
    /// the follow configuration).
    pub follow_offset_ned_m: Option<Vector3>,
    /// The low-passed target position in follow mode, NED m.
    pub follow_filtered_ned_m: Option<Vector3>,
    /// Where Return-to-launch goes, NED m, when not home (the nearest
    /// rally point with `AgentConfig::rtl_to_rally`; set on entering RTL).
    pub rtl_point_ned_m: Option<Vector3>,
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
pub(super) const TIME_EPS_S: Real = 1e-9;

/// A FOLLOW_TARGET older than this is lost (the vehicle holds), s.
pub const FOLLOW_TARGET_TIMEOUT_S: Real = 5.0;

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
    /// The followed fleet vehicle's state at the start of this tick (set
    /// by the world).
    pub follow_view: Option<FollowTarget>,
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
    /// The air at the vehicle (set by the world).
    pub air: AirState,
    /// The altitude above mean sea level `air` was computed for, m (NaN
    /// before the first time).
    pub air_alt_msl_m: Real,
    /// The terrain under the vehicle (set by the world when it has one;
    /// `None`: flat ground at home's height).
    pub terrain: Option<GroundSurface>,
    /// The latest range readings (set by the world).
    pub proximity: super::config::Proximity,
    /// The traffic at the latest sensor update (set by the world).
    pub traffic: Vec<super::config::Traffic>,
    /// The position estimate's error (estimate less truth), NED m: the
    /// multirotor position loops fly on truth plus this.
    pub nav_error_ned_m: Vector3,
    /// True while the estimate has a position (a usable GPS fix).
    pub position_valid: bool,
    /// When the estimate lost its position, s (None: it has one).
    pub position_lost_since_s: Option<Real>,
    /// True once the position-loss failsafe acted in this loss.
    pub position_failsafe_acted: bool,
    /// The faults injected and not cleared.
    pub faults: crate::vehicle::faults::Faults,
    /// Simulated time a motor failure was first seen in this failure, s
    /// (None: no motor off, or the failure was acted on).
    pub motor_failure_since_s: Option<Real>,
    /// The battery.
    pub battery: crate::vehicle::battery::Battery,
    /// The battery levels announced and acted on.
    pub battery_watch: BatteryWatch,
    /// The length of the step under way, s.
    pub step_dt_s: Real,
    /// The origin of the local frame, NED m: fixed at the first step (the
    /// first position; None before).
    pub origin_ned_m: Option<Vector3>,
}

/// The battery levels announced (STATUSTEXT) and acted on (failsafe) so
/// far: each happens once per level.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct BatteryWatch {
    /// The lowest level announced.
    pub announced: crate::vehicle::battery::BatteryLevel,
    /// The lowest level whose action was taken (or found nothing to do in
    /// flight).
    pub acted: crate::vehicle::battery::BatteryLevel,
}

impl Core {
    /// The ground under the vehicle as NED down, m: the terrain's when the
    /// world has one, else home's height.
    pub fn ground_down_m(&self) -> Real {
        self.terrain.map_or(self.nav.home_ned_m.z, |g| g.down_m)
    }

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
            self.nav.flown = false;
        }
    }

    /// Called by bodies when ground contact changes.
    pub fn set_landed(&mut self, landed: bool) {
        if landed != self.landed {
            self.landed = landed;
            self.nav.ground_since_s = self.time_s;
        }
    }

    /// Ends a takeoff at `target` (NED m): the mode of
    /// `AgentConfig::after_takeoff`, holding the target (in Guided, as a
    /// position setpoint, as ArduPilot's GUIDED holds the takeoff point).
    pub fn finish_takeoff(&mut self, target: Vector3) {
        self.nav.hold_pos_ned_m = target;
        match self.config.after_takeoff {
            FlightMode::Guided => self.guided_hold(target),
            m => self.set_mode(m),
        }
        self.text(Severity::Info, "Takeoff complete");
    }

    /// Holds `target` (NED m) in Guided, as a position setpoint with the
    /// held heading (ArduPilot's GUIDED holding a point).
    pub fn guided_hold(&mut self, target: Vector3) {
        self.nav.hold_pos_ned_m = target;
        self.nav.setpoint = Setpoint {
            pos_ned_m: [Some(target.x), Some(target.y), Some(target.z)],
            yaw_rad: Some(self.nav.hold_yaw_rad),
            ..Setpoint::default()
        };
        self.nav.attitude_target = None;
        self.nav.setpoint_time_s = Some(self.time_s);
        self.set_mode(FlightMode::Guided);
    }

    /// The sticks in force: the latest ones while fresh, else centred.
    pub fn sticks(&self) -> Sticks {
        if self.sticks_fresh() {
            self.nav.sticks
        } else {
            Sticks::CENTRED
        }
    }

    /// True when sticks arrived within the stick timeout.
    pub fn sticks_fresh(&self) -> bool {
        let limit = self.config.stick_loss_timeout_s * self.input_time_scale;
        self.nav
            .sticks_time_s
            .is_some_and(|t| self.time_s - t <= limit + TIME_EPS_S)
    }

    /// Where the followed target is now: the fleet vehicle when one is
    /// set, else the latest FOLLOW_TARGET while not older than
    /// [`FOLLOW_TARGET_TIMEOUT_S`].
    pub fn follow_target(&self) -> Option<FollowTarget> {
        if self.config.follow.index.is_some() {
            return self.follow_view;
        }
        let (t, at) = self.nav.follow_target?;
        let age = self.time_s - at;
        (age <= FOLLOW_TARGET_TIMEOUT_S * self.input_time_scale).then(|| FollowTarget {
            pos_ned_m: t.pos_ned_m + t.vel_ned_mps * age.max(0.0),
            ..t
        })
    }

    pub fn setpoint_fresh(&self) -> bool {
        let limit = self.config.setpoint_timeout_s * self.input_time_scale;
        self.nav
            .setpoint_time_s
            .is_some_and(|t| self.time_s - t <= limit)
    }
}
