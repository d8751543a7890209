//! Inbound handling: target filtering and the message dispatch. Commands
//! and their ACKs are in `commands`, stream rate requests in `streams`.

mod commands;
mod streams;

pub use commands::{
    COMMAND_RETRANSMIT_WINDOW_S, FORCE_DISARM_MAGIC, clears_mavlink_failure, decode_failure,
};
use streams::data_stream_ids;

use mavlink::MavHeader;

use super::{Endpoint, LinkSel};
use crate::link::dialect::*;
use crate::link::flavor::Flavor;
use crate::link::ids::{LinkIndex, reply_target};
use crate::link::mission::MissionProtocol;
use crate::link::setpoints;
use crate::vehicle::{Agent, Command, Outcome};

/// The NAK (FileNotFound) that answers every MAVFTP request, so that
/// MAVProxy falls back to the parameter protocol at once.
fn ftp_nak(f: &FILE_TRANSFER_PROTOCOL_DATA, header: &MavHeader) -> MavMessage {
    let p = &f.payload;
    let seq = u16::from_le_bytes([p[0], p[1]]).wrapping_add(1);
    let mut payload = [0u8; 251];
    payload[..2].copy_from_slice(&seq.to_le_bytes());
    payload[2] = p[2];
    payload[3] = 129; // NAK
    payload[4] = 1; // size
    payload[5] = p[3]; // the request's opcode
    payload[12] = 10; // MAV_FTP_ERR_FILENOTFOUND
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: reply_target(header).0,
        target_component: reply_target(header).1,
        payload,
    })
}

