//! Exact-delay analysis: crossings and margins, closed-loop stability, robust stability, VM map.
//!
//! ```text
//! PlantModel ──plant_tf──▶ P(s) = K·N_R0 e^{-Td s} / (s·D_R0)        (DelayTf, exact delay)
//! controller (SmithDesign::c1, BaselineTuning::feedback_controller)   (DelayTf)
//!        │
//!        ▼
//! OpenLoop  G = P·C = N/D   (common s^k cancelled; nothing else)
//!   ├─ margins_adaptive(FreqGrid::adaptive())  every |G| = 1 and ∠G = −180° crossing,
//!   │                      refined; GM, PM, DM, VM (adaptive grid; fast)
//!   ├─ margins(grid)       the same on a dense grid (the reference)
//!   │    both: extrema — seeds beside every pole of G on (or next to) the axis that the
//!   │          samples do not resolve (the controller's ±jωd), Brent's method at every
//!   │          local minimum of |1 + G| that may be deeper: the true extrema, not the grid's
//!   ├─ stability()         RHP zeros of χ = D + N by the argument principle (retarded χ only)
//!   └─ robust_stability    test (23): |Δm(jω)| < 1/|T0(jω)|, T0 = G/(1 + G)
//! discrete_loop(plant, C(q), dt)     a discrete controller: the sampled loop (exact ZOH of P),
//!                      its margins below Nyquist and the verdict of `sampled`: the
//!                      certified eigenvalues of the closed-loop matrix, spectral radius
//! vm_map(plant R0, C, K × Td grid)   Fig. 7: VM, with VM = 0 where the loop is unstable;
//!                      the same seeds and refinement, cell by cell (vm_refine)
//! vm_map_checked                      … and every boundary cell re-checked by the verdict
//! check_admissible(design, plant)     the parameter ranges the analysis resolves
//! sampled_band(plant, dt)             the plant a loop sampled every dt resolves: modes above
//!                      π/dt omitted (their effect below Nyquist measured), with
//!                      omission_certificate(loop, band) transferring the verdict (small gain)
//! ```
//! Every loop is capped (evaluations, grid points, iterations) and reports
//! [`Error::NotConverged`] at its cap, never a hang or an unbounded allocation.
//!
//! Benchmark figures (margins, verdict, VM map, against the numpy peer) are kept in the
//! workspace's `benches/README.md`, section *Analysis*.
//!
//! Every frequency response is evaluated with `e^{-jωT}` exactly (no Padé). The closed loop's
//! characteristic quasi-polynomial `χ = D + N` is formed from the blocks without cancellation,
//! so the stability verdict sees every mode of the interconnection (including the ones a
//! Smith predictor hides from `G`) and does not rely on the margins.

mod band;
pub mod discrete;
mod extrema;
mod jw;
mod limits;
mod margins;
mod reduced;
mod robust;
pub mod sampled;
mod stability;
mod vm_check;
mod vm_map;
mod vm_refine;
mod vm_rows;

pub use band::{
    OMISSION_MAX_MAGNITUDE_EFFECT, OMISSION_MAX_PHASE_EFFECT_DEG, SampledBand,
    omission_certificate, sampled_band,
};
pub use discrete::{QTf, discrete_block_loop, discrete_loop, plant_zoh};
pub use limits::{
    MAX_DELAY_S, MAX_DYNAMICS_FREQ_RAD_S, MAX_FREQ_DELAY_PRODUCT_RAD, check_admissible,
};
pub use margins::{
    GainCrossing, MAX_ADAPTIVE_EVALUATIONS, MAX_GRID_POINTS, MarginSummary, Margins, PhaseCrossing,
};
pub use reduced::{
    ContinuousLoop, LoopStep, PlantVerdict, VERDICT_MAX_MODES, loop_analysis, plant_verdict,
};
pub use robust::{RobustStability, robust_stability, robust_stability_with};
pub use sampled::{
    DiscreteController, MAX_ROOT_SWEEPS, MAX_SAMPLED_ORDER, UNIT_CIRCLE_TOLERANCE,
    sampled_stability,
};
pub use stability::{MAX_VERDICT_EVALUATIONS, Stability, rhp_zeros, rhp_zeros_capped};
pub use vm_check::{BoundaryCheck, CheckedVmMap, vm_map_checked, vm_map_checked_with_stop};
pub use vm_map::{STOP_POLL_FREQS, VmMap, VmMapSpec, vm_map, vm_map_direct, vm_map_with_stop};

