//! A cheap certified winding count for one VM-map cell, tried before the full verdict.
//!
//! ```text
//! χ(jω) = D(jω) + K·N1(jω)·e^{-jωTd},  D = Σ p_t(jω) e^{-jωτ_t},  N1 = Σ q_t(jω) e^{-jωσ_t}
//! on a step [ω', ω]:  |χ(ν) − χ(ω)| ≤ Δω·Σ_t (|p_t|'(ω) + τ_t |p_t|(ω))
//!                                 + K·min(Δω·Σ_t (|q_t|'(ω) + (σ_t + Td)|q_t|(ω)), 2 Σ_t |q_t|(ω))
//!   (|p|(ω) = Σ |c_k| ω^k and its derivative: increasing, so their value at the step's
//!    upper end bounds them over the step)
//! bound < |χ(ω)|  ⇒ χ stays in a disk that excludes 0 ⇒ the step turns χ by the principal
//!                   argument of χ(ω)/χ(ω'), exactly
//! otherwise the step is bisected (χ evaluated exactly at the midpoint), up to a budget
//! Δarg over [0, ω_end] + the analytic tail (as the map) → n/2 − Δarg/π, an integer within 0.05
//! ```
//! Every step certified means the count is the number of right-half-plane zeros of `χ`
//! (the argument principle on the imaginary axis, the tail proven by dominance as for the
//! map); a cell that cannot be certified within the budget gets the full verdict.

use std::f64::consts::PI;

use num_complex::Complex64;

use super::vm_map::Precomputed;
use crate::quasi::{DelayTf, QuasiPoly};

/// Exact evaluations of `χ` spent on bisections per cell before giving up.
const BISECTION_BUDGET: usize = 4000;
/// Deepest bisection of one grid step.
const MAX_DEPTH: u32 = 40;
/// Relative slack on the bound (rounding of `χ` and of the bounds).
const SLACK: f64 = 1e-9;

/// `(Σ_t |p_t|(ω), Σ_t |p_t|'(ω) + τ_t |p_t|(ω))` of a quasi-polynomial at `ω ≥ 0`.
fn abs_bounds(q: &QuasiPoly, w: f64) -> (f64, f64) {
    let (mut value, mut slope) = (0.0, 0.0);
    for t in q.terms() {
        let c = t.poly.coeffs();
        let (mut v, mut d) = (0.0, 0.0);
        for k in (0..c.len()).rev() {
            d = d * w + v;
            v = v * w + c[k].abs();
        }
        value += v;
        slope += d + t.delay_s * v;
    }
    (value, slope)
}

/// Per-frequency bounds shared by every cell.
pub(super) struct Certifier<'a> {
    pre: &'a Precomputed,
    loop_tf: &'a DelayTf,
    /// `Σ|p_t|(ω_i)` of D.
    d_abs: Vec<f64>,
    /// The slope bound of D at `ω_i`.
    d_slope: Vec<f64>,
    /// `Σ|q_t|(ω_i)` of N1.
    n_abs: Vec<f64>,
    /// The slope bound of N1 at `ω_i` (without the plant delay).
    n_slope: Vec<f64>,
}

impl<'a> Certifier<'a> {
    pub(super) fn new(pre: &'a Precomputed, loop_tf: &'a DelayTf) -> Self {
        let (mut d_abs, mut d_slope, mut n_abs, mut n_slope) = (
            Vec::with_capacity(pre.w.len()),
            Vec::with_capacity(pre.w.len()),
            Vec::with_capacity(pre.w.len()),
            Vec::with_capacity(pre.w.len()),
        );
        for &w in &pre.w {
            let (a, s) = abs_bounds(&loop_tf.den, w);
            d_abs.push(a);
            d_slope.push(s);
            let (a, s) = abs_bounds(&loop_tf.num, w);
            n_abs.push(a);
            n_slope.push(s);
        }
        Self {
            pre,
            loop_tf,
            d_abs,
            d_slope,
            n_abs,
            n_slope,
        }
    }

