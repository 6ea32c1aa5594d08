//! # flexarm-tune
//!
//! Tuning the paper's design: choose `a`, `e`, `f` (and the prefilter τ) for the best
//! closed-loop response that keeps the robustness asked for. Its own crate because of its
//! optimiser ([`argmin`]): only the scenario layer and the runner tune, so the pure math of
//! `flexarm-control` (and every crate that needs only it) builds without it.
//!
//! ```text
//! TuneProblem { base DesignParams (model K̂, T̂d, R̂0, ωd, ε), plant P (nominal), dt, T }
//! TuneSpec    { objective, constraints, bounds, seed, budget, neighbourhood }
//!   x = (a, e, f[, τ]) in log-scaled bounds  ─▶ evaluate (evaluate.rs):
//!     SmithDesign ─ C1 ─▶ OpenLoop(P·C1): exact-delay margins (adaptive grid), verdict
//!                      ─▶ test (23) for each parameter of P at ×(1 ± v)
//!                      ─▶ test (23) for the K/Td mismatch: P0 = model (rigid when R̂ = 1),
//!                         P = model with K̂(1 + m), T̂d(1 + m) and the plant's R0
//!     only when every constraint holds: the discrete controller at dt on the exact-ZOH
//!     linear plant (the simulation of `flexarm design`) ─▶ nominal objective
//!       ─▶ the same on each neighbour (Neighbourhood: K·(1 ± g/2), K·(1 ± g), Td ± 1..n
//!          samples; discretised once per run) ─▶ robust objective = the worst of them
//!   search (search.rs): seeded Latin hypercube ─▶ Nelder–Mead (argmin) from the best
//!     starts ─▶ polish; infeasible points cost 1e6 + their normalised violations
//!   verify: the best feasible points, in order, re-checked on the dense grid of
//!     `analyze uncertainty` until one passes
//! ```
//! The minimised objective is the **robust** one: the worst over the nominal plant and its
//! neighbours ([`Neighbourhood`], default K ±1.5 %, ±3 % and Td ±1 sample). A cliff of the
//! objective (the settling time jumps when the overshoot leaves the 2 % band) then lies at
//! the edge of the neighbourhood, not at the nominal plant; [`Evaluation::neighbours`] and
//! [`Evaluation::sensitivity`] (worst over nominal) report how much the objective moves
//! over it. [`Neighbourhood::NONE`] tunes the nominal objective (the pre-robust result).
//!
//! Deterministic for a seed: the sampling is seeded, the local searches are independent and
//! their results are merged in a fixed order whatever the thread schedule.

pub mod error;
mod evaluate;
mod search;

pub use evaluate::perturbations;
pub use evaluate::{Constraint, Evaluation, NeighbourObjective, Violation};
pub use search::{
    TuneOutcome, evaluate_design, pareto, pareto_from, pareto_from_with_stop, tune, tune_with_stop,
};

pub use error::{Error, Result};

use flexarm_control::design::DesignParams;
use flexarm_control::plant_model::PlantModel;

/// What the tuning minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// 2 % settling time of the unit set-point step (s).
    Settling,
    /// Integral of the absolute error of the unit set-point step.
    Iae,
    /// Peak `|y|` after a unit constant input disturbance.
    DisturbancePeak,
    /// Time until `|y|` stays within 2 % of that peak (s).
    DisturbanceRecovery,
}

impl Objective {
    /// Every objective, in the order of the command line.
    pub const ALL: [Self; 4] = [
        Self::Settling,
        Self::Iae,
        Self::DisturbancePeak,
        Self::DisturbanceRecovery,
    ];

    /// The name used by the command line and the scene.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Settling => "settling",
            Self::Iae => "iae",
            Self::DisturbancePeak => "disturbance_peak",
            Self::DisturbanceRecovery => "disturbance_recovery",
        }
    }

    /// The objective of a name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.name() == name)
    }
}

/// The robustness every tuned design must keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraints {
    /// Smallest vector margin `min |1 + G|` (in [0, 1]; default 0.6).
    pub vm_min: f64,
    /// Smallest gain margin (≥ 1; default 2). A loop without phase crossing has an infinite one.
    pub gm_min: f64,
    /// Smallest phase margin (degrees, in [0, 180); default 40).
    pub pm_min_deg: f64,
    /// Smallest delay margin (s, ≥ 0; default 0: not constrained).
    pub dm_min_s: f64,
    /// Relative variation v of each plant parameter in test (23) (in [0, 1); default 0.2;
    /// 0: not tested).
    pub robust_variation: f64,
    /// Relative increase m of K and Td in the mismatch test (23) (in [0, 10]; default 0.25;
    /// 0: not tested).
    pub mismatch: f64,
}

impl Default for Constraints {
    fn default() -> Self {
        Self {
            vm_min: 0.6,
            gm_min: 2.0,
            pm_min_deg: 40.0,
            dm_min_s: 0.0,
            robust_variation: 0.2,
            mismatch: 0.25,
        }
    }
}

