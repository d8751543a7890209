//! # mavswarm
//!
//! A MAVLink software-in-the-loop emulator for heterogeneous drone fleets.
//! Every vehicle runs its own dynamics and autopilot behind its own MAVLink
//! system ID on UDP, so QGroundControl, MAVProxy, MAVSDK and pymavlink talk
//! to it as to PX4 or ArduPilot SITL.
//!
//! ## One tick, one direction
//!
//! ```text
//!  inbound MAVLink ──► link ──► Command ──┐
//!                                         ▼
//!  scenario ──► World { fleet[ Agent { autopilot ─► model } ] }   (pure, deterministic)
//!                                         │
//!                                         ▼
//!  outbound MAVLink ◄── link ◄── telemetry of each agent
//! ```
//!
//! ## Layout
//!
//! The pure core never touches a socket, a file or the wall clock:
//! - [`math`]: aliases and frame conventions (NED world, FRD body).
//! - [`model`]: equations of motion and the RK4 integrator.
//! - [`control`]: PIDs, the multirotor cascade and its mixer.
//! - [`vehicle`]: the [`vehicle::Agent`]: modes, arming, commands.
//! - [`mod@env`]: geodesy (and, as they come, atmosphere, wind, terrain).
//! - [`world`]: the fleet and one step for all of it.
//! - [`params`]: airframe parameters and their ranges.
//!
//! The core imports nothing from the edges (checked by `tests/layers.rs`).
//! Around it:
//! - [`config`], [`airframe`], [`scenario`]: TOML files with errors that
//!   name the file and the key.
//! - [`mission_file`]: QGC `.plan` and WPL 110 mission files.
//! - [`link`]: MAVLink endpoints, the only socket code.
//! - [`sim`]: the clock and the real-time runner.
//! - [`record`]: recordings (tlog, ground truth, events, summary) off the
//!   tick on a writer thread.
//!
//! ## Example: a headless world
//! ```
//! use mavswarm::scenario::Scenario;
//! use mavswarm::vehicle::Command;
//! let scenario = Scenario::from_fleet_args(&["quad:1".to_string()], std::path::Path::new(".")).unwrap();
//! let mut world = scenario.build_world();
//! world.agents[0].command(Command::Arm);
//! world.agents[0].command(Command::Takeoff { alt_rel_m: Some(5.0) });
//! for _ in 0..(10.0 / world.dt_s()) as usize {
//!     world.step();
//! }
//! assert!((world.agents[0].pos_ned_m().z + 5.0).abs() < 0.3);
//! ```

pub mod airframe;
pub mod config;
pub mod control;
pub mod env;
pub mod http;
pub mod link;
pub mod math;
pub mod mission_file;
pub mod model;
pub mod params;
pub mod record;
pub mod scenario;
pub mod sim;
pub mod validate;
pub mod vehicle;
pub mod world;
