//! `mavswarm view DIR`: a recording served in the live view's page.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use mavswarm::text::count_of;

use super::out::{Out, shutdown_signal};
use super::run::check_bind;

/// The arguments of `mavswarm view`.
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// The recording directory.
    dir: PathBuf,
    /// The port to serve on (0: a free one).
    #[arg(long, default_value_t = 0, value_name = "PORT", value_parser = super::args::port, allow_negative_numbers = true)]
    port: u16,
    /// The address to listen on (as `run --bind`).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1")]
    bind: std::net::IpAddr,
}

/// `mavswarm view DIR`: loads the recording, serves it until Ctrl-C.
pub fn run(args: &ViewArgs) -> anyhow::Result<ExitCode> {
    let ip = match check_bind(args.bind) {
        Ok(ip) => ip,
        Err(e) => {
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let doc = match mavswarm::view::replay::load(&args.dir) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("mavswarm: view: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    rt.block_on(async move {
        let out = Out::new();
        let addr = std::net::SocketAddr::new(ip, args.port);
        let router = mavswarm::view::replay::router(&doc);
        let (local, server) = mavswarm::http::serve_router(addr, |_| router, shutdown_signal())
            .await
            .with_context(|| format!("binding {addr}"))?;
        let n = doc["vehicles"].as_array().map_or(0, Vec::len);
        let lines = [
            format!("replay {}: {}", args.dir.display(), count_of(n, "vehicle")),
            format!("view http://{local}/"),
            "ready".to_string(),
        ];
        if !lines.iter().all(|l| out.line(l)) {
            return Ok(ExitCode::SUCCESS);
        }
        tokio::select! {
            r = server => r.context("serving the view")?,
            () = out.closed() => {}
        }
        Ok(ExitCode::SUCCESS)
    })
}
