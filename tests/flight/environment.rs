//! The environment in flight: wind and turbulence, terrain from height
//! maps in both formats, water, obstacles and collisions, with the whole
//! vehicle stack (autopilot, model, world) and scenario files as users
//! write them.

use std::path::{Path, PathBuf};

use mavswarm::math::Vector3;
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{CollisionWith, Command, Event, Outcome};
use mavswarm::world::World;

use crate::common;
use common::{run_for, run_for_each};

/// Home of every scenario here (the default home).
const HOME: (f64, f64, f64) = (47.397742, 8.545594, 488.0);
/// Metres per degree of latitude and of longitude at home (WGS-84).
const M_PER_DEG_LAT: f64 = 111_194.9;

fn m_per_deg_lon() -> f64 {
    M_PER_DEG_LAT * HOME.0.to_radians().cos()
}

/// A folder of its own under the target directory for a test's files.
fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("environment-{name}"));
    std::fs::create_dir_all(&d).expect("test folder");
    d
}

fn world(folder: &Path, text: &str) -> World {
    let file = folder.join("scenario.toml");
    std::fs::write(&file, text).expect("write scenario");
    Scenario::load(&file).expect("scenario loads").build_world()
}

fn events(w: &World, i: usize, pick: impl Fn(&Event) -> bool) -> usize {
    w.agents[i]
        .pending_events()
        .iter()
        .filter(|e| pick(e))
        .count()
}

fn takeoff(w: &mut World, i: usize, alt: f64) {
    let a = &mut w.agents[i];
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::Takeoff {
            alt_rel_m: Some(alt)
        }),
        Outcome::Accepted
    );
}

fn go(w: &mut World, i: usize, n: f64, e: f64, d: f64) {
    assert_eq!(
        w.agents[i].command(Command::Reposition {
            pos_ned_m: Vector3::new(n, e, d),
            yaw_rad: None,
        }),
        Outcome::Accepted
    );
}

/// The largest horizontal distance from the hold point over `seconds`.
fn worst_hold_error(w: &mut World, seconds: f64) -> f64 {
    let target = w.agents[0].pos_ned_m();
    let mut worst: f64 = 0.0;
    run_for_each(w, seconds, |w| {
        worst = worst.max((w.agents[0].pos_ned_m() - target).xy().norm());
    });
    worst
}

#[test]
fn a_multirotor_holds_position_in_steady_wind_and_in_turbulence() {
    let d = dir("hold");
    let mut w = world(
        &d,
        "[env]\nwind_speed_mps = 10.0\nwind_from_deg = 270.0\n\n[[fleet]]\nparams = \"quad\"\n",
    );
    takeoff(&mut w, 0, 10.0);
    run_for(&mut w, 30.0);
    let steady = worst_hold_error(&mut w, 30.0);
    println!("quad in a steady 10 m/s wind: worst horizontal error {steady:.3} m");
    assert!(steady < 1.0, "steady wind: {steady:.2} m off (limit 1 m)");
    let mut w = world(
        &d,
        "[env.turbulence]\npreset = \"moderate\"\n\n[[fleet]]\nparams = \"quad\"\n",
    );
    takeoff(&mut w, 0, 10.0);
    run_for(&mut w, 30.0);
    let gusty = worst_hold_error(&mut w, 60.0);
    println!("quad in moderate turbulence: worst horizontal error {gusty:.3} m");
    assert!(
        gusty < 3.0,
        "moderate turbulence: {gusty:.2} m off (limit 3 m)"
    );
    assert!(gusty > 0.01, "the turbulence moved nothing: {gusty}");
}

/// A plane flying 3 km north from its hold in a westerly of `wind_mps`:
/// its mean heading and course, its worst distance from the line it flies
/// (from where the 40 s window starts to the target), its airspeed, and
/// the worst mismatch of airspeed and |ground velocity − wind|.
fn plane_north(name: &str, wind_mps: f64) -> (f64, f64, f64, f64, f64) {
    let d = dir(name);
    let mut w = world(
        &d,
        &format!(
            "[env]\nwind_speed_mps = {wind_mps}\nwind_from_deg = 270.0\n\n[[fleet]]\nparams = \"plane\"\nstart_alt_m = 100.0\n"
        ),
    );
    let start = w.agents[0].pos_ned_m();
    go(&mut w, 0, 3000.0, start.y, -100.0);
    run_for(&mut w, 40.0);
    let (mut worst_cross, mut crab_sum, mut course_sum, mut n) = (0.0f64, 0.0, 0.0, 0.0);
    let mut kinematics_err: f64 = 0.0;
    let mut line_from = None;
    run_for_each(&mut w, 40.0, |w| {
        let a = &w.agents[0];
        let v = a.vel_ned_mps();
        // Ground velocity = air velocity + wind.
        let air = v - a.wind_ned_mps();
        kinematics_err = kinematics_err.max((air.norm() - a.airspeed_mps()).abs());
        let (_, _, yaw) = a.attitude().euler_angles();
        crab_sum += yaw;
        course_sum += v.y.atan2(v.x);
        n += 1.0;
        let p = a.pos_ned_m();
        let p0 = *line_from.get_or_insert(p);
        let dir = (Vector3::new(3000.0, start.y, p.z) - p0).xy().normalize();
        let off = (p - p0).xy();
        worst_cross = worst_cross.max((off.x * dir.y - off.y * dir.x).abs());
    });
    let va = w.agents[0].airspeed_mps();
    (
        crab_sum / n,
        course_sum / n,
        worst_cross,
        va,
        kinematics_err,
    )
}

