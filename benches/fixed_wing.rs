//! One fixed-wing step: the bare model (RK4 + ground check) and a whole
//! agent (autopilot on its ticks, mode logic, model) orbiting in Hold.
//! Figures read as agent-steps per second.

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mavswarm::airframe;
use mavswarm::math::Vector3;
use mavswarm::model::fixed_wing::FixedWingInput;
use mavswarm::params::VehicleParams;
use mavswarm::scenario::Scenario;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let VehicleParams::FixedWing(p) =
        airframe::load("plane", std::path::Path::new(".")).expect("built-in plane")
    else {
        panic!("plane is a fixed-wing airframe");
    };
    let model = p.model();
    let trim = model.trim(25.0).expect("trim");
    let mut g = c.benchmark_group("fixed_wing");
    g.throughput(Throughput::Elements(1));
    let mut s = trim.state(Vector3::new(0.0, 0.0, -100.0), 0.0);
    let input = FixedWingInput {
        cmd: trim.surfaces,
        ..FixedWingInput::default()
    };
    g.bench_function("model_step", |b| {
        b.iter(|| model.step(black_box(&mut s), black_box(&input), 0.004, 1.0e6));
    });
    let mut sc = Scenario::from_fleet_args(&["plane:1".to_string()], std::path::Path::new("."))
        .expect("fleet");
    sc.vehicles[0].agent.spawn_ned_m.z = -100.0;
    let mut world = sc.build_world();
    g.bench_function("agent_step_hold", |b| b.iter(|| world.step()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
