//! The mission executor: the three stored lists, the current item and the
//! mission state; the per-step flight through the items, one phase per
//! function, is in `flight`.

mod flight;

use super::{ItemError, MissionConfig, MissionEvent, MissionItem, MissionState, MissionType};
use crate::env::geodesy::LocalFrame;
use crate::math::{Real, Vector3};
use crate::vehicle::agent::Event;

/// The phase of the current item.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Not started yet: set targets on the next update.
    Start,
    /// Flying to the target.
    Approach(Vector3),
    /// At the target, waiting until the time (s; infinite for loiter
    /// unlimited or an item without autocontinue).
    Wait(Vector3, Real),
    /// Circling `center` (loiter turns of a vehicle that can hover): the
    /// hold point moves along the circle.
    Orbit {
        center: Vector3,
        radius_m: Real,
        /// Angular rate, rad/s (positive: clockwise seen from above).
        rate_radps: Real,
        start_s: Real,
        until_s: Real,
    },
}

/// The three lists of a vehicle and the executor that flies the mission.
#[derive(Debug, Clone)]
pub struct MissionExecutor {
    /// Flavor-dependent behaviour.
    pub config: MissionConfig,
    mission: Vec<MissionItem>,
    fence: Vec<MissionItem>,
    rally: Vec<MissionItem>,
    frame: Option<LocalFrame>,
    current: u16,
    state: MissionState,
    phase: Phase,
    /// Jump repeats done, per item.
    jumps_done: Vec<u16>,
    /// True while the current item is a takeoff climb (bodies limit the
    /// climb rate as in a takeoff).
    taking_off: bool,
    /// Where the leg to the current navigation item began: the hold point
    /// when the item started (the previous item's point, or where the
    /// vehicle was holding). Set once per item; read by [`Self::leg`].
    leg_from: Vector3,
}

impl Default for MissionExecutor {
    fn default() -> Self {
        Self::new(MissionConfig::default())
    }
}

impl MissionExecutor {
    /// An empty executor.
    pub fn new(config: MissionConfig) -> Self {
        Self {
            config,
            mission: Vec::new(),
            fence: Vec::new(),
            rally: Vec::new(),
            frame: None,
            current: 0,
            state: MissionState::NoMission,
            phase: Phase::Start,
            jumps_done: Vec::new(),
            taking_off: false,
            leg_from: Vector3::zeros(),
        }
    }

    /// The list of `kind`.
    pub fn items(&self, kind: MissionType) -> &[MissionItem] {
        match kind {
            MissionType::Mission => &self.mission,
            MissionType::Fence => &self.fence,
            MissionType::Rally => &self.rally,
        }
    }

    /// Replaces the list of `kind` (items are renumbered 0..n). Positions
    /// will be converted through `frame`. A new mission resets the current
    /// item to the first flown one and the state to not started (or no
    /// mission when it is empty).
    ///
    /// # Errors
    /// The index and the [`ItemError`] of the first invalid item; nothing is
    /// stored then.
    pub fn set_items(
        &mut self,
        kind: MissionType,
        mut items: Vec<MissionItem>,
        frame: &LocalFrame,
    ) -> Result<(), (usize, ItemError)> {
        for (i, it) in items.iter_mut().enumerate() {
            it.validate().map_err(|e| (i, e))?;
            it.seq = i as u16;
        }
        self.frame = Some(*frame);
        match kind {
            MissionType::Mission => {
                self.mission = items;
                self.reset();
            }
            MissionType::Fence => self.fence = items,
            MissionType::Rally => self.rally = items,
        }
        Ok(())
    }

    /// Empties the list of `kind`.
    pub fn clear(&mut self, kind: MissionType) {
        match kind {
            MissionType::Mission => {
                self.mission.clear();
                self.reset();
            }
            MissionType::Fence => self.fence.clear(),
            MissionType::Rally => self.rally.clear(),
        }
    }

    fn first_seq(&self) -> u16 {
        u16::from(self.config.home_item && !self.mission.is_empty())
    }

    fn reset(&mut self) {
        self.current = self.first_seq();
        self.phase = Phase::Start;
        self.jumps_done = vec![0; self.mission.len()];
        self.taking_off = false;
        self.state = if self.is_valid() {
            MissionState::NotStarted
        } else {
            MissionState::NoMission
        };
    }

    /// True when there is something to fly (beyond the home item).
    pub fn is_valid(&self) -> bool {
        self.mission.len() > usize::from(self.config.home_item) && self.frame.is_some()
    }

    /// The current item index.
    pub fn current(&self) -> u16 {
        self.current
    }

    /// The mission state.
    pub fn state(&self) -> MissionState {
        self.state
    }

    /// The number of mission items a GCS counts: the home item is not
    /// counted.
    pub fn total(&self) -> u16 {
        let n = self.mission.len() - usize::from(self.config.home_item && !self.mission.is_empty());
        n.min(usize::from(u16::MAX)) as u16
    }

    /// True while the current item is a takeoff climb.
    pub fn taking_off(&self) -> bool {
        self.taking_off
    }

    /// The leg being flown while the current navigation item is approached:
    /// (where it began, the item's point), NED m. None while waiting at an
    /// item, circling, or not flying one (computed on request: the
    /// recorder's, not the step's).
    pub fn leg(&self) -> Option<(Vector3, Vector3)> {
        match self.phase {
            Phase::Approach(t) if self.state == MissionState::Active => Some((self.leg_from, t)),
            _ => None,
        }
    }

    /// Makes `seq` the current item. A completed mission becomes not
    /// started, so it can be flown again from there.
    ///
    /// # Errors
    /// [`ItemError::NoSuchItem`] when `seq` is out of range.
    pub fn set_current(&mut self, seq: u16, events: &mut Vec<Event>) -> Result<(), ItemError> {
        if usize::from(seq) >= self.mission.len() {
            return Err(ItemError::NoSuchItem(seq));
        }
        self.current = seq;
        self.phase = Phase::Start;
        self.taking_off = false;
        if self.state == MissionState::Complete {
            self.state = MissionState::NotStarted;
        }
        events.push(Event::Mission(MissionEvent::CurrentChanged(seq)));
        Ok(())
    }

    /// Called when the agent enters mission mode: a completed mission
    /// restarts from its first item, a paused one resumes.
    pub(crate) fn activate(&mut self, events: &mut Vec<Event>) {
        if self.state == MissionState::Complete {
            self.current = self.first_seq();
            self.jumps_done.iter_mut().for_each(|j| *j = 0);
            events.push(Event::Mission(MissionEvent::CurrentChanged(self.current)));
        }
        if self.current < self.first_seq() {
            self.current = self.first_seq();
            events.push(Event::Mission(MissionEvent::CurrentChanged(self.current)));
        }
        self.phase = Phase::Start;
        self.state = MissionState::Active;
    }

    /// Called every step the agent is not in mission mode.
    pub(crate) fn deactivate(&mut self) {
        if self.state == MissionState::Active {
            self.state = MissionState::Paused;
        }
        self.taking_off = false;
    }

    /// Keeps the completed state while the agent stays in mission mode
    /// (ArduPilot holds at the last waypoint).
    pub(crate) fn is_complete(&self) -> bool {
        self.state == MissionState::Complete
    }
}
