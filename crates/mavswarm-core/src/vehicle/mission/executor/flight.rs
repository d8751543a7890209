//! Flying the mission list: [`MissionExecutor::update`] runs the phase of
//! the current item (start, approach, orbit, wait), each phase a function
//! that says whether the step goes on with the next item.

use std::f64::consts::FRAC_PI_2;

use super::{MissionExecutor, Phase};
use crate::env::geodesy::GeoPoint;
use crate::math::{Real, Vector3, wrap_pi};
use crate::vehicle::Severity;
use crate::vehicle::VehicleKind;
use crate::vehicle::agent::{Core, Event};
use crate::vehicle::mission::{
    AltitudeRef, JumpRepeat, MissionCommand, MissionEvent, MissionRequest, MissionState,
    MissionTarget,
};

/// What a phase function tells the update loop.
enum Flow {
    /// Done for this step, asking this of the agent.
    Return(Option<MissionRequest>),
    /// Go on with the (possibly new) current item in this step.
    Continue,
}

/// Speed assumed for loiter-turn timing when no cruise speed is set, m/s.
const DEFAULT_LOITER_SPEED_MPS: Real = 5.0;

/// Jumps taken one after another without a navigation item reached in
/// between before the mission gives up (PX4's limit: "DO JUMP is cycling,
/// giving up"; ArduPilot gives up after 64).
const MAX_JUMPS_WITHOUT_NAV: usize = 10;

/// The state of one [`MissionExecutor::update`] call: DO items and jumps
/// finish in the step they start, so several items may be passed in one
/// step, but at most one navigation item is reached (a loop of items
/// reached at once goes on in the next step), and a chain of more than
/// [`MAX_JUMPS_WITHOUT_NAV`] jumps without one ends the mission, as PX4's
/// "DO JUMP is cycling, giving up" does.
struct Step {
    kind: VehicleKind,
    pos: Vector3,
    def_radius_m: Real,
    vert_radius_m: Real,
    reached_nav: bool,
    jumps: usize,
}

impl MissionExecutor {
    /// The rally points of the rally list, NED m (their altitudes as the
    /// list gives them; items without a position are left out).
    pub fn rally_points_ned_m(&self, here: Vector3, home: Vector3) -> Vec<Vector3> {
        self.items(super::MissionType::Rally)
            .iter()
            .filter_map(|it| match &it.command {
                super::super::MissionCommand::RallyPoint { target } => {
                    self.target_of(target, here, home)
                }
                _ => None,
            })
            .collect()
    }

    /// The NED point of `target`, or None when it is not finite. Without a
    /// latitude/longitude the horizontal position is `here`; without an
    /// altitude the altitude is `here`'s. Never below home.
    fn target_of(&self, target: &MissionTarget, here: Vector3, home: Vector3) -> Option<Vector3> {
        let frame = self.frame.as_ref()?;
        let mut t = match *target {
            MissionTarget::Local { pos_ned_m } => pos_ned_m,
            MissionTarget::Global {
                lat_lon_deg,
                alt_m,
                alt_ref,
            } => {
                let origin_msl = frame.origin().alt_msl_m;
                let home_alt_msl = origin_msl - home.z;
                let msl = alt_ref == AltitudeRef::Msl;
                match lat_lon_deg {
                    Some((lat_deg, lon_deg)) => {
                        let alt_msl_m = match alt_m {
                            Some(z) if msl => z,
                            Some(z) => home_alt_msl + z,
                            None => origin_msl - here.z,
                        };
                        frame.to_ned(&GeoPoint {
                            lat_deg,
                            lon_deg,
                            alt_msl_m,
                        })
                    }
                    None => {
                        let z = match alt_m {
                            Some(z) if msl => origin_msl - z,
                            Some(z) => home.z - z,
                            None => here.z,
                        };
                        Vector3::new(here.x, here.y, z)
                    }
                }
            }
        };
        if !t.iter().all(|v| v.is_finite()) {
            return None;
        }
        if t.z > home.z {
            // Never below the ground.
            t.z = home.z;
        }
        Some(t)
    }

