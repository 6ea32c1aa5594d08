//! The pruned per-row kernel of the VM map: the same numbers as the direct kernel of
//! [`super::vm_map`] for a fraction of the work.
//!
//! ```text
//! per row (Td fixed), b(ω) = N1(jω)·e^{-jωTd} (the same recurrence as the direct kernel)
//! winding:  Im χ = Im D + K·Im b is monotone in K at each ω, so the gains with Im χ ≥ 0
//!           form a prefix or a suffix of the (increasing) gains, found by bisection with
//!           the very expression of the direct kernel; between two frequencies only the
//!           gains in the symmetric difference of the two sets change sign (≤ 2 intervals)
//!           → their crossings of the negative real axis, exactly as the direct kernel
//! VM:       only for the stable gains, in blocks of BLOCK gains:
//!           |1 + G|² = 1 + 2K·Re c + K²·|c|²,  c = b/D   (a parabola in K)
//!           its minimum over the block's gain range is a lower bound at that ω; when it is
//!           above the block's current minima (slack 1e-6 relative), the ω is skipped.
//!           A first pass over every SEED_STRIDE-th frequency seeds the minima.
//! then:     `vm_refine::refine_row` (the same call as the direct kernel's) refines them.
//! ```
//! The unstable-pole counts are bit for bit those of the direct kernel (the sign decisions
//! and the crossing products are the same floating-point expressions); a VM can differ
//! from the direct one only if a skipped frequency is below the bound by more than the
//! slack, far beyond the rounding of either (the tests compare the two maps).

use std::sync::atomic::AtomicBool;

use super::vm_map::{Precomputed, STOP_POLL_FREQS, stopped, unstable_count};
use num_complex::Complex64;

/// Gains per block of the VM pruning.
const BLOCK: usize = 8;
/// Stride of the seeding pass.
const SEED_STRIDE: usize = 16;
/// A frequency is skipped for a block when its lower bound times `1 − PRUNE_SLACK` is above
/// the block's largest current minimum.
const PRUNE_SLACK: f64 = 1e-6;
/// Lower bounds below this are never trusted (`|1 + G|²` near 0: cancellation).
const PRUNE_FLOOR: f64 = 1e-9;

/// The gains (indices) where `Im χ = di + K·bi ≥ 0`, as a half-open interval.
fn upper_set(gains: &[f64], di: f64, bi: f64) -> (usize, usize) {
    let n = gains.len();
    if bi > 0.0 {
        // Non-decreasing in K: a suffix.
        (gains.partition_point(|&k| di + k * bi < 0.0), n)
    } else if bi < 0.0 {
        // Non-increasing in K: a prefix.
        (0, gains.partition_point(|&k| di + k * bi >= 0.0))
    } else if di >= 0.0 {
        (0, n)
    } else {
        (0, 0)
    }
}