use num_complex::Complex64;

use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::plant_model::PlantModel;
use crate::poly::Poly;
use crate::quasi::{DelayTf, QuasiPoly};

/// A logarithmic frequency grid for the margin search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreqGrid {
    /// Lowest frequency (rad/s, > 0; default `1e-3`).
    pub min_rad_s: f64,
    /// Highest frequency (rad/s, > `min_rad_s`; default `3e3`).
    pub max_rad_s: f64,
    /// Number of log-spaced points (≥ 2; default 20 000).
    pub points: usize,
}

impl Default for FreqGrid {
    fn default() -> Self {
        Self {
            min_rad_s: 1e-3,
            max_rad_s: 3e3,
            points: 20_000,
        }
    }
}

impl FreqGrid {
    /// The seeds of [`OpenLoop::margins_adaptive`]: the default band `[1e-3, 3e3]` rad/s
    /// with 60 log-spaced points (10 per decade), refined adaptively.
    #[must_use]
    pub fn adaptive() -> Self {
        Self {
            points: 60,
            ..Self::default()
        }
    }

    /// A validated grid.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `0 < min < max` (finite) and `points ≥ 2`.
    pub fn log(min_rad_s: f64, max_rad_s: f64, points: usize) -> Result<Self> {
        let g = Self {
            min_rad_s,
            max_rad_s,
            points,
        };
        g.validate()?;
        Ok(g)
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the offending field.
    pub fn validate(&self) -> Result<()> {
        check_positive("min_rad_s", self.min_rad_s)?;
        check_positive("max_rad_s", self.max_rad_s)?;
        if self.max_rad_s <= self.min_rad_s {
            return Err(Error::invalid(
                "max_rad_s",
                self.max_rad_s,
                format!("> min_rad_s = {}", self.min_rad_s),
            ));
        }
        if self.points < 2 || self.points > MAX_GRID_POINTS {
            return Err(Error::invalid(
                "points",
                self.points as f64,
                format!("in 2 ..= {MAX_GRID_POINTS}"),
            ));
        }
        Ok(())
    }

    /// The log-spaced frequencies (rad/s), increasing.
    #[must_use]
    pub fn frequencies(&self) -> Vec<f64> {
        let (l0, l1) = (self.min_rad_s.ln(), self.max_rad_s.ln());
        let n = self.points.max(2);
        (0..n)
            .map(|i| (l0 + (l1 - l0) * i as f64 / (n - 1) as f64).exp())
            .collect()
    }
}

/// The frequencies of `grid`, refined (as the dense margins and test (23) refine them) so
/// that a delay of `tau_max_s` turns by at most 0.25 rad per step; `tau_max_s = 0` keeps
/// the grid.
///
/// # Errors
/// [`Error::InvalidParameter`] for an invalid grid; [`Error::NotConverged`] beyond
/// [`MAX_GRID_POINTS`].
pub fn refined_frequencies(grid: &FreqGrid, tau_max_s: f64) -> Result<Vec<f64>> {
    grid.validate()?;
    margins::refined_grid(&grid.frequencies(), tau_max_s)
}

/// `P(s) = K/s · R0(s) · e^{-Td s}` of a validated plant model, as `K·N_R0 e^{-Td s}/(s·D_R0)`.
///
/// # Errors
/// [`Error::InvalidParameter`] when the model fails [`PlantModel::validate`].
pub fn plant_tf(plant: &PlantModel) -> Result<DelayTf> {
    plant.validate()?;
    let r0 = plant.r0();
    DelayTf::new(
        QuasiPoly::delayed(r0.num.scale(plant.gain), plant.delay_s)?,
        QuasiPoly::from_poly(&Poly::s() * &r0.den),
    )
}

/// `P(s) = K/s · e^{-Td s}` (no flexible part).
///
/// # Errors
/// [`Error::InvalidParameter`] for `gain ≤ 0` or `delay_s < 0`.
pub fn rigid_plant_tf(gain: f64, delay_s: f64) -> Result<DelayTf> {
    check_positive("gain", gain)?;
    check_non_negative("delay_s", delay_s)?;
    DelayTf::new(
        QuasiPoly::delayed(Poly::constant(gain), delay_s)?,
        QuasiPoly::from_poly(Poly::s()),
    )
}

/// An open loop `G = P·C = N/D` with exact delays (common `s^k` of `N` and `D` cancelled).
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoop {
    g: DelayTf,
    jw: jw::JwTf,
}

impl OpenLoop {
    /// From the loop transfer function; a common factor `s^k` is cancelled.
    ///
    /// # Errors
    /// [`Error::Singular`] when the loop is identically zero.
    pub fn new(g: DelayTf) -> Result<Self> {
        if g.num.is_zero() {
            return Err(Error::Singular {
                what: "open loop is identically zero".into(),
            });
        }
        let g = g.cancel_s_factors();
        Ok(Self {
            jw: jw::JwTf::new(&g),
            g,
        })
    }

