//! Missions: the MAVLink mission protocol driven message by message through
//! `Endpoint::handle` (no sockets), the executor flying missions in a
//! headless world, and the mission files.

#![allow(deprecated)] // MISSION_ITEM, MISSION_REQUEST, MISSION_SET_CURRENT are still sent by clients

use mavswarm::link::ids::{LinkIndex, SystemId};
use std::path::{Path, PathBuf};

use mavlink::MavHeader;
use mavswarm::link::dialect::*;
use mavswarm::link::mission_items::{WireItem, cmd, decode_list, frame, wire_list};
use mavswarm::link::{Endpoint, Flavor, LinkSel};
use mavswarm::mission_file::{self, MissionPlan};
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{
    Command, Event, FlightMode, MissionEvent, MissionItem, MissionState as VState, MissionType,
    Outcome,
};
use mavswarm::world::World;

const GCS: MavHeader = MavHeader {
    system_id: 245,
    component_id: 190,
    sequence: 0,
};

const HOME_LAT_E7: i32 = 473_977_420;
const HOME_LON_E7: i32 = 85_455_940;
/// degE7 per metre north and east at home (approximate, for building test
/// missions; the assertions use the exact geodesy).
const E7_PER_M_N: f64 = 89.93;
const E7_PER_M_E: f64 = 132.82;

fn world_of(fleet: &str) -> World {
    Scenario::from_fleet_args(&[fleet.to_string()], Path::new("."))
        .expect("built-in fleet")
        .build_world()
}

fn scenario_world(toml_text: &str, name: &str) -> (World, Scenario) {
    let dir = std::env::temp_dir().join(format!("mavswarm-mission-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let f = dir.join(name);
    std::fs::write(&f, toml_text).expect("write scenario");
    let s = Scenario::load(&f).expect("scenario loads");
    (s.build_world(), s)
}

fn run_for(world: &mut World, seconds: f64) {
    for _ in 0..(seconds / world.dt_s()).round() as usize {
        world.step();
    }
}

fn wp(seq: u16, north_m: f64, east_m: f64, alt_rel_m: f32) -> WireItem {
    let mut it = WireItem::new(
        seq,
        cmd::NAV_WAYPOINT,
        frame::GLOBAL_RELATIVE_ALT,
        HOME_LAT_E7 + (north_m * E7_PER_M_N).round() as i32,
        HOME_LON_E7 + (east_m * E7_PER_M_E).round() as i32,
        alt_rel_m,
    );
    it.params = [0.0, 1.0, 0.0, f32::NAN];
    it
}

/// The vehicle's items of wire items, through the link's decoder.
fn decoded(items: Vec<WireItem>) -> Vec<MissionItem> {
    decode_list(&items).expect("the items decode")
}

fn item_int(it: &WireItem, kind: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: it.params[0],
        param2: it.params[1],
        param3: it.params[2],
        param4: it.params[3],
        x: it.x,
        y: it.y,
        z: it.z,
        seq: it.seq,
        command: num_cmd(it.command),
        target_system: 1,
        target_component: 1,
        frame: num_frame(it.frame),
        current: u8::from(it.current),
        autocontinue: u8::from(it.autocontinue),
        mission_type: kind,
    })
}

fn num_cmd(c: u16) -> MavCmd {
    match c {
        16 => MavCmd::MAV_CMD_NAV_WAYPOINT,
        20 => MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
        22 => MavCmd::MAV_CMD_NAV_TAKEOFF,
        177 => MavCmd::MAV_CMD_DO_JUMP,
        178 => MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        5001 => MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        5100 => MavCmd::MAV_CMD_NAV_RALLY_POINT,
        other => panic!("test helper lacks command {other}"),
    }
}

fn num_frame(f: u8) -> MavFrame {
    match f {
        0 => MavFrame::MAV_FRAME_GLOBAL,
        2 => MavFrame::MAV_FRAME_MISSION,
        3 => MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        6 => MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        1 => MavFrame::MAV_FRAME_LOCAL_NED,
        other => panic!("test helper lacks frame {other}"),
    }
}

struct Rig {
    world: World,
    ep: Endpoint,
    out: Vec<(LinkSel, MavMessage)>,
}

