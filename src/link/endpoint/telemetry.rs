//! Telemetry: the streams scheduled in simulated time, the events
//! announced, and the messages that describe a vehicle.

use super::units::{cm_s, deg_e7, heading_cdeg, statustext};
use super::{Endpoint, LinkSel};
use crate::link::dialect::*;
use crate::link::flavor::Flavor;
use crate::link::ids::LinkIndex;
use crate::link::mission::MissionProtocol;
use crate::math::Real;
use crate::vehicle::{
    Agent, BatteryLevel, BatteryReading, Event, FlightMode, LandedState, Traffic, VehicleKind,
};
use mavlink::MessageData;

/// One telemetry stream on one link.
#[derive(Debug, Clone, Copy)]
pub(super) struct StreamLink {
    /// Current interval, s; ≤ 0 disables.
    pub(super) interval_s: Real,
    pub(super) next_due_s: Real,
}

/// One telemetry stream, scheduled on each of the vehicle's links.
#[derive(Debug, Clone, Copy)]
pub(super) struct Stream {
    pub(super) msg_id: u32,
    /// On the GCS link (0) and on the API link (1).
    pub(super) links: [StreamLink; 2],
}

/// When one link's streams next go out. They leave together, on a grid as
/// fine as the link's fastest stream, so the frames due between two grid
/// points share one datagram; each stream keeps its own schedule and
/// leaves at the first grid point at or after its due time, so its average
/// rate is kept (a 30 Hz stream on a 100 Hz grid leaves 30 or 40 ms apart).
#[derive(Debug, Clone, Copy)]
pub(super) struct StreamGrid {
    pub(super) period_s: Real,
    pub(super) next_due_s: Real,
}

/// The streams and their default rates (Hz; 0 off): for the PX4 flavor on
/// the GCS link (PX4's "normal" set, as `mavlink start -u 18570` in SITL)
/// and on the API link (PX4's "onboard" set, as `-m onboard` on 14580),
/// from `streams_mode_normal` / `streams_mode_onboard` in PX4's
/// `mavlink_main.cpp` (an "unlimited" GPS_RAW_INT there is every GPS
/// sample: 10 Hz here); and for the ArduPilot flavor, on both links.
pub(super) const STREAMS: &[(u32, [Real; 2], Real)] = &[
    (HEARTBEAT_DATA::ID, [1.0, 1.0], 1.0),
    (SYS_STATUS_DATA::ID, [1.0, 5.0], 1.0),
    (ATTITUDE_DATA::ID, [15.0, 100.0], 50.0),
    (ATTITUDE_QUATERNION_DATA::ID, [10.0, 50.0], 50.0),
    (LOCAL_POSITION_NED_DATA::ID, [1.0, 30.0], 30.0),
    (GLOBAL_POSITION_INT_DATA::ID, [5.0, 50.0], 30.0),
    (GPS_RAW_INT_DATA::ID, [5.0, 10.0], 5.0),
    (VFR_HUD_DATA::ID, [4.0, 10.0], 4.0),
    (EXTENDED_SYS_STATE_DATA::ID, [1.0, 5.0], 2.0),
    (BATTERY_STATUS_DATA::ID, [0.5, 0.5], 1.0),
    (HOME_POSITION_DATA::ID, [0.5, 0.5], 0.5),
    (SYSTEM_TIME_DATA::ID, [0.0, 1.0], 1.0),
    // PX4's mission manager sends it on every link (1 Hz while idle).
    (MISSION_CURRENT_DATA::ID, [1.0, 1.0], 1.0),
    (RC_CHANNELS_DATA::ID, [5.0, 20.0], 2.0),
    (SCALED_PRESSURE_DATA::ID, [1.0, 1.0], 1.0),
    (WIND_COV_DATA::ID, [0.5, 10.0], 1.0),
    (HIGHRES_IMU_DATA::ID, [0.0, 50.0], 50.0),
    (SCALED_IMU_DATA::ID, [0.0, 0.0], 10.0),
    (EKF_STATUS_REPORT_DATA::ID, [0.0, 0.0], 1.0),
    (ESTIMATOR_STATUS_DATA::ID, [0.5, 1.0], 0.0),
    (RC_CHANNELS_RAW_DATA::ID, [0.0, 0.0], 2.0),
];

/// The default rate (Hz; 0 off) of stream `msg_id` on link `link` for `flavor`, from [`STREAMS`]; 0 for a message not streamed.
pub(super) fn default_rate_hz(flavor: Flavor, link: LinkIndex, msg_id: u32) -> Real {
    STREAMS
        .iter()
        .find(|s| s.0 == msg_id)
        .map_or(0.0, |&(_, px4, ardupilot)| match flavor {
            Flavor::Px4 => px4[link.get()],
            Flavor::Ardupilot => ardupilot,
        })
}

/// An interval (s) for a rate (Hz): ≤ 0 (off) for a rate of 0.
pub(super) fn interval_for(hz: Real) -> Real {
    if hz > 0.0 { 1.0 / hz } else { -1.0 }
}

/// The grid a link's streams leave on: as fine as its fastest enabled
/// stream (the heartbeat's 1 s at the coarsest).
pub(super) fn grid_period_s(streams: &[Stream], link: LinkIndex) -> Real {
    streams
        .iter()
        .map(|s| s.links[link.get()].interval_s)
        .filter(|&i| i > 0.0)
        .fold(1.0, Real::min)
}

