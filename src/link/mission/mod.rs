//! The MAVLink mission protocol of one vehicle: upload (MISSION_COUNT →
//! MISSION_REQUEST_INT per item → MISSION_ACK), download (MISSION_REQUEST_LIST
//! → MISSION_COUNT → MISSION_ITEM_INT, or MISSION_ITEM for the legacy
//! MISSION_REQUEST), clear, set current, start and progress
//! (MISSION_CURRENT, MISSION_ITEM_REACHED), for the mission, fence and
//! rally lists.
//!
//! The vehicle requests items with MISSION_REQUEST_INT: MAVSDK refuses the
//! legacy MISSION_REQUEST under PX4 and generic flavors. An ArduPilot
//! vehicle also asks with the legacy MISSION_REQUEST, as ArduPilot does
//! (`MissionItemProtocol::queued_request_send`), when a request goes
//! unanswered before the first item, and from then on with a client that
//! answered it (DroneKit answers nothing else). ArduPilot's mission list
//! always holds home as item 0 (`AP_Mission::read_cmd_from_storage`): its
//! count is at least 1 and item 0 downloads as the current home. An
//! out-of-range MISSION_SET_CURRENT is answered with MISSION_ACK
//! INVALID_SEQUENCE and no MISSION_CURRENT, because a MISSION_CURRENT with
//! another seq makes MAVSDK re-send the request in a tight loop.
//!
//! Items are decoded once, on arrival, by [`crate::link::mission_items`]
//! (degE7 in the `_INT` messages kept as is, the float degrees of the legacy
//! messages converted to and from degE7); downloads give back the wire item
//! each stored item keeps.
//!
//! Split by direction: `upload` (MISSION_COUNT, the item requests and
//! their retries, the items stored), `download` (the list count and the
//! items given back); here the protocol state, clear, set current, start
//! and progress.

// MISSION_ITEM, MISSION_REQUEST and MISSION_SET_CURRENT are deprecated in
// common.xml but pymavlink (`waypoint_request_send`), MAVProxy and MAVSDK
// still send them, so the vehicle must answer them.
#![allow(deprecated)]

mod download;
mod upload;

use download::list_count;
use mavlink::MavHeader;
use upload::request;

use crate::env::geodesy::LocalFrame;
use crate::link::LinkSel;
use crate::link::dialect::*;
use crate::link::ids::{LinkIndex, reply_target};
use crate::link::mission_items::{
    item_from_float, item_from_int, item_to_float, item_to_int, mav_type_of, mission_type_of,
};
use crate::math::Real;
use crate::vehicle::mission::{MissionItem, MissionType};
use crate::vehicle::{Agent, MissionEvent, MissionState as VState, Outcome};

/// The longest the vehicle waits for an item before requesting it again,
/// s of simulated time (before the link's round trip is measured, and on
/// slow links).
pub const REQUEST_TIMEOUT_S: Real = 1.0;

/// The shortest wait before an item is requested again, s. Between the two,
/// the wait is [`RETRY_RTT_FACTOR`] times the round trip measured in this
/// upload (request sent to item received) plus [`RETRY_MARGIN_S`], so that
/// a lost request or item is asked for again soon after its answer should
/// have come: clients time out themselves (MAVSDK after 0.5 s, five times
/// per item) and a slow re-request would use up their retries.
pub const MIN_REQUEST_RETRY_S: Real = 0.25;

/// See [`MIN_REQUEST_RETRY_S`].
pub const RETRY_RTT_FACTOR: Real = 1.25;

/// See [`MIN_REQUEST_RETRY_S`], s.
pub const RETRY_MARGIN_S: Real = 0.05;

/// An upload that makes no progress (no new item) for this long is given
/// up with MISSION_ACK OPERATION_CANCELLED, s (PX4's mission protocol
/// timeout is 5 s too).
pub const UPLOAD_TIMEOUT_S: Real = 5.0;

/// The most items a list may hold.
pub const MAX_ITEMS: u16 = 2000;

/// An upload in progress.
#[derive(Debug, Clone)]
struct Upload {
    kind: MissionType,
    count: u16,
    items: Vec<MissionItem>,
    link: LinkIndex,
    peer_sys: u8,
    peer_comp: u8,
    last_request_s: Real,
    /// When the last new item arrived (or the count), s.
    last_progress_s: Real,
    /// The wait before a re-request, s (from the measured round trip).
    retry_s: Real,
    /// Requests go as legacy MISSION_REQUEST (ArduPilot, for a client that
    /// answers no MISSION_REQUEST_INT).
    legacy: bool,
}

impl Upload {
    /// The wait before a re-request after a round trip of `rtt_s`.
    fn retry_after(rtt_s: Real) -> Real {
        (RETRY_RTT_FACTOR * rtt_s + RETRY_MARGIN_S).clamp(MIN_REQUEST_RETRY_S, REQUEST_TIMEOUT_S)
    }
}

/// Counters of the mission protocol.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MissionStats {
    /// Uploads completed and accepted.
    pub uploads_accepted: u64,
    /// Uploads refused (invalid item) or given up (timeout).
    pub uploads_failed: u64,
    /// Items requested again after a timeout.
    pub re_requests: u64,
}