impl Rig {
    fn new(flavor: Flavor) -> Self {
        let world = world_of("quad:1");
        let ep = Endpoint::new(&world.agents[0], SystemId::MIN, flavor, *world.frame());
        Self {
            world,
            ep,
            out: Vec::new(),
        }
    }

    /// Handles `msg` from the GCS on link 0 and returns the replies.
    fn send(&mut self, msg: MavMessage) -> Vec<(LinkSel, MavMessage)> {
        self.out.clear();
        self.ep.handle(
            &mut self.world.agents[0],
            &GCS,
            &msg,
            LinkIndex::GCS,
            &mut self.out,
        );
        std::mem::take(&mut self.out)
    }

    /// Steps the world for `seconds`, ticking the endpoint each step, and
    /// returns everything it sent.
    fn run(&mut self, seconds: f64) -> Vec<(LinkSel, MavMessage)> {
        let mut all = Vec::new();
        for _ in 0..(seconds / self.world.dt_s()).round() as usize {
            self.world.step();
            self.out.clear();
            self.ep.tick(&mut self.world.agents[0], &mut self.out);
            all.append(&mut self.out);
        }
        all
    }

    fn upload(&mut self, items: &[WireItem], kind: MavMissionType) -> MavMissionResult {
        let r = self.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: 1,
            target_component: 1,
            mission_type: kind,
            opaque_id: 0,
        }));
        let mut replies = r;
        for it in items {
            if replies
                .iter()
                .any(|(_, m)| matches!(m, MavMessage::MISSION_ACK(_)))
            {
                break; // refused early
            }
            let req = replies
                .iter()
                .find_map(|(_, m)| match m {
                    MavMessage::MISSION_REQUEST_INT(q) => Some(q.clone()),
                    _ => None,
                })
                .expect("a MISSION_REQUEST_INT for the next item");
            assert_eq!(req.seq, it.seq);
            assert_eq!(req.mission_type, kind);
            replies = self.send(item_int(it, kind));
        }
        replies
            .iter()
            .find_map(|(_, m)| match m {
                MavMessage::MISSION_ACK(a) => Some(a.mavtype),
                _ => None,
            })
            .expect("a MISSION_ACK")
    }
}

fn square() -> Vec<WireItem> {
    vec![
        wp(0, 10.0, 0.0, 5.0),
        wp(1, 10.0, 10.0, 5.0),
        wp(2, 0.0, 10.0, 5.0),
    ]
}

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

/// Collects the mission events of agent 0 while running until `until` says
/// stop or `max_s` passes.
fn fly(
    world: &mut World,
    max_s: f64,
    mut until: impl FnMut(&[MissionEvent]) -> bool,
) -> Vec<MissionEvent> {
    let mut evs = Vec::new();
    for _ in 0..(max_s / world.dt_s()).round() as usize {
        world.step();
        for e in world.agents[0].drain_events() {
            if let Event::Mission(m) = e {
                evs.push(m);
            }
        }
        if until(&evs) {
            break;
        }
    }
    evs
}

fn reached(evs: &[MissionEvent]) -> Vec<u16> {
    evs.iter()
        .filter_map(|e| match e {
            MissionEvent::ItemReached(s) => Some(*s),
            _ => None,
        })
        .collect()
}

#[test]
fn a_quad_flies_a_three_waypoint_square_to_completion() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let items = square();
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items.clone()), &frame)
        .expect("valid mission");
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::SetMode(FlightMode::Mission)),
        Outcome::Accepted
    );
    let evs = fly(&mut world, 90.0, |e| e.contains(&MissionEvent::Complete));
    assert!(evs.contains(&MissionEvent::Complete), "completed: {evs:?}");
    assert_eq!(
        reached(&evs),
        vec![0, 1, 2],
        "each item reached once, in order"
    );
    let a = &world.agents[0];
    assert_eq!(a.mode(), FlightMode::Hold, "PX4 holds at the end");
    assert_eq!(a.mission().state(), VState::Complete);
    run_for(&mut world, 5.0);
    let last = &items[2];
    let target = frame.to_ned(&mavswarm::env::geodesy::GeoPoint {
        lat_deg: f64::from(last.x) * 1e-7,
        lon_deg: f64::from(last.y) * 1e-7,
        alt_msl_m: frame.origin().alt_msl_m + f64::from(last.z),
    });
    let p = world.agents[0].pos_ned_m();
    let err = (p - target).norm();
    assert!(
        err < 1.0,
        "at the last waypoint within 1 m: {p} vs {target} ({err:.2} m)"
    );
}