impl Constraints {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: f64, ok: bool, allowed: &str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(Error::invalid(name, v, allowed))
            }
        };
        check(
            "vm_min",
            self.vm_min,
            (0.0..=1.0).contains(&self.vm_min),
            "in [0, 1]",
        )?;
        check("gm_min", self.gm_min, self.gm_min >= 1.0, ">= 1")?;
        check(
            "pm_min_deg",
            self.pm_min_deg,
            (0.0..180.0).contains(&self.pm_min_deg),
            "in [0, 180)",
        )?;
        check("dm_min_s", self.dm_min_s, self.dm_min_s >= 0.0, ">= 0")?;
        check(
            "robust_variation",
            self.robust_variation,
            (0.0..1.0).contains(&self.robust_variation),
            "in [0, 1)",
        )?;
        check(
            "mismatch",
            self.mismatch,
            (0.0..=10.0).contains(&self.mismatch),
            "in [0, 10]",
        )
    }
}

/// The plants around the nominal one on which the objective is also evaluated: the
/// **robust objective** is the worst value over the nominal plant and these neighbours.
///
/// A design tuned on the nominal plant alone sits where the objective is best, which for the
/// settling time is often where the overshoot just reaches the 2 % band: a 1 % change of the
/// plant then moves the response out of the band and the settling time jumps (+25 % on the
/// paper's arm). The neighbours are the plant with its gain `K` at `K·(1 ± g/2)` and
/// `K·(1 ± g)`, and its delay `Td` at `Td ± k·dt` for `k = 1 ..= n` (whole samples of the
/// loop, as the linear plant needs), each changed alone; the controller, its model and the
/// constraints stay those of the nominal plant. The neighbours are simulated only for a
/// design that meets every constraint. The default, `g = 0.03` and `n = 1`, adds six
/// simulations per feasible design.
///
/// The worst case over a neighbourhood sits on its edge (the optimum moves until the worst
/// neighbour's overshoot reaches the band), so the default samples the gain at ±1.5 % and
/// ±3 % for a design that holds at ±1 % and ±2 % with room to spare, not at the limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbourhood {
    /// Relative change `g` of the plant gain, in `[0, 0.5]` (default 0.03; 0: not varied).
    pub gain_rel: f64,
    /// Largest change `n` of the plant delay in samples, in `0 ..= 20` (default 1; 0: not
    /// varied); `Td − n·dt` must stay > 0.
    pub delay_samples: usize,
}

/// Largest [`Neighbourhood::delay_samples`] accepted.
pub const MAX_NEIGHBOURHOOD_DELAY_SAMPLES: usize = 20;

/// The largest relative change `g` of the plant gain in a neighbourhood.
pub const MAX_NEIGHBOURHOOD_GAIN_REL: f64 = 0.5;

impl Default for Neighbourhood {
    fn default() -> Self {
        Self {
            gain_rel: 0.03,
            delay_samples: 1,
        }
    }
}

impl Neighbourhood {
    /// The nominal plant only (the objective of the nominal design).
    pub const NONE: Self = Self {
        gain_rel: 0.0,
        delay_samples: 0,
    };

    /// Whether there is no neighbour (the objective is the nominal one).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.gain_rel == 0.0 && self.delay_samples == 0
    }

    /// The neighbours as `(gain factor, delay change in samples)`, in this order: the gain
    /// at `1 − g, 1 − g/2, 1 + g/2, 1 + g`, then the delay at `−1, +1, −2, +2, …` samples.
    #[must_use]
    pub fn points(&self) -> Vec<(f64, i64)> {
        let mut out = Vec::new();
        if self.gain_rel > 0.0 {
            let g = self.gain_rel;
            for factor in [1.0 - g, 1.0 - 0.5 * g, 1.0 + 0.5 * g, 1.0 + g] {
                out.push((factor, 0));
            }
        }
        for k in 1..=self.delay_samples as i64 {
            out.push((1.0, -k));
            out.push((1.0, k));
        }
        out
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `neighbourhood_gain` or
    /// `neighbourhood_delay_samples`.
    pub fn validate(&self) -> Result<()> {
        if !(self.gain_rel.is_finite()
            && (0.0..=MAX_NEIGHBOURHOOD_GAIN_REL).contains(&self.gain_rel))
        {
            return Err(Error::invalid(
                "neighbourhood_gain",
                self.gain_rel,
                format!("in [0, {MAX_NEIGHBOURHOOD_GAIN_REL}]"),
            ));
        }
        if self.delay_samples > MAX_NEIGHBOURHOOD_DELAY_SAMPLES {
            return Err(Error::invalid(
                "neighbourhood_delay_samples",
                self.delay_samples as f64,
                format!("in 0 ..= {MAX_NEIGHBOURHOOD_DELAY_SAMPLES}"),
            ));
        }
        Ok(())
    }
}

/// A closed interval `[lo, hi]` with `0 < lo ≤ hi` (searched on a log scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end (> 0).
    pub lo: f64,
    /// Upper end (≥ `lo`).
    pub hi: f64,
}