/// The streams only one flavor sends: ArduPilot's EKF_STATUS_REPORT (its
/// EXTRA3 group) and RC_CHANNELS_RAW (its RC_CHANNELS group), PX4's
/// ESTIMATOR_STATUS (`mavlink_main.cpp`, 0.5 Hz).
pub(super) fn flavor_sends(flavor: Flavor, msg_id: u32) -> bool {
    match msg_id {
        EKF_STATUS_REPORT_DATA::ID | RC_CHANNELS_RAW_DATA::ID => flavor == Flavor::Ardupilot,
        ESTIMATOR_STATUS_DATA::ID => flavor == Flavor::Px4,
        _ => true,
    }
}

/// The streams that run by default only for a vehicle whose sensors are
/// modelled (`[sensors]` in its params); any vehicle sends them on
/// request (SET_MESSAGE_INTERVAL, ArduPilot RAW_SENSORS).
pub(super) const SENSOR_MODEL_STREAMS: &[u32] = &[HIGHRES_IMU_DATA::ID, SCALED_IMU_DATA::ID];

impl Endpoint {
    /// Pushes the telemetry due at the agent's current time, and announces
    /// its events (a HEARTBEAT right after a mode or arming change).
    pub fn tick(&mut self, agent: &mut Agent, out: &mut Vec<(LinkSel, MavMessage)>) {
        let now = agent.time_s();
        let heartbeat_now = self.announce_events(agent, out);
        if heartbeat_now {
            out.push((LinkSel::Both, self.heartbeat(agent)));
        }
        // GPS_GLOBAL_ORIGIN once the origin is known, and again whenever it
        // moves (PX4's stream sends on change only; GPS_GLOBAL_ORIGIN.hpp).
        if agent.position_valid() {
            let origin = agent.local_origin_ned_m();
            if self.origin_announced != Some(origin) {
                self.origin_announced = Some(origin);
                out.push((LinkSel::Both, self.gps_global_origin(agent)));
            }
        }
        self.rc_override_tick(agent);
        self.mission.tick(agent, out);
        // Streams any pending PARAM_REQUEST_LIST at a bounded rate.
        self.params.tick(agent, out);
        // Each link's streams leave together on its grid (see StreamGrid).
        let mut go = [false; 2];
        for (g, go) in self.grids.iter_mut().zip(&mut go) {
            if now + 1e-9 >= g.next_due_s {
                *go = true;
                let next = g.next_due_s + g.period_s;
                g.next_due_s = if next < now { now + g.period_s } else { next };
            }
        }
        if go[0] || go[1] {
            for i in 0..self.streams.len() {
                let mut due = [false; 2];
                for l in 0..2 {
                    let s = &mut self.streams[i].links[l];
                    if !go[l] || s.interval_s <= 0.0 || now + 1e-9 < s.next_due_s {
                        continue;
                    }
                    let next = s.next_due_s + s.interval_s;
                    s.next_due_s = if next < now { now + s.interval_s } else { next };
                    due[l] = true;
                }
                let sel = match due {
                    [true, true] => LinkSel::Both,
                    [true, false] => LinkSel::Only(LinkIndex::GCS),
                    [false, true] => LinkSel::Only(LinkIndex::API),
                    [false, false] => continue,
                };
                let msg_id = self.streams[i].msg_id;
                if msg_id == HEARTBEAT_DATA::ID && heartbeat_now {
                    continue;
                }
                if let Some(m) = self.message(agent, msg_id) {
                    out.push((sel, m));
                }
            }
        }
        self.sensor_streams(agent, out);
    }

    /// DISTANCE_SENSOR and OBSTACLE_DISTANCE at the sensor rate for a
    /// vehicle with range sensors, and ADSB_VEHICLE for each neighbour at
    /// 1 Hz for one with traffic.
    fn sensor_streams(&mut self, agent: &Agent, out: &mut Vec<(LinkSel, MavMessage)>) {
        let cfg = agent.config().sensors;
        if !cfg.any() {
            return;
        }
        let now = agent.time_s();
        let due = |next: &mut Real, interval_s: Real| {
            if now + 1e-9 < *next {
                return false;
            }
            let n = *next + interval_s;
            *next = if n < now { now + interval_s } else { n };
            true
        };
        if cfg.has_range_sensors() && due(&mut self.sensors_next_due_s, 1.0 / cfg.rate_hz) {
            out.extend(
                sensor_messages(agent)
                    .into_iter()
                    .map(|m| (LinkSel::Both, m)),
            );
        }
        if cfg.adsb_range_m.is_some() && due(&mut self.adsb_next_due_s, ADSB_INTERVAL_S) {
            for t in agent.traffic() {
                out.push((LinkSel::Both, self.adsb_vehicle(t)));
            }
        }
    }

