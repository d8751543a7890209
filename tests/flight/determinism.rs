//! Determinism: the same scenario and seed give the same bytes; serial and
//! parallel stepping and batch runs agree exactly; shard tables concatenate
//! to the whole table.

use std::path::Path;
use std::process::Command as Process;

use mavswarm::scenario::Scenario;
use mavswarm::sim::batch::{Batch, shard};
use mavswarm::vehicle::{Command, FlightMode, Setpoint};
use mavswarm::world::World;

/// The world of scenario `text` (read as `file`), every vehicle armed and
/// taking off to `first_m` + `step_m` × its index.
fn taking_off(file: &str, text: &str, first_m: f64, step_m: f64) -> World {
    let s = Scenario::parse(Path::new(file), text, &[]).unwrap();
    let mut w = s.build_world();
    for (i, a) in w.agents.iter_mut().enumerate() {
        a.command(Command::Arm);
        a.command(Command::Takeoff {
            alt_rel_m: Some(first_m + i as f64 * step_m),
        });
    }
    w
}

fn gusty_fleet(n: usize) -> World {
    let text = format!(
        "[link]\napi_remote_port = 30540\n\n[env]\nwind_ned_mps = [1.0, 2.0, 0.0]\ngust_std_mps = 1.5\n\n[sim]\nseed = 42\n\n[[fleet]]\nparams = \"quad\"\ncount = {n}\n"
    );
    taking_off("./determinism.toml", &text, 3.0, 0.1)
}

#[test]
fn parallel_stepping_gives_the_same_state_as_serial() {
    let run = |threads: usize, parallel: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut w = gusty_fleet(80);
            w.set_parallel(parallel);
            for k in 0..1500 {
                if k == 1000 {
                    for a in &mut w.agents {
                        let p = a.pos_ned_m();
                        a.config_mut().setpoint_timeout_s = f64::INFINITY;
                        a.command(Command::Setpoint(Setpoint {
                            pos_ned_m: [Some(p.x + 10.0), Some(p.y), Some(-4.0)],
                            ..Setpoint::default()
                        }));
                        a.command(Command::SetMode(FlightMode::Guided));
                    }
                }
                w.step();
            }
            w.state_hash()
        })
    };
    let serial = run(1, false);
    assert_eq!(serial, run(1, true), "one thread, parallel path");
    assert_eq!(serial, run(2, true), "two threads");
    assert_eq!(serial, run(2, false), "serial path on a pool of two");
}

/// Steps `world` for `ticks` ticks and, beside it, a copy of each of its
/// agents on its own (`Agent::step`, with the wind and air the world gave
/// it that tick); then asserts every agent's state is the same both ways.
fn assert_world_steps_each_as_alone(world: &mut World, ticks: usize) {
    let mut alone = world.agents.clone();
    let dt = world.dt_s();
    for _ in 0..ticks {
        let tick = world.tick();
        world.step();
        for (a, w) in alone.iter_mut().zip(&world.agents) {
            a.set_air(w.wind_ned_mps(), *w.air(), w.air_alt_msl_m());
            a.step(dt, tick);
        }
    }
    assert_eq!(world.agents.len(), alone.len());
    for (i, (a, b)) in world.agents.iter().zip(&alone).enumerate() {
        assert_eq!(a.pos_ned_m(), b.pos_ned_m(), "vehicle {i} position");
        assert_eq!(a.vel_ned_mps(), b.vel_ned_mps(), "vehicle {i} velocity");
        assert_eq!(a.attitude(), b.attitude(), "vehicle {i} attitude");
        assert_eq!(
            a.rates_frd_radps(),
            b.rates_frd_radps(),
            "vehicle {i} rates"
        );
        assert_eq!(a.throttle(), b.throttle(), "vehicle {i} throttle");
    }
}

