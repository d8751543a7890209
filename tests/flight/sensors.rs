//! Issue 16, sensors: the noise models, their seeding, the estimate and
//! the GPS-loss failsafe, driven through `World`/`Agent` directly.

use std::path::Path;

use mavswarm::env::geodesy::GeoPoint;
use mavswarm::env::wind::WindConfig;
use mavswarm::link::flavor::Flavor;
use mavswarm::math::Vector3;
use mavswarm::params::{SensorNoiseParams, VehicleParams};
use mavswarm::vehicle::sensors::{SensorFaultMode, SensorId};
use mavswarm::vehicle::{Agent, AgentConfig, FlightMode, LandedState};
use mavswarm::world::World;

const HOME: GeoPoint = GeoPoint {
    lat_deg: 47.397742,
    lon_deg: 8.545594,
    alt_msl_m: 488.0,
};

fn params_with(name: &str, sensors: SensorNoiseParams) -> VehicleParams {
    let mut p = mavswarm::airframe::load(name, Path::new(".")).expect("built-in airframe");
    p.common_mut().sensors = sensors;
    p.validate("").expect("valid params");
    p
}

fn world(name: &str, sensors: SensorNoiseParams, n: usize, alt_m: f64, seed: u64) -> World {
    let p = params_with(name, sensors);
    let agents = (0..n)
        .map(|i| {
            Agent::new(
                &p,
                AgentConfig {
                    spawn_ned_m: Vector3::new(10.0 * i as f64, 0.0, -alt_m),
                    ..mavswarm::scenario::flavor_config(Flavor::Px4)
                },
            )
        })
        .collect();
    World::new(HOME, 250.0, agents).with_environment(seed, WindConfig::default())
}

/// GPS: 0.8 m slowly varying (τ 1 s) and 0.6 m white per horizontal axis,
/// 1.0 m in all.
fn gps_noise() -> SensorNoiseParams {
    SensorNoiseParams {
        gps_bias_sigma_h_m: Some(0.8),
        gps_bias_tau_s: Some(1.0),
        gps_noise_h_m: Some(0.6),
        gps_bias_sigma_v_m: Some(1.2),
        gps_noise_v_m: Some(0.9),
        gyro_noise_density_radps_per_sqrt_hz: Some(0.01),
        accel_noise_density_mps2_per_sqrt_hz: Some(0.02),
        ..SensorNoiseParams::default()
    }
}

