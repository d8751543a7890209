//! The inbound path fuzzed datagram by datagram: random bytes, random
//! frames of every message of the dialect, structured parameter sets,
//! commands and setpoints with extreme values, truncated or bit-flipped;
//! and a check that the finite check reads every field.

use super::*;
use mavswarm::link::ids::LinkIndex;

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
    match rng.random_range(0..10) {
        0 | 1 => structured_param_set(rng, f, v, target),
        2 | 3 => structured_command(rng, target, cmds),
        4 | 5 => structured_local_setpoint(rng, target),
        6 => structured_global_setpoint(rng, target),
        7 => structured_attitude_target(rng, target),
        8 => structured_set_mode(rng, target),
        _ => structured_mission_item(rng, target),
    }
}

/// A PARAM_SET of one of vehicle `v`'s parameters, REAL32 or INT32, with a hostile value.
fn structured_param_set(rng: &mut ChaCha8Rng, f: &Fleet, v: usize, target: u8) -> MavMessage {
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
        nasty(rng)
    };
    MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: target,
        target_component: 1,
        param_id: name.as_str().into(),
        param_type: kind,
    })
}

/// A COMMAND_LONG or COMMAND_INT: arming, takeoff or one of `cmds`, with hostile parameters.
fn structured_command(rng: &mut ChaCha8Rng, target: u8, cmds: &[MavCmd]) -> MavMessage {
    // Arming, taking off and switching modes often, so that the
    // vehicles fly while the rest arrives.
    let command = match rng.random_range(0..4) {
        0 => MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        1 => MavCmd::MAV_CMD_NAV_TAKEOFF,
        _ => cmds[rng.random_range(0..cmds.len())],
    };
    let mut params = [0.0f32; 7].map(|_| nasty(rng));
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

/// A SET_POSITION_TARGET_LOCAL_NED with hostile fields, in a local or body frame.
fn structured_local_setpoint(rng: &mut ChaCha8Rng, target: u8) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: 0,
        x: nasty(rng),
        y: nasty(rng),
        z: nasty(rng),
        vx: nasty(rng),
        vy: nasty(rng),
        vz: nasty(rng),
        afx: nasty(rng),
        afy: nasty(rng),
        afz: nasty(rng),
        yaw: nasty(rng),
        yaw_rate: nasty(rng),
        type_mask: PositionTargetTypemask::from_bits_truncate(rng.random()),
        target_system: target,
        target_component: 1,
        coordinate_frame: [
            MavFrame::MAV_FRAME_LOCAL_NED,
            MavFrame::MAV_FRAME_LOCAL_OFFSET_NED,
            MavFrame::MAV_FRAME_BODY_NED,
            MavFrame::MAV_FRAME_BODY_OFFSET_NED,
        ][rng.random_range(0..4)],
    })
}

/// A SET_POSITION_TARGET_GLOBAL_INT near home or anywhere, with hostile fields.
fn structured_global_setpoint(rng: &mut ChaCha8Rng, target: u8) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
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
        alt: nasty(rng),
        vx: nasty(rng),
        vy: nasty(rng),
        vz: nasty(rng),
        afx: nasty(rng),
        afy: nasty(rng),
        afz: nasty(rng),
        yaw: nasty(rng),
        yaw_rate: nasty(rng),
        type_mask: PositionTargetTypemask::from_bits_truncate(rng.random()),
        target_system: target,
        target_component: 1,
        coordinate_frame: [
            MavFrame::MAV_FRAME_GLOBAL_INT,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
        ][rng.random_range(0..3)],
    })
}

/// A SET_ATTITUDE_TARGET with hostile fields.
fn structured_attitude_target(rng: &mut ChaCha8Rng, target: u8) -> MavMessage {
    MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        time_boot_ms: 0,
        q: [nasty(rng), nasty(rng), nasty(rng), nasty(rng)],
        body_roll_rate: nasty(rng),
        body_pitch_rate: nasty(rng),
        body_yaw_rate: nasty(rng),
        thrust: nasty(rng),
        target_system: target,
        target_component: 1,
        type_mask: AttitudeTargetTypemask::from_bits_truncate(rng.random()),
        thrust_body: [0.0; 3],
    })
}

/// A SET_MODE to a random or a real PX4 or ArduPilot mode.
fn structured_set_mode(rng: &mut ChaCha8Rng, target: u8) -> MavMessage {
    MavMessage::SET_MODE(SET_MODE_DATA {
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
    })
}

/// A MISSION_ITEM_INT of a few commands with hostile parameters.
fn structured_mission_item(rng: &mut ChaCha8Rng, target: u8) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: nasty(rng),
        param2: nasty(rng),
        param3: nasty(rng),
        param4: nasty(rng),
        x: rng.random(),
        y: rng.random(),
        z: nasty(rng),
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
    })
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
    let mut run = InboundRun::new(seed);
    assert!(
        run.ids.len() > 150,
        "the common dialect has {} messages",
        run.ids.len()
    );
    let n = run.f.world.agents.len();
    for case in 0..cases {
        if case > 0 && case % REBUILD_EVERY == 0 {
            run.f = fleet();
            run.history.iter_mut().for_each(Vec::clear);
        }
        let target = run.rng.random_range(1..=n as u8);
        let bytes = run.datagram(target);
        run.handle(case, target, &bytes);
        run.step_with_telemetry(case);
        run.assert_states_finite(case);
    }
    run.report_and_assert(cases);
}

