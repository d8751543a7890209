//! The command line's grammar (clap) and the dispatch to each subcommand.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use mavswarm::scenario::Scenario;
use mavswarm::text::count_of;

use super::out::Out;
use super::{batch, bench, params, plot, run, summary, validate, view};

/// MAVLink software-in-the-loop emulator for heterogeneous drone fleets.
#[derive(Debug, Parser)]
#[command(version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Cmd>,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Run a fleet in real time (or accelerated with --speed).
    Run(run::RunArgs),
    /// Run a scenario as fast as possible, without sockets: N copies over
    /// sweeps, across all cores, with a CSV summary per run.
    Batch(batch::BatchArgs),
    /// Print the MAVLink parameters of an airframe (built-in name or params
    /// file): name, params-file key, type, value.
    Params {
        /// A built-in airframe (quad, hexa, plane, rover, rover_skid, boat)
        /// or a params TOML path.
        airframe: String,
    },
    /// Measure: vehicle-steps per second per kind and thread count, then
    /// fleets with sockets on 127.0.0.1 (largest holding real time, CPU and
    /// memory per vehicle, datagrams per second).
    Bench(bench::BenchArgs),
    /// Check a scenario and its params files, then exit; or, with
    /// --report, run every model and autopilot check against its reference
    /// and print the validation report (Markdown; exit 1 on a failure).
    Validate {
        /// The scenario TOML.
        #[arg(required_unless_present = "report", conflicts_with = "report")]
        scenario: Option<PathBuf>,
        /// Run the validation report instead of checking a scenario.
        #[arg(long)]
        report: bool,
        /// With --report: write the report to FILE (the verdict line still
        /// goes to standard output).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Plot a recording: trajectories on a map, altitude, speed and
    /// tracking error over time, on one PNG or SVG sheet.
    Plot(plot::PlotArgs),
    /// Print a recording's run summary as a table.
    Summary {
        /// The recording directory.
        dir: PathBuf,
    },
    /// Serve a recording (made with `run --record DIR`) in the live view's
    /// page, with a time slider: `view http://127.0.0.1:PORT/`.
    View(view::ViewArgs),
    /// Convert a mission between QGC .plan and WPL 110 (.waypoints), by
    /// file extension.
    Convert {
        /// The mission file to read.
        input: PathBuf,
        /// The mission file to write.
        output: PathBuf,
    },
}

/// The line every help page ends with, built from `airframe::BUILTIN` so
/// it names every built-in airframe (tests/repo/cli_help.rs).
fn airframes_help() -> String {
    let names: Vec<&str> = mavswarm::airframe::BUILTIN
        .iter()
        .map(|(n, _)| *n)
        .collect();
    format!(
        "Built-in airframes: {} (anywhere a params file is accepted; `mavswarm params NAME` lists one's parameters).\nDocumentation: README.md and docs/ (docs/README.md is the index).",
        names.join(", ")
    )
}

/// Parses the command line with the airframe list after every help page.
pub fn parse_cli() -> Cli {
    let help = airframes_help();
    let cmd = Cli::command()
        .after_help(help.clone())
        .mut_subcommands(|s| s.after_help(help.clone()));
    Cli::from_arg_matches(&cmd.get_matches()).unwrap_or_else(|e| e.exit())
}

/// `mavswarm validate SCENARIO`: loads it and says `ok` with its size.
fn validate_scenario(scenario: &Path) -> ExitCode {
    match Scenario::load(scenario) {
        Ok(s) => {
            Out::new().line(&format!(
                "{}: ok, {}",
                scenario.display(),
                count_of(s.vehicles.len(), "vehicle")
            ));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("mavswarm: {e}");
            ExitCode::from(2)
        }
    }
}

/// `mavswarm convert IN OUT`: a mission from one file format to another.
fn convert(input: &Path, output: &Path) -> ExitCode {
    match mavswarm::mission_file::load(input).and_then(|p| mavswarm::mission_file::save(&p, output))
    {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mavswarm: {e}");
            ExitCode::from(2)
        }
    }
}

/// Runs the subcommand the command line names (`run` without one).
pub fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        None => run::run(run::RunArgs::default_speed()),
        Some(Cmd::Run(args)) => run::run(args),
        Some(Cmd::Batch(args)) => batch::run(args),
        Some(Cmd::Params { airframe }) => params::run(&airframe),
        Some(Cmd::Bench(args)) => bench::run(&args),
        Some(Cmd::Plot(args)) => plot::run(&args),
        Some(Cmd::Summary { dir }) => summary::run(&dir),
        Some(Cmd::View(args)) => view::run(&args),
        Some(Cmd::Validate {
            report: true, out, ..
        }) => validate::run(out.as_deref()),
        Some(Cmd::Validate {
            report: false,
            out: Some(_),
            ..
        }) => {
            eprintln!("mavswarm: validate: --out needs --report");
            Ok(ExitCode::from(2))
        }
        Some(Cmd::Validate {
            scenario: Some(scenario),
            ..
        }) => Ok(validate_scenario(&scenario)),
        Some(Cmd::Validate { .. }) => unreachable!("clap requires a scenario without --report"),
        Some(Cmd::Convert { input, output }) => Ok(convert(&input, &output)),
    }
}
