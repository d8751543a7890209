//! What the runner copies out of the world for a live viewer: a few
//! numbers per vehicle ([`ViewFrame`]), the static geometry
//! ([`ViewWorld`]) and the uploaded plans ([`ViewPlan`]). The encoding
//! for the page is `crate::view`'s, off the run loop.

use crate::link::ids::SystemId;
use serde::Serialize;

use crate::sim::control::ClockState;

/// State byte: armed.
pub const FLAG_ARMED: u8 = 1;
/// State byte: in the air (not landed).
pub const FLAG_IN_AIR: u8 = 2;
/// State byte: a failsafe is active (data link lost, fence breached).
pub const FLAG_FAILSAFE: u8 = 4;
/// State byte: crashed (stopped).
pub const FLAG_CRASHED: u8 = 8;

/// Link byte: the GCS data link is declared lost (no GCS HEARTBEAT for the
/// data-link loss timeout).
pub const LINK_LOST: u8 = 1;
/// Link byte: the MAVLink link is cut (an injected `mavlink_signal` fault,
/// or a cut impairment).
pub const LINK_CUT: u8 = 2;
/// Link byte: a link impairment (loss, latency, outages…) is set.
pub const LINK_IMPAIRED: u8 = 4;

/// Flight mode names by the index in the state byte's high nibble, as
/// `GET /vehicles` spells them.
pub const MODE_NAMES: [&str; 12] = [
    "manual",
    "stabilized",
    "althold",
    "poshold",
    "guided",
    "mission",
    "takeoff",
    "land",
    "returntolaunch",
    "hold",
    "orbit",
    "follow",
];

/// One vehicle in a frame (single precision: the page draws pixels).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ViewRow {
    /// Position, NED from home, m.
    pub pos_ned_m: [f32; 3],
    /// Heading, degrees from north.
    pub yaw_deg: f32,
    /// Ground speed, m/s.
    pub speed_mps: f32,
    /// [`FLAG_ARMED`] | [`FLAG_IN_AIR`] | [`FLAG_FAILSAFE`] | [`FLAG_CRASHED`].
    pub flags: u8,
    /// Index into [`MODE_NAMES`].
    pub mode: u8,
    /// Remaining battery, percent, as the battery monitor reads it.
    pub battery_pct: Option<f32>,
    /// The ground (terrain, or home's height) under the vehicle, m above
    /// home: the height above ground is `-pos_ned_m[2] - ground_up_m`.
    pub ground_up_m: f32,
    /// [`LINK_LOST`] | [`LINK_CUT`] | [`LINK_IMPAIRED`].
    pub link: u8,
    /// The mission item being flown (its sequence number).
    pub mission_current: u16,
    /// The mission's items (0: no mission), as `mission_uploaded` counts
    /// them.
    pub mission_items: u16,
    /// The mission's state: 0 none, 1 not started, 2 being flown, 3
    /// paused, 4 complete.
    pub mission_state: u8,
}

/// A vehicle's identity, sent with key frames.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ViewMeta {
    /// Stable vehicle ID.
    pub id: u32,
    /// MAVLink network.
    pub network: usize,
    /// MAVLink system ID.
    pub sysid: SystemId,
    /// `multirotor`, `plane`, `rover` or `boat`.
    pub kind: &'static str,
    /// Airframe name.
    pub airframe: String,
    /// `px4` or `ardupilot`.
    pub flavor: String,
    /// GCS link: local address.
    pub gcs: String,
    /// API link: local address.
    pub api: String,
}

/// What the runner copies out for one viewer frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewFrame {
    /// The clock.
    pub clock: ClockState,
    /// Fleet generation: changes whenever vehicles are added, removed or
    /// reset.
    pub fleet_gen: u64,
    /// The fleet's identities, when the asker's generation was not this
    /// one.
    pub meta: Option<Vec<ViewMeta>>,
    /// One row per vehicle, in fleet order.
    pub rows: Vec<ViewRow>,
    /// Active position targets: (row, NED m).
    pub targets: Vec<(u32, [f32; 3])>,
    /// The faults of the vehicles that have any: (row, faults).
    pub faults: Vec<(u32, crate::vehicle::faults::Faults)>,
}

/// What [`rows_of`] copies: the rows, the active position targets and the
/// faults (both only for the vehicles that have one).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ViewRows {
    /// One row per vehicle, in fleet order.
    pub rows: Vec<ViewRow>,
    /// Active position targets of the armed vehicles: (row, NED m).
    pub targets: Vec<(u32, [f32; 3])>,
    /// The faults of the vehicles that have any: (row, faults).
    pub faults: Vec<(u32, crate::vehicle::faults::Faults)>,
}

