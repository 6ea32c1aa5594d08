//! # flexarm (runner)
//!
//! The `flexarm` command line only: flag parsing, one module per subcommand, printing and
//! exit codes. The work is done by [`flexarm_scenario`] (scene → plan → pipeline → MCAP log)
//! and [`flexarm_report`] (figures and studies). `main.rs` only calls [`cli::main`].

pub mod cli;
pub mod commands;
pub mod exit;
pub mod files;
#[cfg(feature = "live")]
pub mod live;
#[cfg(not(feature = "live"))]
#[path = "live_off.rs"]
pub mod live;
pub mod live_options;
pub mod output;
