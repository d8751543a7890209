//! `mavswarm validate --report [--out FILE]`: the validation report
//! (`mavswarm::validate`) as Markdown, exit 1 when a check fails.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;

use mavswarm::validate::Report;

/// Runs every check and prints (or writes to `out`) the report.
///
/// # Errors
/// The report file cannot be written (named).
pub fn run(out: Option<&Path>) -> anyhow::Result<ExitCode> {
    let report = Report::run();
    let text = report.markdown();
    let (pass, fail) = report.counts();
    match out {
        Some(path) => {
            std::fs::write(path, &text).with_context(|| format!("writing {}", path.display()))?;
            println!(
                "validation: {pass} passed, {fail} failed; report in {}",
                path.display()
            );
        }
        None => {
            // A closed pipe just ends the report.
            let _ = std::io::stdout().lock().write_all(text.as_bytes());
        }
    }
    for c in report.failures() {
        eprintln!(
            "mavswarm: FAIL {}: {}: measured {}, reference {}, tolerance {}",
            c.group, c.name, c.measured, c.reference, c.tolerance
        );
    }
    Ok(if fail == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
