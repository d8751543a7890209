//! Step benchmarks: one multirotor (physics and autopilot) and a fleet of
//! 1000, figures in vehicle-steps per second.

use criterion::{Criterion, Throughput, criterion_main};
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{Command, FlightMode, Setpoint};
use mavswarm::world::World;

/// A world of `n` quads hovering at 5 m and flying towards a setpoint, so the
/// whole cascade runs every tick.
fn flying(n: usize, parallel: bool) -> World {
    // A scenario holds at most 255 system IDs; the world itself has no limit.
    let s = Scenario::from_fleet_args(&["quad:1".to_string()], std::path::Path::new("."))
        .expect("fleet");
    let template = s.build_world();
    let agents = (0..n).map(|_| template.agents[0].clone()).collect();
    let mut w = World::new(s.home, s.physics_rate_hz, agents);
    w.set_parallel(parallel);
    for a in &mut w.agents {
        a.command(Command::Arm);
        a.command(Command::Takeoff {
            alt_rel_m: Some(5.0),
        });
    }
    for _ in 0..2000 {
        w.step();
    }
    for a in &mut w.agents {
        let p = a.pos_ned_m();
        a.config_mut().setpoint_timeout_s = f64::INFINITY;
        a.command(Command::Setpoint(Setpoint {
            pos_ned_m: [Some(p.x + 50.0), Some(p.y), Some(-5.0)],
            yaw_rad: Some(0.0),
            ..Setpoint::default()
        }));
        a.command(Command::SetMode(FlightMode::Guided));
    }
    w
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("multirotor");
    g.throughput(Throughput::Elements(1));
    let mut one = flying(1, false);
    g.bench_function("step_1_vehicle", |b| b.iter(|| one.step()));
    g.throughput(Throughput::Elements(1000));
    let mut serial = flying(1000, false);
    g.bench_function("step_1000_vehicles_serial", |b| b.iter(|| serial.step()));
    let mut parallel = flying(1000, true);
    g.bench_function("step_1000_vehicles_parallel", |b| {
        b.iter(|| parallel.step());
    });
    g.finish();
}

// The macro generates undocumented items.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(benches, super::bench);
}
use group::benches;
criterion_main!(benches);
