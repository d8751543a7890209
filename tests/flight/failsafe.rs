//! The data-link (GCS heartbeat) loss failsafe: PX4 NAV_DLL_ACT /
//! COM_DL_LOSS_T, ArduPilot FS_GCS_ENABLE / FS_GCS_TIMEOUT. Timed in
//! simulated time scaled by the run's speed; driven tick by tick here (and
//! through the runner for the paused clock), so no assertion depends on
//! the wall clock.

use mavswarm::link::ids::{LinkIndex, SystemId};
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use mavswarm::link::dialect::*;
use mavswarm::link::{Endpoint, Flavor};
use mavswarm::scenario::Scenario;
use mavswarm::sim::clock::ManualClock;
use mavswarm::sim::{Control, RunOptions, Runner};
use mavswarm::vehicle::{Command, Event, FailsafeAction, FlightMode};
use mavswarm::world::World;

use crate::common;
use common::params::{GCS, set};
use common::{run_for, ticks};

/// One vehicle of `params`, spawned `alt_m` up (armed and holding when
/// above the ground), with the failsafe set to `action` after `timeout_s`.
fn world(params: &str, flavor: &str, alt_m: f64, action: &str, timeout_s: f64) -> World {
    let text = format!(
        "[spawn]\nstart_alt_m = {alt_m}\n[[fleet]]\nparams = \"{params}\"\nflavor = \"{flavor}\"\n\
         datalink_loss_action = \"{action}\"\ndatalink_loss_timeout_s = {timeout_s}\n"
    );
    Scenario::from_text(Path::new("failsafe.toml"), &text)
        .expect("valid scenario")
        .build_world()
}

/// Runs `seconds`, with a GCS heartbeat every `period_s` (the first now).
fn run_heartbeating(w: &mut World, seconds: f64, period_s: f64) {
    let every = ticks(w, period_s).max(1);
    for k in 0..ticks(w, seconds) {
        if k % every == 0 {
            w.agents[0].note_gcs_heartbeat();
        }
        w.step();
    }
}

fn datalink_events(w: &mut World) -> Vec<Event> {
    w.agents[0]
        .drain_events()
        .filter(|e| {
            matches!(
                e,
                Event::DatalinkLost | Event::DatalinkFailsafe(_) | Event::DatalinkRegained
            )
        })
        .collect()
}

#[test]
fn trips_after_exactly_the_timeout_of_simulated_time_and_not_before() {
    let mut w = world("quad", "px4", 10.0, "return", 5.0);
    assert!(w.agents[0].armed());
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
    run_heartbeating(&mut w, 30.0, 1.0);
    w.agents[0].note_gcs_heartbeat();
    w.agents[0].drain_events().for_each(drop);
    let n = ticks(&w, 5.0);
    for _ in 0..n - 1 {
        w.step();
    }
    assert!(!w.agents[0].datalink_lost(), "lost one tick early");
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
    assert!(datalink_events(&mut w).is_empty());
    w.step();
    assert!(w.agents[0].datalink_lost(), "not lost after exactly 5 s");
    assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
    assert_eq!(
        datalink_events(&mut w),
        [
            Event::DatalinkLost,
            Event::DatalinkFailsafe(FlightMode::ReturnToLaunch)
        ]
    );

    // Still lost: no second trip. The user takes over with Hold, and the
    // failsafe leaves it alone until the link is regained and lost again.
    run_for(&mut w, 10.0);
    assert!(datalink_events(&mut w).is_empty());
    assert_eq!(
        w.agents[0].command(Command::SetMode(FlightMode::Hold)),
        mavswarm::vehicle::Outcome::Accepted
    );
    run_for(&mut w, 30.0);
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
    assert!(datalink_events(&mut w).is_empty());

    // Regained: announced, the mode stays.
    w.agents[0].note_gcs_heartbeat();
    assert!(!w.agents[0].datalink_lost());
    assert_eq!(datalink_events(&mut w), [Event::DatalinkRegained]);
    run_heartbeating(&mut w, 20.0, 1.0);
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
    assert!(datalink_events(&mut w).is_empty());

    // Lost again: trips again.
    run_for(&mut w, 5.0);
    assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
    assert_eq!(
        datalink_events(&mut w),
        [
            Event::DatalinkLost,
            Event::DatalinkFailsafe(FlightMode::ReturnToLaunch)
        ]
    );
}

