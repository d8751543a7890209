//! Ground and surface vehicles (issue 5): rover speed, turning and skid
//! yaw rate, boat surge equilibrium and drift, waypoint squares, and a
//! multirotor returning to a moving rover base. The reference checks are
//! those of `mavswarm validate --report` (`mavswarm::validate::ground`).

use mavswarm::airframe;
use mavswarm::control::ground::{Route, distance_to_segment};
use mavswarm::math::Vector3;
use mavswarm::model::ground::{GroundSurface, RoverCommand, RoverInput, RoverState};
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{Agent, Command, FlightMode, LandedState, Outcome, Setpoint};
use mavswarm::world::World;

use crate::common;
use common::{assert_checks, run_for, world_of};
use mavswarm::validate;

use validate::ground::rover_params;

#[test]
fn rover_speed_step_reaches_90_percent_in_the_acceleration_limited_time() {
    assert_checks(&validate::ground::rover_speed_step());
}

#[test]
fn ackermann_radius_at_full_lock_is_wheelbase_over_tan_delta() {
    assert_checks(&validate::ground::turning());
}

#[test]
fn rover_top_speed_and_acceleration_match_sitl() {
    assert_checks(&validate::ground::rover_top_speed_and_acceleration());
}

#[test]
fn boat_steady_surge_equals_damping_equilibrium() {
    assert_checks(&validate::ground::boat_surge());
}

#[test]
fn boat_with_thrusters_off_drifts_with_the_current() {
    assert_checks(&validate::ground::boat_current_drift());
}

fn square_cross_track(fleet: &str, side_m: f64, current: Option<Vector3>) -> f64 {
    let mut w = world_of(&[fleet]);
    let wps = vec![
        Vector3::new(side_m, 0.0, 0.0),
        Vector3::new(side_m, side_m, 0.0),
        Vector3::new(0.0, side_m, 0.0),
        Vector3::new(0.0, 0.0, 0.0),
    ];
    let a = &mut w.agents[0];
    let start = a.pos_ned_m();
    let route = Route::new(start, wps.clone(), false);
    if let Some(r) = a.rover_mut() {
        r.route = Some(route);
    } else if let Some(b) = a.boat_mut() {
        b.route = Some(route);
        if let Some(c) = current {
            b.water.current_ned_mps = c;
        }
    }
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::SetMode(FlightMode::Mission)),
        Outcome::Accepted
    );
    let mut legs = vec![start];
    legs.extend(wps.iter().copied());
    let mut worst: f64 = 0.0;
    let mut worst_at = (0.0, start);
    let dt = w.dt_s();
    for _ in 0..(4.0 * side_m / 1.0 / dt) as usize {
        w.step();
        let p = w.agents[0].pos_ned_m();
        let d = legs
            .windows(2)
            .map(|s| distance_to_segment(&s[0], &s[1], &p))
            .fold(f64::INFINITY, f64::min);
        if d > worst {
            worst = d;
            worst_at = (w.time_s(), p);
        }
    }
    println!(
        "{fleet}: worst cross-track {worst:.3} m at t {:.1} s, position {:.2} {:.2}",
        worst_at.0, worst_at.1.x, worst_at.1.y
    );
    let end = w.agents[0].pos_ned_m();
    assert!(
        end.xy().norm() < 2.5,
        "{fleet} ended at {end}, not back at the start"
    );
    worst
}

#[test]
fn rover_follows_a_square_within_1_m() {
    for fleet in ["rover:1", "rover_skid:1"] {
        let e = square_cross_track(fleet, 30.0, None);
        println!("{fleet} square 30 m: max cross-track {e:.3} m");
        assert!(e < 1.0, "{fleet} cross-track {e:.3} m (limit 1 m)");
    }
}

#[test]
fn boat_follows_a_square_within_3_m() {
    let e = square_cross_track("boat:1", 50.0, None);
    println!("boat square 50 m: max cross-track {e:.3} m");
    assert!(e < 3.0, "boat cross-track {e:.3} m (limit 3 m)");
}

#[test]
fn boat_keeps_station_against_current() {
    let mut w = world_of(&["boat:1"]);
    w.agents[0].boat_mut().expect("boat").water.current_ned_mps = Vector3::new(0.5, 0.0, 0.0);
    assert_eq!(w.agents[0].command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        w.agents[0].command(Command::SetMode(FlightMode::Hold)),
        Outcome::Accepted
    );
    run_for(&mut w, 120.0);
    let mut worst: f64 = 0.0;
    for _ in 0..(60.0 / w.dt_s()) as usize {
        w.step();
        worst = worst.max(w.agents[0].pos_ned_m().xy().norm());
    }
    println!("boat station keeping in 0.5 m/s current: max error {worst:.3} m");
    assert!(worst < 3.0, "station error {worst:.3} m");
}

