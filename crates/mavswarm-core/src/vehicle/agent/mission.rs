//! The agent's mission lists (mission, fence, rally) and their executor:
//! upload, clear, set current, start.

use super::*;

impl Agent {
    /// The mission, fence and rally lists and the executor's progress.
    #[inline]
    pub fn mission(&self) -> &MissionExecutor {
        &self.mission
    }

    /// Replaces a stored list; positions convert through `frame` (the
    /// world's home frame).
    ///
    /// # Errors
    /// The index and error of the first invalid item (nothing is stored).
    pub fn set_mission_items(
        &mut self,
        kind: MissionType,
        items: Vec<MissionItem>,
        frame: &LocalFrame,
    ) -> Result<(), (usize, ItemError)> {
        let fence = if kind == MissionType::Fence {
            Some(crate::vehicle::mission::fence_of(&items, frame)?)
        } else {
            None
        };
        self.mission.set_items(kind, items, frame)?;
        if let Some(list) = fence {
            self.fence.set_list(list);
        }
        if kind == MissionType::Mission {
            self.core
                .events
                .push(Event::Mission(MissionEvent::CurrentChanged(
                    self.mission.current(),
                )));
        }
        Ok(())
    }

    /// Empties a stored list.
    pub fn clear_mission_items(&mut self, kind: MissionType) {
        self.mission.clear(kind);
        if kind == MissionType::Fence {
            self.fence.set_list(Default::default());
        }
        if kind == MissionType::Mission {
            self.core
                .events
                .push(Event::Mission(MissionEvent::CurrentChanged(
                    self.mission.current(),
                )));
        }
    }

    /// Makes `seq` the current mission item.
    ///
    /// # Errors
    /// When `seq` is out of range (nothing changes).
    #[inline]
    pub fn set_mission_current(&mut self, seq: u16) -> Result<(), ItemError> {
        self.mission.set_current(seq, &mut self.core.events)
    }

    /// Starts the mission (MISSION_START): mission mode, restarting a
    /// completed mission from its first item.
    pub fn start_mission(&mut self) -> Outcome {
        if !self.mission.is_valid() {
            return Outcome::TemporarilyRejected;
        }
        if self.core.mode == FlightMode::Mission {
            if self.mission.is_complete() {
                self.mission.activate(&mut self.core.events);
            }
            return Outcome::Accepted;
        }
        self.enter(FlightMode::Mission)
    }
}
