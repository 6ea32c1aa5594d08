//! The true extrema of a frequency response, refined from the samples of any grid: the one
//! refinement behind every margin the tool reports (the design margins on the dense and the
//! adaptive grid, the sampled loop of a discrete controller, tune, and every cell of the VM
//! map).
//!
//! ```text
//! samples of L = N/D at increasing ω_i (any grid), with D(jω_i)
//!   ├─ unresolved_zeros: each interior local minimum of ln|D| that the parabola through it
//!   │                    and its two neighbours over-predicts at its vertex by > 0.1 (the grid
//!   │                    does not resolve it: a pole of L on or next to the imaginary axis,
//!   │                    e.g. the controller's ±jωd), located by golden section on ln|D|
//!   │                    to 1e-14 relative
//!   ├─ pole_seeds:       ωp·(1 ± 10^{-k/2}) on both sides of each such pole, from the grid's
//!   │                    spacing down to 1e-10 relative, merged into the samples
//!   └─ refine_min:       every local minimum of f = |1 + L| on the samples (the grid edges
//!                        included), in increasing order of its linear lower bound
//!                        f_i − (largest rise to a neighbour), while that bound is at or below
//!                        the best value so far: Brent's method on [ω_{i−1}, ω_{i+1}]
//! ```
//!
//! **Why the seeds bracket the dip beside a pole.** Next to a simple pole `jωp` of `L` on the
//! axis, `L(jω) ≈ c + r/(ω − ωp)`: `1 + L` runs along a straight line in `t = 1/(ω − ωp)`, so
//! `|1 + L|` is convex in `t` on each side of the pole and unimodal in `ω` there. Its minimum
//! (the dip) sits at `|ω − ωp| ≈ |r|/|1 + c|`, arbitrarily close to the pole when the residue is
//! small (a plant gain `K` far below the design's), far inside one grid step; geometric seeds
//! on each side put a sampled local minimum next to it whatever its distance, and Brent's
//! method on the unimodal bracket finds it. The gain and phase crossings beside the pole
//! (`|L| = 1` at `|ω − ωp| ≈ |r|`) fall between seeds too and are found by their sign changes.
//!
//! **Why every local minimum.** A sampled local minimum can hide a deeper, narrow dip (a
//! closed-loop pole near the axis makes `|1 + L|` V-shaped). Its linear lower bound (the
//! sampled value minus the largest rise to a neighbour) is below the dip for a V whose slope
//! the neighbours see; every local minimum whose bound can beat the best value is refined.
//!
//! Cost: one golden section (≈ 75 evaluations of `D`) per unresolved pole, 2 × ≈ 15 seeds per
//! pole, and ≈ 10–30 evaluations per refined local minimum (usually one or two).

/// A local minimum of `ln|D|` whose parabola through its neighbours over-predicts `ln|D|` at
/// the vertex by more than this is a zero the samples do not resolve.
const UNRESOLVED_LN: f64 = 0.1;
/// Ratio of consecutive seeds beside a pole (`√10`).
const SEED_RATIO: f64 = 3.162_277_660_168_379_5;
/// Closest seed to a pole, relative to its frequency.
const SEED_MIN_REL: f64 = 1e-10;
/// Relative bracket width at which the golden section locating a pole stops.
const POLE_REL_TOL: f64 = 1e-14;
/// Relative frequency tolerance of Brent's method: the value is then exact to
/// ≈ (1e-11/width)² of a smooth minimum of relative width `width`, and to ≈ 1e-11 × slope × ω
/// at the bottom of a V-shaped one (a closed-loop pole next to the axis).
const MIN_X_REL_TOL: f64 = 1e-11;
/// Brent's method also stops after a short parabolic step that changes the value by at most
/// this, relative.
const MIN_VALUE_REL_TOL: f64 = 1e-13;
/// Most iterations of the golden section and of Brent's method.
const MAX_ITER: usize = 200;

/// NaN read as `+∞` (never a minimum).
fn finite_or_inf(v: f64) -> f64 {
    if v.is_nan() { f64::INFINITY } else { v }
}

