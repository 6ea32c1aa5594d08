//! `tune = { … }` in a `[[controller]]`: `run` tunes the proposed controller's `a`, `e`, `f`
//! (and τ) before the closed loops (the fields of `flexarm tune`'s flags).

use serde::Deserialize;

/// What the tuning minimises (`objective`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TuneObjective {
    /// 2 % settling time of the set-point step (default).
    #[default]
    Settling,
    /// IAE of the set-point step.
    Iae,
    /// Peak after a unit constant input disturbance.
    DisturbancePeak,
    /// Recovery time after that disturbance.
    DisturbanceRecovery,
}

/// The search box (`bounds`): each `[lo, hi]`, searched on a log scale; `tau_s` tunes the
/// prefilter (without it the controller's `prefilter` is kept).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TuneBounds {
    /// `a` (default [0.2, 5]).
    #[serde(default, deserialize_with = "super::pair::option_pair")]
    #[schemars(with = "Option<[f64; 2]>", transform = super::pair::no_null_default)]
    pub a: Option<[f64; 2]>,
    /// `e` (default [0.5, 10]).
    #[serde(default, deserialize_with = "super::pair::option_pair")]
    #[schemars(with = "Option<[f64; 2]>", transform = super::pair::no_null_default)]
    pub e: Option<[f64; 2]>,
    /// `f` (default [0.5, 20]).
    #[serde(default, deserialize_with = "super::pair::option_pair")]
    #[schemars(with = "Option<[f64; 2]>", transform = super::pair::no_null_default)]
    pub f: Option<[f64; 2]>,
    /// Prefilter τ (s).
    #[serde(default, deserialize_with = "super::pair::option_pair")]
    #[schemars(with = "Option<[f64; 2]>", transform = super::pair::no_null_default)]
    pub tau_s: Option<[f64; 2]>,
}

/// `tune = { objective = "settling", vm_min = 0.6, … }`. The objective is robust: the worst
/// over the nominal plant and its neighbours (K·(1 ± g/2), K·(1 ± g), Td ± 1 ..= n samples;
/// default K ±1.5 %, ±3 %, Td ±1 sample), so the tuned design does not sit where a 1 %
/// change of the plant moves the settling time; `nominal_only = true` tunes the nominal one.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TuneScene {
    /// The objective (default `"settling"`).
    #[serde(default)]
    pub objective: TuneObjective,
    /// Smallest vector margin, in [0, 1] (default 0.6).
    pub vm_min: Option<f64>,
    /// Smallest gain margin, ≥ 1 (default 2).
    pub gm_min: Option<f64>,
    /// Smallest phase margin (degrees), in [0, 180) (default 40).
    pub pm_min_deg: Option<f64>,
    /// Smallest delay margin (s), ≥ 0 (default 0).
    pub dm_min_s: Option<f64>,
    /// Relative variation v of test (23), in [0, 1) (default 0.2).
    pub robust_variation: Option<f64>,
    /// K/Td mismatch m of test (23), in [0, 10] (default 0.25).
    pub mismatch: Option<f64>,
    /// The search box.
    #[serde(default)]
    pub bounds: TuneBounds,
    /// Seed of the search (default 1).
    pub seed: Option<u64>,
    /// Evaluation budget, in 20 ..= 100000 (default 600).
    pub max_evaluations: Option<usize>,
    /// Robust objective: relative change g of the plant gain, in [0, 0.5] (default 0.03):
    /// the objective is the worst over the nominal plant and the plant with K·(1 ± g/2),
    /// K·(1 ± g) and Td ± 1 ..= `neighbourhood_delay_samples` samples.
    pub neighbourhood_gain: Option<f64>,
    /// Robust objective: largest change of the plant delay in samples, in 0 ..= 20 and below
    /// the plant's delay in samples (default 1).
    pub neighbourhood_delay_samples: Option<usize>,
    /// Tune the objective on the nominal plant only (no neighbourhood; default false; not
    /// with `neighbourhood_gain` or `neighbourhood_delay_samples`).
    #[serde(default)]
    pub nominal_only: bool,
    /// Also the trade-off curve of this many designs (2 ..= 20), drawn by `flexarm report`.
    pub pareto: Option<usize>,
}
