//! `mavswarm plot DIR`: one sheet from a recording's truth CSVs: a map of
//! every trajectory (east across, north up, metres, equal scale; start ●,
//! end ×, mission waypoints ◆), altitude, speed and tracking error over
//! time, with the events (arm, disarm, mode changes, collisions, faults,
//! failsafes, crashes) marked on the time axes. PNG or SVG by the output's
//! extension.
//!
//! What the sheet promises a reader:
//! - a series with no value (no target, no row) is a gap, never a line
//!   drawn across it;
//! - the legend names each vehicle's sysid, kind and airframe (from its
//!   `spawn` event);
//! - a vehicle's colour comes from its place among every vehicle of the
//!   recording, so `--vehicles` never changes it;
//! - when the tracks' sizes differ by more than [`SCALE_SPLIT`] times, the
//!   map becomes one small map per vehicle, each at its own scale, so that
//!   a 700 m plane circuit does not squeeze a 20 m rover loop into a dot.
//!
//! Text uses DejaVu Sans, built into the binary (`assets/fonts`, Bitstream
//! Vera licence beside it), so the plot needs no system fonts.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

use mavswarm::record::{EventLine, EventRecord, read_events, read_truth_dir};

/// The font every text on the sheet uses.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Most points drawn per line: longer series are thinned evenly (a 50 Hz
/// truth log of an hour is 180 000 rows).
const MAX_POINTS: usize = 2_000;
/// Largest fleet that gets a legend; beyond it the colours speak alone.
const LEGEND_MAX: usize = 12;
/// Largest ratio of the biggest track's extent to the smallest's that one
/// shared map shows; beyond it, one map per vehicle.
pub const SCALE_SPLIT: f64 = 10.0;
/// Tracks smaller than this, m, count as this size when comparing scales
/// (a vehicle that stood still does not split the map).
const MIN_EXTENT_M: f64 = 2.0;
/// Most event marks labelled with their name; beyond it, marks only.
const EVENT_LABELS_MAX: usize = 40;
/// Accepted sheet sizes, px.
const SIZE_RANGE: std::ops::RangeInclusive<u32> = 200..=10_000;

/// Options of `mavswarm plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// The recording directory (holding truth-<sysid>.csv).
    pub dir: PathBuf,
    /// The sheet to write, .png or .svg (default DIR/plot.png).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only these system IDs (comma-separated), default all.
    #[arg(long, value_delimiter = ',')]
    pub vehicles: Vec<u8>,
    /// Sheet width, px.
    #[arg(long, default_value_t = 1600, value_parser = super::args::whole_u32, allow_negative_numbers = true)]
    pub width: u32,
    /// Sheet height, px.
    #[arg(long, default_value_t = 1200, value_parser = super::args::whole_u32, allow_negative_numbers = true)]
    pub height: u32,
    /// Also write the sheet's layout as JSON (the map panels' ranges and
    /// pixel boxes, each track's extent, label, colour and waypoints): what
    /// the drawing used, for tests and tools.
    #[arg(long, hide = true)]
    pub layout_json: Option<PathBuf>,
}

/// A series as runs of consecutive points: a missing value ends a run.
type Runs = Vec<Vec<(f64, f64)>>;

/// One vehicle's series, thinned.
struct Track {
    sysid: u8,
    /// "sysid N kind airframe".
    label: String,
    /// Its colour (from its place among every vehicle of the recording).
    colour: RGBColor,
    /// (east m, north m).
    map: Runs,
    /// (t s, altitude above the origin m).
    alt: Runs,
    /// (t s, ground speed m/s).
    speed: Runs,
    /// (t s, tracking error m), where there was a target.
    error: Runs,
    /// Mission waypoints (east m, north m), of the last mission.
    waypoints: Vec<(f64, f64)>,
    /// Events to mark: (t s, short name).
    events: Vec<(f64, String)>,
}