/// The world's static geometry for the map (`GET /view/world`).
#[derive(Debug, Clone)]
pub struct ViewWorld {
    /// Home: the world frame's origin.
    pub origin: crate::env::geodesy::GeoPoint,
    /// Where the vehicles' own local frames start (`[spawn] local_origin`).
    pub local_origin: crate::vehicle::LocalOrigin,
    /// Terrain, water, obstacles.
    pub env: std::sync::Arc<crate::env::Environment>,
}

/// A vehicle's uploaded mission and fence (`GET /view/plans`).
#[derive(Debug, Clone, PartialEq)]
pub struct ViewPlan {
    /// Stable vehicle ID.
    pub id: u32,
    /// The mission's item positions, NED m (items without one skipped).
    pub waypoints_ned_m: Vec<[f32; 3]>,
    /// The index of the mission item being flown.
    pub current: u16,
    /// The fence in force.
    pub fence: crate::env::fence::Fence,
}

/// The rows of every vehicle of `world`, in fleet order, the active
/// position targets of the armed ones and the faults of those that have
/// any: what the runner copies for a frame (a few loads and a
/// quaternion-to-yaw per vehicle). Only a viewer's frame request calls it:
/// without a viewer it costs nothing.
pub fn rows_of(world: &crate::world::World) -> ViewRows {
    use crate::vehicle::LandedState;
    use crate::vehicle::mission::{MissionState, MissionType};
    let mut targets = Vec::new();
    let mut faults = Vec::new();
    let rows = world
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let (p, v) = (a.pos_ned_m(), a.vel_ned_mps());
            let (_, _, yaw) = a.attitude().euler_angles();
            let mut flags = 0;
            if a.armed() {
                flags |= FLAG_ARMED;
            }
            if a.landed_state() != LandedState::OnGround {
                flags |= FLAG_IN_AIR;
            }
            if a.datalink_lost() || a.fence_breach().is_some() {
                flags |= FLAG_FAILSAFE;
            }
            if a.crashed() {
                flags |= FLAG_CRASHED;
            }
            if let Some(t) = a.position_target().filter(|_| a.armed()) {
                targets.push((i as u32, [t.x as f32, t.y as f32, t.z as f32]));
            }
            let f = a.faults();
            if !f.is_clear() {
                faults.push((i as u32, *f));
            }
            let mut link = 0;
            if a.datalink_lost() {
                link |= LINK_LOST;
            }
            if f.mavlink_lost {
                link |= LINK_CUT;
            }
            let mission = a.mission();
            ViewRow {
                pos_ned_m: [p.x as f32, p.y as f32, p.z as f32],
                yaw_deg: yaw.to_degrees() as f32,
                speed_mps: v.xy().norm() as f32,
                flags,
                mode: mode_index(a.mode()),
                battery_pct: Some((a.battery_reading().remaining * 100.0) as f32),
                ground_up_m: -a.ground_down_m() as f32,
                link,
                mission_current: mission.current(),
                mission_items: u16::try_from(mission.items(MissionType::Mission).len())
                    .unwrap_or(u16::MAX),
                mission_state: match mission.state() {
                    MissionState::NoMission => 0,
                    MissionState::NotStarted => 1,
                    MissionState::Active => 2,
                    MissionState::Paused => 3,
                    MissionState::Complete => 4,
                },
            }
        })
        .collect();
    ViewRows {
        rows,
        targets,
        faults,
    }
}

/// The index of `m` in [`MODE_NAMES`].
pub fn mode_index(m: crate::vehicle::FlightMode) -> u8 {
    use crate::vehicle::FlightMode;
    match m {
        FlightMode::Manual => 0,
        FlightMode::Stabilized => 1,
        FlightMode::AltHold => 2,
        FlightMode::PosHold => 3,
        FlightMode::Guided => 4,
        FlightMode::Mission => 5,
        FlightMode::Takeoff => 6,
        FlightMode::Land => 7,
        FlightMode::ReturnToLaunch => 8,
        FlightMode::Hold => 9,
        FlightMode::Orbit => 10,
        FlightMode::Follow => 11,
    }
}

#[cfg(test)]
mod tests {
    use super::{MODE_NAMES, mode_index};
    use crate::vehicle::FlightMode;

    #[test]
    fn mode_names_match_the_vehicle_list() {
        use FlightMode::*;
        for m in [
            Manual,
            Stabilized,
            AltHold,
            PosHold,
            Guided,
            Mission,
            Takeoff,
            Land,
            ReturnToLaunch,
            Hold,
            Orbit,
            Follow,
        ] {
            let name = format!("{m:?}").to_lowercase();
            assert_eq!(MODE_NAMES[mode_index(m) as usize], name);
        }
    }
}
