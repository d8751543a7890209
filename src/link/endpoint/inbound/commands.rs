//! COMMAND_LONG and COMMAND_INT: a retransmission answered without
//! running the command twice, each command run against the agent, and the
//! COMMAND_ACK with its result.

use mavlink::MavHeader;
use num_traits::FromPrimitive;

use crate::link::dialect::*;
use crate::link::endpoint::units::{ack, mav_result};
use crate::link::endpoint::{Endpoint, LastCommand, LinkSel};
use crate::link::flavor::Flavor;
use crate::link::ids::LinkIndex;
use crate::link::setpoints::{self, SpeedRequest};
use crate::vehicle::{Agent, Command, Outcome};

/// MAV_CMD_COMPONENT_ARM_DISARM param2 that forces a disarm in flight
/// (PX4 and ArduPilot both use this magic number).
pub const FORCE_DISARM_MAGIC: f32 = 21196.0;

/// A command repeated (same ID, same params) within this much simulated
/// time is taken for a retransmission: answered again, not run twice, s.
pub const COMMAND_RETRANSMIT_WINDOW_S: f64 = 1.0;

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

impl Endpoint {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn command(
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
            MAV_CMD_COMPONENT_ARM_DISARM => arm_disarm(agent, p),
            MAV_CMD_NAV_TAKEOFF => self.takeoff(agent, p),
            MAV_CMD_NAV_LAND => agent.command(Command::Land),
            MAV_CMD_DO_FOLLOW => self.follow(agent, p),
            MAV_CMD_DO_REPOSITION => self.reposition(agent, p, int_frame),
            MAV_CMD_DO_ORBIT => self.orbit(agent, p, int_frame),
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
            MAV_CMD_REQUEST_MESSAGE => self.request_message(agent, p, extra),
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

    /// MAV_CMD_DO_REPOSITION: go to a point (and hold there).
    fn reposition(
        &self,
        agent: &mut Agent,
        p: [f32; 7],
        int_frame: Option<(MavFrame, i32, i32, f32)>,
    ) -> Outcome {
        let (home_z, here) = (agent.home_ned_m().z, agent.pos_ned_m());
        match setpoints::reposition(p, int_frame, &self.frame, home_z, here) {
            Some(c) => agent.command(c),
            None => Outcome::Denied,
        }
    }

    /// MAV_CMD_DO_ORBIT (PX4 reads a COMMAND_INT's z as AMSL whatever its
    /// frame).
    fn orbit(
        &self,
        agent: &mut Agent,
        p: [f32; 7],
        int_frame: Option<(MavFrame, i32, i32, f32)>,
    ) -> Outcome {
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

    /// MAV_CMD_REQUEST_MESSAGE: param1 the message ID, sent after the ACK.
    fn request_message(&self, agent: &Agent, p: [f32; 7], extra: &mut Vec<MavMessage>) -> Outcome {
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
    pub(super) fn takeoff(&self, agent: &mut Agent, p: [f32; 7]) -> Outcome {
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
    pub(super) fn follow(&self, agent: &mut Agent, p: [f32; 7]) -> Outcome {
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

/// MAV_CMD_COMPONENT_ARM_DISARM: param1 1 arms, 0 disarms (forced with
/// param2 [`FORCE_DISARM_MAGIC`]).
fn arm_disarm(agent: &mut Agent, p: [f32; 7]) -> Outcome {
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
