//! Inbound handling: target filtering, the message dispatch, commands and
//! their ACKs.

use mavlink::{MavHeader, MessageData};
use num_traits::FromPrimitive;

use super::units::{ack, mav_result};
use super::{Endpoint, LastCommand, LinkSel};
use crate::link::dialect::*;
use crate::link::flavor::Flavor;
use crate::link::ids::{LinkIndex, reply_target};
use crate::link::mission::MissionProtocol;
use crate::link::setpoints::{self, SpeedRequest};
use crate::math::Real;
use crate::vehicle::{Agent, Command, Outcome};

/// MAV_CMD_COMPONENT_ARM_DISARM param2 that forces a disarm in flight
/// (PX4 and ArduPilot both use this magic number).
pub const FORCE_DISARM_MAGIC: f32 = 21196.0;

/// A command repeated (same ID, same params) within this much simulated
/// time is taken for a retransmission: answered again, not run twice, s.
pub const COMMAND_RETRANSMIT_WINDOW_S: f64 = 1.0;

/// The slowest HEARTBEAT a peer may ask for, µs (1 Hz, the default).
const MAX_HEARTBEAT_INTERVAL_US: f32 = 1.0e6;

/// The fault a MAV_CMD_INJECT_FAILURE names (param1 FAILURE_UNIT, param2
/// FAILURE_TYPE, param3 the instance, 0..=[`MAX_FAULT_INSTANCE`]), or None
/// for numbers MAVLink does not define.
///
/// [`MAX_FAULT_INSTANCE`]: crate::vehicle::faults::MAX_FAULT_INSTANCE
pub fn decode_failure(p: [f32; 7]) -> Option<crate::vehicle::faults::FaultEntry> {
    use crate::vehicle::faults::{FaultEntry, FaultType, FaultUnit, MAX_FAULT_INSTANCE};
    let whole = |x: f32| (x.is_finite() && x >= 0.0 && x.fract() == 0.0).then_some(x as u32);
    let unit = match FailureUnit::from_u32(whole(p[0])?)? {
        FailureUnit::FAILURE_UNIT_SENSOR_GYRO => FaultUnit::Gyro,
        FailureUnit::FAILURE_UNIT_SENSOR_ACCEL => FaultUnit::Accel,
        FailureUnit::FAILURE_UNIT_SENSOR_MAG => FaultUnit::Mag,
        FailureUnit::FAILURE_UNIT_SENSOR_BARO => FaultUnit::Baro,
        FailureUnit::FAILURE_UNIT_SENSOR_GPS => FaultUnit::Gps,
        FailureUnit::FAILURE_UNIT_SENSOR_OPTICAL_FLOW => FaultUnit::OpticalFlow,
        FailureUnit::FAILURE_UNIT_SENSOR_VIO => FaultUnit::Vio,
        FailureUnit::FAILURE_UNIT_SENSOR_DISTANCE_SENSOR => FaultUnit::DistanceSensor,
        FailureUnit::FAILURE_UNIT_SENSOR_AIRSPEED => FaultUnit::Airspeed,
        FailureUnit::FAILURE_UNIT_SYSTEM_BATTERY => FaultUnit::Battery,
        FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR => FaultUnit::Motor,
        FailureUnit::FAILURE_UNIT_SYSTEM_SERVO => FaultUnit::Servo,
        FailureUnit::FAILURE_UNIT_SYSTEM_AVOIDANCE => FaultUnit::Avoidance,
        FailureUnit::FAILURE_UNIT_SYSTEM_RC_SIGNAL => FaultUnit::RcSignal,
        FailureUnit::FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL => FaultUnit::MavlinkSignal,
        // ESC telemetry and traffic avoidance are not modelled.
        _ => return None,
    };
    let ty = match FailureType::from_u32(whole(p[1])?)? {
        FailureType::FAILURE_TYPE_OK => FaultType::Ok,
        FailureType::FAILURE_TYPE_OFF => FaultType::Off,
        FailureType::FAILURE_TYPE_STUCK => FaultType::Stuck,
        FailureType::FAILURE_TYPE_GARBAGE => FaultType::Garbage,
        FailureType::FAILURE_TYPE_WRONG => FaultType::Wrong,
        FailureType::FAILURE_TYPE_SLOW => FaultType::Slow,
        FailureType::FAILURE_TYPE_DELAYED => FaultType::Delayed,
        FailureType::FAILURE_TYPE_INTERMITTENT => FaultType::Intermittent,
        // A drifting sensor is not modelled.
        _ => return None,
    };
    let instance = whole(p[2]).filter(|&i| i <= MAX_FAULT_INSTANCE)?;
    Some(FaultEntry {
        unit,
        ty,
        instance,
        value: 0.0,
    })
}

