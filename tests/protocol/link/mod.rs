//! The MAVLink endpoint driven message by message, without sockets:
//! commands and their ACKs, target filtering, setpoints, parameters, MAVFTP.
//!
//! The `[link.signing]` scenario keys are in `signing_config`, a link's
//! receive task on a real socket in `receive_task`, telemetry answers in
//! `telemetry`.

use mavlink::MavHeader;
use mavswarm::link::dialect::*;
use mavswarm::link::ids::{LinkIndex, SystemId};
use mavswarm::link::{Endpoint, Flavor, LinkSel};
use mavswarm::vehicle::FlightMode;
use mavswarm::world::World;

use crate::common;
use common::{run_for, world_of};

struct Rig {
    world: World,
    ep: Endpoint,
}

fn rig(flavor: Flavor) -> Rig {
    let world = world_of(&["quad:1"]);
    let ep = Endpoint::new(&world.agents[0], SystemId::MIN, flavor, *world.frame());
    Rig { world, ep }
}

const GCS: MavHeader = MavHeader {
    system_id: 255,
    component_id: 190,
    sequence: 0,
};

impl Rig {
    fn send(&mut self, msg: MavMessage) -> Vec<MavMessage> {
        let mut out = Vec::new();
        self.ep.handle(
            &mut self.world.agents[0],
            &GCS,
            &msg,
            LinkIndex::GCS,
            &mut out,
        );
        for (sel, _) in &out {
            assert!(matches!(sel, LinkSel::Only(LinkIndex::GCS) | LinkSel::Both));
        }
        out.into_iter().map(|(_, m)| m).collect()
    }

    fn cmd(&mut self, command: MavCmd, p: [f32; 7]) -> COMMAND_ACK_DATA {
        let out = self.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }));
        match out.first() {
            Some(MavMessage::COMMAND_ACK(a)) => a.clone(),
            other => panic!("expected an ACK, got {other:?}"),
        }
    }

    /// Sends PARAM_REQUEST_LIST and steps the world (ticking the
    /// endpoint) until the streamed list is complete.
    fn param_list(&mut self) -> Vec<MavMessage> {
        let mut msgs = self.send(MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        }));
        for _ in 0..10_000 {
            if !self.ep.params.listing() {
                break;
            }
            self.world.step();
            let mut out = Vec::new();
            self.ep.params.tick(&self.world.agents[0], &mut out);
            msgs.extend(out.into_iter().map(|(_, m)| m));
        }
        msgs
    }

    fn run(&mut self, seconds: f64) {
        run_for(&mut self.world, seconds);
    }
}

const NAN: f32 = f32::NAN;

#[test]
fn acks_are_addressed_to_the_sender_and_retransmissions_run_once() {
    let mut r = rig(Flavor::Px4);
    let a = r.cmd(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, NAN, NAN, NAN, NAN, NAN, NAN],
    );
    assert_eq!(a.result, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!((a.target_system, a.target_component), (255, 190));
    // Takeoff with all-NaN params uses MIS_TAKEOFF_ALT (2.5 m).
    let a = r.cmd(MavCmd::MAV_CMD_NAV_TAKEOFF, [NAN; 7]);
    assert_eq!(a.result, MavResult::MAV_RESULT_ACCEPTED);
    r.run(6.0);
    let z = r.world.agents[0].pos_ned_m().z;
    assert!((z + 2.5).abs() < 0.3, "{z}");
    // In the air: disarm without force is denied, a retransmission of the
    // same denied command gets the same answer.
    let a = r.cmd(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [0.0, NAN, NAN, NAN, NAN, NAN, NAN],
    );
    assert_eq!(a.result, MavResult::MAV_RESULT_DENIED);
    let a = r.cmd(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [0.0, NAN, NAN, NAN, NAN, NAN, NAN],
    );
    assert_eq!(a.result, MavResult::MAV_RESULT_DENIED);
    // Unknown command of the dialect: UNSUPPORTED.
    let a = r.cmd(
        MavCmd::MAV_CMD_DO_VTOL_TRANSITION,
        [4.0, NAN, NAN, NAN, NAN, NAN, NAN],
    );
    assert_eq!(a.result, MavResult::MAV_RESULT_UNSUPPORTED);
    // Kill (21196) disarms in the air.
    let a = r.cmd(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [0.0, 21196.0, NAN, NAN, NAN, NAN, NAN],
    );
    assert_eq!(a.result, MavResult::MAV_RESULT_ACCEPTED);
    assert!(!r.world.agents[0].armed());
}

