//! The linear stage: a delay profile of Sanathanan–Koerner fits (the fallback start points).
//!
//! ```text
//! Td₀ from the phase slope of jω·G ─▶ for each Td on a grid around Td₀: SK fit of
//! jω·G·e^{jωTd} ≈ B(s)/A(s) (deg A = 2n+2, deg B = 2n) ─▶ candidate scored by the
//! nonlinear weighted cost ─▶ the best few profile minima
//! ```

use flexarm_control::{FlexMode, PlantModel, PolePair, Poly};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::{FitOptions, Problem, canonical, k0_estimate};
use crate::error::Result;
use crate::frf::Frf;

/// Start points for LM and the delay profile `(Td, cost)`.
pub(super) type Starts = (Vec<PlantModel>, Vec<(f64, f64)>);

/// K₀, Td₀, the delay profile and the start points for LM.
pub(super) fn initial_candidates(
    problem: &mut Problem<'_>,
    options: &FitOptions,
) -> Result<Starts> {
    let frf = problem.frf;
    let lines = frf.len();
    let k0 = k0_estimate(frf)?;
    // Td₀: least-squares slope through the origin of the unwrapped phase of jω·G, over the
    // low lines where |R0| is still within 10 % of one.
    let mut phase = Vec::new();
    let mut prev = 0.0;
    for i in 0..lines {
        let d = Complex64::new(0.0, frf.freq_rad_s[i]) * frf.response[i];
        if i >= 3 && ((d.norm() / k0) - 1.0).abs() > 0.1 {
            break;
        }
        let mut a = d.arg();
        while a - prev > std::f64::consts::PI {
            a -= 2.0 * std::f64::consts::PI;
        }
        while a - prev < -std::f64::consts::PI {
            a += 2.0 * std::f64::consts::PI;
        }
        prev = a;
        phase.push((frf.freq_rad_s[i], a));
    }
    let num: f64 = phase.iter().map(|(w, a)| w * a).sum();
    let den: f64 = phase.iter().map(|(w, _)| w * w).sum();
    let td0 = (-num / den).max(0.0);

    // Sampled data look like P0 · e^{+jωT/2} (hold: −T/2, end-of-step sample: +T), so the
    // linear stage's delay is Td − T/2.
    let half_sample = frf.dt_s.map_or(0.0, |dt| -dt / 2.0);
    let hw = options.delay_search_half_width_s;
    let npts = options.delay_grid_points.max(1);
    let lo = (td0 - hw).max(0.0);
    let hi = td0 + hw;
    let mut profile = Vec::with_capacity(npts);
    let mut cands: Vec<(f64, PlantModel)> = Vec::with_capacity(npts);
    for j in 0..npts {
        let td = if npts == 1 {
            td0
        } else {
            lo + (hi - lo) * j as f64 / (npts - 1) as f64
        };
        let cand = sk_candidate(problem, td, k0, options.n_modes, options.drive_hint_rad_s).map(
            |mut m| {
                m.delay_s = (td - half_sample).max(0.0);
                m
            },
        );
        let cost = cand.as_ref().map_or(f64::INFINITY, |m| problem.cost(m));
        profile.push((td - half_sample, cost));
        if let Some(m) = cand {
            cands.push((cost, m));
        }
    }
    // Local minima of the profile, best first; then the rest by cost.
    let mut order: Vec<usize> = (0..profile.len())
        .filter(|&j| {
            let c = profile[j].1;
            c.is_finite()
                && (j == 0 || profile[j - 1].1 >= c)
                && (j + 1 == profile.len() || profile[j + 1].1 >= c)
        })
        .collect();
    order.sort_by(|&a, &b| profile[a].1.total_cmp(&profile[b].1));
    let mut starts = Vec::new();
    for j in order {
        if starts.len() >= options.starts.max(1) {
            break;
        }
        // `cands` holds only the finite candidates; find the one at this delay.
        let td = profile[j].0.max(0.0);
        if let Some((_, m)) = cands.iter().find(|(_, m)| m.delay_s == td) {
            starts.push(m.clone());
        }
    }
    if starts.is_empty() {
        // The linear stage failed everywhere: start from a generic shape.
        starts.push(generic_start(
            frf,
            k0,
            (td0 - half_sample).max(0.0),
            options.n_modes,
        ));
    }
    Ok((starts, profile))
}

/// A start point without the linear stage: modes spread over the upper band.
fn generic_start(frf: &Frf, k0: f64, td: f64, n_modes: usize) -> PlantModel {
    let w_hi = frf.freq_rad_s.last().copied().unwrap_or(100.0);
    let w0 = w_hi / 4.0;
    PlantModel {
        gain: k0,
        delay_s: td,
        motor: PolePair {
            freq_rad_s: w0,
            damping: 0.3,
        },
        modes: (0..n_modes)
            .map(|k| {
                let w = w0 * 1.5f64.powi(k as i32 + 1);
                FlexMode {
                    antiresonance_rad_s: w * 0.9,
                    antiresonance_damping: 0.1,
                    resonance_rad_s: w,
                    resonance_damping: 0.1,
                }
            })
            .collect(),
    }
}

