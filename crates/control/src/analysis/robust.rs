//! Robust-stability test (23): `|Δm(jω)| < 1/|T0(jω)|` for all ω.
//!
//! ```text
//! nominal loop G = P0·C  →  T0 = G/(1 + G)        (H = 1)
//! perturbed plant P       →  Δm = P/P0 − 1         (exact delays)
//! ratio(ω) = (1/|T0|)/|Δm| = |1 + G| / (|G|·|Δm|)  → pass iff min over the grid > 1
//! ```
//! Only a sufficient condition when `Δm` is stable (the paper's assumption); the grid is the
//! caller's (the default [`FreqGrid`] is dense enough for the paper's plants).

use num_complex::Complex64;

use super::margins::refined_grid;
use super::{FreqGrid, OpenLoop};
use crate::error::{Error, Result};
use crate::quasi::DelayTf;

/// Outcome of the test (23) over a frequency grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustStability {
    /// `min_ω ratio > 1`.
    pub passed: bool,
    /// The smallest `(1/|T0|)/|Δm|` over the grid.
    pub min_ratio: f64,
    /// Frequency of the smallest ratio (rad/s).
    pub worst_freq_rad_s: f64,
}

/// Test (23) with `Δm = P/P0 − 1` for a perturbed plant `P` and the nominal plant `P0` of
/// the loop `nominal = P0·C`.
///
/// # Errors
/// [`Error::InvalidParameter`] for an invalid grid.
pub fn robust_stability(
    nominal: &OpenLoop,
    nominal_plant: &DelayTf,
    perturbed_plant: &DelayTf,
    grid: &FreqGrid,
) -> Result<RobustStability> {
    let tau = nominal_plant
        .num
        .max_delay_s()
        .max(perturbed_plant.num.max_delay_s());
    robust_stability_with(
        nominal,
        |w| perturbed_plant.freq_response(w) / nominal_plant.freq_response(w) - 1.0,
        grid,
        tau,
    )
}

/// Test (23) with any multiplicative perturbation `Δm(jω)`; `delay_s` is the largest delay
/// in `Δm` (the grid is refined so that it rotates by at most 0.25 rad per step).
///
/// # Errors
/// [`Error::InvalidParameter`] for an invalid grid or a negative `delay_s`;
/// [`Error::Numerical`] when `Δm` is not finite on the grid.
pub fn robust_stability_with(
    nominal: &OpenLoop,
    delta_m: impl Fn(f64) -> Complex64,
    grid: &FreqGrid,
    delay_s: f64,
) -> Result<RobustStability> {
    grid.validate()?;
    crate::error::check_non_negative("delay_s", delay_s)?;
    let tau = delay_s + nominal.transfer().num.max_delay_s() + nominal.transfer().den.max_delay_s();
    let mut best = RobustStability {
        passed: true,
        min_ratio: f64::INFINITY,
        worst_freq_rad_s: grid.min_rad_s,
    };
    for w in refined_grid(&grid.frequencies(), tau)? {
        let g = nominal.freq_response(w);
        let dm = delta_m(w);
        if !(dm.re.is_finite() && dm.im.is_finite()) {
            return Err(Error::Numerical {
                what: format!("multiplicative perturbation is not finite at ω = {w} rad/s"),
            });
        }
        let t0_inv = if g.norm().is_finite() {
            (1.0 + g).norm() / g.norm()
        } else {
            1.0
        };
        let ratio = t0_inv / dm.norm();
        if ratio < best.min_ratio {
            best.min_ratio = ratio;
            best.worst_freq_rad_s = w;
        }
    }
    best.passed = best.min_ratio > 1.0;
    Ok(best)
}
