//! The MAVLink endpoint driven message by message, without sockets:
//! commands and their ACKs, target filtering, setpoints, parameters, MAVFTP.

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

/// `[link.signing]`: keys inline or from a file, and errors naming the key.
mod signing_config {
    use mavswarm::link::signing::SigningKey;
    use mavswarm::scenario::Scenario;
    use std::path::Path;

    const FLEET: &str = "[[fleet]]\nparams = \"quad\"\n";

    fn parse(dir: &Path, link: &str) -> Result<Scenario, mavswarm::config::ConfigError> {
        Scenario::from_text(&dir.join("s.toml"), &format!("{FLEET}\n{link}"))
    }

    #[test]
    fn inline_key_file_key_and_defaults() {
        let dir = std::env::temp_dir().join(format!("mavswarm-signing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let hex = "0a".repeat(32);
        let s = parse(&dir, "").unwrap();
        assert_eq!(s.link.signing.key, None);
        assert!(s.link.security_warnings().is_empty());
        let s = parse(&dir, &format!("[link.signing]\nkey = \"{hex}\"\n")).unwrap();
        assert_eq!(s.link.signing.key, Some(SigningKey::new([10; 32])));
        assert!(s.link.signing.require, "require defaults to true");
        std::fs::write(dir.join("k.hex"), format!("{hex}\n")).unwrap();
        std::fs::write(dir.join("k.bin"), [7u8; 32]).unwrap();
        let s = parse(
            &dir,
            "[link.signing]\nkey_file = \"k.hex\"\nrequire = false\n",
        )
        .unwrap();
        assert_eq!(s.link.signing.key, Some(SigningKey::new([10; 32])));
        assert!(!s.link.signing.require);
        let s = parse(&dir, "[link.signing]\nkey_file = \"k.bin\"\n").unwrap();
        assert_eq!(s.link.signing.key, Some(SigningKey::new([7; 32])));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_keys_name_file_and_key() {
        let dir = Path::new("/nonexistent-mavswarm");
        let err = |link: &str| parse(dir, link).unwrap_err().to_string();
        let e = err("[link.signing]\nkey = \"abc\"\n");
        assert!(
            e.contains("s.toml") && e.contains("link.signing.key") && e.contains("64"),
            "{e}"
        );
        let e = err(&format!("[link.signing]\nkey = \"{}\"\n", "00".repeat(32)));
        assert!(
            e.contains("link.signing.key") && e.contains("all-zero"),
            "{e}"
        );
        let e = err("[link.signing]\nrequire = true\n");
        assert!(
            e.contains("link.signing.key") && e.contains("exactly one"),
            "{e}"
        );
        let e = err("[link.signing]\nkey_file = \"missing.key\"\n");
        assert!(
            e.contains("link.signing.key_file") && e.contains("missing.key"),
            "{e}"
        );
        let e = err("[link.signing]\nkeys = \"x\"\n");
        assert!(e.contains("keys"), "{e}");
    }

    #[test]
    fn per_vehicle_overrides() {
        let dir = Path::new(".");
        let fleet = "[[fleet]]\nparams = \"quad\"\ncount = 2\n";
        let parse =
            |link: &str| Scenario::from_text(&dir.join("s.toml"), &format!("{fleet}\n{link}"));
        let (a, b) = ("11".repeat(32), "22".repeat(32));
        let s = parse(&format!(
            "[link.signing]\nkey = \"{a}\"\n[[link.signing.vehicle]]\nindex = 1\nkey = \"{b}\"\nrequire = false\n"
        ))
        .unwrap();
        assert_eq!(s.link.signing_for(0).key, Some(SigningKey::new([0x11; 32])));
        assert!(s.link.signing_for(0).require);
        assert_eq!(s.link.signing_for(1).key, Some(SigningKey::new([0x22; 32])));
        assert!(!s.link.signing_for(1).require);
        // Spawned vehicles (index past the scenario fleet) get the fleet's.
        assert_eq!(s.link.signing_for(7), s.link.signing);
        // Only one vehicle signed: no fleet key needed.
        let s = parse(&format!(
            "[link.signing]\n[[link.signing.vehicle]]\nindex = 0\nkey = \"{b}\"\n"
        ))
        .unwrap();
        assert_eq!(s.link.signing_for(1).key, None);
        assert!(s.link.signing_for(0).require);
        let err = |link: &str| parse(link).unwrap_err().to_string();
        let e = err(&format!(
            "[link.signing]\n[[link.signing.vehicle]]\nindex = 2\nkey = \"{b}\"\n"
        ));
        assert!(
            e.contains("link.signing.vehicle[0].index") && e.contains("below 2"),
            "{e}"
        );
        let e = err("[link.signing]\n[[link.signing.vehicle]]\nindex = 0\n");
        assert!(e.contains("link.signing.vehicle[0].key"), "{e}");
        let e = err(&format!(
            "[link.signing]\nkey = \"{a}\"\n[[link.signing.vehicle]]\nindex = 0\n[[link.signing.vehicle]]\nindex = 0\n"
        ));
        assert!(e.contains("link.signing.vehicle[1].index"), "{e}");
    }

    #[test]
    fn an_open_bind_without_required_signing_warns() {
        let dir = Path::new(".");
        let open = "[link]\nbind = \"0.0.0.0\"\n";
        let s = parse(dir, open).unwrap();
        assert_eq!(s.link.security_warnings().len(), 1);
        let s = parse(
            dir,
            &format!("{open}[link.signing]\nkey = \"{}\"\n", "11".repeat(32)),
        )
        .unwrap();
        assert!(s.link.security_warnings().is_empty());
        let s = parse(
            dir,
            &format!(
                "{open}[link.signing]\nkey = \"{}\"\nrequire = false\n",
                "11".repeat(32)
            ),
        )
        .unwrap();
        assert_eq!(s.link.security_warnings().len(), 1);
    }
}

/// A link's receive task on a real loopback socket: the inbound budget and
/// the signature check drop and count before anything reaches the runner.
mod receive_task {
    use std::net::SocketAddr;
    use std::sync::atomic::Ordering;
    use std::time::Duration;

    use mavlink::MavHeader;
    use mavswarm::link::dialect::*;
    use mavswarm::link::ids::{LinkIndex, SystemId};
    use mavswarm::link::signing::{SigningKey, SigningPolicy, VehicleSigning};
    use mavswarm::link::udp::{Inbound, UdpLink};
    use tokio::sync::mpsc;

    fn loopback() -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], 0))
    }

    fn frames(n: usize, signer: &VehicleSigning) -> Vec<u8> {
        let msg = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            target_system: 1,
            target_component: 1,
            ..PARAM_REQUEST_READ_DATA::default()
        });
        let mut buf = Vec::new();
        for k in 0..n {
            let h = MavHeader {
                system_id: 250,
                component_id: 191,
                sequence: k as u8,
            };
            signer.encode_append(LinkIndex::GCS, &mut buf, h, &msg);
        }
        buf
    }

    async fn until(what: &str, mut f: impl FnMut() -> bool) {
        for _ in 0..1000 {
            if f() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("timed out waiting for {what}");
    }

    fn drain(rx: &mut mpsc::Receiver<Inbound>) -> usize {
        let mut n = 0;
        while rx.try_recv().is_ok() {
            n += 1;
        }
        n
    }

    #[tokio::test]
    async fn a_flood_is_cut_to_the_budget_before_decoding() {
        let link = UdpLink::bind(loopback(), SocketAddr::from(([127, 0, 0, 1], 9))).unwrap();
        let (tx, mut rx) = mpsc::channel(100_000);
        let task = link.spawn_receiver(0, LinkIndex::GCS, tx);
        let client = std::net::UdpSocket::bind(loopback()).unwrap();
        let unsigned = VehicleSigning::new(
            SystemId::new(250).expect("a system ID"),
            SigningPolicy::default(),
        );
        let datagram = frames(40, &unsigned);
        for _ in 0..2000 {
            let _ = client.send_to(&datagram, link.local);
        }
        let c = &link.counters;
        until("over-budget drops", || {
            c.rx_over_budget.load(Ordering::Relaxed) > 0
        })
        .await;
        // The burst (1000 frames) got through; far from the 80 000 sent.
        until("the burst", || {
            c.rx_messages.load(Ordering::Relaxed) >= 1000
        })
        .await;
        let passed = drain(&mut rx);
        assert!((1000..40_000).contains(&passed), "{passed} frames passed");
        task.abort();
    }

    #[tokio::test]
    async fn required_signing_drops_unsigned_and_wrong_keys() {
        let key = |b: u8| SigningPolicy {
            key: Some(SigningKey::new([b; 32])),
            require: true,
        };
        let link = UdpLink::bind(loopback(), SocketAddr::from(([127, 0, 0, 1], 9)))
            .unwrap()
            .with_signing(LinkIndex::GCS, VehicleSigning::new(SystemId::MIN, key(1)));
        let (tx, mut rx) = mpsc::channel(1000);
        let task = link.spawn_receiver(0, LinkIndex::GCS, tx);
        let client = std::net::UdpSocket::bind(loopback()).unwrap();
        let plain = VehicleSigning::new(
            SystemId::new(250).expect("a system ID"),
            SigningPolicy::default(),
        );
        let wrong = VehicleSigning::new(SystemId::new(250).expect("a system ID"), key(2));
        let right = VehicleSigning::new(SystemId::new(250).expect("a system ID"), key(1));
        for s in [&plain, &wrong, &right] {
            client.send_to(&frames(3, s), link.local).unwrap();
        }
        let c = &link.counters;
        until("the signed frames", || {
            c.rx_messages.load(Ordering::Relaxed) == 3
        })
        .await;
        assert_eq!(c.rx_unsigned.load(Ordering::Relaxed), 3);
        assert_eq!(c.rx_bad_signature.load(Ordering::Relaxed), 3);
        assert_eq!(drain(&mut rx), 3);
        // A replay of the signed datagram is refused.
        let replay = frames(1, &right);
        client.send_to(&replay, link.local).unwrap();
        client.send_to(&replay, link.local).unwrap();
        until("the replay", || {
            c.rx_bad_signature.load(Ordering::Relaxed) == 4
        })
        .await;
        assert_eq!(c.rx_messages.load(Ordering::Relaxed), 4);
        task.abort();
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

fn sys_status(r: &mut Rig) -> SYS_STATUS_DATA {
    let mut out = Vec::new();
    r.ep.handle(
        &mut r.world.agents[0],
        &GCS,
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 1.0,
            command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
            target_system: 1,
            target_component: 1,
            ..COMMAND_LONG_DATA::default()
        }),
        LinkIndex::GCS,
        &mut out,
    );
    out.into_iter()
        .find_map(|(_, m)| match m {
            MavMessage::SYS_STATUS(s) => Some(s),
            _ => None,
        })
        .expect("SYS_STATUS")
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
fn sys_status_reports_a_geofence_only_with_a_fence_loaded() {
    for flavor in [Flavor::Px4, Flavor::Ardupilot] {
        let mut r = rig(flavor);
        let fence = MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
        let s = sys_status(&mut r);
        assert!(
            !s.onboard_control_sensors_present.contains(fence),
            "{flavor:?}"
        );
        assert!(!s.onboard_control_sensors_enabled.contains(fence));
        // Healthy (not breached) with or without a fence, as ArduPilot
        // reports it: MAVProxy reads a cleared bit as a breach.
        assert!(s.onboard_control_sensors_health.contains(fence));
        let gps = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS;
        assert!(s.onboard_control_sensors_health.contains(gps));
        let t = MavMissionType::MAV_MISSION_TYPE_FENCE;
        r.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 1,
            target_system: 1,
            target_component: 1,
            mission_type: t,
            ..MISSION_COUNT_DATA::default()
        }));
        let out = r.send(mission_item_int(
            0,
            MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
            t,
            0,
            (473_977_420, 85_455_940, 0.0),
        ));
        assert!(
            out.iter().any(|m| matches!(m, MavMessage::MISSION_ACK(a)
                if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)),
            "{out:?}"
        );
        let s = sys_status(&mut r);
        assert!(s.onboard_control_sensors_present.contains(fence));
        assert!(s.onboard_control_sensors_enabled.contains(fence));
        assert!(s.onboard_control_sensors_health.contains(fence));
    }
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

