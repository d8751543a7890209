//! `mavswarm plot DIR`: one sheet from a recording's truth CSVs: a map of
//! every trajectory (east across, north up, metres, equal scale; start ●,
//! end ×, uploaded mission waypoints ◆), altitude, speed and tracking error
//! over time. PNG or SVG by the output's extension.
//!
//! Text uses DejaVu Sans, built into the binary (`assets/fonts`, Bitstream
//! Vera licence beside it), so the plot needs no system fonts.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

use mavswarm::record::{EventRecord, read_events, read_truth_dir};

/// The font every text on the sheet uses.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Most points drawn per line: longer series are thinned evenly (a 50 Hz
/// truth log of an hour is 180 000 rows).
const MAX_POINTS: usize = 2_000;
/// Largest fleet that gets a legend; beyond it the colours speak alone.
const LEGEND_MAX: usize = 12;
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
    #[arg(long, default_value_t = 1600)]
    pub width: u32,
    /// Sheet height, px.
    #[arg(long, default_value_t = 1200)]
    pub height: u32,
}

/// One vehicle's series, thinned.
struct Track {
    sysid: u8,
    /// (east m, north m).
    map: Vec<(f64, f64)>,
    /// (t s, altitude above the origin m).
    alt: Vec<(f64, f64)>,
    /// (t s, ground speed m/s).
    speed: Vec<(f64, f64)>,
    /// (t s, distance to the active target m), where there was one.
    error: Vec<(f64, f64)>,
    /// Mission waypoints (east m, north m).
    waypoints: Vec<(f64, f64)>,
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
    match out.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                draw(&root, &tracks)?;
                root.present().map_err(plot_err)?;
            }
            std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
        }
        Some(e) if e.eq_ignore_ascii_case("png") => {
            let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                draw(&root, &tracks)?;
                root.present().map_err(plot_err)?;
            }
            write_png(&out, size, &rgb).with_context(|| format!("writing {}", out.display()))?;
        }
        _ => bail!("--out {}: expected a .png or .svg file", out.display()),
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

/// Every n-th of `v` so that at most [`MAX_POINTS`] remain, the last kept.
fn thin<T: Copy>(v: Vec<T>) -> Vec<T> {
    if v.len() <= MAX_POINTS {
        return v;
    }
    let step = v.len().div_ceil(MAX_POINTS);
    let last = *v.last().expect("not empty");
    let mut out: Vec<T> = v.into_iter().step_by(step).collect();
    out.push(last);
    out
}

fn load(dir: &Path, only: &[u8]) -> anyhow::Result<Vec<Track>> {
    let events = read_events(dir)?;
    let mut tracks = Vec::new();
    for (sysid, table) in read_truth_dir(dir)? {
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
        let mut track = Track {
            sysid,
            map: Vec::new(),
            alt: Vec::new(),
            speed: Vec::new(),
            error: Vec::new(),
            waypoints: Vec::new(),
        };
        for i in 0..table.rows.len() {
            let Some(t) = t[i] else { continue };
            if let (Some(n), Some(e)) = (n[i], e[i]) {
                track.map.push((e, n));
            }
            if let Some(d) = d[i] {
                track.alt.push((t, -d));
            }
            if let (Some(a), Some(b), Some(c)) = (vn[i], ve[i], vd[i]) {
                track.speed.push((t, (a * a + b * b + c * c).sqrt()));
            }
            if let Some(x) = err[i] {
                track.error.push((t, x));
            }
        }
        for ev in events.iter().filter(|ev| ev.sysid == sysid) {
            if let EventRecord::MissionUploaded {
                waypoints_ned_m, ..
            } = &ev.event
            {
                track.waypoints = waypoints_ned_m.iter().map(|p| (p[1], p[0])).collect();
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

/// The colour of track `i` of `n`: a qualitative palette for a few, hues
/// from red to violet for many (not all the way round, so that the first
/// and last differ).
fn colour(i: usize, n: usize) -> RGBColor {
    if n <= LEGEND_MAX {
        let c = Palette99::pick(i).to_rgba();
        RGBColor(c.0, c.1, c.2)
    } else {
        let (r, g, b) = HSLColor(0.85 * i as f64 / n as f64, 0.75, 0.42).rgb();
        RGBColor(r, g, b)
    }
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

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, tracks: &[Track]) -> anyhow::Result<()> {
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
    draw_map(&left, tracks)?;
    let panels = right.split_evenly((3, 1));
    draw_series(&panels[0], tracks, "altitude above origin (m)", |t| &t.alt)?;
    draw_series(&panels[1], tracks, "ground speed (m/s)", |t| &t.speed)?;
    draw_series(&panels[2], tracks, "tracking error (m)", |t| &t.error)?;
    Ok(())
}

fn line_width(n: usize) -> u32 {
    if n <= 20 { 2 } else { 1 }
}

fn draw_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    tracks: &[Track],
) -> anyhow::Result<()> {
    let n = tracks.len();
    let points = || {
        tracks
            .iter()
            .flat_map(|t| t.map.iter().chain(&t.waypoints).copied())
    };
    let (mut x0, mut x1) = range(points().map(|p| p.0));
    let (mut y0, mut y1) = range(points().map(|p| p.1));
    // Equal metres per pixel on both axes: widen the narrower range to the
    // plotting area's aspect (its size less the label areas and margins).
    let (w, h) = area.dim_in_pixel();
    let (pw, ph) = (
        f64::from(w.saturating_sub(90)).max(1.0),
        f64::from(h.saturating_sub(90)).max(1.0),
    );
    let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (x0, x1) = (cx - scale * pw / 2.0, cx + scale * pw / 2.0);
    (y0, y1) = (cy - scale * ph / 2.0, cy + scale * ph / 2.0);
    let mut chart = ChartBuilder::on(area)
        .caption("map (north up)", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("east (m)")
        .y_desc("north (m)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(plot_err)?;
    let width = line_width(n);
    let mark = if n <= 20 { 5 } else { 3 };
    for (i, t) in tracks.iter().enumerate() {
        let c = colour(i, n);
        let series = chart
            .draw_series(LineSeries::new(
                t.map.iter().copied(),
                c.stroke_width(width),
            ))
            .map_err(plot_err)?;
        if n <= LEGEND_MAX {
            series
                .label(format!("sysid {}", t.sysid))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
        if let (Some(&start), Some(&end)) = (t.map.first(), t.map.last()) {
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
    if n <= LEGEND_MAX {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(plot_err)?;
    }
    Ok(())
}

fn draw_series<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    tracks: &[Track],
    what: &str,
    series: impl Fn(&Track) -> &Vec<(f64, f64)>,
) -> anyhow::Result<()> {
    let n = tracks.len();
    let all = || tracks.iter().flat_map(|t| series(t).iter().copied());
    let (t0, t1) = range(all().map(|p| p.0));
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
    for (i, t) in tracks.iter().enumerate() {
        chart
            .draw_series(LineSeries::new(
                series(t).iter().copied(),
                colour(i, n).stroke_width(line_width(n)),
            ))
            .map_err(plot_err)?;
    }
    Ok(())
}