/// True when `p` is a MAV_CMD_INJECT_FAILURE that clears a MAVLink signal
/// failure: the one command a vehicle whose link is cut still hears.
pub fn clears_mavlink_failure(cmd: u32, p: &[f32; 7]) -> bool {
    use crate::vehicle::faults::{FaultType, FaultUnit};
    cmd == MavCmd::MAV_CMD_INJECT_FAILURE as u32
        && decode_failure(*p)
            .is_some_and(|f| f.unit == FaultUnit::MavlinkSignal && f.ty == FaultType::Ok)
}

/// The streams REQUEST_DATA_STREAM `id` (an ArduPilot stream group) covers.
fn data_stream_ids(id: MavDataStream) -> &'static [u32] {
    use MavDataStream::*;
    match id {
        MAV_DATA_STREAM_ALL => &[
            SYS_STATUS_DATA::ID,
            GPS_RAW_INT_DATA::ID,
            ATTITUDE_DATA::ID,
            GLOBAL_POSITION_INT_DATA::ID,
            LOCAL_POSITION_NED_DATA::ID,
            VFR_HUD_DATA::ID,
            SYSTEM_TIME_DATA::ID,
        ],
        MAV_DATA_STREAM_RAW_SENSORS => &[
            HIGHRES_IMU_DATA::ID,
            SCALED_IMU_DATA::ID,
            SCALED_PRESSURE_DATA::ID,
        ],
        MAV_DATA_STREAM_EXTENDED_STATUS => &[SYS_STATUS_DATA::ID, GPS_RAW_INT_DATA::ID],
        MAV_DATA_STREAM_POSITION => &[GLOBAL_POSITION_INT_DATA::ID, LOCAL_POSITION_NED_DATA::ID],
        MAV_DATA_STREAM_EXTRA1 => &[ATTITUDE_DATA::ID],
        MAV_DATA_STREAM_EXTRA2 => &[VFR_HUD_DATA::ID],
        MAV_DATA_STREAM_EXTRA3 => &[
            SYSTEM_TIME_DATA::ID,
            BATTERY_STATUS_DATA::ID,
            EKF_STATUS_REPORT_DATA::ID,
        ],
        MAV_DATA_STREAM_RC_CHANNELS => &[RC_CHANNELS_DATA::ID, RC_CHANNELS_RAW_DATA::ID],
        _ => &[],
    }
}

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
                    && now - l.time_s < COMMAND_RETRANSMIT_WINDOW_S
                    && cmd != MavCmd::MAV_CMD_REQUEST_MESSAGE =>
            {
                l.result
            }
            _ => {
                let mut extra = Vec::new();
                let link = reply.link();
                let r = self.execute(agent, cmd, p, int_frame, link, &mut extra);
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
        link: LinkIndex,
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
                        force: (p[1] - FORCE_DISARM_MAGIC).abs() < 0.5,
                    })
                }
            }
            MAV_CMD_NAV_TAKEOFF => self.takeoff(agent, p),
            MAV_CMD_NAV_LAND => agent.command(Command::Land),
            MAV_CMD_DO_FOLLOW => self.follow(agent, p),
            MAV_CMD_DO_REPOSITION => {
                let (home_z, here) = (agent.home_ned_m().z, agent.pos_ned_m());
                match setpoints::reposition(p, int_frame, &self.frame, home_z, here) {
                    Some(c) => agent.command(c),
                    None => Outcome::Denied,
                }
            }
            MAV_CMD_DO_ORBIT => {
                let (home_z, here) = (agent.home_ned_m().z, agent.pos_ned_m());
                let int_frame = match self.flavor {
                    Flavor::Px4 => setpoints::px4_command_int_frame(int_frame, &self.frame),
                    Flavor::Ardupilot => int_frame,
                };
                match setpoints::orbit(p, int_frame, &self.frame, home_z, here) {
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
            MAV_CMD_CONDITION_YAW => {
                match setpoints::condition_yaw(p, agent.attitude().euler_angles().2) {
                    Some(c) => agent.command(c),
                    None => Outcome::Failed,
                }
            }
            MAV_CMD_DO_SET_MODE => match self.flavor.decode_set_mode(agent.kind(), p[1], p[2]) {
                // p2 is the ArduPilot mode number (PX4 numbers are never
                // aliases).
                Some(mode) => self.set_mode(agent, mode, p[1] as u32),
                None => Outcome::Denied,
            },
            MAV_CMD_SET_MESSAGE_INTERVAL => self.set_message_interval(agent, p, link),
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
            MAV_CMD_DO_SET_HOME => self.set_home(agent, p, extra),
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                extra.push(self.autopilot_version());
                Outcome::Accepted
            }
            MAV_CMD_GET_HOME_POSITION => {
                extra.push(self.home_position(agent));
                Outcome::Accepted
            }
            MAV_CMD_INJECT_FAILURE => self.inject_failure(agent, p),
            MAV_CMD_MISSION_START => self.mission.start_command(agent, p[0]),
            MAV_CMD_DO_SET_MISSION_CURRENT => self.mission.set_current_command(agent, p[0], extra),
            _ => {
                self.stats.unsupported_commands += 1;
                Outcome::Unsupported
            }
        };
        mav_result(outcome)
    }

    /// MAV_CMD_INJECT_FAILURE (PX4, as MAVSDK's failure plugin sends it):
    /// param1 the FAILURE_UNIT, param2 the FAILURE_TYPE, param3 the
    /// instance (0 all). DENIED unless SYS_FAILURE_EN is set (as PX4's
    /// MAVLink receiver answers) and for an instance the vehicle lacks,
    /// UNSUPPORTED for a unit or type it cannot fail with; ArduPilot has no
    /// such command (UNSUPPORTED; its SITL fails units through SIM_
    /// parameters).
    fn inject_failure(&mut self, agent: &mut Agent, p: [f32; 7]) -> Outcome {
        if self.flavor == Flavor::Ardupilot {
            return Outcome::Unsupported;
        }
        if !agent.config().failure_injection {
            return Outcome::Denied;
        }
        match decode_failure(p) {
            Some(f) => agent.inject_fault_outcome(f),
            None => Outcome::Unsupported,
        }
    }

    /// MAV_CMD_NAV_TAKEOFF: param 7 is the altitude.
    fn takeoff(&self, agent: &mut Agent, p: [f32; 7]) -> Outcome {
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

    /// MAV_CMD_DO_FOLLOW, a mobile base station: param1 = the base's system
    /// ID (0 clears).
    fn follow(&self, agent: &mut Agent, p: [f32; 7]) -> Outcome {
        let sysid = p[0];
        if !sysid.is_finite() || !(0.0..=255.0).contains(&sysid) {
            Outcome::Denied
        } else if sysid < 0.5 {
            agent.command(Command::SetBase { index: None })
        } else {
            let first = self.fleet_first_sysid.get();
            match (sysid.round() as usize).checked_sub(usize::from(first)) {
                Some(i) if u8::try_from(i).ok() != Some(self.sysid.get().wrapping_sub(first)) => {
                    agent.command(Command::SetBase { index: Some(i) })
                }
                _ => Outcome::Denied,
            }
        }
    }

    /// MAV_CMD_SET_MESSAGE_INTERVAL: param1 the message ID, param2 the
    /// interval (µs; 0 the default, negative disables).
    fn set_message_interval(&mut self, agent: &Agent, p: [f32; 7], link: LinkIndex) -> Outcome {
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
        } else if self
            .streams
            .iter()
            .any(|s| s.msg_id == id as u32 && super::flavor_sends(self.flavor, s.msg_id))
        {
            let id = id as u32;
            let interval_s = if us == 0.0 {
                super::interval_for(super::default_rate_hz(self.flavor, link, id))
            } else if us < 0.0 {
                -1.0
            } else {
                f64::from(us) * 1e-6
            };
            self.set_stream(agent, link, id, interval_s);
            Outcome::Accepted
        } else {
            Outcome::Unsupported
        }
    }

    /// Sets stream `msg_id`'s interval on link `link` only (PX4 and
    /// ArduPilot keep rates per link), due at once, and refits the link's
    /// grid to its fastest stream.
    fn set_stream(&mut self, agent: &Agent, link: LinkIndex, msg_id: u32, interval_s: Real) {
        let now = agent.time_s();
        if let Some(s) = self.streams.iter_mut().find(|s| s.msg_id == msg_id) {
            s.links[link.get()] = super::StreamLink {
                interval_s,
                next_due_s: now,
            };
        }
        self.grids[link.get()] = super::StreamGrid {
            period_s: super::grid_period_s(&self.streams, link),
            next_due_s: now,
        };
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

    /// MAV_CMD_DO_SET_HOME: here (param1 = 1) or at param5..7 (lat, lon,
    /// alt AMSL); the new HOME_POSITION goes to `extra`.
    fn set_home(&self, agent: &mut Agent, p: [f32; 7], extra: &mut Vec<MavMessage>) -> Outcome {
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
}
