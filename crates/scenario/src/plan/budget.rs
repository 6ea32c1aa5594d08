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
//! | closed-loop samples over every run | [`Limits::max_samples`] (default [`DEFAULT_MAX_SAMPLES`], `--max-samples`); `sim.max_samples` may only lower it | every sample of every run is kept and logged |
//! | estimated rapier CPU time | [`Limits::max_rapier_cpu_s`] (default [`DEFAULT_MAX_RAPIER_CPU_S`], `--max-rapier-cpu-s`) | segments × substeps × samples (experiment and closed loops) × [`RAPIER_SEGMENT_SUBSTEP_S`] |
//! | identification record | [`MAX_IDENT_SAMPLES`] samples, [`MAX_LINES`] lines | the record and the FRF are kept |
//! | identification | [`MAX_FIT_MODES`] modes, [`MAX_EXCITATION_NM`] N·m | the fit's parameters, a linear arm |
//!
//! The limits that protect the machine (disk, memory, time) are [`Limits`]: they are raised
//! only on the command line (`--max-samples`, `--max-rapier-cpu-s` of every command that
//! plans a scene), never by the scene, so a scene file from elsewhere cannot fill the disk
//! or run for weeks. A scene's `sim.max_samples` may only lower the sample cap. The others
//! bound inputs that no experiment needs.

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
/// Default estimated rapier CPU time of one scene (s): one hour.
pub const DEFAULT_MAX_RAPIER_CPU_S: f64 = 3600.0;
/// Rapier cost of one segment for one physics sub-step (s), measured with
/// `cargo bench -p flexarm-plant --bench plant -- rapier_cost` (time per step ÷ (segments ×
/// substeps)): 18 µs (8 segments, 4 sub-steps), 8.7 µs (8, 40), 55 µs (32, 4), 47 µs
/// (32, 40) on a 2-core machine under a load of ~6 (about a third of a core per process).
/// The constant is the lowest of the four for a whole core (8.7 µs ÷ 3): the estimate errs
/// on the short side (a long chain costs more per segment than this).
pub const RAPIER_SEGMENT_SUBSTEP_S: f64 = 3e-6;

/// The limits that protect the machine, set on the command line only (a scene may lower the
/// sample cap, never raise one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Most closed-loop samples over every run (`--max-samples`).
    pub max_samples: u64,
    /// Most estimated rapier CPU seconds, experiment and closed loops (`--max-rapier-cpu-s`).
    pub max_rapier_cpu_s: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_samples: DEFAULT_MAX_SAMPLES,
            max_rapier_cpu_s: DEFAULT_MAX_RAPIER_CPU_S,
        }
    }
}

/// The estimated rapier CPU time (s) of `samples` samples of an arm of `segments` segments
/// at `substeps` physics sub-steps per sample.
#[must_use]
pub fn rapier_cpu_s(segments: usize, substeps: usize, samples: f64) -> f64 {
    segments as f64 * substeps as f64 * samples * RAPIER_SEGMENT_SUBSTEP_S
}

/// A duration in seconds as a human reads it (s, min, h or days).
fn human_s(t: f64) -> String {
    if t < 120.0 {
        format!("{t:.1} s")
    } else if t < 7200.0 {
        format!("{:.1} min", t / 60.0)
    } else if t < 172_800.0 {
        format!("{:.1} h", t / 3600.0)
    } else {
        format!("{:.1} days", t / 86_400.0)
    }
}

/// The rapier CPU budget: the estimate of `samples` (experiment and closed loops) within
/// `limits.max_rapier_cpu_s`, else an issue at `field` with the estimate and the flag.
pub(crate) fn rapier_time(
    segments: usize,
    substeps: usize,
    samples: f64,
    limits: &Limits,
    field: FieldPath,
) -> Result<(), Issue> {
    let t = rapier_cpu_s(segments, substeps, samples);
    if t <= limits.max_rapier_cpu_s {
        return Ok(());
    }
    Err(Issue::new(
        field,
        format!(
            "the rapier backend would take about {} of CPU ({segments} segment(s) × {substeps} \
             sub-step(s) × {samples:.3e} samples × {:.1e} s); the limit is {} \
             (--max-rapier-cpu-s, default {DEFAULT_MAX_RAPIER_CPU_S} s): raise it on the \
             command line, or use fewer segments, sub-steps or samples, or the linear backend",
            human_s(t),
            RAPIER_SEGMENT_SUBSTEP_S,
            human_s(limits.max_rapier_cpu_s),
        ),
    ))
}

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

/// The closed-loop sample budget: `Σ_cases samples × controllers ≤ sim.max_samples` (the
/// command line's cap, or the scene's own lower one).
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
    let limit = if sim.max_samples_lowered {
        format!(
            "the limit is the scene's sim.max_samples = {} (a scene may only lower the cap)",
            sim.max_samples
        )
    } else {
        format!(
            "the limit is {} (--max-samples, default {DEFAULT_MAX_SAMPLES}; a scene's \
             sim.max_samples may only lower it): raise it on the command line for a longer study",
            sim.max_samples
        )
    };
    Err(Issue::new(
        field,
        format!(
            "the runs would simulate and log {total:.3e} samples ({controllers} controller(s) × \
             {per_controller} samples of the cases, ~{:.3} GB); {limit}",
            total * BYTES_PER_SAMPLE / 1e9,
        ),
    ))
}