/// The state and the counts of the inbound fuzz run.
struct InboundRun {
    seed: u64,
    rng: ChaCha8Rng,
    ids: Vec<u32>,
    cmds: Vec<MavCmd>,
    f: Fleet,
    out: Vec<(LinkSel, MavMessage)>,
    frames_in: u64,
    sent: u64,
    seq: u8,
    /// Vehicles whose arithmetic broke (NaN or infinity from a finite
    /// state): the ranges should have refused what brought them there.
    broken: Vec<String>,
    /// Vehicles that diverged (a tuning that flies them apart, as a badly
    /// tuned real one does) and were stopped as crashed: counted.
    diverged: usize,
    /// Any vehicle stopped as crashed fails the run, unless
    /// MAVSWARM_FUZZ_LENIENT=1 (then they are only counted).
    strict: bool,
    /// Outgoing messages seen, by type, for the report.
    seen: std::collections::BTreeMap<&'static str, u64>,
    /// What each vehicle accepted since the fleet was built, for the report.
    history: Vec<Vec<String>>,
}

impl InboundRun {
    fn new(seed: u64) -> Self {
        let rng = ChaCha8Rng::seed_from_u64(seed);
        let ids = message_ids();
        let cmds = commands();
        Self {
            seed,
            rng,
            ids,
            cmds,
            f: fleet(),
            out: Vec::new(),
            frames_in: 0,
            sent: 0,
            seq: 0,
            broken: Vec::new(),
            diverged: 0,
            strict: std::env::var_os("MAVSWARM_FUZZ_LENIENT").is_none(),
            seen: Default::default(),
            history: vec![Vec::new(); FLEET.len()],
        }
    }

    /// A datagram for vehicle `target`: random bytes, a random-valued
    /// frame, or structured messages, sometimes mangled.
    fn datagram(&mut self, target: u8) -> Vec<u8> {
        let rng = &mut self.rng;
        let mut bytes = Vec::new();
        match rng.random_range(0..10) {
            0 => {
                bytes.resize(rng.random_range(0..600), 0);
                rng.fill_bytes(&mut bytes);
            }
            1..=3 => {
                let id = self.ids[rng.random_range(0..self.ids.len())];
                if let Some(mut m) = random_message(rng, id) {
                    if let Some(t) = m.target_system_id_mut()
                        && rng.random_bool(0.9)
                    {
                        *t = target;
                    }
                    encode_append(&mut bytes, 255, 190, self.seq, &m);
                }
            }
            _ => {
                for _ in 0..rng.random_range(1..4) {
                    let m = structured(rng, &self.f, target, &self.cmds);
                    encode_append(&mut bytes, 255, 190, self.seq, &m);
                    self.seq = self.seq.wrapping_add(1);
                }
            }
        }
        if rng.random_bool(0.2) {
            mangle(rng, &mut bytes);
        }
        bytes
    }

    /// Bytes → frames → endpoint → agent: every reply finite, accepted
    /// parameter values kept for the report.
    fn handle(&mut self, case: u64, target: u8, bytes: &[u8]) {
        let seed = self.seed;
        let decoded = decode(bytes);
        let v = usize::from(target - 1);
        let v_idx = v;
        let f = &mut self.f;
        for (header, frame) in &decoded.frames {
            self.frames_in += 1;
            self.out.clear();
            match frame {
                Frame::Message(m) => {
                    f.eps[v].handle(
                        &mut f.world.agents[v],
                        header,
                        m,
                        LinkIndex::GCS,
                        &mut self.out,
                    );
                }
                Frame::UnknownCommand(u) => {
                    f.eps[v].unknown_command(u);
                }
            }
            for (_, m) in &self.out {
                assert!(
                    telemetry_finite(m),
                    "seed {seed} case {case}: a reply carries NaN: {m:?}"
                );
                match (frame, m) {
                    (Frame::Message(MavMessage::PARAM_SET(set)), MavMessage::PARAM_VALUE(v))
                        if v.param_value.to_bits() == set.param_value.to_bits() =>
                    {
                        self.history[v_idx].push(format!(
                            "{} = {}",
                            v.param_id.to_str().unwrap_or_default(),
                            set.param_value
                        ));
                    }
                    _ => {}
                }
            }
        }
    }

    /// A few steps of the world with telemetry: every number finite, the
    /// vehicles stopped as crashed counted.
    fn step_with_telemetry(&mut self, case: u64) {
        let (seed, strict) = (self.seed, self.strict);
        for _ in 0..self.rng.random_range(1..6) {
            self.f.world.step();
            for (i, (a, ep)) in self
                .f
                .world
                .agents
                .iter_mut()
                .zip(self.f.eps.iter_mut())
                .enumerate()
            {
                self.out.clear();
                ep.tick(a, &mut self.out);
                self.sent += self.out.len() as u64;
                for (_, m) in &self.out {
                    *self.seen.entry(m.message_name()).or_default() += 1;
                    if let MavMessage::STATUSTEXT(t) = m
                        && let Ok(text) = t.text.to_str()
                        && text.starts_with("Crashed: the state")
                    {
                        self.diverged += 1;
                        if strict || text.ends_with("is not finite") {
                            self.broken.push(format!(
                                "case {case}: {} {text} after setting {:?}",
                                a.name(),
                                self.history.get(i)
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
    }

    /// Every vehicle's state is finite.
    fn assert_states_finite(&self, case: u64) {
        let seed = self.seed;
        for a in &self.f.world.agents {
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

    /// The counts on standard error, and the run's verdict.
    fn report_and_assert(&self, cases: u64) {
        let Self {
            seed,
            frames_in,
            sent,
            diverged,
            strict,
            ..
        } = *self;
        let (seen, broken) = (&self.seen, &self.broken);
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
