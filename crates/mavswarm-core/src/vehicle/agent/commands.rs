//! Commands and mode changes: what an agent accepts, and how it enters
//! each mode.

use super::Agent;
use crate::math::{Real, Vector3};
use crate::vehicle::Setpoint;
use crate::vehicle::command::AttitudeTarget;
use crate::vehicle::{Command, FlightMode, Orbit, Outcome, Severity, Sticks};

/// The circle radius when orbit mode is entered without a DO_ORBIT, m
/// (ArduCopter CIRCLE_RADIUS).
pub const DEFAULT_CIRCLE_RADIUS_M: Real = 10.0;
/// The circling rate then, rad/s (ArduCopter CIRCLE_RATE, 20 °/s).
pub const DEFAULT_CIRCLE_RATE_RADPS: Real = 20.0 * std::f64::consts::PI / 180.0;

impl Agent {
    pub(super) fn hold_here(&mut self) {
        self.core.nav.hold_pos_ned_m = self.pos_ned_m();
        self.core.nav.hold_yaw_rad = self.attitude().euler_angles().2;
    }

    /// Applies a command and says how it went.
    pub fn command(&mut self, cmd: Command) -> Outcome {
        if !cmd.within_bounds() {
            return Outcome::Denied;
        }
        let aircraft = self.kind().is_aircraft();
        match cmd {
            Command::Arm => self.arm(),
            Command::Disarm { force } => self.disarm(force),
            Command::Takeoff { .. } | Command::Land if !aircraft => Outcome::Denied,
            Command::SetBase { index } => self.set_base(index),
            Command::Takeoff { alt_rel_m } => self.takeoff(alt_rel_m),
            Command::Land if self.core.landed && !self.core.armed => Outcome::Denied,
            Command::Land => self.enter(FlightMode::Land),
            Command::ReturnToLaunch => self.enter(FlightMode::ReturnToLaunch),
            Command::SetMode(m) => self.enter(m),
            Command::Setpoint(sp) => self.setpoint(sp),
            // A rover or a boat has no attitude to command: ignored (the
            // link counts it as rejected).
            Command::Attitude(_) if !aircraft => Outcome::Unsupported,
            Command::Attitude(t) => self.attitude_target(t),
            Command::Reposition { pos_ned_m, yaw_rad } => self.reposition(pos_ned_m, yaw_rad),
            Command::ChangeSpeed { speed_mps } => {
                if speed_mps.is_some_and(|v| !v.is_finite() || v <= 0.0) {
                    return Outcome::Denied;
                }
                self.core.nav.cruise_speed_mps = speed_mps;
                Outcome::Accepted
            }
            // With the RC signal failed, pilot input never arrives.
            Command::Sticks { .. } if self.core.faults.rc_lost => Outcome::TemporarilyRejected,
            Command::Sticks {
                roll,
                pitch,
                throttle,
                yaw,
            } => {
                self.core.nav.sticks = Sticks {
                    roll,
                    pitch,
                    throttle,
                    yaw,
                };
                self.core.nav.sticks_time_s = Some(self.core.time_s);
                if self.core.nav.sticks_lost {
                    self.core.nav.sticks_lost = false;
                    self.core.text(Severity::Info, "Manual control regained");
                }
                Outcome::Accepted
            }
            Command::Orbit(o) => self.orbit(o),
            Command::FollowTarget(t) => {
                self.core.nav.follow_target = Some((t, self.core.time_s));
                Outcome::Accepted
            }
            Command::Heading { yaw_rad } => {
                let yaw = crate::math::wrap_pi(yaw_rad);
                self.core.nav.hold_yaw_rad = yaw;
                if self.core.mode == FlightMode::Guided {
                    self.core.nav.setpoint.yaw_rad = Some(yaw);
                    self.core.nav.setpoint.yaw_rate_radps = None;
                }
                Outcome::Accepted
            }
        }
    }

    /// True for the kinds that can orbit (multirotors and planes).
    fn orbits(&self) -> bool {
        self.kind().orbits()
    }

    fn orbit(&mut self, o: Orbit) -> Outcome {
        if !self.orbits() {
            return Outcome::Unsupported;
        }
        if !self.core.armed || self.core.landed {
            return Outcome::Denied;
        }
        self.core.nav.orbit = Some(o);
        self.core.nav.hold_yaw_rad = self.attitude().euler_angles().2;
        self.core.nav.hold_pos_ned_m = o.centre_ned_m;
        if self.core.mode != FlightMode::Orbit {
            self.core.text(
                Severity::Info,
                format!("Orbit: radius {:.1} m", o.radius_m.abs()),
            );
        }
        self.core.set_mode(FlightMode::Orbit);
        Outcome::Accepted
    }

    /// True when ArduPilot's mode rules apply (a multirotor of that
    /// flavor: ArduCopter).
    fn copter_rules(&self) -> bool {
        self.core.config.ardupilot_mode_rules && self.kind().flies_as_copter()
    }

