//! The MAVLink face of one vehicle: target filtering, commands and their
//! ACKs, setpoints, and telemetry streams scheduled in simulated time. No
//! sockets here: messages in, messages out.

// PING, GET_HOME_POSITION, REQUEST_AUTOPILOT_CAPABILITIES and the BODY_NED
// frames are deprecated in common.xml but still sent by MAVSDK, MAVProxy
// and pymavlink, so the vehicle must answer them.
#![allow(deprecated)]

use mavlink::MavHeader;

use crate::env::geodesy::LocalFrame;
use crate::link::AUTOPILOT_COMPID;
use crate::link::dialect::*;
use crate::link::flavor::Flavor;
use crate::link::mission::MissionProtocol;
use crate::link::params::ParamServer;
use crate::link::setpoints::{self, SpeedRequest};
use crate::math::{Real, Vector3, wrap_pi};
use crate::vehicle::{
    Agent, Command, Event, FlightMode, LandedState, Outcome, Setpoint, Severity, VehicleKind,
};

/// Which of a vehicle's links a message goes out on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkSel {
    /// Both links (telemetry, announcements).
    Both,
    /// Only link `0` (GCS) or `1` (API): replies go where the request came from.
    Only(usize),
}

/// Counters of what an endpoint received.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EndpointStats {
    /// Messages addressed to this vehicle (or broadcast) and handled.
    pub handled: u64,
    /// Messages addressed to another system or component, ignored.
    pub not_for_us: u64,
    /// Setpoints rejected for a non-finite field or an unsupported frame.
    pub rejected_setpoints: u64,
    /// Commands answered UNSUPPORTED.
    pub unsupported_commands: u64,
}

/// One telemetry stream.
#[derive(Debug, Clone, Copy)]
struct Stream {
    msg_id: u32,
    default_interval_s: Real,
    /// Current interval, s; ≤ 0 disables.
    interval_s: Real,
    next_due_s: Real,
}

/// The streams and their default rates (Hz), PX4-like.
const DEFAULT_STREAMS: &[(u32, Real)] = &[
    (HEARTBEAT_DATA::ID, 1.0),
    (SYS_STATUS_DATA::ID, 1.0),
    (ATTITUDE_DATA::ID, 50.0),
    (ATTITUDE_QUATERNION_DATA::ID, 50.0),
    (LOCAL_POSITION_NED_DATA::ID, 30.0),
    (GLOBAL_POSITION_INT_DATA::ID, 30.0),
    (GPS_RAW_INT_DATA::ID, 5.0),
    (VFR_HUD_DATA::ID, 4.0),
    (EXTENDED_SYS_STATE_DATA::ID, 2.0),
    (BATTERY_STATUS_DATA::ID, 1.0),
    (HOME_POSITION_DATA::ID, 0.5),
    (SYSTEM_TIME_DATA::ID, 1.0),
    (MISSION_CURRENT_DATA::ID, 1.0),
];

use mavlink::MessageData;

#[derive(Debug, Clone, Copy)]
struct LastCommand {
    id: u32,
    params: [u32; 7],
    time_s: Real,
    result: MavResult,
}

/// The MAVLink endpoint of one vehicle.
#[derive(Debug, Clone)]
pub struct Endpoint {
    /// MAVLink system ID.
    pub sysid: u8,
    /// Autopilot flavor.
    pub flavor: Flavor,
    frame: LocalFrame,
    streams: Vec<Stream>,
    last_command: Option<LastCommand>,
    /// Receive counters.
    pub stats: EndpointStats,
    /// Unix time of simulated t = 0, µs (SYSTEM_TIME).
    pub epoch_unix_us: u64,
    /// The mission protocol (upload, download, progress).
    pub mission: MissionProtocol,
    /// The parameter table and protocol.
    pub params: ParamServer,
    /// The system ID of fleet vehicle 0 (to turn a system ID in a command,
    /// such as DO_FOLLOW's base, into an agent index).
    pub fleet_first_sysid: u8,
}