/// Sanathanan–Koerner fit of `jω·G·e^{jωTd} ≈ B/A` and its conversion to a model (drive
/// pair chosen by [`canonical`]).
fn sk_candidate(
    problem: &Problem<'_>,
    td: f64,
    k0: f64,
    n_modes: usize,
    drive_hint: Option<f64>,
) -> Option<PlantModel> {
    let frf = problem.frf;
    let lines = frf.len();
    let na = 2 * n_modes + 2;
    let nb = 2 * n_modes;
    let nu = na + nb + 1;
    let w_s = frf.freq_rad_s.last().copied()?;
    let s: Vec<Complex64> = frf
        .freq_rad_s
        .iter()
        .map(|w| Complex64::new(0.0, w / w_s))
        .collect();
    let d: Vec<Complex64> = frf
        .freq_rad_s
        .iter()
        .zip(&frf.response)
        .map(|(w, g)| Complex64::new(0.0, *w) * g * Complex64::from_polar(1.0, w * td))
        .collect();
    let wd: Vec<f64> = frf
        .freq_rad_s
        .iter()
        .zip(&problem.weight)
        .map(|(w, q)| q / w)
        .collect();
    let mut a_prev = vec![Complex64::new(1.0, 0.0); lines];
    let mut coeffs = None;
    for _ in 0..6 {
        let mut mat = DMatrix::zeros(2 * lines, nu);
        let mut rhs = DVector::zeros(2 * lines);
        for i in 0..lines {
            let c = wd[i] / a_prev[i];
            let mut pw = Complex64::new(1.0, 0.0);
            let mut powers = Vec::with_capacity(na + 1);
            for _ in 0..=na {
                powers.push(pw);
                pw *= s[i];
            }
            for k in 0..=nb {
                let v = c * powers[k];
                mat[(2 * i, k)] = v.re;
                mat[(2 * i + 1, k)] = v.im;
            }
            for k in 0..na {
                let v = -c * d[i] * powers[k];
                mat[(2 * i, nb + 1 + k)] = v.re;
                mat[(2 * i + 1, nb + 1 + k)] = v.im;
            }
            let v = c * d[i] * powers[na];
            rhs[2 * i] = v.re;
            rhs[2 * i + 1] = v.im;
        }
        // Column scaling for conditioning.
        let norms: Vec<f64> = (0..nu).map(|j| mat.column(j).norm().max(1e-300)).collect();
        for (j, nj) in norms.iter().enumerate() {
            mat.column_mut(j).scale_mut(1.0 / nj);
        }
        let sol = mat.svd(true, true).solve(&rhs, 1e-13).ok()?;
        let theta: Vec<f64> = sol.iter().zip(&norms).map(|(v, n)| v / n).collect();
        let b = Poly::new(theta[..=nb].to_vec());
        let mut a_c = theta[nb + 1..].to_vec();
        a_c.push(1.0);
        let a = Poly::new(a_c);
        for i in 0..lines {
            a_prev[i] = a.eval(s[i]);
            if a_prev[i].norm() == 0.0 {
                return None;
            }
        }
        coeffs = Some((b, a));
    }
    let (b, a) = coeffs?;
    let poles = a.roots().ok()?;
    let zeros = if nb > 0 { b.roots().ok()? } else { Vec::new() };
    let mut pole_pairs = pairs(&poles, w_s)?;
    let mut zero_pairs = pairs(&zeros, w_s)?;
    if pole_pairs.len() != n_modes + 1 || zero_pairs.len() != n_modes {
        return None;
    }
    pole_pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    zero_pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let a0 = a.coeffs()[0];
    let b0 = b.coeffs()[0];
    let k = if a0 != 0.0 && b0 / a0 > 0.0 {
        b0 / a0
    } else {
        k0
    };
    let k = if (k / k0).ln().abs() < 1.0 { k } else { k0 };
    let raw = PlantModel {
        gain: k,
        delay_s: td,
        motor: PolePair {
            freq_rad_s: pole_pairs[0].0,
            damping: pole_pairs[0].1,
        },
        modes: (0..n_modes)
            .map(|m| FlexMode {
                antiresonance_rad_s: zero_pairs[m].0,
                antiresonance_damping: zero_pairs[m].1,
                resonance_rad_s: pole_pairs[m + 1].0,
                resonance_damping: pole_pairs[m + 1].1,
            })
            .collect(),
    };
    Some(canonical(&raw, drive_hint).unwrap_or(raw))
}

/// Groups the roots of a real polynomial into second-order factors `(ω, ζ)`, with ζ clamped
/// to `[1e-3, 0.95]` (unstable or over-damped factors become admissible start values).
fn pairs(roots: &[Complex64], scale: f64) -> Option<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut reals = Vec::new();
    for r in roots {
        let r = r * scale;
        if r.im > 1e-9 * r.norm() {
            let w = r.norm();
            out.push((w, (-r.re / w).clamp(1e-3, 0.95)));
        } else if r.im.abs() <= 1e-9 * r.norm() {
            reals.push(r.re);
        }
    }
    reals.sort_by(f64::total_cmp);
    for c in reals.chunks(2) {
        if c.len() < 2 {
            return None;
        }
        let w = (c[0] * c[1]).abs().sqrt();
        if w.is_nan() || w <= 0.0 {
            return None;
        }
        out.push((w, (-(c[0] + c[1]) / (2.0 * w)).clamp(1e-3, 0.95)));
    }
    if out.iter().all(|(w, z)| w.is_finite() && z.is_finite()) {
        Some(out)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_of_complex_and_real_roots() {
        let p = Poly::second_order(10.0, 0.2);
        let r = p.roots().expect("roots");
        let pr = pairs(&r, 1.0).expect("pairs");
        assert_eq!(pr.len(), 1);
        assert!((pr[0].0 - 10.0).abs() < 1e-9 && (pr[0].1 - 0.2).abs() < 1e-9);
        let real = [Complex64::new(-1.0, 0.0), Complex64::new(-4.0, 0.0)];
        let pr = pairs(&real, 1.0).expect("pairs");
        assert!((pr[0].0 - 2.0).abs() < 1e-12 && (pr[0].1 - 0.95).abs() < 1e-12);
    }
}