    fn arm(&mut self) -> Outcome {
        if self.core.crashed {
            return Outcome::Denied;
        }
        // ArduCopter: LAND, RTL, BRAKE, CIRCLE and FOLLOW are not armable
        // (their `allows_arming` is false; AP_Arming_Copter's mode check
        // answers FAILED with "Mode not armable").
        if !self.core.armed
            && self.copter_rules()
            && matches!(
                self.core.mode,
                FlightMode::Land
                    | FlightMode::ReturnToLaunch
                    | FlightMode::Hold
                    | FlightMode::Orbit
                    | FlightMode::Follow
            )
        {
            self.core.text(Severity::Critical, "Arm: Mode not armable");
            return Outcome::Failed;
        }
        // As PX4 and ArduPilot: no arming in mission mode without a valid
        // mission (nothing to fly).
        if !self.core.armed
            && self.core.mode == FlightMode::Mission
            && !self.mission.is_valid()
            && !self.body.has_route()
        {
            self.core
                .text(Severity::Critical, "Arm: mode requires a mission");
            return Outcome::Failed;
        }
        if !self.core.armed {
            self.core.set_armed(true);
            self.core.text(Severity::Info, "Armed");
            if self.core.landed {
                self.hold_here();
            }
        }
        Outcome::Accepted
    }

