//! Hostile mission traffic: every mission message with extreme, NaN and
//! out-of-range fields, in every list type, never panics and never puts a
//! NaN in the state.

use super::*;

/// Every kind of list.
const TYPES: [MavMissionType; 4] = [
    MavMissionType::MAV_MISSION_TYPE_MISSION,
    MavMissionType::MAV_MISSION_TYPE_FENCE,
    MavMissionType::MAV_MISSION_TYPE_RALLY,
    MavMissionType::MAV_MISSION_TYPE_ALL,
];
/// Float fields: zero, negative, NaN, infinities, huge and tiny.
const FLOATS: [f32; 7] = [
    0.0,
    -1.0,
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::MAX,
    1e-30,
];
/// Integer fields: out of every range and home's latitude.
const INTS: [i32; 7] = [0, 1, -1, i32::MAX, i32::MIN, 900_000_001, HOME_LAT_E7];
/// Sequence numbers: in, at and beyond every count.
const SEQS: [u16; 6] = [0, 1, 2, 3, 999, u16::MAX];

#[test]
fn hostile_mission_messages_never_panic_and_never_put_nan_in_the_state() {
    let mut rig = Rig::new(Flavor::Px4);
    let mut k = 0usize;
    for &t in &TYPES {
        for &count in &[0u16, 1, 3, 2000, 2001, u16::MAX] {
            rig.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: 1,
                target_component: 1,
                mission_type: t,
                opaque_id: 0,
            }));
            for &seq in &SEQS {
                k += 1;
                send_hostile_seq(&mut rig, t, seq, k);
            }
            rig.send(MavMessage::MISSION_REQUEST_LIST(
                MISSION_REQUEST_LIST_DATA {
                    target_system: 1,
                    target_component: 1,
                    mission_type: t,
                },
            ));
        }
        // Whatever was stored, try to fly it for a while.
        rig.world.agents[0].command(Command::Arm);
        rig.world.agents[0].start_mission();
        rig.run(2.0);
        rig.send(MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: t,
        }));
    }
    assert_state_is_finite_and_valid(&rig);
}

/// Case `k` of sequence number `seq` in list type `t`: an INT and a float
/// item, both requests, set-current and the two mission commands, their
/// fields picked from the hostile values by `k`.
fn send_hostile_seq(rig: &mut Rig, t: MavMissionType, seq: u16, k: usize) {
    let (f, i) = (FLOATS[k % FLOATS.len()], INTS[k % INTS.len()]);
    rig.send(MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: f,
        param2: FLOATS[(k + 1) % FLOATS.len()],
        param3: f,
        param4: f,
        x: i,
        y: INTS[(k + 3) % INTS.len()],
        z: FLOATS[(k + 2) % FLOATS.len()],
        seq,
        command: [
            MavCmd::MAV_CMD_NAV_WAYPOINT,
            MavCmd::MAV_CMD_DO_JUMP,
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            MavCmd::MAV_CMD_NAV_LOITER_TURNS,
            MavCmd::MAV_CMD_DO_SET_HOME,
        ][k % 5],
        target_system: 1,
        target_component: 1,
        frame: [
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            MavFrame::MAV_FRAME_MISSION,
            MavFrame::MAV_FRAME_GLOBAL,
        ][k % 3],
        current: 1,
        autocontinue: (k % 2) as u8,
        mission_type: t,
    }));
    rig.send(MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
        x: f,
        y: f,
        z: f,
        seq,
        mission_type: t,
        target_system: 1,
        target_component: 1,
        ..MISSION_ITEM_DATA::default()
    }));
    rig.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: 1,
        target_component: 1,
        mission_type: t,
    }));
    rig.send(MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
        seq,
        target_system: 1,
        target_component: 1,
        mission_type: t,
    }));
    rig.send(MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
        seq,
        target_system: 1,
        target_component: 1,
    }));
    for (c, p1) in [
        (MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT, f),
        (MavCmd::MAV_CMD_MISSION_START, f),
    ] {
        rig.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: c,
            param1: p1,
            target_system: 1,
            target_component: 1,
            ..COMMAND_LONG_DATA::default()
        }));
    }
}

/// The vehicle's state is finite and only valid items are stored.
fn assert_state_is_finite_and_valid(rig: &Rig) {
    let a = &rig.world.agents[0];
    assert!(a.pos_ned_m().iter().all(|v| v.is_finite()));
    assert!(a.vel_ned_mps().iter().all(|v| v.is_finite()));
    assert!(a.home_ned_m().iter().all(|v| v.is_finite()));
    for kind in MissionType::ALL {
        for it in a.mission().items(kind) {
            assert!(it.validate().is_ok(), "only valid items are stored: {it:?}");
        }
    }
}
