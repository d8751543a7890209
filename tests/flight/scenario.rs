//! Scenario and params loading: the three import modes, spawn layouts, and
//! errors that name the file, the key path and what was expected.

use std::path::{Path, PathBuf};

use mavswarm::config::ConfigError;
use mavswarm::scenario::Scenario;

fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mavswarm-scenario-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn quad_params_text() -> String {
    std::fs::read_to_string("params/quad.toml").unwrap()
}

fn expect_err(path: &Path, key: &str, words: &str) -> ConfigError {
    let e = Scenario::load(path).expect_err("must fail");
    let text = e.to_string();
    assert!(
        text.contains(&path.display().to_string()) || text.contains(".toml"),
        "names the file: {text}"
    );
    assert_eq!(e.key(), Some(key), "key path in: {text}");
    assert!(
        text.contains(words),
        "says what was expected ({words}): {text}"
    );
    e
}

#[test]
fn the_three_quads_use_case_loads() {
    let s = Scenario::load(Path::new("missions/three_quads.toml")).unwrap();
    assert_eq!(s.vehicles.len(), 3);
    for (i, v) in s.vehicles.iter().enumerate() {
        assert_eq!(usize::from(v.sysid.get()), 1 + i);
        assert_eq!(v.agent.spawn_ned_m.z, -5.0);
        assert_eq!(v.gcs.local.port() as usize, 18570 + i);
        assert_eq!(v.api.local.port() as usize, 14580 + i);
        assert_eq!(v.api.remote.port() as usize, 14540 + i);
        assert_eq!(v.gcs.remote.port(), 14550);
        assert!(v.gcs.local.ip().is_loopback());
    }
    assert_eq!(s.vehicles[2].agent.spawn_ned_m.y, 10.0);
    // Airborne at start: the world holds them at 5 m.
    let mut w = s.build_world();
    for _ in 0..2500 {
        w.step();
    }
    for a in &w.agents {
        assert!((a.pos_ned_m().z + 5.0).abs() < 0.05, "{}", a.pos_ned_m());
        assert!(a.armed());
    }
}

#[test]
fn three_import_modes_and_grid_spawn() {
    let dir = std::env::current_dir().unwrap();
    let quad = dir.join("params/quad.toml");
    let inline = quad_params_text()
        .replace("[airframe]", "[fleet.inline.airframe]")
        .replace("[rotors]", "[fleet.inline.rotors]")
        .replace("[control]", "[fleet.inline.control]")
        .replace("[battery]", "[fleet.inline.battery]");
    // Inline: top-level keys of the params file go under [fleet.inline].
    let (top, rest) = inline.split_at(inline.find("[fleet.inline.airframe]").unwrap());
    let text = format!(
        "[spawn]\nlayout = \"grid\"\nspacing_m = 4.0\n\n[[fleet]]\nparams = \"{}\"\n\n[[fleet]]\nparams = \"quad\"\ncount = 2\n\n[[fleet]]\ncount = 1\n[fleet.inline]\n{}\n{}",
        quad.display(),
        top.lines()
            .filter(|l| !l.trim_start().starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n"),
        rest
    );
    let p = write("modes.toml", &text);
    let s = Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.vehicles.len(), 4);
    let pos: Vec<(f64, f64)> = s
        .vehicles
        .iter()
        .map(|v| (v.agent.spawn_ned_m.x, v.agent.spawn_ned_m.y))
        .collect();
    assert_eq!(pos, vec![(0.0, 0.0), (0.0, 4.0), (4.0, 0.0), (4.0, 4.0)]);
}

#[test]
fn a_missing_file_is_named() {
    let e = Scenario::load(Path::new("missions/does-not-exist.toml")).unwrap_err();
    assert!(
        e.to_string().contains("missions/does-not-exist.toml"),
        "{e}"
    );
    let p = write(
        "missing-params.toml",
        "[[fleet]]\nparams = \"nope/quad.toml\"\n",
    );
    let e = Scenario::load(&p).unwrap_err();
    assert!(e.to_string().contains("nope/quad.toml"), "{e}");
}

#[test]
fn an_unknown_key_is_named() {
    let p = write(
        "unknown.toml",
        "[sim]\nphysics_rate_hz = 250.0\ngravity = 3.0\n\n[[fleet]]\nparams = \"quad\"\n",
    );
    expect_err(&p, "sim.gravity", "unknown field");
}

