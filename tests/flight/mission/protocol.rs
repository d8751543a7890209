//! The mission protocol message by message: upload and download (INT and
//! legacy float items), timeouts and re-requests, empty and NaN uploads,
//! set-current, fence and rally lists, and MISSION mode without a mission.

use super::*;
use mavswarm::link::ids::LinkIndex;

#[test]
fn upload_requests_each_item_with_request_int_then_acks() {
    let mut rig = Rig::new(Flavor::Px4);
    let r = rig.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 3,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
    assert_eq!(r.len(), 1);
    let (sel, MavMessage::MISSION_REQUEST_INT(q)) = &r[0] else {
        panic!("expected MISSION_REQUEST_INT, got {r:?}");
    };
    assert_eq!(
        *sel,
        LinkSel::Only(LinkIndex::GCS),
        "the reply goes where the request came from"
    );
    assert_eq!((q.seq, q.target_system, q.target_component), (0, 245, 190));
    let items = square();
    for (k, it) in items.iter().enumerate() {
        let r = rig.send(item_int(it, MavMissionType::MAV_MISSION_TYPE_MISSION));
        assert_eq!(r.len(), 1, "{r:?}");
        match &r[0].1 {
            MavMessage::MISSION_REQUEST_INT(q) => assert_eq!(usize::from(q.seq), k + 1),
            MavMessage::MISSION_ACK(a) => {
                assert_eq!(k, 2, "ACK only after the last item");
                assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
                assert_eq!((a.target_system, a.target_component), (245, 190));
            }
            m => panic!("unexpected {m:?}"),
        }
        assert!(
            !r.iter()
                .any(|(_, m)| matches!(m, MavMessage::MISSION_REQUEST(_))),
            "the vehicle never uses legacy MISSION_REQUEST"
        );
    }
    let stored = wire_list(rig.world.agents[0].mission().items(MissionType::Mission));
    assert_eq!(stored.len(), 3);
    for (a, b) in stored.iter().zip(&items) {
        assert_eq!(
            (a.x, a.y, a.z, a.command, a.frame),
            (b.x, b.y, b.z, b.command, b.frame)
        );
        assert!(a.params[3].is_nan(), "NaN yaw is kept as given");
    }
    assert_eq!(rig.world.agents[0].mission().state(), VState::NotStarted);
    assert_eq!(rig.world.agents[0].mission().current(), 0);
}

#[test]
fn download_answers_request_int_with_item_int_and_legacy_request_with_float_item() {
    let mut rig = Rig::new(Flavor::Px4);
    let items = square();
    assert_eq!(
        rig.upload(&items, MavMissionType::MAV_MISSION_TYPE_MISSION),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    let r = rig.send(MavMessage::MISSION_REQUEST_LIST(
        MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        },
    ));
    match &r[..] {
        [(LinkSel::Only(LinkIndex::GCS), MavMessage::MISSION_COUNT(c))] => {
            assert_eq!(c.count, 3);
            assert_eq!((c.target_system, c.target_component), (245, 190));
        }
        _ => panic!("expected one MISSION_COUNT, got {r:?}"),
    }
    for it in &items {
        let r = rig.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: it.seq,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        let [(_, MavMessage::MISSION_ITEM_INT(m))] = &r[..] else {
            panic!("expected MISSION_ITEM_INT, got {r:?}");
        };
        assert_eq!((m.seq, m.x, m.y, m.z), (it.seq, it.x, it.y, it.z));
        assert_eq!(m.command, MavCmd::MAV_CMD_NAV_WAYPOINT);
        assert_eq!(m.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT);
        assert_eq!(
            m.current,
            u8::from(it.seq == 0),
            "current = 1 on the current item"
        );
        let r = rig.send(MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq: it.seq,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        let [(_, MavMessage::MISSION_ITEM(f))] = &r[..] else {
            panic!("expected MISSION_ITEM, got {r:?}");
        };
        assert!(
            (f64::from(f.x) - f64::from(it.x) * 1e-7).abs() < 1e-5,
            "lat in degrees"
        );
        assert!(
            (f64::from(f.y) - f64::from(it.y) * 1e-7).abs() < 1e-5,
            "lon in degrees"
        );
    }
    let r = rig.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 3,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    }));
    assert!(
        matches!(&r[..], [(_, MavMessage::MISSION_ACK(a))] if a.mavtype == MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
        "{r:?}"
    );
}