#[test]
fn disabled_by_default() {
    for flavor in ["px4", "ardupilot"] {
        let text = format!(
            "[spawn]\nstart_alt_m = 10\n[[fleet]]\nparams = \"quad\"\nflavor = \"{flavor}\"\n"
        );
        let mut w = Scenario::from_text(Path::new("default.toml"), &text)
            .unwrap()
            .build_world();
        assert_eq!(
            w.agents[0].config().datalink_loss_action,
            FailsafeAction::Disabled
        );
        w.agents[0].note_gcs_heartbeat();
        run_for(&mut w, 120.0);
        assert_eq!(w.agents[0].mode(), FlightMode::Hold, "{flavor}");
        assert!(!w.agents[0].datalink_lost());
        assert!(datalink_events(&mut w).is_empty());
    }
}

#[test]
fn the_timer_starts_with_the_first_gcs_heartbeat() {
    let mut w = world("quad", "px4", 10.0, "return", 5.0);
    run_for(&mut w, 60.0);
    assert_eq!(
        w.agents[0].mode(),
        FlightMode::Hold,
        "tripped without a GCS ever seen"
    );
    assert!(datalink_events(&mut w).is_empty());
    w.agents[0].note_gcs_heartbeat();
    run_for(&mut w, 5.0);
    assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
}

#[test]
fn scaled_by_the_speed_factor_so_1_hz_wall_heartbeats_keep_an_accelerated_run_up() {
    let mut w = world("quad", "px4", 10.0, "land", 5.0);
    // --speed 10: a client heartbeating at 1 Hz wall time sends one every
    // 10 s of simulated time, and 5 s of COM_DL_LOSS_T are 50 s simulated.
    w.agents[0].set_input_time_scale(10.0);
    run_heartbeating(&mut w, 120.0, 10.0);
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
    w.agents[0].note_gcs_heartbeat();
    w.agents[0].drain_events().for_each(drop);
    let n = ticks(&w, 50.0);
    for _ in 0..n - 1 {
        w.step();
    }
    assert!(!w.agents[0].datalink_lost());
    w.step();
    assert!(w.agents[0].datalink_lost());
    assert_eq!(w.agents[0].mode(), FlightMode::Land);
    // The parameter keeps its value; only the count is scaled.
    assert_eq!(w.agents[0].config().datalink_loss_timeout_s, 5.0);
}

#[test]
fn a_landed_or_disarmed_vehicle_is_left_alone() {
    // Armed on the ground (no takeoff): the link is declared lost, nothing
    // else happens.
    let mut w = world("quad", "px4", 0.0, "return", 2.0);
    w.agents[0].config_mut().disarm_preflight_s = 0.0;
    assert_eq!(
        w.agents[0].command(Command::Arm),
        mavswarm::vehicle::Outcome::Accepted
    );
    w.agents[0].note_gcs_heartbeat();
    w.agents[0].drain_events().for_each(drop);
    run_for(&mut w, 20.0);
    assert!(w.agents[0].armed());
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
    assert_eq!(datalink_events(&mut w), [Event::DatalinkLost]);
    // Disarmed on the ground: the same.
    let mut w = world("quad", "ardupilot", 0.0, "land", 2.0);
    w.agents[0].note_gcs_heartbeat();
    run_for(&mut w, 20.0);
    assert!(!w.agents[0].armed());
    // ArduCopter's start mode, STABILIZE.
    assert_eq!(w.agents[0].mode(), FlightMode::Stabilized);
}

