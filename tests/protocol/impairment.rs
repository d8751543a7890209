//! Link impairment in the scenario: `[link_impairment]`, its outages and
//! the `[[fleet]]` override load and resolve; values out of range are
//! refused naming the file and the key; and `batch` (no MAVLink traffic)
//! accepts an impaired scenario with byte-identical output.

use mavswarm::link::ids::LinkIndex;
use std::path::{Path, PathBuf};
use std::process::Command;

use mavswarm::link::impair::{LinkChoice, Preset};
use mavswarm::scenario::Scenario;

fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mavswarm-impair-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const IMPAIRED: &str = r#"
[link_impairment]
preset = "sik"
loss = 0.05
down = { latency_ms = 120, jitter_ms = 30 }

[[link_impairment.outage]]
at_s = 10.0
duration_s = 5.0
vehicles = [1]
links = "gcs"

[[link_impairment.outage]]
at_s = 40.0
duration_s = 2.0

[[fleet]]
params = "quad"
count = 2

[[fleet]]
params = "rover"
link_impairment = { preset = "lte", links = "api", up = { loss = 0.2 } }
"#;

#[test]
fn the_scenario_table_outages_and_fleet_override_resolve() {
    let s = Scenario::from_text(Path::new("impaired.toml"), IMPAIRED).unwrap();
    let p = &s.link_impairment;
    assert_eq!(p.vehicles.len(), 3);
    // The quads: SiK with loss 5 %, the downlink slower.
    for v in &p.vehicles[..2] {
        for link in v {
            assert_eq!(link[0].loss, 0.05);
            assert_eq!(link[0].latency_ms, Preset::Sik.channel().latency_ms);
            assert_eq!(link[1].latency_ms, 120.0);
            assert_eq!(link[1].jitter_ms, 30.0);
            assert_eq!(link[1].bandwidth_bytes_per_s, 5760.0);
        }
    }
    // The rover: LTE on the API link only, its uplink lossy, no burst.
    let r = &p.vehicles[2];
    assert!(r[0][0].is_perfect() && r[0][1].is_perfect());
    assert_eq!(r[1][0].loss, 0.2);
    assert!(r[1][0].burst.is_none());
    assert!(r[1][1].burst.is_some());
    assert_eq!(p.default, p.vehicles[0]);
    // Outages: vehicle 1's GCS link at 10 s; everybody at 40 s.
    assert_eq!(p.outages_of(Some(1), LinkIndex::GCS).len(), 2);
    assert_eq!(p.outages_of(Some(1), LinkIndex::API).len(), 1);
    assert_eq!(p.outages_of(Some(0), LinkIndex::GCS).len(), 1);
    assert_eq!(p.outages_of(None, LinkIndex::API).len(), 1);
    assert_eq!(p.outages[0].links, LinkChoice::Gcs);
    // Without the table: perfect links.
    let plain =
        Scenario::from_text(Path::new("plain.toml"), "[[fleet]]\nparams = \"quad\"\n").unwrap();
    assert!(
        plain.link_impairment.vehicles[0]
            .iter()
            .flatten()
            .all(|c| c.is_perfect())
    );
}

#[test]
fn out_of_range_impairment_keys_are_refused_naming_file_and_key() {
    let fleet = "[[fleet]]\nparams = \"quad\"\n";
    for (table, key, words) in [
        (
            "[link_impairment]\nloss = 1.5\n",
            "link_impairment.loss",
            "0 … 1",
        ),
        (
            "[link_impairment]\nlatency_ms = -5\n",
            "link_impairment.latency_ms",
            "60000",
        ),
        (
            "[link_impairment]\nup = { jitter_ms = 1e6 }\n",
            "link_impairment.up.jitter_ms",
            "10000",
        ),
        (
            "[link_impairment]\nbandwidth_bytes_per_s = 1\n",
            "link_impairment.bandwidth_bytes_per_s",
            "unlimited",
        ),
        (
            "[link_impairment]\nburst = { p_good_bad = 2.0, p_bad_good = 0.5 }\n",
            "link_impairment.burst.p_good_bad",
            "0 … 1",
        ),
        (
            "[link_impairment]\npreset = \"carrier_pigeon\"\n",
            "link_impairment.preset",
            "unknown variant",
        ),
        (
            "[link_impairment]\nlos = 0.1\n",
            "link_impairment",
            "unknown field",
        ),
        (
            "[[link_impairment.outage]]\nat_s = 1.0\nduration_s = 0.0\n",
            "link_impairment.outage[0].duration_s",
            "",
        ),
        (
            "[[link_impairment.outage]]\nat_s = 1.0\nduration_s = 2.0\nvehicles = [4]\n",
            "link_impairment.outage[0].vehicles",
            "below 1",
        ),
    ] {
        let text = format!("{table}\n{fleet}");
        let path = write("bad.toml", &text);
        let e = Scenario::load(&path).expect_err(table);
        let msg = e.to_string();
        assert!(msg.contains("bad.toml"), "names the file: {msg}");
        assert!(
            e.key().is_some_and(|k| k.starts_with(key)),
            "{table}: key {:?} in {msg}",
            e.key()
        );
        assert!(msg.contains(words), "{table}: {msg}");
    }
    let text = "[[fleet]]\nparams = \"quad\"\nlink_impairment = { loss = -0.1 }\n";
    let e = Scenario::load(&write("bad_fleet.toml", text)).expect_err("fleet");
    assert_eq!(e.key(), Some("fleet[0].link_impairment.loss"), "{e}");
}

fn batch(file: &Path) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args(["batch"])
        .arg(file)
        .args(["--runs", "2", "--seed", "7", "--jobs", "2"])
        .output()
        .expect("run mavswarm batch");
    assert!(
        out.status.success(),
        "batch failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

#[test]
fn batch_accepts_impairment_and_stays_byte_identical() {
    let base = "[sim]\nduration_s = 15.0\n\n[env]\ngust_std_mps = 1.0\n\n\
        [[fleet]]\nparams = \"quad\"\ncount = 2\n\n\
        [[script]]\nt_s = 0.0\naction = \"arm\"\n\n\
        [[script]]\nt_s = 0.5\naction = \"takeoff\"\nalt_m = 5.0\n";
    let impaired = format!(
        "{base}\n[link_impairment]\npreset = \"lte\"\nloss = 0.2\nlatency_ms = 200\n\n\
         [[link_impairment.outage]]\nat_s = 2.0\nduration_s = 3.0\n"
    );
    let a = batch(&write("batch_impaired.toml", &impaired));
    let b = batch(&write("batch_impaired.toml", &impaired));
    let plain = batch(&write("batch_plain.toml", base));
    assert!(!a.is_empty());
    assert_eq!(a, b, "same seed, same bytes");
    assert_eq!(
        a, plain,
        "no MAVLink in batch: the impairment changes nothing"
    );
}