#[test]
fn a_wrong_type_is_named() {
    let p = write(
        "type.toml",
        "[[fleet]]\nparams = \"quad\"\ncount = \"three\"\n",
    );
    expect_err(&p, "fleet[0].count", "expected");
}

#[test]
fn an_out_of_range_value_is_named() {
    let p = write(
        "rate.toml",
        "[sim]\nphysics_rate_hz = -5.0\n\n[[fleet]]\nparams = \"quad\"\n",
    );
    expect_err(&p, "sim.physics_rate_hz", "expected a number in");
}

#[test]
fn a_negative_mass_in_a_params_file_names_that_file_and_key() {
    let bad = write(
        "bad_quad.toml",
        &quad_params_text().replace("mass_kg = 2.064", "mass_kg = -1.0"),
    );
    let p = write("neg.toml", "[[fleet]]\nparams = \"bad_quad.toml\"\n");
    let e = Scenario::load(&p).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains(&bad.display().to_string()),
        "names the params file: {text}"
    );
    assert_eq!(e.key(), Some("airframe.mass_kg"));
    assert!(text.contains("expected a positive number"), "{text}");
}

#[test]
fn an_unknown_params_key_and_a_bad_inline_value_are_named() {
    let bad = write(
        "extra_quad.toml",
        &quad_params_text().replace("mass_kg = 2.064", "mass_kg = 2.064\nwingspan_m = 3.0"),
    );
    let p = write("extra.toml", "[[fleet]]\nparams = \"extra_quad.toml\"\n");
    let e = Scenario::load(&p).unwrap_err();
    assert!(e.to_string().contains(&bad.display().to_string()));
    assert_eq!(e.key(), Some("airframe.wingspan_m"), "{e}");
    let p = write(
        "inline-bad.toml",
        "[[fleet]]\n[fleet.inline]\nkind = \"submarine\"\n",
    );
    let e = Scenario::load(&p).unwrap_err();
    assert_eq!(e.key(), Some("fleet[0].inline.kind"), "{e}");
}

#[test]
fn a_toml_syntax_error_gives_the_line() {
    let p = write("syntax.toml", "[[fleet]]\nparams = \"quad\n");
    let e = Scenario::load(&p).unwrap_err();
    assert!(e.to_string().contains("line 2"), "{e}");
}

#[test]
fn fleet_arguments_are_checked() {
    let e = Scenario::from_fleet_args(&["quad".to_string()], Path::new(".")).unwrap_err();
    assert!(e.to_string().contains("PARAMS:COUNT"), "{e}");
    let e = Scenario::from_fleet_args(&["quad:x".to_string()], Path::new(".")).unwrap_err();
    assert!(e.to_string().contains("whole number"), "{e}");
    let s = Scenario::from_fleet_args(
        &["quad:2".to_string(), "hexa:1".to_string()],
        Path::new("."),
    )
    .unwrap();
    assert_eq!(s.vehicles.len(), 3);
}

#[test]
fn default_ports_equal_px4_for_the_first_ten() {
    let s = Scenario::from_fleet_args(&["quad:10".to_string()], Path::new(".")).unwrap();
    for (i, v) in s.vehicles.iter().enumerate() {
        let i = i as u16;
        assert_eq!(u16::from(v.sysid.get()), 1 + i);
        assert_eq!(v.gcs.local.port(), 18570 + i);
        assert_eq!(v.gcs.remote.port(), 14550);
        assert_eq!(v.api.local.port(), 14580 + i);
        assert_eq!(v.api.remote.port(), 14540 + i);
    }
}

fn assert_collision_free(s: &Scenario) {
    let mut used = std::collections::HashMap::new();
    let mut gcs = std::collections::HashSet::new();
    for v in &s.vehicles {
        gcs.insert(v.gcs.remote.port());
        for (what, p) in [
            ("gcs local", v.gcs.local.port()),
            ("api local", v.api.local.port()),
            ("api remote", v.api.remote.port()),
        ] {
            if let Some(prev) = used.insert(p, (v.sysid, v.network, what)) {
                panic!(
                    "port {p} used by {prev:?} and {:?}",
                    (v.sysid, v.network, what)
                );
            }
        }
    }
    for g in gcs {
        assert!(
            !used.contains_key(&g),
            "GCS port {g} is also {:?}",
            used[&g]
        );
    }
}

