//! Geofence enforcement: the fence of the stored fence list is checked
//! every [`FenceConfig::check_interval_s`](super::FenceConfig) of
//! simulated time while the vehicle is armed (and, for aircraft,
//! flying); a breach is reported and acted on once, and counts again only
//! after the vehicle came back inside by [`FENCE_CLEAR_MARGIN_M`] (so a
//! vehicle holding at the fence's edge, in and out by centimetres, is
//! told once).

use super::Agent;
use super::config::{Event, FenceAction};
use super::core::TIME_EPS_S;
use crate::env::fence::{Breach, Fence};
use crate::math::{Real, Vector3};
use crate::vehicle::mission::FenceList;
use crate::vehicle::{FlightMode, Severity};

/// After a breach, how far inside every limit the vehicle must be again
/// before the breach ends and a new one counts, m (ArduPilot's FENCE_MARGIN
/// default; PX4 holds clear of the fence, GF_PREDICT, to the same end).
pub const FENCE_CLEAR_MARGIN_M: Real = 2.0;

/// The fence an agent enforces and the state of the check.
#[derive(Debug, Clone, Default)]
pub(crate) struct FenceState {
    /// The zones of the stored fence list and its return point (the
    /// altitude limit is copied in from the configuration at each check).
    pub list: FenceList,
    /// The breach in force, if any.
    pub breach: Option<Breach>,
    /// Simulated time of the next check, s.
    pub next_check_s: Real,
}

impl FenceState {
    /// Replaces the zones (a FENCE upload or clear): the breach state
    /// starts over and the next step checks.
    pub fn set_list(&mut self, list: FenceList) {
        self.list = list;
        self.breach = None;
        self.next_check_s = 0.0;
    }
}

impl Agent {
    /// The fence in force: the zones of the stored fence list and the
    /// configured altitude limit.
    pub fn fence(&self) -> Fence {
        Fence {
            max_alt_m: self.core.config.fence.max_alt_m,
            ..self.fence.list.fence.clone()
        }
    }

    /// True when the vehicle has a fence: a zone or an altitude limit.
    pub fn has_fence(&self) -> bool {
        self.fence.list.fence.has_zones() || self.core.config.fence.max_alt_m.is_some()
    }

    /// True when the vehicle has a fence and checks it (enabled, with an
    /// action other than [`FenceAction::None`]).
    pub fn fence_enabled(&self) -> bool {
        let c = &self.core.config.fence;
        self.has_fence() && c.enabled && c.action != FenceAction::None
    }

    /// The fence breach in force (None inside the fence, or when it is
    /// not checked).
    pub fn fence_breach(&self) -> Option<Breach> {
        self.fence.breach
    }

    /// The fence list's return point, NED m, if it has one.
    pub fn fence_return_point_ned_m(&self) -> Option<Vector3> {
        self.fence.list.return_point_ned_m
    }

    /// The fence check of a step (at most every check interval).
    pub(super) fn step_fence(&mut self) {
        let cfg = self.core.config.fence;
        if !self.fence_enabled() {
            self.fence.breach = None;
            return;
        }
        if self.core.time_s + TIME_EPS_S < self.fence.next_check_s {
            return;
        }
        self.fence.next_check_s = self.core.time_s + cfg.check_interval_s.max(0.0);
        let flying = self.core.armed && (!self.core.landed || !self.kind().is_aircraft());
        if !flying {
            self.fence.breach = None;
            return;
        }
        self.fence.list.fence.max_alt_m = cfg.max_alt_m;
        let now = self
            .fence
            .list
            .fence
            .breach(&self.pos_ned_m(), &self.core.nav.home_ned_m);
        let was = self.fence.breach;
        let pos = self.pos_ned_m();
        let now = match (now, was) {
            // Back inside, but not yet by the margin: the same breach.
            (None, Some(b)) if !self.fence_cleared(&pos) => Some(b),
            _ => now,
        };
        self.fence.breach = now;
        if let (Some(b), None) = (now, was) {
            self.fence_act(b, cfg.action);
        }
    }

    /// True when `pos` is inside every limit of the fence by at least
    /// [`FENCE_CLEAR_MARGIN_M`].
    fn fence_cleared(&self, pos: &Vector3) -> bool {
        let f = &self.fence.list.fence;
        let m = FENCE_CLEAR_MARGIN_M;
        let home = self.core.nav.home_ned_m;
        let alt_ok = f.max_alt_m.is_none_or(|max| max - (home.z - pos.z) >= m);
        let (n, e) = (pos.x, pos.y);
        let out_of_exclusions = f
            .exclusions
            .iter()
            .all(|z| !z.contains(n, e) && z.distance_to_edge_m(n, e) >= m);
        let in_inclusion = f.inclusions.is_empty()
            || f.inclusions
                .iter()
                .any(|z| z.contains(n, e) && z.distance_to_edge_m(n, e) >= m);
        alt_ok && out_of_exclusions && in_inclusion
    }

    /// Reports a new breach and carries out `action` (a mode at least as
    /// safe as the action's is kept: Land, or Return for Hold and Return;
    /// Hold stops where the vehicle is, whatever it held before).
    fn fence_act(&mut self, breach: Breach, action: FenceAction) {
        self.core.events.push(Event::FenceBreach { breach, action });
        let aircraft = self.kind().is_aircraft();
        let target = match action {
            FenceAction::None | FenceAction::Warn => return,
            FenceAction::Terminate => {
                self.core.set_armed(false);
                self.core
                    .text(Severity::Emergency, "Flight termination: geofence");
                return;
            }
            FenceAction::Hold => FlightMode::Hold,
            FenceAction::ReturnToLaunch => FlightMode::ReturnToLaunch,
            FenceAction::Land if aircraft => FlightMode::Land,
            FenceAction::Land => FlightMode::Hold,
        };
        let keep = match self.core.mode {
            FlightMode::Land => true,
            FlightMode::ReturnToLaunch => target != FlightMode::Land,
            m => m == target && target != FlightMode::Hold,
        };
        if keep {
            return;
        }
        if target == FlightMode::Hold {
            // Hold stops here, also when already holding (a reposition
            // holds the point it flies to).
            self.hold_here();
        }
        self.enter(target);
    }
}