    /// `G = P·C` for a plant model and a feedback controller.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid plant model; see [`Self::new`].
    pub fn from_plant(plant: &PlantModel, controller: &DelayTf) -> Result<Self> {
        Self::new(&plant_tf(plant)? * controller)
    }

    /// `G = P·C` for any plant transfer function.
    ///
    /// # Errors
    /// See [`Self::new`].
    pub fn series(plant: &DelayTf, controller: &DelayTf) -> Result<Self> {
        Self::new(plant * controller)
    }

    /// The loop transfer function `N/D`.
    #[must_use]
    pub fn transfer(&self) -> &DelayTf {
        &self.g
    }

    /// `G(jω)`, delays exact (real Horner on the even and odd parts of each term).
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64) -> Complex64 {
        self.jw.eval(freq_rad_s)
    }

    /// The closed-loop characteristic quasi-polynomial `χ = D + N`.
    #[must_use]
    pub fn characteristic(&self) -> QuasiPoly {
        &self.g.den + &self.g.num
    }

    /// Every gain and phase crossing with its margin, and the summary margins, from `G` on
    /// the dense grid `grid` (refined so that no delay turns by more than 0.25 rad per step).
    /// The reference for [`Self::margins_adaptive`], which is much faster.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid grid; [`Error::NotConverged`] when the
    /// refined grid would exceed [`MAX_GRID_POINTS`] (delays far too long for the band).
    pub fn margins(&self, grid: &FreqGrid) -> Result<Margins> {
        margins::margins(self, grid)
    }

    /// The same crossings and margins as [`Self::margins`] on the band of `seeds`, from an
    /// adaptive grid: each interval between the log-spaced seeds is split until `ln G` is
    /// resolved (close to linear over every step, no delay turning more than 1 rad per step;
    /// see the `margins` module docs), then the same detection and refinement runs on those
    /// samples. Use [`FreqGrid::adaptive`] for the default band. Also returns the evaluations
    /// of `G(jω)`, bounded by [`MAX_ADAPTIVE_EVALUATIONS`].
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid grid; [`Error::NotConverged`] when the band
    /// and the delays would need more than [`MAX_ADAPTIVE_EVALUATIONS`] evaluations.
    pub fn margins_adaptive(&self, seeds: &FreqGrid) -> Result<(Margins, usize)> {
        margins::margins_adaptive(self, seeds)
    }

    /// The number of unstable closed-loop poles (right-half-plane zeros of `χ = D + N`).
    ///
    /// # Errors
    /// [`Error::Infeasible`] for a neutral (non-retarded) `χ`; [`Error::Numerical`] when the
    /// closed loop has a pole on (or numerically at) the imaginary axis.
    pub fn stability(&self) -> Result<Stability> {
        rhp_zeros(&self.characteristic())
    }
}
