//! Crossings and margins of an open loop, like MATLAB's `allmargin`, with exact delays.
//!
//! ```text
//! samples of G(jω), either
//!   dense:    log grid (+ linear refinement so that no step rotates a delay by > 0.25 rad)
//!   adaptive: log seeds (10/decade), each step halved until ln G and ln(1 + G) are close
//!             to linear over it (midpoint test), change by ≤ 1 in log-magnitude and ≤ 2 rad
//!             in phase, and the delay spread inside N or D turns by ≤ 2 rad; doubled after
//!             an easy step; a step below 1e-7·ω is accepted (a pole/zero of G on the axis)
//!   + seeds ωp(1 ± 10^{-k/2}) beside every zero of D (pole of G) on or next to the axis
//!     that the samples do not resolve (module `extrema`: the controller's ±jωd)
//!   → gain crossings:  sign changes of ln|G|, plus local extrema of ln|G| refined by golden
//!                      section (catches a pair of crossings between two samples), Illinois
//!   → phase crossings: sign changes of Im G with Re G < 0, Illinois; a flip at an
//!                      imaginary-axis pole (|G| → ∞, Im G does not tend to 0) is skipped
//!   → VM: min |1 + G| over the samples, then Brent's method at every local minimum (grid
//!         edges included) whose linear lower bound can beat the best value (`extrema`)
//! ```
//! The seeds put samples on both sides of a pole at any distance down to 1e-10 relative, so
//! the dip of `|1 + G|` and the crossings beside the pole (all within `|r|` of it for a
//! residue `r`, far inside one grid step when the plant gain is small) are bracketed; the test
//! `analysis_true_minima` checks GM, PM, DM and VM against an independent 200,000-point
//! truth to 1e-4.
//! The adaptive samples are no proof that nothing is missed; the test
//! `analysis_adaptive_margins` checks that they find every crossing of the dense grid with
//! the same values (1e-6 relative) on the shipped scenes' loops and 1,000 random designs
//! (where the two differ, the adaptive grid found a feature narrower than the dense grid,
//! checked to be genuine: 2 of the 1,000). Both are capped ([`MAX_GRID_POINTS`],
//! [`MAX_ADAPTIVE_EVALUATIONS`]; the size is estimated before anything is allocated).
//! Definitions (`docs/paper-reference.md`, "Margins: definitions"): PM at a crossing is
//! `180° + ∠G` wrapped to `(−180°, 180°]`, the summary PM is the one smallest in magnitude;
//! GM at a phase crossing is `1/|G|`, the summary GM is the one with the smallest `|ln GM|`;
//! DM is the minimum over gain crossings of (extra lag in `[0, 360°)` reaching −1)/ω;
//! VM is `min_ω |1 + G(jω)|`.

use std::f64::consts::PI;

use num_complex::Complex64;

use super::{FreqGrid, OpenLoop, extrema};
use crate::error::{Error, Result};

/// A gain crossing `|G(jω)| = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GainCrossing {
    /// Crossing frequency (rad/s).
    pub freq_rad_s: f64,
    /// `180° + ∠G` wrapped to `(−180°, 180°]` (degrees).
    pub phase_margin_deg: f64,
    /// Extra delay that brings `G(jω)` to −1 at this frequency (s).
    pub delay_margin_s: f64,
}

/// A phase crossing `∠G(jω) = −180°` (mod 360°).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PhaseCrossing {
    /// Crossing frequency (rad/s).
    pub freq_rad_s: f64,
    /// `1/|G(jω)|` (a value below 1 is a gain-reduction margin).
    pub gain_margin: f64,
}

/// All crossings and the summary margins.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Margins {
    /// Every gain crossing, by increasing frequency.
    pub gain_crossings: Vec<GainCrossing>,
    /// Every phase crossing, by increasing frequency.
    pub phase_crossings: Vec<PhaseCrossing>,
    /// The phase crossing whose gain margin is closest to 1 (smallest `|ln GM|`), if any.
    pub gain_margin: Option<PhaseCrossing>,
    /// The gain crossing whose phase margin is smallest in magnitude, if any.
    pub phase_margin: Option<GainCrossing>,
    /// The gain crossing with the smallest delay margin, if any.
    pub delay_margin: Option<GainCrossing>,
    /// `min_ω |1 + G(jω)|`.
    pub vector_margin: f64,
    /// Frequency of the vector margin (rad/s).
    pub vector_margin_freq_rad_s: f64,
}

