//! Command-line interface: parses flags, validates them into typed values, and dispatches
//! to one module per subcommand under [`crate::commands`].
//!
//! Exit codes: 0 ok, 1 an expectation failed, 2 error (bad flags, bad input, failed run).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::commands;

/// Exit code for success.
pub const EXIT_OK: u8 = 0;
/// Exit code when a run completed but an expectation failed.
pub const EXIT_EXPECTATION_FAILED: u8 = 1;
/// Exit code for errors (bad flags, bad input, failed computation).
pub const EXIT_ERROR: u8 = 2;

/// flexarm — a testbed for controlling a flexible robot arm with time delay.
#[derive(Debug, Parser)]
#[command(name = "flexarm", version, about, long_about = None)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Design the paper's controller for K̂/s·R̂0·e^{-T̂d s} and print its analysis.
    Design(commands::design::DesignArgs),
    /// Run scenes: identify, design, closed loop on the arm, metrics, expectations, MCAP log.
    Run(commands::run::RunArgs),
    /// Run a scene's identification experiment and compare the fit with the nominal model.
    Identify(commands::identify::IdentifyArgs),
    /// Validate scene files without running them.
    Check(commands::check::CheckArgs),
    /// Robustness studies: VM map over (K, Td), parameter uncertainty vs 1/|T0|.
    Analyze(commands::analyze::AnalyzeArgs),
    /// Run a scene and write its figures (SVG), index.html and report.json to a folder.
    Report(commands::report::ReportArgs),
    /// Grid or Monte Carlo sweep of scene parameters, one JSON line per point.
    Sweep(commands::sweep::SweepArgs),
    /// Stability fraction and metric distributions of sweep JSON lines.
    SweepSummary(commands::sweep::SweepSummaryArgs),
}

/// Entry point of the binary: parses the command line, runs it, prints an error once
/// (with its causes) and maps the outcome to an exit code.
#[must_use]
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => {
            // clap prints help/version to stdout with exit 0, usage errors to stderr with 2.
            let code = if err.use_stderr() {
                EXIT_ERROR
            } else {
                EXIT_OK
            };
            let _ = err.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(EXIT_ERROR)
        }
    }
}

/// Runs a parsed command line; returns the exit code on success.
///
/// # Errors
/// Any failure of the subcommand, to be printed once by [`main`].
pub fn run(cli: Cli) -> anyhow::Result<u8> {
    match cli.command {
        Command::Design(args) => commands::design::run(&args),
        Command::Run(args) => commands::run::run(&args),
        Command::Identify(args) => commands::identify::run(&args),
        Command::Check(args) => commands::check::run(&args),
        Command::Analyze(args) => commands::analyze::run(&args),
        Command::Report(args) => commands::report::run(&args),
        Command::Sweep(args) => commands::sweep::run(&args),
        Command::SweepSummary(args) => commands::sweep::summary(&args),
    }
}
