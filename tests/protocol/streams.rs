//! Telemetry streams per link: a PX4-flavor vehicle streams PX4's "normal"
//! set on its GCS link and the "onboard" set on its API link; an
//! ArduPilot-flavor one the same set on both; SET_MESSAGE_INTERVAL changes
//! the link it came on only; and the link's grid, which packs the frames
//! of a tick into one datagram, keeps every stream's average rate.

use mavlink::{MavHeader, Message, MessageData};
use mavswarm::link::dialect::*;
use mavswarm::link::ids::{LinkIndex, SystemId};
use mavswarm::link::{Endpoint, Flavor, LinkSel};
use mavswarm::world::World;

use crate::common;
use common::world_of;

const GCS: MavHeader = MavHeader {
    system_id: 255,
    component_id: 190,
    sequence: 0,
};

/// Messages of each name per link (0 GCS, 1 API) over `seconds`, and the
/// number of ticks on which each link had a stream frame to send.
struct Tally {
    per_link: [std::collections::BTreeMap<&'static str, usize>; 2],
    busy_ticks: [usize; 2],
}

fn tally(w: &mut World, ep: &mut Endpoint, seconds: f64) -> Tally {
    let mut t = Tally {
        per_link: Default::default(),
        busy_ticks: [0; 2],
    };
    let mut out = Vec::new();
    for _ in 0..(seconds / w.dt_s()).round() as usize {
        w.step();
        out.clear();
        ep.tick(&mut w.agents[0], &mut out);
        let mut busy = [false; 2];
        for (sel, m) in &out {
            let links: &[usize] = match sel {
                LinkSel::Both => &[0, 1],
                LinkSel::Only(LinkIndex::GCS) => &[0],
                LinkSel::Only(_) => &[1],
            };
            for &l in links {
                *t.per_link[l].entry(m.message_name()).or_default() += 1;
                busy[l] = true;
            }
        }
        for (n, b) in t.busy_ticks.iter_mut().zip(busy) {
            *n += usize::from(b);
        }
    }
    t
}

fn count(t: &Tally, link: usize, name: &str) -> usize {
    t.per_link[link].get(name).copied().unwrap_or(0)
}

fn set_interval(w: &mut World, ep: &mut Endpoint, link: usize, msg_id: u32, us: f32) {
    let mut out = Vec::new();
    let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: msg_id as f32,
        param2: us,
        command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    ep.handle(&mut w.agents[0], &GCS, &msg, LinkIndex::ALL[link], &mut out);
    match out.first() {
        Some((LinkSel::Only(l), MavMessage::COMMAND_ACK(a))) => {
            assert_eq!(
                *l,
                LinkIndex::ALL[link],
                "the ACK goes back on the link asked"
            );
            assert_eq!(a.result, MavResult::MAV_RESULT_ACCEPTED);
        }
        other => panic!("expected an ACK, got {other:?}"),
    }
}

/// Within one message of `hz` × `seconds`.
fn near(n: usize, hz: f64, seconds: f64) -> bool {
    (n as f64 - hz * seconds).abs() <= 1.0
}

#[test]
fn px4_streams_the_normal_set_to_the_gcs_and_the_onboard_set_to_the_api() {
    let mut w = world_of(&["quad:1"]);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    let s = 10.0;
    let t = tally(&mut w, &mut ep, s);
    // PX4 mavlink_main.cpp: streams_mode_normal / streams_mode_onboard.
    for (name, gcs_hz, api_hz) in [
        ("HEARTBEAT", 1.0, 1.0),
        ("ATTITUDE", 15.0, 100.0),
        ("ATTITUDE_QUATERNION", 10.0, 50.0),
        ("LOCAL_POSITION_NED", 1.0, 30.0),
        ("GLOBAL_POSITION_INT", 5.0, 50.0),
        ("RC_CHANNELS", 5.0, 20.0),
        ("SYS_STATUS", 1.0, 5.0),
        ("VFR_HUD", 4.0, 10.0),
    ] {
        let (g, a) = (count(&t, 0, name), count(&t, 1, name));
        assert!(
            near(g, gcs_hz, s),
            "{name} on the GCS link: {g} in {s} s, PX4 sends {gcs_hz} Hz"
        );
        assert!(
            near(a, api_hz, s),
            "{name} on the API link: {a} in {s} s, PX4 sends {api_hz} Hz"
        );
    }
    assert_eq!(count(&t, 0, "SYSTEM_TIME"), 0, "not in PX4's normal set");
    assert!(near(count(&t, 1, "SYSTEM_TIME"), 1.0, s));
    // The grid: a 15 Hz GCS link sends on at most ~15 ticks a second (plus
    // the heartbeat after an event), and the API link on 100, although
    // their streams run at many rates.
    assert!(
        t.busy_ticks[0] as f64 <= 15.0 * s + 2.0,
        "GCS busy on {} ticks",
        t.busy_ticks[0]
    );
    assert!(
        t.busy_ticks[1] as f64 <= 100.0 * s + 2.0,
        "API busy on {} ticks",
        t.busy_ticks[1]
    );
}

#[test]
fn ardupilot_streams_one_set_on_both_links() {
    let mut w = world_of(&["quad:1"]);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Ardupilot, *w.frame());
    let t = tally(&mut w, &mut ep, 10.0);
    for name in [
        "ATTITUDE",
        "LOCAL_POSITION_NED",
        "GLOBAL_POSITION_INT",
        "EKF_STATUS_REPORT",
    ] {
        assert_eq!(count(&t, 0, name), count(&t, 1, name), "{name}");
    }
    assert!(near(count(&t, 0, "ATTITUDE"), 50.0, 10.0));
}