    /// Advances the mission by one step of a vehicle of `kind` at `pos`:
    /// writes the navigation targets into `core.nav` and says what the agent
    /// must do. Call only while the agent is armed and in mission mode.
    pub(crate) fn update(
        &mut self,
        core: &mut Core,
        kind: VehicleKind,
        pos: Vector3,
    ) -> Option<MissionRequest> {
        if self.state != MissionState::Active {
            self.activate(&mut core.events);
        }
        let policy = kind.policy();
        let (def_radius_m, vert_radius_m) =
            (policy.acceptance_horizontal_m, policy.acceptance_vertical_m);
        let mut step = Step {
            kind,
            pos,
            def_radius_m,
            vert_radius_m,
            reached_nav: false,
            jumps: 0,
        };
        for _ in 0..self.mission.len() + 2 {
            let Some(item) = self.mission.get(usize::from(self.current)) else {
                return self.finish(core, pos);
            };
            let (seq, command) = (item.seq, item.command);
            let autocontinue = item.autocontinue || self.config.ignore_autocontinue;
            let flow = match self.phase {
                Phase::Start => self.start(core, &mut step, seq, &command),
                Phase::Approach(t) => self.approach(core, &mut step, seq, &command, t),
                Phase::Orbit { .. } => self.orbit(core),
                Phase::Wait(t, until) => {
                    self.wait(core, &step, seq, &command, autocontinue, t, until)
                }
            };
            if let Flow::Return(r) = flow {
                return r;
            }
        }
        None
    }

    /// Starts item `seq`: sets the targets of a navigation item, or does a
    /// DO item at once and moves on.
    fn start(
        &mut self,
        core: &mut Core,
        step: &mut Step,
        seq: u16,
        command: &MissionCommand,
    ) -> Flow {
        self.taking_off = false;
        let pos = step.pos;
        match *command {
            MissionCommand::Waypoint { target, .. }
            | MissionCommand::LoiterUnlimited { target }
            | MissionCommand::LoiterTime { target, .. }
            | MissionCommand::LoiterTurns { target, .. }
            | MissionCommand::Land { target }
            | MissionCommand::Takeoff { target } => {
                self.start_nav(core, step, seq, command, &target)
            }
            MissionCommand::Delay { delay_s } => {
                let t = core.nav.hold_pos_ned_m;
                self.phase = Phase::Wait(t, core.time_s + delay_s);
                Flow::Continue
            }
            MissionCommand::ReturnToLaunch => {
                self.reached(core, seq);
                self.complete(core);
                Flow::Return(Some(MissionRequest::ReturnToLaunch))
            }
            MissionCommand::DoChangeSpeed { speed_mps } => {
                if let Some(v) = speed_mps {
                    core.nav.cruise_speed_mps = Some(v);
                }
                self.advance(core, seq, pos)
            }
            MissionCommand::DoSetHome {
                use_current,
                target,
            } => {
                let home = core.nav.home_ned_m;
                let new = if use_current {
                    Some(pos)
                } else {
                    target.and_then(|t| self.target_of(&t, pos, home))
                };
                if let Some(n) = new {
                    core.nav.home_ned_m = Vector3::new(n.x, n.y, home.z);
                }
                self.advance(core, seq, pos)
            }
            MissionCommand::DoJump { target_seq, repeat } => {
                self.jump(core, step, seq, target_seq, repeat)
            }
            // Fence and rally items in a mission, and unsupported commands,
            // are passed.
            MissionCommand::FenceVertex { .. }
            | MissionCommand::FenceCircle { .. }
            | MissionCommand::FenceReturnPoint { .. }
            | MissionCommand::RallyPoint { .. }
            | MissionCommand::Unsupported { .. } => self.advance(core, seq, pos),
        }
    }

    /// Starts a navigation item: the hold point, the heading and, for a
    /// takeoff, the takeoff target.
    fn start_nav(
        &mut self,
        core: &mut Core,
        step: &Step,
        seq: u16,
        command: &MissionCommand,
        target: &MissionTarget,
    ) -> Flow {
        let (kind, pos) = (step.kind, step.pos);
        let home = core.nav.home_ned_m;
        let Some(mut t) = self.target_of(target, pos, home) else {
            // Cannot happen for validated items; skip.
            return self.advance(core, seq, pos);
        };
        match command {
            MissionCommand::Land { .. } => t.z = pos.z,
            MissionCommand::Takeoff { target } => {
                if let MissionTarget::Global {
                    lat_lon_deg, alt_m, ..
                } = target
                {
                    if alt_m.is_none() {
                        t.z = home.z - core.config.takeoff_alt_m;
                    }
                    if lat_lon_deg.is_none() {
                        t.x = pos.x;
                        t.y = pos.y;
                    }
                }
                self.taking_off = kind.is_aircraft();
                core.nav.takeoff_target_ned_m = t;
            }
            _ => {}
        }
        if !kind.is_aircraft() {
            t.z = pos.z;
        }
        let yaw = match command {
            MissionCommand::Waypoint {
                yaw_deg: Some(d), ..
            } => Some(wrap_pi(d.to_radians())),
            _ => {
                let d = t - pos;
                (d.xy().norm() > 2.0).then(|| d.y.atan2(d.x))
            }
        };
        if let Some(y) = yaw {
            core.nav.hold_yaw_rad = y;
        }
        self.leg_from = core.nav.hold_pos_ned_m;
        core.nav.hold_pos_ned_m = t;
        self.phase = Phase::Approach(t);
        Flow::Continue
    }