impl Margins {
    /// Summary gain margin (`None`: no phase crossing, infinite margin).
    #[must_use]
    pub fn gm(&self) -> Option<f64> {
        self.gain_margin.map(|c| c.gain_margin)
    }

    /// Summary gain margin in dB.
    #[must_use]
    pub fn gm_db(&self) -> Option<f64> {
        self.gm().map(|g| 20.0 * g.log10())
    }

    /// Summary phase margin (degrees; `None`: no gain crossing).
    #[must_use]
    pub fn pm_deg(&self) -> Option<f64> {
        self.phase_margin.map(|c| c.phase_margin_deg)
    }

    /// Summary delay margin (s; `None`: no gain crossing).
    #[must_use]
    pub fn dm_s(&self) -> Option<f64> {
        self.delay_margin.map(|c| c.delay_margin_s)
    }

    /// The summary margins alone (the `margins` object of the runner's design JSON).
    #[must_use]
    pub fn summary(&self) -> MarginSummary {
        MarginSummary {
            gain: self.gm(),
            gain_db: self.gm_db(),
            phase_deg: self.pm_deg(),
            delay_s: self.dm_s(),
            vector: self.vector_margin,
        }
    }
}

/// The summary margins of [`Margins`], with the keys of the design JSON (`gain`, `gain_db`,
/// `phase_deg`, `delay_s`, `vector`; `None` = no such crossing, JSON `null`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MarginSummary {
    /// [`Margins::gm`].
    pub gain: Option<f64>,
    /// [`Margins::gm_db`].
    pub gain_db: Option<f64>,
    /// [`Margins::pm_deg`] (degrees).
    pub phase_deg: Option<f64>,
    /// [`Margins::dm_s`] (s).
    pub delay_s: Option<f64>,
    /// [`Margins::vector_margin`].
    pub vector: f64,
}

/// Largest number of frequencies of a margin or robust-stability grid after refinement.
pub const MAX_GRID_POINTS: usize = 2_000_000;

/// Relative frequency tolerance of the crossing refinements.
const FREQ_REL_TOL: f64 = 1e-13;

/// Relative bracket width at which a golden-section search stops: the minimum value is then
/// exact to rounding (it is quadratic in the frequency error).
const MIN_REL_TOL: f64 = 1e-10;

/// Largest number of evaluations of `G(jω)` by [`super::OpenLoop::margins_adaptive`].
pub const MAX_ADAPTIVE_EVALUATIONS: usize = 1_000_000;

/// Largest delay phase (rad) one accepted adaptive step may add (its midpoint halves it).
const ADAPTIVE_DELAY_PHASE_RAD: f64 = 2.0;

/// Dense-grid margins: `G` on the refined log grid of `grid`, then [`from_samples`].
pub(super) fn margins(ol: &OpenLoop, grid: &FreqGrid) -> Result<Margins> {
    grid.validate()?;
    let tau_max = ol.transfer().num.max_delay_s() + ol.transfer().den.max_delay_s();
    let freqs = refined_grid(&grid.frequencies(), tau_max)?;
    let (samples, dens): (Vec<Complex64>, Vec<Complex64>) =
        freqs.iter().map(|&w| ol.jw.eval_with_den(w)).unzip();
    Ok(from_samples(ol, &freqs, &samples, &dens).0)
}

/// Adaptive margins: the `grid.points` log-spaced seeds, each interval subdivided until
/// `ln G` is resolved (see [`adaptive_samples`]), then [`from_samples`]; returns the
/// margins and the number of evaluations of `G(jω)`.
pub(super) fn margins_adaptive(ol: &OpenLoop, grid: &FreqGrid) -> Result<(Margins, usize)> {
    grid.validate()?;
    // Only the spread of the delays inside N or D can alias (a common delay is a linear
    // phase, bounded per step by the |ln(G(w+h)/G(w))| test).
    let spread = |q: &crate::quasi::QuasiPoly| q.max_delay_s() - q.min_delay_s();
    let tau = spread(&ol.transfer().num).max(spread(&ol.transfer().den));
    let (freqs, samples, dens) = adaptive_samples(ol, grid, tau)?;
    let (m, refine_evals) = from_samples(ol, &freqs, &samples, &dens);
    Ok((m, freqs.len() + refine_evals))
}

