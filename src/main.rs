//! The `mavswarm` command line: parses arguments, loads the scenario, binds
//! the links and runs. All printing and process exit codes live in
//! [`cli`]; this file starts the logger, dispatches and reports errors.

use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    match cli::command::dispatch(cli::command::parse_cli()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("mavswarm: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes joined by `: `, leaving out a cause whose text
/// the message already holds (an error that prints its source, as most of
/// ours do, would otherwise say it twice: `No such file or directory (os
/// error 2): No such file or directory (os error 2)`).
fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let t = cause.to_string();
        if out.contains(&t) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&t);
    }
    out
}