    /// A jump: taken while it has repeats left and its target is a loop that
    /// flies (a backward jump over no navigation item would loop without
    /// flying: it is passed instead).
    fn jump(
        &mut self,
        core: &mut Core,
        step: &mut Step,
        seq: u16,
        target_seq: Option<u16>,
        repeat: JumpRepeat,
    ) -> Flow {
        let i = usize::from(self.current);
        let done = self.jumps_done.get(i).copied().unwrap_or(0);
        let loops_flying =
            |t: usize| t > i || self.mission[t..i].iter().any(|m| m.command.is_navigation());
        let repeats_left = match repeat {
            JumpRepeat::Forever => true,
            JumpRepeat::Times(n) => u32::from(done) < n,
        };
        let Some(t) = target_seq
            .filter(|t| usize::from(*t) < self.mission.len())
            .filter(|t| loops_flying(usize::from(*t)) && repeats_left)
        else {
            return self.advance(core, seq, step.pos);
        };
        step.jumps += 1;
        if step.jumps > MAX_JUMPS_WITHOUT_NAV {
            core.text(Severity::Critical, "DO JUMP is cycling, giving up");
            return Flow::Return(self.finish(core, step.pos));
        }
        if let Some(j) = self.jumps_done.get_mut(i) {
            *j = j.saturating_add(1);
        }
        self.reached(core, seq);
        self.go_to(core, t);
        Flow::Continue
    }

    /// Flying to `t`: when it is reached, the item is reached and its wait
    /// (or orbit) begins.
    fn approach(
        &mut self,
        core: &mut Core,
        step: &mut Step,
        seq: u16,
        command: &MissionCommand,
        t: Vector3,
    ) -> Flow {
        if step.reached_nav {
            return Flow::Return(None);
        }
        let kind = step.kind;
        let d = t - step.pos;
        let radius = match *command {
            MissionCommand::Waypoint {
                acceptance_m: Some(r),
                ..
            } => {
                if kind.is_aircraft() && !kind.policy().hovers {
                    r.max(step.def_radius_m)
                } else {
                    r
                }
            }
            _ => step.def_radius_m,
        };
        let vertical_ok = !kind.is_aircraft() || d.z.abs() < step.vert_radius_m;
        let reached = match command {
            MissionCommand::Takeoff { .. } => !kind.is_aircraft() || d.z.abs() < 0.5,
            _ => d.xy().norm() < radius && vertical_ok,
        };
        if !reached {
            return Flow::Return(None);
        }
        step.reached_nav = true;
        step.jumps = 0;
        self.taking_off = false;
        self.reached(core, seq);
        let wait_s = match *command {
            MissionCommand::Land { .. } => {
                self.complete(core);
                return Flow::Return(Some(MissionRequest::Land));
            }
            MissionCommand::LoiterTurns {
                turns,
                radius_m,
                clockwise,
                ..
            } => {
                self.begin_turns(core, step, t, turns, radius_m, clockwise);
                return Flow::Continue;
            }
            MissionCommand::Waypoint { hold_s, .. } => hold_s,
            MissionCommand::LoiterTime { time_s, .. } => time_s,
            MissionCommand::LoiterUnlimited { .. } => Real::INFINITY,
            _ => 0.0,
        };
        self.phase = Phase::Wait(t, core.time_s + wait_s);
        Flow::Continue
    }