/// The SYS_STATUS sensor bits of a healthy vehicle.
fn healthy_sensors() -> MavSysStatusSensor {
    MavSysStatusSensor::from_bits_truncate(
        1 | 2 | 4 | 8 | 32 | 0x0010_0000 | 0x0020_0000 | 0x0200_0000 | 0x1000_0000,
    )
}

impl Endpoint {
    /// An endpoint for system `sysid` of `flavor`, with positions converted
    /// through `frame` (the home tangent plane).
    pub fn new(agent: &Agent, sysid: u8, flavor: Flavor, frame: LocalFrame) -> Self {
        let streams = DEFAULT_STREAMS
            .iter()
            .map(|&(msg_id, hz)| Stream {
                msg_id,
                default_interval_s: 1.0 / hz,
                interval_s: 1.0 / hz,
                next_due_s: 0.0,
            })
            .collect();
        Self {
            sysid,
            flavor,
            frame,
            streams,
            last_command: None,
            stats: EndpointStats::default(),
            epoch_unix_us: 1_767_225_600_000_000, // 2026-01-01T00:00:00Z
            mission: MissionProtocol::default(),
            params: ParamServer::new(agent, flavor, sysid),
            fleet_first_sysid: 1,
        }
    }

    /// True when a message with these targets is for this vehicle.
    pub fn is_for_us(&self, msg: &MavMessage) -> bool {
        use mavlink::Message;
        let sys_ok = msg
            .target_system_id()
            .is_none_or(|t| t == 0 || t == self.sysid);
        let comp_ok = msg
            .target_component_id()
            .is_none_or(|c| c == 0 || c == AUTOPILOT_COMPID);
        sys_ok && comp_ok
    }

    /// Counts a command the dialect does not know; true when it is addressed
    /// to this vehicle and deserves an UNSUPPORTED answer.
    pub fn unknown_command(&mut self, u: &crate::link::codec::UnknownCommand) -> bool {
        let ours = (u.target_system == 0 || u.target_system == self.sysid)
            && (u.target_component == 0 || u.target_component == AUTOPILOT_COMPID);
        if ours {
            self.stats.handled += 1;
            self.stats.unsupported_commands += 1;
        } else {
            self.stats.not_for_us += 1;
        }
        ours
    }

