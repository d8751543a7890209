//! Helpers shared by the integration tests: `mod common;` in a test file.
//! Each test crate uses a part of them.
#![allow(dead_code)]

pub mod params;

use std::path::Path;

use mavswarm::scenario::Scenario;
use mavswarm::world::World;

/// The world of built-in `PARAMS:COUNT` fleet groups (`["quad:1"]`,
/// `["rover:1", "boat:1"]`), at the default home.
pub fn world_of(fleet: &[&str]) -> World {
    let args: Vec<String> = fleet.iter().map(|s| (*s).to_string()).collect();
    Scenario::from_fleet_args(&args, Path::new("."))
        .expect("built-in fleet")
        .build_world()
}

/// Physics ticks in `seconds` of simulated time.
pub fn ticks(world: &World, seconds: f64) -> usize {
    (seconds / world.dt_s()).round() as usize
}

/// Steps `world` through `seconds` of simulated time.
pub fn run_for(world: &mut World, seconds: f64) {
    for _ in 0..ticks(world, seconds) {
        world.step();
    }
}

/// Steps `world` through `seconds` of simulated time, calling `each` after
/// every tick.
pub fn run_for_each(world: &mut World, seconds: f64, mut each: impl FnMut(&World)) {
    for _ in 0..ticks(world, seconds) {
        world.step();
        each(world);
    }
}

/// Asserts that every validation check passed (`mavswarm::validate`, the
/// same rows `mavswarm validate --report` prints), printing each.
pub fn assert_checks(rows: &[mavswarm::validate::Check]) {
    assert!(!rows.is_empty(), "no checks");
    for c in rows {
        println!(
            "{}: {}: {} (reference {}, tolerance {}) {}",
            c.group,
            c.name,
            c.measured,
            c.reference,
            c.tolerance,
            if c.pass { "pass" } else { "FAIL" }
        );
    }
    let failed: Vec<_> = rows.iter().filter(|c| !c.pass).collect();
    assert!(failed.is_empty(), "failed checks: {failed:#?}");
}