impl Endpoint {
    /// Handles one inbound message that arrived on link `link`, pushing
    /// replies to `out`.
    pub fn handle(
        &mut self,
        agent: &mut Agent,
        header: &MavHeader,
        msg: &MavMessage,
        link: LinkIndex,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) {
        if !self.is_for_us(msg) {
            self.stats.not_for_us += 1;
            return;
        }
        self.stats.handled += 1;
        let reply = LinkSel::Only(link);
        if self.params.handle(agent, header, msg, reply, out) {
            return;
        }
        match msg {
            MavMessage::COMMAND_LONG(c) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
                ];
                self.command(agent, header, c.command, p, None, reply, out);
            }
            MavMessage::COMMAND_INT(c) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z,
                ];
                self.command(
                    agent,
                    header,
                    c.command,
                    p,
                    Some((c.frame, c.x, c.y, c.z)),
                    reply,
                    out,
                );
            }
            MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA { current: 2, .. })
            | MavMessage::MISSION_ITEM(MISSION_ITEM_DATA { current: 2, .. })
                if self.flavor == Flavor::Ardupilot =>
            {
                MissionProtocol::guided_goto(agent, &self.frame, header, msg, reply, out);
            }
            MavMessage::MISSION_COUNT(_)
            | MavMessage::MISSION_ITEM_INT(_)
            | MavMessage::MISSION_ITEM(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_REQUEST(_)
            | MavMessage::MISSION_CLEAR_ALL(_)
            | MavMessage::MISSION_SET_CURRENT(_)
            | MavMessage::MISSION_ACK(_) => {
                self.mission
                    .handle(agent, &self.frame, header, msg, link, out);
            }
            _ => self.handle_other(agent, header, msg, reply, out),
        }
    }

    /// Setpoints, heartbeats, modes and the small request/answer messages.
    fn handle_other(
        &mut self,
        agent: &mut Agent,
        header: &MavHeader,
        msg: &MavMessage,
        reply: LinkSel,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) {
        match msg {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => {
                match setpoints::local_setpoint(sp, agent) {
                    Some(s) if agent.command(Command::Setpoint(s)) == Outcome::Accepted => {}
                    _ => self.stats.rejected_setpoints += 1,
                }
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(sp) => {
                match setpoints::global_setpoint(sp, &self.frame, agent.home_ned_m().z) {
                    Some(s) if agent.command(Command::Setpoint(s)) == Outcome::Accepted => {}
                    _ => self.stats.rejected_setpoints += 1,
                }
            }
            MavMessage::RC_CHANNELS_OVERRIDE(m) => self.rc_channels_override(agent, m),
            MavMessage::MANUAL_CONTROL(m) => match setpoints::manual_control(m) {
                Some(c) if agent.command(c) == Outcome::Accepted => {}
                _ => self.stats.rejected_setpoints += 1,
            },
            MavMessage::FOLLOW_TARGET(m) => match setpoints::follow_target(m, &self.frame) {
                Some(c) if agent.command(c) == Outcome::Accepted => {}
                _ => self.stats.rejected_setpoints += 1,
            },
            MavMessage::SET_ATTITUDE_TARGET(t) => match setpoints::attitude_target(t) {
                Some(t) if agent.command(Command::Attitude(t)) == Outcome::Accepted => {}
                _ => self.stats.rejected_setpoints += 1,
            },
            MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_GCS => {
                // Any ground station on either link keeps the data link up.
                agent.note_gcs_heartbeat();
            }
            MavMessage::PING(p) if p.target_system == 0 => {
                out.push((
                    reply,
                    MavMessage::PING(PING_DATA {
                        time_usec: p.time_usec,
                        seq: p.seq,
                        target_system: reply_target(header).0,
                        target_component: reply_target(header).1,
                    }),
                ));
            }
            MavMessage::SET_MODE(m) => {
                // No ACK for SET_MODE (as PX4); the HEARTBEAT shows the result.
                if let Some(mode) = self.flavor.decode_custom_mode(agent.kind(), m.custom_mode) {
                    self.set_mode(agent, mode, m.custom_mode);
                }
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => out.push((reply, ftp_nak(f, header))),
            MavMessage::REQUEST_DATA_STREAM(r) if self.flavor == Flavor::Ardupilot => {
                // ArduPilot stream groups; PX4 ignores this message.
                let ids = data_stream_ids(r.req_stream_id);
                let interval_s = if r.start_stop == 0 || r.req_message_rate == 0 {
                    -1.0
                } else {
                    1.0 / f64::from(r.req_message_rate)
                };
                let link = reply.link();
                for &id in ids {
                    self.set_stream(agent, link, id, interval_s);
                }
            }
            MavMessage::TERRAIN_CHECK(c)
                if (-900_000_000..=900_000_000).contains(&c.lat)
                    && (-1_800_000_000..=1_800_000_000).contains(&c.lon) =>
            {
                out.push((reply, self.terrain_report(agent, c.lat, c.lon)));
            }
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                out.push((
                    reply,
                    MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: (agent.time_s() * 1e9) as i64,
                        ts1: t.ts1,
                        target_system: reply_target(header).0,
                        target_component: reply_target(header).1,
                    }),
                ));
            }
            _ => {}
        }
    }

    /// RC_CHANNELS_OVERRIDE (PX4 `handle_message_rc_channels_override`,
    /// ArduPilot `handle_rc_channels_override`): channels 1–8 take their
    /// value unless it is UINT16_MAX (ignored) or 0 (released); 9–18 unless
    /// 0 or UINT16_MAX (ignored) or UINT16_MAX − 1 (released). The
    /// override holds for [`RC_OVERRIDE_TIME_S`](super::RC_OVERRIDE_TIME_S)
    /// after the last message; channels 1–4 are the sticks meanwhile.
    fn rc_channels_override(&mut self, agent: &Agent, m: &RC_CHANNELS_OVERRIDE_DATA) {
        let ch = [
            m.chan1_raw,
            m.chan2_raw,
            m.chan3_raw,
            m.chan4_raw,
            m.chan5_raw,
            m.chan6_raw,
            m.chan7_raw,
            m.chan8_raw,
            m.chan9_raw,
            m.chan10_raw,
            m.chan11_raw,
            m.chan12_raw,
            m.chan13_raw,
            m.chan14_raw,
            m.chan15_raw,
            m.chan16_raw,
            m.chan17_raw,
            m.chan18_raw,
        ];
        if !self.rc_override_active(agent) {
            self.rc_override.values = [None; 18];
        }
        let o = &mut self.rc_override;
        for (i, &v) in ch.iter().enumerate() {
            let (ignore, release) = if i < 8 {
                (v == u16::MAX, v == 0)
            } else {
                (v == 0 || v == u16::MAX, v == u16::MAX - 1)
            };
            if release {
                o.values[i] = None;
            } else if !ignore {
                o.values[i] = Some(v);
            }
        }
        o.time_s = Some(agent.time_s());
    }
}
