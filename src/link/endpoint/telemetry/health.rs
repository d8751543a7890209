//! The messages of a vehicle's health: SYS_STATUS and its sensor bits,
//! EXTENDED_SYS_STATE, BATTERY_STATUS, and the estimator's reports
//! (ArduPilot's EKF_STATUS_REPORT, PX4's ESTIMATOR_STATUS).

use crate::link::dialect::*;
use crate::math::Real;
use crate::vehicle::{Agent, BatteryLevel, BatteryReading, LandedState};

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

/// EKF_STATUS_REPORT as ArduPilot's EKF3 fills it
/// (`NavEKF3_core::send_status_report`, flags from its filter status):
/// with a position, attitude, velocities, relative and absolute horizontal
/// position, vertical position and their predictions (831, what SITL
/// reports on the ground and in flight); without one, attitude, vertical
/// velocity and position, in constant-position mode. Variances from the
/// GPS figures (small: its innovations are consistent).
pub(super) fn ekf_status_report(agent: &Agent) -> MavMessage {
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
pub(super) fn estimator_status(agent: &Agent) -> MavMessage {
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

pub(super) fn sys_status(agent: &Agent) -> MavMessage {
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

pub(super) fn extended_sys_state(agent: &Agent) -> MavMessage {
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
pub(super) fn battery_status(agent: &Agent) -> MavMessage {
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