impl Track {
    fn map_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.map.iter().flatten().copied()
    }

    /// (east min, east max, north min, north max) of the track alone.
    fn extent(&self) -> Option<(f64, f64, f64, f64)> {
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
    fn size_m(&self) -> f64 {
        self.extent()
            .map_or(0.0, |(a, b, c, d)| (b - a).max(d - c))
            .max(MIN_EXTENT_M)
    }
}

/// One map panel as drawn: which vehicles, its ranges and pixel box.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MapPanel {
    /// The vehicles drawn in it.
    pub sysids: Vec<u8>,
    /// East range, m.
    pub east_m: (f64, f64),
    /// North range, m.
    pub north_m: (f64, f64),
    /// The panel's box on the sheet, px (left, top, right, bottom).
    pub px: (i32, i32, i32, i32),
}

/// One track as drawn.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TrackLayout {
    /// System ID.
    pub sysid: u8,
    /// Legend text.
    pub label: String,
    /// Colour, RGB.
    pub colour: (u8, u8, u8),
    /// East extent, m.
    pub east_m: (f64, f64),
    /// North extent, m.
    pub north_m: (f64, f64),
    /// Mission waypoints drawn (east, north), m.
    pub waypoints: Vec<(f64, f64)>,
    /// Runs of the tracking-error series (a gap between two).
    pub error_runs: usize,
    /// Events marked on the time axes.
    pub events: usize,
}

/// What the sheet drew, for `--layout-json`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Layout {
    /// True when every vehicle has its own map.
    pub per_vehicle_maps: bool,
    /// The map panels.
    pub maps: Vec<MapPanel>,
    /// The tracks.
    pub tracks: Vec<TrackLayout>,
}

/// Writes the sheet.
///
/// # Errors
/// A missing or unreadable directory (named), no truth logs, a bad size or
/// extension, a write failure.
pub fn run(args: &PlotArgs) -> anyhow::Result<ExitCode> {
    if !args.dir.is_dir() {
        bail!("recording directory {} does not exist", args.dir.display());
    }
    for (what, v) in [("width", args.width), ("height", args.height)] {
        if !SIZE_RANGE.contains(&v) {
            bail!(
                "--{what} {v}: expected {} to {} px",
                SIZE_RANGE.start(),
                SIZE_RANGE.end()
            );
        }
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dir.join("plot.png"));
    let tracks = load(&args.dir, &args.vehicles)?;
    if tracks.is_empty() {
        bail!(
            "{}: no truth-<sysid>.csv{}",
            args.dir.display(),
            if args.vehicles.is_empty() {
                String::new()
            } else {
                format!(" for vehicles {:?}", args.vehicles)
            }
        );
    }
    register_font()?;
    let size = (args.width, args.height);
    let layout = match out.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => {
            let mut text = String::new();
            let layout = {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                let l = draw(&root, &tracks)?;
                root.present().map_err(plot_err)?;
                l
            };
            std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
            layout
        }
        Some(e) if e.eq_ignore_ascii_case("png") => {
            let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
            let layout = {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                let l = draw(&root, &tracks)?;
                root.present().map_err(plot_err)?;
                l
            };
            write_png(&out, size, &rgb).with_context(|| format!("writing {}", out.display()))?;
            layout
        }
        _ => bail!("--out {}: expected a .png or .svg file", out.display()),
    };
    if let Some(path) = &args.layout_json {
        let json = serde_json::to_string_pretty(&layout).expect("serialise the layout");
        std::fs::write(path, json).with_context(|| format!("writing {}", path.display()))?;
    }
    println!("{}", out.display());
    Ok(ExitCode::SUCCESS)
}

fn plot_err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("drawing the plot: {e}")
}

fn register_font() -> anyhow::Result<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the built-in font did not load"))
    }
}

fn write_png(path: &Path, (w, h): (u32, u32), rgb: &[u8]) -> anyhow::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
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

fn load(dir: &Path, only: &[u8]) -> anyhow::Result<Vec<Track>> {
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

/// (min, max) of `values`, widened by 5 % (and to 1 unit when flat).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(0.5);
    (lo - pad, hi + pad)
}

