//! The repository's own rules: the docs against the code, the layer rule,
//! the command line's help, the size of source files.
//!
//! One test binary (`cargo test --release --test repo`; one module per
//! area, `cargo test --release --test repo MODULE::` for one of them), so
//! that the build links a few binaries instead of one per file.

mod cli_help;
mod docs;
mod layers;
mod sizes;
