//! The work budget of a scene: every size that drives memory or time has an upper bound,
//! checked before any work starts, so `check` refuses a scene that would run out of memory
//! or for days, naming the field, the limit and the estimate.
//!
//! | size | limit | why |
//! |---|---|---|
//! | scene file | [`MAX_SCENE_BYTES`](crate::scene::MAX_SCENE_BYTES) (read by the scene) | a scene is a page of text, not a data file |
//! | arm segments | [`MAX_SEGMENTS`] (linear), [`MAX_RAPIER_SEGMENTS`] (rapier) | the chain's eigen-analysis is O(n³); rapier's step grows with n |
//! | physics sub-steps | [`MAX_SUBSTEPS`] | rapier time per sample |
//! | delays | [`MAX_DELAY_SAMPLES`] samples each | delay-line memory, the margins' frequency grid |
//! | controllers, cases, runs | [`MAX_CONTROLLERS`], [`MAX_CASES`], [`MAX_RUNS`] | one closed loop per pair |
//! | closed-loop samples over every run | `sim.max_samples` (default [`DEFAULT_MAX_SAMPLES`]) | every sample of every run is kept and logged |
//! | identification record | [`MAX_IDENT_SAMPLES`] samples, [`MAX_LINES`] lines | the record and the FRF are kept |
//! | identification | [`MAX_FIT_MODES`] modes, [`MAX_EXCITATION_NM`] N·m | the fit's parameters, a linear arm |
//!
//! `sim.max_samples` is the one limit a user may legitimately want higher (a long study):
//! raise it in the scene; the others bound inputs that no experiment needs.

use super::SimPlan;
use crate::scene::{FieldPath, Issue};

/// Most arm segments on the linear backend.
pub const MAX_SEGMENTS: usize = 64;
/// Most arm segments on the rapier backend.
pub const MAX_RAPIER_SEGMENTS: usize = 32;
/// Most physics sub-steps per sample.
pub const MAX_SUBSTEPS: u32 = 1000;
/// Longest delay (samples) of each delay line.
pub const MAX_DELAY_SAMPLES: f64 = 1e6;
/// Most controllers.
pub const MAX_CONTROLLERS: usize = 64;
/// Most cases.
pub const MAX_CASES: usize = 256;
/// Most (controller, case) runs.
pub const MAX_RUNS: usize = 1024;
/// Default budget of closed-loop samples over every run (about 1 GB of kept signals).
pub const DEFAULT_MAX_SAMPLES: u64 = 10_000_000;
/// Largest identification record (samples, every period).
pub const MAX_IDENT_SAMPLES: u64 = 10_000_000;
/// Most excited lines.
pub const MAX_LINES: u32 = 10_000;
/// Largest excitation peak torque (N·m): beyond it no arm stays linear (and numbers overflow).
pub const MAX_EXCITATION_NM: f64 = 1e6;
/// Most flexible modes a fit may ask for.
pub const MAX_FIT_MODES: usize = 8;
/// Bytes kept per closed-loop sample (t, r, y, u, d and about eight controller signals).
pub const BYTES_PER_SAMPLE: f64 = 104.0;

/// `n ≤ max`, else an issue naming `field`, the value and the limit.
pub(crate) fn at_most(n: f64, max: f64, field: FieldPath, what: &str) -> Result<(), Issue> {
    if n <= max {
        Ok(())
    } else {
        Err(Issue::new(
            field,
            format!("{what} is {}; the limit is {}", count(n), count(max)),
        ))
    }
}

/// A count as an integer when it is one (and not huge), else in scientific notation.
fn count(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{x:.0}")
    } else {
        format!("{x:.4e}")
    }
}

/// The segment limit of a backend.
#[must_use]
pub fn max_segments(backend: flexarm_plant::Backend) -> usize {
    match backend {
        flexarm_plant::Backend::Rapier => MAX_RAPIER_SEGMENTS,
        flexarm_plant::Backend::Linear => MAX_SEGMENTS,
    }
}

/// `what` with the backend it is limited on, e.g. "the number of segments on the rapier
/// backend".
pub(crate) fn on_backend(what: &str, backend: flexarm_plant::Backend) -> String {
    format!("{what} on the {backend} backend")
}

/// Samples of a run of `duration_s` at `dt_s`, or `None` when it is not a finite count below
/// 2^53.
#[must_use]
pub fn samples_of(duration_s: f64, dt_s: f64) -> Option<u64> {
    let n = (duration_s / dt_s + 1e-9).floor() + 1.0;
    (n.is_finite() && (1.0..9.0e15).contains(&n)).then_some(n as u64)
}

/// The closed-loop sample budget: `Σ_cases samples × controllers ≤ max_samples`.
pub(crate) fn loop_samples(
    sim: &SimPlan,
    per_controller: u64,
    controllers: usize,
    field: FieldPath,
) -> Result<(), Issue> {
    let total = per_controller as f64 * controllers as f64;
    if total <= sim.max_samples as f64 {
        return Ok(());
    }
    Err(Issue::new(
        field,
        format!(
            "the runs would simulate and log {total:.3e} samples ({controllers} controller(s) × \
             {per_controller} samples of the cases, ~{:.3} GB); the limit is sim.max_samples = {} \
             (raise it in [sim] for a longer study)",
            total * BYTES_PER_SAMPLE / 1e9,
            sim.max_samples
        ),
    ))
}
