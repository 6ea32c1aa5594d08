//! Crossings and margins of an open loop, like MATLAB's `allmargin`, with exact delays.
//!
//! ```text
//! log grid (+ linear refinement so that no step rotates a delay by more than 0.25 rad)
//!   → G(jω) samples
//!   → gain crossings:  sign changes of ln|G|, plus local extrema of ln|G| that can reach
//!                      0 dB refined by golden section (a pair of crossings between two
//!                      samples), Brent
//!   → phase crossings: sign changes of Im G with Re G < 0, Brent; a flip at an
//!                      imaginary-axis pole (|G| → ∞, Im G does not tend to 0) is skipped
//!   → VM: min |1 + G| over the samples, every local minimum that may hide a deeper dip refined
//! ```
//! Definitions (`paper-reference.md`, "Margins: definitions"): PM at a crossing is
//! `180° + ∠G` wrapped to `(−180°, 180°]`, the summary PM is the one smallest in magnitude;
//! GM at a phase crossing is `1/|G|`, the summary GM is the one with the smallest `|ln GM|`;
//! DM is the minimum over gain crossings of (extra lag in `[0, 360°)` reaching −1)/ω;
//! VM is `min_ω |1 + G(jω)|`.

use std::f64::consts::PI;

use num_complex::Complex64;

use super::{FreqGrid, OpenLoop};
use crate::error::Result;

/// A gain crossing `|G(jω)| = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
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
pub struct PhaseCrossing {
    /// Crossing frequency (rad/s).
    pub freq_rad_s: f64,
    /// `1/|G(jω)|` (a value below 1 is a gain-reduction margin).
    pub gain_margin: f64,
}

/// All crossings and the summary margins.
#[derive(Debug, Clone, PartialEq)]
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
}

/// Relative frequency tolerance of the refinements.
const FREQ_REL_TOL: f64 = 1e-13;

