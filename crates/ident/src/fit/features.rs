//! Start points from the shape of the response: the peaks and notches of `|jω·G|`.
//!
//! ```text
//! L(ω) = ln|jω·G| ─▶ local extrema, pruned by prominence (> 0.02 + 3 × relative σ)
//!   ─▶ notches = anti-resonances ω̃k, peaks = resonances ωk and (if it shows) the drive
//!      (frequency by a parabola in ln ω, damping from the half-power width)
//!   ─▶ the drive pair also from |D|⁻² − 1 = (ζ-term)·ω² + ω⁴/ω0⁴ (linear least squares),
//!      D = jω·G/(K₀·Π modes), away from the modes: for a drive without a peak, and as an
//!      alternative start
//!   ─▶ LM on the log-magnitude only (the delay does not enter, so no phase wrapping)
//!   ─▶ Td from the phase of G/model, unwrapped line by line against the running estimate
//!      (so lines may be far apart at high frequency)
//! ```
//! The collocated chain guarantees interlacing (ω̃1 < ω1 < ω̃2 < …) with the drive pair
//! anywhere; [`canonical`] labels the poles accordingly. Which pole is called the drive
//! does not change the response, so the start only needs the right sets of poles and zeros.

use flexarm_control::{FlexMode, PlantModel, PolePair};
use nalgebra::DVector;
use num_complex::Complex64;

use super::{FitOptions, Problem, canonical, pack, unpack};
use crate::lm::{self, LmOptions};
use crate::model;

/// A peak or notch of `ln|jω·G|`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Feature {
    freq_rad_s: f64,
    damping: f64,
    prominence: f64,
}

/// Half-power level in `ln|·|`: `ln √2`.
const HALF_POWER: f64 = 0.346_573_590_279_972_6;

/// Local extrema of `l` (index, is-peak), alternating, pruned until every adjacent pair (and
/// each end extremum against the band edge) differs by more than the larger of the two
/// thresholds.
pub(super) fn extrema(l: &[f64], thr: &[f64]) -> Vec<(usize, bool)> {
    let n = l.len();
    let mut ext: Vec<(usize, bool)> = Vec::new();
    for i in 1..n.saturating_sub(1) {
        let peak = l[i] > l[i - 1] && l[i] >= l[i + 1];
        let notch = l[i] < l[i - 1] && l[i] <= l[i + 1];
        if !(peak || notch) {
            continue;
        }
        match ext.last_mut() {
            Some(last) if last.1 == peak => {
                if (peak && l[i] > l[last.0]) || (!peak && l[i] < l[last.0]) {
                    last.0 = i;
                }
            }
            _ => ext.push((i, peak)),
        }
    }
    loop {
        if ext.is_empty() {
            return ext;
        }
        // (normalised depth, first index to remove, how many)
        let mut worst = (f64::INFINITY, 0usize, 0usize);
        let e0 = ext[0].0;
        let d = (l[e0] - l[0]).abs() / thr[e0];
        if d < worst.0 {
            worst = (d, 0, 1);
        }
        let el = ext[ext.len() - 1].0;
        let d = (l[el] - l[n - 1]).abs() / thr[el];
        if d < worst.0 {
            worst = (d, ext.len() - 1, 1);
        }
        for j in 0..ext.len().saturating_sub(1) {
            let (a, b) = (ext[j].0, ext[j + 1].0);
            let d = (l[a] - l[b]).abs() / thr[a].max(thr[b]);
            if d < worst.0 {
                worst = (d, j, 2);
            }
        }
        if worst.0 >= 1.0 {
            return ext;
        }
        ext.drain(worst.1..worst.1 + worst.2);
        // Removing a pair keeps the alternation; removing an end extremum too.
    }
}

