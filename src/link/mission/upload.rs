//! Mission upload: MISSION_COUNT opens it, the vehicle requests each item
//! (MISSION_REQUEST_INT, or the legacy MISSION_REQUEST for a client that
//! answers only that), checks and stores what comes, and acknowledges the
//! whole list; a MISSION_ITEM with `current` 2 is a guided goto.

use super::{MAX_ITEMS, MissionProtocol, REQUEST_TIMEOUT_S, RETRY_RTT_FACTOR, Upload, ack};
use mavlink::MavHeader;

use crate::env::geodesy::LocalFrame;
use crate::link::LinkSel;
use crate::link::dialect::*;
use crate::link::ids::{LinkIndex, reply_target};
use crate::link::mission_items::{
    DecodeError, WireItem, item_from_float, item_from_int, mav_type_of, mission_type_of,
};
use crate::vehicle::{Agent, Command, FlightMode, Outcome};

pub(super) fn request(u: &Upload, seq: u16) -> MavMessage {
    if u.legacy {
        return MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq,
            target_system: u.peer_sys,
            target_component: u.peer_comp,
            mission_type: mav_type_of(u.kind),
        });
    }
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: u.peer_sys,
        target_component: u.peer_comp,
        mission_type: mav_type_of(u.kind),
    })
}

impl MissionProtocol {
    pub(super) fn on_count(
        &mut self,
        agent: &mut Agent,
        header: &MavHeader,
        c: &MISSION_COUNT_DATA,
        link: LinkIndex,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) {
        let reply = LinkSel::Only(link);
        let (from_sys, from_comp) = reply_target(header);
        let Some(kind) = mission_type_of(c.mission_type) else {
            out.push((
                reply,
                ack(
                    from_sys,
                    from_comp,
                    c.mission_type,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                ),
            ));
            return;
        };
        if c.count > MAX_ITEMS {
            out.push((
                reply,
                ack(
                    from_sys,
                    from_comp,
                    c.mission_type,
                    MavMissionResult::MAV_MISSION_NO_SPACE,
                ),
            ));
            return;
        }
        if c.count == 0 {
            self.upload = None;
            agent.clear_mission_items(kind);
            self.last_upload = Some((kind, 0, from_sys, from_comp));
            self.stats.uploads_accepted += 1;
            out.push((
                reply,
                ack(
                    from_sys,
                    from_comp,
                    c.mission_type,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                ),
            ));
            return;
        }
        // A new (or repeated) count restarts the transfer.
        let u = Upload {
            kind,
            count: c.count,
            items: Vec::with_capacity(usize::from(c.count)),
            link,
            peer_sys: from_sys,
            peer_comp: from_comp,
            last_request_s: agent.time_s(),
            last_progress_s: agent.time_s(),
            retry_s: REQUEST_TIMEOUT_S,
            legacy: self.ardupilot && self.legacy_peers.contains(&(from_sys, from_comp)),
        };
        out.push((reply, request(&u, 0)));
        self.upload = Some(u);
    }

