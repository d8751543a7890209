//! The runner driven in-process through its control handle: pause, exact
//! steps, speed, spawn, remove, teleport, reset, and the packing of one
//! tick's telemetry into one datagram. Sockets are on 127.0.0.1 with
//! OS-chosen ports; no assertion depends on timing.

use mavswarm::link::ids::SystemId;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use mavswarm::link::codec::decode;
use mavswarm::scenario::Scenario;
use mavswarm::sim::control::ClockState;
use mavswarm::sim::control::{SpawnRequest, TeleportRequest, VehicleRef};
use mavswarm::sim::{Control, ControlError, ControlHandle, RunOptions, Runner};

fn scenario(gcs: SocketAddr, api: SocketAddr) -> Scenario {
    let mut s = Scenario::from_fleet_args(&["quad:2".to_string()], std::path::Path::new("."))
        .expect("built-in fleet");
    let any = SocketAddr::from(([127, 0, 0, 1], 0));
    for v in &mut s.vehicles {
        v.gcs.local = any;
        v.api.local = any;
        v.gcs.remote = gcs;
        v.api.remote = api;
    }
    // A vehicle spawned while running takes ports the OS picks and streams
    // to the sink, not the default plan's (another test's spawn takes
    // those at the same time).
    s.link.first_ports = [0; 3];
    s.link.network_gcs_ports = vec![gcs.port()];
    s
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pause_step_spawn_remove_reset_through_the_control_handle() {
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut runner = Runner::bind(&scenario(
        gcs.local_addr().unwrap(),
        api.local_addr().unwrap(),
    ))
    .expect("bind");
    let announced = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let sink = announced.clone();
    runner.set_announcer(Box::new(move |line| {
        sink.lock().unwrap().push(line.to_string());
    }));
    let c = runner.control();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let run = tokio::spawn(runner.run(RunOptions::default(), async {
        let _ = stop_rx.await;
    }));

    let after = pause_step_and_speed(&c).await;
    spawn_reports_and_announces(&c, &announced).await;
    teleport_moves_and_refuses_below_ground(&c).await;
    remove_drops_and_announces(&c, &announced).await;
    reset_restores_the_scenario_fleet(&c, &announced).await;
    stop_tx.send(()).unwrap();
    let report = run.await.unwrap();
    assert_eq!(report.ticks, after.ticks, "ticks are summed over the reset");
    assert!(report.tx_frames > report.tx_datagrams, "frames are packed");

    one_datagram_holds_several_frames(&gcs);
}

/// The announced lines so far.
fn lines(announced: &Announced) -> Vec<String> {
    announced.lock().unwrap().clone()
}

/// The runner's announcer's lines.
type Announced = std::sync::Arc<std::sync::Mutex<Vec<String>>>;

/// Pause stops the clock, a step runs exactly its ticks, bad steps and
/// speeds are refused; the clock after the step.
async fn pause_step_and_speed(c: &ControlHandle) -> ClockState {
    let paused = c.call(Control::Pause).await.unwrap();
    assert!(paused.paused);
    let before = c.call(Control::Clock).await.unwrap();
    tokio::time::sleep(Duration::from_millis(50)).await;
    assert_eq!(
        c.call(Control::Clock).await.unwrap().ticks,
        before.ticks,
        "paused clock moved"
    );
    let after = c.call(|r| Control::Step(2.0, r)).await.unwrap();
    assert_eq!(after.ticks - before.ticks, 500, "2 s at 250 Hz");
    assert!(matches!(
        c.call(|r| Control::Step(-1.0, r)).await,
        Err(ControlError::BadRequest(_))
    ));
    assert!(matches!(
        c.call(|r| Control::Speed(f64::NAN, r)).await,
        Err(ControlError::BadRequest(_))
    ));
    assert_eq!(c.call(|r| Control::Speed(4.0, r)).await.unwrap().speed, 4.0);
    after
}

/// A spawned vehicle gets the next ID and sysid and bound ports, and is
/// announced in the start-up line's format; an unknown airframe is refused.
async fn spawn_reports_and_announces(c: &ControlHandle, announced: &Announced) {
    let lines = || lines(announced);
    let info = c
        .call(|r| {
            Control::Spawn(
                SpawnRequest {
                    params: "hexa".into(),
                    position_ned_m: Some([1.0, 2.0, -3.0]),
                    yaw_deg: None,
                    flavor: Default::default(),
                    loaded: None,
                },
                r,
            )
        })
        .await
        .unwrap();
    assert_eq!(
        (info.id, info.sysid.get(), info.mav_type.as_str()),
        (2, 3, "hexarotor")
    );
    // OS-chosen ports are reported as bound, not as port 0.
    for addr in [&info.gcs_local, &info.api_local] {
        let port = addr.parse::<SocketAddr>().expect("an address").port();
        assert_ne!(port, 0, "{addr}");
    }
    // Announced (before the answer) with the start-up line's format.
    assert_eq!(
        lines(),
        [format!(
            "vehicle 2 sysid 3 type hexarotor airframe {} flavor px4 gcs {} -> {} api {} -> {} kind multirotor",
            info.airframe, info.gcs_local, info.gcs_remote, info.api_local, info.api_remote
        )]
    );
    assert!(matches!(
        c.call(|r| Control::Spawn(
            SpawnRequest {
                params: "no-such-airframe".into(),
                position_ned_m: None,
                yaw_deg: None,
                flavor: Default::default(),
                loaded: None,
            },
            r
        ))
        .await,
        Err(ControlError::BadRequest(_))
    ));
}

/// A teleport moves the vehicle; one below the ground is refused.
async fn teleport_moves_and_refuses_below_ground(c: &ControlHandle) {
    let v3 = VehicleRef {
        network: 0,
        sysid: SystemId::new(3).expect("a system ID"),
    };
    let moved = c
        .call(|r| {
            Control::Teleport(
                v3,
                TeleportRequest {
                    position_ned_m: [10.0, 0.0, 0.0],
                    yaw_deg: Some(90.0),
                },
                r,
            )
        })
        .await
        .unwrap();
    assert_eq!(moved.position_ned_m, [10.0, 0.0, 0.0]);
    let below = TeleportRequest {
        position_ned_m: [0.0, 0.0, 3.0],
        yaw_deg: None,
    };
    assert!(matches!(
        c.call(|r| Control::Teleport(v3, below, r)).await,
        Err(ControlError::BadRequest(_))
    ));
    assert_eq!(c.call(Control::Vehicles).await.unwrap().len(), 3);
}

/// A removed vehicle is gone (a second remove is not found) and announced.
async fn remove_drops_and_announces(c: &ControlHandle, announced: &Announced) {
    let lines = || lines(announced);
    c.call(|r| {
        Control::Remove(
            VehicleRef {
                network: 0,
                sysid: SystemId::MIN,
            },
            r,
        )
    })
    .await
    .unwrap();
    assert!(matches!(
        c.call(|r| Control::Remove(
            VehicleRef {
                network: 0,
                sysid: SystemId::MIN
            },
            r
        ))
        .await,
        Err(ControlError::NotFound(_))
    ));
    let sysids: Vec<u8> = c
        .call(Control::Vehicles)
        .await
        .unwrap()
        .iter()
        .map(|v| v.info.sysid.get())
        .collect();
    assert_eq!(sysids, [2, 3]);
    assert_eq!(lines().last().unwrap(), "removed vehicle 0 sysid 1");
}

/// A reset brings back the scenario's fleet: the spawned vehicle dropped,
/// vehicle 0 back, both announced.
async fn reset_restores_the_scenario_fleet(c: &ControlHandle, announced: &Announced) {
    let lines = || lines(announced);
    let reset = c.call(Control::Reset).await.unwrap();
    assert_eq!((reset.ticks, reset.vehicles), (0, 2));
    let sysids: Vec<u8> = c
        .call(Control::Vehicles)
        .await
        .unwrap()
        .iter()
        .map(|v| v.info.sysid.get())
        .collect();
    assert_eq!(sysids, [1, 2]);
    // The reset dropped the spawned vehicle and brought vehicle 0 back.
    let l = lines();
    assert_eq!(l.len(), 4, "{l:?}");
    assert_eq!(l[2], "removed vehicle 2 sysid 3");
    assert!(
        l[3].starts_with("vehicle 0 sysid 1 type quadrotor "),
        "{l:?}"
    );
}

/// One datagram of the GCS link holds several frames of one tick.
fn one_datagram_holds_several_frames(gcs: &UdpSocket) {
    gcs.set_nonblocking(true).unwrap();
    let mut buf = [0u8; 65_536];
    let mut most = 0;
    while let Ok((n, _)) = gcs.recv_from(&mut buf) {
        assert!(
            n <= mavswarm::link::udp::MAX_DATAGRAM,
            "datagram of {n} bytes"
        );
        let d = decode(&buf[..n]);
        assert_eq!(d.bad_frames, 0);
        most = most.max(d.frames.len());
    }
    assert!(most > 1, "at most {most} frames per datagram");
}
