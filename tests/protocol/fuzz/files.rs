//! Params and scenario files with hostile numbers (`nan`, `inf`, `1e400`,
//! extremes): each refused naming the file, or loaded finite and flown.

use super::*;
use mavswarm::link::ids::SystemId;

/// Hostile numbers for a file, as TOML writes them.
const NASTY_TOML: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "1e400",
    "-1e400",
    "1e308",
    "-1e308",
    "0",
    "-0.0",
    "1e-320",
    "-1",
    "4294967296",
    "9007199254740993",
    "1e30",
    "-1e30",
];

/// `text` with its `k`-th number (a value after `= `) replaced by `with`.
fn replace_number(text: &str, k: usize, with: &str) -> Option<String> {
    let mut seen = 0;
    let mut out = String::with_capacity(text.len() + 16);
    let mut done = false;
    for line in text.split_inclusive('\n') {
        if !done
            && let Some((key, rest)) = line.split_once('=')
            && !key.trim_start().starts_with('#')
        {
            let v = rest.trim_start();
            let end = v
                .find(|c: char| !(c.is_ascii_digit() || "+-.eE_".contains(c)))
                .unwrap_or(v.len());
            let (num, tail) = v.split_at(end);
            if !num.is_empty() && num.chars().any(|c| c.is_ascii_digit()) {
                if seen == k {
                    out.push_str(key);
                    out.push_str("= ");
                    out.push_str(with);
                    out.push_str(tail);
                    done = true;
                    continue;
                }
                seen += 1;
            }
        }
        out.push_str(line);
    }
    done.then_some(out)
}

/// Numbers (after `= `) in `text`.
fn numbers_in(text: &str) -> usize {
    (0..)
        .take_while(|&k| replace_number(text, k, "0").is_some())
        .count()
}

/// Steps `world` with an endpoint per vehicle, asserting every state and
/// every outgoing message finite; returns the messages sent.
fn fly_and_check(world: &mut World, ticks: usize, what: &str) -> u64 {
    let frame = *world.frame();
    let mut eps: Vec<Endpoint> = world
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| {
            Endpoint::new(
                a,
                SystemId::from_wide(i + 1).expect("a system ID"),
                Flavor::Px4,
                frame,
            )
        })
        .collect();
    let mut out = Vec::new();
    let mut sent = 0;
    for _ in 0..ticks {
        world.step();
        for (a, ep) in world.agents.iter_mut().zip(eps.iter_mut()) {
            out.clear();
            ep.tick(a, &mut out);
            sent += out.len() as u64;
            for (_, m) in &out {
                assert!(
                    all_finite(m),
                    "{what}: a message carries a non-finite number: {m:?}"
                );
            }
            let p = a.pos_ned_m();
            assert!(p.iter().all(|x| x.is_finite()), "{what}: state not finite");
        }
    }
    sent
}

/// Params and scenario files with one number made hostile: each is refused
/// with an error naming the file (and, for a non-finite number, saying
/// so), or loads with every number finite and flies with finite telemetry.
#[test]
fn files_with_hostile_numbers_are_refused_or_fly_finite() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("mavswarm-fuzz-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0x28);
    let (mut refused, mut loaded, mut sent) = (0u64, 0u64, 0u64);
    let scenario = "[sim]\nduration_s = 10\nseed = 3\n\n[home]\nlat_deg = 47.3\nlon_deg = 8.5\nalt_msl_m = 400\n\n\
        [env]\nwind_ned_mps = [2.0, 1.0, 0.0]\ngust_std_mps = 0.5\n\n[battery]\nsoc = 0.8\n\n\
        [[fleet]]\nparams = \"quad\"\ncount = 2\nstart_alt_m = 0\nproximity_ring_sectors = 8\n\
        proximity_range_m = 40\nproximity_rate_hz = 10\n\n[[obstacle]]\ntype = \"box\"\n\
        center_ned_m = [20.0, 0.0, -5.0]\nsize_m = [4.0, 4.0, 10.0]\n";
    let mut sources: Vec<(String, String)> = ["quad", "hexa", "plane", "rover", "boat"]
        .iter()
        .map(|n| {
            let text =
                std::fs::read_to_string(root.join("params").join(format!("{n}.toml"))).unwrap();
            (format!("{n}.toml"), text)
        })
        .collect();
    sources.push(("scenario.toml".into(), scenario.into()));
    for (name, text) in &sources {
        let n = numbers_in(text);
        assert!(n > 3, "{name}: {n} numbers");
        for case in 0..60 {
            let k = rng.random_range(0..n);
            let with = NASTY_TOML[rng.random_range(0..NASTY_TOML.len())];
            let mutated = replace_number(text, k, with).unwrap();
            let file = dir.join(format!("fuzz-{case}-{name}"));
            std::fs::write(&file, &mutated).unwrap();
            let what = format!("{name} number {k} = {with}");
            let non_finite = with.contains("nan") || with.contains("inf") || with.contains("e400");
            let world = if name == "scenario.toml" {
                mavswarm::scenario::Scenario::parse(&file, &mutated, &[]).map(|s| s.build_world())
            } else {
                mavswarm::airframe::load(file.to_str().unwrap(), &dir).map(|p| {
                    use mavswarm::params::VehicleParams as V;
                    let finite = match &p {
                        V::Multirotor(x) => mavswarm::params::check::finite(&**x, ""),
                        V::Rover(x) => mavswarm::params::check::finite(&**x, ""),
                        V::Boat(x) => mavswarm::params::check::finite(&**x, ""),
                        V::FixedWing(x) => mavswarm::params::check::finite(&**x, ""),
                    };
                    finite.unwrap_or_else(|e| panic!("{what}: loaded with {e}"));
                    let arg = format!("{}:1", file.display());
                    mavswarm::scenario::Scenario::from_fleet_args(&[arg], &dir)
                        .expect("loads as a fleet too")
                        .build_world()
                })
            };
            match world {
                Err(e) => {
                    let e = e.to_string();
                    assert!(e.contains(&format!("fuzz-{case}-{name}")), "{what}: {e}");
                    if non_finite {
                        assert!(
                            e.contains("finite") || e.contains("overflow"),
                            "{what}: {e}"
                        );
                    }
                    refused += 1;
                }
                Ok(mut w) => {
                    assert!(!non_finite, "{what}: a non-finite number was accepted");
                    sent += fly_and_check(&mut w, 250, &what);
                    loaded += 1;
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    report(&format!(
        "fuzz (files): {} files with a hostile number: {refused} refused naming the file, \
         {loaded} loaded and flown ({sent} messages, every number finite)",
        refused + loaded
    ));
    assert!(refused > 0 && loaded > 0);
}
