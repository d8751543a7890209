//! Missions, flavor-neutral: the stored item lists (mission, fence, rally)
//! and the executor that flies a mission by writing the neutral navigation
//! targets every body understands (`nav.hold_pos_ned_m`, `hold_yaw_rad`,
//! the takeoff target, `cruise_speed_mps`) or by asking the agent for Land,
//! Return-to-launch or Hold.
//!
//! Items keep the MAVLink mission numbering (MAV_CMD, MAV_FRAME) because
//! that numbering is the same for PX4 and ArduPilot and is what the files
//! store. Latitude and longitude stay in degE7 exactly as given, so a
//! mission downloads byte for byte as it was uploaded; conversion to NED
//! metres happens when an item starts, through the world's [`LocalFrame`].
//!
//! Approximations, stated: terrain frames (10, 11) are flown as relative to
//! home (the ground is flat); NAV_LOITER_TURNS moves the hold point around
//! the circle at the cruise speed for a vehicle that hovers and holds the
//! centre for the same time otherwise (a fixed wing circles its hold point
//! by itself); DO_SET_HOME moves home
//! horizontally only (home altitude is the ground the body stands on).

use crate::env::geodesy::{GeoPoint, LocalFrame};
use std::f64::consts::FRAC_PI_2;

use crate::math::{Real, Vector3, wrap_pi};
use crate::vehicle::agent::{Core, Event};
use crate::vehicle::{Severity, VehicleKind};

/// MAV_FRAME values a mission item may use.
pub mod frame {
    /// MAV_FRAME_GLOBAL: altitude above mean sea level.
    pub const GLOBAL: u8 = 0;
    /// MAV_FRAME_MISSION: not a position (DO_* items).
    pub const MISSION: u8 = 2;
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT: altitude above home.
    pub const GLOBAL_RELATIVE_ALT: u8 = 3;
    /// MAV_FRAME_GLOBAL_INT (≡ 0).
    pub const GLOBAL_INT: u8 = 5;
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (≡ 3).
    pub const GLOBAL_RELATIVE_ALT_INT: u8 = 6;
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT: altitude above terrain.
    pub const GLOBAL_TERRAIN_ALT: u8 = 10;
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT_INT (≡ 10).
    pub const GLOBAL_TERRAIN_ALT_INT: u8 = 11;
}

/// MAV_CMD values the executor flies (others are stored and skipped).
pub mod cmd {
    /// NAV_WAYPOINT: p1 hold s, p2 acceptance radius m, p4 yaw deg.
    pub const NAV_WAYPOINT: u16 = 16;
    /// NAV_LOITER_UNLIM: hold at the position until the current item changes.
    pub const NAV_LOITER_UNLIM: u16 = 17;
    /// NAV_LOITER_TURNS: p1 turns, p3 radius m.
    pub const NAV_LOITER_TURNS: u16 = 18;
    /// NAV_LOITER_TIME: p1 time s.
    pub const NAV_LOITER_TIME: u16 = 19;
    /// NAV_RETURN_TO_LAUNCH.
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    /// NAV_LAND at the position (lat = lon = 0: here).
    pub const NAV_LAND: u16 = 21;
    /// NAV_TAKEOFF to z.
    pub const NAV_TAKEOFF: u16 = 22;
    /// NAV_DELAY: p1 delay s.
    pub const NAV_DELAY: u16 = 93;
    /// DO_JUMP: p1 target seq, p2 repeat count (−1 forever).
    pub const DO_JUMP: u16 = 177;
    /// DO_CHANGE_SPEED: p2 speed m/s (−1 no change).
    pub const DO_CHANGE_SPEED: u16 = 178;
    /// DO_SET_HOME: p1 = 1 current position, else the item's position.
    pub const DO_SET_HOME: u16 = 179;
    /// Fence: polygon vertex, inclusion (p1 vertex count).
    pub const NAV_FENCE_POLYGON_VERTEX_INCLUSION: u16 = 5001;
    /// Fence: polygon vertex, exclusion (p1 vertex count).
    pub const NAV_FENCE_POLYGON_VERTEX_EXCLUSION: u16 = 5002;
    /// Fence: circle, inclusion (p1 radius m).
    pub const NAV_FENCE_CIRCLE_INCLUSION: u16 = 5003;
    /// Fence: circle, exclusion (p1 radius m).
    pub const NAV_FENCE_CIRCLE_EXCLUSION: u16 = 5004;
    /// Rally point.
    pub const NAV_RALLY_POINT: u16 = 5100;
}