    /// ADSB_VEHICLE of one neighbour: its sysid as the ICAO address,
    /// callsign `MAVSW<sysid>`, position through this endpoint's frame.
    pub fn adsb_vehicle(&self, t: &Traffic) -> MavMessage {
        let g = self.frame.to_geo(&t.pos_ned_m);
        let v = t.vel_ned_mps;
        MavMessage::ADSB_VEHICLE(ADSB_VEHICLE_DATA {
            ICAO_address: t.fleet_id,
            lat: deg_e7(g.lat_deg),
            lon: deg_e7(g.lon_deg),
            altitude: (g.alt_msl_m * 1000.0).round() as i32,
            heading: heading_cdeg(t.heading_rad),
            hor_velocity: (v.xy().norm() * 100.0).round().min(65_535.0) as u16,
            ver_velocity: cm_s(-v.z),
            flags: AdsbFlags::ADSB_FLAGS_VALID_COORDS
                | AdsbFlags::ADSB_FLAGS_VALID_ALTITUDE
                | AdsbFlags::ADSB_FLAGS_VALID_HEADING
                | AdsbFlags::ADSB_FLAGS_VALID_VELOCITY
                | AdsbFlags::ADSB_FLAGS_VALID_CALLSIGN
                | AdsbFlags::ADSB_FLAGS_SIMULATED,
            squawk: 0,
            altitude_type: AdsbAltitudeType::ADSB_ALTITUDE_TYPE_GEOMETRIC,
            callsign: format!("MAVSW{}", t.fleet_id).as_str().into(),
            emitter_type: AdsbEmitterType::ADSB_EMITTER_TYPE_UAV,
            tslc: 1,
        })
    }

    /// Turns the agent's events into STATUSTEXTs and mission messages;
    /// true when one calls for a HEARTBEAT at once (a mode or arming
    /// change).
    fn announce_events(&mut self, agent: &mut Agent, out: &mut Vec<(LinkSel, MavMessage)>) -> bool {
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
                Event::BatteryLevel {
                    level,
                    voltage_v,
                    consumed_mah,
                } => {
                    let (severity, text) =
                        self.flavor
                            .battery_level_text(level, voltage_v, consumed_mah);
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                Event::BatteryFailsafe(mode) => {
                    let (severity, text) = self.flavor.battery_failsafe_text(mode);
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                Event::DatalinkRegained => {
                    let (severity, text) = self.flavor.datalink_regained_text();
                    out.push((LinkSel::Both, statustext(severity, text)));
                }
                Event::FenceBreach { breach, .. } => {
                    let (severity, text) = self.flavor.fence_breach_text(&breach);
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                // Each comes with its Text event (the STATUSTEXT).
                Event::Collision(_)
                | Event::Crashed { .. }
                | Event::Stopped { .. }
                | Event::Fault(_) => {}
            }
        }
        heartbeat_now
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
            custom_mode: self.custom_mode(agent),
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

    pub(super) fn autopilot_version(&self) -> MavMessage {
        let caps = match self.flavor {
            Flavor::Px4 => PX4_CAPABILITIES,
            Flavor::Ardupilot => ARDUPILOT_CAPABILITIES,
        };
        MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
            capabilities: caps,
            uid: 0x4d41_5653_0000_0000 | u64::from(self.sysid.get()),
            flight_sw_version: match self.flavor {
                Flavor::Px4 => PX4_VERSION,
                Flavor::Ardupilot => ARDUPILOT_VERSION,
            },
            ..AUTOPILOT_VERSION_DATA::default()
        })
    }

    /// GPS_GLOBAL_ORIGIN: where the vehicle's local frame has its origin
    /// (PX4 `GPS_GLOBAL_ORIGIN.hpp`: the EKF's reference; ArduPilot
    /// `send_gps_global_origin`: the EKF origin).
    pub(super) fn gps_global_origin(&self, agent: &Agent) -> MavMessage {
        let g = self.frame.to_geo(&agent.local_origin_ned_m());
        MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
            latitude: deg_e7(g.lat_deg),
            longitude: deg_e7(g.lon_deg),
            altitude: (g.alt_msl_m * 1000.0).round() as i32,
            time_usec: 0,
        })
    }

    /// HOME_POSITION: home's latitude, longitude and altitude, and its
    /// position in the vehicle's local frame (as PX4's HOME_POSITION.hpp
    /// and ArduPilot's `send_home_position`, which measures it from the
    /// EKF origin).
    pub(super) fn home_position(&self, agent: &Agent) -> MavMessage {
        let home = agent.home_ned_m();
        let g = self.frame.to_geo(&home);
        let local = home - agent.local_origin_ned_m();
        MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: deg_e7(g.lat_deg),
            longitude: deg_e7(g.lon_deg),
            altitude: (g.alt_msl_m * 1000.0).round() as i32,
            x: local.x as f32,
            y: local.y as f32,
            z: local.z as f32,
            q: [1.0, 0.0, 0.0, 0.0],
            time_usec: (agent.time_s() * 1e6) as u64,
            ..HOME_POSITION_DATA::default()
        })
    }

    /// The message `msg_id` with the agent's current values, if this
    /// endpoint can produce it.
    pub fn message(&self, agent: &Agent, msg_id: u32) -> Option<MavMessage> {
        if !flavor_sends(self.flavor, msg_id) {
            return None;
        }
        let t_ms = (agent.time_s() * 1000.0).round() as u32;
        let pos = agent.pos_ned_m();
        let vel = agent.vel_ned_mps();
        let att = agent.attitude();
        let (roll, pitch, yaw) = att.euler_angles();
        let rates = agent.rates_frd_radps();
        Some(match msg_id {
            HEARTBEAT_DATA::ID => self.heartbeat(agent),
            SYS_STATUS_DATA::ID => sys_status(agent),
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
            LOCAL_POSITION_NED_DATA::ID if !agent.position_valid() => return None,
            LOCAL_POSITION_NED_DATA::ID => {
                // In the vehicle's own frame (its origin: where it first had
                // a position).
                let pos = agent.estimate_pos_ned_m() - agent.local_origin_ned_m();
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
            // PX4 publishes no global position without one.
            GLOBAL_POSITION_INT_DATA::ID if !agent.position_valid() => return None,
            GLOBAL_POSITION_INT_DATA::ID => self.global_position_int(agent, t_ms),
            GPS_RAW_INT_DATA::ID if agent.sensors_modelled() => self.gps_raw_int_modelled(agent),
            GPS_RAW_INT_DATA::ID => self.gps_raw_int(agent),
            HIGHRES_IMU_DATA::ID => highres_imu(agent, self.frame.origin().alt_msl_m),
            SCALED_IMU_DATA::ID => scaled_imu(agent, t_ms),
            VFR_HUD_DATA::ID => MavMessage::VFR_HUD(VFR_HUD_DATA {
                airspeed: agent.airspeed_mps() as f32,
                groundspeed: vel.xy().norm() as f32,
                alt: (self.frame.origin().alt_msl_m - pos.z) as f32,
                climb: -vel.z as f32,
                heading: (heading_cdeg(yaw) / 100) as i16,
                throttle: (agent.throttle() * 100.0).round() as u16,
            }),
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
            GPS_GLOBAL_ORIGIN_DATA::ID if !agent.position_valid() => return None,
            GPS_GLOBAL_ORIGIN_DATA::ID => self.gps_global_origin(agent),
            EKF_STATUS_REPORT_DATA::ID => ekf_status_report(agent),
            ESTIMATOR_STATUS_DATA::ID => estimator_status(agent),
            SCALED_PRESSURE_DATA::ID => scaled_pressure(agent, t_ms),
            WIND_COV_DATA::ID => {
                let w = agent.wind_ned_mps();
                MavMessage::WIND_COV(WIND_COV_DATA {
                    time_usec: (agent.time_s() * 1e6) as u64,
                    wind_x: w.x as f32,
                    wind_y: w.y as f32,
                    wind_z: w.z as f32,
                    var_horiz: 0.0,
                    var_vert: 0.0,
                    wind_alt: (self.frame.origin().alt_msl_m - pos.z) as f32,
                    horiz_accuracy: 0.0,
                    vert_accuracy: 0.0,
                })
            }
            _ => return None,
        })
    }
}