impl Range {
    /// A range; not checked (see [`Bounds::validate`]).
    #[must_use]
    pub const fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    fn validate(&self, name: &str) -> Result<()> {
        if !(self.lo.is_finite() && self.lo > 0.0) {
            return Err(Error::invalid(
                format!("{name}.lo"),
                self.lo,
                "finite and > 0",
            ));
        }
        if !(self.hi.is_finite() && self.hi >= self.lo) {
            return Err(Error::invalid(
                format!("{name}.hi"),
                self.hi,
                format!("finite and >= lo = {}", self.lo),
            ));
        }
        Ok(())
    }

    /// The point at `u ∈ [0, 1]` of the log scale.
    fn at(&self, u: f64) -> f64 {
        (self.lo.ln() + u.clamp(0.0, 1.0) * (self.hi.ln() - self.lo.ln())).exp()
    }

    /// The log-scale coordinate of `x` (clamped to [0, 1]).
    fn coordinate(&self, x: f64) -> f64 {
        if self.hi <= self.lo {
            return 0.5;
        }
        ((x.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())).clamp(0.0, 1.0)
    }
}

/// The search box of the parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Pole `a`.
    pub a: Range,
    /// `e` of `s² + e s + f`.
    pub e: Range,
    /// `f` of `s² + e s + f`.
    pub f: Range,
    /// The prefilter time constant τ (s): `None` keeps the base design's prefilter
    /// (automatic by default), `Some` tunes it.
    pub tau_s: Option<Range>,
}

impl Default for Bounds {
    fn default() -> Self {
        Self {
            a: Range::new(0.2, 5.0),
            e: Range::new(0.5, 10.0),
            f: Range::new(0.5, 20.0),
            tau_s: None,
        }
    }
}

impl Bounds {
    /// Checks every range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the range end (`a.lo`, `tau_s.hi`, …).
    pub fn validate(&self) -> Result<()> {
        self.a.validate("a")?;
        self.e.validate("e")?;
        self.f.validate("f")?;
        if let Some(t) = &self.tau_s {
            t.validate("tau_s")?;
        }
        Ok(())
    }

    fn ranges(&self) -> Vec<Range> {
        let mut r = vec![self.a, self.e, self.f];
        r.extend(self.tau_s);
        r
    }
}

/// Largest evaluation budget accepted.
pub const MAX_EVALUATIONS: usize = 100_000;

/// What to tune for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TuneSpec {
    /// The objective.
    pub objective: Objective,
    /// The constraints.
    pub constraints: Constraints,
    /// The search box.
    pub bounds: Bounds,
    /// Seed of the global sampling.
    pub seed: u64,
    /// Evaluation budget: at most this many designs per tuning run, the verification of the
    /// best candidates included (a trade-off curve makes one run per point); ≥ 20, default 600.
    pub max_evaluations: usize,
    /// The plants of the robust objective besides the nominal one
    /// ([`Neighbourhood::NONE`]: the nominal objective).
    pub neighbourhood: Neighbourhood,
}

impl Default for TuneSpec {
    fn default() -> Self {
        Self {
            objective: Objective::Settling,
            constraints: Constraints::default(),
            bounds: Bounds::default(),
            seed: 1,
            max_evaluations: 600,
            neighbourhood: Neighbourhood::default(),
        }
    }
}

impl TuneSpec {
    /// Checks the constraints, the bounds and the budget.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.constraints.validate()?;
        self.bounds.validate()?;
        self.neighbourhood.validate()?;
        if !(20..=MAX_EVALUATIONS).contains(&self.max_evaluations) {
            return Err(Error::invalid(
                "max_evaluations",
                self.max_evaluations as f64,
                format!("in 20 ..= {MAX_EVALUATIONS}"),
            ));
        }
        Ok(())
    }
}

/// The design problem: everything but the tuned parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneProblem {
    /// The design template: model gain K̂, delay T̂d, `R̂0` (or none), ωd, ε and the
    /// prefilter (replaced by τ when [`Bounds::tau_s`] is set); `a`, `e`, `f` are tuned.
    pub base: DesignParams,
    /// The plant's nominal model: margins, verdict, the ±v tests and the simulation.
    pub plant: PlantModel,
    /// Sample time of the discrete controller and the linear plant (s).
    pub dt_s: f64,
    /// Length of the simulated step (s; `flexarm design` uses 40).
    pub duration_s: f64,
}

impl TuneProblem {
    /// Checks the plant, the sample time and the duration (the design parameters are
    /// checked per candidate).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field; [`Error::Control`] for an invalid
    /// plant (naming its field).
    pub fn validate(&self) -> Result<()> {
        self.plant.validate()?;
        error::check_positive("dt_s", self.dt_s)?;
        error::check_positive("duration_s", self.duration_s)?;
        if self.duration_s < 10.0 * self.dt_s {
            return Err(Error::invalid(
                "duration_s",
                self.duration_s,
                format!(">= 10 dt_s = {}", 10.0 * self.dt_s),
            ));
        }
        Ok(())
    }
}