#[test]
fn eleven_and_a_thousand_vehicles_get_a_collision_free_plan() {
    let s = Scenario::from_fleet_args(&["quad:11".to_string()], Path::new(".")).unwrap();
    assert_collision_free(&s);
    assert_eq!(s.vehicles[9].api.remote.port(), 14549);
    assert_ne!(s.vehicles[10].api.remote.port(), 14550);
    let s = Scenario::from_fleet_args(&["quad:1000".to_string()], Path::new(".")).unwrap();
    assert_collision_free(&s);
    // System IDs stop at 254 per network; vehicle 254 opens network 1.
    assert_eq!(
        (s.vehicles[253].network, s.vehicles[253].sysid.get()),
        (0, 254)
    );
    assert_eq!(
        (s.vehicles[254].network, s.vehicles[254].sysid.get()),
        (1, 1)
    );
    assert_eq!(s.vehicles[999].network, 3);
    assert_eq!(s.vehicles[0].gcs.remote.port(), 14550);
    assert_eq!(s.vehicles[254].gcs.remote.port(), 14560);
}

#[test]
fn user_set_overlapping_ports_are_rejected() {
    let p = write(
        "overlap.toml",
        "[[fleet]]\nparams = \"quad\"\ncount = 20\n[link]\ngcs_local_port = 30000\napi_local_port = 30010\n",
    );
    let e = expect_err(&p, "link.api_local_port", "overlap");
    let msg = e.to_string();
    assert!(msg.contains("30010"), "{msg}");
    assert!(msg.contains("vehicle 10's GCS local port"), "{msg}");
    assert!(msg.contains("vehicle 0's API local port"), "{msg}");
}

// ---------------------------------------------------------------- hostile input
// Every numeric key has a range; files are regular and bounded; batches are
// capped. Each of these passed (or aborted on memory) before the bounds.

#[test]
fn regress_hostile_spacing_1e308_is_refused_naming_spawn_spacing_m() {
    let p = write(
        "hostile_spacing.toml",
        "[spawn]\nspacing_m = 1e308\n[[fleet]]\nparams = \"quad\"\ncount = 2\n",
    );
    expect_err(&p, "spawn.spacing_m", "expected a number in");
}

#[test]
fn regress_hostile_layout_past_the_world_bound_names_spawn_spacing_m() {
    // Each spacing is allowed, but 2000 vehicles 1 km apart in a line
    // reach 2000 km. (The default by-kind layout makes a 45 km square of
    // them, inside the world: the line is named.)
    let p = write(
        "hostile_layout.toml",
        "[spawn]\nlayout = \"line\"\nspacing_m = 1000\n[[fleet]]\nparams = \"quad\"\ncount = 2000\n",
    );
    expect_err(&p, "spawn.spacing_m", "outside the world");
}

#[test]
fn regress_hostile_fleet_count_is_capped() {
    let p = write(
        "hostile_count.toml",
        "[[fleet]]\nparams = \"quad\"\ncount = 1000000000\n",
    );
    expect_err(&p, "fleet[0].count", "at most 10000");
    let p = write(
        "hostile_count_sum.toml",
        "[[fleet]]\nparams = \"quad\"\ncount = 6000\n[[fleet]]\nparams = \"quad\"\ncount = 6000\n",
    );
    expect_err(&p, "fleet[1].count", "at most 10000");
    let args = vec!["quad:20000".to_string()];
    let e = Scenario::from_fleet_args(&args, Path::new(".")).expect_err("must fail");
    assert!(e.to_string().contains("--fleet"), "{e}");
    assert!(e.to_string().contains("at most 10000"), "{e}");
}

