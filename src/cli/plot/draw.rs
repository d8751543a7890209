//! The sheet drawn from the tracks: the map (one shared or one per
//! vehicle), the three time series with their event marks, and the
//! layout of what was drawn.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::tracks::{Runs, Track};
use super::{LEGEND_MAX, SCALE_SPLIT, plot_err};

/// Most event marks labelled with their name; beyond it, marks only.
const EVENT_LABELS_MAX: usize = 40;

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

/// Draws the whole sheet on `root`.
pub(super) fn draw<DB: DrawingBackend>(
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
    let (w, h) = area.dim_in_pixel();
    let small = w < 500;
    let (label_x, label_y, cap) = if small { (30, 45, 14) } else { (40, 50, 18) };
    let ((x0, x1), (y0, y1)) = equal_scale_ranges(tracks, (w, h), (label_x, label_y, cap));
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
    let legend = legend && n <= LEGEND_MAX;
    for t in tracks {
        draw_map_track(&mut chart, t, n, legend)?;
    }
    if legend {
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

/// The map's (east, north) ranges, m: every track and waypoint, at equal
/// metres per pixel on both axes (the narrower range widened to the
/// aspect of the plotting area: the panel of `(w, h)` px less the label
/// areas `(label_x, label_y)`, the caption `cap` and the margins).
fn equal_scale_ranges(
    tracks: &[Track],
    (w, h): (u32, u32),
    (label_x, label_y, cap): (u32, u32, u32),
) -> ((f64, f64), (f64, f64)) {
    let points = || {
        tracks
            .iter()
            .flat_map(|t| t.map_points().chain(t.waypoints.iter().copied()))
    };
    let (x0, x1) = range(points().map(|p| p.0));
    let (y0, y1) = range(points().map(|p| p.1));
    let (pw, ph) = (
        f64::from(w.saturating_sub(label_y + 20 + 2 * 10)).max(1.0),
        f64::from(h.saturating_sub(label_x + cap + 10 + 2 * 10)).max(1.0),
    );
    let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        (cx - scale * pw / 2.0, cx + scale * pw / 2.0),
        (cy - scale * ph / 2.0, cy + scale * ph / 2.0),
    )
}

/// One track on the map of `n` tracks: its runs (the first labelled when
/// there is a `legend`), start ●, end × and mission waypoints ◆.
fn draw_map_track<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    t: &Track,
    n: usize,
    legend: bool,
) -> anyhow::Result<()> {
    let width = line_width(n);
    let mark = if n <= 20 { 5 } else { 3 };
    let c = t.colour;
    for (k, run) in t.map.iter().enumerate() {
        let series = chart
            .draw_series(LineSeries::new(run.iter().copied(), c.stroke_width(width)))
            .map_err(plot_err)?;
        if legend && k == 0 {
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
    Ok(())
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