/// Samples of `G` on `[grid.min, grid.max]`: from each sample, a step `h` is accepted when
/// `G` at `w + h/2` and `w + h` satisfies `|ln|G(w+h)/G(w)|| ≤ 1`, `|Δ∠G| ≤ 2 rad`,
/// `|ln(G(w+h/2)/G(w)) − ½ ln(G(w+h)/G(w))| ≤ 0.05` (ln G is close to linear over the step),
/// the same for `ln(1 + G)` (so that the VM dip is resolved)
/// and `h·τ ≤ 2 rad` with `τ` the largest spread of the delays inside `N` or `D` (no delay
/// ripple can alias); the step is halved otherwise and doubled
/// after an easy step. Below `1e-7·w` a step is accepted anyway: that is a pole or zero of
/// `G` on the axis, where |G| is 0 or ∞ (neither a crossing nor the VM).
fn adaptive_samples(
    ol: &OpenLoop,
    grid: &FreqGrid,
    tau_max_s: f64,
) -> Result<(Vec<f64>, Vec<Complex64>, Vec<Complex64>)> {
    let (w_lo, w_hi) = (grid.min_rad_s, grid.max_rad_s);
    let g = ol.transfer();
    // The net delay of G turns its phase linearly; at most 2 rad per accepted step.
    let net_delay_s = (g.num.min_delay_s() - g.den.min_delay_s()).abs();
    let lower_bound = (w_hi - w_lo) * net_delay_s.max(tau_max_s) / ADAPTIVE_DELAY_PHASE_RAD;
    if lower_bound.is_nan() || lower_bound >= MAX_ADAPTIVE_EVALUATIONS as f64 / 2.0 {
        return Err(Error::NotConverged {
            what: format!(
                "adaptive margin grid: delays of {:.3e} s over [{w_lo:.3e}, {w_hi:.3e}] rad/s \
                 need about {:.3e} evaluations",
                net_delay_s.max(tau_max_s),
                2.0 * lower_bound
            ),
            limit: MAX_ADAPTIVE_EVALUATIONS,
        });
    }
    let h_delay = if tau_max_s > 0.0 {
        ADAPTIVE_DELAY_PHASE_RAD / tau_max_s
    } else {
        f64::INFINITY
    };
    let seeds = grid.frequencies();
    let mut freqs = vec![w_lo];
    let (z_lo, d_lo) = ol.jw.eval_with_den(w_lo);
    let mut samples = vec![z_lo];
    let mut dens = vec![d_lo];
    let mut w = w_lo;
    let mut z0 = samples[0];
    let mut h = (seeds[1] - seeds[0]).min(h_delay) / 4.0;
    let mut seed = 1;
    while w < w_hi {
        if freqs.len() + 2 > MAX_ADAPTIVE_EVALUATIONS {
            return Err(Error::NotConverged {
                what: format!(
                    "adaptive margin grid: stopped at ω = {w:.3e} rad/s of [{w_lo:.3e}, \
                 {w_hi:.3e}]; G(jω) varies too fast to resolve"
                ),
                limit: MAX_ADAPTIVE_EVALUATIONS,
            });
        }
        while seed < seeds.len() && seeds[seed] <= w {
            seed += 1;
        }
        let next_seed = seeds.get(seed).copied().unwrap_or(w_hi);
        let span = (next_seed - seeds[seed - 1]).max(f64::MIN_POSITIVE);
        let step = h.min(h_delay).min(span);
        let w1 = if w + step >= next_seed * (1.0 - 1e-12) {
            next_seed
        } else {
            w + step
        };
        let wm = 0.5 * (w + w1);
        let ((zm, dm), (z1, d1)) = (ol.jw.eval_with_den(wm), ol.jw.eval_with_den(w1));
        let lb = ln_ratio(z1, z0);
        let lm = ln_ratio(zm, z0);
        // ln G and ln(1 + G) (the distance to −1, for the VM) both close to linear.
        let (vb, vm) = (ln_ratio(1.0 + z1, 1.0 + z0), ln_ratio(1.0 + zm, 1.0 + z0));
        let curvature2 = (lm - 0.5 * lb).norm_sqr().max((vm - 0.5 * vb).norm_sqr());
        let resolved = small(lb, 1.0)
            && small(lm, 0.75)
            && small(vb, 1.0)
            && small(vm, 0.75)
            && curvature2 <= 0.0025;
        let tiny = w1 - w <= 1e-7 * w1;
        if resolved || tiny {
            freqs.push(wm);
            samples.push(zm);
            dens.push(dm);
            freqs.push(w1);
            samples.push(z1);
            dens.push(d1);
            if resolved && curvature2 <= 0.0125 * 0.0125 {
                h = 2.0 * (w1 - w);
            } else {
                h = w1 - w;
            }
            w = w1;
            z0 = z1;
        } else {
            h = 0.5 * (w1 - w);
        }
    }
    Ok((freqs, samples, dens))
}

