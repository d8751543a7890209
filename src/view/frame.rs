//! The live view's frames: what the runner copies out of the world for a
//! viewer ([`ViewFrame`], a few numbers per vehicle), and the per-client
//! [`Encoder`] that turns them into the compact, delta-encoded JSON the
//! page reads off the stream.
//!
//! # The wire format
//!
//! Every frame is one JSON object (one server-sent event):
//!
//! ```text
//! {"gen":G,"key":true|false,"clock":{…GET /clock…},
//!  "modes":["manual",…],"meta":[[id,network,sysid,"kind","airframe","flavor","gcs","api"],…],  (key frames only)
//!  "v":[…],"tg":[row,n,e,up,…],
//!  "g":[row,ground,…],"x":[row,link,item,items,state,…],"fl":[[row,[[unit,type,instance],…]],…]}
//! ```
//!
//! `v` holds [`FIELDS`] integers per vehicle, in fleet order: north and
//! east in decimetres, height above home in decimetres, heading in whole
//! degrees (0…359), ground speed in decimetres per second, the state byte
//! (`flags | mode << 4`, see [`FLAG_ARMED`] and [`MODE_NAMES`]) and the
//! battery in percent (−1: the vehicle reports none). In a key frame they
//! are absolute; otherwise each is the difference from the same number in
//! the frame before (the one this client got: frames a slow client misses
//! are never encoded, so the differences stay exact). `tg` lists the
//! active position targets, absolute, four integers each (fleet row,
//! north, east, height in decimetres). A key frame comes first, and
//! whenever the fleet changes (`gen` changes: a spawn, removal or reset).
//!
//! Three sparse lists carry what changes seldom, absolute, only for the
//! rows where it changed since the frame before (in a key frame: where it
//! is not zero or empty): `g` the height of the ground under the vehicle
//! above home in decimetres (height above ground = height − ground; empty
//! on flat ground), `x` the link byte ([`LINK_LOST`] | [`LINK_CUT`] |
//! [`LINK_IMPAIRED`]), the mission item being flown, the mission's item
//! count and its state (0 none, 1 not started, 2 flown, 3 paused, 4
//! complete), `fl` the faults in force (unit, type, instance as
//! `GET /vehicles/{sysid}/faults` names them; `[]`: cleared). A fleet
//! that flies on flat ground without faults sends them empty.

use std::fmt::Write as _;

pub use crate::sim::view::{
    FLAG_ARMED, FLAG_CRASHED, FLAG_FAILSAFE, FLAG_IN_AIR, LINK_CUT, LINK_IMPAIRED, LINK_LOST,
    MODE_NAMES, ViewFrame, ViewMeta, ViewPlan, ViewRow, ViewRows, ViewWorld,
};
use crate::vehicle::faults::Faults;

/// Integers per vehicle in `v`.
pub const FIELDS: usize = 7;
/// Integers per changed vehicle in `x` (after its row).
pub const SLOW: usize = 4;

/// Decimetres, saturating (positions are bounded by the world long before).
fn dm(m: f32) -> i32 {
    (m * 10.0).round() as i32
}

impl ViewRow {
    /// The row as the integers of `v` ([`FIELDS`]).
    pub fn quantise(&self) -> [i32; FIELDS] {
        let [n, e, d] = self.pos_ned_m;
        let yaw = self.yaw_deg.rem_euclid(360.0).round() as i32 % 360;
        [
            dm(n),
            dm(e),
            dm(-d),
            yaw,
            dm(self.speed_mps),
            i32::from(self.flags & 0x0f) | (i32::from(self.mode) << 4),
            self.battery_pct
                .map_or(-1, |b| b.clamp(0.0, 100.0).round() as i32),
        ]
    }

    /// The ground under the vehicle, decimetres above home (`g`).
    pub fn ground_dm(&self) -> i32 {
        dm(self.ground_up_m)
    }

    /// The seldom-changing integers of `x`: link byte, mission item,
    /// mission items, mission state.
    pub fn slow(&self) -> [i32; SLOW] {
        [
            i32::from(self.link),
            i32::from(self.mission_current),
            i32::from(self.mission_items),
            i32::from(self.mission_state),
        ]
    }
}