#[test]
fn a_safer_mode_is_kept_and_ground_vehicles_return() {
    // Landing already: Return does not interrupt it.
    let mut w = world("quad", "px4", 20.0, "return", 2.0);
    w.agents[0].command(Command::Land);
    w.agents[0].note_gcs_heartbeat();
    w.agents[0].drain_events().for_each(drop);
    run_for(&mut w, 2.0);
    assert_eq!(w.agents[0].mode(), FlightMode::Land);
    assert_eq!(datalink_events(&mut w), [Event::DatalinkLost]);
    // A rover (always on the ground) fails safe when armed.
    let mut w = world("rover", "ardupilot", 0.0, "return", 5.0);
    w.agents[0].command(Command::Arm);
    w.agents[0].note_gcs_heartbeat();
    run_for(&mut w, 5.0);
    assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
}

#[test]
fn scenario_keys_are_checked() {
    let bad = |text: &str| {
        Scenario::from_text(Path::new("bad.toml"), text)
            .unwrap_err()
            .to_string()
    };
    let e = bad("[[fleet]]\nparams = \"rover\"\ndatalink_loss_action = \"land\"\n");
    assert!(e.contains("fleet[0].datalink_loss_action"), "{e}");
    let e = bad("[[fleet]]\nparams = \"quad\"\ndatalink_loss_action = \"terminate\"\n");
    assert!(e.contains("datalink_loss_action"), "{e}");
    let e = bad("[[fleet]]\nparams = \"quad\"\ndatalink_loss_timeout_s = -1\n");
    assert!(e.contains("fleet[0].datalink_loss_timeout_s"), "{e}");
    // Flavor defaults: PX4 10 s, ArduPilot 5 s.
    let s = Scenario::from_text(
        Path::new("ok.toml"),
        "[[fleet]]\nparams = \"quad\"\n[[fleet]]\nparams = \"quad\"\nflavor = \"ardupilot\"\n\
         [[fleet]]\nparams = \"plane\"\ndatalink_loss_action = \"rtl\"\n",
    )
    .unwrap();
    let t: Vec<f64> = s
        .vehicles
        .iter()
        .map(|v| v.agent.datalink_loss_timeout_s)
        .collect();
    assert_eq!(t, [10.0, 5.0, 10.0]);
    assert_eq!(
        s.vehicles[2].agent.datalink_loss_action,
        FailsafeAction::ReturnToLaunch
    );
}

