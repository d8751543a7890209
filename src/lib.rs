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
//! The core is its own crate, `mavswarm-core` (`crates/mavswarm-core`),
//! re-exported here under the same paths: its `Cargo.toml` has no I/O,
//! MAVLink or file-format crate, so the compiler keeps it pure.
//! Around it:
//! - [`config`], [`airframe`], [`scenario`]: TOML files with errors that
//!   name the file and the key.
//! - [`mission_file`]: QGC `.plan` and WPL 110 mission files.
//! - [`link`]: MAVLink endpoints, the only socket code.
//! - [`sim`]: the clock and the real-time runner.
//! - [`record`]: recordings (tlog, ground truth, events, summary) off the
//!   tick on a writer thread.
//! - [`validate`]: the validation checks against published references
//!   (`mavswarm validate --report`, docs/validation.md).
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
//!
//! ## Example: a position setpoint in Guided, as a client would stream it
//! ```
//! use mavswarm::scenario::Scenario;
//! use mavswarm::vehicle::{Command, FlightMode, Outcome, Setpoint};
//! let fleet = ["quad:1".to_string(), "rover:1".to_string()];
//! let mut world = Scenario::from_fleet_args(&fleet, std::path::Path::new("."))
//!     .unwrap()
//!     .build_world();
//! assert_eq!(world.agents.len(), 2);
//! let rover = &mut world.agents[1];
//! assert_eq!(rover.command(Command::Arm), Outcome::Accepted);
//! // A rover cannot take off: the command is refused, as MAVLink's DENIED.
//! assert_eq!(rover.command(Command::Takeoff { alt_rel_m: Some(5.0) }), Outcome::Denied);
//! let start = rover.pos_ned_m();
//! let goal = Setpoint {
//!     pos_ned_m: [Some(start.x + 10.0), Some(start.y), None],
//!     ..Setpoint::default()
//! };
//! rover.command(Command::Setpoint(goal));
//! assert_eq!(rover.command(Command::SetMode(FlightMode::Guided)), Outcome::Accepted);
//! for k in 0..(15.0 / world.dt_s()) as usize {
//!     if k % 25 == 0 {
//!         world.agents[1].command(Command::Setpoint(goal));
//!     }
//!     world.step();
//! }
//! let moved = world.agents[1].pos_ned_m() - start;
//! assert!((moved.x - 10.0).abs() < 1.0, "{moved}");
//! ```
//!
//! ## Example: one model, no world
//! ```
//! use mavswarm::model::multirotor::{MultirotorEnv, MultirotorState, RotorCommand, MAX_ROTORS};
//! use mavswarm::params::VehicleParams;
//! let VehicleParams::Multirotor(p) = mavswarm::airframe::load("quad", std::path::Path::new(".")).unwrap() else {
//!     unreachable!()
//! };
//! let model = p.model();
//! let mut speeds = [0.0; MAX_ROTORS];
//! speeds[..model.rotor_count()].fill(model.hover_speed_radps());
//! let mut s = MultirotorState::default();
//! s.body.pos_ned_m.z = -10.0;
//! s.rotor_speed_radps = speeds;
//! for _ in 0..250 {
//!     model.step(&mut s, &RotorCommand(speeds), &MultirotorEnv::default(), 0.004, 0.0);
//! }
//! assert!((s.body.pos_ned_m.z + 10.0).abs() < 1e-6, "hover holds");
//! ```
//!
//! ## Example: the validation checks
//! ```
//! for check in mavswarm::validate::environment::isa() {
//!     assert!(check.pass, "{check:?}");
//! }
//! ```

pub mod airframe;
pub mod config;
pub mod http;
pub mod link;
pub mod mission_file;
pub mod record;
pub mod scenario;
pub mod sim;
pub mod text;
pub mod validate;
pub mod view;

pub use mavswarm_core::{control, env, math, model, params, vehicle, world};
