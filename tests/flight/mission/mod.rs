//! Missions: the MAVLink mission protocol driven message by message through
//! `Endpoint::handle` (no sockets), the executor flying missions in a
//! headless world, and the mission files.
//!
//! The helpers that build the messages and the rig live here; the tests
//! are in `protocol` (the mission protocol), `hostile` (malformed and
//! hostile mission traffic), `flight` (missions flown) and `files` (the
//! mission files and the scenario's mission).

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

mod files;
mod flight;
mod hostile;
mod protocol;