/// One mission item, as the MAVLink mission protocol and the files carry it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionItem {
    /// Index in its list, from 0.
    pub seq: u16,
    /// MAV_FRAME (0/5 AMSL, 3/6 relative to home, 10/11 terrain, 2 none).
    pub frame: u8,
    /// MAV_CMD.
    pub command: u16,
    /// True on the current item (files and downloads; the executor keeps
    /// its own current index).
    pub current: bool,
    /// Go on to the next item when this one is done.
    pub autocontinue: bool,
    /// Params 1–4, as given (NaN allowed: "unset").
    pub params: [f32; 4],
    /// Latitude, degE7 (x of a local frame otherwise).
    pub x: i32,
    /// Longitude, degE7.
    pub y: i32,
    /// Altitude, m, in the meaning of `frame` (param 7).
    pub z: f32,
}

impl MissionItem {
    /// An item with the given command, frame and position (degE7, m), all
    /// params 0, autocontinue set.
    pub fn new(seq: u16, command: u16, frame: u8, x: i32, y: i32, z: f32) -> Self {
        Self {
            seq,
            frame,
            command,
            current: false,
            autocontinue: true,
            params: [0.0; 4],
            x,
            y,
            z,
        }
    }

    /// True when the frame is one of the global frames (0, 3, 5, 6, 10, 11).
    pub fn is_global_frame(&self) -> bool {
        matches!(
            self.frame,
            frame::GLOBAL
                | frame::GLOBAL_RELATIVE_ALT
                | frame::GLOBAL_INT
                | frame::GLOBAL_RELATIVE_ALT_INT
                | frame::GLOBAL_TERRAIN_ALT
                | frame::GLOBAL_TERRAIN_ALT_INT
        )
    }

    /// True for commands whose x, y, z are a position the vehicle flies to.
    pub fn has_position(&self) -> bool {
        matches!(
            self.command,
            cmd::NAV_WAYPOINT
                | cmd::NAV_LOITER_UNLIM
                | cmd::NAV_LOITER_TURNS
                | cmd::NAV_LOITER_TIME
                | cmd::NAV_LAND
                | cmd::NAV_TAKEOFF
                | cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
                | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
                | cmd::NAV_FENCE_CIRCLE_INCLUSION
                | cmd::NAV_FENCE_CIRCLE_EXCLUSION
                | cmd::NAV_RALLY_POINT
        )
    }

    /// Checks what the vehicle relies on: a position item needs a global
    /// frame, a finite altitude and a latitude/longitude in range.
    ///
    /// # Errors
    /// The [`ItemError`] naming the offending field.
    pub fn validate(&self) -> Result<(), ItemError> {
        if self.command == cmd::DO_SET_HOME {
            // Its position is used only when p1 ≠ 1, but must be sane.
            if !(-900_000_000..=900_000_000).contains(&self.x) {
                return Err(ItemError::InvalidParam(5));
            }
            if !(-1_800_000_000..=1_800_000_000).contains(&self.y) {
                return Err(ItemError::InvalidParam(6));
            }
            if self.z.is_finite() && crate::env::bounds::check_alt(Real::from(self.z)).is_err() {
                return Err(ItemError::InvalidParam(7));
            }
            return Ok(());
        }
        if !self.has_position() {
            return Ok(());
        }
        if !self.is_global_frame() {
            return Err(ItemError::UnsupportedFrame);
        }
        if !(-900_000_000..=900_000_000).contains(&self.x) {
            return Err(ItemError::InvalidParam(5));
        }
        if !(-1_800_000_000..=1_800_000_000).contains(&self.y) {
            return Err(ItemError::InvalidParam(6));
        }
        // Land and takeoff altitudes may be unset (NaN): land goes to the
        // ground, takeoff uses the default altitude.
        let z_optional = matches!(self.command, cmd::NAV_LAND | cmd::NAV_TAKEOFF);
        if !self.z.is_finite() && !z_optional {
            return Err(ItemError::InvalidParam(7));
        }
        // Inside the world bound (MSL or relative: the same range).
        if self.z.is_finite() && crate::env::bounds::check_alt(Real::from(self.z)).is_err() {
            return Err(ItemError::InvalidParam(7));
        }
        Ok(())
    }