#[test]
fn ground_vehicles_refuse_takeoff_and_land_and_stay_on_ground() {
    let mut w = world_of(&["rover:1", "boat:1"]);
    for a in &mut w.agents {
        assert!(!a.kind().is_aircraft());
        assert_eq!(a.command(Command::Arm), Outcome::Accepted);
        assert_eq!(
            a.command(Command::Takeoff {
                alt_rel_m: Some(5.0)
            }),
            Outcome::Denied
        );
        assert_eq!(a.command(Command::Land), Outcome::Denied);
        assert_eq!(a.command(Command::ReturnToLaunch), Outcome::Accepted);
        assert_eq!(a.landed_state(), LandedState::OnGround);
    }
    run_for(&mut w, 15.0);
    for a in &w.agents {
        assert!(a.armed(), "{} auto-disarmed", a.name());
    }
}

#[test]
fn reposition_drives_there_and_stops() {
    let mut w = world_of(&["rover:1"]);
    let a = &mut w.agents[0];
    a.command(Command::Arm);
    let goal = Vector3::new(20.0, -10.0, 0.0);
    assert_eq!(
        a.command(Command::Reposition {
            pos_ned_m: goal,
            yaw_rad: None
        }),
        Outcome::Accepted
    );
    run_for(&mut w, 20.0);
    let a = &w.agents[0];
    assert!(
        (a.pos_ned_m() - goal).xy().norm() < 1.5,
        "at {}",
        a.pos_ned_m()
    );
    assert!(
        a.vel_ned_mps().norm() < 0.05,
        "still moving {}",
        a.vel_ned_mps()
    );
}

#[test]
fn quad_returns_to_a_moving_rover_lands_on_it_and_rides_along() {
    let mut s = Scenario::from_fleet_args(
        &["rover:1".to_string(), "quad:1".to_string()],
        std::path::Path::new("."),
    )
    .expect("fleet");
    s.vehicles[1].agent.base_index = Some(0);
    s.vehicles[1].agent.spawn_ned_m = Vector3::new(0.0, 5.0, -8.0);
    let mut w = s.build_world();
    assert_eq!(w.agents[1].base_index(), Some(0));
    // The rover drives north at 2 m/s.
    w.agents[0].command(Command::Arm);
    w.agents[0].command(Command::ChangeSpeed {
        speed_mps: Some(2.0),
    });
    w.agents[0].command(Command::Reposition {
        pos_ned_m: Vector3::new(300.0, 0.0, 0.0),
        yaw_rad: None,
    });
    run_for(&mut w, 5.0);
    assert_eq!(
        w.agents[1].command(Command::ReturnToLaunch),
        Outcome::Accepted
    );
    let mut landed_at = None;
    for _ in 0..(60.0 / w.dt_s()) as usize {
        w.step();
        if w.agents[1].landed_state() == LandedState::OnGround {
            landed_at = Some(w.time_s());
            break;
        }
    }
    let t = landed_at.expect("the quad landed");
    let (r, q) = (w.agents[0].pos_ned_m(), w.agents[1].pos_ned_m());
    let deck = r.z - 0.3;
    println!(
        "quad landed on the rover at t {t:.1} s, offset {:.3} m",
        (q - r).xy().norm()
    );
    assert!(
        (q - r).xy().norm() < 0.6,
        "landed {:.2} m from the rover",
        (q - r).xy().norm()
    );
    assert!(
        (q.z - deck).abs() < 0.02,
        "on the deck: z {} vs {deck}",
        q.z
    );
    let off0 = q - r;
    run_for(&mut w, 10.0);
    let (r2, q2) = (w.agents[0].pos_ned_m(), w.agents[1].pos_ned_m());
    assert!((r2 - r).norm() > 15.0, "the rover moved on");
    assert!(
        ((q2 - r2) - off0).norm() < 0.05,
        "carried along: offset changed by {}",
        ((q2 - r2) - off0).norm()
    );
    // And it can take off from the deck again.
    w.agents[1].command(Command::Arm);
    assert_eq!(
        w.agents[1].command(Command::Takeoff {
            alt_rel_m: Some(4.0)
        }),
        Outcome::Accepted
    );
    run_for(&mut w, 6.0);
    assert!(
        w.agents[1].pos_ned_m().z < -3.0,
        "took off: z {}",
        w.agents[1].pos_ned_m().z
    );
}

