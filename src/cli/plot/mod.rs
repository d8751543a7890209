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
use plotters::prelude::*;

mod draw;
mod tracks;

use draw::draw;
use tracks::load;

/// The font every text on the sheet uses.
static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Largest fleet that gets a legend; beyond it the colours speak alone.
const LEGEND_MAX: usize = 12;
/// Largest ratio of the biggest track's extent to the smallest's that one
/// shared map shows; beyond it, one map per vehicle.
pub const SCALE_SPLIT: f64 = 10.0;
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