#[test]
fn a_plane_crabs_into_a_crosswind_and_keeps_its_line() {
    let (_, _, calm_cross, _, _) = plane_north("calm", 0.0);
    let (crab, course, cross, va, kinematics_err) = plane_north("crosswind", 5.0);
    let expected = -(5.0 / va).asin();
    println!(
        "plane in a 5 m/s crosswind: heading {:.2}° (expected {:.2}°), course {:.2}°, off its line {cross:.2} m (calm air: {calm_cross:.2} m)",
        crab.to_degrees(),
        expected.to_degrees(),
        course.to_degrees()
    );
    assert!(
        kinematics_err < 0.05,
        "airspeed vs |ground − wind|: {kinematics_err}"
    );
    assert!(
        (crab - expected).abs() < 2f64.to_radians(),
        "crab {:.2}°",
        crab.to_degrees()
    );
    assert!(
        course.abs() < 2f64.to_radians(),
        "course {:.2}°",
        course.to_degrees()
    );
    // As well as in still air (uncrabbed, the wind would carry it 200 m).
    assert!(
        cross < calm_cross + 2.0,
        "off its line by {cross:.2} m, {calm_cross:.2} m in calm air"
    );
}

/// A hill `peak_m` high above home, Gaussian with `sigma_m`, centred
/// `north_m` north of home, as a function of local north/east.
fn hill(peak_m: f64, sigma_m: f64, north_m: f64) -> impl Fn(f64, f64) -> f64 {
    move |n, e| {
        HOME.2 + peak_m * (-((n - north_m).powi(2) + e * e) / (2.0 * sigma_m * sigma_m)).exp()
    }
}

/// Writes the hill as an ESRI ASCII grid (about 5 m cells) around home.
fn write_asc(path: &Path, h: &impl Fn(f64, f64) -> f64) {
    let cell_deg = 5.0 / M_PER_DEG_LAT;
    let (rows, cols) = (240usize, 160usize);
    // Rows north to south, from 100 m south of home to 1100 m north.
    let south = HOME.0 - 100.0 / M_PER_DEG_LAT;
    let west = HOME.1 - (cols as f64 / 2.0) * cell_deg;
    let mut text = format!(
        "ncols {cols}\nnrows {rows}\nxllcorner {west}\nyllcorner {south}\ncellsize {cell_deg}\nNODATA_value -9999\n"
    );
    for r in 0..rows {
        let lat = south + (rows as f64 - r as f64 - 0.5) * cell_deg;
        let row: Vec<String> = (0..cols)
            .map(|c| {
                let lon = west + (c as f64 + 0.5) * cell_deg;
                let n = (lat - HOME.0) * M_PER_DEG_LAT;
                let e = (lon - HOME.1) * m_per_deg_lon();
                format!("{:.2}", h(n, e))
            })
            .collect();
        text.push_str(&row.join(" "));
        text.push('\n');
    }
    std::fs::write(path, text).expect("write asc");
}

/// Writes the hill as an SRTM 3" tile (N47E008, 1201 × 1201 samples).
fn write_hgt(folder: &Path, h: &impl Fn(f64, f64) -> f64) -> PathBuf {
    let path = folder.join("N47E008.hgt");
    let mut bytes = Vec::with_capacity(1201 * 1201 * 2);
    for r in 0..1201 {
        let lat = 48.0 - r as f64 / 1200.0;
        for c in 0..1201 {
            let lon = 8.0 + c as f64 / 1200.0;
            let n = (lat - HOME.0) * M_PER_DEG_LAT;
            let e = (lon - HOME.1) * m_per_deg_lon();
            bytes.extend_from_slice(&(h(n, e).round() as i16).to_be_bytes());
        }
    }
    std::fs::write(&path, bytes).expect("write hgt");
    path
}

