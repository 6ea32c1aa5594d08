//! Exit codes of every command: 0 ok, 1 an expectation failed, 2 error (bad flags, bad input,
//! failed computation, interruption).

/// Exit code for success.
pub const EXIT_OK: u8 = 0;
/// Exit code when a run completed but an expectation failed.
pub const EXIT_EXPECTATION_FAILED: u8 = 1;
/// Exit code for errors (bad flags, bad input, failed computation, interruption).
pub const EXIT_ERROR: u8 = 2;