/// `|Re l| ≤ m` and `|Im l| ≤ 2m`: a log-magnitude change of at most `m` and a phase change
/// of at most `2m` rad.
fn small(l: Complex64, m: f64) -> bool {
    l.re.abs() <= m && l.im.abs() <= 2.0 * m
}

/// `ln(a/b)` (principal branch); `±∞`/NaN parts where either is 0 or not finite.
fn ln_ratio(a: Complex64, b: Complex64) -> Complex64 {
    let r = a / b;
    Complex64::new(0.5 * r.norm_sqr().ln(), r.arg())
}

/// Crossings and margins from samples of `G` (and of its denominator `D`) at increasing
/// frequencies; also returns the evaluations of `G` spent refining.
fn from_samples(
    ol: &OpenLoop,
    freqs: &[f64],
    samples: &[Complex64],
    dens: &[Complex64],
) -> (Margins, usize) {
    let evals = std::cell::Cell::new(0usize);
    let g = |w: f64| {
        evals.set(evals.get() + 1);
        ol.freq_response(w)
    };

    // --- poles of G on (or next to) the axis that the samples do not resolve -----------
    // Seeds on both sides bracket the dip of |1 + G| and the crossings beside each.
    let ln_d: Vec<f64> = dens.iter().map(|d| d.norm().ln()).collect();
    let (zeros, den_evals) =
        extrema::unresolved_zeros(&|w: f64| ol.jw.den(w).norm().ln(), freqs, &ln_d);
    let last = freqs.len() - 1;
    let seeds = extrema::pole_seeds(&zeros, freqs[0], freqs[last]);
    let seed_samples: Vec<Complex64> = seeds.iter().map(|&w| g(w)).collect();
    let (freqs, samples) = extrema::merge(freqs, samples, &seeds, &seed_samples);
    let (freqs, samples) = (freqs.as_slice(), samples.as_slice());

    // --- gain crossings -------------------------------------------------------------
    let log_mag = |w: f64| 0.5 * g(w).norm_sqr().ln();
    let lm: Vec<f64> = samples.iter().map(|z| 0.5 * z.norm_sqr().ln()).collect();
    let mut gain_freqs = Vec::new();
    for i in 0..freqs.len() - 1 {
        let (a, b) = (lm[i], lm[i + 1]);
        if a.is_finite() && b.is_finite() && (a >= 0.0) != (b >= 0.0) {
            gain_freqs.push(bisect(&log_mag, freqs[i], freqs[i + 1], a, Some(b)));
        }
    }
    // A pair of crossings hidden between two samples (narrow peak or notch).
    for i in 1..freqs.len() - 1 {
        let (l, m, r) = (lm[i - 1], lm[i], lm[i + 1]);
        let peak = m > l && m > r && l < 0.0 && m < 0.0 && r < 0.0;
        let notch = m < l && m < r && l > 0.0 && m > 0.0 && r > 0.0;
        if !(peak || notch) {
            continue;
        }
        let sign = if peak { 1.0 } else { -1.0 };
        let (w_ext, v_ext) = golden_min(|w| -sign * log_mag(w), freqs[i - 1], freqs[i + 1]);
        let ext_value = -sign * v_ext; // ln|G| at the extremum
        if (peak && ext_value > 0.0) || (notch && ext_value < 0.0) {
            gain_freqs.push(bisect(&log_mag, freqs[i - 1], w_ext, l, Some(ext_value)));
            gain_freqs.push(bisect(&log_mag, w_ext, freqs[i + 1], ext_value, Some(r)));
        }
    }
    gain_freqs.sort_by(f64::total_cmp);
    gain_freqs.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
    let gain_crossings: Vec<GainCrossing> = gain_freqs
        .iter()
        .map(|&w| {
            let phi = g(w).arg();
            // 180° + ∠G wrapped to (−180°, 180°].
            let mut pm = phi + PI;
            if pm > PI {
                pm -= 2.0 * PI;
            }
            // Extra lag in [0, 2π) that brings the phase to −π (mod 2π).
            let lag = (phi + PI).rem_euclid(2.0 * PI);
            GainCrossing {
                freq_rad_s: w,
                phase_margin_deg: pm.to_degrees(),
                delay_margin_s: lag / w,
            }
        })
        .collect();

    // --- phase crossings ------------------------------------------------------------
    let im = |w: f64| g(w).im;
    let mut phase_crossings = Vec::new();
    for i in 0..freqs.len() - 1 {
        let (za, zb) = (samples[i], samples[i + 1]);
        if !(za.im.is_finite() && zb.im.is_finite()) || (za.im > 0.0) == (zb.im > 0.0) {
            continue;
        }
        if za.re >= 0.0 && zb.re >= 0.0 {
            continue;
        }
        let w = bisect(&im, freqs[i], freqs[i + 1], za.im, Some(zb.im));
        let z = g(w);
        let mag = z.norm();
        // A genuine crossing: G finite, on the negative real axis. A flip at a pole has
        // |Im G|/|G| bounded away from 0 on both sides.
        if mag.is_finite() && mag < 1e12 && z.re < 0.0 && z.im.abs() <= 1e-6 * mag {
            phase_crossings.push(PhaseCrossing {
                freq_rad_s: w,
                gain_margin: 1.0 / mag,
            });
        }
    }

    // --- vector margin --------------------------------------------------------------
    // Every sampled local minimum that may hide a deeper dip (a closed-loop pole near the
    // axis makes |1 + G| V-shaped), refined by Brent's method (module `extrema`).
    let dist: Vec<f64> = samples.iter().map(|z| (1.0 + z).norm()).collect();
    let (vm_w, vm, _) = extrema::refine_min(&|w: f64| (1.0 + g(w)).norm(), freqs, &dist);

    let gain_margin = phase_crossings.iter().copied().min_by(|a, b| {
        a.gain_margin
            .ln()
            .abs()
            .total_cmp(&b.gain_margin.ln().abs())
    });
    let phase_margin = gain_crossings.iter().copied().min_by(|a, b| {
        a.phase_margin_deg
            .abs()
            .total_cmp(&b.phase_margin_deg.abs())
    });
    let delay_margin = gain_crossings
        .iter()
        .copied()
        .min_by(|a, b| a.delay_margin_s.total_cmp(&b.delay_margin_s));
    let m = Margins {
        gain_crossings,
        phase_crossings,
        gain_margin,
        phase_margin,
        delay_margin,
        vector_margin: vm,
        vector_margin_freq_rad_s: vm_w,
    };
    (m, evals.get() + den_evals)
}

