//! Standard output and error that never panic: `outln!`/`out!` write to stdout, `errln!` to
//! stderr, and the first failure is remembered instead of aborting the command. At the end
//! [`crate::cli::main`] maps it: a closed stdout (`flexarm … | head`) ends quietly with the
//! work's own exit code (0, or 1 for a failed expectation, 2 for an error: the pipe may stop
//! the output, not change the verdict); any other write failure is exit 2 with a message on
//! stderr (if it can still be written).

use std::io::{self, Write};
use std::sync::Mutex;

static FIRST_ERROR: Mutex<Option<io::Error>> = Mutex::new(None);

fn remember(e: io::Error) {
    if let Ok(mut slot) = FIRST_ERROR.lock()
        && slot.is_none()
    {
        *slot = Some(e);
    }
}

/// Whether stdout already failed (later output is skipped).
#[must_use]
pub fn failed() -> bool {
    FIRST_ERROR.lock().map_or(true, |s| s.is_some())
}

/// Writes formatted text to stdout (no panic; see the module docs).
pub fn write_stdout(args: std::fmt::Arguments<'_>) {
    if failed() {
        return;
    }
    let mut out = io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush()) {
        remember(e);
    }
}

/// Writes formatted text to stderr; a failure there is ignored (nothing is left to report
/// it to), the exit code still says what happened.
pub fn write_stderr(args: std::fmt::Arguments<'_>) {
    let _ = io::stderr().lock().write_fmt(args);
}

/// The first stdout failure, taken.
#[must_use]
pub fn take_error() -> Option<io::Error> {
    FIRST_ERROR.lock().ok().and_then(|mut s| s.take())
}

/// `println!` on stdout without a panic on a closed or full stdout.
#[macro_export]
macro_rules! outln {
    () => { $crate::output::write_stdout(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::output::write_stdout(format_args!("{}\n", format_args!($($arg)*))) };
}

/// `print!` on stdout without a panic on a closed or full stdout.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::output::write_stdout(format_args!($($arg)*)) };
}

/// `eprintln!` without a panic on a closed stderr.
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => { $crate::output::write_stderr(format_args!("{}\n", format_args!($($arg)*))) };
}