#[test]
fn regress_hostile_numbers_outside_their_ranges_are_named() {
    let fleet = "[[fleet]]\nparams = \"quad\"\n";
    let cases = [
        ("[sim]\nduration_s = 1e300\n", "sim.duration_s"),
        (
            "[sim]\ncollision_radius_m = 1e300\n",
            "sim.collision_radius_m",
        ),
        (
            "[sim]\nepoch_unix_s = 18446744073709551615\n",
            "sim.epoch_unix_s",
        ),
        (
            "[home]\nlat_deg = 214.0\nlon_deg = 0.0\nalt_msl_m = 0.0\n",
            "home.lat_deg",
        ),
        (
            "[home]\nlat_deg = 0.0\nlon_deg = 1e9\nalt_msl_m = 0.0\n",
            "home.lon_deg",
        ),
        ("[env]\ngust_tau_s = 1e300\n", "env.gust_tau_s"),
        (
            "[[script]]\nt_s = 1e300\naction = \"arm\"\n",
            "script[0].t_s",
        ),
        (
            "[[script]]\nt_s = 1\naction = \"goto\"\npos_ned_m = [1e39, 0, -5]\n",
            "script[0].pos_ned_m",
        ),
        (
            "[[script]]\nt_s = 1\naction = \"takeoff\"\nalt_m = 1e300\n",
            "script[0].alt_m",
        ),
    ];
    for (i, (text, key)) in cases.iter().enumerate() {
        let p = write(
            &format!("hostile_number_{i}.toml"),
            &format!("{text}{fleet}"),
        );
        let e = Scenario::load(&p).expect_err(key);
        assert_eq!(e.key(), Some(*key), "{e}");
    }
    let entry = [
        ("heading_deg = 1e300\n", "fleet[0].heading_deg"),
        (
            "datalink_loss_timeout_s = 1e300\n",
            "fleet[0].datalink_loss_timeout_s",
        ),
        (
            "positions_ned_m = [[1e300, 0.0]]\n",
            "fleet[0].positions_ned_m[0]",
        ),
    ];
    for (i, (text, key)) in entry.iter().enumerate() {
        let p = write(
            &format!("hostile_entry_{i}.toml"),
            &format!("[[fleet]]\nparams = \"quad\"\n{text}"),
        );
        let e = Scenario::load(&p).expect_err(key);
        assert_eq!(e.key(), Some(*key), "{e}");
    }
}

#[cfg(unix)]
#[test]
fn regress_hostile_mission_dev_zero_is_refused_naming_the_file() {
    let p = write(
        "hostile_dev_zero.toml",
        "[[fleet]]\nparams = \"quad\"\nmission = \"/dev/zero\"\n",
    );
    let e = expect_err(&p, "fleet[0].mission", "/dev/zero");
    assert!(e.to_string().contains("/dev/zero"), "{e}");
    // The same device under a mission file name: refused by the read, as
    // not a regular file.
    let link = p.with_file_name("zero.plan");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    let p = write(
        "hostile_dev_zero_plan.toml",
        "[[fleet]]\nparams = \"quad\"\nmission = \"zero.plan\"\n",
    );
    expect_err(&p, "fleet[0].mission", "not a regular file");
}

#[test]
fn regress_hostile_config_files_must_be_regular_and_bounded() {
    let dir = write("hostile_dir_marker", "").with_file_name("hostile_dir.toml");
    std::fs::create_dir_all(&dir).unwrap();
    let e = Scenario::load(&dir).expect_err("a folder");
    assert!(matches!(e, ConfigError::Read { .. }), "{e}");
    assert!(e.to_string().contains("not a regular file"), "{e}");
    let big = write("hostile_big.toml", "");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(mavswarm::config::MAX_FILE_BYTES + 1).unwrap();
    let e = Scenario::load(&big).expect_err("too large");
    assert!(e.to_string().contains("16 MiB"), "{e}");
    assert!(e.to_string().contains("hostile_big.toml"), "{e}");
}

#[test]
fn regress_hostile_batch_runs_and_sweeps_are_capped() {
    use mavswarm::sim::batch::Batch;
    let p = write(
        "hostile_batch.toml",
        "[sim]\nduration_s = 1\n[[fleet]]\nparams = \"quad\"\n",
    );
    let none: Vec<String> = Vec::new();
    let e = Batch::new(&p, &none, &none, 1_000_000_000_000, 0, None).expect_err("runs");
    assert!(e.to_string().contains("--runs"), "{e}");
    let sweep = vec!["env.gust_std_mps=0..1:1000000000000".to_string()];
    let e = Batch::new(&p, &none, &sweep, 1, 0, None).expect_err("sweep steps");
    assert!(e.to_string().contains("--sweep"), "{e}");
    let two = vec![
        "env.gust_std_mps=0..1:1000".to_string(),
        "sim.collision_radius_m=0..1:1000".to_string(),
    ];
    let e = Batch::new(&p, &none, &two, 1, 0, None).expect_err("product");
    assert!(e.to_string().contains("100000 runs"), "{e}");
    let e = Batch::new(&p, &none, &none, 1, 0, Some(1e300)).expect_err("duration");
    assert!(e.to_string().contains("--duration"), "{e}");
    assert!(Batch::new(&p, &none, &none, 2, 0, Some(1.0)).is_ok());
}

