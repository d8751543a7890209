//! The emulator as a library, with no MAVLink and no sockets: build a
//! `World` from a scenario, command its vehicles directly, step it and
//! read the ground truth (the "Matlab-only" use: physics and autopilots in a
//! loop you own).
//!
//! ```text
//! cargo run --release --example world_only -- [SECONDS]
//! ```
//!
//! A quad and a hexa take off to 10 m and fly a 20 m square; a rover drives
//! to a point 30 m north. Prints one CSV line per simulated second
//! (`t_s,vehicle,kind,north_m,east_m,down_m,speed_mps,mode`).

use std::path::Path;

use mavswarm::math::Vector3;
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{Command, Outcome};

const SCENARIO: &str = r#"
[sim]
seed = 7

[spawn]
layout = "line"
spacing_m = 5.0

[[fleet]]
params = "quad"

[[fleet]]
params = "hexa"

[[fleet]]
params = "rover"
"#;

fn main() -> anyhow::Result<()> {
    let seconds: f64 = std::env::args().nth(1).map_or(Ok(40.0), |s| s.parse())?;
    let mut world = Scenario::from_text(Path::new("<world_only>"), SCENARIO)?.build_world();
    for a in &mut world.agents {
        anyhow::ensure!(
            a.command(Command::Arm) == Outcome::Accepted,
            "{} did not arm",
            a.name()
        );
    }
    // The two multirotors take off; the rover heads north.
    for a in world.agents.iter_mut().take(2) {
        let takeoff = Command::Takeoff {
            alt_rel_m: Some(10.0),
        };
        anyhow::ensure!(
            a.command(takeoff) == Outcome::Accepted,
            "{}: takeoff",
            a.name()
        );
    }
    let rover_goal = world.agents[2].pos_ned_m() + Vector3::new(30.0, 0.0, 0.0);
    let corners = [(0.0, 0.0), (20.0, 0.0), (20.0, 20.0), (0.0, 20.0)];
    let ticks_per_s = (1.0 / world.dt_s()).round() as u64;
    println!("t_s,vehicle,kind,north_m,east_m,down_m,speed_mps,mode");
    let total = (seconds * ticks_per_s as f64) as u64;
    for tick in 0..=total {
        if tick.is_multiple_of(ticks_per_s) {
            let t = world.time_s();
            let second = t.round() as usize;
            // From 15 s on, a new corner of the square every 6 s.
            if second >= 15 && (second - 15).is_multiple_of(6) {
                let (n, e) = corners[((second - 15) / 6) % corners.len()];
                for a in world.agents.iter_mut().take(2) {
                    let home = a.home_ned_m();
                    let pos_ned_m = Vector3::new(home.x + n, home.y + e, -10.0);
                    a.command(Command::Reposition {
                        pos_ned_m,
                        yaw_rad: None,
                    });
                }
            }
            if second == 1 {
                world.agents[2].command(Command::Reposition {
                    pos_ned_m: rover_goal,
                    yaw_rad: None,
                });
            }
            for (i, a) in world.agents.iter().enumerate() {
                let p = a.pos_ned_m();
                println!(
                    "{t:.1},{i},{:?},{:.2},{:.2},{:.2},{:.2},{:?}",
                    a.kind(),
                    p.x,
                    p.y,
                    p.z,
                    a.vel_ned_mps().norm(),
                    a.mode()
                );
            }
        }
        if tick < total {
            world.step();
        }
    }
    Ok(())
}
