//! The event log: JSON Lines, one object per event, in the order the run
//! produced them, each with its simulated time and the vehicle's system ID:
//!
//! ```text
//! {"t_s":12.5,"sysid":1,"event":"arm"}
//! {"t_s":12.5,"sysid":1,"event":"command","command":"MAV_CMD_NAV_TAKEOFF","result":"accepted"}
//! ```
//!
//! `docs/recording.md` lists every event and its fields.

use serde::{Deserialize, Serialize};

/// Something that happened to one vehicle. Serialised with its name in the
/// `event` field and its own fields beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EventRecord {
    /// The vehicle entered the world.
    Spawn {
        /// Kind (`quad`, `plane`, `rover`, `boat`, …).
        kind: String,
        /// The scenario's name for it.
        name: String,
    },
    /// The vehicle left the world.
    Removal {
        /// Why (`removed`, `crashed`, …).
        reason: String,
    },
    /// Armed.
    Arm,
    /// Disarmed.
    Disarm,
    /// The flight mode changed (names as in the truth CSV's `mode` column).
    ModeChange {
        /// The new mode.
        mode: String,
    },
    /// A command arrived (COMMAND_LONG/INT, SET_MODE, …) and was answered.
    Command {
        /// The command's name (`MAV_CMD_COMPONENT_ARM_DISARM`, …).
        command: String,
        /// The answer (`accepted`, `denied`, `unsupported`, …).
        result: String,
    },
    /// A mission was uploaded.
    MissionUploaded {
        /// Number of items.
        items: u16,
        /// The positions of its waypoints, NED m from the scenario origin
        /// (for the plot; may be empty).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        waypoints_ned_m: Vec<[f64; 3]>,
    },
    /// A mission item was reached.
    MissionItemReached {
        /// Its sequence number.
        seq: u16,
    },
    /// The last mission item was done.
    MissionComplete,
    /// A failsafe tripped (or cleared).
    Failsafe {
        /// Which (`datalink_lost`, `datalink_regained`, `fence_breach`, `battery`, …).
        kind: String,
        /// What it did (a mode name, `none`).
        action: String,
    },
    /// The vehicle touched another vehicle or an obstacle.
    Collision {
        /// The other vehicle's system ID, if it was one.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        other_sysid: Option<u8>,
    },
    /// A fault was injected, or cleared (`type` `ok`).
    Fault {
        /// The unit (`motor`, `gps`, …).
        unit: String,
        /// How it fails (`off`, `stuck`, …; `ok` when cleared).
        #[serde(rename = "type")]
        ty: String,
        /// The instance (1-based; 0 for the whole unit).
        instance: u32,
    },
    /// The vehicle crashed (and stopped).
    Crash {
        /// Why (`ground impact at 7.2 m/s`, …).
        reason: String,
    },
    /// An operator message (STATUSTEXT).
    Text {
        /// MAV_SEVERITY name in lower case (`info`, `warning`, …).
        severity: String,
        /// The text.
        text: String,
    },
}

/// One line of the event log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventLine {
    /// Simulated time, s; written rounded to the microsecond, so that a
    /// tick's time reads as the tick (`1.004`, not the sum of 251 ticks
    /// `1.0040000000000007`).
    #[serde(serialize_with = "round_to_us")]
    pub t_s: f64,
    /// The vehicle's MAVLink system ID.
    pub sysid: u8,
    /// What happened.
    #[serde(flatten)]
    pub event: EventRecord,
}

/// Writes a time rounded to the microsecond (finer than any physics tick,
/// 100 µs at 10 kHz).
fn round_to_us<S: serde::Serializer>(t_s: &f64, s: S) -> Result<S::Ok, S::Error> {
    let r = (t_s * 1e6).round() / 1e6;
    s.serialize_f64(if r.is_finite() { r } else { *t_s })
}

/// Appends `line` as JSON and a newline to `out` (serde_json writes floats
/// in their shortest round-trip form, the same bytes for the same value).
pub fn format_line(line: &EventLine, out: &mut Vec<u8>) {
    // Serialising these plain types into a Vec cannot fail: no maps with
    // non-string keys, no I/O.
    serde_json::to_writer(&mut *out, line).expect("serialise an event line");
    out.push(b'\n');
}

/// Parses an event log; a last line without its newline (cut short by a
/// kill) is left out.
///
/// # Errors
/// A whole line that is not an event: (1-based line number, the JSON
/// error).
pub fn parse_lines(text: &str) -> Result<Vec<EventLine>, (usize, String)> {
    let whole = match text.rfind('\n') {
        Some(i) => &text[..=i],
        None => "",
    };
    whole
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).map_err(|e| (i + 1, e.to_string())))
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn times_are_written_to_the_tick() {
        let mut t = 0.0;
        for _ in 0..251 {
            t += 0.004;
        }
        assert_ne!(t, 1.004);
        let mut out = Vec::new();
        super::format_line(
            &super::EventLine {
                t_s: t,
                sysid: 1,
                event: super::EventRecord::Arm,
            },
            &mut out,
        );
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "{\"t_s\":1.004,\"sysid\":1,\"event\":\"arm\"}\n"
        );
    }

    use super::*;

    #[test]
    fn lines_carry_time_sysid_and_the_event_name() {
        let mut out = Vec::new();
        format_line(
            &EventLine {
                t_s: 1.5,
                sysid: 3,
                event: EventRecord::Arm,
            },
            &mut out,
        );
        format_line(
            &EventLine {
                t_s: 2.0,
                sysid: 3,
                event: EventRecord::Command {
                    command: "MAV_CMD_NAV_TAKEOFF".into(),
                    result: "accepted".into(),
                },
            },
            &mut out,
        );
        let text = String::from_utf8(out).unwrap();
        assert_eq!(
            text,
            "{\"t_s\":1.5,\"sysid\":3,\"event\":\"arm\"}\n\
             {\"t_s\":2.0,\"sysid\":3,\"event\":\"command\",\"command\":\"MAV_CMD_NAV_TAKEOFF\",\"result\":\"accepted\"}\n"
        );
        let back = parse_lines(&text).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].event, EventRecord::Arm);
    }

    #[test]
    fn a_cut_last_line_is_left_out() {
        let text = "{\"t_s\":1.0,\"sysid\":1,\"event\":\"arm\"}\n{\"t_s\":2.0,\"sys";
        assert_eq!(parse_lines(text).unwrap().len(), 1);
    }
}