/// The faults of `f` as `[[unit, type, instance], …]`.
fn faults_json(f: &Faults, s: &mut String) {
    s.push('[');
    for (k, e) in f.entries().iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        let _ = write!(
            s,
            "[\"{}\",\"{}\",{}]",
            e.unit.name(),
            e.ty.name(),
            e.instance
        );
    }
    s.push(']');
}

/// The `tg` entries: each target's row and position, dm (up positive).
fn encode_targets(f: &ViewFrame, s: &mut String) {
    for (i, (row, p)) in f.targets.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        let _ = write!(s, "{row},{},{},{}", dm(p[0]), dm(p[1]), dm(-p[2]));
    }
}

/// One viewer's encoder: remembers the last frame it encoded.
#[derive(Debug, Default)]
pub struct Encoder {
    known: Option<u64>,
    prev: Vec<[i32; FIELDS]>,
    prev_ground: Vec<i32>,
    prev_slow: Vec<[i32; SLOW]>,
    /// The faults this client knows, by row, sorted.
    prev_faults: Vec<(u32, Faults)>,
}

impl Encoder {
    /// A new client's encoder (its first frame is a key frame).
    pub fn new() -> Self {
        Self::default()
    }

    /// The fleet generation this client knows (to ask the runner for the
    /// identities only when they changed).
    pub fn known_gen(&self) -> Option<u64> {
        self.known
    }

    /// Encodes `f` for this client: a key frame when it carries the
    /// fleet's identities or the fleet size changed, else differences.
    pub fn encode(&mut self, f: &ViewFrame) -> String {
        let key =
            f.meta.is_some() || self.known != Some(f.fleet_gen) || self.prev.len() != f.rows.len();
        let mut s = String::with_capacity(64 + f.rows.len() * FIELDS * 3);
        let clock = serde_json::to_string(&f.clock).expect("clock serialises");
        let _ = write!(
            s,
            "{{\"gen\":{},\"key\":{key},\"clock\":{clock}",
            f.fleet_gen
        );
        if key {
            self.encode_key(f, &mut s);
        }
        s.push_str(",\"v\":[");
        self.encode_rows(f, &mut s);
        s.push_str("],\"tg\":[");
        encode_targets(f, &mut s);
        s.push_str("],\"g\":[");
        self.encode_ground(f, &mut s);
        s.push_str("],\"x\":[");
        self.encode_slow(f, &mut s);
        s.push_str("],\"fl\":[");
        self.encode_faults(&f.faults, &mut s);
        s.push_str("]}");
        self.known = Some(f.fleet_gen);
        s
    }

    /// A key frame's mode names and fleet identities; forgets what the
    /// client knew, so that every row that follows is sent whole.
    fn encode_key(&mut self, f: &ViewFrame, s: &mut String) {
        let meta: Vec<_> = f
            .meta
            .iter()
            .flatten()
            .map(|m| {
                serde_json::json!([
                    m.id, m.network, m.sysid, m.kind, m.airframe, m.flavor, m.gcs, m.api
                ])
            })
            .collect();
        let _ = write!(
            s,
            ",\"modes\":{},\"meta\":{}",
            serde_json::json!(MODE_NAMES),
            serde_json::Value::Array(meta)
        );
        self.prev.clear();
        self.prev.resize(f.rows.len(), [0; FIELDS]);
        self.prev_ground.clear();
        self.prev_ground.resize(f.rows.len(), 0);
        self.prev_slow.clear();
        self.prev_slow.resize(f.rows.len(), [0; SLOW]);
        self.prev_faults.clear();
    }

    /// The `v` entries: every row's quantised fields, less what the client
    /// knows.
    fn encode_rows(&mut self, f: &ViewFrame, s: &mut String) {
        let mut first = true;
        for (row, prev) in f.rows.iter().zip(self.prev.iter_mut()) {
            let q = row.quantise();
            for k in 0..FIELDS {
                if !first {
                    s.push(',');
                }
                first = false;
                let _ = write!(s, "{}", q[k] - prev[k]);
            }
            *prev = q;
        }
    }

    /// The `g` entries: the rows whose ground height changed.
    fn encode_ground(&mut self, f: &ViewFrame, s: &mut String) {
        let mut first = true;
        for (i, (row, prev)) in f.rows.iter().zip(self.prev_ground.iter_mut()).enumerate() {
            let g = row.ground_dm();
            if g != *prev {
                if !first {
                    s.push(',');
                }
                first = false;
                let _ = write!(s, "{i},{g}");
                *prev = g;
            }
        }
    }