#[test]
fn messages_for_other_systems_are_ignored() {
    let mut r = rig(Flavor::Px4);
    let out = r.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 1.0,
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        target_system: 2,
        target_component: 1,
        ..COMMAND_LONG_DATA::default()
    }));
    assert!(out.is_empty());
    assert!(!r.world.agents[0].armed());
    assert_eq!(r.ep.stats.not_for_us, 1);
}

#[test]
fn px4_offboard_needs_a_setpoint_stream_and_nan_setpoints_are_rejected() {
    let mut r = rig(Flavor::Px4);
    let a = r.cmd(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [1.0, 6.0, 0.0, NAN, NAN, NAN, NAN],
    );
    assert_eq!(a.result, MavResult::MAV_RESULT_TEMPORARILY_REJECTED);
    let sp = |x: f32| {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            x,
            y: 0.0,
            z: -3.0,
            type_mask: PositionTargetTypemask::from_bits_truncate(2552),
            target_system: 1,
            target_component: 1,
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            ..SET_POSITION_TARGET_LOCAL_NED_DATA::default()
        })
    };
    r.send(sp(f32::NAN));
    assert_eq!(r.ep.stats.rejected_setpoints, 1);
    let a = r.cmd(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [1.0, 6.0, 0.0, NAN, NAN, NAN, NAN],
    );
    assert_eq!(
        a.result,
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        "a NaN setpoint does not count"
    );
    r.send(sp(2.0));
    let a = r.cmd(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [129.0, 6.0, 0.0, NAN, NAN, NAN, NAN],
    );
    assert_eq!(a.result, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(r.world.agents[0].mode(), FlightMode::Guided);
    // Unknown PX4 main mode: DENIED.
    let a = r.cmd(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [1.0, 12.0, 0.0, NAN, NAN, NAN, NAN],
    );
    assert_eq!(a.result, MavResult::MAV_RESULT_DENIED);
}

fn param_values(out: &[MavMessage]) -> Vec<PARAM_VALUE_DATA> {
    out.iter()
        .filter_map(|m| match m {
            MavMessage::PARAM_VALUE(p) => Some(p.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn parameters_list_read_by_index_set_and_errors() {
    for flavor in [Flavor::Px4, Flavor::Ardupilot] {
        let mut r = rig(flavor);
        let all = param_values(&r.param_list());
        assert!(all.len() > 40);
        assert!(all.iter().all(|p| p.param_count as usize == all.len()));
        let mut idx: Vec<u16> = all.iter().map(|p| p.param_index).collect();
        idx.dedup();
        assert_eq!(idx.len(), all.len(), "unique indices");
        // Read by index.
        let one = param_values(
            &r.send(MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: 3,
                target_system: 1,
                target_component: 0,
                param_id: "".into(),
            })),
        );
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].param_id, all[3].param_id);
        // Unknown name: PARAM_ERROR.
        let out = r.send(MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: "NO_SUCH_PARAM".into(),
        }));
        assert!(matches!(out[0], MavMessage::PARAM_ERROR(_)), "{out:?}");
        // Set a gain: echoed with the same name, type and value, and in force.
        let out = r.send(MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 1.5,
            target_system: 1,
            target_component: 1,
            param_id: "MC_POS_P".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }));
        let echo = param_values(&out)[0].clone();
        assert_eq!(echo.param_id.to_str().unwrap(), "MC_POS_P");
        assert_eq!(echo.param_value, 1.5);
        assert_eq!(echo.param_type, MavParamType::MAV_PARAM_TYPE_REAL32);
        let gains = r.world.agents[0].multirotor().unwrap().ctrl.gains;
        assert_eq!(gains.pos_p, 1.5);
        // A negative mass is refused: the echo carries the old value.
        let out = r.send(MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: -2.0,
            target_system: 1,
            target_component: 1,
            param_id: "MASS_KG".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }));
        assert!((param_values(&out)[0].param_value - 2.064).abs() < 1e-6);
        // The identity parameter, an integer, by flavor.
        let (name, kind) = match flavor {
            Flavor::Px4 => ("MAV_SYS_ID", MavParamType::MAV_PARAM_TYPE_INT32),
            Flavor::Ardupilot => ("SYSID_THISMAV", MavParamType::MAV_PARAM_TYPE_INT16),
        };
        let id = all
            .iter()
            .find(|p| p.param_id.to_str().unwrap() == name)
            .expect(name);
        assert_eq!(id.param_type, kind);
        match flavor {
            // Bytewise: the int32 bits sit in the float.
            Flavor::Px4 => assert_eq!(id.param_value.to_bits(), 1),
            // C-cast.
            Flavor::Ardupilot => assert_eq!(id.param_value, 1.0),
        }
    }
}