#[test]
fn do_jump_repeats_the_given_number_of_times() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut jump = WireItem::new(3, cmd::DO_JUMP, frame::MISSION, 0, 0, 0.0);
    jump.params = [1.0, 2.0, 0.0, 0.0];
    let items = vec![
        wp(0, 0.0, 0.0, 3.0),
        wp(1, 4.0, 0.0, 3.0),
        wp(2, 4.0, 4.0, 3.0),
        jump,
        wp(4, 0.0, 4.0, 3.0),
    ];
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items), &frame)
        .expect("valid mission");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let evs = fly(&mut world, 150.0, |e| e.contains(&MissionEvent::Complete));
    assert!(evs.contains(&MissionEvent::Complete), "{evs:?}");
    // 0, then (1, 2, jump) three times (the jump taken twice, then passed),
    // then 4.
    assert_eq!(reached(&evs), vec![0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]);
}

#[test]
fn takeoff_speed_loiter_delay_and_land_items_then_disarm() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut takeoff = WireItem::new(0, cmd::NAV_TAKEOFF, frame::GLOBAL_RELATIVE_ALT, 0, 0, 4.0);
    takeoff.params = [f32::NAN; 4];
    let mut speed = WireItem::new(1, cmd::DO_CHANGE_SPEED, frame::MISSION, 0, 0, f32::NAN);
    speed.params = [1.0, 3.0, -1.0, 0.0];
    let mut loiter = wp(2, 5.0, 0.0, 4.0);
    loiter.command = cmd::NAV_LOITER_TIME;
    loiter.params = [2.0, 0.0, 0.0, 0.0];
    let mut delay = WireItem::new(3, cmd::NAV_DELAY, frame::MISSION, 0, 0, 0.0);
    delay.params = [1.0, -1.0, -1.0, -1.0];
    let mut land = wp(4, 5.0, 5.0, 0.0);
    land.command = cmd::NAV_LAND;
    land.params = [0.0, 0.0, 0.0, f32::NAN];
    let a = &mut world.agents[0];
    a.set_mission_items(
        MissionType::Mission,
        decoded(vec![takeoff, speed, loiter, delay, land]),
        &frame,
    )
    .expect("valid");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let mut max_speed: f64 = 0.0;
    let mut evs = Vec::new();
    for _ in 0..(60.0 / world.dt_s()) as usize {
        world.step();
        max_speed = max_speed.max(world.agents[0].vel_ned_mps().xy().norm());
        for e in world.agents[0].drain_events() {
            if let Event::Mission(m) = e {
                evs.push(m);
            }
        }
        if evs.contains(&MissionEvent::Complete) {
            break;
        }
    }
    assert_eq!(reached(&evs), vec![0, 1, 2, 3, 4]);
    assert!(
        max_speed < 3.3,
        "DO_CHANGE_SPEED 3 m/s limits the speed: {max_speed:.2}"
    );
    assert_eq!(world.agents[0].mode(), FlightMode::Land);
    run_for(&mut world, 20.0);
    let a = &world.agents[0];
    assert!(!a.armed(), "landed and disarmed");
    let target = frame.to_ned(&mavswarm::env::geodesy::GeoPoint {
        lat_deg: f64::from(land.x) * 1e-7,
        lon_deg: f64::from(land.y) * 1e-7,
        alt_msl_m: frame.origin().alt_msl_m,
    });
    let d = (a.pos_ned_m() - target).xy().norm();
    assert!(d < 1.0, "landed at the land item: {d:.2} m off");
}

