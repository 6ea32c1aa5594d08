//! Command-line interface: parses flags, validates them into typed values, and dispatches
//! to one module per subcommand under [`crate::commands`].
//!
//! Exit codes: [`crate::exit`].

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::commands;
use crate::exit::{EXIT_ERROR, EXIT_OK};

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
    /// Write a scene's identification excitation (the multisine) as CSV or JSON, to play
    /// on a real drive.
    Excitation(commands::excitation::ExcitationArgs),
    /// Validate scene files without running them.
    Check(commands::check::CheckArgs),
    /// Robustness studies: VM map over (K, Td), parameter uncertainty vs 1/|T0|.
    Analyze(commands::analyze::AnalyzeArgs),
    /// Run a scene and write its figures (SVG), index.html and report.json to a folder.
    Report(commands::report::ReportArgs),
    /// Grid or Monte Carlo sweep of scene parameters, one JSON line per point.
    Sweep(commands::sweep::SweepArgs),
    /// Write a scene's discrete controller as JSON or as C99 source (init/step).
    Export(commands::export::ExportArgs),
    /// Stability fraction and metric distributions of sweep JSON lines.
    SweepSummary(commands::sweep::SweepSummaryArgs),
    /// Compare the `run --json` output of two runs: every metric, its change, flipped
    /// expectations; exit 1 when one got worse beyond the tolerance.
    Diff(commands::diff::DiffArgs),
    /// Print the JSON Schema of scene files (for editors), or the scene reference (Markdown).
    Schema(commands::schema::SchemaArgs),
    /// Print a shell completion script (bash, zsh, fish, powershell, elvish).
    Completions(commands::completions::CompletionsArgs),
    /// Print the man page, or write one page per subcommand to a folder.
    Man(commands::completions::ManArgs),
    /// Tune a, e, f (and τ) of a scene's proposed controller for the fastest response that
    /// keeps the margins and robustness asked for.
    Tune(commands::tune::TuneArgs),
}

/// Entry point of the binary: parses the command line, runs it, prints an error once
/// (with its causes) and maps the outcome to an exit code.
#[must_use]
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => {
            // clap prints help/version to stdout with exit 0, usage errors to stderr with 2.
            // Help or version that cannot be written (`--help > /dev/full`) is a failure too.
            let printed = err.print();
            let code = if err.use_stderr() || printed.is_err() {
                EXIT_ERROR
            } else {
                EXIT_OK
            };
            return ExitCode::from(code);
        }
    };
    // Every command takes SIGINT, SIGTERM and SIGHUP through the graceful path: long loops
    // poll the flag, and a command that finishes after a signal still exits 2.
    let stop = commands::stop_flag();
    let outcome = run(cli);
    let interrupted = stop.load(std::sync::atomic::Ordering::SeqCst);
    // A closed stdout (`| head`) stops the output, never the verdict: the work's own exit
    // code stands (a failed expectation is still 1, an error still 2). Any other write
    // failure is an error.
    if let Some(e) = crate::output::take_error()
        && e.kind() != std::io::ErrorKind::BrokenPipe
    {
        crate::errln!("error: cannot write to standard output: {e}");
        return ExitCode::from(EXIT_ERROR);
    }
    match outcome {
        Ok(_) if interrupted => {
            crate::errln!("error: interrupted");
            ExitCode::from(EXIT_ERROR)
        }
        Ok(code) => ExitCode::from(code),
        Err(err) => {
            // Library errors print their cause in their own message and do not chain it again,
            // so `{:#}` shows each cause once.
            crate::errln!("error: {err:#}");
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
        Command::Excitation(args) => commands::excitation::run(&args),
        Command::Check(args) => commands::check::run(&args),
        Command::Analyze(args) => commands::analyze::run(&args),
        Command::Report(args) => commands::report::run(&args),
        Command::Sweep(args) => commands::sweep::run(&args),
        Command::Export(args) => commands::export::run(&args),
        Command::SweepSummary(args) => commands::sweep::summary(&args),
        Command::Diff(args) => commands::diff::run(&args),
        Command::Schema(args) => commands::schema::run(&args),
        Command::Completions(args) => commands::completions::completions(&args),
        Command::Man(args) => commands::completions::man(&args),
        Command::Tune(args) => commands::tune::run(&args),
    }
}
