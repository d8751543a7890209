//! The streamed messages by ID ([`Endpoint::message`]) and those of the
//! vehicle's kinematic state: attitude, local and global position, GPS,
//! VFR_HUD, SYSTEM_TIME and the wind estimate.

use std::cell::{Cell, OnceCell};

use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::link::dialect::*;
use crate::link::endpoint::Endpoint;
use crate::link::endpoint::units::{cm_s, deg_e7, heading_cdeg};
use crate::link::mission::MissionProtocol;
use crate::math::{Real, Vector3};
use crate::vehicle::Agent;
use mavlink::MessageData;

use super::flavor_sends;
use super::health::{
    battery_status, ekf_status_report, estimator_status, extended_sys_state, sys_status,
};
use super::sensors::{highres_imu, scaled_imu, scaled_pressure};

/// What several messages of one tick read, worked out once for them all:
/// the Euler angles (ATTITUDE, GLOBAL_POSITION_INT's and VFR_HUD's
/// heading) and the geodetic point of the last position converted
/// (GLOBAL_POSITION_INT, GPS_RAW_INT). The values are those each message
/// would compute itself, so the messages are the same bit for bit.
#[derive(Debug, Default)]
pub(in crate::link::endpoint) struct TickShared {
    euler: OnceCell<(Real, Real, Real)>,
    geo: Cell<Option<([u64; 3], GeoPoint)>>,
}

impl TickShared {
    /// The agent's attitude as nalgebra's Euler angles (roll, pitch, yaw).
    fn euler(&self, agent: &Agent) -> (Real, Real, Real) {
        *self.euler.get_or_init(|| agent.attitude().euler_angles())
    }

    /// `frame.to_geo(pos)`, converted once for the same position (bit for
    /// bit) within the tick.
    fn to_geo(&self, frame: &LocalFrame, pos: &Vector3) -> GeoPoint {
        let key = [pos.x.to_bits(), pos.y.to_bits(), pos.z.to_bits()];
        if let Some((k, g)) = self.geo.get()
            && k == key
        {
            return g;
        }
        let g = frame.to_geo(pos);
        self.geo.set(Some((key, g)));
        g
    }
}

impl Endpoint {
    /// The message `msg_id` with the agent's current values, if this
    /// endpoint can produce it.
    pub fn message(&self, agent: &Agent, msg_id: u32) -> Option<MavMessage> {
        let mut made = None;
        self.message_into(agent, msg_id, &TickShared::default(), |m| made = Some(m));
        made
    }

    /// [`Endpoint::message`] with the values a tick's messages share,
    /// handed to `put` (the tick pushes it into its list). Inlined into
    /// the tick, this spares the `Option` the tick used to unwrap.
    #[inline(always)]
    pub(in crate::link::endpoint) fn message_into(
        &self,
        agent: &Agent,
        msg_id: u32,
        shared: &TickShared,
        put: impl FnOnce(MavMessage),
    ) {
        if !flavor_sends(self.flavor, msg_id) {
            return;
        }
        let t_ms = (agent.time_s() * 1000.0).round() as u32;
        put(match msg_id {
            HEARTBEAT_DATA::ID => self.heartbeat(agent),
            SYS_STATUS_DATA::ID => sys_status(agent),
            ATTITUDE_DATA::ID => attitude(agent, shared.euler(agent), t_ms),
            ATTITUDE_QUATERNION_DATA::ID => attitude_quaternion(agent, t_ms),
            LOCAL_POSITION_NED_DATA::ID if !agent.position_valid() => return,
            LOCAL_POSITION_NED_DATA::ID => local_position_ned(agent, t_ms),
            // PX4 publishes no global position without one.
            GLOBAL_POSITION_INT_DATA::ID if !agent.position_valid() => return,
            GLOBAL_POSITION_INT_DATA::ID => self.global_position_int(agent, shared, t_ms),
            GPS_RAW_INT_DATA::ID if agent.sensors_modelled() => self.gps_raw_int_modelled(agent),
            GPS_RAW_INT_DATA::ID => self.gps_raw_int(agent, shared),
            HIGHRES_IMU_DATA::ID => highres_imu(agent, self.frame.origin().alt_msl_m),
            SCALED_IMU_DATA::ID => scaled_imu(agent, t_ms),
            VFR_HUD_DATA::ID => self.vfr_hud(agent, shared.euler(agent).2),
            EXTENDED_SYS_STATE_DATA::ID => extended_sys_state(agent),
            BATTERY_STATUS_DATA::ID => battery_status(agent),
            HOME_POSITION_DATA::ID => self.home_position(agent),
            SYSTEM_TIME_DATA::ID => MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
                time_unix_usec: self.epoch_unix_us + (agent.time_s() * 1e6) as u64,
                time_boot_ms: t_ms,
            }),
            AUTOPILOT_VERSION_DATA::ID => self.autopilot_version(),
            MISSION_CURRENT_DATA::ID => MissionProtocol::mission_current(agent),
            RC_CHANNELS_DATA::ID => self.rc_channels(agent, t_ms),
            RC_CHANNELS_RAW_DATA::ID => self.rc_channels_raw(agent, t_ms),
            GPS_GLOBAL_ORIGIN_DATA::ID if !agent.position_valid() => return,
            GPS_GLOBAL_ORIGIN_DATA::ID => self.gps_global_origin(agent),
            EKF_STATUS_REPORT_DATA::ID => ekf_status_report(agent),
            ESTIMATOR_STATUS_DATA::ID => estimator_status(agent),
            SCALED_PRESSURE_DATA::ID => scaled_pressure(agent, t_ms),
            WIND_COV_DATA::ID => self.wind_cov(agent),
            _ => return,
        });
    }

    /// VFR_HUD: air and ground speed, altitude MSL, climb, heading and
    /// throttle.
    fn vfr_hud(&self, agent: &Agent, yaw: Real) -> MavMessage {
        let (pos, vel) = (agent.pos_ned_m(), agent.vel_ned_mps());
        MavMessage::VFR_HUD(VFR_HUD_DATA {
            airspeed: agent.airspeed_mps() as f32,
            groundspeed: vel.xy().norm() as f32,
            alt: (self.frame.origin().alt_msl_m - pos.z) as f32,
            climb: -vel.z as f32,
            heading: (heading_cdeg(yaw) / 100) as i16,
            throttle: (agent.throttle() * 100.0).round() as u16,
        })
    }

    /// WIND_COV: the wind the vehicle feels, NED, at its altitude MSL.
    fn wind_cov(&self, agent: &Agent) -> MavMessage {
        let w = agent.wind_ned_mps();
        MavMessage::WIND_COV(WIND_COV_DATA {
            time_usec: (agent.time_s() * 1e6) as u64,
            wind_x: w.x as f32,
            wind_y: w.y as f32,
            wind_z: w.z as f32,
            var_horiz: 0.0,
            var_vert: 0.0,
            wind_alt: (self.frame.origin().alt_msl_m - agent.pos_ned_m().z) as f32,
            horiz_accuracy: 0.0,
            vert_accuracy: 0.0,
        })
    }
}