#[test]
fn stepping_multirotors_in_lanes_equals_stepping_each_alone() {
    // Quads and hexas interleaved with other kinds, a fleet size that
    // leaves partly filled lane blocks: the world's lane stepping gives
    // every vehicle the state it gets when stepped on its own.
    let text = "[link]\napi_remote_port = 30560\n\n[[fleet]]\nparams = \"quad\"\ncount = 13\n\n[[fleet]]\nparams = \"rover\"\ncount = 2\n\n[[fleet]]\nparams = \"hexa\"\ncount = 7\n\n[[fleet]]\nparams = \"plane\"\ncount = 1\n\n[[fleet]]\nparams = \"quad\"\ncount = 14\n";
    let mut world = taking_off("./lanes.toml", text, 2.0, 0.2);
    assert_world_steps_each_as_alone(&mut world, 2000);
    for (i, a) in world.agents.iter().enumerate() {
        if a.multirotor().is_some() {
            assert!(a.pos_ned_m().z < -1.0, "multirotor {i} took off");
        }
    }
}

#[test]
fn stepping_planes_in_lanes_equals_stepping_each_alone() {
    // Planes among other kinds, in blocks of four, two and one: each gets
    // the state it gets when stepped on its own, through the takeoff and
    // the climb (in wind, so the air vector is not the body velocity).
    let text = "[link]\napi_remote_port = 30570\n\n[env]\nwind_ned_mps = [2.0, -1.0, 0.0]\n\n[[fleet]]\nparams = \"plane\"\ncount = 5\n\n[[fleet]]\nparams = \"quad\"\ncount = 3\n\n[[fleet]]\nparams = \"plane\"\ncount = 2\n\n[[fleet]]\nparams = \"rover\"\ncount = 1\n\n[[fleet]]\nparams = \"plane\"\ncount = 1\n";
    let mut world = taking_off("./plane_lanes.toml", text, 30.0, 2.0);
    assert_world_steps_each_as_alone(&mut world, 5000);
    let flying = world
        .agents
        .iter()
        .filter(|a| a.fixed_wing().is_some() && a.vel_ned_mps().norm() > 10.0)
        .count();
    assert_eq!(flying, 8, "every plane is flying");
}

#[test]
fn worlds_stepped_together_equal_worlds_stepped_alone() {
    // Small worlds of every kind, in gusts, one at another physics rate:
    // stepped together their multirotors share lane blocks (and leave
    // them part filled at the end), and each world must end every tick as
    // it does stepped alone.
    let world = |fleet: &str, rate_hz: f64, seed: u64| {
        let text = format!(
            "[link]\napi_remote_port = 30580\n\n[env]\nwind_ned_mps = [1.0, 2.0, 0.0]\ngust_std_mps = 1.5\n\n[sim]\nseed = {seed}\nphysics_rate_hz = {rate_hz:?}\n\n{fleet}"
        );
        taking_off("./together.toml", &text, 3.0, 0.3)
    };
    let fleet = |kinds: &[(&str, usize)]| {
        kinds
            .iter()
            .map(|(k, n)| format!("[[fleet]]\nparams = \"{k}\"\ncount = {n}\n\n"))
            .collect::<String>()
    };
    let mut together = vec![
        world(&fleet(&[("quad", 3)]), 250.0, 1),
        world(&fleet(&[("hexa", 1), ("plane", 1), ("quad", 2)]), 250.0, 2),
        world(&fleet(&[("quad", 1), ("rover", 1), ("boat", 1)]), 200.0, 3),
        world(&fleet(&[("quad", 2)]), 250.0, 4),
    ];
    let mut alone = together.clone();
    for k in 0..1500 {
        World::step_together(&mut together);
        alone.iter_mut().for_each(World::step);
        if k % 100 == 99 {
            for (i, (a, b)) in together.iter().zip(&alone).enumerate() {
                assert_eq!(a.tick(), b.tick(), "world {i} tick");
                assert_eq!(a.state_hash(), b.state_hash(), "world {i} at tick {k}");
            }
        }
    }
    for w in &together {
        for a in w.agents.iter().filter(|a| a.multirotor().is_some()) {
            assert!(a.pos_ned_m().z < -1.0, "every multirotor took off");
        }
    }
}

