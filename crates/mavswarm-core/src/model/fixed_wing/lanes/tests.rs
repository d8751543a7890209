//! The planes' lanes against the scalar step, bit for bit.

use super::*;
use crate::math::{Quaternion, Vector3};
use crate::model::RigidBodyState;
use crate::params::FixedWingParams;

fn plane(jxz_kg_m2: Option<Real>) -> FixedWingModel {
    let mut p: FixedWingParams =
        toml::from_str(include_str!("../../../../../../params/plane.toml")).expect("the plane");
    if let Some(j) = jxz_kg_m2 {
        p.airframe.jxz_kg_m2 = j;
    }
    p.model()
}

/// A small deterministic generator of test values in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> Real {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as Real / (1u64 << 52) as Real - 1.0
    }
}

/// A plane in some state of flight (or none: backwards, still, NaN
/// targets, windmilling, wind or calm), with its input.
fn case(g: &mut Lcg, i: usize) -> (FixedWingState, Prepared) {
    let mut v = |s: Real| s * g.next();
    let q = Quaternion::new(1.0 + v(0.3), v(0.3), v(0.3), v(1.0));
    let q = q / q.norm();
    // Some lanes windmill: no throttle at speed, the propeller stopped.
    let windmill = i % 11 == 5;
    let speed = match i % 5 {
        0 => 0.0,
        1 => -3.0,
        _ => 25.0,
    };
    let st = FixedWingState {
        body: RigidBodyState {
            pos_ned_m: Vector3::new(v(500.0), v(500.0), -50.0 + v(40.0)),
            vel_frd_mps: Vector3::new(speed + v(5.0), v(3.0), v(4.0)),
            quat: q,
            rates_frd_radps: Vector3::new(v(1.0), v(1.0), v(0.5)),
        },
        surfaces: Surfaces {
            elevator_rad: v(0.3),
            aileron_rad: v(0.3),
            rudder_rad: v(0.3),
            throttle: if windmill { 0.0 } else { 0.5 + v(0.5) },
        },
    };
    let mut targets = [v(0.4), v(0.4), v(0.4), 0.5 + v(0.6)];
    if windmill {
        targets[3] = 0.0;
    }
    if i % 7 == 3 {
        targets[i % 4] = Real::NAN;
    }
    let wind = if i.is_multiple_of(3) {
        Vector3::zeros()
    } else {
        Vector3::new(v(8.0), v(8.0), v(1.0))
    };
    (
        st,
        Prepared {
            targets,
            wind_ned_mps: wind,
        },
    )
}

fn bits(s: &FixedWingState) -> Vec<u64> {
    let b = &s.body;
    let f = &s.surfaces;
    b.pos_ned_m
        .iter()
        .chain(b.vel_frd_mps.iter())
        .chain(b.quat.coords.iter())
        .chain(b.rates_frd_radps.iter())
        .chain([f.elevator_rad, f.aileron_rad, f.rudder_rad, f.throttle].iter())
        .map(|x| x.to_bits())
        .collect()
}

/// Every lane of a block, full or not, steps exactly as the scalar
/// step does: planes with and without a product of inertia, at two
/// densities, with two stall blends, in calm and wind, flying, backwards
/// and still.
#[test]
fn lanes_step_as_the_scalar_step_bit_for_bit() {
    let mut models = [plane(None), plane(Some(0.0)), plane(None), plane(Some(0.0))];
    models[2].air_density_kg_m3 *= 0.8;
    // Each lane's own stall blend.
    models[1].aero.stall_sharpness *= 1.5;
    models[3].aero.stall_alpha_rad *= 0.8;
    assert!(models[0].body.principal_inertia_kg_m2().is_none());
    assert!(models[1].body.principal_inertia_kg_m2().is_some());
    let mut g = Lcg(7);
    let mut lanes = FixedWingLanes::<LANES>::default();
    for round in 0..200 {
        lanes.clear();
        let used = 2 + round % 3;
        let mut expected = Vec::new();
        for l in 0..used {
            let m = &models[(round + l) % 4];
            let k = m.consts();
            let (st, prep) = case(&mut g, round * 4 + l);
            let dt = if round % 2 == 0 { 0.004 } else { 0.002 };
            // The model's key: a lane that held the same model keeps its
            // constants.
            let key = ((round + l) % 4 + 1) as u64;
            assert_eq!(lanes.push(key, m, &k, &st, &prep, dt), Some(l));
            expected.push(m.integrate(&k, &st, &prep, dt));
        }
        lanes.step();
        for (l, e) in expected.iter().enumerate() {
            assert_eq!(bits(&lanes.state(l)), bits(e), "round {round}, lane {l}");
        }
    }
}
