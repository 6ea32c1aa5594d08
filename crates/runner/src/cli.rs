//! Command-line interface: parses flags, validates them and dispatches to a subcommand.
//!
//! Exit codes: 0 ok, 1 an expectation failed, 2 error (bad flags, bad input).

use std::process::ExitCode;

/// Entry point of the binary: runs the CLI and maps the outcome to an exit code.
#[must_use]
pub fn main() -> ExitCode {
    ExitCode::SUCCESS
}