#[test]
fn batch_runs_stepped_together_equal_runs_stepped_alone() {
    // A batch steps its small runs four at a time on a thread; two physics
    // rates in one group (so the runs end at other ticks) and a single
    // thread, so every group is full.
    let b = Batch::new(
        Path::new("missions/batch_gusts.toml"),
        &["sim.duration_s=30.0".to_string()],
        &["sim.physics_rate_hz=200..250:2".to_string()],
        3,
        11,
        None,
    )
    .unwrap();
    let specs = b.specs();
    let grouped = table(&b, &specs, 1);
    let alone: Vec<String> = specs
        .iter()
        .map(|spec| {
            let s = b.scenario(spec).unwrap();
            mavswarm::sim::batch::run_one(&s, spec.clone(), 30.0).csv_row()
        })
        .collect();
    assert_eq!(grouped.len(), 6);
    assert_eq!(grouped, alone);
}

#[test]
fn a_different_seed_changes_the_gusts() {
    let mut a = gusty_fleet(2);
    let mut b = gusty_fleet(2).with_environment(43, a_wind());
    for _ in 0..1000 {
        a.step();
        b.step();
    }
    assert_ne!(a.state_hash(), b.state_hash());
}

fn a_wind() -> mavswarm::env::wind::WindConfig {
    mavswarm::env::wind::WindConfig {
        wind_ned_mps: [1.0, 2.0, 0.0],
        gust_std_mps: 1.5,
        gust_tau_s: 2.0,
        ..Default::default()
    }
}

fn batch() -> Batch {
    Batch::new(
        Path::new("missions/batch_gusts.toml"),
        &["sim.duration_s=40.0".to_string()],
        &["env.gust_std_mps=0.5..1.5:2".to_string()],
        3,
        7,
        None,
    )
    .unwrap()
}

fn table(b: &Batch, specs: &[mavswarm::sim::batch::RunSpec], jobs: usize) -> Vec<String> {
    b.run(specs, jobs, &|| {})
        .unwrap()
        .iter()
        .map(|r| r.csv_row())
        .collect()
}

#[test]
fn batch_serial_parallel_and_shards_agree() {
    let b = batch();
    let specs = b.specs();
    assert_eq!(specs.len(), 6);
    let serial = table(&b, &specs, 1);
    let parallel = table(&b, &specs, 2);
    assert_eq!(serial, parallel);
    let mut concat = Vec::new();
    for k in 0..4 {
        concat.extend(table(&b, &shard(specs.clone(), k, 4), 2));
    }
    assert_eq!(serial, concat);
    // Different seeds, different gusts: the runs of one sweep point differ.
    assert_ne!(serial[0].rsplit(',').next(), serial[1].rsplit(',').next());
}

#[test]
fn batch_output_is_byte_identical_across_processes() {
    let exe = env!("CARGO_BIN_EXE_mavswarm");
    let out = |dir: &str, extra: &[&str]| {
        let dir = std::env::temp_dir().join(format!("mavswarm-det-{}-{dir}", std::process::id()));
        let st = Process::new(exe)
            .args([
                "batch",
                "missions/batch_gusts.toml",
                "--duration",
                "30",
                "--runs",
                "2",
                "--seed",
                "5",
                "--record",
            ])
            .arg(&dir)
            .args(extra)
            .status()
            .unwrap();
        assert!(st.success());
        std::fs::read(dir.join("summary.csv")).unwrap()
    };
    let a = out("a", &["--jobs", "1"]);
    let b = out("b", &["--jobs", "2"]);
    assert_eq!(a, b);
    let s0 = out("s0", &["--shard", "0/2"]);
    let s1 = out("s1", &["--shard", "1/2"]);
    assert_eq!(
        [s0, s1].concat(),
        a,
        "shard tables concatenate to the whole table"
    );
    assert!(
        String::from_utf8(a)
            .unwrap()
            .starts_with("run,seed,completed,")
    );
}

#[test]
fn bad_batch_input_exits_2_and_names_the_key() {
    let exe = env!("CARGO_BIN_EXE_mavswarm");
    let o = Process::new(exe)
        .args([
            "batch",
            "missions/batch_gusts.toml",
            "--sweep",
            "sim.physics_rate_hz=-10..-5:2",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("sim.physics_rate_hz"), "{err}");
}
