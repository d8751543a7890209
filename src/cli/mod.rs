//! Subcommands of the binary beyond `run` and `validate`.

pub mod args;
pub mod bench;
pub mod plot;
pub mod summary;
pub mod validate;