#[test]
fn upload_re_requests_after_a_timeout_and_gives_up_without_progress() {
    let mut rig = Rig::new(Flavor::Px4);
    rig.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 2,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
    rig.send(item_int(
        &square()[0],
        MavMissionType::MAV_MISSION_TYPE_MISSION,
    ));
    // The rig answers at once (round trip ~0): re-requests come every
    // MIN_REQUEST_RETRY_S.
    let sent = rig.run(0.3);
    let reqs: Vec<u16> = sent
        .iter()
        .filter_map(|(sel, m)| match m {
            MavMessage::MISSION_REQUEST_INT(q) => {
                assert_eq!(*sel, LinkSel::Only(LinkIndex::GCS));
                Some(q.seq)
            }
            _ => None,
        })
        .collect();
    assert_eq!(reqs, vec![1], "item 1 is requested again after the timeout");
    let sent = rig.run(10.0);
    let n_req = sent
        .iter()
        .filter(|(_, m)| matches!(m, MavMessage::MISSION_REQUEST_INT(_)))
        .count();
    // No progress for UPLOAD_TIMEOUT_S (5 s): given up after ~20 in all.
    let expected = (mavswarm::link::mission::UPLOAD_TIMEOUT_S
        / mavswarm::link::mission::MIN_REQUEST_RETRY_S) as usize;
    assert!(
        (expected - 3..=expected).contains(&n_req),
        "{n_req} re-requests, expected about {expected}"
    );
    assert!(sent.iter().any(|(_, m)| matches!(m,
        MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)));
    assert!(!rig.ep.mission.uploading());
    assert!(
        rig.world.agents[0]
            .mission()
            .items(MissionType::Mission)
            .is_empty(),
        "a failed upload stores nothing"
    );
}

#[test]
fn empty_upload_nan_position_and_legacy_nan_latitude() {
    let mut rig = Rig::new(Flavor::Px4);
    assert_eq!(
        rig.upload(&square(), MavMissionType::MAV_MISSION_TYPE_MISSION),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    // N = 0 stores an empty mission and ACKs at once.
    assert_eq!(
        rig.upload(&[], MavMissionType::MAV_MISSION_TYPE_MISSION),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    assert!(
        rig.world.agents[0]
            .mission()
            .items(MissionType::Mission)
            .is_empty()
    );
    assert_eq!(rig.world.agents[0].mission().state(), VState::NoMission);
    // A NaN altitude is refused with INVALID_PARAM7 and nothing is stored.
    let mut bad = square();
    bad[1].z = f32::NAN;
    assert_eq!(
        rig.upload(&bad, MavMissionType::MAV_MISSION_TYPE_MISSION),
        MavMissionResult::MAV_MISSION_INVALID_PARAM7
    );
    assert!(
        rig.world.agents[0]
            .mission()
            .items(MissionType::Mission)
            .is_empty()
    );
    // A local frame for a waypoint is refused.
    let mut local = square();
    local[0].frame = 1;
    assert_eq!(
        rig.upload(&local, MavMissionType::MAV_MISSION_TYPE_MISSION),
        MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
    );
    // Legacy MISSION_ITEM with a NaN latitude.
    rig.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 1,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
    let r = rig.send(MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
        x: f32::NAN,
        y: 8.5,
        z: 10.0,
        seq: 0,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        target_system: 1,
        target_component: 1,
        autocontinue: 1,
        ..MISSION_ITEM_DATA::default()
    }));
    assert!(
        matches!(&r[..], [(_, MavMessage::MISSION_ACK(a))] if a.mavtype == MavMissionResult::MAV_MISSION_INVALID_PARAM5_X),
        "{r:?}"
    );
    let pos = rig.world.agents[0].pos_ned_m();
    assert!(pos.iter().all(|v| v.is_finite()));
}

#[test]
fn set_current_in_range_answers_that_seq_and_out_of_range_does_not_flood() {
    let mut rig = Rig::new(Flavor::Px4);
    rig.upload(&square(), MavMissionType::MAV_MISSION_TYPE_MISSION);
    rig.run(0.1);
    let r = rig.send(MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
        seq: 2,
        target_system: 1,
        target_component: 1,
    }));
    let [(LinkSel::Only(LinkIndex::GCS), MavMessage::MISSION_CURRENT(c))] = &r[..] else {
        panic!("expected one MISSION_CURRENT, got {r:?}");
    };
    assert_eq!((c.seq, c.total), (2, 3));
    assert_eq!(c.mission_state, MissionState::MISSION_STATE_NOT_STARTED);
    let after = rig.run(0.2);
    assert!(
        after
            .iter()
            .all(|(_, m)| !matches!(m, MavMessage::MISSION_CURRENT(c) if c.seq != 2)),
        "no MISSION_CURRENT with another seq"
    );
    let r = rig.send(MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
        seq: 7,
        target_system: 1,
        target_component: 1,
    }));
    assert!(
        matches!(&r[..], [(_, MavMessage::MISSION_ACK(a))] if a.mavtype == MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
        "{r:?}"
    );
    let after = rig.run(0.5);
    assert!(
        !after
            .iter()
            .any(|(_, m)| matches!(m, MavMessage::MISSION_CURRENT(_))),
        "no extra MISSION_CURRENT after an invalid seq: {after:?}"
    );
    // The command form (MAVProxy `wp set`).
    let r = rig.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
        param1: 1.0,
        target_system: 1,
        target_component: 1,
        ..COMMAND_LONG_DATA::default()
    }));
    assert!(r.iter().any(|(_, m)| matches!(m,
        MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED)));
    assert!(
        r.iter()
            .any(|(_, m)| matches!(m, MavMessage::MISSION_CURRENT(c) if c.seq == 1))
    );
    let r = rig.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
        param1: 9.0,
        target_system: 1,
        target_component: 1,
        ..COMMAND_LONG_DATA::default()
    }));
    assert!(r.iter().any(|(_, m)| matches!(m,
        MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_DENIED)));
    assert!(
        !r.iter()
            .any(|(_, m)| matches!(m, MavMessage::MISSION_CURRENT(_)))
    );
}

