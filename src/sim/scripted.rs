//! A scenario's world with its script and scheduled faults, stepped one
//! tick at a time: what a batch run steps, and what the Python `World`
//! (crates/mavswarm-py) holds, so that both give the same truth for the
//! same scenario and seed.

use crate::env::geodesy::LocalFrame;
use crate::math::Real;
use crate::scenario::Scenario;
use crate::scenario::faults::FaultRunner;
use crate::scenario::script::ScriptRunner;
use crate::sim::runner::Lockstep;
use crate::sim::tap::{Tap, VehicleTapState};
use crate::vehicle::Event;
use crate::world::World;

/// A world, its scenario's script and fault schedule, and the per-vehicle
/// state of a recording.
#[derive(Debug)]
pub struct ScriptedRun {
    /// The world being stepped.
    pub world: World,
    script: ScriptRunner,
    faults: FaultRunner,
    sysids: Vec<u8>,
    frame: LocalFrame,
    rec: Vec<VehicleTapState>,
}

impl ScriptedRun {
    /// The world of `scenario` (its seed included) at time 0; with a `tap`,
    /// each vehicle's spawn records and first truth row go into it.
    pub fn new(scenario: &Scenario, tap: Option<&Tap>) -> Self {
        let world = scenario.build_world();
        let frame = *world.frame();
        let sysids: Vec<u8> = scenario.vehicles.iter().map(|v| v.sysid.get()).collect();
        if let Some(tap) = tap {
            for (a, &sysid) in world.agents.iter().zip(&sysids) {
                for e in crate::sim::tap::spawn_records(a, &frame) {
                    tap.sink.event(sysid, 0.0, e);
                }
                tap.sink.truth(sysid, crate::sim::tap::truth_row(a, &frame));
            }
        }
        Self {
            world,
            script: ScriptRunner::new(&scenario.script),
            faults: FaultRunner::new(&scenario.faults),
            rec: vec![VehicleTapState::default(); sysids.len()],
            sysids,
            frame,
        }
    }

    /// The MAVLink system ID of each vehicle, in the world's order.
    pub fn sysids(&self) -> &[u8] {
        &self.sysids
    }

    /// True when every item of the script has run.
    pub fn script_done(&self) -> bool {
        self.script.done()
    }

    /// One tick: the messages the `links` received since the last one,
    /// the script and faults due, the world's step, the truth rows and
    /// events due into `tap`, then the linked vehicles' telemetry. Each
    /// vehicle's events are taken when there is a tap or an `events` list
    /// to take them into (`(sysid, time_s, event)`, in fleet order), and
    /// left with the vehicle otherwise (a linked vehicle's telemetry takes
    /// them after they are copied).
    #[inline]
    pub fn tick(
        &mut self,
        tap: Option<&Tap>,
        events: Option<&mut Vec<(u8, Real, Event)>>,
        mut links: Option<&mut Lockstep>,
    ) {
        self.before_step(tap, links.as_deref_mut());
        self.world.step();
        self.after_step(tap, events, links);
    }

    /// One tick of each run of `runs`, with no links or event lists, their
    /// worlds stepped together ([`World::step_together`]): each run ends
    /// the tick as [`ScriptedRun::tick`] leaves it, bit for bit. `taps`
    /// holds each run's tap (as long as `runs`) or is empty.
    ///
    /// # Panics
    /// When `taps` is neither empty nor as long as `runs`.
    pub fn tick_together(runs: &mut [Self], taps: &[Option<&Tap>]) {
        assert!(
            taps.is_empty() || taps.len() == runs.len(),
            "one tap per run"
        );
        let tap = |i: usize| taps.get(i).copied().flatten();
        for (i, r) in runs.iter_mut().enumerate() {
            r.before_step(tap(i), None);
        }
        World::step_together(runs);
        for (i, r) in runs.iter_mut().enumerate() {
            r.after_step(tap(i), None, None);
        }
    }

    /// What a tick does before the world steps: the links' messages, then
    /// the script and faults due.
    fn before_step(&mut self, tap: Option<&Tap>, links: Option<&mut Lockstep>) {
        if let Some(l) = links {
            l.before_tick(&mut self.world, tap);
        }
        self.script.apply_due(&mut self.world);
        self.faults.apply_due(&mut self.world);
    }

    /// What a tick does after the world stepped (see [`ScriptedRun::tick`]).
    fn after_step(
        &mut self,
        tap: Option<&Tap>,
        mut events: Option<&mut Vec<(u8, Real, Event)>>,
        links: Option<&mut Lockstep>,
    ) {
        if tap.is_none() && events.is_none() && links.is_none() {
            return;
        }
        let agents = self.world.agents.iter_mut().zip(&self.sysids);
        for (i, ((a, &sysid), st)) in agents.zip(&mut self.rec).enumerate() {
            if let Some(tap) = tap {
                tap.after_step(sysid, a, &self.frame, st);
                tap.flush_events(sysid, st);
            }
            let linked = links.as_deref().is_some_and(|l| l.has(i));
            match events.as_deref_mut() {
                Some(out) if linked => {
                    let t = a.time_s();
                    out.extend(a.pending_events().iter().map(|e| (sysid, t, e.clone())));
                }
                Some(out) => {
                    let t = a.time_s();
                    out.extend(a.drain_events().map(|e| (sysid, t, e)));
                }
                None if linked => {}
                None => a.drain_events().for_each(drop),
            }
        }
        if let Some(l) = links {
            l.after_tick(&mut self.world, tap);
        }
    }
}

impl AsMut<World> for ScriptedRun {
    fn as_mut(&mut self) -> &mut World {
        &mut self.world
    }
}
