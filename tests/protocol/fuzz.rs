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

/// Every message ID of the dialect.
fn message_ids() -> Vec<u32> {
    (0..20_000u32)
        .filter(|&id| MavMessage::default_message_from_id(id).is_some())
        .collect()
}

fn nasty(rng: &mut ChaCha8Rng) -> f32 {
    if rng.random_bool(0.7) {
        NASTY[rng.random_range(0..NASTY.len())]
    } else {
        rng.random_range(-1000.0..1000.0)
    }
}

/// A message of id `id` with random field values: random payload bytes
/// with extreme floats at aligned offsets, parsed as that message.
fn random_message(rng: &mut ChaCha8Rng, id: u32) -> Option<MavMessage> {
    let mut payload = [0u8; 255];
    rng.fill_bytes(&mut payload);
    for _ in 0..rng.random_range(0..8) {
        let at = rng.random_range(0..63) * 4;
        payload[at..at + 4].copy_from_slice(&nasty(rng).to_le_bytes());
    }
    let len = rng.random_range(0..=255);
    MavMessage::parse(mavlink::MavlinkVersion::V2, id, &payload[..len]).ok()
}

fn commands() -> Vec<MavCmd> {
    use MavCmd::*;
    vec![
        MAV_CMD_COMPONENT_ARM_DISARM,
        MAV_CMD_NAV_TAKEOFF,
        MAV_CMD_NAV_LAND,
        MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MAV_CMD_DO_REPOSITION,
        MAV_CMD_DO_CHANGE_SPEED,
        MAV_CMD_DO_SET_MODE,
        MAV_CMD_SET_MESSAGE_INTERVAL,
        MAV_CMD_REQUEST_MESSAGE,
        MAV_CMD_DO_SET_HOME,
        MAV_CMD_DO_FOLLOW,
        MAV_CMD_MISSION_START,
        MAV_CMD_DO_SET_MISSION_CURRENT,
        MAV_CMD_GET_HOME_POSITION,
        MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
        MAV_CMD_INJECT_FAILURE,
    ]
}