#[test]
fn a_height_map_loads_from_both_formats_and_a_rover_follows_the_hill() {
    let d = dir("hill");
    // 12 m high, σ 150 m, 400 m north of home.
    let h = hill(12.0, 150.0, 400.0);
    write_asc(&d.join("hill.asc"), &h);
    write_hgt(&d, &h);
    let fleet = "[[fleet]]\nparams = \"rover\"\n";
    let asc = world(&d, &format!("[terrain]\nfile = \"hill.asc\"\n\n{fleet}"));
    let hgt = world(&d, &format!("[terrain]\nfile = \"N47E008.hgt\"\n\n{fleet}"));
    let (ta, th) = (
        asc.environment().terrain.as_ref().expect("asc terrain"),
        hgt.environment().terrain.as_ref().expect("hgt terrain"),
    );
    for (n, e) in [
        (0.0, 0.0),
        (250.0, 10.0),
        (400.0, 0.0),
        (480.0, -20.0),
        (700.0, 30.0),
    ] {
        let (a, b, want) = (ta.height_msl_m(n, e), th.height_msl_m(n, e), h(n, e));
        // The 3" tile's 90 m cells cut the 60 m hill's curvature short.
        println!("({n}, {e}): asc {a:.2} hgt {b:.2} true {want:.2}");
        assert!((a - want).abs() < 0.3, "asc at ({n}, {e}): {a} vs {want}");
        assert!((b - a).abs() < 2.5, "hgt at ({n}, {e}): {b} vs asc {a}");
    }
    // The rover drives 800 m north over the hill.
    let mut w = asc;
    assert_eq!(w.agents[0].command(Command::Arm), Outcome::Accepted);
    go(&mut w, 0, 800.0, 0.0, 0.0);
    let (mut worst_z, mut top, mut worst_pitch) = (0.0f64, 0.0f64, 0.0f64);
    run_for_each(&mut w, 400.0, |w| {
        let a = &w.agents[0];
        let p = a.pos_ned_m();
        let ground_down = HOME.2 - h(p.x, p.y);
        worst_z = worst_z.max((p.z - ground_down).abs());
        top = top.max(-p.z);
        // Pitch up the slope: the nose follows the ground's rise ahead.
        let v = a.vel_ned_mps();
        if v.xy().norm() > 0.5 {
            let dn = 0.5;
            let rise = (h(p.x + dn, p.y) - h(p.x - dn, p.y)) / (2.0 * dn) * v.x.signum();
            let (_, pitch, _) = a.attitude().euler_angles();
            worst_pitch = worst_pitch.max((pitch - rise.atan()).abs());
        }
    });
    let p = w.agents[0].pos_ned_m();
    println!(
        "rover over the hill: at {:.1} m north, top {top:.2} m, worst height error {worst_z:.3} m, pitch error {:.2}°",
        p.x,
        worst_pitch.to_degrees()
    );
    assert!(
        p.x > 790.0,
        "rover did not cross the hill: {p:?} {:?} crashed {} {:?}",
        w.agents[0].mode(),
        w.agents[0].crashed(),
        w.agents[0]
            .pending_events()
            .iter()
            .take(6)
            .collect::<Vec<_>>()
    );
    assert!(
        (top - 12.0).abs() < 0.3,
        "top of the hill {top:.2} m, expected 12"
    );
    assert!(worst_z < 0.2, "rover off the ground by {worst_z:.3} m");
    assert!(
        worst_pitch < 1.5f64.to_radians(),
        "pitch off the slope by {:.2}°",
        worst_pitch.to_degrees()
    );
    assert!(!w.agents[0].crashed());
}

#[test]
fn a_plane_flown_into_a_hill_crashes_with_one_event() {
    let d = dir("plane-hill");
    // 150 m high, σ 200 m, 700 m north; the plane holds 60 m above home.
    let h = hill(150.0, 200.0, 700.0);
    write_hgt(&d, &h);
    let mut w = world(
        &d,
        "[terrain]\nfile = \"N47E008.hgt\"\n\n[[fleet]]\nparams = \"plane\"\nstart_alt_m = 60.0\n",
    );
    go(&mut w, 0, 1500.0, 0.0, -60.0);
    run_for(&mut w, 120.0);
    let a = &w.agents[0];
    let crashes = events(&w, 0, |e| matches!(e, Event::Crashed { .. }));
    let p = a.pos_ned_m();
    println!("plane into the hill: crashed {} at {p:?}", a.crashed());
    assert!(a.crashed(), "flew on: {p:?}");
    assert_eq!(crashes, 1);
    assert!(
        p.x > 200.0 && p.x < 700.0,
        "crashed at {p:?}, not on the hill's south slope"
    );
    assert!(!a.armed());
}