/// The zeros of `D` on or next to the imaginary axis that the samples do not resolve:
/// `(ωp, half-width of the bracket relative to ωp)` for each interior local minimum of
/// `ln_d` (`ln|D|` at `freqs`) whose three-point parabola over-predicts `ln|D|` at its vertex
/// by more than [`UNRESOLVED_LN`], located by golden section. Also returns the evaluations of
/// `ln_abs_d`.
pub(super) fn unresolved_zeros(
    ln_abs_d: &impl Fn(f64) -> f64,
    freqs: &[f64],
    ln_d: &[f64],
) -> (Vec<(f64, f64)>, usize) {
    let mut zeros = Vec::new();
    let mut evals = 0;
    let n = freqs.len();
    for i in 1..n.saturating_sub(1) {
        let (l, m, r) = (ln_d[i - 1], ln_d[i], ln_d[i + 1]);
        let (wl, wm, wr) = (freqs[i - 1], freqs[i], freqs[i + 1]);
        if m == f64::NEG_INFINITY {
            // D vanishes at a sample: the pole is there.
            zeros.push((wm, 0.5 * (wr - wl) / wm));
            continue;
        }
        if !(m < l && m <= r && l.is_finite() && r.is_finite()) {
            continue;
        }
        // The parabola through the three samples: vertex and predicted value.
        let d1 = (m - l) / (wm - wl);
        let d2 = (r - m) / (wr - wm);
        let curv = (d2 - d1) / (wr - wl); // half the second derivative
        let (wv, predicted) = if curv > 0.0 {
            let wv = (0.5 * (wl + wm) - d1 / (2.0 * curv)).clamp(wl, wr);
            (wv, m + d1 * (wv - wm) + curv * (wv - wm) * (wv - wl))
        } else {
            (wm, m)
        };
        evals += 1;
        let actual = finite_or_inf(ln_abs_d(wv));
        if actual >= predicted - UNRESOLVED_LN {
            continue;
        }
        let (wp, _) = golden(
            &|w: f64| finite_or_inf(ln_abs_d(w)),
            wl,
            wr,
            POLE_REL_TOL,
            &mut evals,
        );
        zeros.push((wp, 0.5 * (wr - wl) / wp));
    }
    (zeros, evals)
}

/// Seeds `ωp·(1 ± δ)`, `δ = δ0/√10, δ0/10, …` down to [`SEED_MIN_REL`], for each
/// `(ωp, δ0)`, inside the open band `(lo, hi)`; sorted, without duplicates.
pub(super) fn pole_seeds(poles: &[(f64, f64)], lo: f64, hi: f64) -> Vec<f64> {
    let mut seeds = Vec::new();
    for &(wp, rel) in poles {
        let mut delta = rel.min(0.5) / SEED_RATIO;
        while delta >= SEED_MIN_REL {
            for w in [wp * (1.0 - delta), wp * (1.0 + delta)] {
                if w > lo && w < hi {
                    seeds.push(w);
                }
            }
            delta /= SEED_RATIO;
        }
    }
    seeds.sort_by(f64::total_cmp);
    seeds.dedup();
    seeds
}

/// Merges extra frequencies (with their values) into increasing samples; an extra frequency
/// equal to a sample is dropped.
pub(super) fn merge<T: Copy>(
    freqs: &[f64],
    vals: &[T],
    extra_freqs: &[f64],
    extra_vals: &[T],
) -> (Vec<f64>, Vec<T>) {
    let mut f = Vec::with_capacity(freqs.len() + extra_freqs.len());
    let mut v = Vec::with_capacity(freqs.len() + extra_freqs.len());
    let (mut i, mut j) = (0, 0);
    while i < freqs.len() || j < extra_freqs.len() {
        let take_extra = j < extra_freqs.len() && (i == freqs.len() || extra_freqs[j] < freqs[i]);
        if take_extra {
            f.push(extra_freqs[j]);
            v.push(extra_vals[j]);
            j += 1;
        } else {
            if j < extra_freqs.len() && extra_freqs[j] == freqs[i] {
                j += 1;
            }
            f.push(freqs[i]);
            v.push(vals[i]);
            i += 1;
        }
    }
    (f, v)
}

