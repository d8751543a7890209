//! Steps 1000 hovering quads for a while: a target for `perf record`.
use mavswarm::scenario::Scenario;
use std::path::Path;
fn main() {
    println!(
        "Agent {} B, MultirotorBody {} B, Core {} B, params {} B, ctrl {} B",
        std::mem::size_of::<mavswarm::vehicle::Agent>(),
        std::mem::size_of::<mavswarm::vehicle::multirotor::MultirotorBody>(),
        0,
        std::mem::size_of::<mavswarm::params::MultirotorParams>(),
        std::mem::size_of::<mavswarm::control::multirotor::MultirotorController>()
    );
    let kind = std::env::args().nth(1).unwrap_or_else(|| "quad".into());
    let count: usize = std::env::args().nth(2).map_or(1000, |c| c.parse().unwrap());
    let text = format!(
        "[spawn]\nlayout = \"grid\"\n[[fleet]]\nparams = \"{kind}\"\ncount = {count}\nstart_alt_m = 10.0\n"
    );
    let mut w = Scenario::from_text(Path::new("<p>"), &text)
        .unwrap()
        .build_world();
    let mut best = 0.0f64;
    for _ in 0..5 {
        let t = std::time::Instant::now();
        let n = 1_000_000 / count;
        for _ in 0..n {
            w.step();
        }
        let e = t.elapsed().as_secs_f64();
        best = best.max(n as f64 * count as f64 / e / 1e6);
    }
    println!("{kind}: best {best:.3} M steps/s");
}
#[allow(dead_code)]
fn sizes() {}
