//! Control commands: each applied between ticks and answered on its
//! `oneshot`.

use super::{MAX_STEP_TICKS, Runner};
use crate::sim::clock::{Pacer, SPEED_MAX};
use crate::sim::control::{ClockState, Control, ControlError, FaultInfo, Reply};

impl Runner {
    pub(super) fn reply<T>(reply: Reply<T>, r: Result<T, ControlError>) {
        // The asker may have gone (HTTP client closed): nothing to do.
        let _ = reply.send(r);
    }

    /// Applies one control command. Steps are answered once they are done,
    /// so their replies are parked in `steps`.
    pub(super) fn control_cmd(
        &mut self,
        c: Control,
        pacer: &mut Pacer,
        steps: &mut Vec<Reply<ClockState>>,
    ) {
        let now = self.wall.now();
        match c {
            Control::Vehicles(r) => {
                let v = (0..self.slots.len()).map(|i| self.state(i)).collect();
                Self::reply(r, Ok(v));
            }
            Control::Spawn(req, r) => self.queue_spawn(req, r),
            Control::Remove(v, r) => {
                let res = self.remove(v);
                Self::reply(r, res);
            }
            Control::Teleport(v, t, r) => {
                let res = self.teleport(v, t);
                Self::reply(r, res);
            }
            Control::Faults(v, r) => {
                let res = self
                    .find(v)
                    .map(|i| FaultInfo::list(self.world.agents[i].faults()));
                Self::reply(r, res);
            }
            Control::InjectFault(v, f, r) => {
                let res = self.inject_fault(v, f);
                Self::reply(r, res);
            }
            Control::Battery(v, t, r) => {
                let res = self.set_battery(v, t);
                Self::reply(r, res);
            }
            Control::Pause(r) => {
                pacer.pause();
                Self::reply(r, Ok(self.clock_state(pacer)));
            }
            Control::Resume(r) => {
                if pacer.paused() {
                    pacer.resume(now, self.world.time_s());
                }
                Self::reply(r, Ok(self.clock_state(pacer)));
            }
            Control::Speed(s, r) => {
                if let Err(e) = self.change_speed(s, pacer, now) {
                    Self::reply(r, Err(e));
                    return;
                }
                Self::reply(r, Ok(self.clock_state(pacer)));
            }
            Control::Step(seconds, r) => match self.check_step(seconds, pacer) {
                Ok(ticks) => {
                    pacer.add_steps(ticks);
                    steps.push(r);
                }
                Err(e) => Self::reply(r, Err(e)),
            },
            Control::Reset(r) => {
                let res = self.reset();
                pacer.restart(now, self.world.time_s());
                Self::reply(r, res.map(|()| self.clock_state(pacer)));
            }
            Control::Clock(r) => Self::reply(r, Ok(self.clock_state(pacer))),
            Control::Events(since, r) => Self::reply(r, Ok(self.event_log.page(since))),
            Control::GetLink(v, r) => Self::reply(r, self.get_link(v)),
            Control::PutLink(v, req, r) => {
                let res = self.put_link(v, *req);
                Self::reply(r, res);
            }
            Control::ViewFrame(known, r) => {
                // Built between ticks and sent off: the encoding (and any
                // slow client) is the HTTP task's, never the run loop's.
                let f = self.view_frame(known, self.clock_state(pacer));
                Self::reply(r, Ok(f));
                return;
            }
            Control::ViewWorld(r) => Self::reply(r, Ok(self.view_world())),
            Control::ViewPlans(r) => {
                Self::reply(r, Ok(self.view_plans()));
                return;
            }
        }
        self.status.send_replace(self.clock_state(pacer));
    }

    /// Injects fault `f` into vehicle `v` (`POST /vehicles/{sysid}/faults`):
    /// its active faults after it.
    fn inject_fault(
        &mut self,
        v: crate::sim::control::VehicleRef,
        f: crate::vehicle::faults::FaultEntry,
    ) -> Result<Vec<FaultInfo>, ControlError> {
        self.find(v).and_then(|i| {
            let a = &mut self.world.agents[i];
            a.inject_fault(f)
                .map_err(|e| ControlError::BadRequest(e.to_string()))?;
            Ok(FaultInfo::list(a.faults()))
        })
    }

    /// Sets the clock's speed to `s` (refused outside (0, [`SPEED_MAX`]]).
    fn change_speed(
        &mut self,
        s: f64,
        pacer: &mut Pacer,
        now: std::time::Instant,
    ) -> Result<(), ControlError> {
        if !pacer.set_speed(s, now, self.world.time_s()) {
            return Err(ControlError::BadRequest(format!(
                "speed: expected a number in (0, {SPEED_MAX}], got {s}"
            )));
        }
        self.apply_speed(s);
        Ok(())
    }

    /// The ticks a step of `seconds` runs: refused unless the clock is
    /// paused and it is from one physics step to [`MAX_STEP_TICKS`].
    fn check_step(&self, seconds: f64, pacer: &Pacer) -> Result<u64, ControlError> {
        let dt = self.world.dt_s();
        let ticks = (seconds / dt).round();
        if !pacer.paused() {
            Err(ControlError::Conflict(
                "step needs a paused clock: POST /pause first".into(),
            ))
        } else if !(seconds.is_finite() && (1.0..=MAX_STEP_TICKS).contains(&ticks)) {
            Err(ControlError::BadRequest(format!(
                "seconds: expected from one physics step ({dt} s) to {} s, got {seconds}",
                MAX_STEP_TICKS * dt
            )))
        } else {
            Ok(ticks as u64)
        }
    }
}