impl Endpoint {
    fn global_position_int(&self, agent: &Agent, t_ms: u32) -> MavMessage {
        let (pos, vel, home) = (
            agent.estimate_pos_ned_m(),
            agent.vel_ned_mps(),
            agent.home_ned_m(),
        );
        let yaw = agent.attitude().euler_angles().2;
        let g = self.frame.to_geo(&pos);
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

    fn gps_raw_int(&self, agent: &Agent) -> MavMessage {
        let (pos, vel) = (agent.pos_ned_m(), agent.vel_ned_mps());
        let g = self.frame.to_geo(&pos);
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

/// Each neighbour's ADSB_VEHICLE is sent once a second, s.
const ADSB_INTERVAL_S: Real = 1.0;

/// A distance in cm for the wire, saturating below `u16::MAX`.
fn dist_cm(m: Real) -> u16 {
    (m * 100.0).round().clamp(0.0, 65_534.0) as u16
}

/// The range-sensor messages of the agent's latest readings (as PX4's
/// collision prevention and terrain estimator consume them):
/// DISTANCE_SENSOR id 0 (down, PITCH_270) and id 1 (forward, NONE) for
/// the fitted rangefinders, and OBSTACLE_DISTANCE for a ring (BODY_FRD,
/// sector 0 forward, clockwise; UINT16_MAX beyond the ring's sectors).
/// Nothing in range reads `max_distance + 1`. Empty before the first
/// readings.
pub fn sensor_messages(agent: &Agent) -> Vec<MavMessage> {
    let cfg = agent.config().sensors;
    let p = agent.proximity();
    if p.time_s.is_nan() {
        return Vec::new();
    }
    let t_ms = (p.time_s * 1000.0).round() as u32;
    let (min_cm, max_cm) = (
        dist_cm(crate::vehicle::SENSOR_MIN_RANGE_M),
        dist_cm(cfg.max_range_m),
    );
    let reading = |r: Option<Real>| r.map_or(max_cm + 1, dist_cm);
    let distance = |id: u8, r: Option<Real>, orientation| {
        MavMessage::DISTANCE_SENSOR(DISTANCE_SENSOR_DATA {
            time_boot_ms: t_ms,
            min_distance: min_cm,
            max_distance: max_cm,
            current_distance: reading(r),
            mavtype: MavDistanceSensor::MAV_DISTANCE_SENSOR_LASER,
            id,
            orientation,
            covariance: 0,
            horizontal_fov: 0.0,
            vertical_fov: 0.0,
            quaternion: [0.0; 4],
            signal_quality: if r.is_some() { 100 } else { 0 },
        })
    };
    let mut out = Vec::new();
    if cfg.rangefinder_down {
        out.push(distance(
            0,
            p.down_m,
            MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270,
        ));
    }
    if cfg.rangefinder_forward {
        out.push(distance(
            1,
            p.forward_m,
            MavSensorOrientation::MAV_SENSOR_ROTATION_NONE,
        ));
    }
    if cfg.ring_sectors > 0 {
        let mut distances = [u16::MAX; 72];
        for (d, r) in distances.iter_mut().zip(&p.ring_m) {
            *d = reading(*r);
        }
        out.push(MavMessage::OBSTACLE_DISTANCE(OBSTACLE_DISTANCE_DATA {
            time_usec: (p.time_s * 1e6).round() as u64,
            distances,
            min_distance: min_cm,
            max_distance: max_cm,
            sensor_type: MavDistanceSensor::MAV_DISTANCE_SENSOR_LASER,
            increment: (360 / u16::from(cfg.ring_sectors)).min(255) as u8,
            increment_f: cfg.ring_increment_rad().to_degrees() as f32,
            angle_offset: 0.0,
            frame: MavFrame::MAV_FRAME_BODY_FRD,
        }));
    }
    out
}

/// The SYS_STATUS sensor bits of a healthy vehicle: gyro, accelerometer,
/// magnetometer, barometer, GPS, AHRS, battery and the pre-arm checks,
/// present, enabled and healthy. The geofence bit ([`GEOFENCE_SENSOR`]) is
/// added only while a fence is loaded.
pub const HEALTHY_SENSORS: MavSysStatusSensor = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
    .union(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL)
    .union(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG)
    .union(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE)
    .union(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS)
    .union(MavSysStatusSensor::MAV_SYS_STATUS_AHRS)
    .union(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_BATTERY)
    .union(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK);

/// The SYS_STATUS geofence bit: present while the vehicle has a fence
/// (zones from the FENCE list or the scenario, or an altitude limit),
/// enabled while that fence is checked (FENCE_ENABLE 1, GF_ACTION or
/// FENCE_ACTION not "none"), healthy unless breached (ArduPilot reports a
/// fence present only when one is set up, and healthy whenever it is not
/// breached: a cleared health bit is what MAVProxy announces as "fence
/// breach").
pub const GEOFENCE_SENSOR: MavSysStatusSensor = MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;

/// The SYS_STATUS sensor bits of `agent` that are present:
/// [`HEALTHY_SENSORS`], plus [`GEOFENCE_SENSOR`] while it has a fence.
pub fn sensor_bits(agent: &Agent) -> MavSysStatusSensor {
    if agent.has_fence() {
        HEALTHY_SENSORS.union(GEOFENCE_SENSOR)
    } else {
        HEALTHY_SENSORS
    }
}

/// The SYS_STATUS sensor bits of `agent` that are enabled: the present
/// ones, less [`GEOFENCE_SENSOR`] while the fence is not checked.
pub fn enabled_bits(agent: &Agent) -> MavSysStatusSensor {
    if agent.fence_enabled() {
        HEALTHY_SENSORS.union(GEOFENCE_SENSOR)
    } else {
        HEALTHY_SENSORS
    }
}

/// The SYS_STATUS sensor bits of `agent` that are healthy: all but
/// [`GEOFENCE_SENSOR`] while the fence is breached.
pub fn health_bits(agent: &Agent) -> MavSysStatusSensor {
    let mut bits = if agent.fence_breach().is_some() {
        HEALTHY_SENSORS
    } else {
        HEALTHY_SENSORS.union(GEOFENCE_SENSOR)
    };
    if agent.sensors_modelled() {
        use crate::vehicle::sensors::SensorId as S;
        for (id, bit) in [
            (S::Gyro, MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO),
            (S::Accel, MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL),
            (S::Mag, MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG),
            (
                S::Baro,
                MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
            ),
            (S::Gps, MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS),
        ] {
            if !agent.sensor_healthy(id) {
                bits.remove(bit);
            }
        }
    }
    bits
}

/// The AUTOPILOT_VERSION capabilities a PX4 vehicle reports: mission
/// float and int, param float, COMMAND_INT, bytewise param encoding, the
/// attitude and local/global position setpoints, MAVLink 2, fence and
/// rally (57 823).
pub const PX4_CAPABILITIES: MavProtocolCapability =
    COMMON_CAPABILITIES.union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE);

/// The AUTOPILOT_VERSION capabilities an ArduPilot vehicle reports: as
/// PX4, but C-cast param encoding instead of bytewise (188 879).
pub const ARDUPILOT_CAPABILITIES: MavProtocolCapability =
    COMMON_CAPABILITIES.union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST);

/// The capabilities both flavors report.
const COMMON_CAPABILITIES: MavProtocolCapability =
    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY);