/// Frequency (parabola through the three lines in `ln ω`), damping (half-power width) and
/// prominence of the extremum at `i`, whose neighbouring extrema are at `lo` and `hi`.
fn feature(w: &[f64], l: &[f64], i: usize, peak: bool, lo: usize, hi: usize) -> Feature {
    let x = |k: usize| w[k].ln();
    let (x0, x1, x2) = (x(i - 1), x(i), x(i + 1));
    let (y0, y1, y2) = (l[i - 1], l[i], l[i + 1]);
    let d01 = (y1 - y0) / (x1 - x0);
    let d12 = (y2 - y1) / (x2 - x1);
    let curv = (d12 - d01) / (x2 - x0);
    let xv = if curv.abs() > 0.0 {
        (0.5 * (x0 + x1) - d01 / (2.0 * curv) + 0.5 * (x1 + x2) - d12 / (2.0 * curv)) / 2.0
    } else {
        x1
    };
    let freq = xv.clamp(x0, x2).exp();
    let sign = if peak { 1.0 } else { -1.0 };
    let target = l[i] - sign * HALF_POWER;
    let beyond = |k: usize| sign * (l[k] - target) <= 0.0;
    let cross = |a: usize, b: usize| {
        // Interpolated ln ω where l crosses `target` between lines a and b.
        let t = (target - l[a]) / (l[b] - l[a]);
        (x(a) + t * (x(b) - x(a))).exp()
    };
    let mut left = None;
    let mut k = i;
    while k > lo {
        k -= 1;
        if beyond(k) {
            left = Some(cross(k + 1, k));
            break;
        }
    }
    let mut right = None;
    let mut k = i;
    while k < hi {
        k += 1;
        if beyond(k) {
            right = Some(cross(k - 1, k));
            break;
        }
    }
    let damping = match (left, right) {
        (Some(a), Some(b)) => (b - a) / (2.0 * freq),
        (Some(a), None) => (freq - a) / freq,
        (None, Some(b)) => (b - freq) / freq,
        (None, None) => 0.05,
    };
    let prominence = (l[i] - l[lo]).abs().min((l[i] - l[hi]).abs());
    Feature {
        freq_rad_s: freq,
        damping: damping.clamp(2e-3, 0.7),
        prominence,
    }
}

/// `|1 − (ω/ωn)² + 2jζω/ωn|`.
fn factor_mag(w: f64, p: PolePair) -> f64 {
    let x = w / p.freq_rad_s;
    Complex64::new(1.0 - x * x, 2.0 * p.damping * x).norm()
}

/// The drive pair from the magnitude left after the modes, on lines away from every mode
/// feature: `|D|⁻² − 1 = c1·ω² + c2·ω⁴`, `c2 = 1/ω0⁴`, `c1 = (4ζ0² − 2)/ω0²`.
fn drive_from_residual(
    w: &[f64],
    mag: &[f64],
    k0: f64,
    zeros: &[PolePair],
    poles: &[PolePair],
) -> Option<PolePair> {
    let near = |wi: f64| {
        zeros.iter().chain(poles).any(|p| {
            let half = (3.0 * p.damping).max(0.04);
            (wi / p.freq_rad_s).ln().abs() < half
        })
    };
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&wi, &mi) in w.iter().zip(mag) {
        if near(wi) {
            continue;
        }
        let mut d = mi / k0;
        for z in zeros {
            d /= factor_mag(wi, *z);
        }
        for p in poles {
            d *= factor_mag(wi, *p);
        }
        if !(d.is_finite() && d > 0.0) {
            continue;
        }
        let inv2 = 1.0 / (d * d);
        // Relative errors of D weigh equally: divide the row by |D|⁻².
        let s = 1.0 / inv2;
        let (f1, f2, q) = (wi * wi * s, wi.powi(4) * s, (inv2 - 1.0) * s);
        a11 += f1 * f1;
        a12 += f1 * f2;
        a22 += f2 * f2;
        b1 += f1 * q;
        b2 += f2 * q;
    }
    let det = a11 * a22 - a12 * a12;
    if !(det.is_finite() && det > 0.0) {
        return None;
    }
    let c1 = (a22 * b1 - a12 * b2) / det;
    let c2 = (a11 * b2 - a12 * b1) / det;
    if !(c2.is_finite() && c2 > 0.0) {
        return None;
    }
    let w0 = c2.powf(-0.25);
    let zeta2 = (c1 * w0 * w0 + 2.0) / 4.0;
    let zeta = if zeta2 > 0.0 { zeta2.sqrt() } else { 0.05 };
    Some(PolePair {
        freq_rad_s: w0,
        damping: zeta.clamp(0.02, 0.95),
    })
}

/// The `count` most prominent features, in increasing frequency.
fn most_prominent(mut f: Vec<Feature>, count: usize) -> Vec<Feature> {
    f.sort_by(|a, b| b.prominence.total_cmp(&a.prominence));
    f.truncate(count);
    f.sort_by(|a, b| a.freq_rad_s.total_cmp(&b.freq_rad_s));
    f
}

fn pair(f: &Feature) -> PolePair {
    PolePair {
        freq_rad_s: f.freq_rad_s,
        damping: f.damping,
    }
}

