//! Shared helpers of the workspace-level regression suite in `tests/`.
//!
//! The suite itself is the `tests/*.rs` files next to this folder; each file checks one
//! behaviour end to end and states its invariant in its `//!` header.

/// Relative error `|got − want| / |want|`.
#[must_use]
pub fn rel_err(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}