/// The local minima of sampled values (the edges included; NaN counts as `+∞`), each as
/// `(linear lower bound, index, value)`: the bound is the value minus its largest rise to a
/// neighbour.
pub(super) fn local_minima(vals: &[f64]) -> Vec<(f64, usize, f64)> {
    let n = vals.len();
    let mut out = Vec::new();
    for i in 0..n {
        let v = vals[i];
        let left = (i > 0).then(|| finite_or_inf(vals[i - 1]));
        let right = (i + 1 < n).then(|| finite_or_inf(vals[i + 1]));
        if let Some(c) = candidate(left, v, right) {
            out.push((c, i, v));
        }
    }
    out
}

/// The linear lower bound `2v − max(neighbours)` when `v` is a finite local minimum of its
/// (existing) neighbours, else `None`.
pub(super) fn candidate(left: Option<f64>, v: f64, right: Option<f64>) -> Option<f64> {
    if !v.is_finite() || left.is_some_and(|l| l < v) || right.is_some_and(|r| r < v) {
        return None;
    }
    let top = left.unwrap_or(v).max(right.unwrap_or(v));
    Some(2.0 * v - top)
}

/// The minimum of `f` over `[freqs[0], freqs[last]]` from its samples `vals`: every local
/// minimum whose linear lower bound is at or below the best value so far is refined by
/// Brent's method between its neighbours, the lowest bounds first. Returns
/// `(argmin, min, evaluations of f)`.
pub(super) fn refine_min(
    f: &impl Fn(f64) -> f64,
    freqs: &[f64],
    vals: &[f64],
) -> (f64, f64, usize) {
    let (mut best_w, mut best) = (freqs.first().copied().unwrap_or(f64::NAN), f64::INFINITY);
    for (&w, &v) in freqs.iter().zip(vals) {
        if v < best {
            best = v;
            best_w = w;
        }
    }
    let mut candidates = local_minima(vals);
    refine_candidates(f, freqs, (best_w, best), &mut candidates)
}

/// From the best sample `(argmin, min)`: the candidates `(lower bound, index, value)` in
/// increasing order of their bound, each refined by Brent's method on
/// `[freqs[i − 1], freqs[i + 1]]` while its bound is at or below the best value so far.
/// Returns `(argmin, min, evaluations of f)`.
pub(super) fn refine_candidates(
    f: &impl Fn(f64) -> f64,
    freqs: &[f64],
    start: (f64, f64),
    candidates: &mut [(f64, usize, f64)],
) -> (f64, f64, usize) {
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (mut best_w, mut best) = start;
    let mut evals = 0;
    let n = freqs.len();
    for &(bound, i, value) in candidates.iter() {
        if bound > best {
            break;
        }
        let lo = freqs[i.saturating_sub(1)];
        let hi = freqs[(i + 1).min(n - 1)];
        if hi <= lo {
            continue;
        }
        let (w, v) = brent(f, lo, hi, freqs[i], value, &mut evals);
        if v < best {
            best = v;
            best_w = w;
        }
    }
    (best_w, best, evals)
}

/// Golden-section minimisation of `f` on `[lo, hi]` until the bracket is below `rel_tol`
/// relative: `(argmin, min)`.
fn golden(
    f: &impl Fn(f64) -> f64,
    mut lo: f64,
    mut hi: f64,
    rel_tol: f64,
    evals: &mut usize,
) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut x1 = hi - r * (hi - lo);
    let mut x2 = lo + r * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    *evals += 2;
    for _ in 0..MAX_ITER {
        if hi - lo <= rel_tol * hi.abs() {
            break;
        }
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - r * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + r * (hi - lo);
            f2 = f(x2);
        }
        *evals += 1;
    }
    if f1 < f2 { (x1, f1) } else { (x2, f2) }
}