#[test]
fn rtl_item_returns_and_a_jump_loop_without_nav_items_is_passed() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut jump = WireItem::new(1, cmd::DO_JUMP, frame::MISSION, 0, 0, 0.0);
    jump.params = [1.0, -1.0, 0.0, 0.0]; // to itself, forever
    let rtl = WireItem::new(2, cmd::NAV_RETURN_TO_LAUNCH, frame::MISSION, 0, 0, 0.0);
    let a = &mut world.agents[0];
    a.set_mission_items(
        MissionType::Mission,
        decoded(vec![wp(0, 6.0, 0.0, 4.0), jump, rtl]),
        &frame,
    )
    .expect("valid");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let evs = fly(&mut world, 40.0, |e| e.contains(&MissionEvent::Complete));
    assert_eq!(reached(&evs), vec![0, 1, 2]);
    assert_eq!(world.agents[0].mode(), FlightMode::ReturnToLaunch);
}

#[test]
fn amsl_relative_and_terrain_frames_give_the_same_altitudes() {
    // 0 ≡ 5 AMSL, 3 ≡ 6 relative to home, 10 ≡ 11 terrain (flat ground).
    for (f, z, want_up_m) in [
        (frame::GLOBAL, 494.0, 6.0),
        (frame::GLOBAL_INT, 494.0, 6.0),
        (frame::GLOBAL_RELATIVE_ALT, 6.0, 6.0),
        (frame::GLOBAL_RELATIVE_ALT_INT, 6.0, 6.0),
        (frame::GLOBAL_TERRAIN_ALT, 4.0, 4.0),
        (frame::GLOBAL_TERRAIN_ALT_INT, 4.0, 4.0),
    ] {
        let mut world = world_of("quad:1");
        let frame = *world.frame();
        let mut it = wp(0, 3.0, 3.0, z);
        it.frame = f;
        let a = &mut world.agents[0];
        a.set_mission_items(MissionType::Mission, decoded(vec![it]), &frame)
            .expect("valid");
        a.command(Command::Arm);
        a.command(Command::SetMode(FlightMode::Mission));
        let evs = fly(&mut world, 30.0, |e| e.contains(&MissionEvent::Complete));
        assert!(evs.contains(&MissionEvent::Complete), "frame {f}");
        run_for(&mut world, 4.0);
        let up = -world.agents[0].pos_ned_m().z;
        assert!(
            (up - want_up_m).abs() < 0.3,
            "frame {f}: {up:.2} m up, want {want_up_m}"
        );
    }
}

#[test]
fn loiter_turns_circle_the_centre_at_the_radius() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut speed = WireItem::new(1, cmd::DO_CHANGE_SPEED, frame::MISSION, 0, 0, 0.0);
    speed.params = [1.0, 2.0, -1.0, 0.0];
    let mut turns = wp(2, 0.0, 0.0, 5.0);
    turns.command = cmd::NAV_LOITER_TURNS;
    turns.params = [1.0, 0.0, 6.0, 0.0]; // one clockwise turn of 6 m
    let a = &mut world.agents[0];
    a.set_mission_items(
        MissionType::Mission,
        decoded(vec![wp(0, 0.0, 0.0, 5.0), speed, turns]),
        &frame,
    )
    .expect("valid");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let evs = fly(&mut world, 30.0, |e| {
        e.contains(&MissionEvent::ItemReached(2))
    });
    assert!(evs.contains(&MissionEvent::ItemReached(2)));
    let centre = world.agents[0].pos_ned_m();
    // One turn of 2π·6 m at 2 m/s takes 18.8 s: sample the middle of it.
    let mut dist = Vec::new();
    let mut east_min: f64 = 0.0;
    let mut east_max: f64 = 0.0;
    for k in 0..(18.0 / world.dt_s()) as usize {
        world.step();
        let d = world.agents[0].pos_ned_m() - centre;
        if k as f64 * world.dt_s() > 5.0 {
            dist.push(d.xy().norm());
            east_min = east_min.min(d.y);
            east_max = east_max.max(d.y);
        }
    }
    let mean = dist.iter().sum::<f64>() / dist.len() as f64;
    assert!(
        (mean - 6.0).abs() < 1.0,
        "mean distance from the centre {mean:.2} m, radius 6 m"
    );
    assert!(
        east_min < -4.0 && east_max > 4.0,
        "went round: east {east_min:.1}..{east_max:.1}"
    );
    let evs = fly(&mut world, 10.0, |e| e.contains(&MissionEvent::Complete));
    assert!(evs.contains(&MissionEvent::Complete), "the turns end");
}