/// The battery current reported, cA (clamped to the i16 range).
fn current_battery_ca(r: &BatteryReading) -> i16 {
    (r.current_a * 100.0).round().clamp(0.0, 32_767.0) as i16
}

/// The battery voltage reported, mV (clamped to the u16 range, below
/// UINT16_MAX which means unknown).
fn millivolts(v: Real) -> u16 {
    (v * 1000.0).round().clamp(0.0, 65_534.0) as u16
}

/// The remaining fraction as a percentage, 0..100.
fn percent(remaining: Real) -> i8 {
    (remaining * 100.0).round().clamp(0.0, 100.0) as i8
}

/// The PWM of a stick, µs: 1000..2000, 1500 centred.
fn pwm(v: f64) -> u16 {
    (1500.0 + 500.0 * v.clamp(-1.0, 1.0)).round() as u16
}

/// The flight software version PX4 flavors report: 1.15.0, official
/// (`(major << 24) | (minor << 16) | (patch << 8) | FIRMWARE_VERSION_TYPE`).
pub const PX4_VERSION: u32 = 0x010F_00FF;
/// The flight software version ArduPilot flavors report: 4.5.7, official
/// (ArduCopter, ArduPlane and Rover share the number; ArduPilot builds it
/// from `FW_MAJOR`, `FW_MINOR`, `FW_PATCH` and `FW_TYPE` the same way).
pub const ARDUPILOT_VERSION: u32 = 0x0405_07FF;

