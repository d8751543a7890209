//! The inbound path fuzzed datagram by datagram: random bytes, random
//! frames of every message of the dialect, structured parameter sets,
//! commands and setpoints with extreme values, truncated or bit-flipped;
//! and a check that the finite check reads every field.

use super::*;

/// Every message ID of the dialect.
fn message_ids() -> Vec<u32> {
    (0..20_000u32)
        .filter(|&id| MavMessage::default_message_from_id(id).is_some())
        .collect()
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
                    f.eps[v].handle(&mut f.world.agents[v], header, m, 0, &mut out);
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
