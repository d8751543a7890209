use super::*;
use crate::math::UnitQuaternion;
use crate::params::VehicleParams;

fn model(name: &str) -> MultirotorModel {
    match crate::params::test_multirotor(name) {
        VehicleParams::Multirotor(p) => p.model(),
        other => panic!("{name} is a multirotor, got {}", other.name()),
    }
}

/// A tumbling, moving state and a command off hover, different per seed.
fn case(m: &MultirotorModel, seed: u32) -> (MultirotorState, RotorCommand, MultirotorEnv) {
    let k = f64::from(seed);
    let mut s = MultirotorState::default();
    s.body.pos_ned_m = Vector3::new(k, -2.0 * k, -10.0 - k);
    s.body.vel_frd_mps = Vector3::new(1.0 + 0.1 * k, -0.5, 0.3 * k);
    s.body
        .set_attitude(UnitQuaternion::from_euler_angles(0.2 * k, -0.1, 1.0 + k));
    s.body.rates_frd_radps = Vector3::new(0.5, -0.3 * k, 0.2);
    let hover = m.hover_speed_radps();
    let mut cmd = RotorCommand::default();
    for r in 0..m.rotor_count() {
        let f = r as f64 + k;
        s.rotor_speed_radps[r] = hover * (1.0 + 0.05 * f.sin());
        cmd.0[r] = hover * (1.0 + 0.1 * (1.7 * f).cos());
    }
    let env = MultirotorEnv {
        wind_ned_mps: if seed.is_multiple_of(2) {
            Vector3::zeros()
        } else {
            Vector3::new(3.0, -1.0, 0.5)
        },
        // Thin air on some, standard on others.
        density_ratio: if seed % 3 == 1 { 0.8875 } else { 1.0 },
    };
    (s, cmd, env)
}

#[test]
fn lanes_equal_the_generic_rk4_bit_for_bit() {
    // Quads and hexas, calm and windy, in blocks of four (the last one
    // part full): each lane ends exactly where `step_with_lag` takes the
    // same vehicle alone.
    let models = [model("quad"), model("hexa")];
    let lags = models.each_ref().map(|m| m.motor_lag(1.0 / 250.0));
    let alone: Vec<_> = (0..7)
        .map(|seed| case(&models[seed as usize % 2], seed))
        .collect();
    let mut reference = alone.clone();
    let mut together: Vec<MultirotorState> = alone.iter().map(|c| c.0).collect();
    for _ in 0..200 {
        for (i, (s, cmd, env)) in reference.iter_mut().enumerate() {
            models[i % 2].step_with_lag(s, cmd, env, &lags[i % 2], 100.0);
        }
        let mut lanes = MultirotorLanes::<LANES>::default();
        for (b, block) in together.chunks_mut(LANES).enumerate() {
            lanes.clear();
            for (j, s) in block.iter().enumerate() {
                let i = b * LANES + j;
                let airframe = LaneAirframe::new(&models[i % 2], &lags[i % 2]).expect("principal");
                let (_, cmd, env) = &alone[i];
                lanes.push(&airframe, s, cmd, env);
            }
            lanes.step();
            for (j, s) in block.iter_mut().enumerate() {
                let m = &models[(b * LANES + j) % 2];
                lanes.store(j, s);
                m.ground_contact(s, &alone[b * LANES + j].2, 100.0);
            }
        }
    }
    for (i, ((a, _, _), b)) in reference.iter().zip(&together).enumerate() {
        assert_eq!(a, b, "vehicle {i}");
    }
}
