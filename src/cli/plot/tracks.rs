//! A recording's truth rows and events as plot tracks: one per vehicle,
//! its series split into runs at every missing value and thinned, its
//! label, colour, waypoints and event marks.

use std::path::Path;

use plotters::prelude::*;

use super::LEGEND_MAX;
use mavswarm::record::{EventLine, EventRecord, read_events, read_truth_dir};

/// Most points drawn per line: longer series are thinned evenly (a 50 Hz
/// truth log of an hour is 180 000 rows).
const MAX_POINTS: usize = 2_000;
/// Tracks smaller than this, m, count as this size when comparing scales
/// (a vehicle that stood still does not split the map).
const MIN_EXTENT_M: f64 = 2.0;

/// A series as runs of consecutive points: a missing value ends a run.
pub(super) type Runs = Vec<Vec<(f64, f64)>>;

/// One vehicle's series, thinned.
pub(super) struct Track {
    pub(super) sysid: u8,
    /// "sysid N kind airframe".
    pub(super) label: String,
    /// Its colour (from its place among every vehicle of the recording).
    pub(super) colour: RGBColor,
    /// (east m, north m).
    pub(super) map: Runs,
    /// (t s, altitude above the origin m).
    pub(super) alt: Runs,
    /// (t s, ground speed m/s).
    pub(super) speed: Runs,
    /// (t s, tracking error m), where there was a target.
    pub(super) error: Runs,
    /// Mission waypoints (east m, north m), of the last mission.
    pub(super) waypoints: Vec<(f64, f64)>,
    /// Events to mark: (t s, short name).
    pub(super) events: Vec<(f64, String)>,
}

impl Track {
    pub(super) fn map_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.map.iter().flatten().copied()
    }

    /// (east min, east max, north min, north max) of the track alone.
    pub(super) fn extent(&self) -> Option<(f64, f64, f64, f64)> {
        let mut it = self.map_points().peekable();
        it.peek()?;
        Some(it.fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |(a, b, c, d), (x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
        ))
    }

    /// The larger side of the track's extent, m (at least
    /// [`MIN_EXTENT_M`]).
    pub(super) fn size_m(&self) -> f64 {
        self.extent()
            .map_or(0.0, |(a, b, c, d)| (b - a).max(d - c))
            .max(MIN_EXTENT_M)
    }
}

/// Every n-th point of each run so that at most [`MAX_POINTS`] remain in
/// all, the last of each run kept.
fn thin(runs: Runs) -> Runs {
    let total: usize = runs.iter().map(Vec::len).sum();
    if total <= MAX_POINTS {
        return runs;
    }
    let step = total.div_ceil(MAX_POINTS);
    runs.into_iter()
        .map(|r| {
            let last = *r.last().expect("runs are not empty");
            let mut out: Vec<_> = r.into_iter().step_by(step).collect();
            if out.last() != Some(&last) {
                out.push(last);
            }
            out
        })
        .collect()
}

/// Adds a point to `runs`, or (None) ends the current run.
fn push(runs: &mut Runs, open: &mut bool, p: Option<(f64, f64)>) {
    match p {
        Some(p) if p.0.is_finite() && p.1.is_finite() => {
            if !*open {
                runs.push(Vec::new());
                *open = true;
            }
            runs.last_mut().expect("just pushed").push(p);
        }
        _ => *open = false,
    }
}

/// The short name of an event worth a mark on the time axes.
fn event_mark(e: &EventRecord) -> Option<String> {
    Some(match e {
        EventRecord::Arm => "arm".into(),
        EventRecord::Disarm => "disarm".into(),
        EventRecord::ModeChange { mode } => mode.clone(),
        EventRecord::Collision { .. } => "collision".into(),
        EventRecord::Crash { .. } => "crash".into(),
        EventRecord::Fault { unit, ty, .. } => format!("{unit} {ty}"),
        EventRecord::Failsafe { kind, .. } => kind.clone(),
        EventRecord::MissionComplete => "mission done".into(),
        _ => return None,
    })
}