/// The messages a MAV_CMD_REQUEST_MESSAGE for `id` brings.
fn request(r: &mut Rig, id: u32) -> Vec<MavMessage> {
    let mut out = Vec::new();
    r.ep.handle(
        &mut r.world.agents[0],
        &GCS,
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: id as f32,
            command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
            target_system: 1,
            target_component: 1,
            ..COMMAND_LONG_DATA::default()
        }),
        LinkIndex::GCS,
        &mut out,
    );
    out.into_iter().map(|(_, m)| m).collect()
}

#[test]
fn scaled_pressure_wind_and_airspeed_follow_the_air() {
    use mavlink::MessageData;
    use mavswarm::env::atmosphere::Atmosphere;
    use mavswarm::env::wind::WindConfig;
    let world = world_of(&["quad:1"]).with_environment(
        0,
        WindConfig {
            wind_ned_mps: [3.0, 4.0, 0.0],
            ..WindConfig::default()
        },
    );
    let ep = Endpoint::new(&world.agents[0], SystemId::MIN, Flavor::Px4, *world.frame());
    let mut r = Rig { world, ep };
    r.run(1.0);
    // Home is at 488 m MSL: ISA there.
    let isa = Atmosphere::default().at_geometric(488.0);
    let p = request(&mut r, SCALED_PRESSURE_DATA::ID)
        .into_iter()
        .find_map(|m| match m {
            MavMessage::SCALED_PRESSURE(p) => Some(p),
            _ => None,
        })
        .expect("SCALED_PRESSURE");
    assert!(
        (f64::from(p.press_abs) - isa.pressure_pa / 100.0).abs() < 0.05,
        "press_abs {} hPa, ISA {} hPa",
        p.press_abs,
        isa.pressure_pa / 100.0
    );
    assert!((95_000.0..96_000.0).contains(&(f64::from(p.press_abs) * 100.0)));
    assert_eq!(
        i32::from(p.temperature),
        ((isa.temperature_k - 273.15) * 100.0).round() as i32
    );
    let w = request(&mut r, WIND_COV_DATA::ID)
        .into_iter()
        .find_map(|m| match m {
            MavMessage::WIND_COV(w) => Some(w),
            _ => None,
        })
        .expect("WIND_COV");
    assert_eq!((w.wind_x, w.wind_y, w.wind_z), (3.0, 4.0, 0.0));
    // On the ground, still: the airspeed is the wind's 5 m/s.
    assert!((r.world.agents[0].airspeed_mps() - 5.0).abs() < 1e-6);
}

#[test]
fn terrain_check_is_answered_with_the_terrain_height() {
    let mut r = rig(Flavor::Ardupilot);
    r.run(0.5);
    let out = r.send(MavMessage::TERRAIN_CHECK(TERRAIN_CHECK_DATA {
        lat: 473_977_420,
        lon: 85_455_940,
    }));
    let rep = out
        .iter()
        .find_map(|m| match m {
            MavMessage::TERRAIN_REPORT(t) => Some(t.clone()),
            _ => None,
        })
        .expect("TERRAIN_REPORT");
    // No height map: flat ground at home's 488 m; the vehicle is on it.
    assert_eq!((rep.lat, rep.lon), (473_977_420, 85_455_940));
    assert!((rep.terrain_height - 488.0).abs() < 1e-3, "{rep:?}");
    assert!(rep.current_height.abs() < 0.05, "{rep:?}");
    assert_eq!(rep.pending, 0);
}