#[test]
fn ardupilot_skips_home_item_and_stays_in_auto_at_the_end() {
    let (mut world, _) = scenario_world(
        "[[fleet]]\nparams = \"quad\"\nflavor = \"ardupilot\"\n",
        "apm.toml",
    );
    let frame = *world.frame();
    let mut home = WireItem::new(
        0,
        cmd::NAV_WAYPOINT,
        frame::GLOBAL,
        HOME_LAT_E7,
        HOME_LON_E7,
        488.0,
    );
    home.current = true;
    let mut items = vec![home];
    items.extend([wp(1, 6.0, 0.0, 4.0), wp(2, 6.0, 6.0, 4.0)]);
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items), &frame)
        .expect("valid");
    assert_eq!(a.mission().current(), 1, "home is not flown");
    assert_eq!(a.mission().total(), 2, "home is not counted");
    a.command(Command::Arm);
    assert_eq!(a.start_mission(), Outcome::Accepted);
    let evs = fly(&mut world, 60.0, |e| e.contains(&MissionEvent::Complete));
    assert_eq!(reached(&evs), vec![1, 2]);
    run_for(&mut world, 1.0);
    assert_eq!(
        world.agents[0].mode(),
        FlightMode::Mission,
        "ArduPilot stays in AUTO"
    );
    assert_eq!(world.agents[0].mission().state(), VState::Complete);
}

#[test]
fn mission_start_command_and_progress_messages() {
    let mut rig = Rig::new(Flavor::Px4);
    rig.upload(&square(), MavMissionType::MAV_MISSION_TYPE_MISSION);
    rig.world.agents[0].command(Command::Arm);
    let r = rig.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_MISSION_START,
        target_system: 1,
        target_component: 1,
        ..COMMAND_LONG_DATA::default()
    }));
    assert!(r.iter().any(|(_, m)| matches!(m,
        MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED)));
    let mut reached = Vec::new();
    let mut states = Vec::new();
    for _ in 0..90 {
        for (_, m) in rig.run(1.0) {
            match m {
                MavMessage::MISSION_ITEM_REACHED(r) => reached.push(r.seq),
                MavMessage::MISSION_CURRENT(c) => {
                    assert_eq!(c.total, 3);
                    states.push(c.mission_state);
                }
                _ => {}
            }
        }
        if states.last() == Some(&MissionState::MISSION_STATE_COMPLETE) {
            break;
        }
    }
    assert_eq!(reached, vec![0, 1, 2]);
    assert!(states.contains(&MissionState::MISSION_STATE_ACTIVE));
    assert_eq!(states.last(), Some(&MissionState::MISSION_STATE_COMPLETE));
}

// ---------------------------------------------------------------- files