/// The mission protocol state of one vehicle.
#[derive(Debug, Clone, Default)]
pub struct MissionProtocol {
    upload: Option<Upload>,
    /// The last finished upload (type, count, peer), to answer a repeated
    /// last item whose ACK was lost.
    last_upload: Option<(MissionType, u16, u8, u8)>,
    /// The last MISSION_CURRENT announced (seq, total, state).
    last_current: Option<(u16, u16, VState)>,
    /// Counters.
    pub stats: MissionStats,
    /// ArduPilot's protocol: requests fall back to MISSION_REQUEST, and
    /// the mission list holds home as item 0.
    pub ardupilot: bool,
    /// Peers (system, component) that answered legacy MISSION_REQUESTs or
    /// downloaded with them: their uploads are requested that way.
    legacy_peers: Vec<(u8, u8)>,
}

fn ack(to_sys: u8, to_comp: u8, kind: MavMissionType, result: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to_sys,
        target_component: to_comp,
        mavtype: result,
        mission_type: kind,
        opaque_id: 0,
    })
}

/// True when the list of `kind` holds home as item 0 (ArduPilot's mission).
fn home_item(agent: &Agent, kind: MissionType) -> bool {
    kind == MissionType::Mission && agent.mission().config.home_item
}

/// The number of items a client counts in the list of `kind`: ArduPilot's
/// mission has home as item 0 even when empty.
fn item_count(agent: &Agent, kind: MissionType) -> u16 {
    let n = agent.mission().items(kind).len() as u16;
    if home_item(agent, kind) { n.max(1) } else { n }
}

impl MissionProtocol {
    /// The protocol of a vehicle of `flavor` (ArduPilot's request fallback
    /// and home item).
    pub fn for_flavor(flavor: crate::link::Flavor) -> Self {
        Self {
            ardupilot: flavor == crate::link::Flavor::Ardupilot,
            ..Self::default()
        }
    }

    /// Handles a mission message that arrived on `link` from `header`'s
    /// sender; replies go to `out` on that link. Returns false for messages
    /// that are not part of the mission protocol.
    pub fn handle(
        &mut self,
        agent: &mut Agent,
        frame: &LocalFrame,
        header: &MavHeader,
        msg: &MavMessage,
        link: LinkIndex,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) -> bool {
        let reply = LinkSel::Only(link);
        let (from_sys, from_comp) = reply_target(header);
        match msg {
            MavMessage::MISSION_COUNT(c) => {
                self.on_count(agent, header, c, link, out);
            }
            MavMessage::MISSION_ITEM_INT(m) => {
                let it = item_from_int(m);
                self.on_item(agent, frame, header, m.mission_type, Ok(it), link, out);
            }
            MavMessage::MISSION_ITEM(m) => {
                if self.upload.as_ref().is_some_and(|u| u.legacy) {
                    self.note_legacy_peer(from_sys, from_comp);
                }
                let it = item_from_float(m).map_err(|e| (m.seq, e));
                self.on_item(agent, frame, header, m.mission_type, it, link, out);
            }
            MavMessage::MISSION_REQUEST_LIST(r) => {
                out.push((
                    reply,
                    list_count(agent, from_sys, from_comp, r.mission_type),
                ));
            }
            MavMessage::MISSION_REQUEST_INT(r) => {
                let m = self
                    .download_item(agent, frame, r.mission_type, r.seq)
                    .and_then(|(w, kind, current)| item_to_int(&w, kind, current, header))
                    .map(MavMessage::MISSION_ITEM_INT);
                self.answer_download(m, header, r.mission_type, reply, out);
            }
            MavMessage::MISSION_REQUEST(r) => {
                self.note_legacy_peer(from_sys, from_comp);
                let m = self
                    .download_item(agent, frame, r.mission_type, r.seq)
                    .and_then(|(w, kind, current)| item_to_float(&w, kind, current, header))
                    .map(MavMessage::MISSION_ITEM);
                self.answer_download(m, header, r.mission_type, reply, out);
            }
            MavMessage::MISSION_CLEAR_ALL(c) => {
                let result = self.clear_all(agent, c.mission_type);
                out.push((reply, ack(from_sys, from_comp, c.mission_type, result)));
            }
            MavMessage::MISSION_SET_CURRENT(s) => {
                if agent.set_mission_current(s.seq).is_ok() {
                    out.push((reply, self.current_message(agent)));
                } else {
                    out.push((
                        reply,
                        ack(
                            from_sys,
                            from_comp,
                            MavMissionType::MAV_MISSION_TYPE_MISSION,
                            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                        ),
                    ));
                }
            }
            // The GCS's final ACK of a download, and partial lists (not
            // supported; ignored like unknown messages).
            MavMessage::MISSION_ACK(_)
            | MavMessage::MISSION_REQUEST_PARTIAL_LIST(_)
            | MavMessage::MISSION_WRITE_PARTIAL_LIST(_) => {}
            _ => return false,
        }
        true
    }