/// The grid with every interval split so that no step exceeds `0.25/τ_max` (a delay `τ_max`
/// then rotates by at most 0.25 rad between samples).
///
/// # Errors
/// [`Error::NotConverged`] when the refined grid would have more than [`MAX_GRID_POINTS`]
/// points (checked before anything is allocated).
pub(super) fn refined_grid(freqs: &[f64], tau_max_s: f64) -> Result<Vec<f64>> {
    if tau_max_s <= 0.0 {
        return Ok(freqs.to_vec());
    }
    let h_max = 0.25 / tau_max_s;
    let mut count = 1.0f64;
    for pair in freqs.windows(2) {
        count += ((pair[1] - pair[0]) / h_max).ceil().max(1.0);
    }
    if count.is_nan() || count > MAX_GRID_POINTS as f64 {
        return Err(Error::NotConverged {
            what: format!(
                "margin grid: a delay of {tau_max_s:.3e} s over [{:.3e}, {:.3e}] rad/s needs \
                 {count:.3e} points (0.25 rad of delay phase per step)",
                freqs.first().copied().unwrap_or(0.0),
                freqs.last().copied().unwrap_or(0.0)
            ),
            limit: MAX_GRID_POINTS,
        });
    }
    let mut out = Vec::with_capacity(count as usize);
    for pair in freqs.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        out.push(a);
        let pieces = ((b - a) / h_max).ceil().max(1.0) as usize;
        for k in 1..pieces {
            out.push(a + (b - a) * k as f64 / pieces as f64);
        }
    }
    if let Some(&last) = freqs.last() {
        out.push(last);
    }
    Ok(out)
}