/// A model from pole and zero sets (`poles.len() == zeros.len() + 1`), labelled by
/// [`canonical`] when the sets interlace.
fn assemble(
    k0: f64,
    zeros: &[PolePair],
    poles: &[PolePair],
    hint: Option<f64>,
) -> Option<PlantModel> {
    if poles.len() != zeros.len() + 1 {
        return None;
    }
    let raw = PlantModel {
        gain: k0,
        delay_s: 0.0,
        motor: poles[0],
        modes: zeros
            .iter()
            .zip(&poles[1..])
            .map(|(z, p)| FlexMode {
                antiresonance_rad_s: z.freq_rad_s,
                antiresonance_damping: z.damping,
                resonance_rad_s: p.freq_rad_s,
                resonance_damping: p.damping,
            })
            .collect(),
    };
    Some(canonical(&raw, hint).unwrap_or(raw))
}

/// Zero sets of `n` anti-resonances: the `n` most prominent notches, completed (when too few
/// are visible) by near-cancelling pairs at the top of the band.
fn complete(
    mut zeros: Vec<PolePair>,
    mut poles: Vec<PolePair>,
    n: usize,
    w_hi: f64,
) -> Option<(Vec<PolePair>, Vec<PolePair>)> {
    let mut k = 0;
    while zeros.len() < n {
        k += 1;
        let w = w_hi * 0.8f64.powi(k);
        zeros.push(PolePair {
            freq_rad_s: w,
            damping: 0.1,
        });
        poles.push(PolePair {
            freq_rad_s: w * 1.02,
            damping: 0.1,
        });
    }
    (zeros.len() == n).then_some((zeros, poles))
}

/// Start models from the peaks and notches, refined on the log-magnitude, with their delay.
pub(super) fn starts(problem: &mut Problem<'_>, options: &FitOptions, k0: f64) -> Vec<PlantModel> {
    let frf = problem.frf;
    let n = options.n_modes;
    let w = &frf.freq_rad_s;
    let lines = w.len();
    if lines < 5 {
        return Vec::new();
    }
    let f: Vec<Complex64> = w
        .iter()
        .zip(&frf.response)
        .map(|(wi, g)| Complex64::new(0.0, *wi) * g)
        .collect();
    let mag: Vec<f64> = f.iter().map(|z| z.norm()).collect();
    let l: Vec<f64> = mag.iter().map(|m| m.max(1e-300).ln()).collect();
    let thr: Vec<f64> = frf
        .response
        .iter()
        .zip(&frf.std_err)
        .map(|(g, s)| 0.02 + 3.0 * s / g.norm().max(1e-300))
        .collect();
    let ext = extrema(&l, &thr);
    let mut peaks = Vec::new();
    let mut notches = Vec::new();
    for (j, &(i, peak)) in ext.iter().enumerate() {
        let lo = if j == 0 { 0 } else { ext[j - 1].0 };
        let hi = if j + 1 == ext.len() {
            lines - 1
        } else {
            ext[j + 1].0
        };
        let ft = feature(w, &l, i, peak, lo, hi);
        if peak {
            peaks.push(ft);
        } else {
            notches.push(ft);
        }
    }
    let zeros: Vec<PolePair> = most_prominent(notches, n).iter().map(pair).collect();
    let w_hi = w[lines - 1];
    let hint = options.drive_hint_rad_s;
    let mut sets = Vec::new();
    // (a) the n + 1 most prominent peaks are the poles.
    if peaks.len() > n {
        let poles: Vec<PolePair> = most_prominent(peaks.clone(), n + 1)
            .iter()
            .map(pair)
            .collect();
        sets.push((zeros.clone(), poles));
    }
    // (b) the n most prominent peaks are the modes, the drive from the residual magnitude.
    let mode_poles: Vec<PolePair> = most_prominent(peaks, n).iter().map(pair).collect();
    if let Some((z, mut p)) = complete(zeros.clone(), mode_poles, n, w_hi)
        && p.len() == n
        && let Some(d) = drive_from_residual(w, &mag, k0, &z, &p)
    {
        p.push(d);
        sets.push((z, p));
    }
    let mut out = Vec::new();
    for (z, mut p) in sets {
        p.sort_by(|a, b| a.freq_rad_s.total_cmp(&b.freq_rad_s));
        let Some(start) = assemble(k0, &z, &p, hint) else {
            continue;
        };
        let refined = magnitude_fit(problem, &start).unwrap_or(start);
        if let Some(m) = with_delay(problem, refined)
            && !out.contains(&m)
        {
            out.push(m);
        }
    }
    out
}

