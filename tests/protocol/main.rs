//! MAVLink and the edges: links, streams, hostile and fuzzed input,
//! impairment, the control endpoint, the runner, the view, recording,
//! parameters over the protocol.
//!
//! One test binary (`cargo test --release --test protocol`; one module per
//! area, `cargo test --release --test protocol MODULE::` for one of them), so
//! that the build links a few binaries instead of one per file.

#[path = "../common/mod.rs"]
mod common;

mod batched_sends;
mod control;
mod fuzz;
mod hostile;
mod impairment;
mod link;
mod params_ranges;
mod record;
mod runtime;
mod streams;
mod view;