    /// MISSION_CLEAR_ALL of one list or all: clears the lists and an
    /// upload in progress to them.
    fn clear_all(&mut self, agent: &mut Agent, t: MavMissionType) -> MavMissionResult {
        let result = match t {
            MavMissionType::MAV_MISSION_TYPE_ALL => {
                MissionType::ALL
                    .iter()
                    .for_each(|k| agent.clear_mission_items(*k));
                MavMissionResult::MAV_MISSION_ACCEPTED
            }
            t => match mission_type_of(t) {
                Some(k) => {
                    agent.clear_mission_items(k);
                    MavMissionResult::MAV_MISSION_ACCEPTED
                }
                None => MavMissionResult::MAV_MISSION_UNSUPPORTED,
            },
        };
        if self.upload.as_ref().is_some_and(|u| {
            t == MavMissionType::MAV_MISSION_TYPE_ALL || mission_type_of(t) == Some(u.kind)
        }) {
            self.upload = None;
        }
        result
    }

    /// MAV_CMD_DO_SET_MISSION_CURRENT (224): p1 = seq. In range: ACCEPTED and
    /// a MISSION_CURRENT with that seq in `extra`; out of range: DENIED and
    /// no MISSION_CURRENT.
    pub fn set_current_command(
        &mut self,
        agent: &mut Agent,
        p1: f32,
        extra: &mut Vec<MavMessage>,
    ) -> Outcome {
        if !p1.is_finite() || p1 < 0.0 || p1 > f32::from(u16::MAX) {
            return Outcome::Denied;
        }
        match agent.set_mission_current(p1.round() as u16) {
            Ok(()) => {
                extra.push(self.current_message(agent));
                Outcome::Accepted
            }
            Err(_) => Outcome::Denied,
        }
    }

    /// MAV_CMD_MISSION_START (300): p1 = first item (0 or NaN: from the
    /// current one). Enters mission mode.
    pub fn start_command(&mut self, agent: &mut Agent, p1: f32) -> Outcome {
        if !agent.mission().is_valid() {
            return Outcome::TemporarilyRejected;
        }
        if p1.is_finite() && p1 >= 1.0 && agent.set_mission_current(p1.round() as u16).is_err() {
            return Outcome::Denied;
        }
        agent.start_mission()
    }

    /// MISSION_CURRENT of the agent now; remembered as announced.
    pub fn current_message(&mut self, agent: &Agent) -> MavMessage {
        let m = agent.mission();
        self.last_current = Some((m.current(), m.total(), m.state()));
        Self::mission_current(agent)
    }

    /// MISSION_CURRENT of the agent now (the 1 Hz stream).
    pub fn mission_current(agent: &Agent) -> MavMessage {
        let m = agent.mission();
        let state = m.state();
        let key = (m.current(), m.total(), state);
        MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: key.0,
            total: key.1,
            mission_state: match state {
                VState::NoMission => MissionState::MISSION_STATE_NO_MISSION,
                VState::NotStarted => MissionState::MISSION_STATE_NOT_STARTED,
                VState::Active => MissionState::MISSION_STATE_ACTIVE,
                VState::Paused => MissionState::MISSION_STATE_PAUSED,
                VState::Complete => MissionState::MISSION_STATE_COMPLETE,
            },
            // 1: in mission mode, 2: suspended (another mode).
            mission_mode: if agent.mode() == crate::vehicle::FlightMode::Mission {
                1
            } else {
                2
            },
            mission_id: 0,
            fence_id: 0,
            rally_points_id: 0,
        })
    }

    /// Announces an executor event (MISSION_ITEM_REACHED on every link).
    pub fn on_event(&mut self, ev: MissionEvent, out: &mut Vec<(LinkSel, MavMessage)>) {
        if let MissionEvent::ItemReached(seq) = ev {
            out.push((
                LinkSel::Both,
                MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq }),
            ));
        }
    }

    /// Per-step work: a MISSION_CURRENT when the progress changed since the
    /// last one announced, and item re-requests after a timeout.
    pub fn tick(&mut self, agent: &Agent, out: &mut Vec<(LinkSel, MavMessage)>) {
        let m = agent.mission();
        let key = (m.current(), m.total(), m.state());
        if self.last_current != Some(key) {
            out.push((LinkSel::Both, self.current_message(agent)));
        }
        let now = agent.time_s();
        let Some(u) = self.upload.as_mut() else {
            return;
        };
        if now - u.last_request_s < u.retry_s {
            return;
        }
        let reply = LinkSel::Only(u.link);
        if now - u.last_progress_s >= UPLOAD_TIMEOUT_S {
            out.push((
                reply,
                ack(
                    u.peer_sys,
                    u.peer_comp,
                    mav_type_of(u.kind),
                    MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                ),
            ));
            self.upload = None;
            self.stats.uploads_failed += 1;
            return;
        }
        u.last_request_s = now;
        self.stats.re_requests += 1;
        if self.ardupilot && u.items.is_empty() {
            // No answer yet: ask the other way too (a client such as
            // DroneKit answers only the legacy MISSION_REQUEST).
            u.legacy = !u.legacy;
        }
        let seq = u.items.len() as u16;
        out.push((reply, request(u, seq)));
    }

    /// True while an upload is in progress.
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }
}