/// A structured message aimed at vehicle `target` (1-based sysid).
fn structured(rng: &mut ChaCha8Rng, f: &Fleet, target: u8, cmds: &[MavCmd]) -> MavMessage {
    let v = usize::from(target - 1);
    let p = |rng: &mut ChaCha8Rng| nasty(rng);
    match rng.random_range(0..10) {
        0 | 1 => {
            let names = &f.names[v];
            let name = &names[rng.random_range(0..names.len())];
            let kind = if rng.random_bool(0.8) {
                MavParamType::MAV_PARAM_TYPE_REAL32
            } else {
                MavParamType::MAV_PARAM_TYPE_INT32
            };
            let value = if kind == MavParamType::MAV_PARAM_TYPE_INT32 && rng.random_bool(0.5) {
                f32::from_bits(rng.random::<u32>())
            } else {
                p(rng)
            };
            MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: value,
                target_system: target,
                target_component: 1,
                param_id: name.as_str().into(),
                param_type: kind,
            })
        }
        2 | 3 => {
            // Arming, taking off and switching modes often, so that the
            // vehicles fly while the rest arrives.
            let command = match rng.random_range(0..4) {
                0 => MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                1 => MavCmd::MAV_CMD_NAV_TAKEOFF,
                _ => cmds[rng.random_range(0..cmds.len())],
            };
            let mut params = [0.0f32; 7].map(|_| p(rng));
            if command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM && rng.random_bool(0.7) {
                params[0] = 1.0;
            }
            if command == MavCmd::MAV_CMD_NAV_TAKEOFF && rng.random_bool(0.5) {
                params[6] = rng.random_range(1.0..30.0);
            }
            if rng.random_bool(0.5) {
                MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                    param1: params[0],
                    param2: params[1],
                    param3: params[2],
                    param4: params[3],
                    param5: params[4],
                    param6: params[5],
                    param7: params[6],
                    command,
                    target_system: target,
                    target_component: 1,
                    confirmation: 0,
                })
            } else {
                MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                    param1: params[0],
                    param2: params[1],
                    param3: params[2],
                    param4: params[3],
                    x: rng.random(),
                    y: rng.random(),
                    z: params[6],
                    command,
                    target_system: target,
                    target_component: 1,
                    frame: [
                        MavFrame::MAV_FRAME_GLOBAL_INT,
                        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                        MavFrame::MAV_FRAME_LOCAL_NED,
                    ][rng.random_range(0..3)],
                    current: 0,
                    autocontinue: 0,
                })
            }
        }
        4 | 5 => MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms: 0,
            x: p(rng),
            y: p(rng),
            z: p(rng),
            vx: p(rng),
            vy: p(rng),
            vz: p(rng),
            afx: p(rng),
            afy: p(rng),
            afz: p(rng),
            yaw: p(rng),
            yaw_rate: p(rng),
            type_mask: PositionTargetTypemask::from_bits_truncate(rng.random()),
            target_system: target,
            target_component: 1,
            coordinate_frame: [
                MavFrame::MAV_FRAME_LOCAL_NED,
                MavFrame::MAV_FRAME_LOCAL_OFFSET_NED,
                MavFrame::MAV_FRAME_BODY_NED,
                MavFrame::MAV_FRAME_BODY_OFFSET_NED,
            ][rng.random_range(0..4)],
        }),
        6 => MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
            time_boot_ms: 0,
            lat_int: if rng.random_bool(0.5) {
                rng.random()
            } else {
                473_977_420 + rng.random_range(-10_000..10_000)
            },
            lon_int: if rng.random_bool(0.5) {
                rng.random()
            } else {
                85_455_940 + rng.random_range(-10_000..10_000)
            },
            alt: p(rng),
            vx: p(rng),
            vy: p(rng),
            vz: p(rng),
            afx: p(rng),
            afy: p(rng),
            afz: p(rng),
            yaw: p(rng),
            yaw_rate: p(rng),
            type_mask: PositionTargetTypemask::from_bits_truncate(rng.random()),
            target_system: target,
            target_component: 1,
            coordinate_frame: [
                MavFrame::MAV_FRAME_GLOBAL_INT,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
            ][rng.random_range(0..3)],
        }),
        7 => MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
            time_boot_ms: 0,
            q: [p(rng), p(rng), p(rng), p(rng)],
            body_roll_rate: p(rng),
            body_pitch_rate: p(rng),
            body_yaw_rate: p(rng),
            thrust: p(rng),
            target_system: target,
            target_component: 1,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(rng.random()),
            thrust_body: [0.0; 3],
        }),
        8 => MavMessage::SET_MODE(SET_MODE_DATA {
            custom_mode: if rng.random_bool(0.5) {
                rng.random()
            } else {
                // PX4 main modes 1..=8 with sub modes, ArduPilot modes 0..=30.
                [
                    0x0006_0000,
                    0x0004_0000 | 0x0400_0000,
                    0x0004_0000 | 0x0200_0000,
                    0x0004_0000 | 0x0500_0000,
                    0x0003_0000,
                    4,
                    6,
                    9,
                    15,
                ][rng.random_range(0..9)]
            },
            target_system: target,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        }),
        _ => MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            param1: p(rng),
            param2: p(rng),
            param3: p(rng),
            param4: p(rng),
            x: rng.random(),
            y: rng.random(),
            z: p(rng),
            seq: rng.random_range(0..4),
            command: [
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                MavCmd::MAV_CMD_DO_JUMP,
                MavCmd::MAV_CMD_NAV_LOITER_TURNS,
            ][rng.random_range(0..4)],
            target_system: target,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            current: rng.random_range(0..3),
            autocontinue: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }),
    }
}