/// EKF_STATUS_REPORT as ArduPilot's EKF3 fills it
/// (`NavEKF3_core::send_status_report`, flags from its filter status):
/// with a position, attitude, velocities, relative and absolute horizontal
/// position, vertical position and their predictions (831, what SITL
/// reports on the ground and in flight); without one, attitude, vertical
/// velocity and position, in constant-position mode. Variances from the
/// GPS figures (small: its innovations are consistent).
fn ekf_status_report(agent: &Agent) -> MavMessage {
    use EkfStatusFlags as F;
    let flags = if agent.position_valid() {
        F::EKF_ATTITUDE
            | F::EKF_VELOCITY_HORIZ
            | F::EKF_VELOCITY_VERT
            | F::EKF_POS_HORIZ_REL
            | F::EKF_POS_HORIZ_ABS
            | F::EKF_POS_VERT_ABS
            | F::EKF_PRED_POS_HORIZ_REL
            | F::EKF_PRED_POS_HORIZ_ABS
    } else {
        F::EKF_ATTITUDE | F::EKF_VELOCITY_VERT | F::EKF_POS_VERT_ABS | F::EKF_CONST_POS_MODE
    };
    let (vel, pos) = if agent.position_valid() {
        (0.02, 0.02)
    } else {
        (1.0, 1.0)
    };
    MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
        velocity_variance: vel,
        pos_horiz_variance: pos,
        pos_vert_variance: 0.02,
        compass_variance: 0.01,
        terrain_alt_variance: 0.0,
        flags,
        airspeed_variance: 0.0,
    })
}

/// ESTIMATOR_STATUS as PX4 streams it (`ESTIMATOR_STATUS.hpp`: the EKF2
/// solution status flags and test ratios): with a position, attitude,
/// velocities, horizontal position (relative and absolute), vertical
/// position and their predictions; without one, attitude and vertical
/// state only.
fn estimator_status(agent: &Agent) -> MavMessage {
    use EstimatorStatusFlags as F;
    let valid = agent.position_valid();
    let flags = if valid {
        F::ESTIMATOR_ATTITUDE
            | F::ESTIMATOR_VELOCITY_HORIZ
            | F::ESTIMATOR_VELOCITY_VERT
            | F::ESTIMATOR_POS_HORIZ_REL
            | F::ESTIMATOR_POS_HORIZ_ABS
            | F::ESTIMATOR_POS_VERT_ABS
            | F::ESTIMATOR_PRED_POS_HORIZ_REL
            | F::ESTIMATOR_PRED_POS_HORIZ_ABS
    } else {
        F::ESTIMATOR_ATTITUDE | F::ESTIMATOR_VELOCITY_VERT | F::ESTIMATOR_POS_VERT_ABS
    };
    let n = agent.sensor_noise();
    let h = (n.gps_bias_sigma_h_m.hypot(n.gps_noise_h_m) as f32).max(0.5);
    let v = (n.gps_bias_sigma_v_m.hypot(n.gps_noise_v_m) as f32).max(0.8);
    MavMessage::ESTIMATOR_STATUS(ESTIMATOR_STATUS_DATA {
        time_usec: (agent.time_s() * 1e6) as u64,
        vel_ratio: 0.05,
        pos_horiz_ratio: if valid { 0.05 } else { 1.0 },
        pos_vert_ratio: 0.05,
        mag_ratio: 0.05,
        hagl_ratio: 0.0,
        tas_ratio: 0.0,
        pos_horiz_accuracy: h,
        pos_vert_accuracy: v,
        flags,
    })
}

/// How long an RC_CHANNELS_OVERRIDE holds after the last one, s
/// (ArduPilot RC_OVERRIDE_TIME default 3 s).
pub const RC_OVERRIDE_TIME_S: Real = 3.0;

impl Endpoint {
    /// The RC input the vehicle reports, channels 1–18, µs (UINT16_MAX:
    /// none): an RC_CHANNELS_OVERRIDE in force, else the sticks (1–4
    /// roll, pitch with forward low as transmitters send channel 2,
    /// throttle, yaw) while fresh; and the channel count.
    fn rc_input(&self, agent: &Agent) -> ([u16; 18], u8) {
        let mut ch = [u16::MAX; 18];
        let mut count = 0u8;
        if let Some(s) = agent.sticks_fresh() {
            ch[0] = pwm(s.roll);
            ch[1] = pwm(-s.pitch);
            ch[2] = pwm(2.0 * s.throttle - 1.0);
            ch[3] = pwm(s.yaw);
            count = 4;
        }
        if self.rc_override_active(agent) {
            for (i, v) in self.rc_override.values.iter().enumerate() {
                if let Some(v) = v {
                    ch[i] = *v;
                    count = count.max(i as u8 + 1);
                }
            }
        }
        (ch, count)
    }

