//! Whether the data resolve each fitted mode: an optimum free of bounds can still hold a
//! pair the data do not fix (a nearly cancelling pole–zero pair below the noise, placed
//! anywhere at almost no change of χ²).
//!
//! ```text
//! n-mode fit (χ², dof) ─▶ for each mode k: the (n−1)-mode model without its pair, refitted
//!                         by LM from the n-mode optimum's other parameters ─▶ χ²₋ₖ
//!   F_k = ((χ²₋ₖ − χ²)/4) / (χ²/dof)            (the extra-sum-of-squares F-test)
//!   p_k = P(F(4, dof) > F_k)                      (f_survival_4, closed form)
//!   resolved ⇔ p_k ≤ SIGNIFICANCE_P and both frequencies' σ/ω ≤ MAX_REL_FREQ_SIGMA
//! ```
//! `χ²₋ₖ` is the lower of the model without the pair before the refit and the refit's
//! optimum (at most [`DROP_ONE_ITERATIONS`] LM iterations), the latter only when it is free of bounds and kept the other modes where they
//! were (each frequency within [`SAME_MODE_REL`]): a refit that moves another pair into the
//! removed one's place fits without that other pair, and would make a real mode look
//! redundant beside a spurious one. [`crate::fit_order`] refuses a fixed order with an
//! unresolved mode ([`crate::Error::NotResolved`]) and never chooses such an order in
//! `"auto"`, naming the mode in a warning.

use flexarm_control::PlantModel;

use super::{FitOptions, Identified, chi2_of, fit_continuing};
use crate::error::{Error, Result};
use crate::frf::Frf;
use crate::lm::LmOptions;

/// A mode is significant when removing it raises χ² by more than chance would with this
/// probability (the F-test's p-value).
pub const SIGNIFICANCE_P: f64 = 1e-3;

/// A mode is resolved only when both of its frequencies are known to this relative standard
/// error (5 %: five times the acceptance's 1 % on noise-free data).
pub const MAX_REL_FREQ_SIGMA: f64 = 0.05;

/// The significance of one fitted mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSignificance {
    /// The mode, 1-based (as in the table's `mode k`).
    pub mode: usize,
    /// χ² of the fit without this mode (`χ²₋ₖ`).
    pub chi2_without: f64,
    /// χ² of the fit with every mode.
    pub chi2: f64,
    /// Degrees of freedom of the fit with every mode.
    pub dof: usize,
    /// `F = ((χ²₋ₖ − χ²)/4) / (χ²/dof)`.
    pub f_statistic: f64,
    /// `P(F(4, dof) > F)`.
    pub p_value: f64,
    /// The larger of the two frequencies' `σ/ω` (∞ when undetermined).
    pub rel_sigma_freq: f64,
}

impl ModeSignificance {
    /// Whether the data resolve the mode: significant at [`SIGNIFICANCE_P`] and both
    /// frequencies within [`MAX_REL_FREQ_SIGMA`].
    #[must_use]
    pub fn resolved(&self) -> bool {
        self.p_value <= SIGNIFICANCE_P && self.rel_sigma_freq <= MAX_REL_FREQ_SIGMA
    }

    /// Why the mode is not resolved, in words (empty when it is).
    #[must_use]
    pub fn reason(&self) -> String {
        let mut why = Vec::new();
        if self.p_value > SIGNIFICANCE_P {
            why.push(format!(
                "removing it raises χ² only from {:.4e} to {:.4e} (F = {:.3} on 4 and {} dof, \
                 p = {:.3e} > {SIGNIFICANCE_P:e})",
                self.chi2, self.chi2_without, self.f_statistic, self.dof, self.p_value
            ));
        }
        if self.rel_sigma_freq > MAX_REL_FREQ_SIGMA {
            why.push(format!(
                "its frequency's relative σ is {:.3e} > {MAX_REL_FREQ_SIGMA}",
                self.rel_sigma_freq
            ));
        }
        why.join("; ")
    }
}

/// `P(F > f)` for `F ~ F(4, dof)`: with `x = 4f/(4f + dof)` and `b = dof/2`, the regularised
/// incomplete beta `I_x(2, b)` is `1 − (1 − x)^b (1 + b x)`, so the survival is
/// `(1 − x)^b (1 + b x)`. `1` for `f ≤ 0`, `0` for `f = ∞`.
#[must_use]
pub fn f_survival_4(f: f64, dof: usize) -> f64 {
    if f.is_nan() || f <= 0.0 {
        return 1.0;
    }
    if f.is_infinite() || dof == 0 {
        return if dof == 0 { 1.0 } else { 0.0 };
    }
    let d = dof as f64;
    let b = d / 2.0;
    let x = 4.0 * f / (4.0 * f + d);
    // (1 − x)^b = (d/(4f + d))^b, in logs for large b.
    let ln_tail = -b * (4.0 * f / d).ln_1p();
    (ln_tail.exp() * (1.0 + b * x)).clamp(0.0, 1.0)
}

/// The most LM iterations of a drop-one refit: removing a mode the data do not show leaves
/// the others almost at their optimum (a few iterations); removing one they need makes LM
/// wander, and its χ² stays far above the threshold either way.
pub const DROP_ONE_ITERATIONS: usize = 40;