    /// Handles one inbound message that arrived on link `link`, pushing
    /// replies to `out`.
    pub fn handle(
        &mut self,
        agent: &mut Agent,
        header: &MavHeader,
        msg: &MavMessage,
        link: usize,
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
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => match local_setpoint(sp, agent) {
                Some(s) if agent.command(Command::Setpoint(s)) == Outcome::Accepted => {}
                _ => self.stats.rejected_setpoints += 1,
            },
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(sp) => {
                match setpoints::global_setpoint(sp, &self.frame, agent.home_ned_m().z) {
                    Some(s) if agent.command(Command::Setpoint(s)) == Outcome::Accepted => {}
                    _ => self.stats.rejected_setpoints += 1,
                }
            }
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
                        target_system: header.system_id as u8,
                        target_component: header.component_id,
                    }),
                ));
            }
            MavMessage::SET_MODE(m) => {
                // No ACK for SET_MODE (as PX4); the HEARTBEAT shows the result.
                if let Some(mode) = self.flavor.decode_custom_mode(agent.kind(), m.custom_mode) {
                    agent.command(Command::SetMode(mode));
                }
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                // No MAVFTP: NAK every request (FileNotFound) so that MAVProxy
                // falls back to the parameter protocol at once.
                let p = &f.payload;
                let seq = u16::from_le_bytes([p[0], p[1]]).wrapping_add(1);
                let mut payload = [0u8; 251];
                payload[..2].copy_from_slice(&seq.to_le_bytes());
                payload[2] = p[2];
                payload[3] = 129; // NAK
                payload[4] = 1; // size
                payload[5] = p[3]; // the request's opcode
                payload[12] = 10; // MAV_FTP_ERR_FILENOTFOUND
                out.push((
                    reply,
                    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
                        target_network: 0,
                        target_system: header.system_id as u8,
                        target_component: header.component_id,
                        payload,
                    }),
                ));
            }
            MavMessage::REQUEST_DATA_STREAM(r) if self.flavor == Flavor::Ardupilot => {
                // ArduPilot stream groups; PX4 ignores this message.
                use MavDataStream::*;
                let ids: &[u32] = match r.req_stream_id {
                    MAV_DATA_STREAM_ALL => &[
                        SYS_STATUS_DATA::ID,
                        GPS_RAW_INT_DATA::ID,
                        ATTITUDE_DATA::ID,
                        GLOBAL_POSITION_INT_DATA::ID,
                        LOCAL_POSITION_NED_DATA::ID,
                        VFR_HUD_DATA::ID,
                        SYSTEM_TIME_DATA::ID,
                    ],
                    MAV_DATA_STREAM_EXTENDED_STATUS => &[SYS_STATUS_DATA::ID, GPS_RAW_INT_DATA::ID],
                    MAV_DATA_STREAM_POSITION => {
                        &[GLOBAL_POSITION_INT_DATA::ID, LOCAL_POSITION_NED_DATA::ID]
                    }
                    MAV_DATA_STREAM_EXTRA1 => &[ATTITUDE_DATA::ID],
                    MAV_DATA_STREAM_EXTRA2 => &[VFR_HUD_DATA::ID],
                    MAV_DATA_STREAM_EXTRA3 => &[SYSTEM_TIME_DATA::ID, BATTERY_STATUS_DATA::ID],
                    _ => &[],
                };
                let now = agent.time_s();
                for s in self.streams.iter_mut().filter(|s| ids.contains(&s.msg_id)) {
                    s.interval_s = if r.start_stop == 0 || r.req_message_rate == 0 {
                        -1.0
                    } else {
                        1.0 / f64::from(r.req_message_rate)
                    };
                    s.next_due_s = now;
                }
            }
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                out.push((
                    reply,
                    MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: (agent.time_s() * 1e9) as i64,
                        ts1: t.ts1,
                        target_system: header.system_id as u8,
                        target_component: header.component_id,
                    }),
                ));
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
            _ => {}
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn command(
        &mut self,
        agent: &mut Agent,
        header: &MavHeader,
        cmd: MavCmd,
        p: [f32; 7],
        int_frame: Option<(MavFrame, i32, i32, f32)>,
        reply: LinkSel,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) {
        let id = cmd as u32;
        let bits = p.map(f32::to_bits);
        let now = agent.time_s();
        let result = match self.last_command {
            // A retransmission (same command, same params, within 1 s) is
            // answered again but not executed twice. REQUEST_MESSAGE is
            // idempotent and always answered with its message (a paused
            // clock makes every repeat look like a retransmission).
            Some(l)
                if l.id == id
                    && l.params == bits
                    && now - l.time_s < 1.0
                    && cmd != MavCmd::MAV_CMD_REQUEST_MESSAGE =>
            {
                l.result
            }
            _ => {
                let mut extra = Vec::new();
                let r = self.execute(agent, cmd, p, int_frame, &mut extra);
                self.last_command = Some(LastCommand {
                    id,
                    params: bits,
                    time_s: now,
                    result: r,
                });
                out.push((reply, ack(cmd, r, header)));
                out.extend(extra.into_iter().map(|m| (reply, m)));
                return;
            }
        };
        out.push((reply, ack(cmd, result, header)));
    }

    fn execute(
        &mut self,
        agent: &mut Agent,
        cmd: MavCmd,
        p: [f32; 7],
        int_frame: Option<(MavFrame, i32, i32, f32)>,
        extra: &mut Vec<MavMessage>,
    ) -> MavResult {
        use MavCmd::*;
        let outcome = match cmd {
            MAV_CMD_COMPONENT_ARM_DISARM => {
                if !p[0].is_finite() {
                    Outcome::Denied
                } else if p[0] >= 0.5 {
                    agent.command(Command::Arm)
                } else {
                    agent.command(Command::Disarm {
                        force: (p[1] - 21196.0).abs() < 0.5,
                    })
                }
            }
            MAV_CMD_NAV_TAKEOFF => {
                let alt = p[6];
                let rel = if !alt.is_finite() {
                    None
                } else {
                    let home_amsl = self.frame.origin().alt_msl_m;
                    // PX4 defines param 7 as AMSL, but MAVProxy and MAVSDK
                    // for other flavors send a relative altitude: a value
                    // below home AMSL can only be relative.
                    if self.flavor == Flavor::Px4 && f64::from(alt) >= home_amsl {
                        Some(f64::from(alt) - home_amsl + agent.home_ned_m().z)
                    } else {
                        Some(f64::from(alt))
                    }
                };
                agent.command(Command::Takeoff { alt_rel_m: rel })
            }
            MAV_CMD_NAV_LAND => agent.command(Command::Land),
            // Mobile base station: param1 = the base's system ID (0 clears).
            MAV_CMD_DO_FOLLOW => {
                let sysid = p[0];
                if !sysid.is_finite() || !(0.0..=255.0).contains(&sysid) {
                    Outcome::Denied
                } else if sysid < 0.5 {
                    agent.command(Command::SetBase { index: None })
                } else {
                    match (sysid.round() as usize).checked_sub(usize::from(self.fleet_first_sysid))
                    {
                        Some(i) if i as u8 != self.sysid.wrapping_sub(self.fleet_first_sysid) => {
                            agent.command(Command::SetBase { index: Some(i) })
                        }
                        _ => Outcome::Denied,
                    }
                }
            }
            MAV_CMD_DO_REPOSITION => {
                let (home_z, here) = (agent.home_ned_m().z, agent.pos_ned_m());
                match setpoints::reposition(p, int_frame, &self.frame, home_z, here) {
                    Some(c) => agent.command(c),
                    None => Outcome::Denied,
                }
            }
            MAV_CMD_DO_CHANGE_SPEED => match setpoints::change_speed(p) {
                SpeedRequest::Change(c) => agent.command(c),
                SpeedRequest::NoChange => Outcome::Accepted,
                SpeedRequest::Invalid => Outcome::Denied,
            },
            MAV_CMD_NAV_RETURN_TO_LAUNCH => agent.command(Command::ReturnToLaunch),
            MAV_CMD_DO_SET_MODE => match self.flavor.decode_set_mode(agent.kind(), p[1], p[2]) {
                Some(mode) => agent.command(Command::SetMode(mode)),
                None => Outcome::Denied,
            },
            MAV_CMD_SET_MESSAGE_INTERVAL => {
                let (id, us) = (p[0], p[1]);
                if !id.is_finite() || !us.is_finite() {
                    Outcome::Denied
                } else if id as u32 == HEARTBEAT_DATA::ID
                    && !(0.0..=MAX_HEARTBEAT_INTERVAL_US).contains(&us)
                {
                    // The heartbeat cannot be silenced or slowed below
                    // 1 Hz: GCSs take a vehicle for lost without it (PX4
                    // refuses to disable it).
                    Outcome::Denied
                } else if let Some(s) = self.streams.iter_mut().find(|s| s.msg_id == id as u32) {
                    s.interval_s = if us == 0.0 {
                        s.default_interval_s
                    } else if us < 0.0 {
                        -1.0
                    } else {
                        f64::from(us) * 1e-6
                    };
                    s.next_due_s = agent.time_s();
                    Outcome::Accepted
                } else {
                    Outcome::Unsupported
                }
            }
            MAV_CMD_REQUEST_MESSAGE => {
                let id = if p[0].is_finite() {
                    p[0] as u32
                } else {
                    u32::MAX
                };
                match self.message(agent, id) {
                    Some(m) => {
                        extra.push(m);
                        Outcome::Accepted
                    }
                    None => Outcome::Unsupported,
                }
            }
            MAV_CMD_DO_SET_HOME => {
                let home = if p[0] >= 0.5 {
                    Some(agent.pos_ned_m())
                } else if crate::env::bounds::check_lat_lon(f64::from(p[4]), f64::from(p[5]))
                    .and(crate::env::bounds::check_alt(f64::from(p[6])))
                    .is_ok()
                {
                    Some(self.frame.to_ned(&crate::env::geodesy::GeoPoint {
                        lat_deg: f64::from(p[4]),
                        lon_deg: f64::from(p[5]),
                        alt_msl_m: f64::from(p[6]),
                    }))
                } else {
                    None
                };
                match home {
                    Some(h) if agent.set_home_ned(h) => {
                        extra.push(self.home_position(agent));
                        Outcome::Accepted
                    }
                    _ => Outcome::Denied,
                }
            }
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                extra.push(self.autopilot_version());
                Outcome::Accepted
            }
            MAV_CMD_GET_HOME_POSITION => {
                extra.push(self.home_position(agent));
                Outcome::Accepted
            }
            MAV_CMD_MISSION_START => self.mission.start_command(agent, p[0]),
            MAV_CMD_DO_SET_MISSION_CURRENT => self.mission.set_current_command(agent, p[0], extra),
            _ => {
                self.stats.unsupported_commands += 1;
                Outcome::Unsupported
            }
        };
        mav_result(outcome)
    }

    /// Pushes the telemetry due at the agent's current time, and announces
    /// its events (a HEARTBEAT right after a mode or arming change).
    pub fn tick(&mut self, agent: &mut Agent, out: &mut Vec<(LinkSel, MavMessage)>) {
        let now = agent.time_s();
        let mut heartbeat_now = false;
        let events: Vec<Event> = agent.drain_events().collect();
        for e in events {
            match e {
                Event::ModeChanged(_) | Event::ArmedChanged(_) => heartbeat_now = true,
                Event::Text { severity, text } => {
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                Event::Mission(ev) => self.mission.on_event(ev, out),
                Event::DatalinkLost => {
                    let (severity, text) = self.flavor.datalink_lost_text();
                    out.push((LinkSel::Both, statustext(severity, text)));
                }
                Event::DatalinkFailsafe(mode) => {
                    let (severity, text) = self.flavor.datalink_failsafe_text(mode);
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                Event::DatalinkRegained => {
                    let (severity, text) = self.flavor.datalink_regained_text();
                    out.push((LinkSel::Both, statustext(severity, text)));
                }
            }
        }
        if heartbeat_now {
            out.push((LinkSel::Both, self.heartbeat(agent)));
        }
        self.mission.tick(agent, out);
        // Streams any pending PARAM_REQUEST_LIST at a bounded rate.
        self.params.tick(agent, out);
        for i in 0..self.streams.len() {
            let s = self.streams[i];
            if s.interval_s <= 0.0 || now + 1e-9 < s.next_due_s {
                continue;
            }
            let next = s.next_due_s + s.interval_s;
            self.streams[i].next_due_s = if next < now { now + s.interval_s } else { next };
            if s.msg_id == HEARTBEAT_DATA::ID && heartbeat_now {
                continue;
            }
            if let Some(m) = self.message(agent, s.msg_id) {
                out.push((LinkSel::Both, m));
            }
        }
    }

    /// The MAV_TYPE of the agent.
    pub fn mav_type(agent: &Agent) -> MavType {
        match agent.kind() {
            VehicleKind::Multirotor => match agent.rotor_count() {
                6 => MavType::MAV_TYPE_HEXAROTOR,
                8 => MavType::MAV_TYPE_OCTOROTOR,
                _ => MavType::MAV_TYPE_QUADROTOR,
            },
            VehicleKind::Rover => MavType::MAV_TYPE_GROUND_ROVER,
            VehicleKind::Boat => MavType::MAV_TYPE_SURFACE_BOAT,
            VehicleKind::FixedWing => MavType::MAV_TYPE_FIXED_WING,
        }
    }

    /// HEARTBEAT of the agent.
    pub fn heartbeat(&self, agent: &Agent) -> MavMessage {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if agent.armed() {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        base |= match agent.mode() {
            FlightMode::Manual => MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
            FlightMode::Stabilized | FlightMode::AltHold | FlightMode::PosHold => {
                MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
            }
            FlightMode::Guided => {
                MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
            }
            _ => {
                MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
            }
        };
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.flavor.custom_mode(agent.kind(), agent.mode()),
            mavtype: Self::mav_type(agent),
            autopilot: self.flavor.autopilot(),
            base_mode: base,
            system_status: if agent.crashed() {
                MavState::MAV_STATE_EMERGENCY
            } else if agent.armed() {
                MavState::MAV_STATE_ACTIVE
            } else {
                MavState::MAV_STATE_STANDBY
            },
            mavlink_version: 3,
        })
    }

    fn autopilot_version(&self) -> MavMessage {
        let caps = match self.flavor {
            Flavor::Px4 => 57_823u64,
            Flavor::Ardupilot => 188_879u64,
        };
        MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
            capabilities: MavProtocolCapability::from_bits_truncate(caps),
            uid: 0x4d41_5653_0000_0000 | u64::from(self.sysid),
            flight_sw_version: 0x010F_00FF,
            ..AUTOPILOT_VERSION_DATA::default()
        })
    }

    fn home_position(&self, agent: &Agent) -> MavMessage {
        let home = agent.home_ned_m();
        let g = self.frame.to_geo(&home);
        MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: deg_e7(g.lat_deg),
            longitude: deg_e7(g.lon_deg),
            altitude: (g.alt_msl_m * 1000.0).round() as i32,
            x: home.x as f32,
            y: home.y as f32,
            z: home.z as f32,
            q: [1.0, 0.0, 0.0, 0.0],
            time_usec: (agent.time_s() * 1e6) as u64,
            ..HOME_POSITION_DATA::default()
        })
    }

    /// The message `msg_id` with the agent's current values, if this
    /// endpoint can produce it.
    pub fn message(&self, agent: &Agent, msg_id: u32) -> Option<MavMessage> {
        let t_ms = (agent.time_s() * 1000.0).round() as u32;
        let pos = agent.pos_ned_m();
        let vel = agent.vel_ned_mps();
        let att = agent.attitude();
        let (roll, pitch, yaw) = att.euler_angles();
        let rates = agent.rates_frd_radps();
        let geo = || self.frame.to_geo(&pos);
        let home = agent.home_ned_m();
        Some(match msg_id {
            HEARTBEAT_DATA::ID => self.heartbeat(agent),
            SYS_STATUS_DATA::ID => MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                onboard_control_sensors_present: healthy_sensors(),
                onboard_control_sensors_enabled: healthy_sensors(),
                onboard_control_sensors_health: healthy_sensors(),
                load: 200,
                voltage_battery: 16_200,
                current_battery: if agent.armed() {
                    (agent.throttle() * 3000.0) as i16
                } else {
                    50
                },
                battery_remaining: 100,
                ..SYS_STATUS_DATA::default()
            }),
            ATTITUDE_DATA::ID => MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: t_ms,
                roll: roll as f32,
                pitch: pitch as f32,
                yaw: yaw as f32,
                rollspeed: rates.x as f32,
                pitchspeed: rates.y as f32,
                yawspeed: rates.z as f32,
            }),
            ATTITUDE_QUATERNION_DATA::ID => {
                MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                    time_boot_ms: t_ms,
                    q1: att.w as f32,
                    q2: att.i as f32,
                    q3: att.j as f32,
                    q4: att.k as f32,
                    rollspeed: rates.x as f32,
                    pitchspeed: rates.y as f32,
                    yawspeed: rates.z as f32,
                    repr_offset_q: [0.0; 4],
                })
            }
            LOCAL_POSITION_NED_DATA::ID => {
                MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                    time_boot_ms: t_ms,
                    x: pos.x as f32,
                    y: pos.y as f32,
                    z: pos.z as f32,
                    vx: vel.x as f32,
                    vy: vel.y as f32,
                    vz: vel.z as f32,
                })
            }
            GLOBAL_POSITION_INT_DATA::ID => {
                let g = geo();
                MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                    time_boot_ms: t_ms,
                    lat: deg_e7(g.lat_deg),
                    lon: deg_e7(g.lon_deg),
                    alt: (g.alt_msl_m * 1000.0).round() as i32,
                    relative_alt: (-(pos.z - home.z) * 1000.0).round() as i32,
                    vx: cm_s(vel.x),
                    vy: cm_s(vel.y),
                    vz: cm_s(vel.z),
                    hdg: heading_cdeg(yaw),
                })
            }
            GPS_RAW_INT_DATA::ID => {
                let g = geo();
                MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                    time_usec: (agent.time_s() * 1e6) as u64,
                    lat: deg_e7(g.lat_deg),
                    lon: deg_e7(g.lon_deg),
                    alt: (g.alt_msl_m * 1000.0).round() as i32,
                    eph: 70,
                    epv: 100,
                    vel: (vel.xy().norm() * 100.0).round().min(65_534.0) as u16,
                    cog: heading_cdeg(vel.y.atan2(vel.x)),
                    fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                    satellites_visible: 14,
                    alt_ellipsoid: (g.alt_msl_m * 1000.0).round() as i32,
                    h_acc: 500,
                    v_acc: 800,
                    vel_acc: 200,
                    hdg_acc: 0,
                    yaw: 0,
                })
            }
            VFR_HUD_DATA::ID => MavMessage::VFR_HUD(VFR_HUD_DATA {
                airspeed: agent.airspeed_mps() as f32,
                groundspeed: vel.xy().norm() as f32,
                alt: (self.frame.origin().alt_msl_m - pos.z) as f32,
                climb: -vel.z as f32,
                heading: (heading_cdeg(yaw) / 100) as i16,
                throttle: (agent.throttle() * 100.0).round() as u16,
            }),
            EXTENDED_SYS_STATE_DATA::ID => {
                MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
                    vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                    landed_state: match agent.landed_state() {
                        LandedState::OnGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
                        LandedState::InAir => MavLandedState::MAV_LANDED_STATE_IN_AIR,
                        LandedState::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
                        LandedState::Landing => MavLandedState::MAV_LANDED_STATE_LANDING,
                    },
                })
            }
            BATTERY_STATUS_DATA::ID => {
                let mut voltages = [u16::MAX; 10];
                voltages[..4].fill(4050);
                MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
                    current_consumed: 0,
                    energy_consumed: 0,
                    temperature: i16::MAX,
                    voltages,
                    current_battery: if agent.armed() {
                        (agent.throttle() * 3000.0) as i16
                    } else {
                        50
                    },
                    id: 0,
                    battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                    mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                    battery_remaining: 100,
                    time_remaining: 0,
                    charge_state: MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK,
                    ..BATTERY_STATUS_DATA::default()
                })
            }
            HOME_POSITION_DATA::ID => self.home_position(agent),
            SYSTEM_TIME_DATA::ID => MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
                time_unix_usec: self.epoch_unix_us + (agent.time_s() * 1e6) as u64,
                time_boot_ms: t_ms,
            }),
            AUTOPILOT_VERSION_DATA::ID => self.autopilot_version(),
            MISSION_CURRENT_DATA::ID => MissionProtocol::mission_current(agent),
            _ => return None,
        })
    }
}