#[test]
fn set_message_interval_changes_only_its_own_link() {
    let mut w = world_of(&["quad:1"]);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    // A GCS asks for LOCAL_POSITION_NED at 20 Hz on its link, and the API
    // client stops ATTITUDE on its own.
    set_interval(&mut w, &mut ep, 0, LOCAL_POSITION_NED_DATA::ID, 50_000.0);
    set_interval(&mut w, &mut ep, 1, ATTITUDE_DATA::ID, -1.0);
    let s = 10.0;
    let t = tally(&mut w, &mut ep, s);
    assert!(
        near(count(&t, 0, "LOCAL_POSITION_NED"), 20.0, s),
        "{:?}",
        t.per_link[0]
    );
    assert!(
        near(count(&t, 1, "LOCAL_POSITION_NED"), 30.0, s),
        "the API link keeps 30 Hz"
    );
    assert_eq!(count(&t, 1, "ATTITUDE"), 0);
    assert!(
        near(count(&t, 0, "ATTITUDE"), 15.0, s),
        "the GCS link keeps 15 Hz"
    );
    // The API link's fastest stream is now 50 Hz: its grid followed.
    assert!(
        t.busy_ticks[1] as f64 <= 50.0 * s + 2.0,
        "API busy on {} ticks",
        t.busy_ticks[1]
    );
    // 0 restores that link's default.
    set_interval(&mut w, &mut ep, 0, LOCAL_POSITION_NED_DATA::ID, 0.0);
    let t = tally(&mut w, &mut ep, s);
    assert!(near(count(&t, 0, "LOCAL_POSITION_NED"), 1.0, s));
}

#[test]
fn a_rate_the_grid_does_not_divide_keeps_its_average() {
    let mut w = world_of(&["quad:1"]);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    // 30 Hz on the API link's 100 Hz grid, and 7 Hz on the GCS link's 15 Hz one.
    set_interval(&mut w, &mut ep, 1, SCALED_PRESSURE_DATA::ID, 1e6 / 30.0);
    set_interval(&mut w, &mut ep, 0, SCALED_PRESSURE_DATA::ID, 1e6 / 7.0);
    let s = 20.0;
    let t = tally(&mut w, &mut ep, s);
    assert!(
        near(count(&t, 1, "SCALED_PRESSURE"), 30.0, s),
        "{}",
        count(&t, 1, "SCALED_PRESSURE")
    );
    assert!(
        near(count(&t, 0, "SCALED_PRESSURE"), 7.0, s),
        "{}",
        count(&t, 0, "SCALED_PRESSURE")
    );
}