fn mission_files(ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("missions")
        .expect("missions/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    v.sort();
    v
}

#[test]
fn shipped_plans_and_waypoints_rewrite_byte_exact() {
    let plans = mission_files("plan");
    let wpls = mission_files("waypoints");
    assert!(plans.len() >= 4 && wpls.len() >= 4, "{plans:?} {wpls:?}");
    for p in &plans {
        let text = std::fs::read_to_string(p).expect("read");
        let plan = mission_file::parse_plan(p, &text).expect("parses");
        assert_eq!(mission_file::write_plan(&plan), text, "{}", p.display());
    }
    for w in &wpls {
        let text = std::fs::read_to_string(w).expect("read");
        assert!(!text.contains('\r') && text.lines().skip(1).all(|l| l.split('\t').count() == 12));
        let plan = mission_file::parse_wpl(w, &text).expect("parses");
        assert_eq!(mission_file::write_wpl(&plan), text, "{}", w.display());
        // WPL → plan → WPL.
        let json = mission_file::write_plan(&plan);
        let back = mission_file::parse_plan(w, &json).expect("own plan parses");
        assert_eq!(
            mission_file::write_wpl(&back),
            text,
            "{} via .plan",
            w.display()
        );
    }
}

#[test]
fn each_plan_and_its_waypoints_hold_the_same_mission_items() {
    for p in mission_files("plan") {
        let w = p.with_extension("waypoints");
        let plan = mission_file::load(&p).expect("plan");
        let wpl = mission_file::load(&w).expect("waypoints beside the plan");
        // A PX4 WPL has no home row, so only ArduPilot files carry home.
        let with_home: &[bool] = if plan.firmware_type == mission_file::FIRMWARE_ARDUPILOT {
            &[false, true]
        } else {
            &[false]
        };
        for &home_item in with_home {
            let a = plan.mission_items(home_item);
            let b = wpl.mission_items(home_item);
            assert_eq!(a.len(), b.len(), "{}", p.display());
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(
                    (x.seq, x.frame, x.command, x.x, x.y, x.autocontinue),
                    (y.seq, y.frame, y.command, y.x, y.y, y.autocontinue),
                    "{}",
                    p.display()
                );
                assert!(x.z == y.z || (x.z.is_nan() && y.z.is_nan()));
                for k in 0..4 {
                    assert!(
                        x.params[k] == y.params[k]
                            || (x.params[k].is_nan() && y.params[k].is_nan()),
                        "{} item {} p{}",
                        p.display(),
                        x.seq,
                        k + 1
                    );
                }
            }
        }
        // The plane's DO_JUMP targets the first waypoint in both.
        for it in plan.mission_items(false) {
            if it.command == cmd::DO_JUMP {
                assert_eq!(it.params[0], 1.0);
            }
        }
    }
}

#[test]
fn plan_requires_geofence_and_rally_and_names_the_key() {
    let p = Path::new("x.plan");
    let text = std::fs::read_to_string("missions/quad_square.plan").expect("read");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v.as_object_mut().expect("object").remove("rallyPoints");
    let e = mission_file::parse_plan(p, &v.to_string()).expect_err("rallyPoints is mandatory");
    assert_eq!(e.key(), Some("rallyPoints"));
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v["mission"]["items"][2]["params"] = serde_json::json!([1, 2, 3]);
    let e = mission_file::parse_plan(p, &v.to_string()).expect_err("7 params");
    assert_eq!(e.key(), Some("mission.items[2].params"));
    let e = mission_file::parse_wpl(Path::new("x.waypoints"), "QGC WPL 110\n0\t1\t0\n")
        .expect_err("12 fields");
    assert_eq!(e.key(), Some("line 2"));
}

#[test]
fn the_quad_scenario_starts_with_its_mission_fence_and_rally() {
    let s = Scenario::load(Path::new("missions/quad_mission.toml")).expect("loads");
    let w = s.build_world();
    let m = w.agents[0].mission();
    assert!(m.is_valid());
    assert_eq!(m.state(), VState::NotStarted);
    let plan: &MissionPlan = s.vehicles[0].mission.as_ref().expect("mission");
    assert_eq!(m.items(MissionType::Mission).len(), plan.mission.len());
    assert_eq!(
        m.items(MissionType::Fence).len(),
        5,
        "4 polygon vertices and 1 circle"
    );
    assert_eq!(m.items(MissionType::Rally).len(), 1);
    let bad = scenario_error("[[fleet]]\nparams = \"quad\"\nmission = \"missing.plan\"\n");
    assert!(
        bad.contains("fleet[0].mission") && bad.contains("missing.plan"),
        "{bad}"
    );
}