pub(super) fn fill_rows_pruned(
    pre: &Precomputed,
    gains: &[f64],
    rows: &[f64],
    step_s: f64,
    (vm, unstable): (&mut [f64], &mut [u32]),
    stop: Option<&AtomicBool>,
) {
    let Some(&first) = rows.first() else {
        return;
    };
    let m = pre.w.len();
    let ng = gains.len();
    let dr: Vec<f64> = pre.d.iter().map(|z| z.re).collect();
    let di: Vec<f64> = pre.d.iter().map(|z| z.im).collect();
    let mut rot: Vec<Complex64> = pre
        .w
        .iter()
        .map(|&w| Complex64::from_polar(1.0, -w * first))
        .collect();
    let step: Vec<Complex64> = pre
        .w
        .iter()
        .map(|&w| Complex64::from_polar(1.0, -w * step_s))
        .collect();
    let (mut br, mut bi) = (vec![0.0; m], vec![0.0; m]);
    let mut crossings = vec![0i64; ng];
    let mut min_d2 = vec![f64::INFINITY; ng];
    let mut stable = vec![false; ng];
    let blocks = ng.div_ceil(BLOCK);
    // Per block: the gain range, and the largest current minimum over its stable gains
    // (−∞ when it has none: never evaluated).
    let mut block_max = vec![f64::NEG_INFINITY; blocks];
    for (r, &delay_s) in rows.iter().enumerate() {
        if stopped(stop) {
            return;
        }
        for k in 0..m {
            let b = pre.n1[k] * rot[k];
            br[k] = b.re;
            bi[k] = b.im;
        }
        // Winding: sign events only.
        crossings.fill(0);
        let mut prev = upper_set(gains, di[0], bi[0]);
        for i in 1..m {
            let cur = upper_set(gains, di[i], bi[i]);
            if cur != prev {
                let mut e = [prev.0, prev.1, cur.0, cur.1];
                e.sort_unstable();
                for k in (e[0]..e[1]).chain(e[2]..e[3]) {
                    let gain = gains[k];
                    let (xp, yp) = (dr[i - 1] + gain * br[i - 1], di[i - 1] + gain * bi[i - 1]);
                    let (x, y) = (dr[i] + gain * br[i], di[i] + gain * bi[i]);
                    if (yp >= 0.0) != (y >= 0.0) {
                        let cross = xp * y - yp * x;
                        if yp >= 0.0 && cross > 0.0 {
                            crossings[k] += 1;
                        } else if yp < 0.0 && cross < 0.0 {
                            crossings[k] -= 1;
                        }
                    }
                }
            }
            prev = cur;
        }
        let last = m - 1;
        for (k, &gain) in gains.iter().enumerate() {
            let z0 = (dr[0] + gain * br[0], di[0] + gain * bi[0]);
            let zl = (dr[last] + gain * br[last], di[last] + gain * bi[last]);
            let count = unstable_count(pre, z0, zl, crossings[k]);
            unstable[r * ng + k] = count;
            stable[k] = count == 0;
        }
        // VM of the stable gains.
        min_d2.fill(f64::INFINITY);
        for (b, bm) in block_max.iter_mut().enumerate() {
            let has = stable[b * BLOCK..((b + 1) * BLOCK).min(ng)]
                .iter()
                .any(|&s| s);
            *bm = if has {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            };
        }
        let mut visit = |i: usize, prune: bool| {
            let inv = pre.inv_d2[i];
            if !inv.is_finite() {
                return; // G infinite: |1 + G| is not a minimum there
            }
            // c = b/D: |1 + K c|² = 1 + K (2 Re c + K |c|²).
            let cr = (br[i] * dr[i] + bi[i] * di[i]) * inv;
            let c2 = (br[i] * br[i] + bi[i] * bi[i]) * inv;
            for (b, bm) in block_max.iter_mut().enumerate() {
                if *bm == f64::NEG_INFINITY {
                    continue;
                }
                let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(ng));
                if prune {
                    let kv = if c2 > 0.0 {
                        (-cr / c2).clamp(gains[lo], gains[hi - 1])
                    } else {
                        gains[lo]
                    };
                    let bound = 1.0 + kv * (2.0 * cr + kv * c2);
                    if bound > PRUNE_FLOOR && bound * (1.0 - PRUNE_SLACK) > *bm {
                        continue;
                    }
                }
                let mut top = f64::NEG_INFINITY;
                for k in lo..hi {
                    if !stable[k] {
                        continue;
                    }
                    let gain = gains[k];
                    let (x, y) = (dr[i] + gain * br[i], di[i] + gain * bi[i]);
                    let d2 = (x * x + y * y) * inv;
                    if d2 < min_d2[k] {
                        min_d2[k] = d2;
                    }
                    top = top.max(min_d2[k]);
                }
                *bm = top;
            }
        };
        for i in (0..m).step_by(SEED_STRIDE) {
            visit(i, false);
        }
        for i in 0..m {
            if i % STOP_POLL_FREQS == 0 && stopped(stop) {
                return;
            }
            if i % SEED_STRIDE != 0 {
                visit(i, true);
            }
        }
        let row = super::vm_refine::Row {
            delay_s,
            dr: &dr,
            di: &di,
            br: &br,
            bi: &bi,
        };
        let out = &mut vm[r * ng..(r + 1) * ng];
        super::vm_refine::refine_row(pre, gains, &row, &stable, &min_d2, out);
        for (rot, step) in rot.iter_mut().zip(&step) {
            *rot *= step;
        }
    }
}