    /// `e^{-jω_i Td}` for every frequency of the map.
    pub(super) fn rotations(&self, delay_s: f64) -> Vec<Complex64> {
        self.pre
            .w
            .iter()
            .map(|&w| Complex64::from_polar(1.0, -w * delay_s))
            .collect()
    }

    fn chi_at(&self, gain: f64, delay_s: f64, w: f64) -> Complex64 {
        self.loop_tf.den.freq_response(w)
            + gain * self.loop_tf.num.freq_response(w) * Complex64::from_polar(1.0, -w * delay_s)
    }

    /// Whether `χ` provably stays in the disk around `z_hi` over a step of `dw` ending at a
    /// frequency with the given bounds.
    #[allow(clippy::too_many_arguments)]
    fn disk_holds(
        gain: f64,
        delay_s: f64,
        dw: f64,
        d_abs: f64,
        d_slope: f64,
        n_abs: f64,
        n_slope: f64,
        z_hi: Complex64,
    ) -> bool {
        let delayed = (dw * (n_slope + delay_s * n_abs)).min(2.0 * n_abs);
        let bound = dw * d_slope + gain * delayed;
        let slack = SLACK * (bound + d_abs + gain * n_abs);
        bound + slack < z_hi.norm()
    }

    /// The argument change over `[lo, hi]` by bisection, `None` beyond the budget.
    #[allow(clippy::too_many_arguments)]
    fn bisect(
        &self,
        gain: f64,
        delay_s: f64,
        lo: f64,
        z_lo: Complex64,
        hi: f64,
        z_hi: Complex64,
        depth: u32,
        budget: &mut usize,
    ) -> Option<f64> {
        let (da, ds) = abs_bounds(&self.loop_tf.den, hi);
        let (na, ns) = abs_bounds(&self.loop_tf.num, hi);
        if Self::disk_holds(gain, delay_s, hi - lo, da, ds, na, ns, z_hi) {
            return Some((z_hi / z_lo).arg());
        }
        if depth >= MAX_DEPTH || *budget == 0 {
            return None;
        }
        *budget -= 1;
        let mid = 0.5 * (lo + hi);
        let z_mid = self.chi_at(gain, delay_s, mid);
        if z_mid.norm() == 0.0 || !z_mid.norm().is_finite() {
            return None;
        }
        let left = self.bisect(gain, delay_s, lo, z_lo, mid, z_mid, depth + 1, budget)?;
        let right = self.bisect(gain, delay_s, mid, z_mid, hi, z_hi, depth + 1, budget)?;
        Some(left + right)
    }

    /// The certified number of unstable closed-loop poles for `(gain, delay_s)`, with the
    /// rotations of [`Self::rotations`] for that delay; `None` when a step cannot be
    /// certified within the budget (or the count is not clearly an integer).
    pub(super) fn unstable_poles(
        &self,
        gain: f64,
        delay_s: f64,
        rot: &[Complex64],
    ) -> Option<u32> {
        let pre = self.pre;
        let z = |i: usize| pre.d[i] + gain * pre.n1[i] * rot[i];
        let mut prev = z(0);
        if prev.norm() == 0.0 {
            return None;
        }
        let mut delta = 0.0;
        let mut budget = BISECTION_BUDGET;
        for i in 1..pre.w.len() {
            let cur = z(i);
            let dw = pre.w[i] - pre.w[i - 1];
            delta += if Self::disk_holds(
                gain,
                delay_s,
                dw,
                self.d_abs[i],
                self.d_slope[i],
                self.n_abs[i],
                self.n_slope[i],
                cur,
            ) {
                (cur / prev).arg()
            } else {
                self.bisect(
                    gain,
                    delay_s,
                    pre.w[i - 1],
                    prev,
                    pre.w[i],
                    cur,
                    0,
                    &mut budget,
                )?
            };
            prev = cur;
        }
        delta += pre.principal_tail - (prev / pre.p0_end).arg();
        let count = pre.degree as f64 / 2.0 - delta / PI;
        let rounded = count.round();
        ((count - rounded).abs() <= 0.05 && rounded >= 0.0).then_some(rounded as u32)
    }
}
