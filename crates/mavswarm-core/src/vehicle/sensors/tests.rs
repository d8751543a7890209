//! Tests of the sensors: exact figures report the truth, faults.

use super::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn truth(t: Real) -> SensorTruth {
    SensorTruth {
        time_s: t,
        pos_ned_m: Vector3::new(1.0, 2.0, -10.0),
        vel_ned_mps: Vector3::zeros(),
        attitude: UnitQuaternion::identity(),
        rates_frd_radps: Vector3::zeros(),
        pressure_pa: 101_000.0,
        density_kg_m3: 1.2,
        airspeed_mps: 0.0,
    }
}

#[test]
fn exact_sensors_report_the_truth_and_draw_nothing() {
    let mut s = SensorSuite::new(SensorNoise::EXACT);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let before = rng.clone();
    for k in 1..=500 {
        s.step(&truth(k as Real * 0.004), 0.004, &mut rng);
    }
    assert_eq!(rng, before, "no draw");
    let r = s.exact_readings(&truth(2.0));
    assert_eq!(r.gps.expect("fix").pos_ned_m, truth(0.0).pos_ned_m);
    assert_eq!(
        r.accel_frd_mps2,
        Some(Vector3::new(0.0, 0.0, -GRAVITY_MPS2))
    );
    assert_eq!(s.estimate_error_ned_m(), Vector3::zeros());
    assert!(!s.is_modelled());
}

#[test]
fn a_gps_off_loses_the_fix_and_then_the_position() {
    let mut s = SensorSuite::new(SensorNoise::EXACT);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for k in 1..=250 {
        s.step(&truth(k as Real * 0.004), 0.004, &mut rng);
    }
    assert!(s.position_valid(1.0));
    s.set_fault(SensorId::Gps, SensorFaultMode::Off, &truth(1.0));
    for k in 251..=500 {
        s.step(&truth(k as Real * 0.004), 0.004, &mut rng);
    }
    assert!(s.readings().gps.is_none());
    assert!(!s.healthy(SensorId::Gps));
    assert!(s.position_valid(2.0), "within the stale limit");
    assert!(!s.position_valid(2.0 + POSITION_STALE_S));
}