#[test]
fn bases_give_identical_results_serial_and_parallel() {
    // 40 rover + quad pairs: 80 agents, above the parallel threshold.
    let s = Scenario::from_fleet_args(
        &["rover:1".to_string(), "quad:1".to_string()],
        std::path::Path::new("."),
    )
    .expect("fleet");
    let run = |parallel: bool| {
        let mut agents = Vec::new();
        for k in 0..40 {
            let mut rover = s.vehicles[0].agent.clone();
            rover.spawn_ned_m = Vector3::new(0.0, 10.0 * k as f64, 0.0);
            let mut quad = s.vehicles[1].agent.clone();
            quad.spawn_ned_m = Vector3::new(-3.0, 10.0 * k as f64, -6.0);
            quad.base_index = Some(2 * k);
            agents.push(Agent::new(&s.vehicles[0].params, rover));
            agents.push(Agent::new(&s.vehicles[1].params, quad));
        }
        let mut w = World::new(s.home, s.physics_rate_hz, agents);
        assert!(w.agents.len() >= mavswarm::world::PARALLEL_THRESHOLD);
        w.set_parallel(parallel);
        for k in 0..40 {
            w.agents[2 * k].command(Command::Arm);
            w.agents[2 * k].command(Command::Reposition {
                pos_ned_m: Vector3::new(50.0, 10.0 * k as f64, 0.0),
                yaw_rad: None,
            });
            w.agents[2 * k + 1].command(Command::ReturnToLaunch);
        }
        run_for(&mut w, 8.0);
        w.state_hash()
    };
    assert_eq!(run(false), run(true));
}