    /// Param `i` (1-based) when finite.
    fn param(&self, i: usize) -> Option<Real> {
        let v = self.params[i - 1];
        v.is_finite().then_some(Real::from(v))
    }

    /// True when the item gives a horizontal position (lat = lon = 0 means
    /// "where the vehicle is").
    fn has_latlon(&self) -> bool {
        self.x != 0 || self.y != 0
    }
}

/// Why an item was refused (maps to MAV_MISSION_RESULT).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ItemError {
    /// The frame is not a global frame.
    #[error("unsupported frame")]
    UnsupportedFrame,
    /// Param `n` (1–7; 5 is x, 6 y, 7 z) is not finite or out of range.
    #[error("invalid param {0}")]
    InvalidParam(u8),
}

/// Which list: MAV_MISSION_TYPE 0, 1 or 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MissionType {
    /// The mission proper.
    Mission,
    /// The geofence.
    Fence,
    /// The rally points.
    Rally,
}

impl MissionType {
    /// The type of a MAV_MISSION_TYPE number (None for ALL 255 and others).
    pub fn from_u8(v: u8) -> Option<Self> {
        match v {
            0 => Some(Self::Mission),
            1 => Some(Self::Fence),
            2 => Some(Self::Rally),
            _ => None,
        }
    }

    /// The MAV_MISSION_TYPE number.
    pub fn as_u8(self) -> u8 {
        match self {
            Self::Mission => 0,
            Self::Fence => 1,
            Self::Rally => 2,
        }
    }

    /// All three types.
    pub const ALL: [Self; 3] = [Self::Mission, Self::Fence, Self::Rally];
}

/// Progress of the mission (MISSION_CURRENT.mission_state).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionState {
    /// No mission stored (1).
    NoMission,
    /// Stored, not started (2).
    NotStarted,
    /// Being flown (3).
    Active,
    /// Started, then left for another mode (4).
    Paused,
    /// The last item is done (5).
    Complete,
}

impl MissionState {
    /// The MISSION_STATE number.
    pub fn as_u8(self) -> u8 {
        match self {
            Self::NoMission => 1,
            Self::NotStarted => 2,
            Self::Active => 3,
            Self::Paused => 4,
            Self::Complete => 5,
        }
    }
}

/// Progress reported by the executor (MISSION_CURRENT, MISSION_ITEM_REACHED).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionEvent {
    /// The current item is now `seq`.
    CurrentChanged(u16),
    /// Item `seq` is done.
    ItemReached(u16),
    /// The last item is done.
    Complete,
}

/// What the mission asks of the agent after an update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum MissionRequest {
    /// Land at the current hold position.
    Land,
    /// Return to launch.
    ReturnToLaunch,
    /// Switch to Hold at this position (end of mission, PX4).
    Hold(Vector3),
}

/// Mission behaviour that differs between autopilots, chosen by the
/// scenario from the flavor (the vehicle itself stays flavor-neutral).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissionConfig {
    /// Item 0 is home and is not flown (ArduPilot).
    pub home_item: bool,
    /// At the end of the mission switch to Hold (PX4); otherwise stay in
    /// mission mode holding at the last position (ArduPilot copter).
    pub hold_at_end: bool,
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self {
            home_item: false,
            hold_at_end: true,
        }
    }
}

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
    /// DO_JUMP repeats done, per item.
    jumps_done: Vec<u16>,
    /// True while the current item is a takeoff climb (bodies limit the
    /// climb rate as in a takeoff).
    taking_off: bool,
}

