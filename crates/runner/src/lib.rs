//! # flexarm (runner)
//!
//! The `flexarm` binary's library: subcommands, scene files, the identify → design →
//! closed-loop pipeline, metrics and MCAP logging. `main.rs` only calls [`cli::main`].

pub mod cli;
pub mod commands;
pub mod mcap_log;
pub mod pipeline;
pub mod plot;
pub mod scene;
