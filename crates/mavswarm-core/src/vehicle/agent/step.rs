//! One step of an agent: the failsafes, the mission, the body, and the
//! sanity check that stops a vehicle whose state went bad.

use super::config::{Collision, CollisionWith, Event};
use super::core::TIME_EPS_S;
use super::{Agent, SANE_RATE_RADPS, SANE_SPEED_MPS};
use crate::math::{Real, Vector3};
use crate::vehicle::body::RawState;
use crate::vehicle::mission::MissionRequest;
use crate::vehicle::{FlightMode, Outcome, Severity};

impl Agent {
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
    pub(super) fn sane_position(&self) -> Option<Vector3> {
        use crate::env::bounds::{ALT_MAX_M, HORIZONTAL_M};
        // The stored state, not the accessors: no rotation or normalising
        // (a rotation keeps the speed, so the body-frame velocity serves).
        let RawState {
            pos_ned_m: p,
            vel_mps: v,
            rates_radps: w,
            rest: extra,
        } = self.body.raw_state();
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
    pub(super) fn insanity(&self) -> String {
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
    pub(super) fn stop_crashed(&mut self) {
        let why = if self.core.crashed {
            String::new()
        } else {
            self.insanity()
        };
        let last = self.core.last_sane_pos_ned_m;
        let pos = Vector3::new(last.x, last.y, self.core.ground_down_m());
        let yaw = self.heading_rad();
        self.body.place(pos, yaw, false);
        self.core.set_landed(true);
        self.core.set_armed(false);
        self.core.nav.hold_pos_ned_m = pos;
        if !self.core.crashed {
            self.core.crashed = true;
            let reason = format!("the state {why}");
            self.core
                .text(Severity::Emergency, format!("Crashed: {reason}"));
            self.core.events.push(Event::Crashed { reason });
        }
    }

    /// The heading, rad (0 when the attitude is not finite).
    fn heading_rad(&self) -> Real {
        let (_, _, yaw) = self.attitude().euler_angles();
        if yaw.is_finite() { yaw } else { 0.0 }
    }

    /// Stops the vehicle as crashed where it is (on the ground below it):
    /// disarmed, at rest, MAV_STATE_EMERGENCY, with an emergency message
    /// and a [`Event::Crashed`] — unless it already crashed. It stays down
    /// until it is teleported or the world is reset.
    pub fn crash(&mut self, reason: &str) {
        if self.crashed() {
            return;
        }
        let p = self.pos_ned_m();
        self.core.last_sane_pos_ned_m = p;
        self.core.crashed = true;
        self.core
            .text(Severity::Emergency, format!("Crashed: {reason}"));
        self.core.events.push(Event::Crashed {
            reason: reason.to_string(),
        });
        self.stop_crashed();
    }

    /// Reports a collision: the event and a critical STATUSTEXT naming
    /// what was hit.
    pub fn report_collision(&mut self, c: Collision) {
        let what = match c.with {
            CollisionWith::Vehicle(id) => format!("vehicle {id}"),
            CollisionWith::Obstacle(i) => format!("obstacle {i}"),
        };
        self.core.text(
            Severity::Critical,
            format!("Collision with {what} at {:.1} m/s", c.rel_speed_mps),
        );
        self.core.events.push(Event::Collision(c));
    }

    /// Stops a ground or surface vehicle at `pos_ned_m` (at rest, heading
    /// kept): a boat aground on the shore, a rover at the water's edge.
    /// The message and the [`Event::Stopped`] come once per stop
    /// (`first`).
    pub fn stop_at(&mut self, pos_ned_m: Vector3, reason: &str, first: bool) {
        let yaw = self.heading_rad();
        self.body.place(pos_ned_m, yaw, false);
        if first {
            self.core
                .text(Severity::Warning, format!("Stopped: {reason}"));
            self.core.events.push(Event::Stopped {
                reason: reason.to_string(),
            });
        }
    }

    /// Advances this agent by one physics tick of `dt_s`. `tick` counts
    /// physics ticks from the start, for controller scheduling.
    pub fn step(&mut self, dt_s: Real, tick: u64) {
        self.step_begin(dt_s, tick);
        if self.body.steps_physics_apart() {
            self.body.step_physics();
        }
        self.step_end();
    }

    /// The first part of [`Agent::step`]: the clock, failsafes, mission and
    /// the body's step, except a multirotor's physics (whose caller runs
    /// it: [`MultirotorBody::step_physics`] or the lanes), then
    /// [`Agent::step_end`].
    pub(crate) fn step_begin(&mut self, dt_s: Real, tick: u64) {
        self.core.time_s += dt_s;
        self.core.step_dt_s = dt_s;
        // The local frame's origin: where the vehicle first has a position
        // (on the ground beneath it), as the EKF origin is set.
        if self.core.origin_ned_m.is_none() && self.core.position_valid {
            let p = self.pos_ned_m();
            self.core.origin_ned_m = Some(Vector3::new(p.x, p.y, self.core.ground_down_m()));
        }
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
        self.step_motor_failure();
        self.step_position_loss();
        self.step_sticks();
        self.step_fence();
        self.step_mission();
        self.body.step(&mut self.core, dt_s, tick);
    }

    /// The last part of [`Agent::step`], after the physics.
    pub(crate) fn step_end(&mut self) {
        self.body.step_finish(&mut self.core);
        match self.sane_position() {
            Some(p) if !self.core.crashed => self.core.last_sane_pos_ned_m = p,
            // A crashed vehicle stays where it stopped until teleported.
            _ => self.stop_crashed(),
        }
        // The pack and its failsafe at the battery's own rate.
        if self
            .core
            .battery
            .accumulate(self.body.power_w(), self.core.step_dt_s)
        {
            self.step_battery();
        }
        if self.core.armed && !self.core.landed {
            self.core.nav.flown = true;
        }
        // Auto-disarm on the ground: after a landing (LAND, RTL, or with a
        // land detector in every mode, any touchdown after a flight) once
        // `disarm_land_s` passed, else after `disarm_preflight_s` without a
        // takeoff.
        if self.core.armed && self.core.landed && self.kind().is_aircraft() {
            let since = self.core.time_s - self.core.nav.ground_since_s;
            let landing_mode = matches!(
                self.core.mode,
                FlightMode::Land | FlightMode::ReturnToLaunch
            );
            let after_flight =
                landing_mode || (self.core.config.land_detector_all_modes && self.core.nav.flown);
            let limit = if after_flight {
                self.core.config.disarm_land_s
            } else {
                self.core.config.disarm_preflight_s
            };
            let waiting =
                after_flight || !matches!(self.core.mode, FlightMode::Takeoff | FlightMode::Guided);
            if waiting && limit > 0.0 && since >= limit {
                if after_flight {
                    self.core.text(Severity::Info, "Landed, disarming");
                } else {
                    self.core.text(Severity::Info, "Disarmed: no takeoff");
                }
                self.core.set_armed(false);
                if !self.core.config.keep_mode_after_disarm {
                    self.core.set_mode(FlightMode::Hold);
                }
                self.hold_here();
            }
        }
    }

    /// The data-link loss failsafe: declares the link lost once no GCS
    /// HEARTBEAT came for the timeout (after a first one), then, armed and
    /// flying (ground vehicles: armed), switches once to the action's mode.
    /// A landed aircraft is left alone (as PX4 does); a mode at least as
    /// safe as the action's (Land, or Return for Hold) is kept.
    pub(super) fn step_datalink(&mut self) {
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

    /// The battery failsafe: announces each lower level once (an
    /// [`Event::BatteryLevel`]), and, armed and flying (ground vehicles:
    /// armed), takes the action of the lowest level reached once — the
    /// most severe action of the levels not acted on yet, so a level
    /// reached on the ground acts after takeoff. A mode at least as safe
    /// as the action's is kept (Land; Return for Hold or Return); a ground
    /// vehicle holds where an aircraft would land.
    pub(crate) fn step_battery(&mut self) {
        use crate::vehicle::FailsafeAction;
        use crate::vehicle::battery::BatteryLevel;
        let r = self.core.battery.reading();
        let fs = self.core.config.battery_failsafe;
        let level = fs.level(&r);
        let w = &mut self.core.battery_watch;
        if level < w.announced {
            // Recharged (the control endpoint): the levels above re-arm.
            w.announced = level;
            w.acted = w.acted.min(level);
        }
        if level > w.announced {
            w.announced = level;
            self.core.events.push(Event::BatteryLevel {
                level,
                voltage_v: r.voltage_v,
                consumed_mah: r.consumed_mah,
            });
        }
        let flying = !self.core.landed || !self.kind().is_aircraft();
        if !self.core.armed || !flying || self.core.battery_watch.acted >= level {
            return;
        }
        let acted = self.core.battery_watch.acted;
        self.core.battery_watch.acted = level;
        let levels = [
            BatteryLevel::Emergency,
            BatteryLevel::Critical,
            BatteryLevel::Low,
        ];
        let Some(action) = levels
            .into_iter()
            .filter(|&l| l <= level && l > acted)
            .map(|l| fs.action(l))
            .find(|a| *a != FailsafeAction::Disabled)
        else {
            return;
        };
        let action = if action.possible_for(self.kind()) {
            action
        } else {
            FailsafeAction::Hold
        };
        let Some(target) = action.mode() else {
            return;
        };
        let keep = match self.core.mode {
            FlightMode::Land => true,
            FlightMode::ReturnToLaunch => target != FlightMode::Land,
            m => m == target,
        };
        if keep {
            return;
        }
        if self.enter(target) == Outcome::Accepted {
            self.core.events.push(Event::BatteryFailsafe(target));
        }
    }

    /// The stick-loss failsafe: in a mode that takes sticks, once sticks
    /// were seen and none came for the stick timeout, switches once to the
    /// action's mode (when flying; ground vehicles: armed).
    pub(super) fn step_sticks(&mut self) {
        let action = self.core.config.stick_loss_action;
        let Some(target) = action.mode() else {
            return;
        };
        if self.core.nav.sticks_time_s.is_none()
            || self.core.nav.sticks_lost
            || self.core.sticks_fresh()
        {
            return;
        }
        let stick_mode = matches!(
            self.core.mode,
            FlightMode::Manual | FlightMode::Stabilized | FlightMode::AltHold | FlightMode::PosHold
        );
        if !stick_mode {
            return;
        }
        self.core.nav.sticks_lost = true;
        self.core
            .text(crate::vehicle::Severity::Critical, "Manual control lost");
        let flying = !self.core.landed || !self.kind().is_aircraft();
        if self.core.armed && flying && action.possible_for(self.kind()) {
            self.enter(target);
        }
    }

    /// Runs the mission executor for this step (before the body computes
    /// its target, so the target of this step is the executor's).
    pub(super) fn step_mission(&mut self) {
        if self.core.mode != FlightMode::Mission {
            self.mission.deactivate();
            self.core.nav.mission_takeoff = false;
            return;
        }
        if !self.core.armed || self.mission.is_complete() {
            self.core.nav.mission_takeoff = false;
            return;
        }
        let (kind, pos) = (self.kind(), self.estimate_pos_ned_m());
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
}