/// Brent's minimisation (golden section with parabolic steps) of `f` on `[lo, hi]` from
/// `x0 ∈ [lo, hi]` with `f(x0) = f0`, to [`MIN_X_REL_TOL`] relative (or a short parabolic
/// step changing the value by at most [`MIN_VALUE_REL_TOL`]): `(argmin, min)`, never above
/// `f0`. NaN values count as `+∞`.
pub(super) fn brent(
    f: &impl Fn(f64) -> f64,
    lo: f64,
    hi: f64,
    x0: f64,
    f0: f64,
    evals: &mut usize,
) -> (f64, f64) {
    const CGOLD: f64 = 0.381_966_011_250_105_1;
    let (mut a, mut b) = (lo, hi);
    let (mut x, mut w, mut v) = (x0, x0, x0);
    let (mut fx, mut fw, mut fv) = (f0, f0, f0);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..MAX_ITER {
        let xm = 0.5 * (a + b);
        let tol1 = MIN_X_REL_TOL * x.abs() + f64::MIN_POSITIVE;
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden_step = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let e_old = e;
            if p.abs() < (0.5 * q * e_old).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                golden_step = false;
            }
        }
        if golden_step {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = finite_or_inf(f(u));
        *evals += 1;
        // A short parabolic step that changes the value by at most 1e-13 of it: the
        // parabolic steps converge superlinearly, the value is exact to that order.
        let converged = !golden_step
            && (fu - fx).abs() <= MIN_VALUE_REL_TOL * fx.abs()
            && (u - x).abs() <= 0.01 * (b - a);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
        if converged {
            break;
        }
    }
    (x, fx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_a_narrow_dip_and_an_edge_minimum() {
        let f = |x: f64| ((x - 1.3).powi(2) + 1e-8).sqrt() + 0.25;
        let mut n = 0;
        let (x, v) = brent(&f, 1.0, 2.0, 1.5, f(1.5), &mut n);
        assert!(
            (x - 1.3).abs() < 1e-6 && (v - (0.25 + 1e-4)).abs() < 1e-9,
            "{x} {v}"
        );
        let (x, v) = brent(&|x: f64| x, 1.0, 2.0, 1.0, 1.0, &mut n);
        assert!(x == 1.0 && v == 1.0);
    }

    #[test]
    fn every_local_minimum_that_may_be_deeper_is_refined() {
        // Two dips: a wide one sampled at 0.30 and a narrow V sampled at 0.35 / 0.35 that
        // reaches 0.01 between the samples.
        let f = |x: f64| {
            let wide = 0.3 + (x - 1.0).powi(2);
            let narrow = 0.01 + 10.0 * (x - 3.05).abs();
            wide.min(narrow)
        };
        let freqs: Vec<f64> = (0..41).map(|i| 0.1 * f64::from(i)).collect();
        let vals: Vec<f64> = freqs.iter().map(|&x| f(x)).collect();
        let (w, v, _) = refine_min(&f, &freqs, &vals);
        assert!(
            (w - 3.05).abs() < 1e-8 && (v - 0.01).abs() < 1e-8,
            "{w} {v}"
        );
    }

    #[test]
    fn a_pole_between_samples_is_found_and_seeded() {
        // D = (ω − 1.5) (1 + ω): a zero at 1.5 far inside a step of the grid.
        let ln_d = |w: f64| ((w - 1.5).abs() * (1.0 + w)).ln();
        let freqs: Vec<f64> = (0..50).map(|i| 0.1 + 0.0731 * f64::from(i)).collect();
        let lds: Vec<f64> = freqs.iter().map(|&w| ln_d(w)).collect();
        let (zeros, _) = unresolved_zeros(&ln_d, &freqs, &lds);
        assert_eq!(zeros.len(), 1);
        assert!((zeros[0].0 - 1.5).abs() < 1e-12, "{zeros:?}");
        let seeds = pole_seeds(&zeros, 0.1, 4.0);
        assert!(seeds.iter().any(|&w| (w / 1.5 - 1.0).abs() < 2e-10));
        assert!(seeds.windows(2).all(|p| p[0] < p[1]));
        let (f, v) = merge(&freqs, &lds, &seeds, &vec![0.0; seeds.len()]);
        assert_eq!(f.len(), freqs.len() + seeds.len());
        assert!(f.windows(2).all(|p| p[0] < p[1]) && v.len() == f.len());
    }
}