#[test]
fn parameters_per_flavor() {
    const INT32: MavParamType = MavParamType::MAV_PARAM_TYPE_INT32;
    const INT8: MavParamType = MavParamType::MAV_PARAM_TYPE_INT8;
    const REAL: MavParamType = MavParamType::MAV_PARAM_TYPE_REAL32;
    let mut w = world("quad", "px4", 0.0, "disabled", 10.0);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    assert_eq!(set(&mut ep, &mut w, "COM_DL_LOSS_T", 5.0, INT32), 5.0);
    assert_eq!(
        set(&mut ep, &mut w, "COM_DL_LOSS_T", -1.0, INT32),
        5.0,
        "refused"
    );
    assert_eq!(
        set(&mut ep, &mut w, "COM_DL_LOSS_T", 0.0, INT32),
        5.0,
        "refused"
    );
    for (code, action) in [
        (1.0, FailsafeAction::Hold),
        (3.0, FailsafeAction::Land),
        (0.0, FailsafeAction::Disabled),
        (2.0, FailsafeAction::ReturnToLaunch),
    ] {
        assert_eq!(set(&mut ep, &mut w, "NAV_DLL_ACT", code, INT32), code);
        assert_eq!(w.agents[0].config().datalink_loss_action, action);
    }
    // Terminate, disarm and undefined values are refused: the echo keeps 2.
    for bad in [5.0, 6.0, 4.0, -1.0, 100.0] {
        assert_eq!(
            set(&mut ep, &mut w, "NAV_DLL_ACT", bad, INT32),
            2.0,
            "{bad}"
        );
    }
    assert_eq!(
        w.agents[0].config().datalink_loss_action,
        FailsafeAction::ReturnToLaunch
    );
    // The offboard timeout parameter reads its own value at any speed.
    w.agents[0].set_input_time_scale(10.0);
    assert_eq!(set(&mut ep, &mut w, "COM_OF_LOSS_T", 1.0, REAL), 1.0);
    assert_eq!(w.agents[0].config().setpoint_timeout_s, 1.0);

    let mut w = world("quad", "ardupilot", 0.0, "disabled", 5.0);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Ardupilot, *w.frame());
    assert_eq!(set(&mut ep, &mut w, "FS_GCS_TIMEOUT", 3.0, REAL), 3.0);
    assert_eq!(set(&mut ep, &mut w, "FS_GCS_ENABLE", 5.0, INT8), 5.0);
    assert_eq!(
        w.agents[0].config().datalink_loss_action,
        FailsafeAction::Land
    );
    assert_eq!(set(&mut ep, &mut w, "FS_GCS_ENABLE", 1.0, INT8), 1.0);
    // SmartRTL (3, 4), continue in auto (2), DO_LAND_START (6): refused.
    for bad in [2.0, 3.0, 4.0, 6.0] {
        assert_eq!(
            set(&mut ep, &mut w, "FS_GCS_ENABLE", bad, INT8),
            1.0,
            "{bad}"
        );
    }

    // A rover cannot land: Land is refused, Return taken.
    let mut w = world("rover", "px4", 0.0, "disabled", 10.0);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    assert_eq!(set(&mut ep, &mut w, "NAV_DLL_ACT", 3.0, INT32), 0.0);
    assert_eq!(set(&mut ep, &mut w, "NAV_DLL_ACT", 2.0, INT32), 2.0);
}

fn heartbeat(mavtype: MavType) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn texts(out: &[(mavswarm::link::LinkSel, MavMessage)]) -> Vec<(MavSeverity, String)> {
    out.iter()
        .filter_map(|(_, m)| match m {
            MavMessage::STATUSTEXT(t) => Some((
                t.severity,
                String::from_utf8_lossy(&t.text.to_vec())
                    .trim_end_matches('\0')
                    .to_string(),
            )),
            _ => None,
        })
        .collect()
}