/// Mutates an encoded datagram as a bad radio would.
fn mangle(rng: &mut ChaCha8Rng, bytes: &mut Vec<u8>) {
    match rng.random_range(0..6) {
        0 if !bytes.is_empty() => {
            let n = rng.random_range(0..bytes.len());
            bytes.truncate(n);
        }
        1 if !bytes.is_empty() => {
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(0..bytes.len());
                bytes[i] ^= 1 << rng.random_range(0..8);
            }
        }
        2 => {
            let copy = bytes.clone();
            bytes.extend_from_slice(&copy);
        }
        _ => {}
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

#[test]
fn the_inbound_path_survives_hostile_input() {
    let cases: u64 = std::env::var("MAVSWARM_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(CI_CASES);
    let seed: u64 = std::env::var("MAVSWARM_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x6d61_7673);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ids = message_ids();
    assert!(
        ids.len() > 150,
        "the common dialect has {} messages",
        ids.len()
    );
    let cmds = commands();
    let mut f = fleet();
    let n = f.world.agents.len();
    let mut out: Vec<(LinkSel, MavMessage)> = Vec::new();
    let mut frames_in = 0u64;
    let mut sent = 0u64;
    let mut seq = 0u8;
    // Vehicles whose arithmetic broke (NaN or infinity from a finite
    // state): the ranges should have refused what brought them there.
    let mut broken: Vec<String> = Vec::new();
    // Vehicles that diverged (a tuning that flies them apart, as a badly
    // tuned real one does) and were stopped as crashed: counted.
    let mut diverged = 0usize;
    // Any vehicle stopped as crashed fails the run, unless
    // MAVSWARM_FUZZ_LENIENT=1 (then they are only counted).
    let strict = std::env::var_os("MAVSWARM_FUZZ_LENIENT").is_none();
    // Outgoing messages seen, by type, for the report.
    let mut seen: std::collections::BTreeMap<&'static str, u64> = Default::default();
    // What each vehicle accepted since the fleet was built, for the report.
    let mut history: Vec<Vec<String>> = vec![Vec::new(); FLEET.len()];
    for case in 0..cases {
        if case > 0 && case % REBUILD_EVERY == 0 {
            f = fleet();
            history.iter_mut().for_each(Vec::clear);
        }
        let target = rng.random_range(1..=n as u8);
        // The datagram.
        let mut bytes = Vec::new();
        match rng.random_range(0..10) {
            0 => {
                bytes.resize(rng.random_range(0..600), 0);
                rng.fill_bytes(&mut bytes);
            }
            1..=3 => {
                let id = ids[rng.random_range(0..ids.len())];
                if let Some(mut m) = random_message(&mut rng, id) {
                    if let Some(t) = m.target_system_id_mut()
                        && rng.random_bool(0.9)
                    {
                        *t = target;
                    }
                    encode_append(&mut bytes, 255, 190, seq, &m);
                }
            }
            _ => {
                for _ in 0..rng.random_range(1..4) {
                    let m = structured(&mut rng, &f, target, &cmds);
                    encode_append(&mut bytes, 255, 190, seq, &m);
                    seq = seq.wrapping_add(1);
                }
            }
        }
        if rng.random_bool(0.2) {
            mangle(&mut rng, &mut bytes);
        }
        // Bytes → frames → endpoint → agent.
        let decoded = decode(&bytes);
        let v = usize::from(target - 1);
        let v_idx = v;
        for (header, frame) in &decoded.frames {
            frames_in += 1;
            out.clear();
            match frame {
                Frame::Message(m) => {
                    f.eps[v].handle(&mut f.world.agents[v], header, m, LinkIndex::GCS, &mut out);
                }
                Frame::UnknownCommand(u) => {
                    f.eps[v].unknown_command(u);
                }
            }
            for (_, m) in &out {
                assert!(
                    telemetry_finite(m),
                    "seed {seed} case {case}: a reply carries NaN: {m:?}"
                );
                match (frame, m) {
                    (Frame::Message(MavMessage::PARAM_SET(set)), MavMessage::PARAM_VALUE(v))
                        if v.param_value.to_bits() == set.param_value.to_bits() =>
                    {
                        history[v_idx].push(format!(
                            "{} = {}",
                            v.param_id.to_str().unwrap_or_default(),
                            set.param_value
                        ));
                    }
                    _ => {}
                }
            }
        }
        // A few steps of the world with telemetry.
        for _ in 0..rng.random_range(1..6) {
            f.world.step();
            for (i, (a, ep)) in f.world.agents.iter_mut().zip(f.eps.iter_mut()).enumerate() {
                out.clear();
                ep.tick(a, &mut out);
                sent += out.len() as u64;
                for (_, m) in &out {
                    *seen.entry(m.message_name()).or_default() += 1;
                    if let MavMessage::STATUSTEXT(t) = m
                        && let Ok(text) = t.text.to_str()
                        && text.starts_with("Crashed: the state")
                    {
                        diverged += 1;
                        if strict || text.ends_with("is not finite") {
                            broken.push(format!(
                                "case {case}: {} {text} after setting {:?}",
                                a.name(),
                                history.get(i)
                            ));
                        }
                    }
                    assert!(
                        telemetry_finite(m),
                        "seed {seed} case {case}: telemetry of {} carries NaN: {m:?} (crashed {}, rates {:?}, pos {:?})",
                        a.name(),
                        a.crashed(),
                        a.rates_frd_radps(),
                        a.pos_ned_m()
                    );
                }
            }
        }
        for a in &f.world.agents {
            let (p, v, q, w) = (
                a.pos_ned_m(),
                a.vel_ned_mps(),
                a.attitude(),
                a.rates_frd_radps(),
            );
            assert!(
                p.iter()
                    .chain(v.iter())
                    .chain(q.coords.iter())
                    .chain(w.iter())
                    .all(|x| x.is_finite()),
                "seed {seed} case {case}: {} has a non-finite state: pos {p:?} vel {v:?}",
                a.name()
            );
        }
    }
    report(&format!(
        "fuzz (MAVLink): {cases} cases, {frames_in} frames handled, {sent} messages sent \
         ({} HIGHRES_IMU, {} BATTERY_STATUS, {} types), every number finite; \
         {diverged} vehicles diverged, {} of them not finite",
        seen.get("HIGHRES_IMU").copied().unwrap_or(0),
        seen.get("BATTERY_STATUS").copied().unwrap_or(0),
        seen.len(),
        broken.len()
    ));
    assert!(
        seen.get("BATTERY_STATUS").is_some_and(|n| *n > 0),
        "BATTERY_STATUS was checked: {seen:?}"
    );
    assert!(
        broken.is_empty(),
        "seed {seed}: the parameter and command ranges let NaN into a state: {:?}",
        &broken[..broken.len().min(3)]
    );
    assert!(frames_in > cases / 2, "most cases reach the endpoint");
    if strict {
        assert_eq!(diverged, 0, "seed {seed}: vehicles diverged: {broken:?}");
    }
}

/// The debug-form check finds every non-finite float and nothing else.
#[test]
fn the_finite_check_reads_every_field() {
    let mut imu = HIGHRES_IMU_DATA::default();
    assert!(all_finite(&MavMessage::HIGHRES_IMU(imu.clone())));
    imu.abs_pressure = f32::INFINITY;
    assert!(!all_finite(&MavMessage::HIGHRES_IMU(imu.clone())));
    imu.abs_pressure = f32::NEG_INFINITY;
    assert!(!all_finite(&MavMessage::HIGHRES_IMU(imu.clone())));
    imu.abs_pressure = 0.0;
    imu.zmag = f32::NAN;
    assert!(!all_finite(&MavMessage::HIGHRES_IMU(imu)));
    let b = BATTERY_STATUS_DATA {
        energy_consumed: -1,
        ..BATTERY_STATUS_DATA::default()
    };
    assert!(all_finite(&MavMessage::BATTERY_STATUS(b)));
    let t = STATUSTEXT_DATA {
        text: "Crashed: the state is not finite, INFO".into(),
        ..STATUSTEXT_DATA::default()
    };
    assert!(all_finite(&MavMessage::STATUSTEXT(t)));
}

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

/// The HTTP bodies' requests with hostile numbers: refused, or every number
/// finite and in its documented range.
#[test]
fn http_bodies_with_hostile_numbers_are_refused_or_finite() {
    use mavswarm::sim::control::{BatteryRequest, FaultRequest, SpawnRequest, TeleportRequest};
    let mut rng = ChaCha8Rng::seed_from_u64(0x4854);
    let nasty = [
        "1e400",
        "-1e400",
        "1e308",
        "-1e308",
        "0",
        "-0.0",
        "1e-320",
        "NaN",
        "Infinity",
        "-1",
        "4294967296",
        "1e30",
        "0.5",
        "360.0",
        "361",
        "\"1\"",
        "null",
        "[]",
        "{}",
    ];
    let pick = |rng: &mut ChaCha8Rng| nasty[rng.random_range(0..nasty.len())];
    let (mut refused, mut accepted) = (0u64, 0u64);
    for _ in 0..20_000 {
        let (a, b, c, y) = (
            pick(&mut rng),
            pick(&mut rng),
            pick(&mut rng),
            pick(&mut rng),
        );
        let body = match rng.random_range(0..4) {
            0 => format!("{{\"position_ned_m\": [{a}, {b}, {c}], \"yaw_deg\": {y}}}"),
            1 => format!(
                "{{\"params\": \"quad\", \"position_ned_m\": [{a}, {b}, {c}], \"yaw_deg\": {y}}}"
            ),
            2 => format!("{{\"soc\": {a}}}"),
            _ => format!(
                "{{\"unit\": \"gps\", \"type\": \"wrong\", \"instance\": 0, \"value\": {a}}}"
            ),
        };
        let ok = match body.as_bytes()[2] {
            b'p' if body.starts_with("{\"position") => {
                serde_json::from_str::<TeleportRequest>(&body)
                    .ok()
                    .and_then(|t| {
                        t.validate().ok().map(|()| {
                            assert!(t.position_ned_m.iter().all(|x| x.is_finite()), "{body}");
                            assert!(
                                t.yaw_deg.is_none_or(|y| y.is_finite() && y.abs() <= 360.0),
                                "{body}"
                            );
                        })
                    })
            }
            b'p' => serde_json::from_str::<SpawnRequest>(&body)
                .ok()
                .and_then(|t| {
                    t.validate().ok().map(|()| {
                        let p = t.position_ned_m.unwrap_or_default();
                        assert!(p.iter().all(|x| x.is_finite()), "{body}");
                    })
                }),
            b's' => serde_json::from_str::<BatteryRequest>(&body)
                .ok()
                .and_then(|t| {
                    t.validate()
                        .ok()
                        .map(|()| assert!((0.0..=1.0).contains(&t.soc), "{body}"))
                }),
            _ => serde_json::from_str::<FaultRequest>(&body)
                .ok()
                .and_then(|f| {
                    f.entry()
                        .ok()
                        .map(|_| assert!(f.value.is_finite(), "{body}"))
                }),
        };
        if ok.is_some() {
            accepted += 1;
        } else {
            refused += 1;
        }
    }
    report(&format!(
        "fuzz (HTTP bodies): {} bodies: {refused} refused, {accepted} accepted with every number finite and in range",
        refused + accepted
    ));
    assert!(refused > 0 && accepted > 0);
}