/// The colour of the vehicle at `index` among `n` of the recording: a
/// qualitative palette for a few, hues from red to violet for many (not
/// all the way round, so that the first and last differ).
fn colour(index: usize, n: usize) -> RGBColor {
    // Tableau's ten, then two dark ones: all readable on white.
    const PALETTE: [(u8, u8, u8); LEGEND_MAX] = [
        (31, 119, 180),
        (214, 39, 40),
        (44, 160, 44),
        (255, 127, 14),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
        (0, 0, 128),
        (60, 60, 60),
    ];
    if n <= LEGEND_MAX {
        let (r, g, b) = PALETTE[index % LEGEND_MAX];
        RGBColor(r, g, b)
    } else {
        let (r, g, b) = HSLColor(0.85 * index as f64 / n as f64, 0.75, 0.42).rgb();
        RGBColor(r, g, b)
    }
}

/// The tracks of the vehicles of recording `dir` (only those of `only`
/// when it is not empty), in system-ID order.
pub(super) fn load(dir: &Path, only: &[u8]) -> anyhow::Result<Vec<Track>> {
    let events = read_events(dir)?;
    let tables = read_truth_dir(dir)?;
    // Colours by place among every vehicle of the recording.
    let all: Vec<u8> = tables.iter().map(|(s, _)| *s).collect();
    let mut tracks = Vec::new();
    for (index, (sysid, table)) in tables.into_iter().enumerate() {
        if !only.is_empty() && !only.contains(&sysid) {
            continue;
        }
        let col = |name| table.numbers(name);
        let (t, n, e, d) = (
            col("time_s"),
            col("pos_n_m"),
            col("pos_e_m"),
            col("pos_d_m"),
        );
        let (vn, ve, vd) = (col("vel_n_mps"), col("vel_e_mps"), col("vel_d_mps"));
        let err = col("tracking_error_m");
        let mine: Vec<&EventLine> = events.iter().filter(|ev| ev.sysid == sysid).collect();
        let (kind, name) = mine
            .iter()
            .find_map(|ev| match &ev.event {
                EventRecord::Spawn { kind, name } => Some((kind.as_str(), name.as_str())),
                _ => None,
            })
            .unwrap_or(("", ""));
        let label = format!("sysid {sysid} {kind} {name}")
            .trim_end()
            .to_string();
        let mut track = Track {
            sysid,
            label,
            colour: colour(index, all.len()),
            map: Vec::new(),
            alt: Vec::new(),
            speed: Vec::new(),
            error: Vec::new(),
            waypoints: Vec::new(),
            events: Vec::new(),
        };
        let mut open = [false; 4];
        for i in 0..table.rows.len() {
            let Some(t) = t[i] else {
                open = [false; 4];
                continue;
            };
            let [o_map, o_alt, o_speed, o_err] = &mut open;
            push(&mut track.map, o_map, e[i].zip(n[i]));
            push(&mut track.alt, o_alt, d[i].map(|d| (t, -d)));
            let v = match (vn[i], ve[i], vd[i]) {
                (Some(a), Some(b), Some(c)) => Some((t, (a * a + b * b + c * c).sqrt())),
                _ => None,
            };
            push(&mut track.speed, o_speed, v);
            push(&mut track.error, o_err, err[i].map(|x| (t, x)));
        }
        for ev in &mine {
            if let EventRecord::MissionUploaded {
                waypoints_ned_m, ..
            } = &ev.event
            {
                track.waypoints = waypoints_ned_m.iter().map(|p| (p[1], p[0])).collect();
            }
            if let Some(m) = event_mark(&ev.event) {
                track.events.push((ev.t_s, m));
            }
        }
        track.map = thin(track.map);
        track.alt = thin(track.alt);
        track.speed = thin(track.speed);
        track.error = thin(track.error);
        tracks.push(track);
    }
    Ok(tracks)
}
