//! The vehicle–vehicle broad phase: all overlapping pairs among 4000
//! vehicles spread over a 2 km field (radius 0.3–3 m), buffers reused.
//! Figures read as whole searches per second.

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use mavswarm::env::broadphase::BroadPhase;
use mavswarm::math::{Real, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 4000;
    let positions: Vec<Vector3> = (0..n)
        .map(|_| {
            Vector3::new(
                rng.random_range(-1000.0..1000.0),
                rng.random_range(-1000.0..1000.0),
                rng.random_range(-100.0..0.0),
            )
        })
        .collect();
    let radii: Vec<Real> = (0..n).map(|_| rng.random_range(0.3..3.0)).collect();
    let mut bp = BroadPhase::new();
    let mut out = Vec::new();
    c.bench_function("broadphase_4000", |b| {
        b.iter(|| bp.pairs(black_box(&positions), black_box(&radii), &mut out));
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