/// True when the map should be one panel per vehicle: a few vehicles whose
/// tracks differ in size by more than [`SCALE_SPLIT`] times.
fn split_maps(tracks: &[Track]) -> bool {
    if tracks.len() < 2 || tracks.len() > LEGEND_MAX {
        return false;
    }
    let sizes = tracks.iter().map(Track::size_m);
    let (lo, hi) = sizes.fold((f64::INFINITY, 0.0f64), |(lo, hi), s| {
        (lo.min(s), hi.max(s))
    });
    hi > SCALE_SPLIT * lo
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    tracks: &[Track],
) -> anyhow::Result<Layout> {
    root.fill(&WHITE).map_err(plot_err)?;
    let title = format!(
        "{} vehicle{}",
        tracks.len(),
        if tracks.len() == 1 { "" } else { "s" }
    );
    let body = root
        .titled(&title, ("sans-serif", 22).into_font())
        .map_err(plot_err)?;
    let (left, right) = body.split_horizontally(body.dim_in_pixel().0 / 2);
    let per_vehicle = split_maps(tracks);
    let mut maps = Vec::new();
    if per_vehicle {
        let n = tracks.len();
        let cols = (n as f64).sqrt().ceil() as usize;
        let rows = n.div_ceil(cols);
        let cells = left.split_evenly((rows, cols));
        for (cell, t) in cells.iter().zip(tracks) {
            let caption = t.label.clone();
            maps.push(draw_map(cell, std::slice::from_ref(t), &caption, false)?);
        }
    } else {
        maps.push(draw_map(&left, tracks, "map (north up)", true)?);
    }
    let panels = right.split_evenly((3, 1));
    draw_series(
        &panels[0],
        tracks,
        "altitude above origin (m)",
        |t| &t.alt,
        true,
    )?;
    draw_series(
        &panels[1],
        tracks,
        "ground speed (m/s)",
        |t| &t.speed,
        false,
    )?;
    draw_series(
        &panels[2],
        tracks,
        "tracking error (m; gaps: no target)",
        |t| &t.error,
        false,
    )?;
    let layout = Layout {
        per_vehicle_maps: per_vehicle,
        maps,
        tracks: tracks
            .iter()
            .map(|t| {
                let (a, b, c, d) = t.extent().unwrap_or((0.0, 0.0, 0.0, 0.0));
                TrackLayout {
                    sysid: t.sysid,
                    label: t.label.clone(),
                    colour: (t.colour.0, t.colour.1, t.colour.2),
                    east_m: (a, b),
                    north_m: (c, d),
                    waypoints: t.waypoints.clone(),
                    error_runs: t.error.len(),
                    events: t.events.len(),
                }
            })
            .collect(),
    };
    Ok(layout)
}

fn line_width(n: usize) -> u32 {
    if n <= 20 { 2 } else { 1 }
}