    /// RC_CHANNELS from [`Endpoint::rc_input`]: none (count 0, all
    /// UINT16_MAX) without sticks or overrides.
    fn rc_channels(&self, agent: &Agent, t_ms: u32) -> MavMessage {
        let (c, count) = self.rc_input(agent);
        MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
            time_boot_ms: t_ms,
            chancount: count,
            chan1_raw: c[0],
            chan2_raw: c[1],
            chan3_raw: c[2],
            chan4_raw: c[3],
            chan5_raw: c[4],
            chan6_raw: c[5],
            chan7_raw: c[6],
            chan8_raw: c[7],
            chan9_raw: c[8],
            chan10_raw: c[9],
            chan11_raw: c[10],
            chan12_raw: c[11],
            chan13_raw: c[12],
            chan14_raw: c[13],
            chan15_raw: c[14],
            chan16_raw: c[15],
            chan17_raw: c[16],
            chan18_raw: c[17],
            rssi: u8::MAX,
        })
    }

    /// RC_CHANNELS_RAW, channels 1–8 of [`Endpoint::rc_input`], port 0 (as
    /// ArduPilot sends it for DroneKit and OSDs).
    fn rc_channels_raw(&self, agent: &Agent, t_ms: u32) -> MavMessage {
        let (c, _) = self.rc_input(agent);
        MavMessage::RC_CHANNELS_RAW(RC_CHANNELS_RAW_DATA {
            time_boot_ms: t_ms,
            chan1_raw: c[0],
            chan2_raw: c[1],
            chan3_raw: c[2],
            chan4_raw: c[3],
            chan5_raw: c[4],
            chan6_raw: c[5],
            chan7_raw: c[6],
            chan8_raw: c[7],
            port: 0,
            rssi: u8::MAX,
        })
    }

    /// True while an RC_CHANNELS_OVERRIDE is in force.
    pub(super) fn rc_override_active(&self, agent: &Agent) -> bool {
        let limit = RC_OVERRIDE_TIME_S * agent.input_time_scale();
        self.rc_override
            .time_s
            .is_some_and(|t| agent.time_s() - t <= limit)
            && self.rc_override.values.iter().any(Option::is_some)
    }

    /// Feeds the overridden sticks (channels 1–4) to the agent every tick
    /// while an override is in force, as the RC input it stands for.
    fn rc_override_tick(&mut self, agent: &mut Agent) {
        if !self.rc_override_active(agent) {
            return;
        }
        let v = &self.rc_override.values;
        if v[..4].iter().all(Option::is_none) {
            return;
        }
        let axis = |i: usize, centre: f64| {
            v[i].map_or(centre, |p| {
                ((f64::from(p) - 1500.0) / 500.0).clamp(-1.0, 1.0)
            })
        };
        let throttle = v[2].map_or(0.5, |p| ((f64::from(p) - 1000.0) / 1000.0).clamp(0.0, 1.0));
        let _ = agent.command(crate::vehicle::Command::Sticks {
            roll: axis(0, 0.0),
            pitch: -axis(1, 0.0),
            throttle,
            yaw: axis(3, 0.0),
        });
    }
}

fn sys_status(agent: &Agent) -> MavMessage {
    let battery = agent.battery_reading();
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: sensor_bits(agent),
        onboard_control_sensors_enabled: enabled_bits(agent),
        onboard_control_sensors_health: health_bits(agent),
        load: 200,
        voltage_battery: millivolts(battery.voltage_v),
        current_battery: current_battery_ca(&battery),
        battery_remaining: percent(battery.remaining),
        ..SYS_STATUS_DATA::default()
    })
}

fn extended_sys_state(agent: &Agent) -> MavMessage {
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

/// BATTERY_STATUS from the battery monitor: the cell voltages (the first
/// ten in `voltages`, up to four more in `voltages_ext`), current, charge
/// and energy consumed, remaining, time remaining (0: not known yet) and
/// the charge state of the failsafe levels.
fn battery_status(agent: &Agent) -> MavMessage {
    let r = agent.battery_reading();
    let mut voltages = [u16::MAX; 10];
    let mut voltages_ext = [0u16; 4];
    let cell_mv = millivolts(r.cell_v);
    for k in 0..(r.cells as usize).min(14) {
        if k < 10 {
            voltages[k] = cell_mv;
        } else {
            voltages_ext[k - 10] = cell_mv;
        }
    }
    let charge_state = match agent.battery_level() {
        BatteryLevel::Ok => MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK,
        BatteryLevel::Low => MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_LOW,
        BatteryLevel::Critical => MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_CRITICAL,
        BatteryLevel::Emergency => MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_EMERGENCY,
    };
    MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
        current_consumed: r.consumed_mah.round().clamp(0.0, 2.0e9) as i32,
        energy_consumed: (r.energy_j / 100.0).round().clamp(0.0, 2.0e9) as i32,
        temperature: i16::MAX,
        voltages,
        voltages_ext,
        current_battery: current_battery_ca(&r),
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        battery_remaining: percent(r.remaining),
        time_remaining: r
            .time_remaining_s
            .map_or(0, |t| t.round().clamp(0.0, 2.0e9) as i32),
        charge_state,
        ..BATTERY_STATUS_DATA::default()
    })
}

