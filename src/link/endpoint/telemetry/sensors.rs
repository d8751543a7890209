//! The messages of a vehicle's sensors: range sensors (DISTANCE_SENSOR,
//! OBSTACLE_DISTANCE), traffic (ADSB_VEHICLE), the barometer
//! (SCALED_PRESSURE) and the IMU (HIGHRES_IMU, SCALED_IMU).

use crate::link::dialect::*;
use crate::link::endpoint::Endpoint;
use crate::link::endpoint::units::{cm_s, deg_e7, heading_cdeg};
use crate::math::Real;
use crate::vehicle::{Agent, Traffic};

impl Endpoint {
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
}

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

/// SCALED_PRESSURE from the atmosphere at the vehicle: static pressure
/// (hPa), the differential pressure of its airspeed (½ρV², hPa) and the
/// air temperature (cdegC).
pub(super) fn scaled_pressure(agent: &Agent, t_ms: u32) -> MavMessage {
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
pub(super) fn highres_imu(agent: &Agent, home_alt_msl_m: Real) -> MavMessage {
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
pub(super) fn scaled_imu(agent: &Agent, t_ms: u32) -> MavMessage {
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