    /// The `x` entries: the rows whose slow fields changed.
    fn encode_slow(&mut self, f: &ViewFrame, s: &mut String) {
        let mut first = true;
        for (i, (row, prev)) in f.rows.iter().zip(self.prev_slow.iter_mut()).enumerate() {
            let x = row.slow();
            if x != *prev {
                if !first {
                    s.push(',');
                }
                first = false;
                let _ = write!(s, "{i},{},{},{},{}", x[0], x[1], x[2], x[3]);
                *prev = x;
            }
        }
    }

    /// The `fl` entries: rows whose faults differ from what the client
    /// knows (a row gone from `now` is sent with `[]`).
    fn encode_faults(&mut self, now: &[(u32, Faults)], s: &mut String) {
        if now.is_empty() && self.prev_faults.is_empty() {
            return;
        }
        let clear = Faults::default();
        let (mut a, mut b) = (0, 0);
        let mut first = true;
        let mut emit = |s: &mut String, row: u32, f: &Faults| {
            if !first {
                s.push(',');
            }
            first = false;
            let _ = write!(s, "[{row},");
            faults_json(f, s);
            s.push(']');
        };
        let old = &self.prev_faults;
        while a < old.len() || b < now.len() {
            match (old.get(a), now.get(b)) {
                (Some(o), Some(n)) if o.0 == n.0 => {
                    if o.1 != n.1 {
                        emit(s, n.0, &n.1);
                    }
                    a += 1;
                    b += 1;
                }
                (Some(o), Some(n)) if o.0 < n.0 => {
                    emit(s, o.0, &clear);
                    a += 1;
                }
                (Some(o), None) => {
                    emit(s, o.0, &clear);
                    a += 1;
                }
                (_, Some(n)) => {
                    emit(s, n.0, &n.1);
                    b += 1;
                }
                (None, None) => break,
            }
        }
        self.prev_faults.clear();
        self.prev_faults.extend_from_slice(now);
    }
}

/// Decodes a stream of frames as the page does (for tests and stream
/// clients): the absolute integers of every vehicle after each frame.
#[derive(Debug, Default)]
pub struct Decoder {
    /// The integers of every vehicle ([`FIELDS`] each), absolute.
    pub values: Vec<i32>,
    /// The identities of the latest key frame.
    pub meta: Vec<serde_json::Value>,
    /// The ground under every vehicle, decimetres above home (`g`).
    pub ground: Vec<i32>,
    /// Link byte, mission item, mission items and mission state of every
    /// vehicle (`x`).
    pub slow: Vec<[i32; SLOW]>,
    /// The faults of every vehicle as `[[unit, type, instance], …]`.
    pub faults: Vec<serde_json::Value>,
}

