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
//!  "v":[…],"tg":[row,n,e,up,…]}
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

use std::fmt::Write as _;

pub use crate::sim::view::{
    FLAG_ARMED, FLAG_CRASHED, FLAG_FAILSAFE, FLAG_IN_AIR, MODE_NAMES, ViewFrame, ViewMeta,
    ViewPlan, ViewRow, ViewWorld,
};

/// Integers per vehicle in `v`.
pub const FIELDS: usize = 7;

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
}

/// One viewer's encoder: remembers the last frame it encoded.
#[derive(Debug, Default)]
pub struct Encoder {
    known: Option<u64>,
    prev: Vec<[i32; FIELDS]>,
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
        }
        s.push_str(",\"v\":[");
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
        s.push_str("],\"tg\":[");
        for (i, (row, p)) in f.targets.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            let _ = write!(s, "{row},{},{},{}", dm(p[0]), dm(p[1]), dm(-p[2]));
        }
        s.push_str("]}");
        self.known = Some(f.fleet_gen);
        s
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
            sysid: id as u8 + 1,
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
        }
    }

    fn frame(fleet_gen: u64, with_meta: bool, rows: Vec<ViewRow>) -> ViewFrame {
        ViewFrame {
            clock: clock(),
            fleet_gen,
            meta: with_meta.then(|| (0..rows.len() as u32).map(meta).collect()),
            rows,
            targets: vec![(1, [10.0, -5.0, -20.0])],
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