#[test]
fn two_multirotors_flown_at_each_other_collide_once_each() {
    let d = dir("pair");
    let mut w = world(
        &d,
        "[collisions]\nresponse = \"crash\"\n\n[[fleet]]\nparams = \"quad\"\ncount = 2\npositions_ned_m = [[0.0, 0.0], [0.0, 20.0]]\n",
    );
    takeoff(&mut w, 0, 5.0);
    takeoff(&mut w, 1, 5.0);
    run_for(&mut w, 12.0);
    go(&mut w, 0, 0.0, 20.0, -5.0);
    go(&mut w, 1, 0.0, 0.0, -5.0);
    run_for(&mut w, 20.0);
    for (i, other) in [(0, 2), (1, 1)] {
        let hits = events(
            &w,
            i,
            |e| matches!(e, Event::Collision(c) if c.with == CollisionWith::Vehicle(other)),
        );
        assert_eq!(hits, 1, "vehicle {i}");
        assert!(w.agents[i].crashed(), "vehicle {i} flew on");
        assert!(!w.agents[i].armed());
    }
    assert_eq!(w.collisions(), 1);
}

#[test]
fn a_multirotor_flown_into_a_box_collides_once_and_reports_fly_on() {
    let d = dir("box");
    let scenario = |response: &str| {
        format!(
            "[collisions]\nresponse = \"{response}\"\n\n[[obstacle]]\ntype = \"box\"\ncenter_ned_m = [15.0, 0.0, -5.0]\nsize_m = [4.0, 10.0, 10.0]\n\n[[fleet]]\nparams = \"quad\"\n"
        )
    };
    let mut w = world(&d, &scenario("crash"));
    takeoff(&mut w, 0, 5.0);
    run_for(&mut w, 12.0);
    go(&mut w, 0, 30.0, 0.0, -5.0);
    run_for(&mut w, 20.0);
    let hits = events(
        &w,
        0,
        |e| matches!(e, Event::Collision(c) if c.with == CollisionWith::Obstacle(0)),
    );
    let p = w.agents[0].pos_ned_m();
    assert_eq!(hits, 1);
    assert!(w.agents[0].crashed());
    // Stopped at the box's near face (13 m) less the vehicle's radius.
    assert!(p.x > 12.0 && p.x < 13.5, "stopped at {p:?}");
    // With `report` it flies through and on.
    let mut w = world(&d, &scenario("report"));
    takeoff(&mut w, 0, 5.0);
    run_for(&mut w, 12.0);
    go(&mut w, 0, 30.0, 0.0, -5.0);
    run_for(&mut w, 20.0);
    let hits = events(&w, 0, |e| matches!(e, Event::Collision(_)));
    assert_eq!(hits, 1);
    assert!(!w.agents[0].crashed());
    assert!(w.agents[0].pos_ned_m().x > 29.0);
}

#[test]
fn a_boat_stops_at_the_shore_and_a_rover_at_the_water_s_edge() {
    let d = dir("shore");
    // A round pond of 30 m around home, the boat in it, the rover 60 m
    // south on dry land.
    let mut w = world(
        &d,
        "[[water.area]]\ncircle_ned_m = [0.0, 0.0]\nradius_m = 30.0\n\n[[fleet]]\nparams = \"boat\"\npositions_ned_m = [[0.0, 0.0]]\n\n[[fleet]]\nparams = \"rover\"\npositions_ned_m = [[-60.0, 0.0]]\n",
    );
    for i in 0..2 {
        assert_eq!(w.agents[i].command(Command::Arm), Outcome::Accepted);
    }
    // The boat heads 80 m north, out of the pond; the rover into it.
    go(&mut w, 0, 80.0, 0.0, 0.0);
    go(&mut w, 1, 0.0, 0.0, 0.0);
    run_for(&mut w, 120.0);
    let (boat, rover) = (w.agents[0].pos_ned_m(), w.agents[1].pos_ned_m());
    println!("boat stopped at {boat:?}, rover at {rover:?}");
    assert!(boat.xy().norm() < 30.0 && boat.x > 25.0, "boat at {boat:?}");
    assert!(
        rover.xy().norm() > 30.0 && rover.x > -36.0,
        "rover at {rover:?}"
    );
    for i in 0..2 {
        let stops = events(&w, i, |e| matches!(e, Event::Stopped { .. }));
        assert_eq!(stops, 1, "vehicle {i}");
        assert!(w.agents[i].vel_ned_mps().norm() < 0.5);
    }
}

