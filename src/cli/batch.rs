//! `mavswarm batch`: a scenario run as fast as possible, without sockets,
//! N copies over sweeps, with a CSV summary per run.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use mavswarm::sim::batch::{Batch, BatchError, check_jobs, shard};
use mavswarm::text::count_of;

use super::out::Out;

/// The arguments of `mavswarm batch`.
#[derive(Debug, clap::Args)]
pub struct BatchArgs {
    /// The scenario TOML (its [[script]] and missions drive the vehicles).
    scenario: PathBuf,
    /// Simulated seconds per run (default: the scenario's [sim] duration_s).
    #[arg(long, value_name = "SECONDS", value_parser = super::args::number, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Copies of every sweep point.
    #[arg(long, default_value_t = 1, value_name = "N", value_parser = super::args::whole, allow_negative_numbers = true)]
    runs: usize,
    /// Batch seed; run i gets a seed derived from (seed, i).
    #[arg(long, default_value_t = 0, value_name = "S", value_parser = super::args::whole_u64, allow_negative_numbers = true)]
    seed: u64,
    /// Override a scenario key: KEY=VALUE (sim.physics_rate_hz=500,
    /// fleet[0].count=4, env.gust_std_mps=1.5). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Sweep a key over STEPS values from FROM to TO: KEY=FROM..TO:STEPS.
    /// Repeatable; the runs cover every combination.
    #[arg(long = "sweep", value_name = "KEY=FROM..TO:STEPS")]
    sweeps: Vec<String>,
    /// Worker threads (0: one per core; at most 1024).
    #[arg(long, default_value_t = 0, value_name = "J", value_parser = super::args::whole, allow_negative_numbers = true)]
    jobs: usize,
    /// Write the summary to DIR/summary.csv instead of standard output,
    /// and each run's recording (truth, events, summary) to DIR/run-NNNN/.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// With --record: only DIR/summary.csv, no per-run recordings.
    #[arg(long, requires = "record")]
    record_summary_only: bool,
    /// Run only shard K of N (0-based, contiguous blocks of runs); shards
    /// other than 0 print no header, so their tables concatenate.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

/// `--shard K/N`: (K, N) with 0 ≤ K < N, or the message.
fn parse_shard(sh: &str) -> Result<(usize, usize), String> {
    sh.split_once('/')
        .and_then(|(k, n)| Some((k.parse::<usize>().ok()?, n.parse::<usize>().ok()?)))
        .filter(|&(k, n)| n > 0 && k < n)
        .ok_or_else(|| format!("--shard: expected K/N with 0 <= K < N, got {sh}"))
}

/// The progress bar on standard error, one step per run.
fn progress_bar(len: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
        )
        .expect("valid template"),
    );
    bar
}

/// `mavswarm batch`: plans, runs and writes the summary table.
pub fn run(args: BatchArgs) -> anyhow::Result<ExitCode> {
    if let Err(e) = check_jobs(args.jobs) {
        eprintln!("mavswarm: {e}");
        return Ok(ExitCode::from(2));
    }
    let plan = match Batch::new(
        &args.scenario,
        &args.sets,
        &args.sweeps,
        args.runs,
        args.seed,
        args.duration,
    ) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let mut specs = plan.specs();
    let mut header = true;
    if let Some(sh) = &args.shard {
        let (k, n) = match parse_shard(sh) {
            Ok(kn) => kn,
            Err(e) => {
                eprintln!("mavswarm: {e}");
                return Ok(ExitCode::from(2));
            }
        };
        specs = shard(specs, k, n);
        header = k == 0;
    }
    let bar = progress_bar(specs.len());
    let rec_dir = args.record.as_deref().filter(|_| !args.record_summary_only);
    let results = match plan.run_recorded(&specs, args.jobs, rec_dir, &|| bar.inc(1)) {
        Ok(r) => r,
        Err(BatchError::Record(e)) => {
            bar.finish_and_clear();
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(1));
        }
        Err(BatchError::Config(e)) => return Err(e.into()),
    };
    bar.finish_and_clear();
    let mut table = String::new();
    if header {
        table.push_str(&plan.header());
        table.push('\n');
    }
    for r in &results {
        table.push_str(&r.csv_row());
        table.push('\n');
    }
    write_table(args.record.as_deref(), &table, results.len())?;
    Ok(ExitCode::SUCCESS)
}

/// The summary table into DIR/summary.csv, or on standard output.
fn write_table(dir: Option<&std::path::Path>, table: &str, runs: usize) -> anyhow::Result<()> {
    match dir {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let path = dir.join("summary.csv");
            std::fs::write(&path, table).with_context(|| format!("writing {}", path.display()))?;
            eprintln!(
                "mavswarm: {}, summary in {}",
                count_of(runs, "run"),
                path.display()
            );
        }
        None => {
            // A closed pipe just ends the table (exit 0).
            Out::new().write(table, true);
        }
    }
    Ok(())
}
