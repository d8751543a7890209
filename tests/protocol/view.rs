//! The live view against the real runner and control endpoint, in process:
//! frames through the control handle (identities only when the fleet
//! changed, rows equal to the vehicle list), and over HTTP the page, the
//! stream (decoded as the page decodes it), its rate range, its cap and its
//! end when the run stops, the endpoint's Host check on the view's routes.
//! Ports 35600–35699 (vehicles) and 35700–35709 (endpoints). No assertion
//! depends on timing; waits are bounded.

use mavswarm::link::ids::SystemId;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use mavswarm::http::HttpOptions;
use mavswarm::scenario::Scenario;
use mavswarm::sim::control::SpawnRequest;
use mavswarm::sim::{Control, ControlHandle, RunOptions, Runner};
use mavswarm::view::{Decoder, FIELDS};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

const WAIT: Duration = Duration::from_secs(20);

/// A quad and a rover on ports from `base`, streaming to two sinks.
fn scenario(base: u16) -> (Scenario, UdpSocket, UdpSocket) {
    let gcs = UdpSocket::bind(("127.0.0.1", base + 90)).unwrap();
    let api = UdpSocket::bind(("127.0.0.1", base + 91)).unwrap();
    let mut s = Scenario::from_fleet_args(
        &["quad:1".to_string(), "rover:1".to_string()],
        std::path::Path::new("."),
    )
    .expect("built-in fleet");
    for (i, v) in s.vehicles.iter_mut().enumerate() {
        v.gcs.local = SocketAddr::from(([127, 0, 0, 1], base + i as u16));
        v.api.local = SocketAddr::from(([127, 0, 0, 1], base + 10 + i as u16));
        v.gcs.remote = gcs.local_addr().unwrap();
        v.api.remote = api.local_addr().unwrap();
    }
    // A vehicle spawned while running takes ports the OS picks and streams
    // to the sink, not the default plan's (another test's spawn takes
    // those at the same time).
    s.link.first_ports = [0; 3];
    s.link.network_gcs_ports = vec![gcs.local_addr().unwrap().port()];
    (s, gcs, api)
}

struct Running {
    control: ControlHandle,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    run: tokio::task::JoinHandle<mavswarm::sim::RunReport>,
    _sinks: (UdpSocket, UdpSocket),
}

fn start(base: u16) -> Running {
    let (s, gcs, api) = scenario(base);
    let runner = Runner::bind(&s).expect("bind");
    let control = runner.control();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let run = tokio::spawn(runner.run(RunOptions::default(), async {
        let _ = stopped.await;
    }));
    Running {
        control,
        stop: Some(stop),
        run,
        _sinks: (gcs, api),
    }
}

async fn serve(control: ControlHandle, port: u16, view: bool) -> u16 {
    let options = HttpOptions {
        params_root: ".".into(),
        allow_params_anywhere: false,
        view,
    };
    let addr = SocketAddr::from(([127, 0, 0, 1], port));
    let (local, server) = mavswarm::http::serve(addr, control, options, std::future::pending())
        .await
        .expect("bind the endpoint");
    tokio::spawn(server);
    local.port()
}

/// One request; the whole answer (status line, headers, body) once the
/// server closes the connection.
async fn request(port: u16, path: &str, host: &str) -> (u16, String) {
    let mut s = tokio::net::TcpStream::connect(("127.0.0.1", port))
        .await
        .unwrap();
    let req = format!("GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n");
    s.write_all(req.as_bytes()).await.unwrap();
    let mut out = Vec::new();
    tokio::time::timeout(WAIT, s.read_to_end(&mut out))
        .await
        .expect("answer in time")
        .unwrap();
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (status, text)
}

/// An open stream: reads `data:` lines as they come.
struct Stream {
    sock: tokio::net::TcpStream,
    buf: String,
}

impl Stream {
    async fn open(port: u16, path: &str) -> (u16, Self) {
        let mut sock = tokio::net::TcpStream::connect(("127.0.0.1", port))
            .await
            .unwrap();
        let req = format!("GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n");
        sock.write_all(req.as_bytes()).await.unwrap();
        let mut s = Self {
            sock,
            buf: String::new(),
        };
        while !s.buf.contains("\r\n\r\n") {
            assert!(s.more().await > 0, "closed before the headers: {}", s.buf);
        }
        let status = s.buf.split_whitespace().nth(1).unwrap().parse().unwrap();
        (status, s)
    }

    async fn more(&mut self) -> usize {
        let mut chunk = [0u8; 65536];
        let n = tokio::time::timeout(WAIT, self.sock.read(&mut chunk))
            .await
            .expect("stream data in time")
            .unwrap();
        self.buf.push_str(&String::from_utf8_lossy(&chunk[..n]));
        n
    }