/// The slowest HEARTBEAT a peer may ask for, µs (1 Hz, the default).
const MAX_HEARTBEAT_INTERVAL_US: f32 = 1.0e6;

fn deg_e7(deg: Real) -> i32 {
    (deg * 1e7).round() as i32
}

fn cm_s(v: Real) -> i16 {
    (v * 100.0).round().clamp(-32_767.0, 32_767.0) as i16
}

fn heading_cdeg(yaw_rad: Real) -> u16 {
    let d = wrap_pi(yaw_rad).to_degrees().rem_euclid(360.0);
    ((d * 100.0).round() as u16) % 36_000
}

fn ack(cmd: MavCmd, result: MavResult, to: &MavHeader) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: cmd,
        result,
        progress: 0,
        result_param2: 0,
        target_system: to.system_id as u8,
        target_component: to.component_id,
    })
}

fn mav_result(o: Outcome) -> MavResult {
    match o {
        Outcome::Accepted => MavResult::MAV_RESULT_ACCEPTED,
        Outcome::TemporarilyRejected => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        Outcome::Denied => MavResult::MAV_RESULT_DENIED,
        Outcome::Unsupported => MavResult::MAV_RESULT_UNSUPPORTED,
        Outcome::Failed => MavResult::MAV_RESULT_FAILED,
    }
}

