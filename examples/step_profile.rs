//! A target for `perf record`: steps a fleet of one airframe, hovering 10 m
//! up (rovers and boats on the ground), and prints the best of five rounds.
//!
//! ```text
//! cargo run --release --example step_profile -- quad 1000 [--parallel]
//! ```

use std::path::Path;
use std::time::Instant;

use mavswarm::scenario::Scenario;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = args.first().map_or("quad", String::as_str);
    let count: usize = args.get(1).map_or(Ok(1000), |c| c.parse())?;
    let parallel = args.iter().any(|a| a == "--parallel");
    let alt = if matches!(kind, "rover" | "rover_skid" | "boat") {
        0.0
    } else {
        10.0
    };
    let text = format!(
        "[spawn]\nlayout = \"grid\"\n[[fleet]]\nparams = \"{kind}\"\ncount = {count}\nstart_alt_m = {alt:.1}\n"
    );
    let mut world = Scenario::from_text(Path::new("<step_profile>"), &text)?.build_world();
    world.set_parallel(parallel);
    let ticks = (2_000_000 / count.max(1)).max(10);
    let mut best: f64 = 0.0;
    for _ in 0..5 {
        let start = Instant::now();
        for _ in 0..ticks {
            world.step();
        }
        best = best.max((ticks * count) as f64 / start.elapsed().as_secs_f64());
    }
    println!(
        "{kind} x {count}: {:.3} M vehicle-steps/s (best of 5)",
        best / 1e6
    );
    Ok(())
}