fn scenario_error(text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("mavswarm-mission-err-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let f = dir.join("bad.toml");
    std::fs::write(&f, text).expect("write");
    Scenario::load(&f).expect_err("must fail").to_string()
}

#[test]
fn hostile_mission_messages_never_panic_and_never_put_nan_in_the_state() {
    let mut rig = Rig::new(Flavor::Px4);
    let types = [
        MavMissionType::MAV_MISSION_TYPE_MISSION,
        MavMissionType::MAV_MISSION_TYPE_FENCE,
        MavMissionType::MAV_MISSION_TYPE_RALLY,
        MavMissionType::MAV_MISSION_TYPE_ALL,
    ];
    let floats = [
        0.0,
        -1.0,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MAX,
        1e-30,
    ];
    let ints = [0, 1, -1, i32::MAX, i32::MIN, 900_000_001, HOME_LAT_E7];
    let seqs = [0u16, 1, 2, 3, 999, u16::MAX];
    let mut k = 0usize;
    for &t in &types {
        for &count in &[0u16, 1, 3, 2000, 2001, u16::MAX] {
            rig.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: 1,
                target_component: 1,
                mission_type: t,
                opaque_id: 0,
            }));
            for &seq in &seqs {
                k += 1;
                let (f, i) = (floats[k % floats.len()], ints[k % ints.len()]);
                rig.send(MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                    param1: f,
                    param2: floats[(k + 1) % floats.len()],
                    param3: f,
                    param4: f,
                    x: i,
                    y: ints[(k + 3) % ints.len()],
                    z: floats[(k + 2) % floats.len()],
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

#[test]
fn a_mission_flight_is_deterministic() {
    let run = || {
        let mut world = world_of("quad:1");
        let frame = *world.frame();
        let a = &mut world.agents[0];
        a.set_mission_items(MissionType::Mission, decoded(square()), &frame)
            .expect("valid");
        a.command(Command::Arm);
        a.command(Command::SetMode(FlightMode::Mission));
        run_for(&mut world, 12.0);
        (world.state_hash(), world.agents[0].mission().current())
    };
    assert_eq!(run(), run());
}

#[test]
fn a_takeoff_with_1999_jumps_back_to_it_reaches_at_most_two_items_a_step() {
    // The legal storm: TAKEOFF, then 1999 DO_JUMPs to item 0, forever.
    // Reaching the takeoff altitude makes the loop free of flying, so each
    // physics step may reach one navigation item and one jump, no more.
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut items = vec![WireItem::new(
        0,
        cmd::NAV_TAKEOFF,
        frame::GLOBAL_RELATIVE_ALT,
        0,
        0,
        3.0,
    )];
    for seq in 1..2000 {
        let mut jump = WireItem::new(seq, cmd::DO_JUMP, frame::MISSION, 0, 0, 0.0);
        jump.params = [0.0, -1.0, 0.0, 0.0];
        items.push(jump);
    }
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items), &frame)
        .expect("valid mission");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let steps = (20.0 / world.dt_s()).round() as usize;
    let mut worst = 0;
    let mut total = 0;
    for _ in 0..steps {
        world.step();
        let n = world.agents[0]
            .drain_events()
            .filter(|e| matches!(e, Event::Mission(MissionEvent::ItemReached(_))))
            .count();
        worst = worst.max(n);
        total += n;
    }
    assert!(worst <= 2, "{worst} items reached in one step");
    assert!(total > 0, "the takeoff was reached");
    assert!(world.agents[0].pos_ned_m().iter().all(|x| x.is_finite()));
}

#[test]
fn a_chain_of_jumps_without_a_navigation_item_ends_the_mission() {
    // Jumps forward over nothing but jumps: 1 → 3 → 5 → … each a legal
    // forward jump, more than PX4's ten in a row without a navigation item.
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut items = vec![wp(0, 0.0, 0.0, 3.0)];
    for seq in 1..40u16 {
        let mut jump = WireItem::new(seq, cmd::DO_JUMP, frame::MISSION, 0, 0, 0.0);
        jump.params = [f32::from(seq + 1), 1.0, 0.0, 0.0];
        items.push(jump);
    }
    items.push(wp(40, 6.0, 0.0, 3.0));
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items), &frame)
        .expect("valid mission");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let mut texts = Vec::new();
    let mut evs = Vec::new();
    for _ in 0..(30.0 / world.dt_s()).round() as usize {
        world.step();
        for e in world.agents[0].drain_events() {
            match e {
                Event::Text { text, .. } => texts.push(text),
                Event::Mission(m) => evs.push(m),
                _ => {}
            }
        }
        if evs.contains(&MissionEvent::Complete) {
            break;
        }
    }
    assert!(evs.contains(&MissionEvent::Complete), "{evs:?}");
    assert!(
        texts.iter().any(|t| t.contains("DO JUMP is cycling")),
        "{texts:?}"
    );
    assert!(
        !reached(&evs).contains(&40),
        "the last waypoint is not flown"
    );
}