#[test]
fn bad_environment_keys_name_the_file_and_the_key() {
    let d = dir("bad");
    for (text, key) in [
        ("[terrain]\nfile = \"missing.asc\"\n", "missing.asc"),
        ("[terrain]\nfile = \"x.tif\"\n", "terrain.file"),
        ("[terrain]\n", "terrain"),
        (
            "[[water.area]]\ncircle_ned_m = [0.0, 0.0]\nradius_m = -1.0\n",
            "water.area[0].radius_m",
        ),
        (
            "[[obstacle]]\ntype = \"box\"\ncenter_ned_m = [0.0, 0.0, 0.0]\nsize_m = [1.0, 0.0, 1.0]\n",
            "obstacle[0].size_m[1]",
        ),
        (
            "[collisions]\nimpact_speed_mps = 0.0\n",
            "collisions.impact_speed_mps",
        ),
        (
            "[atmosphere]\ntemperature_offset_k = 80.0\n",
            "atmosphere.temperature_offset_k",
        ),
        ("[env.turbulence]\npreset = \"hurricane\"\n", "env"),
    ] {
        let file = d.join("bad.toml");
        std::fs::write(&file, format!("{text}\n[[fleet]]\nparams = \"quad\"\n")).unwrap();
        let err = Scenario::load(&file).expect_err(text).to_string();
        assert!(err.contains(key), "{text:?}: {err}");
        assert!(
            err.contains("bad.toml") || err.contains("missing.asc"),
            "{err}"
        );
    }
}

#[test]
fn rovers_and_boats_feel_the_wind() {
    use mavswarm::model::ground::RoverModel;
    let m = RoverModel::default();
    // Still air adds nothing to the model's own drag; a tailwind pushes,
    // a headwind holds back.
    assert_eq!(m.wind_accel_mps2(0.0, 3.0), 0.0);
    assert!(m.wind_accel_mps2(10.0, 0.0) > 0.0);
    assert!(m.wind_accel_mps2(-10.0, 3.0) < 0.0);
    // A disarmed boat drifts downwind: 10 m/s from the west.
    let d = dir("boat-wind");
    let mut w = world(
        &d,
        "[env]\nwind_speed_mps = 10.0\nwind_from_deg = 270.0\n\n[[fleet]]\nparams = \"boat\"\n",
    );
    run_for(&mut w, 60.0);
    let p = w.agents[0].pos_ned_m();
    println!("boat after 60 s in a 10 m/s westerly: {p:?}");
    assert!(p.y > 2.0, "no drift downwind: {p:?}");
    assert!(p.x.abs() < 0.2 * p.y, "drifted across the wind: {p:?}");
}

#[test]
fn the_env_table_parses_with_every_key() {
    use mavswarm::env::turbulence::TurbulencePreset;
    let text = r#"
[env]
wind_speed_mps = 6.0
wind_from_deg = 270.0
gust_std_mps = 0.5
turbulence = { preset = "moderate", length_m = [200.0, 200.0, 50.0] }

[[env.schedule]]
t_s = 60.0
speed_mps = 9.0
from_deg = 300.0
tau_s = 5.0

[[env.gusts]]
t_s = 30.0
duration_s = 4.0
amplitude_ned_mps = [0.0, 5.0, -1.0]

[[fleet]]
params = "quad"
"#;
    let s = Scenario::parse(Path::new("./env.toml"), text, &[]).expect("parses");
    let cfg = &s.wind;
    assert_eq!(cfg.gust_tau_s, 2.0);
    assert_eq!(cfg.schedule[0].down_mps, 0.0);
    assert_eq!(
        cfg.turbulence.as_ref().unwrap().preset,
        Some(TurbulencePreset::Moderate)
    );
    assert_eq!(cfg.gusts.len(), 1);
    for (bad, key) in [
        ("[env]\nwind_speeed_mps = 1.0\n", "wind_speeed_mps"),
        ("[env]\nturbulence = { preset = \"gale\" }\n", "env"),
        ("[[env.gusts]]\nt_s = 1.0\n", "env"),
    ] {
        let err = Scenario::parse(
            Path::new("./env.toml"),
            &format!("{bad}\n[[fleet]]\nparams = \"quad\"\n"),
            &[],
        )
        .expect_err(bad)
        .to_string();
        assert!(
            err.contains(key) && err.contains("env.toml"),
            "{bad:?}: {err}"
        );
    }
}