#[test]
fn sensor_keys_load_and_out_of_range_values_are_named() {
    let ok = write(
        "sensors-ok.toml",
        "[[fleet]]\nparams = \"quad\"\nrangefinder = \"both\"\nproximity_ring_sectors = 72\n\
         proximity_range_m = 40\nproximity_rate_hz = 10\nadsb_range_m = 500\n\n\
         [[fleet]]\nparams = \"quad\"\n",
    );
    let s = Scenario::load(&ok).expect("loads");
    let w = s.build_world();
    let c = w.agents[0].config().sensors;
    assert!(c.rangefinder_down && c.rangefinder_forward);
    assert_eq!(c.ring_sectors, 72);
    assert_eq!(c.max_range_m, 40.0);
    assert_eq!(c.rate_hz, 10.0);
    assert_eq!(c.adsb_range_m, Some(500.0));
    assert!(!w.agents[1].config().sensors.any(), "off by default");
    for (name, line, key, words) in [
        (
            "rf.toml",
            "rangefinder = \"up\"",
            "fleet[0].rangefinder",
            "expected \"none\"",
        ),
        (
            "ring.toml",
            "proximity_ring_sectors = 73",
            "fleet[0].proximity_ring_sectors",
            "expected 0",
        ),
        (
            "range.toml",
            "proximity_range_m = 0.5",
            "fleet[0].proximity_range_m",
            "expected a number in",
        ),
        (
            "rate.toml",
            "proximity_rate_hz = 100",
            "fleet[0].proximity_rate_hz",
            "expected a number in",
        ),
        (
            "adsb.toml",
            "adsb_range_m = 1e6",
            "fleet[0].adsb_range_m",
            "expected a number in",
        ),
    ] {
        let p = write(
            &format!("sensors-{name}"),
            &format!("[[fleet]]\nparams = \"quad\"\n{line}\n"),
        );
        expect_err(&p, key, words);
    }
}

// ---------------------------------------------------------------- port 0

#[test]
fn local_ports_0_are_picked_by_the_os_and_printed_as_bound() {
    let p = write(
        "ports_zero.toml",
        "[[fleet]]\nparams = \"quad\"\ncount = 3\n[[fleet]]\nparams = \"rover\"\n\
         [link]\ngcs_local_port = 0\napi_local_port = 0\n\
         gcs_remote = \"127.0.0.1:0\"\napi_remote_port = 0\n",
    );
    let s = Scenario::load(&p).unwrap();
    assert!(
        s.vehicles
            .iter()
            .all(|v| v.gcs.local.port() == 0 && v.api.local.port() == 0)
    );
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let _guard = rt.enter();
    let runner = mavswarm::sim::runner::Runner::bind(&s).expect("bind");
    let lines = runner.describe();
    assert_eq!(lines.len(), 4);
    let mut bound = std::collections::HashSet::new();
    for (i, line) in lines.iter().enumerate() {
        // `vehicle I sysid S ... gcs LOCAL -> REMOTE api LOCAL -> REMOTE`
        let words: Vec<&str> = line.split(' ').collect();
        assert_eq!(words[1], i.to_string(), "{line}");
        let port = |w: &str| w.rsplit(':').next().unwrap().parse::<u16>().unwrap();
        let gcs = words.iter().position(|w| *w == "gcs").unwrap();
        let api = words.iter().position(|w| *w == "api").unwrap();
        let (gl, gr) = (port(words[gcs + 1]), port(words[gcs + 3]));
        let (al, ar) = (port(words[api + 1]), port(words[api + 3]));
        assert!(gl != 0 && al != 0, "bound ports printed, not 0: {line}");
        assert_eq!((gr, ar), (0, 0), "no fixed remotes: {line}");
        // The ports printed are the ones bound: nobody else can bind them.
        for port in [gl, al] {
            assert!(bound.insert(port), "port {port} twice");
            assert!(
                std::net::UdpSocket::bind(("127.0.0.1", port)).is_err(),
                "{port} is bound by the fleet"
            );
        }
    }
}

#[test]
fn a_port_past_65535_is_refused_and_0_is_offered() {
    let p = write(
        "ports_big.toml",
        "[[fleet]]\nparams = \"quad\"\n[link]\napi_local_port = 70000\n",
    );
    expect_err(
        &p,
        "link.api_local_port",
        "outside 0..=65535 (0: the OS picks)",
    );
}