/// A sign change of `f` on `[lo, hi]` (`f_lo = f(lo)`) by the Illinois variant of regula
/// falsi (superlinear; bisection steps when an interpolate leaves the bracket), until the
/// bracket or the last step is below `FREQ_REL_TOL` relative, at most 200 evaluations. `f_hi` is `f(hi)` if known.
fn bisect(f: &impl Fn(f64) -> f64, lo: f64, hi: f64, f_lo: f64, f_hi: Option<f64>) -> f64 {
    let (mut a, mut fa, mut b) = (lo, f_lo, hi);
    let mut fb = f_hi.unwrap_or_else(|| f(b));
    if !(fa.is_finite() && fb.is_finite()) || (fa >= 0.0) == (fb >= 0.0) {
        return plain_bisect(f, lo, hi, f_lo);
    }
    let mut side = 0i8;
    let mut last = f64::NAN;
    for _ in 0..200 {
        if (b - a).abs() <= FREQ_REL_TOL * a.abs().max(b.abs()) {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc == 0.0 || (c - last).abs() <= FREQ_REL_TOL * c.abs() {
            return c;
        }
        last = c;
        if !fc.is_finite() {
            return plain_bisect(f, a, b, fa);
        }
        if (fc >= 0.0) == (fb >= 0.0) {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (a + b)
}

/// Plain bisection for a sign change of `f` on `[lo, hi]`; `f_lo` is `f(lo)`.
fn plain_bisect(f: &impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, f_lo: f64) -> f64 {
    let lo_positive = f_lo >= 0.0;
    for _ in 0..200 {
        if hi - lo <= FREQ_REL_TOL * hi {
            break;
        }
        let mid = 0.5 * (lo + hi);
        let fm = f(mid);
        if (fm >= 0.0) == lo_positive {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Golden-section minimisation of `f` on `[lo, hi]`: `(argmin, min)`.
pub(super) fn golden_min(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut x1 = hi - r * (hi - lo);
    let mut x2 = lo + r * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if hi - lo <= MIN_REL_TOL * hi {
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
    }
    if f1 < f2 { (x1, f1) } else { (x2, f2) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quasi::DelayTf;
    use crate::tf::Tf;

    #[test]
    fn integrator_with_delay_has_textbook_margins() {
        // G = k e^{-sT}/s: crossing at ω = k, PM = 90° − kT, DM = (π/2)/k − T,
        // phase crossing at ω = π/(2T), GM = π/(2kT).
        let (k, t) = (2.0, 0.3);
        let g = &DelayTf::from_tf(&Tf::integrator().scale(k)) * &DelayTf::delay(t).expect("ok");
        let m = OpenLoop::new(g)
            .expect("loop")
            .margins(&FreqGrid::default())
            .expect("margins");
        assert_eq!(m.gain_crossings.len(), 1);
        let c = m.gain_crossings[0];
        assert!((c.freq_rad_s - k).abs() < 1e-9);
        assert!((c.phase_margin_deg - (90.0 - (k * t).to_degrees())).abs() < 1e-7);
        assert!((c.delay_margin_s - (PI / 2.0 / k - t)).abs() < 1e-9);
        let gm = m.gm().expect("phase crossing");
        assert!((gm - PI / (2.0 * k * t)).abs() < 1e-8, "gm = {gm}");
        assert!((m.gain_margin.expect("pc").freq_rad_s - PI / (2.0 * t)).abs() < 1e-8);
    }

    #[test]
    fn golden_section_finds_a_parabola_minimum() {
        let (x, v) = golden_min(|x| (x - 1.3).powi(2) + 0.5, 0.0, 4.0);
        assert!((x - 1.3).abs() < 1e-6 && (v - 0.5).abs() < 1e-12);
    }
}