#[test]
fn mavftp_is_nakked() {
    let mut r = rig(Flavor::Ardupilot);
    let mut payload = [0u8; 251];
    payload[0] = 7; // seq
    payload[3] = 4; // OpenFileRO
    let out = r.send(MavMessage::FILE_TRANSFER_PROTOCOL(
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 1,
            payload,
        },
    ));
    let MavMessage::FILE_TRANSFER_PROTOCOL(f) = &out[0] else {
        panic!("{out:?}")
    };
    assert_eq!(f.payload[0], 8);
    assert_eq!(f.payload[3], 129);
    assert_eq!(f.payload[5], 4);
    assert_eq!(f.payload[12], 10);
}

#[test]
fn heartbeat_shows_mode_and_arming() {
    let mut r = rig(Flavor::Px4);
    let hb = |r: &Rig| match r.ep.heartbeat(&r.world.agents[0]) {
        MavMessage::HEARTBEAT(h) => h,
        _ => unreachable!(),
    };
    let h = hb(&r);
    assert_eq!(h.mavtype, MavType::MAV_TYPE_QUADROTOR);
    assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
    assert!(
        h.base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    );
    assert!(
        !h.base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
    );
    assert_eq!(h.system_status, MavState::MAV_STATE_STANDBY);
    r.cmd(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, NAN, NAN, NAN, NAN, NAN, NAN],
    );
    let h = hb(&r);
    assert!(
        h.base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
    );
    assert_eq!(h.system_status, MavState::MAV_STATE_ACTIVE);
    assert_eq!(h.custom_mode, 50_593_792, "AUTO.LOITER");
    // A heartbeat goes out right after the arming change.
    let mut out = Vec::new();
    r.ep.tick(&mut r.world.agents[0], &mut out);
    assert!(
        out.iter()
            .any(|(_, m)| matches!(m, MavMessage::HEARTBEAT(_)))
    );
}

#[test]
fn every_kind_exposes_its_params_file_as_parameters() {
    for (fleet, name, value) in [
        ("plane:1", "AER_C_L0", 0.25f32),
        ("rover:1", "CHA_SPEED_MAX", 12.0),
        ("boat:1", "CON_CRUISE_SPEED", 1.5),
    ] {
        let world = world_of(&[fleet]);
        let ep = Endpoint::new(&world.agents[0], SystemId::MIN, Flavor::Px4, *world.frame());
        let mut r = Rig { world, ep };
        let all = param_values(&r.param_list());
        assert!(all.len() > 20, "{fleet}: {} parameters", all.len());
        let names: Vec<String> = all
            .iter()
            .map(|p| p.param_id.to_str().unwrap().to_string())
            .collect();
        assert!(names.iter().all(|n| n.len() <= 16));
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "{fleet}: unique names");
        assert!(
            names.iter().any(|n| n == name),
            "{fleet}: {name} in {names:?}"
        );
        let out = r.send(MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }));
        let echo = param_values(&out)[0].clone();
        assert_eq!(echo.param_id.to_str().unwrap(), name);
        assert!(
            (echo.param_value - value).abs() < 1e-6,
            "{fleet}: echo {}",
            echo.param_value
        );
        let now = r.world.agents[0]
            .airframe_params()
            .into_iter()
            .find(|(n, _, _)| n == name)
            .unwrap()
            .2;
        assert!(
            (now - f64::from(value)).abs() < 1e-6,
            "{fleet}: in force {now}"
        );
    }
}