impl Default for MissionExecutor {
    fn default() -> Self {
        Self::new(MissionConfig::default())
    }
}

/// Acceptance radius used when an item gives none (or ≤ 0), m, and the
/// vertical acceptance, m, per vehicle kind. A kind whose body circles
/// `hold_pos_ned_m` instead of stopping on it (a fixed wing orbits its
/// hold point) needs a default radius of at least its loiter radius, or it
/// never reaches a waypoint; the item's own p2 is used only when larger.
fn acceptance_m(kind: VehicleKind) -> (Real, Real) {
    match kind {
        VehicleKind::Multirotor => (1.0, 0.8),
        // A plane orbits its hold point at the loiter radius (100 m for the
        // Aerosonde): a waypoint is reached on the orbit.
        VehicleKind::FixedWing => (120.0, 10.0),
        // Altitude does not apply on the ground or the water.
        VehicleKind::Rover | VehicleKind::Boat => (2.0, Real::INFINITY),
    }
}

/// True for kinds that can stop on a point (the item's acceptance radius is
/// used as given); others use at least the kind's default.
fn hovers(kind: VehicleKind) -> bool {
    match kind {
        VehicleKind::Multirotor | VehicleKind::Rover | VehicleKind::Boat => true,
        VehicleKind::FixedWing => false,
    }
}

/// MAV_CMD_NAV_LAST: commands below it are navigation items.
const NAV_LAST: u16 = 95;

/// Speed assumed for loiter-turn timing when no cruise speed is set, m/s.
const DEFAULT_LOITER_SPEED_MPS: Real = 5.0;