    fn disarm(&mut self, force: bool) -> Outcome {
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

    fn set_base(&mut self, index: Option<usize>) -> Outcome {
        if !self.kind().lands_on_base() {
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

    fn takeoff(&mut self, alt_rel_m: Option<Real>) -> Outcome {
        if !self.core.armed {
            return Outcome::Denied;
        }
        // ArduPilot takes off only from the ground (a takeoff already under
        // way is left to climb).
        let flying = !self.core.landed && self.core.mode != FlightMode::Takeoff;
        if self.core.config.takeoff_only_on_ground && flying {
            return Outcome::Failed;
        }
        if self.core.config.takeoff_only_on_ground && self.core.mode == FlightMode::Takeoff {
            return Outcome::Accepted;
        }
        // ArduCopter takes off by command only in the modes with a user
        // takeoff (GUIDED, LOITER, POSHOLD; Mode::do_user_takeoff, answered
        // FAILED elsewhere: GCS_Mavlink.cpp, MAV_CMD_NAV_TAKEOFF).
        if self.copter_rules()
            && !matches!(self.core.mode, FlightMode::Guided | FlightMode::PosHold)
        {
            return Outcome::Failed;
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

    fn setpoint(&mut self, sp: Setpoint) -> Outcome {
        if !sp.is_finite() {
            return Outcome::Denied;
        }
        self.core.nav.setpoint = sp;
        self.core.nav.attitude_target = None;
        self.core.nav.setpoint_time_s = Some(self.core.time_s);
        Outcome::Accepted
    }

    fn attitude_target(&mut self, t: AttitudeTarget) -> Outcome {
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

    fn reposition(&mut self, pos_ned_m: Vector3, yaw_rad: Option<Real>) -> Outcome {
        if !pos_ned_m.iter().all(|x| x.is_finite()) || yaw_rad.is_some_and(|y| !y.is_finite()) {
            return Outcome::Denied;
        }
        if !self.core.armed || (self.core.landed && self.kind().is_aircraft()) {
            return Outcome::Denied;
        }
        if let Some(y) = yaw_rad {
            self.core.nav.hold_yaw_rad = y;
        }
        // A plane circles its hold point in either flavor.
        if self.core.config.reposition_in_guided && self.kind().policy().hovers {
            self.core.guided_hold(pos_ned_m);
            if yaw_rad.is_none() && self.core.config.guided_like_auto {
                // No heading asked for: face the target (WP_YAW_BEHAVIOR).
                self.core.nav.setpoint.yaw_rad = None;
            }
        } else {
            self.core.nav.hold_pos_ned_m = pos_ned_m;
            self.core.set_mode(FlightMode::Hold);
        }
        Outcome::Accepted
    }

    /// Where Return-to-launch goes when not home: with
    /// [`rtl_to_rally`](crate::vehicle::AgentConfig::rtl_to_rally), the
    /// nearest rally point when one is nearer than home (ArduPilot
    /// `AP_Rally::calc_best_rally_or_home_location`, RALLY_INCL_HOME 1).
    fn rtl_point(&self) -> Option<Vector3> {
        if !self.core.config.rtl_to_rally {
            return None;
        }
        let (here, home) = (self.pos_ned_m(), self.core.nav.home_ned_m);
        let d = |p: &Vector3| (p - here).xy().norm();
        self.mission
            .rally_points_ned_m(here, home)
            .into_iter()
            .filter(|p| d(p) < d(&home))
            .min_by(|a, b| d(a).total_cmp(&d(b)))
            .map(|p| Vector3::new(p.x, p.y, home.z))
    }

    pub(super) fn enter(&mut self, mode: FlightMode) -> Outcome {
        // `Some`: the outcome is decided (refused, or accepted by a
        // command that sets the mode itself); `None`: the mode is entered.
        let decided = match mode {
            // As PX4 and ArduPilot: no manual mode without manual control.
            FlightMode::Manual | FlightMode::Stabilized => self.enter_manual(mode),
            FlightMode::Orbit => self.enter_orbit(),
            FlightMode::Follow => self.enter_follow(),
            FlightMode::Mission => self.enter_mission(),
            FlightMode::Takeoff | FlightMode::Land if !self.kind().is_aircraft() => {
                Some(Outcome::Denied)
            }
            FlightMode::Guided => (self.core.config.guided_needs_stream
                && !self.core.setpoint_fresh())
            .then_some(Outcome::TemporarilyRejected),
            FlightMode::Takeoff => Some(self.command(Command::Takeoff { alt_rel_m: None })),
            FlightMode::Hold | FlightMode::PosHold | FlightMode::AltHold => {
                if self.core.mode != mode {
                    self.hold_here();
                }
                None
            }
            FlightMode::Land => {
                if self.core.mode != FlightMode::Land {
                    self.hold_here();
                    self.core.text(Severity::Info, "Landing");
                }
                None
            }
            FlightMode::ReturnToLaunch => self.enter_rtl(),
        };
        if let Some(outcome) = decided {
            return outcome;
        }
        self.core.set_mode(mode);
        Outcome::Accepted
    }

    /// Manual or Stabilized: refused without fresh sticks (but ArduCopter
    /// starts in STABILIZE and switches back to it on the ground while
    /// disarmed, with or without a pilot).
    fn enter_manual(&mut self, mode: FlightMode) -> Option<Outcome> {
        let ardupilot_ground = self.copter_rules() && !self.core.armed;
        if !self.core.sticks_fresh() && !ardupilot_ground {
            return Some(Outcome::Denied);
        }
        if self.core.mode != mode {
            self.hold_here();
        }
        None
    }

    /// Orbit, for a kind that orbits, armed and flying. Entered by mode
    /// (ArduPilot CIRCLE): the centre one radius ahead, at CIRCLE_RADIUS'
    /// and CIRCLE_RATE's defaults (10 m, 20 °/s).
    fn enter_orbit(&mut self) -> Option<Outcome> {
        if !self.orbits() || !self.core.armed || self.core.landed {
            return Some(Outcome::Denied);
        }
        if self.core.mode == FlightMode::Orbit {
            return None;
        }
        let yaw = self.attitude().euler_angles().2;
        let r = DEFAULT_CIRCLE_RADIUS_M;
        let p = self.pos_ned_m();
        let o = Orbit {
            centre_ned_m: p + Vector3::new(yaw.cos() * r, yaw.sin() * r, 0.0),
            radius_m: r,
            speed_mps: r * DEFAULT_CIRCLE_RATE_RADPS,
            yaw: crate::vehicle::OrbitYaw::TowardsCentre,
        };
        Some(self.orbit(o))
    }

    /// Follow, for a kind that follows with following enabled, armed and
    /// flying: holds here and takes the configured offset (all zero: the
    /// offset the vehicle has now).
    fn enter_follow(&mut self) -> Option<Outcome> {
        let f = self.core.config.follow;
        if !self.kind().follows() || !f.enabled {
            return Some(Outcome::Denied);
        }
        if !self.core.armed || self.core.landed {
            return Some(Outcome::Denied);
        }
        if self.core.mode != FlightMode::Follow {
            self.hold_here();
            let here = self.pos_ned_m();
            self.core.nav.follow_filtered_ned_m = None;
            self.core.nav.follow_offset_ned_m = match f.offset_ned_m {
                // All zero: the offset the vehicle has now.
                Some(o) if o == Vector3::zeros() => self
                    .core
                    .follow_target()
                    .map(|t| here - t.pos_ned_m)
                    .or(Some(Vector3::zeros())),
                o => o,
            };
            self.core.text(Severity::Info, "Following target");
        }
        None
    }

    /// Mission: as real PX4, refused without a valid mission (or, for
    /// ground and surface vehicles, a route set in code).
    fn enter_mission(&mut self) -> Option<Outcome> {
        let has_route = self.body.has_route();
        if !self.mission.is_valid() && !has_route {
            return Some(Outcome::TemporarilyRejected);
        }
        if self.core.mode != FlightMode::Mission {
            self.mission.activate(&mut self.core.events);
        }
        None
    }

    /// Return to launch: flying vehicles only, but ArduCopter enters RTL
    /// on the ground while disarmed (it then refuses to arm in it).
    fn enter_rtl(&mut self) -> Option<Outcome> {
        let ardupilot_ground = self.copter_rules() && !self.core.armed;
        if self.core.landed && self.kind().is_aircraft() && !ardupilot_ground {
            return Some(Outcome::Denied);
        }
        if self.core.mode != FlightMode::ReturnToLaunch {
            self.core.nav.rtl_phase = 0;
            self.hold_here();
            self.core.nav.rtl_point_ned_m = self.rtl_point();
            self.core.text(Severity::Info, "Returning to launch");
        }
        None
    }
}