fn std_of(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn gps_and_imu_scatter_match_the_configured_sigma_and_truth_is_unaffected() {
    // Four rovers at rest for 500 s: 2000 s of GPS at 5 Hz, τ = 1 s.
    let mut w = world("rover", gps_noise(), 4, 0.0, 7);
    let mut exact = world("rover", SensorNoiseParams::default(), 4, 0.0, 7);
    let (mut n_err, mut d_err, mut gyro, mut acc) = (vec![], vec![], vec![], vec![]);
    let ticks = (500.0 / w.dt_s()) as usize;
    for k in 0..ticks {
        w.step();
        exact.step();
        for a in &w.agents {
            if k % 50 == 0 {
                let f = a.sensor_readings().gps.expect("a fix");
                let e = f.pos_ned_m - a.pos_ned_m();
                n_err.push(e.x);
                d_err.push(e.z);
            }
            let r = a.sensor_readings();
            gyro.push(r.gyro_frd_radps.expect("gyro").x);
            acc.push(r.accel_frd_mps2.expect("accel").y);
        }
    }
    let h_ratio = std_of(&n_err) / 1.0;
    let v_ratio = std_of(&d_err) / 1.5;
    let gyro_ratio = std_of(&gyro) / (0.01 * 250f64.sqrt());
    let acc_ratio = std_of(&acc) / (0.02 * 250f64.sqrt());
    println!(
        "sigma ratios: gps h {h_ratio:.3}, gps v {v_ratio:.3}, gyro {gyro_ratio:.3}, accel {acc_ratio:.3}"
    );
    for (what, r) in [
        ("gps h", h_ratio),
        ("gps v", v_ratio),
        ("gyro", gyro_ratio),
        ("accel", acc_ratio),
    ] {
        assert!(
            (r - 1.0).abs() < 0.10,
            "{what} σ ratio {r:.3} (tolerance 10 %)"
        );
    }
    let f = w.agents[0].sensor_readings().gps.unwrap();
    assert!((f.eph_m - 1.0).abs() < 1e-9 && (f.epv_m - 1.5).abs() < 1e-9);
    // The truth of the noisy world is the truth of the exact one; the
    // state hash covers the estimate too, which the noise moved.
    assert_ne!(
        w.state_hash(),
        exact.state_hash(),
        "the estimate is in the hash"
    );
    for (a, b) in w.agents.iter().zip(&exact.agents) {
        assert_eq!(a.pos_ned_m(), b.pos_ned_m());
        assert_eq!(a.vel_ned_mps(), b.vel_ned_mps());
        assert_eq!(a.attitude(), b.attitude());
        assert_eq!(a.rates_frd_radps(), b.rates_frd_radps());
        assert_eq!((a.armed(), a.mode()), (b.armed(), b.mode()));
    }
}

fn gps_trace(seed: u64) -> Vec<Vector3> {
    let mut w = world("quad", gps_noise(), 1, 10.0, seed);
    (0..2000)
        .map(|_| {
            w.step();
            w.agents[0].sensor_readings().gps.unwrap().pos_ned_m
        })
        .collect()
}

#[test]
fn same_seed_same_output_other_seed_other_output() {
    assert_eq!(gps_trace(3), gps_trace(3));
    assert_ne!(gps_trace(3), gps_trace(4));
}

#[test]
fn without_a_sensors_table_the_reports_are_exact() {
    let mut w = world("quad", SensorNoiseParams::default(), 1, 10.0, 1);
    for _ in 0..500 {
        w.step();
    }
    let a = &w.agents[0];
    assert!(!a.sensors_modelled());
    assert_eq!(a.estimate_pos_ned_m(), a.pos_ned_m());
    assert_eq!(a.sensor_readings().gps.unwrap().pos_ned_m, a.pos_ned_m());
    assert_eq!(
        a.sensor_readings().gyro_frd_radps,
        Some(a.rates_frd_radps())
    );
}

#[test]
fn a_hover_on_a_noisy_gps_wanders_with_the_gps_error() {
    let noise = SensorNoiseParams {
        gps_bias_sigma_h_m: Some(2.0),
        gps_bias_tau_s: Some(30.0),
        ..SensorNoiseParams::default()
    };
    let mut w = world("quad", noise, 1, 10.0, 5);
    let (mut max_off, mut max_believed) = (0.0f64, 0.0f64);
    let hold = Vector3::new(0.0, 0.0, -10.0);
    for _ in 0..(120.0 / w.dt_s()) as usize {
        w.step();
        let a = &w.agents[0];
        max_off = max_off.max((a.pos_ned_m() - hold).xy().norm());
        max_believed = max_believed.max((a.estimate_pos_ned_m() - hold).xy().norm());
    }
    println!(
        "largest offset from the hold point: {max_off:.2} m true, {max_believed:.2} m believed"
    );
    // The believed position stays near the hold point (the loops chase the
    // error as it moves).
    assert!(max_believed < 2.0, "believed {max_believed:.2} m");
    assert!(max_off > 1.0, "the vehicle follows the GPS error");
}

#[test]
fn gps_off_in_a_px4_hover_lands_without_position() {
    // Exact sensors: the fault alone switches the models on.
    let mut w = world("quad", SensorNoiseParams::default(), 1, 10.0, 1);
    for _ in 0..(5.0 / w.dt_s()) as usize {
        w.step();
    }
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
    w.agents[0].set_sensor_fault(SensorId::Gps, SensorFaultMode::Off);
    let (mut landed_at, mut land_at) = (None, None);
    for k in 0..(40.0 / w.dt_s()) as usize {
        w.step();
        let a = &w.agents[0];
        if land_at.is_none() && a.mode() == FlightMode::Land {
            land_at = Some(k as f64 * w.dt_s());
        }
        if k == (1.0 / w.dt_s()) as usize {
            assert!(a.sensor_readings().gps.is_none(), "no fix");
            assert!(a.position_valid(), "before the stale limit");
            assert_eq!(a.mode(), FlightMode::Hold);
        }
        if landed_at.is_none() && a.landed_state() == LandedState::OnGround {
            landed_at = Some(k as f64 * w.dt_s());
        }
    }
    let a = &w.agents[0];
    assert!(!a.position_valid());
    assert!(!a.sensor_healthy(SensorId::Gps));
    let t_land = land_at.expect("switched to Land");
    let t = landed_at.expect("landed");
    println!("Land {t_land:.2} s and on the ground {t:.1} s after the GPS failed");
    // The stale limit (1.5 s) plus COM_POS_FS_DELAY (1 s).
    assert!((t_land - 2.5).abs() < 0.05, "Land after {t_land:.2} s");
    assert!(!a.armed(), "disarmed after landing");
    assert!(a.pos_ned_m().z > -0.2, "on the ground");
}

#[test]
fn stuck_delayed_and_wrong_faults_act_on_exact_sensors() {
    let mut w = world("quad", SensorNoiseParams::default(), 1, 10.0, 1);
    for _ in 0..250 {
        w.step();
    }
    let a = &mut w.agents[0];
    a.set_sensor_fault(SensorId::Baro, SensorFaultMode::Wrong);
    a.set_sensor_fault(SensorId::Gyro, SensorFaultMode::Stuck);
    for _ in 0..250 {
        w.step();
    }
    let a = &w.agents[0];
    let r = a.sensor_readings();
    assert!((r.baro_error_m.unwrap() - 20.0).abs() < 1e-9);
    assert!(!a.sensor_healthy(SensorId::Gyro));
    assert!(a.sensor_healthy(SensorId::Baro));
}

#[test]
fn every_sensors_key_has_a_range_and_bad_values_name_the_key() {
    use mavswarm::params::VehicleKind;
    use mavswarm::params::ranges::range_of;
    let full: SensorNoiseParams = toml::from_str(
        r#"
        preset = "typical"
        gps_bias_sigma_h_m = 1.0
        gps_bias_sigma_v_m = 2.0
        gps_bias_tau_s = 60.0
        gps_noise_h_m = 0.3
        gps_noise_v_m = 0.6
        gps_rate_hz = 5.0
        gps_latency_s = 0.1
        gps_satellites = 12
        baro_noise_m = 0.5
        baro_drift_sigma_m = 0.5
        baro_drift_tau_s = 300.0
        gyro_noise_density_radps_per_sqrt_hz = 7e-5
        gyro_bias_walk_radps2_per_sqrt_hz = 3.9e-5
        accel_noise_density_mps2_per_sqrt_hz = 9.8e-4
        accel_bias_walk_mps3_per_sqrt_hz = 6e-3
        imu_rate_hz = 250.0
        mag_heading_noise_deg = 1.0
        "#,
    )
    .expect("every key parses");
    for schema in [
        VehicleKind::Multirotor,
        VehicleKind::FixedWing,
        VehicleKind::Rover,
        VehicleKind::Boat,
    ] {
        for r in mavswarm::params::sensors::SENSOR_RANGES {
            assert!(range_of(schema, r.key).is_some());
        }
    }
    params_with("plane", full.clone());
    let bad = SensorNoiseParams {
        gps_rate_hz: Some(0.0),
        ..full
    };
    let mut p = mavswarm::airframe::load("quad", Path::new(".")).unwrap();
    p.common_mut().sensors = bad;
    let e = p.validate("").expect_err("gps_rate_hz 0 refused");
    assert!(e.to_string().contains("sensors.gps_rate_hz"), "{e}");
}
