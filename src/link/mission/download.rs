//! Mission download: the list's count, each item as the wire item it was
//! stored with (ArduPilot's item 0 the current home), and the clients
//! that asked with the legacy MISSION_REQUEST.

use super::{MissionProtocol, ack, home_item, item_count};
use mavlink::MavHeader;

use crate::env::geodesy::LocalFrame;
use crate::link::LinkSel;
use crate::link::dialect::*;
use crate::link::ids::reply_target;
use crate::link::mission_items::{WireItem, mission_type_of, wire_of};
use crate::math::Real;
use crate::vehicle::Agent;
use crate::vehicle::mission::MissionType;

/// The most peers remembered as speaking the legacy MISSION_REQUEST.
const MAX_LEGACY_PEERS: usize = 16;

/// The answer to MISSION_REQUEST_LIST: MISSION_COUNT of the list, or
/// UNSUPPORTED for a type that is not a list.
pub(super) fn list_count(agent: &Agent, to_sys: u8, to_comp: u8, t: MavMissionType) -> MavMessage {
    match mission_type_of(t) {
        Some(kind) => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: item_count(agent, kind),
            target_system: to_sys,
            target_component: to_comp,
            mission_type: t,
            opaque_id: 0,
        }),
        None => ack(
            to_sys,
            to_comp,
            t,
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
        ),
    }
}

/// ArduPilot's home item: a NAV_WAYPOINT at home, altitude above mean sea
/// level (AP_Mission reads item 0 as `AP::ahrs().get_home()`).
fn home_wire(agent: &Agent, frame: &LocalFrame) -> WireItem {
    let g = frame.to_geo(&agent.home_ned_m());
    let e7 = |v: Real| (v * 1e7).round() as i32;
    WireItem::new(
        0,
        crate::link::mission_items::cmd::NAV_WAYPOINT,
        crate::link::mission_items::frame::GLOBAL,
        e7(g.lat_deg),
        e7(g.lon_deg),
        g.alt_msl_m as f32,
    )
}

impl MissionProtocol {
    /// The wire item `seq` of the list `mission_type` asks for, its list
    /// and whether it is the current item (ArduPilot's item 0: home).
    pub(super) fn download_item(
        &self,
        agent: &Agent,
        frame: &LocalFrame,
        mission_type: MavMissionType,
        seq: u16,
    ) -> Option<(WireItem, MissionType, bool)> {
        let kind = mission_type_of(mission_type)?;
        let current = kind == MissionType::Mission && agent.mission().current() == seq;
        if seq == 0 && home_item(agent, kind) {
            return Some((home_wire(agent, frame), kind, current));
        }
        let it = agent.mission().items(kind).get(usize::from(seq))?;
        Some((wire_of(it), kind, current))
    }

    /// Remembers a peer that speaks the legacy MISSION_REQUEST.
    pub(super) fn note_legacy_peer(&mut self, sys: u8, comp: u8) {
        if self.ardupilot && !self.legacy_peers.contains(&(sys, comp)) {
            if self.legacy_peers.len() >= MAX_LEGACY_PEERS {
                self.legacy_peers.remove(0);
            }
            self.legacy_peers.push((sys, comp));
        }
    }

    pub(super) fn answer_download(
        &self,
        m: Option<MavMessage>,
        header: &MavHeader,
        mission_type: MavMissionType,
        reply: LinkSel,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) {
        out.push((
            reply,
            m.unwrap_or_else(|| {
                let (sys, comp) = reply_target(header);
                ack(
                    sys,
                    comp,
                    mission_type,
                    MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                )
            }),
        ));
    }
}