pub(super) fn margins(ol: &OpenLoop, grid: &FreqGrid) -> Result<Margins> {
    grid.validate()?;
    let g = |w: f64| ol.freq_response(w);
    let tau_max = ol.transfer().num.max_delay_s() + ol.transfer().den.max_delay_s();
    let freqs = refined_grid(&grid.frequencies(), tau_max);
    let samples: Vec<Complex64> = freqs.iter().map(|&w| g(w)).collect();

    // --- gain crossings -------------------------------------------------------------
    let log_mag = |w: f64| g(w).norm().ln();
    let lm: Vec<f64> = samples.iter().map(|z| z.norm().ln()).collect();
    let mut gain_freqs = Vec::new();
    for i in 0..freqs.len() - 1 {
        let (a, b) = (lm[i], lm[i + 1]);
        if a.is_finite() && b.is_finite() && (a >= 0.0) != (b >= 0.0) {
            gain_freqs.push(find_crossing(&log_mag, freqs[i], freqs[i + 1], a, b));
        }
    }
    // A pair of crossings hidden between two samples (narrow peak or notch).
    for i in 1..freqs.len() - 1 {
        let (l, m, r) = (lm[i - 1], lm[i], lm[i + 1]);
        let peak = m > l && m > r && l < 0.0 && m < 0.0 && r < 0.0;
        let notch = m < l && m < r && l > 0.0 && m > 0.0 && r > 0.0;
        // Only an extremum that can reach 0 dB between the samples: the apex of a sampled
        // parabola is within a quarter of the larger change to a neighbour, a V's within one;
        // twice that is allowed.
        let reach = 2.0 * (m - l).abs().max((m - r).abs());
        if !((peak && m + reach >= 0.0) || (notch && m - reach <= 0.0)) {
            continue;
        }
        let sign = if peak { 1.0 } else { -1.0 };
        let (w_ext, v_ext) = golden_min(|w| -sign * log_mag(w), freqs[i - 1], freqs[i + 1]);
        let ext_value = -sign * v_ext; // ln|G| at the extremum
        if (peak && ext_value > 0.0) || (notch && ext_value < 0.0) {
            gain_freqs.push(find_crossing(&log_mag, freqs[i - 1], w_ext, l, ext_value));
            gain_freqs.push(find_crossing(&log_mag, w_ext, freqs[i + 1], ext_value, r));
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
        let w = find_crossing(&im, freqs[i], freqs[i + 1], za.im, zb.im);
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
    let dist: Vec<f64> = samples.iter().map(|z| (1.0 + z).norm()).collect();
    let (mut vm_w, mut vm) = (freqs[0], f64::INFINITY);
    for (i, &d) in dist.iter().enumerate() {
        if d < vm {
            vm = d;
            vm_w = freqs[i];
        }
    }
    let grid_min = vm;
    for i in 1..freqs.len() - 1 {
        // A sampled local minimum can hide a much deeper, narrow dip (a closed-loop pole near
        // the axis makes |1 + G| V-shaped): refine it unless even the Lipschitz estimate from
        // its neighbours (value minus the larger adjacent rise) stays above the best value.
        let rise = (dist[i - 1] - dist[i]).max(dist[i + 1] - dist[i]);
        if dist[i] <= dist[i - 1] && dist[i] <= dist[i + 1] && dist[i] - rise <= 1.5 * grid_min {
            let (w, v) = golden_min(|w| (1.0 + g(w)).norm(), freqs[i - 1], freqs[i + 1]);
            if v < vm {
                vm = v;
                vm_w = w;
            }
        }
    }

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
    Ok(Margins {
        gain_crossings,
        phase_crossings,
        gain_margin,
        phase_margin,
        delay_margin,
        vector_margin: vm,
        vector_margin_freq_rad_s: vm_w,
    })
}

/// The grid with every interval split so that no step exceeds `0.25/τ_max` (a delay `τ_max`
/// then rotates by at most 0.25 rad between samples).
pub(super) fn refined_grid(freqs: &[f64], tau_max_s: f64) -> Vec<f64> {
    if tau_max_s <= 0.0 {
        return freqs.to_vec();
    }
    let h_max = 0.25 / tau_max_s;
    let mut out = Vec::with_capacity(freqs.len());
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
    out
}

/// The sign change of `f` on `[lo, hi]` (`f_lo = f(lo)`, `f_hi = f(hi)` of opposite signs;
/// otherwise an endpoint where `f` is zero, or the midpoint), to [`FREQ_REL_TOL`] relative: Brent's method (inverse quadratic
/// interpolation and secant steps inside the bracket, a bisection step whenever they do not
/// shrink it fast enough), so a smooth crossing takes a handful of evaluations instead of the
/// ~45 of plain bisection, and a jump (a pole of `G`) is still bracketed to the tolerance.
fn find_crossing(f: &impl Fn(f64) -> f64, lo: f64, hi: f64, f_lo: f64, f_hi: f64) -> f64 {
    let (mut a, mut b) = (lo, hi);
    let (mut fa, mut fb) = (f_lo, f_hi);
    if fa == 0.0 {
        return lo;
    }
    if fb == 0.0 {
        return hi;
    }
    let positive = |v: f64| v > 0.0;
    if positive(fa) == positive(fb) {
        return 0.5 * (lo + hi);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if positive(fb) == positive(fc) {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let tol = 0.5 * FREQ_REL_TOL * b.abs();
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            break;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * m * s, 1.0 - s)
            } else {
                let (q0, r) = (fa / fc, fb / fc);
                (
                    s * (2.0 * m * q0 * (q0 - r) - (b - a) * (r - 1.0)),
                    (q0 - 1.0) * (r - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
        if !fb.is_finite() {
            // Outside the domain of the interpolation (a pole): fall back to the midpoint
            // of the bracket.
            b = a + m;
            fb = f(b);
            d = m;
            e = m;
        }
    }
    b
}

/// Golden-section minimisation of `f` on `[lo, hi]`: `(argmin, min)`.
pub(super) fn golden_min(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut x1 = hi - r * (hi - lo);
    let mut x2 = lo + r * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if hi - lo <= FREQ_REL_TOL * hi {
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
    fn brent_finds_smooth_roots_and_brackets_a_jump() {
        let f = |x: f64| x.powi(3) - 2.0;
        let r = find_crossing(&f, 0.5, 3.0, f(0.5), f(3.0));
        assert!((r - 2f64.cbrt()).abs() < 1e-12, "{r}");
        // A sign change through a pole: the bracket closes on the pole.
        let g = |x: f64| 1.0 / (x - 1.25);
        let r = find_crossing(&g, 1.0, 2.0, g(1.0), g(2.0));
        assert!((r - 1.25).abs() < 1e-12, "{r}");
        // Not a sign change: the midpoint.
        assert_eq!(find_crossing(&f, 2.0, 3.0, f(2.0), f(3.0)), 2.5);
        assert_eq!(find_crossing(&f, 0.0, 2f64.cbrt(), -2.0, 0.0), 2f64.cbrt());
    }

    #[test]
    fn golden_section_finds_a_parabola_minimum() {
        let (x, v) = golden_min(|x| (x - 1.3).powi(2) + 0.5, 0.0, 4.0);
        assert!((x - 1.3).abs() < 1e-6 && (v - 0.5).abs() < 1e-12);
    }
}