fn ardupilot_rig() -> Rig {
    let text = "[[fleet]]\nparams = \"quad\"\nflavor = \"ardupilot\"\n";
    let world = mavswarm::scenario::Scenario::parse(std::path::Path::new("./ap.toml"), text, &[])
        .unwrap()
        .build_world();
    let ep = Endpoint::new(
        &world.agents[0],
        SystemId::MIN,
        Flavor::Ardupilot,
        *world.frame(),
    );
    Rig { world, ep }
}

fn mission_item_int(
    seq: u16,
    command: MavCmd,
    mission_type: MavMissionType,
    current: u8,
    lat_lon_alt: (i32, i32, f32),
) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: 20.0,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x: lat_lon_alt.0,
        y: lat_lon_alt.1,
        z: lat_lon_alt.2,
        seq,
        command,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        current,
        autocontinue: 1,
        mission_type,
    })
}

#[test]
fn ardupilot_guided_goto_by_mission_item_current_2() {
    let mut r = ardupilot_rig();
    assert_eq!(r.world.agents[0].mode(), FlightMode::Stabilized);
    let p = [0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(
        r.cmd(MavCmd::MAV_CMD_DO_SET_MODE, p).result,
        MavResult::MAV_RESULT_ACCEPTED
    );
    let arm = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(
        r.cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, arm).result,
        MavResult::MAV_RESULT_ACCEPTED
    );
    let takeoff = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0];
    assert_eq!(
        r.cmd(MavCmd::MAV_CMD_NAV_TAKEOFF, takeoff).result,
        MavResult::MAV_RESULT_ACCEPTED
    );
    r.run(15.0);
    assert_eq!(r.world.agents[0].mode(), FlightMode::Guided);
    // A point about 20 m north-east of home, 12 m up.
    let home = r.world.frame().origin();
    let goal = mavswarm::env::geodesy::GeoPoint {
        lat_deg: home.lat_deg + 15.0 / 111_200.0,
        lon_deg: home.lon_deg + 12.0 / (111_200.0 * home.lat_deg.to_radians().cos()),
        alt_msl_m: home.alt_msl_m,
    };
    let out = r.send(mission_item_int(
        0,
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavMissionType::MAV_MISSION_TYPE_MISSION,
        2,
        (
            (goal.lat_deg * 1e7).round() as i32,
            (goal.lon_deg * 1e7).round() as i32,
            12.0,
        ),
    ));
    match out.as_slice() {
        [MavMessage::MISSION_ACK(a)] => {
            assert_eq!(a.mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
        }
        other => panic!("{other:?}"),
    }
    r.run(25.0);
    let target = r.world.frame().to_ned(&goal);
    let p = r.world.agents[0].pos_ned_m();
    let err = ((p.x - target.x).powi(2) + (p.y - target.y).powi(2) + (p.z + 12.0).powi(2)).sqrt();
    assert!(err < 1.0, "at {p}, goal {target} (error {err:.2} m)");
    assert_eq!(r.world.agents[0].mode(), FlightMode::Guided);
    // Takeoff while airborne: refused as ArduPilot does.
    assert_eq!(
        r.cmd(MavCmd::MAV_CMD_NAV_TAKEOFF, takeoff).result,
        MavResult::MAV_RESULT_FAILED
    );
    // Outside GUIDED a go-to is refused.
    r.cmd(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [0.0; 7]);
    let out = r.send(mission_item_int(
        0,
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavMissionType::MAV_MISSION_TYPE_MISSION,
        2,
        (473_977_420, 85_455_940, 12.0),
    ));
    assert!(
        matches!(out.as_slice(), [MavMessage::MISSION_ACK(a)] if a.mavtype == MavMissionResult::MAV_MISSION_ERROR),
        "{out:?}"
    );
}

mod receive_task;
mod signing_config;
mod telemetry;