/// A drop-one refit stops when a step lowers χ² by less than this, relative: the F-test
/// needs χ²₋ₖ to a few digits, not to round-off.
pub const DROP_ONE_FTOL: f64 = 1e-8;

/// A drop-one refit keeps the other modes when each of their frequencies moved by at most
/// this much (relative, in log).
pub const SAME_MODE_REL: f64 = 0.05;

/// Whether `b`'s modes are `a`'s, each frequency within [`SAME_MODE_REL`].
fn same_modes(a: &PlantModel, b: &PlantModel) -> bool {
    let near = |x: f64, y: f64| (x / y).ln().abs() <= SAME_MODE_REL;
    a.modes.len() == b.modes.len()
        && a.modes.iter().zip(&b.modes).all(|(p, q)| {
            near(p.antiresonance_rad_s, q.antiresonance_rad_s)
                && near(p.resonance_rad_s, q.resonance_rad_s)
        })
}

/// The significance of every mode of `id`, a fit of `frf` with `options` (the same weights).
///
/// # Errors
/// Only what [`fit_continuing`] returns for malformed data; a drop-one refit that fails is
/// replaced by the model without the pair before the refit.
pub fn mode_significance(
    frf: &Frf,
    options: &FitOptions,
    id: &Identified,
) -> Result<Vec<ModeSignificance>> {
    let n = id.model.modes.len();
    let chi2 = id.quality.chi2;
    let dof = id.quality.dof;
    (0..n)
        .map(|k| {
            let mut without: PlantModel = id.model.clone();
            without.modes.remove(k);
            let mut chi2_without = chi2_of(frf, options, &without);
            let refit = fit_continuing(
                frf,
                &FitOptions {
                    n_modes: n - 1,
                    initial: Some(without.clone()),
                    lm: LmOptions {
                        max_iterations: DROP_ONE_ITERATIONS,
                        ftol: DROP_ONE_FTOL,
                        ..options.lm
                    },
                    ..options.clone()
                },
                None,
            );
            match refit {
                // Only a refit that kept the other modes where they were: one that moved a
                // mode into the removed one's place is a fit without another mode.
                Ok(r) if same_modes(&without, &r.model) => {
                    chi2_without = chi2_without.min(r.quality.chi2);
                }
                Ok(_)
                | Err(Error::AtBound { .. } | Error::NotConverged { .. } | Error::Control(_)) => {}
                Err(e) => return Err(e),
            }
            let f_statistic = if chi2 > 0.0 {
                ((chi2_without - chi2) / 4.0) / (chi2 / dof as f64)
            } else if chi2_without > chi2 {
                f64::INFINITY
            } else {
                0.0
            };
            let (m, s) = (&id.model.modes[k], &id.std_err.modes[k]);
            let rel = |sigma: f64, w: f64| {
                if sigma.is_finite() {
                    sigma / w
                } else {
                    f64::INFINITY
                }
            };
            let rel_sigma_freq = rel(s.antiresonance_rad_s, m.antiresonance_rad_s)
                .max(rel(s.resonance_rad_s, m.resonance_rad_s));
            Ok(ModeSignificance {
                mode: k + 1,
                chi2_without,
                chi2,
                dof,
                f_statistic,
                p_value: f_survival_4(f_statistic, dof),
                rel_sigma_freq,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form against the F(4, d) density `∝ x (1 + 4x/d)^{-(d+4)/2}` integrated
    /// numerically (Simpson) and normalised by its own total, and against the χ²(4) limit.
    #[test]
    fn f_survival_matches_the_integrated_density() {
        for dof in [10usize, 60, 500] {
            let d = dof as f64;
            let density = |x: f64| x * (1.0 + 4.0 * x / d).powf(-(d + 4.0) / 2.0);
            // ∫_a^b by Simpson on n intervals.
            let simpson = |a: f64, b: f64, n: usize| {
                let h = (b - a) / n as f64;
                let mut s = density(a) + density(b);
                for i in 1..n {
                    let w = if i % 2 == 1 { 4.0 } else { 2.0 };
                    s += w * density(a + h * i as f64);
                }
                s * h / 3.0
            };
            let top = 200.0;
            let total = simpson(0.0, top, 100_000);
            for f in [0.5, 1.0, 2.5, 5.0, 8.0] {
                let tail = simpson(f, top, 100_000) / total;
                let got = f_survival_4(f, dof);
                assert!(
                    (got - tail).abs() <= 1e-6 * tail.max(1e-12) + 1e-12,
                    "dof {dof}, F {f}: {got} vs {tail}"
                );
            }
        }
        // Large dof: F(4, d)·4 → χ²(4), whose survival at X is e^{-X/2}(1 + X/2).
        let x: f64 = 18.4668;
        let chi = (-x / 2.0).exp() * (1.0 + x / 2.0);
        assert!((f_survival_4(x / 4.0, 1_000_000_000) - chi).abs() < 1e-5 * chi);
        assert_eq!(f_survival_4(0.0, 100), 1.0);
        assert_eq!(f_survival_4(-1.0, 100), 1.0);
        assert_eq!(f_survival_4(f64::INFINITY, 100), 0.0);
    }
}