fn draw_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    tracks: &[Track],
    caption: &str,
    legend: bool,
) -> anyhow::Result<MapPanel> {
    let n = tracks.len();
    let points = || {
        tracks
            .iter()
            .flat_map(|t| t.map_points().chain(t.waypoints.iter().copied()))
    };
    let (mut x0, mut x1) = range(points().map(|p| p.0));
    let (mut y0, mut y1) = range(points().map(|p| p.1));
    // Equal metres per pixel on both axes: widen the narrower range to the
    // plotting area's aspect (its size less the label areas and margins).
    let (w, h) = area.dim_in_pixel();
    let small = w < 500;
    let (label_x, label_y, cap) = if small { (30, 45, 14) } else { (40, 50, 18) };
    let (pw, ph) = (
        f64::from(w.saturating_sub(label_y + 20 + 2 * 10)).max(1.0),
        f64::from(h.saturating_sub(label_x + cap + 10 + 2 * 10)).max(1.0),
    );
    let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (x0, x1) = (cx - scale * pw / 2.0, cx + scale * pw / 2.0);
    (y0, y1) = (cy - scale * ph / 2.0, cy + scale * ph / 2.0);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", cap))
        .margin(10)
        .x_label_area_size(label_x)
        .y_label_area_size(label_y)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("east (m)")
        .y_desc("north (m)")
        .x_labels(if small { 5 } else { 10 })
        .y_labels(if small { 5 } else { 10 })
        .label_style(("sans-serif", if small { 11 } else { 13 }))
        .draw()
        .map_err(plot_err)?;
    let width = line_width(n);
    let mark = if n <= 20 { 5 } else { 3 };
    for t in tracks {
        let c = t.colour;
        for (k, run) in t.map.iter().enumerate() {
            let series = chart
                .draw_series(LineSeries::new(run.iter().copied(), c.stroke_width(width)))
                .map_err(plot_err)?;
            if legend && k == 0 && n <= LEGEND_MAX {
                series.label(t.label.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            }
        }
        if let (Some(&start), Some(&end)) = (
            t.map.first().and_then(|r| r.first()),
            t.map.last().and_then(|r| r.last()),
        ) {
            chart
                .draw_series([Circle::new(start, mark, c.filled())])
                .map_err(plot_err)?;
            chart
                .draw_series([Cross::new(end, mark + 1, c.stroke_width(2))])
                .map_err(plot_err)?;
        }
        chart
            .draw_series(t.waypoints.iter().map(|&p| {
                EmptyElement::at(p)
                    + Polygon::new(
                        vec![(0, -mark), (mark, 0), (0, mark), (-mark, 0)],
                        c.mix(0.6).filled(),
                    )
            }))
            .map_err(plot_err)?;
    }
    if legend && n <= LEGEND_MAX {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(plot_err)?;
    }
    let (px, py) = chart.plotting_area().get_pixel_range();
    Ok(MapPanel {
        sysids: tracks.iter().map(|t| t.sysid).collect(),
        east_m: (x0, x1),
        north_m: (y0, y1),
        px: (px.start, py.start, px.end, py.end),
    })
}

fn draw_series<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    tracks: &[Track],
    what: &str,
    series: impl Fn(&Track) -> &Runs,
    label_events: bool,
) -> anyhow::Result<()> {
    let n = tracks.len();
    let all = || {
        tracks
            .iter()
            .flat_map(|t| series(t).iter().flatten().copied())
    };
    let times = || {
        all()
            .map(|p| p.0)
            .chain(tracks.iter().flat_map(|t| t.events.iter().map(|e| e.0)))
    };
    let (t0, t1) = range(times());
    let (y0, y1) = range(all().map(|p| p.1));
    let mut chart = ChartBuilder::on(area)
        .caption(what, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(t0.max(0.0)..t1, y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(plot_err)?;
    // Events: a thin vertical mark in the vehicle's colour, named in the
    // first panel (when there are not too many to read).
    let marks: usize = tracks.iter().map(|t| t.events.len()).sum();
    if n <= LEGEND_MAX {
        for t in tracks {
            let c = t.colour;
            for (k, (te, name)) in t.events.iter().enumerate() {
                chart
                    .draw_series([PathElement::new(
                        vec![(*te, y0), (*te, y1)],
                        c.mix(0.45).stroke_width(1),
                    )])
                    .map_err(plot_err)?;
                if label_events && marks <= EVENT_LABELS_MAX {
                    // Stagger the labels down the panel so that marks at
                    // the same time stay readable.
                    let slot = (k % 4) as f64 + f64::from(t.sysid % 3) * 0.5;
                    let y = y1 - (y1 - y0) * (0.04 + 0.07 * slot);
                    chart
                        .draw_series([Text::new(
                            name.clone(),
                            (*te, y),
                            ("sans-serif", 10).into_font().color(&c),
                        )])
                        .map_err(plot_err)?;
                }
            }
        }
    }
    // One pixel wide: the bitmap backend draws a thicker line's steep
    // segment (a jump in the tracking error) as a polygon that can spill
    // below the axis.
    for t in tracks {
        for run in series(t) {
            chart
                .draw_series(LineSeries::new(
                    run.iter().copied(),
                    t.colour.stroke_width(1),
                ))
                .map_err(plot_err)?;
        }
    }
    Ok(())
}