#[test]
fn fence_and_rally_are_stored_served_and_cleared_per_type() {
    let mut rig = Rig::new(Flavor::Px4);
    let mut fence: Vec<WireItem> = [(-50.0, -50.0), (50.0, -50.0), (50.0, 50.0)]
        .iter()
        .enumerate()
        .map(|(i, (n, e))| {
            let mut it = wp(i as u16, *n, *e, 0.0);
            it.command = cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION;
            it.frame = frame::GLOBAL;
            it.params = [3.0, 0.0, 0.0, 0.0];
            it
        })
        .collect();
    fence[0].current = false;
    let mut rally = wp(0, -20.0, -20.0, 15.0);
    rally.command = cmd::NAV_RALLY_POINT;
    assert_eq!(
        rig.upload(&fence, MavMissionType::MAV_MISSION_TYPE_FENCE),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    assert_eq!(
        rig.upload(&[rally], MavMissionType::MAV_MISSION_TYPE_RALLY),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    assert_eq!(
        rig.upload(&square(), MavMissionType::MAV_MISSION_TYPE_MISSION),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    for (t, n) in [
        (MavMissionType::MAV_MISSION_TYPE_MISSION, 3),
        (MavMissionType::MAV_MISSION_TYPE_FENCE, 3),
        (MavMissionType::MAV_MISSION_TYPE_RALLY, 1),
    ] {
        let r = rig.send(MavMessage::MISSION_REQUEST_LIST(
            MISSION_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: t,
            },
        ));
        assert!(
            matches!(&r[..], [(_, MavMessage::MISSION_COUNT(c))] if c.count == n && c.mission_type == t)
        );
    }
    let r = rig.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 0,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_RALLY,
    }));
    assert!(matches!(&r[..], [(_, MavMessage::MISSION_ITEM_INT(m))]
        if m.command == MavCmd::MAV_CMD_NAV_RALLY_POINT && m.mission_type == MavMissionType::MAV_MISSION_TYPE_RALLY && m.current == 0));
    // Clearing the fence leaves the others.
    let r = rig.send(MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
    }));
    assert!(matches!(&r[..], [(_, MavMessage::MISSION_ACK(a))]
        if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED && a.mission_type == MavMissionType::MAV_MISSION_TYPE_FENCE));
    let m = rig.world.agents[0].mission();
    assert_eq!(
        (
            m.items(MissionType::Mission).len(),
            m.items(MissionType::Fence).len(),
            m.items(MissionType::Rally).len()
        ),
        (3, 0, 1)
    );
    rig.send(MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_ALL,
    }));
    let m = rig.world.agents[0].mission();
    assert!(MissionType::ALL.iter().all(|t| m.items(*t).is_empty()));
    assert_eq!(m.state(), VState::NoMission);
}

fn set_mode_mission(rig: &mut Rig) -> MavResult {
    let r = rig.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MODE,
        param1: 29.0,
        param2: 4.0,
        param3: 4.0,
        target_system: 1,
        target_component: 1,
        ..COMMAND_LONG_DATA::default()
    }));
    r.iter()
        .find_map(|(_, m)| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        })
        .expect("ACK")
}

#[test]
fn mission_mode_is_temporarily_rejected_without_a_mission() {
    let mut rig = Rig::new(Flavor::Px4);
    assert_eq!(
        set_mode_mission(&mut rig),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    assert_ne!(rig.world.agents[0].mode(), FlightMode::Mission);
    rig.upload(&square(), MavMissionType::MAV_MISSION_TYPE_MISSION);
    // A different command (params) so the retransmission de-dupe does not
    // replay the earlier result.
    let r = rig.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MODE,
        param1: 1.0,
        param2: 4.0,
        param3: 4.0,
        target_system: 1,
        target_component: 1,
        ..COMMAND_LONG_DATA::default()
    }));
    assert!(r.iter().any(|(_, m)| matches!(m,
        MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED)));
    assert_eq!(rig.world.agents[0].mode(), FlightMode::Mission);
}
