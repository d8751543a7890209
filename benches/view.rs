//! The live view's cost: the copy the runner makes between two ticks for
//! one frame (`rows_of`, on the run loop), and the encoding of a delta
//! frame (on the HTTP task, off the run loop), for 1000 and 5000 vehicles
//! of mixed kinds flying (aircraft 10 m up, one second into the run).

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use mavswarm::scenario::Scenario;
use mavswarm::sim::ClockState;
use mavswarm::sim::view::{ViewFrame, rows_of};
use mavswarm::view::Encoder;
use std::hint::black_box;

fn world(n: usize) -> mavswarm::world::World {
    let mut text = String::from("[spawn]\nlayout = \"grid\"\n");
    for (k, alt) in [
        ("quad", 10.0),
        ("hexa", 10.0),
        ("plane", 10.0),
        ("rover", 0.0),
        ("boat", 0.0),
    ] {
        text.push_str(&format!(
            "[[fleet]]\nparams = \"{k}\"\ncount = {}\nstart_alt_m = {alt:.1}\n",
            n / 5
        ));
    }
    let s = Scenario::from_text(std::path::Path::new("<bench>"), &text).expect("bench scenario");
    let mut w = s.build_world();
    for _ in 0..250 {
        w.step();
    }
    w
}

fn bench(c: &mut Criterion) {
    for n in [1000, 5000] {
        let mut w = world(n);
        c.bench_function(&format!("view_rows_{n}"), |b| {
            b.iter(|| rows_of(black_box(&w)));
        });
        let clock = ClockState {
            sim_time_s: 1.0,
            ticks: 250,
            physics_rate_hz: 250.0,
            speed: 1.0,
            paused: false,
            real_time_factor: 1.0,
            vehicles: n,
        };
        let frame = |w: &mavswarm::world::World| {
            let r = rows_of(w);
            ViewFrame {
                clock,
                fleet_gen: 1,
                meta: None,
                rows: r.rows,
                targets: r.targets,
                faults: r.faults,
            }
        };
        let mut enc = Encoder::new();
        enc.encode(&frame(&w));
        // A tenth of a second later: the frame a 10 Hz viewer gets next.
        for _ in 0..25 {
            w.step();
        }
        let next = frame(&w);
        let bytes = enc.encode(&next).len();
        println!("view_encode_delta_{n}: {bytes} bytes per delta frame");
        c.bench_function(&format!("view_encode_delta_{n}"), |b| {
            b.iter(|| enc.encode(black_box(&next)));
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