    /// The next frame's JSON text.
    async fn frame(&mut self) -> String {
        loop {
            if let Some(i) = self.buf.find("data: ")
                && let Some(j) = self.buf[i..].find('\n')
            {
                let text = self.buf[i + 6..i + j].trim_end().to_string();
                self.buf.drain(..i + j + 1);
                return text;
            }
            assert!(self.more().await > 0, "stream closed");
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_carry_identities_only_when_the_fleet_changes_and_match_the_vehicle_list() {
    let mut r = start(35600);
    let c = r.control.clone();
    c.call(Control::Pause).await.unwrap();
    let f = c.call(|t| Control::ViewFrame(None, t)).await.unwrap();
    let meta = f.meta.clone().expect("identities for a new viewer");
    let kinds: Vec<&str> = meta.iter().map(|m| m.kind).collect();
    assert_eq!(kinds, ["multirotor", "rover"]);
    assert_eq!(meta[1].gcs, "127.0.0.1:35601");
    assert!(f.clock.paused);
    let again = c
        .call(|t| Control::ViewFrame(Some(f.fleet_gen), t))
        .await
        .unwrap();
    assert!(again.meta.is_none(), "same fleet: no identities");
    assert_eq!(again.fleet_gen, f.fleet_gen);
    // The rows are the vehicle list's ground truth (paused: same instant).
    let list = c.call(Control::Vehicles).await.unwrap();
    for (row, v) in again.rows.iter().zip(&list) {
        for k in 0..3 {
            assert!((f64::from(row.pos_ned_m[k]) - v.position_ned_m[k]).abs() < 1e-3);
        }
        let yaw = f64::from(row.yaw_deg);
        assert!((yaw - v.attitude_deg[2]).abs() < 1e-3, "{yaw} {v:?}");
        assert_eq!(row.flags & mavswarm::view::frame::FLAG_ARMED != 0, v.armed);
        assert_eq!(
            mavswarm::sim::view::MODE_NAMES[row.mode as usize],
            v.mode,
            "mode index"
        );
    }
    // A spawn: a new generation, and the identities again.
    let info = c
        .call(|t| {
            Control::Spawn(
                SpawnRequest {
                    params: "boat".into(),
                    position_ned_m: Some([4.0, -3.0, 0.0]),
                    yaw_deg: Some(90.0),
                    flavor: mavswarm::link::Flavor::Px4,
                    loaded: None,
                },
                t,
            )
        })
        .await
        .unwrap();
    let g = c
        .call(|t| Control::ViewFrame(Some(f.fleet_gen), t))
        .await
        .unwrap();
    assert_ne!(g.fleet_gen, f.fleet_gen);
    let meta = g.meta.expect("identities after a spawn");
    assert_eq!(meta.len(), 3);
    assert_eq!((meta[2].sysid, meta[2].kind), (info.sysid, "boat"));
    assert_eq!(g.rows[2].pos_ned_m[..2], [4.0, -3.0]);
    assert!((g.rows[2].yaw_deg - 90.0).abs() < 1e-3);
    r.stop.take().unwrap().send(()).unwrap();
    r.run.await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_and_the_stream_over_http_decode_to_the_fleet() {
    let mut r = start(35620);
    let port = serve(r.control.clone(), 35700, true).await;
    let host = format!("127.0.0.1:{port}");
    let (code, page) = request(port, "/", &host).await;
    assert_eq!(code, 200, "{page}");
    assert!(page.contains("text/html") && page.contains("<canvas id=\"map\""));
    for path in ["/view.js", "/view.css", "/view/info"] {
        assert_eq!(request(port, path, &host).await.0, 200, "{path}");
    }
    let (code, world) = request(port, "/view/world", &host).await;
    assert_eq!(code, 200);
    assert!(world.contains("\"obstacles\"") && world.contains("\"home\""));
    let (code, plans) = request(port, "/view/plans", &host).await;
    assert_eq!(code, 200);
    assert!(plans.contains("\"vehicles\":[]"), "{plans}");
    // The endpoint's checks hold for the view too.
    let (code, body) = request(port, "/", "evil.example:80").await;
    assert_eq!(code, 403, "{body}");
    for bad in ["0", "31", "NaN", "fast"] {
        let (code, body) = request(port, &format!("/view/stream?hz={bad}"), &host).await;
        assert_eq!(code, 400, "hz={bad}: {body}");
    }
    let (code, mut s) = Stream::open(port, "/view/stream?hz=20").await;
    assert_eq!(code, 200);
    assert!(s.buf.contains("text/event-stream"), "{}", s.buf);
    let mut dec = Decoder::default();
    let first = s.frame().await;
    dec.apply(&first).unwrap();
    assert!(first.contains("\"key\":true"));
    assert_eq!(dec.meta.len(), 2);
    assert_eq!(dec.meta[1][3], "rover");
    for _ in 0..5 {
        let f = s.frame().await;
        assert!(f.contains("\"key\":false"), "{f}");
        dec.apply(&f).unwrap();
    }
    // Paused, the decoded numbers are the vehicle list's.
    r.control.call(Control::Pause).await.unwrap();
    let list = r.control.call(Control::Vehicles).await.unwrap();
    let f = s.frame().await;
    dec.apply(&f).unwrap();
    let f = s.frame().await;
    dec.apply(&f).unwrap();
    for (i, v) in list.iter().enumerate() {
        let got = &dec.values[i * FIELDS..i * FIELDS + 3];
        let want = [
            (v.position_ned_m[0] * 10.0).round() as i32,
            (v.position_ned_m[1] * 10.0).round() as i32,
            (-v.position_ned_m[2] * 10.0).round() as i32,
        ];
        assert_eq!(got, want, "vehicle {i}");
    }
    // The run stops: the stream ends (the endpoint is not held open).
    r.stop.take().unwrap().send(()).unwrap();
    r.run.await.unwrap();
    let ended = tokio::time::timeout(WAIT, async {
        loop {
            if s.more().await == 0 {
                break;
            }
        }
    })
    .await;
    assert!(ended.is_ok(), "the stream outlived the run");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn at_most_eight_streams_and_no_view_without_the_flag() {
    let mut r = start(35640);
    let port = serve(r.control.clone(), 35701, true).await;
    let mut open = Vec::new();
    for _ in 0..mavswarm::view::live::MAX_STREAMS {
        let (code, mut s) = Stream::open(port, "/view/stream").await;
        assert_eq!(code, 200);
        s.frame().await;
        open.push(s);
    }
    let (code, body) = request(port, "/view/stream", &format!("127.0.0.1:{port}")).await;
    assert_eq!(code, 503, "{body}");
    assert!(body.contains("too many view streams"));
    // One closes: a new one is served.
    open.pop();
    let mut served = false;
    for _ in 0..100 {
        let (code, _) = Stream::open(port, "/view/stream").await;
        if code == 200 {
            served = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(served, "a closed stream's slot was not freed");
    // Without --view the routes are not there.
    let plain = serve(r.control.clone(), 35702, false).await;
    let host = format!("127.0.0.1:{plain}");
    assert_eq!(request(plain, "/", &host).await.0, 404);
    assert_eq!(request(plain, "/view/stream", &host).await.0, 404);
    assert_eq!(request(plain, "/clock", &host).await.0, 200);
    r.stop.take().unwrap().send(()).unwrap();
    r.run.await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn faults_and_a_cut_link_reach_the_frames_and_their_sparse_lists() {
    use mavswarm::sim::control::{LinkRequest, VehicleRef};
    use mavswarm::vehicle::faults::{FaultEntry, FaultType, FaultUnit};
    use mavswarm::view::Encoder;
    let mut r = start(35660);
    let c = r.control.clone();
    c.call(Control::Pause).await.unwrap();
    let mut enc = Encoder::new();
    let mut dec = Decoder::default();
    let f = c.call(|t| Control::ViewFrame(None, t)).await.unwrap();
    assert!(f.faults.is_empty());
    assert_eq!(f.rows[0].link, 0);
    dec.apply(&enc.encode(&f)).unwrap();
    assert_eq!(dec.slow, vec![[0; 4]; 2]);
    // Motor 2 of the quad off, the rover's links cut.
    let quad = VehicleRef {
        network: 0,
        sysid: SystemId::MIN,
    };
    let rover = VehicleRef {
        network: 0,
        sysid: SystemId::new(2).expect("a system ID"),
    };
    let motor = FaultEntry {
        unit: FaultUnit::Motor,
        ty: FaultType::Off,
        instance: 2,
        value: 0.0,
    };
    c.call(|t| Control::InjectFault(quad, motor, t))
        .await
        .unwrap();
    let cut = LinkRequest {
        spec: None,
        cut: Some(true),
    };
    c.call(|t| Control::PutLink(rover, Box::new(cut), t))
        .await
        .unwrap();
    let g = c
        .call(|t| Control::ViewFrame(Some(f.fleet_gen), t))
        .await
        .unwrap();
    assert_eq!(g.faults.len(), 1);
    assert_eq!(g.faults[0].0, 0, "the quad's row");
    let cut_bits = mavswarm::view::frame::LINK_CUT | mavswarm::view::frame::LINK_IMPAIRED;
    assert_eq!(g.rows[1].link & cut_bits, cut_bits, "{:?}", g.rows[1]);
    let text = enc.encode(&g);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["fl"], serde_json::json!([[0, [["motor", "off", 2]]]]));
    dec.apply(&text).unwrap();
    assert_eq!(dec.slow[1][0] & i32::from(cut_bits), i32::from(cut_bits));
    assert_eq!(dec.slow[0][0], 0);
    // Nothing changed since: the lists stay empty.
    let h = c
        .call(|t| Control::ViewFrame(Some(f.fleet_gen), t))
        .await
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(&enc.encode(&h)).unwrap();
    assert_eq!(
        (&v["fl"], &v["x"], &v["g"]),
        (
            &serde_json::json!([]),
            &serde_json::json!([]),
            &serde_json::json!([])
        )
    );
    r.stop.take().unwrap().send(()).unwrap();
    r.run.await.unwrap();
}