/// LM on `w·|G|·(ln|M| − ln|G|)` with the delay fixed (it does not change `|M|`).
fn magnitude_fit(problem: &mut Problem<'_>, start: &PlantModel) -> Option<PlantModel> {
    let frf = problem.frf;
    let n_modes = start.modes.len();
    let lines = frf.len();
    let full = pack(start);
    let free: Vec<usize> = (0..full.len()).filter(|&i| i != 1).collect();
    if lines < free.len() + 1 {
        return None;
    }
    let lg: Vec<f64> = frf
        .response
        .iter()
        .map(|g| g.norm().max(1e-300).ln())
        .collect();
    let wm: Vec<f64> = frf
        .response
        .iter()
        .zip(&problem.weight)
        .map(|(g, q)| g.norm() * q)
        .collect();
    let x0 = DVector::from_iterator(free.len(), free.iter().map(|&i| full[i]));
    let fd = DVector::from_element(free.len(), 1e-6);
    let scratch = &mut problem.scratch;
    let expand = |xf: &DVector<f64>| {
        let mut x = full.clone();
        for (k, &i) in free.iter().enumerate() {
            x[i] = xf[k];
        }
        x
    };
    let rep = lm::minimize(
        |xf, r| {
            if !xf.iter().all(|v| v.is_finite()) {
                return false;
            }
            let m = unpack(&expand(xf), n_modes);
            model::response_into(&m, &frf.freq_rad_s, frf.dt_s, scratch);
            for (i, z) in scratch.iter().enumerate() {
                r[i] = wm[i] * (z.norm().max(1e-300).ln() - lg[i]);
            }
            r.iter().all(|v| v.is_finite())
        },
        x0,
        lines,
        &fd,
        &LmOptions {
            max_iterations: 150,
            ftol: 1e-10,
            ..LmOptions::default()
        },
    )
    .ok()?;
    Some(unpack(&expand(&rep.x), n_modes))
}

/// `model` with the delay that best explains the phase of `G/M` (least squares through the
/// origin; each line's phase unwrapped against the estimate from the lines below it).
fn with_delay(problem: &mut Problem<'_>, mut model: PlantModel) -> Option<PlantModel> {
    let frf = problem.frf;
    model.delay_s = 0.0;
    model::response_into(&model, &frf.freq_rad_s, frf.dt_s, &mut problem.scratch);
    let (mut s1, mut s2) = (0.0, 0.0);
    let mut td = 0.0;
    for (i, (&wi, g)) in frf.freq_rad_s.iter().zip(&frf.response).enumerate() {
        let m = problem.scratch[i];
        if m.norm() == 0.0 {
            continue;
        }
        let psi = (g / m).arg();
        let pred = -wi * td;
        let d = psi - pred;
        let d = d - (2.0 * std::f64::consts::PI) * (d / (2.0 * std::f64::consts::PI)).round();
        let phase = pred + d;
        let q = problem.weight[i] * g.norm();
        let wt = q * q;
        s1 += wt * wi * phase;
        s2 += wt * wi * wi;
        if s2 > 0.0 {
            td = (-s1 / s2).max(0.0);
        }
    }
    if !td.is_finite() {
        return None;
    }
    model.delay_s = td;
    Some(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extrema_are_pruned_by_prominence() {
        // A peak, a tiny wiggle and a notch.
        let l = [0.0, 1.0, 2.0, 1.0, 1.01, 1.0, -1.0, 0.0, 0.5];
        let thr = [0.1; 9];
        let e = extrema(&l, &thr);
        assert_eq!(e, vec![(2, true), (6, false)]);
    }

    #[test]
    fn drive_from_a_pure_second_order_magnitude() {
        let p = PolePair {
            freq_rad_s: 50.0,
            damping: 0.3,
        };
        let w: Vec<f64> = (1..200).map(|i| f64::from(i) * 2.0).collect();
        let mag: Vec<f64> = w.iter().map(|&wi| 3.0 / factor_mag(wi, p)).collect();
        let d = drive_from_residual(&w, &mag, 3.0, &[], &[]).expect("drive");
        assert!(
            (d.freq_rad_s - 50.0).abs() < 1e-9 && (d.damping - 0.3).abs() < 1e-9,
            "{d:?}"
        );
    }
}
