//! A fuzz harness over the whole inbound path: bytes → frames → endpoint →
//! agent → world steps, for every vehicle kind under both flavors.
//!
//! Every case sends one datagram (random bytes, a random-valued frame of a
//! message of the dialect, or a structured parameter set, command or
//! setpoint with extreme values, possibly truncated or bit-flipped), lets
//! the world run a few steps, and asserts that nothing panicked, that every
//! vehicle's state is finite, and that no telemetry carries NaN.
//!
//! Every number of every outgoing message is checked finite (read from the
//! message's `Debug` form, so HIGHRES_IMU, BATTERY_STATUS and every other
//! message are covered without a list). Two more sources are fuzzed the
//! same way: params and scenario files with hostile numbers (`nan`, `inf`,
//! `1e400`, extremes; each refused naming the file, or loaded finite and
//! flown), and the HTTP bodies' requests (refused, or finite and in range).
//!
//! CI runs a bounded number of cases. The long run is
//! `MAVSWARM_FUZZ_CASES=10000000 cargo test --release --test protocol fuzz:: -- --nocapture`
//! (`MAVSWARM_FUZZ_SEED=N` picks another seed; a failure prints the seed and
//! case to replay). A vehicle that diverges (a tuning that flies it apart,
//! stopped as crashed) fails the run; `MAVSWARM_FUZZ_LENIENT=1` only counts
//! those. Each test prints its counts on standard error past the test
//! harness's capture, so CI logs show them.
//!
//! The fleet, the hostile values and the finite checks live here; the
//! tests are in `inbound` (datagrams), `files` (params and scenario
//! files) and `http` (the control endpoint's bodies).

// The deprecated frames, commands and SET_MODE are still sent by clients.
#![allow(deprecated)]

use mavlink::{MavHeader, Message};
use mavswarm::link::codec::{Frame, decode, encode_append};
use mavswarm::link::dialect::*;
use mavswarm::link::ids::{LinkIndex, SystemId};
use mavswarm::link::{Endpoint, Flavor, LinkSel};
use mavswarm::world::World;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common;
use common::world_of;

/// Cases run when `MAVSWARM_FUZZ_CASES` is not set.
const CI_CASES: u64 = 50_000;

/// Cases between two rebuilds of the fleet (so that vehicles that crashed
/// or flew off are replaced by fresh ones).
const REBUILD_EVERY: u64 = 1_500;

const FLEET: &[&str] = &["quad:1", "hexa:1", "plane:1", "rover:1", "boat:1"];

/// Floats that break arithmetic, as f32.
const NASTY: &[f32] = &[
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    1e30,
    -1e30,
    1e-30,
    -1e-30,
    3.4e38,
    -3.4e38,
    f32::MIN_POSITIVE,
    1e9,
    -1e9,
    21196.0,
    400.0,
    47.397_742,
    8.545_594,
    488.0,
    6.0,
    4.0,
    33.0,
    246.0,
];

const GCS: MavHeader = MavHeader {
    system_id: 255,
    component_id: 190,
    sequence: 0,
};

struct Fleet {
    world: World,
    eps: Vec<Endpoint>,
    /// Parameter names of each vehicle.
    names: Vec<Vec<String>>,
}

fn fleet() -> Fleet {
    let mut world = world_of(FLEET);
    let frame = *world.frame();
    // Both flavors: even vehicles PX4, odd ones ArduPilot.
    let mut eps: Vec<Endpoint> = world
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let flavor = if i % 2 == 0 {
                Flavor::Px4
            } else {
                Flavor::Ardupilot
            };
            Endpoint::new(
                a,
                SystemId::from_wide(i + 1).expect("a system ID"),
                flavor,
                frame,
            )
        })
        .collect();
    let mut names = Vec::new();
    for (i, ep) in eps.iter_mut().enumerate() {
        let agent = &mut world.agents[i];
        let mut list = Vec::new();
        for index in 0..2000i16 {
            let mut out = Vec::new();
            let read = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: index,
                target_system: (i + 1) as u8,
                target_component: 1,
                param_id: "".into(),
            });
            ep.handle(agent, &GCS, &read, LinkIndex::GCS, &mut out);
            match out.first() {
                Some((_, MavMessage::PARAM_VALUE(v))) => {
                    list.push(v.param_id.to_str().unwrap_or_default().to_string());
                }
                _ => break,
            }
        }
        assert!(!list.is_empty(), "vehicle {i} serves parameters");
        names.push(list);
    }
    Fleet { world, eps, names }
}

fn nasty(rng: &mut ChaCha8Rng) -> f32 {
    if rng.random_bool(0.7) {
        NASTY[rng.random_range(0..NASTY.len())]
    } else {
        rng.random_range(-1000.0..1000.0)
    }
}

fn finite_f32(xs: &[f32]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// True when `text` holds `NaN` or `inf` as a word: how `Debug` writes a
/// non-finite float (`-inf` included; `finite` or `INFO` are not matches).
fn has_non_finite_token(text: &str) -> bool {
    let b = text.as_bytes();
    let word = |c: Option<&u8>| c.is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_');
    ["NaN", "inf"].iter().any(|pat| {
        text.match_indices(pat).any(|(i, _)| {
            let before = i.checked_sub(1).and_then(|j| b.get(j));
            !word(before) && !word(b.get(i + pat.len()))
        })
    })
}

/// False when any number in `m`, of any message, is not finite.
fn all_finite(m: &MavMessage) -> bool {
    !has_non_finite_token(&format!("{m:?}"))
}

/// Writes a line to the real standard error, past the test harness's
/// capture (CI shows it without `--nocapture`).
fn report(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// False when a telemetry message carries a non-finite number.
fn telemetry_finite(m: &MavMessage) -> bool {
    if !all_finite(m) {
        return false;
    }
    match m {
        MavMessage::ATTITUDE(a) => finite_f32(&[
            a.roll,
            a.pitch,
            a.yaw,
            a.rollspeed,
            a.pitchspeed,
            a.yawspeed,
        ]),
        MavMessage::ATTITUDE_QUATERNION(a) => finite_f32(&[a.q1, a.q2, a.q3, a.q4]),
        MavMessage::LOCAL_POSITION_NED(p) => finite_f32(&[p.x, p.y, p.z, p.vx, p.vy, p.vz]),
        MavMessage::VFR_HUD(v) => finite_f32(&[v.airspeed, v.groundspeed, v.alt, v.climb]),
        MavMessage::HOME_POSITION(h) => finite_f32(&[h.x, h.y, h.z]),
        MavMessage::PARAM_VALUE(v) => {
            v.param_type != MavParamType::MAV_PARAM_TYPE_REAL32 || v.param_value.is_finite()
        }
        _ => true,
    }
}

mod files;
mod http;
mod inbound;