#[test]
fn scenario_base_must_name_a_rover_or_boat() {
    let dir = std::env::temp_dir().join(format!("mavswarm-ground-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("bad_base.toml");
    std::fs::write(
        &file,
        "[[fleet]]\nparams = \"quad\"\ncount = 2\n\n[[fleet]]\nparams = \"quad\"\nbase = 1\n",
    )
    .expect("write");
    let err = Scenario::load(&file).expect_err("a quad is not a base");
    assert_eq!(err.key(), Some("fleet[1].base"), "{err}");
    std::fs::write(
        &file,
        "[[fleet]]\nparams = \"boat\"\n\n[[fleet]]\nparams = \"quad\"\nbase = 0\n",
    )
    .expect("write");
    let s = Scenario::load(&file).expect("a boat is a base");
    assert_eq!(s.vehicles[1].agent.base_index, Some(0));
    std::fs::write(
        &file,
        "[water]\ncurrent_ned_mps = [0.2, -0.1]\n\n[[fleet]]\nparams = \"boat\"\n",
    )
    .expect("write");
    let w = Scenario::load(&file).expect("water").build_world();
    let c = w.agents[0].boat().expect("boat").water.current_ned_mps;
    assert_eq!((c.x, c.y), (0.2, -0.1));
    std::fs::write(
        &file,
        "[water]\ncurrent_ned_mps = [0.2, 99.0]\n\n[[fleet]]\nparams = \"boat\"\n",
    )
    .expect("write");
    let err = Scenario::load(&file).expect_err("too fast");
    assert_eq!(err.key(), Some("water.current_ned_mps[1]"), "{err}");
    let ok = Scenario::load(std::path::Path::new("missions/base_station.toml")).expect("mission");
    assert_eq!(ok.vehicles[1].agent.base_index, Some(0));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_rover_params_name_file_and_key() {
    let dir = std::env::temp_dir().join(format!("mavswarm-ground-p-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let text = std::fs::read_to_string("params/rover.toml")
        .expect("rover.toml")
        .replace("accel_max_mps2 = 10.0", "accel_max_mps2 = 30.0");
    let file = dir.join("fast_rover.toml");
    std::fs::write(&file, text).expect("write");
    let err = airframe::load(file.to_str().expect("utf-8"), std::path::Path::new("."))
        .expect_err("beyond traction");
    assert_eq!(err.key(), Some("chassis.accel_max_mps2"), "{err}");
    assert!(err.to_string().contains("fast_rover.toml"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn default_fleet_is_heterogeneous() {
    use mavswarm::vehicle::VehicleKind;
    let w = Scenario::default_fleet().build_world();
    let kinds: Vec<VehicleKind> = w.agents.iter().map(|a| a.kind()).collect();
    assert_eq!(
        kinds,
        [
            VehicleKind::Multirotor,
            VehicleKind::Multirotor,
            VehicleKind::Multirotor,
            VehicleKind::FixedWing,
            VehicleKind::Rover,
            VehicleKind::Boat
        ]
    );
}

#[test]
fn boat_follows_a_square_in_a_current_within_3_m() {
    let e = square_cross_track("boat:1", 50.0, Some(Vector3::new(0.0, 0.3, 0.0)));
    println!("boat square 50 m in a 0.3 m/s cross current: max cross-track {e:.3} m");
    assert!(e < 3.0, "boat cross-track {e:.3} m (limit 3 m)");
}

#[test]
fn rover_full_brake_stops_within_the_braking_limit_distance() {
    let p = rover_params("rover");
    let m = p.model();
    let v0 = 10.0;
    let mut s = RoverState {
        speed_mps: v0,
        ..RoverState::default()
    };
    let input = RoverInput {
        cmd: RoverCommand {
            throttle: -1.0,
            steering: 0.0,
        },
        ground: GroundSurface::default(),
        wind_ned_mps: Vector3::zeros(),
    };
    let dt = 0.004;
    let mut t = 0.0;
    while s.speed_mps > 0.01 && t < 10.0 {
        m.step(&mut s, &input, dt);
        t += dt;
    }
    let d = s.pos_ned_m.x;
    // Braking alone gives v²/(2 a_b); rolling resistance and drag only help.
    let upper = v0 * v0 / (2.0 * m.brake_max_mps2);
    let g = m.gravity_mps2;
    let lower =
        v0 * v0 / (2.0 * (m.brake_max_mps2 + m.rolling_coeff * g + m.drag_coeff_per_m() * v0 * v0));
    println!(
        "rover full brake from {v0} m/s: {d:.3} m in {t:.2} s (bounds {lower:.3}–{upper:.3} m)"
    );
    assert!(
        d > lower && d < upper * 1.01,
        "stop distance {d:.3} m outside {lower:.3}–{upper:.3} m"
    );
    assert!(
        s.speed_mps.abs() < 0.05 && s.speed_mps > -0.05,
        "no reversing: {}",
        s.speed_mps
    );
}

#[test]
fn absurd_targets_never_put_nan_in_the_state() {
    let mut w = world_of(&["rover:1", "boat:1"]);
    for a in &mut w.agents {
        a.command(Command::Arm);
        assert_eq!(
            a.command(Command::Reposition {
                pos_ned_m: Vector3::new(1e300, -1e300, 0.0),
                yaw_rad: None
            }),
            Outcome::Denied,
            "outside the world bound"
        );
    }
    run_for(&mut w, 2.0);
    for a in &mut w.agents {
        a.command(Command::Setpoint(Setpoint {
            vel_ned_mps: [Some(1e300), Some(1e300), None],
            ..Setpoint::default()
        }));
        a.command(Command::SetMode(FlightMode::Guided));
    }
    run_for(&mut w, 2.0);
    for a in &w.agents {
        let p = a.pos_ned_m();
        let v = a.vel_ned_mps();
        assert!(
            p.iter().chain(v.iter()).all(|x| x.is_finite()),
            "{}: {p} {v}",
            a.name()
        );
        assert!(a.attitude().coords.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn boat_allocation_keeps_the_yaw_moment_and_respects_thrust_limits() {
    let w = world_of(&["boat:1"]);
    let b = w.agents[0].boat().expect("boat");
    let m = &b.model;
    let (t_max, t_min) = m.thrust_limits_n();
    // Unsaturated: exact.
    let cmd = b.allocate(60.0, 10.0);
    let tau = m.tau(&cmd.0);
    assert!(
        (tau.x - 60.0).abs() < 1e-9 && (tau.z - 10.0).abs() < 1e-9,
        "{tau}"
    );
    // Saturated surge: the yaw moment is kept, the surge force reduced.
    let cmd = b.allocate(1000.0, 30.0);
    let tau = m.tau(&cmd.0);
    assert!((tau.z - 30.0).abs() < 1e-9, "yaw moment {}", tau.z);
    assert!(
        tau.x < 2.0 * t_max && tau.x > 2.0 * t_max - 2.0 * 30.0 / (2.0 * m.thruster_arm_m) - 1e-9
    );
    for n in cmd.0 {
        let t = m.thrust_n(n);
        assert!(t <= t_max + 1e-9 && t >= t_min - 1e-9);
    }
}

#[test]
fn rover_and_boat_return_to_launch_and_hold() {
    let mut w = world_of(&["rover:1", "boat:1"]);
    let homes: Vec<Vector3> = w.agents.iter().map(|a| a.home_ned_m()).collect();
    for a in &mut w.agents {
        a.command(Command::Arm);
        let p = a.pos_ned_m();
        a.command(Command::Reposition {
            pos_ned_m: p + Vector3::new(30.0, 10.0, 0.0),
            yaw_rad: None,
        });
    }
    run_for(&mut w, 30.0);
    for a in &mut w.agents {
        assert_eq!(a.command(Command::ReturnToLaunch), Outcome::Accepted);
        assert_eq!(a.mode(), FlightMode::ReturnToLaunch);
    }
    run_for(&mut w, 45.0);
    for (a, h) in w.agents.iter().zip(&homes) {
        let e = (a.pos_ned_m() - h).xy().norm();
        println!(
            "{} RTL: {e:.2} m from home, speed {:.3} m/s",
            a.name(),
            a.vel_ned_mps().norm()
        );
        assert!(e < 2.0, "{} is {e:.2} m from home", a.name());
        assert!(a.vel_ned_mps().norm() < 0.2, "{} still moving", a.name());
    }
}