/// A STATUSTEXT (text cut to 50 bytes).
pub fn statustext(severity: Severity, text: &str) -> MavMessage {
    let mut bytes = [0u8; 50];
    let src = text.as_bytes();
    let n = src.len().min(50);
    bytes[..n].copy_from_slice(&src[..n]);
    let severity = match severity {
        Severity::Emergency => MavSeverity::MAV_SEVERITY_EMERGENCY,
        Severity::Alert => MavSeverity::MAV_SEVERITY_ALERT,
        Severity::Critical => MavSeverity::MAV_SEVERITY_CRITICAL,
        Severity::Error => MavSeverity::MAV_SEVERITY_ERROR,
        Severity::Warning => MavSeverity::MAV_SEVERITY_WARNING,
        Severity::Notice => MavSeverity::MAV_SEVERITY_NOTICE,
        Severity::Info => MavSeverity::MAV_SEVERITY_INFO,
        Severity::Debug => MavSeverity::MAV_SEVERITY_DEBUG,
    };
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: bytes.into(),
        id: 0,
        chunk_seq: 0,
    })
}

/// A SET_POSITION_TARGET_LOCAL_NED as a setpoint, or None when a used field
/// is not finite or the frame is not supported.
fn local_setpoint(sp: &SET_POSITION_TARGET_LOCAL_NED_DATA, agent: &Agent) -> Option<Setpoint> {
    let m = sp.type_mask.bits();
    let ignore = |bit: u16| m & bit != 0;
    let pick = |bit: u16, v: f32| {
        if ignore(bit) {
            None
        } else {
            Some(f64::from(v))
        }
    };
    let mut out = Setpoint {
        pos_ned_m: [pick(1, sp.x), pick(2, sp.y), pick(4, sp.z)],
        vel_ned_mps: [pick(8, sp.vx), pick(16, sp.vy), pick(32, sp.vz)],
        yaw_rad: pick(1024, sp.yaw),
        yaw_rate_radps: pick(2048, sp.yaw_rate),
    };
    if !out.is_finite() {
        return None;
    }
    let yaw = agent.attitude().euler_angles().2;
    let rot = |v: [Option<Real>; 3]| -> [Option<Real>; 3] {
        // Body-NED: x forward, y right in the heading frame, z down.
        let x = v[0].unwrap_or(0.0);
        let y = v[1].unwrap_or(0.0);
        let r = Vector3::new(
            x * yaw.cos() - y * yaw.sin(),
            x * yaw.sin() + y * yaw.cos(),
            0.0,
        );
        [v[0].or(v[1]).map(|_| r.x), v[0].or(v[1]).map(|_| r.y), v[2]]
    };
    match sp.coordinate_frame {
        MavFrame::MAV_FRAME_LOCAL_NED => {}
        MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => {
            let p = agent.pos_ned_m();
            for i in 0..3 {
                out.pos_ned_m[i] = out.pos_ned_m[i].map(|d| p[i] + d);
            }
        }
        MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_OFFSET_NED => {
            let p = agent.pos_ned_m();
            let d = rot(out.pos_ned_m);
            for i in 0..3 {
                out.pos_ned_m[i] = d[i].map(|d| p[i] + d);
            }
            out.vel_ned_mps = rot(out.vel_ned_mps);
            if sp.coordinate_frame == MavFrame::MAV_FRAME_BODY_OFFSET_NED {
                out.yaw_rad = out.yaw_rad.map(|y| wrap_pi(yaw + y));
            }
        }
        _ => return None,
    }
    Some(out)
}