/// Jumps taken one after another without a navigation item reached in
/// between before the mission gives up (PX4's limit: "DO JUMP is cycling,
/// giving up"; ArduPilot gives up after 64).
const MAX_JUMPS_WITHOUT_NAV: usize = 10;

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

    /// The number of mission items a GCS counts (MISSION_CURRENT.total):
    /// the home item is not counted.
    pub fn total(&self) -> u16 {
        let n = self.mission.len() - usize::from(self.config.home_item && !self.mission.is_empty());
        n.min(usize::from(u16::MAX)) as u16
    }

    /// True while the current item is a takeoff climb.
    pub fn taking_off(&self) -> bool {
        self.taking_off
    }

    /// Makes `seq` the current item (MISSION_SET_CURRENT). A completed
    /// mission becomes not started, so it can be flown again from there.
    ///
    /// # Errors
    /// [`ItemError::InvalidParam`] (1) when `seq` is out of range.
    pub fn set_current(&mut self, seq: u16, events: &mut Vec<Event>) -> Result<(), ItemError> {
        if usize::from(seq) >= self.mission.len() {
            return Err(ItemError::InvalidParam(1));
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

    /// The NED target of `item`, or None when it has no position. Without
    /// a latitude/longitude the horizontal position is `here`; without a
    /// finite altitude the altitude is `here`'s.
    fn target_of(&self, item: &MissionItem, here: Vector3, home: Vector3) -> Option<Vector3> {
        let frame = self.frame.as_ref()?;
        let home_alt_msl = frame.origin().alt_msl_m - home.z;
        let z_m = item.z.is_finite().then_some(Real::from(item.z));
        let (lat, lon) = (Real::from(item.x) * 1e-7, Real::from(item.y) * 1e-7);
        let mut t = if item.has_latlon() {
            let alt = match (item.frame, z_m) {
                (frame::GLOBAL | frame::GLOBAL_INT, Some(z)) => z,
                (_, Some(z)) => home_alt_msl + z,
                (_, None) => frame.origin().alt_msl_m - here.z,
            };
            frame.to_ned(&GeoPoint {
                lat_deg: lat,
                lon_deg: lon,
                alt_msl_m: alt,
            })
        } else {
            let z = match (item.frame, z_m) {
                (frame::GLOBAL | frame::GLOBAL_INT, Some(z)) => frame.origin().alt_msl_m - z,
                (_, Some(z)) => home.z - z,
                (_, None) => here.z,
            };
            Vector3::new(here.x, here.y, z)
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
        let (def_radius, vert_radius) = acceptance_m(kind);
        // DO items and jumps finish in the step they start; bound the chain
        // so a jump loop without nav items cannot spin forever. At most one
        // navigation item is reached per step (a loop of items reached at
        // once goes on in the next step), and a chain of more than
        // MAX_JUMPS_WITHOUT_NAV jumps without one ends the mission, as
        // PX4's "DO JUMP is cycling, giving up" does.
        let mut reached_nav = false;
        let mut jumps = 0usize;
        for _ in 0..self.mission.len() + 2 {
            let Some(item) = self.mission.get(usize::from(self.current)).copied() else {
                return self.finish(core, pos);
            };
            match self.phase {
                Phase::Start => {
                    self.taking_off = false;
                    match item.command {
                        cmd::NAV_WAYPOINT
                        | cmd::NAV_LOITER_UNLIM
                        | cmd::NAV_LOITER_TIME
                        | cmd::NAV_LOITER_TURNS
                        | cmd::NAV_LAND
                        | cmd::NAV_TAKEOFF => {
                            let home = core.nav.home_ned_m;
                            let Some(mut t) = self.target_of(&item, pos, home) else {
                                // Cannot happen for validated items; skip.
                                if let Some(r) = self.advance(core, &item, pos) {
                                    return Some(r);
                                }
                                continue;
                            };
                            match item.command {
                                cmd::NAV_LAND => t.z = pos.z,
                                cmd::NAV_TAKEOFF => {
                                    if !item.z.is_finite() {
                                        t.z = home.z - core.config.takeoff_alt_m;
                                    }
                                    if !item.has_latlon() {
                                        t.x = pos.x;
                                        t.y = pos.y;
                                    }
                                    self.taking_off = kind.is_aircraft();
                                    core.nav.takeoff_target_ned_m = t;
                                }
                                _ => {}
                            }
                            if !kind.is_aircraft() {
                                t.z = pos.z;
                            }
                            let yaw = match item.param(4) {
                                Some(d) if item.command == cmd::NAV_WAYPOINT => {
                                    Some(wrap_pi(d.to_radians()))
                                }
                                _ => {
                                    let d = t - pos;
                                    (d.xy().norm() > 2.0).then(|| d.y.atan2(d.x))
                                }
                            };
                            if let Some(y) = yaw {
                                core.nav.hold_yaw_rad = y;
                            }
                            core.nav.hold_pos_ned_m = t;
                            self.phase = Phase::Approach(t);
                        }
                        cmd::NAV_DELAY => {
                            let t = core.nav.hold_pos_ned_m;
                            let d = item.param(1).filter(|d| *d > 0.0).unwrap_or(0.0);
                            self.phase = Phase::Wait(t, core.time_s + d);
                        }
                        cmd::NAV_RETURN_TO_LAUNCH => {
                            self.reached(core, &item);
                            self.complete(core);
                            return Some(MissionRequest::ReturnToLaunch);
                        }
                        cmd::DO_CHANGE_SPEED => {
                            if let Some(v) = item.param(2).filter(|v| *v > 0.0) {
                                core.nav.cruise_speed_mps = Some(v);
                            }
                            if let Some(r) = self.advance(core, &item, pos) {
                                return Some(r);
                            }
                        }
                        cmd::DO_SET_HOME => {
                            let here = pos;
                            let home = core.nav.home_ned_m;
                            let new = if item.param(1).is_some_and(|p| p >= 0.5) {
                                Some(here)
                            } else if item.has_latlon() && item.is_global_frame() {
                                self.target_of(&item, here, home)
                            } else {
                                None
                            };
                            if let Some(n) = new {
                                core.nav.home_ned_m = Vector3::new(n.x, n.y, home.z);
                            }
                            if let Some(r) = self.advance(core, &item, pos) {
                                return Some(r);
                            }
                        }
                        cmd::DO_JUMP => {
                            let target = item.param(1).map(|t| t.round());
                            let repeat = item.param(2).map(|r| r.round()).unwrap_or(0.0);
                            let i = usize::from(self.current);
                            let done = self.jumps_done.get(i).copied().unwrap_or(0);
                            // A backward jump over no navigation item would
                            // loop without flying: it is passed instead.
                            let loops_flying = |t: usize| {
                                t > i || self.mission[t..i].iter().any(|m| m.command < NAV_LAST)
                            };
                            match target {
                                Some(t)
                                    if t >= 0.0
                                        && (t as usize) < self.mission.len()
                                        && loops_flying(t as usize)
                                        && (repeat < 0.0 || Real::from(done) < repeat) =>
                                {
                                    jumps += 1;
                                    if jumps > MAX_JUMPS_WITHOUT_NAV {
                                        core.text(
                                            Severity::Critical,
                                            "DO JUMP is cycling, giving up",
                                        );
                                        return self.finish(core, pos);
                                    }
                                    if let Some(j) = self.jumps_done.get_mut(i) {
                                        *j = j.saturating_add(1);
                                    }
                                    self.reached(core, &item);
                                    self.go_to(core, t as u16);
                                }
                                _ => {
                                    if let Some(r) = self.advance(core, &item, pos) {
                                        return Some(r);
                                    }
                                }
                            }
                        }
                        _ => {
                            // Unknown or unsupported DO items are skipped.
                            if let Some(r) = self.advance(core, &item, pos) {
                                return Some(r);
                            }
                        }
                    }
                }
                Phase::Approach(t) => {
                    if reached_nav {
                        return None;
                    }
                    let d = t - pos;
                    let radius = item
                        .param(2)
                        .filter(|r| *r > 0.0 && item.command == cmd::NAV_WAYPOINT)
                        .map_or(def_radius, |r| {
                            if kind.is_aircraft() && !hovers(kind) {
                                r.max(def_radius)
                            } else {
                                r
                            }
                        });
                    let vertical_ok = !kind.is_aircraft() || d.z.abs() < vert_radius;
                    let reached = match item.command {
                        cmd::NAV_TAKEOFF => !kind.is_aircraft() || d.z.abs() < 0.5,
                        _ => d.xy().norm() < radius && vertical_ok,
                    };
                    if !reached {
                        return None;
                    }
                    reached_nav = true;
                    jumps = 0;
                    self.taking_off = false;
                    match item.command {
                        cmd::NAV_LAND => {
                            self.reached(core, &item);
                            self.complete(core);
                            return Some(MissionRequest::Land);
                        }
                        cmd::NAV_WAYPOINT | cmd::NAV_LOITER_TIME | cmd::NAV_LOITER_UNLIM => {
                            self.reached(core, &item);
                            let wait = match item.command {
                                cmd::NAV_LOITER_UNLIM => Real::INFINITY,
                                _ => item.param(1).filter(|s| *s > 0.0).unwrap_or(0.0),
                            };
                            self.phase = Phase::Wait(t, core.time_s + wait);
                        }
                        cmd::NAV_LOITER_TURNS => {
                            self.reached(core, &item);
                            let turns = item.param(1).filter(|n| *n > 0.0).unwrap_or(1.0);
                            let r = item.param(3).map(Real::abs).unwrap_or(0.0).max(def_radius);
                            let v = core
                                .nav
                                .cruise_speed_mps
                                .unwrap_or(DEFAULT_LOITER_SPEED_MPS);
                            let wait = turns * std::f64::consts::TAU * r / v;
                            self.phase = if hovers(kind) {
                                // p3 > 0 clockwise, < 0 counter-clockwise.
                                let dir = if item.params[2] < 0.0 { -1.0 } else { 1.0 };
                                Phase::Orbit {
                                    center: t,
                                    radius_m: r,
                                    rate_radps: dir * v / r,
                                    start_s: core.time_s,
                                    until_s: core.time_s + wait,
                                }
                            } else {
                                // The body circles its hold point by itself.
                                Phase::Wait(t, core.time_s + wait)
                            };
                        }
                        _ => {
                            self.reached(core, &item);
                            self.phase = Phase::Wait(t, core.time_s);
                        }
                    }
                }
                Phase::Orbit {
                    center,
                    radius_m,
                    rate_radps,
                    start_s,
                    until_s,
                } => {
                    let now = core.time_s.min(until_s);
                    let a = rate_radps * (now - start_s);
                    let p = center + Vector3::new(radius_m * a.cos(), radius_m * a.sin(), 0.0);
                    core.nav.hold_pos_ned_m = p;
                    core.nav.hold_yaw_rad = wrap_pi(a + rate_radps.signum() * FRAC_PI_2);
                    if core.time_s + 1e-9 < until_s {
                        return None;
                    }
                    self.phase = Phase::Wait(p, core.time_s);
                }
                Phase::Wait(t, until) => {
                    core.nav.hold_pos_ned_m = t;
                    if core.time_s + 1e-9 < until {
                        return None;
                    }
                    if item.command == cmd::NAV_DELAY && until.is_finite() {
                        // A delay is done (not reached) when its time is up.
                        self.reached(core, &item);
                    }
                    if !item.autocontinue {
                        // Hold here until the current item is changed.
                        self.phase = Phase::Wait(t, Real::INFINITY);
                        return None;
                    }
                    if let Some(r) = self.next(core, pos) {
                        return Some(r);
                    }
                }
            }
        }
        None
    }

    fn reached(&mut self, core: &mut Core, item: &MissionItem) {
        core.events
            .push(Event::Mission(MissionEvent::ItemReached(item.seq)));
    }

    fn go_to(&mut self, core: &mut Core, seq: u16) {
        self.current = seq;
        self.phase = Phase::Start;
        core.events
            .push(Event::Mission(MissionEvent::CurrentChanged(seq)));
    }

    /// Completes a DO item and moves on.
    fn advance(
        &mut self,
        core: &mut Core,
        item: &MissionItem,
        pos: Vector3,
    ) -> Option<MissionRequest> {
        self.reached(core, item);
        self.next(core, pos)
    }

    /// Moves to the item after the current one, or finishes.
    fn next(&mut self, core: &mut Core, pos: Vector3) -> Option<MissionRequest> {
        let n = usize::from(self.current) + 1;
        if n >= self.mission.len() {
            self.current = (self.mission.len().max(1) - 1) as u16;
            return self.finish(core, pos);
        }
        self.go_to(core, n as u16);
        None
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

    /// Keeps the completed state while the agent stays in mission mode
    /// (ArduPilot holds at the last waypoint).
    pub(crate) fn is_complete(&self) -> bool {
        self.state == MissionState::Complete
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_rejects_nan_altitude_and_local_frames() {
        let mut it = MissionItem::new(0, cmd::NAV_WAYPOINT, 3, 473_977_420, 85_455_940, 10.0);
        assert_eq!(it.validate(), Ok(()));
        it.z = f32::NAN;
        assert_eq!(it.validate(), Err(ItemError::InvalidParam(7)));
        it.z = 10.0;
        it.frame = 1;
        assert_eq!(it.validate(), Err(ItemError::UnsupportedFrame));
        it.frame = 0;
        it.x = 950_000_000;
        assert_eq!(it.validate(), Err(ItemError::InvalidParam(5)));
        let speed = MissionItem {
            z: f32::NAN,
            ..MissionItem::new(1, cmd::DO_CHANGE_SPEED, 2, 0, 0, 0.0)
        };
        assert_eq!(speed.validate(), Ok(()));
    }
}