#[test]
fn gcs_heartbeats_on_either_link_keep_it_up_and_the_endpoint_announces_loss() {
    for (flavor, name, lost, regained, rtl) in [
        (
            "px4",
            Flavor::Px4,
            "Data link lost",
            "Data link regained",
            0x0504_0000u32,
        ),
        (
            "ardupilot",
            Flavor::Ardupilot,
            "GCS Failsafe: data link lost",
            "GCS Failsafe Cleared: data link regained",
            6,
        ),
    ] {
        let mut w = world("quad", flavor, 10.0, "return", 5.0);
        let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, name, *w.frame());
        let mut out = Vec::new();
        // Another vehicle's heartbeat does not count as a GCS.
        ep.handle(
            &mut w.agents[0],
            &GCS,
            &heartbeat(MavType::MAV_TYPE_QUADROTOR),
            LinkIndex::GCS,
            &mut out,
        );
        run_for(&mut w, 30.0);
        assert_eq!(w.agents[0].mode(), FlightMode::Hold);
        // GCS heartbeats alternate between the GCS and the API link.
        for k in 0..20 {
            ep.handle(
                &mut w.agents[0],
                &GCS,
                &heartbeat(MavType::MAV_TYPE_GCS),
                LinkIndex::ALL[k % 2],
                &mut out,
            );
            run_for(&mut w, 4.0);
        }
        assert_eq!(w.agents[0].mode(), FlightMode::Hold, "{flavor}");
        out.clear();
        ep.tick(&mut w.agents[0], &mut out);
        run_for(&mut w, 1.0);
        out.clear();
        ep.tick(&mut w.agents[0], &mut out);
        let t = texts(&out);
        assert!(t.iter().any(|(_, s)| s == lost), "{flavor}: {t:?}");
        let hb = out.iter().find_map(|(_, m)| match m {
            MavMessage::HEARTBEAT(h) => Some(h.custom_mode),
            _ => None,
        });
        assert_eq!(hb, Some(rtl), "{flavor}: a HEARTBEAT shows RTL at once");
        out.clear();
        ep.handle(
            &mut w.agents[0],
            &GCS,
            &heartbeat(MavType::MAV_TYPE_GCS),
            LinkIndex::API,
            &mut out,
        );
        ep.tick(&mut w.agents[0], &mut out);
        let t = texts(&out);
        assert!(t.iter().any(|(_, s)| s == regained), "{flavor}: {t:?}");
        assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_paused_clock_never_trips_it() {
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let any = SocketAddr::from(([127, 0, 0, 1], 0));
    let mut s = Scenario::from_text(
        Path::new("paused.toml"),
        "[spawn]\nstart_alt_m = 10\n[[fleet]]\nparams = \"quad\"\n\
         datalink_loss_action = \"return\"\ndatalink_loss_timeout_s = 0.5\n",
    )
    .unwrap();
    for v in &mut s.vehicles {
        v.gcs.local = any;
        v.api.local = any;
        v.gcs.remote = sink.local_addr().unwrap();
        v.api.remote = sink.local_addr().unwrap();
    }
    let mut runner = Runner::bind(&s).expect("bind");
    // The runner's wall clock moves only when the test advances it.
    let wall = ManualClock::new();
    runner.set_clock(Arc::new(wall.clone()));
    let c = runner.control();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let run = tokio::spawn(runner.run(RunOptions::default(), async {
        let _ = stop_rx.await;
    }));
    c.call(Control::Pause).await.unwrap();
    // The GCS link's OS-chosen port, as the runner reports it.
    let gcs_local: SocketAddr = c.call(Control::Vehicles).await.unwrap()[0]
        .info
        .gcs_local
        .parse()
        .unwrap();
    // One GCS heartbeat, then silence while paused, far beyond 0.5 s.
    let client = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut buf = Vec::new();
    mavswarm::link::codec::encode(&mut buf, 255, 190, 0, &heartbeat(MavType::MAV_TYPE_GCS));
    client.send_to(&buf, gcs_local).unwrap();
    // The vehicle learnt the client as a peer (so it handled the heartbeat)
    // once its paused 1 Hz HEARTBEAT arrives there: one per second of the
    // injected clock.
    client
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let mut rx = [0u8; 2048];
    let mut answered = false;
    for _ in 0..50 {
        wall.advance(Duration::from_secs(1));
        if client.recv_from(&mut rx).is_ok() {
            answered = true;
            break;
        }
    }
    assert!(answered, "no answer from the vehicle");
    // 1.5 s more of paused wall time, with no real sleep: the runner gets a
    // few of its 10 ms polls to look at the advanced clock.
    wall.advance(Duration::from_millis(1500));
    tokio::time::sleep(Duration::from_millis(50)).await;
    let v = &c.call(Control::Vehicles).await.unwrap()[0];
    assert_eq!(v.mode, "hold", "tripped while paused");
    // Running again, the silence trips it within simulated time.
    c.call(Control::Resume).await.unwrap();
    let mut mode = String::new();
    for _ in 0..200 {
        wall.advance(Duration::from_millis(100));
        tokio::time::sleep(Duration::from_millis(20)).await;
        mode = c.call(Control::Vehicles).await.unwrap()[0].mode.clone();
        if mode != "hold" {
            break;
        }
    }
    assert_eq!(mode, "returntolaunch");
    stop_tx.send(()).unwrap();
    run.await.unwrap();
}