/// SCALED_PRESSURE from the atmosphere at the vehicle: static pressure
/// (hPa), the differential pressure of its airspeed (½ρV², hPa) and the
/// air temperature (cdegC).
fn scaled_pressure(agent: &Agent, t_ms: u32) -> MavMessage {
    let air = *agent.air();
    let r = agent.sensor_readings();
    let (v, air) = if agent.sensors_modelled() {
        (
            r.airspeed_mps.unwrap_or(0.0),
            crate::env::atmosphere::AirState {
                pressure_pa: r.baro_pressure_pa.unwrap_or(0.0),
                ..air
            },
        )
    } else {
        (agent.airspeed_mps(), air)
    };
    let centi_deg = |k: f64| ((k - 273.15) * 100.0).round().clamp(-32_768.0, 32_767.0) as i16;
    MavMessage::SCALED_PRESSURE(SCALED_PRESSURE_DATA {
        time_boot_ms: t_ms,
        press_abs: (air.pressure_pa / 100.0) as f32,
        press_diff: (0.5 * air.density_kg_m3 * v * v / 100.0) as f32,
        temperature: centi_deg(air.temperature_k),
        temperature_press_diff: centi_deg(air.temperature_k),
    })
}

/// HIGHRES_IMU from the sensor models (SI: m/s², rad/s, gauss, hPa, m);
/// a sensor without data reads 0 and its `fields_updated` bits are clear.
fn highres_imu(agent: &Agent, home_alt_msl_m: Real) -> MavMessage {
    use HighresImuUpdatedFlags as F;
    let r = agent.sensor_readings();
    let mut updated = F::empty();
    let v3 = |v: Option<crate::math::Vector3>, bits: F, updated: &mut F| {
        v.map_or([0.0; 3], |v| {
            *updated |= bits;
            [v.x as f32, v.y as f32, v.z as f32]
        })
    };
    let acc = v3(
        r.accel_frd_mps2,
        F::HIGHRES_IMU_UPDATED_XACC | F::HIGHRES_IMU_UPDATED_YACC | F::HIGHRES_IMU_UPDATED_ZACC,
        &mut updated,
    );
    let gyro = v3(
        r.gyro_frd_radps,
        F::HIGHRES_IMU_UPDATED_XGYRO | F::HIGHRES_IMU_UPDATED_YGYRO | F::HIGHRES_IMU_UPDATED_ZGYRO,
        &mut updated,
    );
    let mag = v3(
        r.mag_frd_gauss,
        F::HIGHRES_IMU_UPDATED_XMAG | F::HIGHRES_IMU_UPDATED_YMAG | F::HIGHRES_IMU_UPDATED_ZMAG,
        &mut updated,
    );
    let air = agent.air();
    let (abs_hpa, alt_m) = match (r.baro_pressure_pa, r.baro_error_m) {
        (Some(p), Some(e)) => {
            updated |= F::HIGHRES_IMU_UPDATED_ABS_PRESSURE | F::HIGHRES_IMU_UPDATED_PRESSURE_ALT;
            (
                (p / 100.0) as f32,
                (home_alt_msl_m - agent.pos_ned_m().z + e) as f32,
            )
        }
        _ => (0.0, 0.0),
    };
    let v = r.airspeed_mps.unwrap_or(0.0);
    if r.airspeed_mps.is_some() {
        updated |= F::HIGHRES_IMU_UPDATED_DIFF_PRESSURE;
    }
    updated |= F::HIGHRES_IMU_UPDATED_TEMPERATURE;
    MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
        time_usec: (agent.time_s() * 1e6) as u64,
        xacc: acc[0],
        yacc: acc[1],
        zacc: acc[2],
        xgyro: gyro[0],
        ygyro: gyro[1],
        zgyro: gyro[2],
        xmag: mag[0],
        ymag: mag[1],
        zmag: mag[2],
        abs_pressure: abs_hpa,
        diff_pressure: (0.5 * air.density_kg_m3 * v * v / 100.0) as f32,
        pressure_alt: alt_m,
        temperature: (air.temperature_k - 273.15) as f32,
        fields_updated: updated,
        id: 0,
    })
}

/// SCALED_IMU from the sensor models: mG, mrad/s, mgauss (0 without data).
fn scaled_imu(agent: &Agent, t_ms: u32) -> MavMessage {
    let r = agent.sensor_readings();
    let scale = |v: Option<crate::math::Vector3>, k: Real| {
        v.map_or([0i16; 3], |v| {
            [v.x, v.y, v.z].map(|x| (x * k).round().clamp(-32_767.0, 32_767.0) as i16)
        })
    };
    let acc = scale(r.accel_frd_mps2, 1000.0 / crate::math::GRAVITY_MPS2);
    let gyro = scale(r.gyro_frd_radps, 1000.0);
    let mag = scale(r.mag_frd_gauss, 1000.0);
    let t = agent.air().temperature_k - 273.15;
    MavMessage::SCALED_IMU(SCALED_IMU_DATA {
        time_boot_ms: t_ms,
        xacc: acc[0],
        yacc: acc[1],
        zacc: acc[2],
        xgyro: gyro[0],
        ygyro: gyro[1],
        zgyro: gyro[2],
        xmag: mag[0],
        ymag: mag[1],
        zmag: mag[2],
        temperature: (t * 100.0).round().clamp(-32_767.0, 32_767.0) as i16,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_named_bits_are_the_old_words() {
        assert_eq!(
            HEALTHY_SENSORS.bits(),
            1 | 2 | 4 | 8 | 32 | 0x0020_0000 | 0x0200_0000 | 0x1000_0000
        );
        assert_eq!(GEOFENCE_SENSOR.bits(), 0x0010_0000);
        assert_eq!(PX4_CAPABILITIES.bits(), 57_823);
        assert_eq!(ARDUPILOT_CAPABILITIES.bits(), 188_879);
    }
}