    /// A guided go-to: a MISSION_ITEM_INT or MISSION_ITEM with current = 2
    /// (ArduPilot's "guided mode waypoint", not part of the mission). As
    /// ArduCopter: flown in GUIDED (a takeoff under way becomes GUIDED),
    /// answered with MISSION_ACK ACCEPTED, or ERROR in another mode or for a
    /// position it cannot use.
    pub fn guided_goto(
        agent: &mut Agent,
        frame: &LocalFrame,
        header: &MavHeader,
        msg: &MavMessage,
        reply: LinkSel,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) {
        let (from_sys, from_comp) = reply_target(header);
        let (item, mission_type) = match msg {
            MavMessage::MISSION_ITEM_INT(m) => (Ok(item_from_int(m)), m.mission_type),
            MavMessage::MISSION_ITEM(m) => (item_from_float(m), m.mission_type),
            _ => return,
        };
        let sp = item.ok().filter(|it| it.has_position()).and_then(|it| {
            let f = <MavFrame as num_traits::FromPrimitive>::from_u8(it.frame)?;
            crate::link::setpoints::guided_goto(f, it.x, it.y, it.z, frame, agent.home_ned_m().z)
        });
        let mode = agent.mode();
        let guided = matches!(mode, FlightMode::Guided | FlightMode::Takeoff);
        let result = match sp {
            Some(sp) if guided && agent.command(Command::Setpoint(sp)) == Outcome::Accepted => {
                if mode == FlightMode::Takeoff {
                    agent.command(Command::SetMode(FlightMode::Guided));
                }
                MavMissionResult::MAV_MISSION_ACCEPTED
            }
            _ => MavMissionResult::MAV_MISSION_ERROR,
        };
        out.push((reply, ack(from_sys, from_comp, mission_type, result)));
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn on_item(
        &mut self,
        agent: &mut Agent,
        frame: &LocalFrame,
        header: &MavHeader,
        mission_type: MavMissionType,
        item: Result<WireItem, (u16, DecodeError)>,
        link: LinkIndex,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) {
        let reply = LinkSel::Only(link);
        let (from_sys, from_comp) = reply_target(header);
        let seq = match &item {
            Ok(i) => i.seq,
            Err((s, _)) => *s,
        };
        let Some(u) = self.upload.as_mut() else {
            // The last item again: our ACK was lost, so ACK again.
            if let Some((k, n, s, c)) = self.last_upload
                && n > 0
                && seq == n - 1
                && s == from_sys
                && c == from_comp
                && mission_type_of(mission_type) == Some(k)
            {
                out.push((
                    reply,
                    ack(
                        from_sys,
                        from_comp,
                        mission_type,
                        MavMissionResult::MAV_MISSION_ACCEPTED,
                    ),
                ));
            }
            return;
        };
        if u.peer_sys != from_sys
            || u.peer_comp != from_comp
            || mission_type_of(mission_type) != Some(u.kind)
        {
            return;
        }
        let expected = u.items.len() as u16;
        if seq + 1 == expected {
            // The previous item again: the client missed our request for
            // the next one (a lossy link, its own timeout), so request it
            // again now, unless our last request may still be on its way.
            let now = agent.time_s();
            if now - u.last_request_s >= u.retry_s / RETRY_RTT_FACTOR {
                out.push((reply, request(u, expected)));
                u.last_request_s = now;
            }
            return;
        }
        if seq < expected {
            return; // an older duplicate of an item we have
        }
        if seq > expected {
            out.push((reply, request(u, expected)));
            u.last_request_s = agent.time_s();
            return;
        }
        match item.map_err(|(_, e)| e).and_then(|it| it.decode()) {
            Err(e) => {
                out.push((reply, ack(from_sys, from_comp, mission_type, e.result())));
                self.upload = None;
                self.stats.uploads_failed += 1;
            }
            Ok(it) => {
                u.items.push(it);
                let now = agent.time_s();
                u.retry_s = Upload::retry_after(now - u.last_request_s);
                u.last_request_s = now;
                u.last_progress_s = now;
                if u.items.len() < usize::from(u.count) {
                    let next = u.items.len() as u16;
                    out.push((reply, request(u, next)));
                    return;
                }
                let Some(u) = self.upload.take() else {
                    return;
                };
                let r = self.store(agent, frame, u, from_sys, from_comp);
                out.push((reply, ack(from_sys, from_comp, mission_type, r)));
            }
        }
    }

    /// Stores a completed upload; its MAV_MISSION_RESULT.
    pub(super) fn store(
        &mut self,
        agent: &mut Agent,
        frame: &LocalFrame,
        u: Upload,
        from_sys: u8,
        from_comp: u8,
    ) -> MavMissionResult {
        match agent.set_mission_items(u.kind, u.items, frame) {
            Ok(()) => {
                self.last_upload = Some((u.kind, u.count, from_sys, from_comp));
                self.stats.uploads_accepted += 1;
                MavMissionResult::MAV_MISSION_ACCEPTED
            }
            Err((_, e)) => {
                self.stats.uploads_failed += 1;
                DecodeError::from(e).result()
            }
        }
    }
}