impl Decoder {
    /// Applies one frame.
    ///
    /// # Errors
    /// A message when the text is not a frame.
    pub fn apply(&mut self, text: &str) -> Result<(), String> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let nums: Vec<i32> = v["v"]
            .as_array()
            .ok_or("no v array")?
            .iter()
            .map(|x| x.as_i64().map(|x| x as i32).ok_or("v: not an integer"))
            .collect::<Result<_, _>>()?;
        if v["key"].as_bool() == Some(true) {
            self.meta = v["meta"].as_array().cloned().unwrap_or_default();
            self.values = nums;
        } else {
            if nums.len() != self.values.len() {
                return Err(format!(
                    "delta frame of {} numbers for {}",
                    nums.len(),
                    self.values.len()
                ));
            }
            for (a, d) in self.values.iter_mut().zip(nums) {
                *a += d;
            }
        }
        let n = self.values.len() / FIELDS;
        if v["key"].as_bool() == Some(true) {
            self.ground = vec![0; n];
            self.slow = vec![[0; SLOW]; n];
            self.faults = vec![serde_json::json!([]); n];
        }
        let ints = |key: &str| -> Vec<i64> {
            v[key]
                .as_array()
                .map(|a| a.iter().filter_map(serde_json::Value::as_i64).collect())
                .unwrap_or_default()
        };
        for p in ints("g").chunks_exact(2) {
            if let Some(g) = self.ground.get_mut(p[0] as usize) {
                *g = p[1] as i32;
            }
        }
        for p in ints("x").chunks_exact(SLOW + 1) {
            if let Some(x) = self.slow.get_mut(p[0] as usize) {
                for (k, v) in x.iter_mut().enumerate() {
                    *v = p[k + 1] as i32;
                }
            }
        }
        for e in v["fl"].as_array().into_iter().flatten() {
            if let Some(f) = e[0].as_u64().and_then(|r| self.faults.get_mut(r as usize)) {
                *f = e[1].clone();
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::control::ClockState;

    fn clock() -> ClockState {
        ClockState {
            sim_time_s: 1.5,
            ticks: 375,
            physics_rate_hz: 250.0,
            speed: 1.0,
            paused: false,
            real_time_factor: 1.0,
            vehicles: 2,
        }
    }

    fn meta(id: u32) -> ViewMeta {
        ViewMeta {
            id,
            network: 0,
            sysid: crate::link::ids::SystemId::from_wide(id % 255 + 1).expect("in 1..=255"),
            kind: "multirotor",
            airframe: "quad".into(),
            flavor: "px4".into(),
            gcs: "127.0.0.1:35000".into(),
            api: "127.0.0.1:35001".into(),
        }
    }

    fn row(n: f32, e: f32, d: f32, yaw: f32) -> ViewRow {
        ViewRow {
            pos_ned_m: [n, e, d],
            yaw_deg: yaw,
            speed_mps: 3.04,
            flags: FLAG_ARMED | FLAG_IN_AIR,
            mode: 6,
            battery_pct: None,
            ..ViewRow::default()
        }
    }

    fn frame(fleet_gen: u64, with_meta: bool, rows: Vec<ViewRow>) -> ViewFrame {
        ViewFrame {
            clock: clock(),
            fleet_gen,
            meta: with_meta.then(|| (0..rows.len() as u32).map(meta).collect()),
            rows,
            targets: vec![(1, [10.0, -5.0, -20.0])],
            faults: Vec::new(),
        }
    }

    #[test]
    fn rows_quantise_to_decimetres_degrees_and_the_state_byte() {
        let q = row(12.34, -0.06, -25.0, -90.4).quantise();
        assert_eq!(q, [123, -1, 250, 270, 30, 3 | (6 << 4), -1]);
        let mut r = row(0.0, 0.0, 0.0, 359.7);
        r.battery_pct = Some(76.6);
        assert_eq!(r.quantise()[3], 0, "359.7° rounds to 0, not 360");
        assert_eq!(r.quantise()[6], 77);
    }

    #[test]
    fn the_first_frame_is_a_key_frame_then_differences_that_decode_exactly() {
        let mut enc = Encoder::new();
        let mut dec = Decoder::default();
        let a = vec![row(0.0, 0.0, 0.0, 0.0), row(100.0, 50.0, -10.0, 45.0)];
        let t0 = enc.encode(&frame(1, true, a.clone()));
        let v0: serde_json::Value = serde_json::from_str(&t0).unwrap();
        assert_eq!(v0["key"], true);
        assert_eq!(v0["meta"].as_array().unwrap().len(), 2);
        assert_eq!(v0["meta"][1][3], "multirotor");
        assert_eq!(v0["clock"]["ticks"], 375);
        assert_eq!(v0["tg"], serde_json::json!([1, 100, -50, 200]));
        dec.apply(&t0).unwrap();
        assert_eq!(enc.known_gen(), Some(1));
        // Vehicle 0 climbs, vehicle 1 stays: its differences are zeros.
        let b = vec![row(0.0, 0.0, -2.5, 0.0), a[1]];
        let t1 = enc.encode(&frame(1, false, b.clone()));
        let v1: serde_json::Value = serde_json::from_str(&t1).unwrap();
        assert_eq!(v1["key"], false);
        assert!(v1.get("meta").is_none());
        let d: Vec<i64> = v1["v"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_i64().unwrap())
            .collect();
        assert_eq!(&d[..FIELDS], &[0, 0, 25, 0, 0, 0, 0]);
        assert!(d[FIELDS..].iter().all(|&x| x == 0), "{d:?}");
        dec.apply(&t1).unwrap();
        let want: Vec<i32> = b.iter().flat_map(|r| r.quantise()).collect();
        assert_eq!(dec.values, want);
        assert!(t1.len() < t0.len());
    }

    #[test]
    fn a_new_fleet_generation_or_size_sends_a_key_frame() {
        let mut enc = Encoder::new();
        enc.encode(&frame(1, true, vec![row(1.0, 2.0, 0.0, 0.0)]));
        let t = enc.encode(&frame(2, true, vec![row(1.0, 2.0, 0.0, 0.0); 3]));
        let v: serde_json::Value = serde_json::from_str(&t).unwrap();
        assert_eq!(v["key"], true);
        assert_eq!(v["v"].as_array().unwrap().len(), 3 * FIELDS);
        assert_eq!(v["v"][0], 10, "absolute after a key frame");
        let mut dec = Decoder::default();
        dec.apply(&t).unwrap();
        assert!(dec.apply(r#"{"key":false,"v":[1]}"#).is_err());
    }

    #[test]
    fn ground_link_mission_and_faults_go_only_where_they_changed() {
        let mut enc = Encoder::new();
        let mut dec = Decoder::default();
        let mut a = vec![row(0.0, 0.0, -5.0, 0.0); 3];
        a[1].ground_up_m = 2.5;
        a[2].mission_items = 7;
        a[2].mission_current = 2;
        a[2].mission_state = 2;
        let mut f = frame(1, true, a.clone());
        let t0 = enc.encode(&f);
        let v0: serde_json::Value = serde_json::from_str(&t0).unwrap();
        assert_eq!(
            v0["g"],
            serde_json::json!([1, 25]),
            "only the row off flat ground"
        );
        assert_eq!(v0["x"], serde_json::json!([2, 0, 2, 7, 2]));
        assert_eq!(v0["fl"], serde_json::json!([]));
        dec.apply(&t0).unwrap();
        // Nothing changed: the three lists are empty.
        f.meta = None;
        let t1 = enc.encode(&f);
        assert!(t1.ends_with(r#""g":[],"x":[],"fl":[]}"#), "{t1}");
        // Item 2 reached, the link lost, motor 1 of vehicle 0 off.
        a[2].mission_current = 3;
        a[0].link = LINK_LOST | LINK_IMPAIRED;
        let mut motor = Faults::default();
        motor.motors_off = 1;
        let mut f2 = frame(1, false, a.clone());
        f2.faults = vec![(0, motor)];
        let v2: serde_json::Value = serde_json::from_str(&enc.encode(&f2)).unwrap();
        assert_eq!(v2["x"], serde_json::json!([0, 5, 0, 0, 0, 2, 0, 3, 7, 2]));
        assert_eq!(v2["fl"], serde_json::json!([[0, [["motor", "off", 1]]]]));
        assert_eq!(v2["g"], serde_json::json!([]));
        dec.apply(&v2.to_string()).unwrap();
        assert_eq!(dec.ground, vec![0, 25, 0]);
        assert_eq!(dec.slow[2], [0, 3, 7, 2]);
        assert_eq!(dec.faults[0], serde_json::json!([["motor", "off", 1]]));
        // The fault cleared: sent once as an empty list.
        let f3 = frame(1, false, a.clone());
        let v3: serde_json::Value = serde_json::from_str(&enc.encode(&f3)).unwrap();
        assert_eq!(v3["fl"], serde_json::json!([[0, []]]));
        dec.apply(&v3.to_string()).unwrap();
        assert_eq!(dec.faults[0], serde_json::json!([]));
        let v4: serde_json::Value = serde_json::from_str(&enc.encode(&f3)).unwrap();
        assert_eq!(v4["fl"], serde_json::json!([]));
    }

    #[test]
    fn a_5000_vehicle_delta_frame_of_a_hovering_fleet_stays_small() {
        let rows = vec![row(10.0, 10.0, -10.0, 90.0); 5000];
        let mut enc = Encoder::new();
        let key = enc.encode(&frame(1, true, rows.clone()));
        let delta = enc.encode(&frame(1, false, rows));
        // Seven "0," per vehicle.
        assert!(delta.len() < 5000 * FIELDS * 2 + 300, "{}", delta.len());
        assert!(key.len() > delta.len());
    }
}