    /// Loiter turns reached at `center`: a vehicle that hovers moves its
    /// hold point around the circle, others hold the centre (their body
    /// circles it) for the time the turns take.
    fn begin_turns(
        &mut self,
        core: &Core,
        step: &Step,
        center: Vector3,
        turns: Real,
        radius_m: Real,
        clockwise: bool,
    ) {
        let r = radius_m.max(step.def_radius_m);
        let v = core
            .nav
            .cruise_speed_mps
            .unwrap_or(DEFAULT_LOITER_SPEED_MPS);
        let wait = turns * std::f64::consts::TAU * r / v;
        self.phase = if step.kind.policy().hovers {
            let dir = if clockwise { 1.0 } else { -1.0 };
            Phase::Orbit {
                center,
                radius_m: r,
                rate_radps: dir * v / r,
                start_s: core.time_s,
                until_s: core.time_s + wait,
            }
        } else {
            Phase::Wait(center, core.time_s + wait)
        };
    }

    /// Moves the hold point along the orbit; at its end, waits there.
    fn orbit(&mut self, core: &mut Core) -> Flow {
        let Phase::Orbit {
            center,
            radius_m,
            rate_radps,
            start_s,
            until_s,
        } = self.phase
        else {
            return Flow::Return(None);
        };
        let now = core.time_s.min(until_s);
        let a = rate_radps * (now - start_s);
        let p = center + Vector3::new(radius_m * a.cos(), radius_m * a.sin(), 0.0);
        core.nav.hold_pos_ned_m = p;
        core.nav.hold_yaw_rad = wrap_pi(a + rate_radps.signum() * FRAC_PI_2);
        if core.time_s + 1e-9 < until_s {
            return Flow::Return(None);
        }
        self.phase = Phase::Wait(p, core.time_s);
        Flow::Continue
    }

    /// Holds at `t` until `until`, then goes on (or keeps holding when the
    /// item does not autocontinue).
    #[allow(clippy::too_many_arguments)]
    fn wait(
        &mut self,
        core: &mut Core,
        step: &Step,
        seq: u16,
        command: &MissionCommand,
        autocontinue: bool,
        t: Vector3,
        until: Real,
    ) -> Flow {
        core.nav.hold_pos_ned_m = t;
        if core.time_s + 1e-9 < until {
            return Flow::Return(None);
        }
        if matches!(command, MissionCommand::Delay { .. }) && until.is_finite() {
            // A delay is done (not reached) when its time is up.
            self.reached(core, seq);
        }
        if !autocontinue {
            // Hold here until the current item is changed.
            self.phase = Phase::Wait(t, Real::INFINITY);
            return Flow::Return(None);
        }
        self.next(core, step.pos)
    }

    fn reached(&mut self, core: &mut Core, seq: u16) {
        core.events
            .push(Event::Mission(MissionEvent::ItemReached(seq)));
    }

    fn go_to(&mut self, core: &mut Core, seq: u16) {
        self.current = seq;
        self.phase = Phase::Start;
        core.events
            .push(Event::Mission(MissionEvent::CurrentChanged(seq)));
    }

    /// Completes a DO item and moves on.
    fn advance(&mut self, core: &mut Core, seq: u16, pos: Vector3) -> Flow {
        self.reached(core, seq);
        self.next(core, pos)
    }

    /// Moves to the item after the current one, or finishes.
    fn next(&mut self, core: &mut Core, pos: Vector3) -> Flow {
        let n = usize::from(self.current) + 1;
        if n >= self.mission.len() {
            self.current = (self.mission.len().max(1) - 1) as u16;
            return Flow::Return(self.finish(core, pos));
        }
        self.go_to(core, n as u16);
        Flow::Continue
    }

    fn complete(&mut self, core: &mut Core) {
        self.state = MissionState::Complete;
        self.taking_off = false;
        self.phase = Phase::Wait(core.nav.hold_pos_ned_m, Real::INFINITY);
        core.events.push(Event::Mission(MissionEvent::Complete));
    }

    fn finish(&mut self, core: &mut Core, pos: Vector3) -> Option<MissionRequest> {
        let hold = match self.phase {
            Phase::Approach(t) | Phase::Wait(t, _) => t,
            Phase::Orbit { .. } => core.nav.hold_pos_ned_m,
            Phase::Start => pos,
        };
        core.nav.hold_pos_ned_m = hold;
        self.complete(core);
        self.config
            .hold_at_end
            .then_some(MissionRequest::Hold(hold))
    }
}
