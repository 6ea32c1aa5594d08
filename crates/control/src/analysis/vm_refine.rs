//! The VM map's minima refined between the samples: the same refinement as the design margins
//! (module `extrema`), cell by cell, shared by the direct and the pruned kernel.
//!
//! ```text
//! per row (Td fixed), after a kernel has the sampled minimum m_k of every stable gain K_k:
//!   per block of BLOCK gains, per frequency ω_i:  c = b/D,  |1 + K c|² = 1 + 2K Re c + K²|c|²
//!     lower bound L_i (parabola's minimum over the block's gains), upper bound U_i (its
//!     larger end value): no cell of the block has a local minimum at ω_i whose linear bound
//!     2 f_i − max(f_{i−1}, f_{i+1}) could reach its m_k when 2√L_i − max(√U_{i−1}, √U_{i+1})
//!     is above the block's largest m_k  → ω_i skipped
//!   other ω_i, per stable cell: f_{i−1}, f_i, f_{i+1} exactly → a candidate when f_i is a
//!     local minimum whose bound is ≤ m_k
//!   per stable cell: its candidates, lowest bound first, refined by Brent's method on the
//!     exact |1 + K N1(jω) e^{-jωTd}/D(jω)| (e^{-jωTd} evaluated exactly)
//! ```
//! The candidates are a superset of those [`super::extrema::refine_min`] would take from the
//! full row of samples (the skip test only drops frequencies that provably cannot qualify),
//! so a cell's VM is the one of the design margins' refinement on the map's frequencies.
//! Cost: ≈ 3 parabola evaluations per (block, frequency) and 10–30 evaluations of the loop
//! per refined minimum, usually one per stable cell.

use num_complex::Complex64;

use super::extrema;
use super::vm_map::Precomputed;

/// The row's sampled values at one frequency, per cell: `|1 + K b/D|`.
#[inline]
fn value(pre: &Precomputed, row: &Row<'_>, i: usize, gain: f64) -> f64 {
    let inv = pre.inv_d2[i];
    if !inv.is_finite() {
        return f64::INFINITY;
    }
    let (x, y) = (row.dr[i] + gain * row.br[i], row.di[i] + gain * row.bi[i]);
    ((x * x + y * y) * inv).sqrt()
}

/// One row of the map: its delay and the per-frequency parts of `χ = D + K·b`.
pub(super) struct Row<'a> {
    /// Plant delay Td of the row (s).
    pub(super) delay_s: f64,
    /// `Re D`, `Im D` at the map's frequencies.
    pub(super) dr: &'a [f64],
    pub(super) di: &'a [f64],
    /// `Re b`, `Im b`, `b = N1·e^{-jωTd}`.
    pub(super) br: &'a [f64],
    pub(super) bi: &'a [f64],
}

/// The VM of every stable gain of a row, from the sampled minima `min_d2` (`|1 + G|²`):
/// refined as the module docs say and written to `vm` (0 for an unstable gain).
pub(super) fn refine_row(
    pre: &Precomputed,
    gains: &[f64],
    row: &Row<'_>,
    stable: &[bool],
    min_d2: &[f64],
    vm: &mut [f64],
) {
    let m = pre.w.len();
    let ng = gains.len();
    let mins: Vec<f64> = min_d2.iter().map(|v| v.sqrt()).collect();
    let mut candidates: Vec<Vec<(f64, usize, f64)>> = vec![Vec::new(); ng];
    // |1 + K c|² = 1 + K (2 Re c + K |c|²), c = b/D; +∞ where D = 0 (G infinite).
    let (mut cr2, mut c2) = (vec![0.0; m], vec![f64::INFINITY; m]);
    for i in 0..m {
        let inv = pre.inv_d2[i];
        if inv.is_finite() {
            cr2[i] = 2.0 * (row.br[i] * row.dr[i] + row.bi[i] * row.di[i]) * inv;
            c2[i] = (row.br[i] * row.br[i] + row.bi[i] * row.bi[i]) * inv;
        }
    }
    let any_stable = stable.iter().any(|&s| s);
    for i in 0..m {
        if !any_stable || !c2[i].is_finite() {
            continue;
        }
        // The gains at which ω_i is a sampled local minimum: f_i ≤ f_j for a neighbour j is
        // K (α + K β) ≤ 0 with α, β the differences of the parabolas' coefficients, a
        // half-line in K > 0; their intersection is an interval of the (increasing) gains,
        // widened by one gain on each side against rounding and checked exactly below.
        let (mut k_lo, mut k_hi) = (0.0f64, f64::INFINITY);
        for j in [i.wrapping_sub(1), i + 1] {
            if j >= m || !c2[j].is_finite() {
                continue; // no neighbour, or an infinite one: no constraint
            }
            let (alpha, beta) = (cr2[i] - cr2[j], c2[i] - c2[j]);
            if beta > 0.0 {
                k_hi = k_hi.min(-alpha / beta);
            } else if beta < 0.0 {
                k_lo = k_lo.max(-alpha / beta);
            } else if alpha > 0.0 {
                k_hi = 0.0;
            }
        }
        if k_lo.partial_cmp(&k_hi) == Some(std::cmp::Ordering::Greater)
            || k_lo.is_nan()
            || k_hi.is_nan()
        {
            continue;
        }
        let first = gains.partition_point(|&k| k < k_lo).saturating_sub(1);
        let last = (gains.partition_point(|&k| k <= k_hi) + 1).min(ng);
        // |1 + K c| ≥ 1 − K|c|, ≤ 1 + K|c|: the bound 2 f_i − max(f_{i±1}) is at least
        // 1 − K (2|c_i| + max |c_{i±1}|) (this drops the minima of the aliased delay ripple
        // where |G| is small).
        let nb = |j: usize| if j < m { c2[j].sqrt() } else { 0.0 };
        let spread = 2.0 * c2[i].sqrt() + nb(i.wrapping_sub(1)).max(nb(i + 1));
        for k in first..last {
            if !stable[k] || 1.0 - gains[k] * spread > mins[k] * (1.0 + 1e-9) + 1e-12 {
                continue;
            }
            let gain = gains[k];
            let v = value(pre, row, i, gain);
            let left = i.checked_sub(1).map(|l| value(pre, row, l, gain));
            let right = (i + 1 < m).then(|| value(pre, row, i + 1, gain));
            if let Some(c) = extrema::candidate(left, v, right)
                && c <= mins[k]
            {
                candidates[k].push((c, i, v));
            }
        }
    }
    for (k, &gain) in gains.iter().enumerate() {
        if !stable[k] {
            vm[k] = 0.0;
            continue;
        }
        let f = |w: f64| {
            let d = pre.den.eval(w);
            let (s, c) = (w * row.delay_s).sin_cos();
            let chi = d + gain * pre.num.eval(w) * Complex64::new(c, -s);
            chi.norm() / d.norm()
        };
        let (_, v, _) =
            extrema::refine_candidates(&f, &pre.w, (f64::NAN, mins[k]), &mut candidates[k]);
        vm[k] = v;
    }
}