/// ATTITUDE: Euler angles and body rates (FRD).
fn attitude(agent: &Agent, (roll, pitch, yaw): (Real, Real, Real), t_ms: u32) -> MavMessage {
    let rates = agent.rates_frd_radps();
    MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: t_ms,
        roll: roll as f32,
        pitch: pitch as f32,
        yaw: yaw as f32,
        rollspeed: rates.x as f32,
        pitchspeed: rates.y as f32,
        yawspeed: rates.z as f32,
    })
}

/// ATTITUDE_QUATERNION: the attitude quaternion and body rates (FRD).
fn attitude_quaternion(agent: &Agent, t_ms: u32) -> MavMessage {
    let att = agent.attitude();
    let rates = agent.rates_frd_radps();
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

/// LOCAL_POSITION_NED in the vehicle's own frame (its origin: where it
/// first had a position).
fn local_position_ned(agent: &Agent, t_ms: u32) -> MavMessage {
    let pos = agent.estimate_pos_ned_m() - agent.local_origin_ned_m();
    let vel = agent.vel_ned_mps();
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

impl Endpoint {
    fn global_position_int(&self, agent: &Agent, shared: &TickShared, t_ms: u32) -> MavMessage {
        let (pos, vel, home) = (
            agent.estimate_pos_ned_m(),
            agent.vel_ned_mps(),
            agent.home_ned_m(),
        );
        let yaw = shared.euler(agent).2;
        let g = shared.to_geo(&self.frame, &pos);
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

    /// GPS_RAW_INT from the GPS model: its latest solution, eph/epv and
    /// h_acc/v_acc from its σ; no fix (0 satellites, position 0) while it
    /// delivers none.
    fn gps_raw_int_modelled(&self, agent: &Agent) -> MavMessage {
        let time_usec = (agent.time_s() * 1e6) as u64;
        let Some(f) = agent.sensor_readings().gps else {
            return MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec,
                eph: u16::MAX,
                epv: u16::MAX,
                vel: u16::MAX,
                cog: u16::MAX,
                fix_type: GpsFixType::GPS_FIX_TYPE_NO_FIX,
                satellites_visible: 0,
                ..GPS_RAW_INT_DATA::default()
            });
        };
        let g = self.frame.to_geo(&f.pos_ned_m);
        let v = f.vel_ned_mps;
        let cm = |m: Real| (m * 100.0).round().clamp(1.0, 65_534.0) as u16;
        let mm = |m: Real| (m * 1000.0).round().clamp(1.0, 4.0e9) as u32;
        MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
            time_usec,
            lat: deg_e7(g.lat_deg),
            lon: deg_e7(g.lon_deg),
            alt: (g.alt_msl_m * 1000.0).round() as i32,
            eph: cm(f.eph_m),
            epv: cm(f.epv_m),
            vel: (v.xy().norm() * 100.0).round().min(65_534.0) as u16,
            cog: heading_cdeg(v.y.atan2(v.x)),
            fix_type: match f.fix {
                crate::vehicle::sensors::GpsFix::NoFix => GpsFixType::GPS_FIX_TYPE_NO_FIX,
                crate::vehicle::sensors::GpsFix::Fix3d => GpsFixType::GPS_FIX_TYPE_3D_FIX,
            },
            satellites_visible: f.satellites,
            alt_ellipsoid: (g.alt_msl_m * 1000.0).round() as i32,
            h_acc: mm(f.eph_m),
            v_acc: mm(f.epv_m),
            vel_acc: 200,
            hdg_acc: 0,
            yaw: 0,
        })
    }

    fn gps_raw_int(&self, agent: &Agent, shared: &TickShared) -> MavMessage {
        let (pos, vel) = (agent.pos_ned_m(), agent.vel_ned_mps());
        let g = shared.to_geo(&self.frame, &pos);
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
}
