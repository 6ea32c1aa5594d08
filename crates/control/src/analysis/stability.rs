//! Closed-loop stability: right-half-plane zeros of the characteristic quasi-polynomial.
//!
//! ```text
//! χ(s) = Σ p_k(s) e^{-τ_k s}          (delays shifted so that the smallest is 0)
//!   │ retarded?  the delay-free term p_0 has the strictly highest degree n
//!   ▼
//! W: for ω ≥ W, |Σ_{k≥1} p_k(jω)| < |p_0(jω)|/2, proved by the bound
//!    Σ_k |lead_k| Π(ω + |r_k,i|) / (|lead_0| Π(ω − |r_0,i|)) < 1/2   (decreasing in ω)
//!   │
//!   ▼
//! Δarg χ(jω) on [0, W]: adaptive steps (each accepted step changes χ by < 30 % at its
//!                       midpoint and end, so the phase increment is unambiguous, and
//!                       rotates the delayed terms by ≤ 0.3 rad relative to p_0)
//!   + tail [W, ∞): Σ_i (π/2 − arg(jW − r_0,i)) − arg(χ(jW)/p_0(jW))
//!   ▼
//! unstable poles Z = n/2 − Δarg_{0→∞} χ(jω) / π
//! ```
//! The large right half-circle contributes `n·π` because `χ ≈ p_0` there (retarded type);
//! a neutral `χ` (a delayed term of the highest degree) has infinitely many zeros near an
//! asymptotic vertical line and is rejected.

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::error::{Error, Result};
use crate::poly::Poly;
use crate::quasi::{DelayTerm, QuasiPoly};

/// The verdict: the number of closed-loop poles in the open right half-plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// Number of zeros of `χ` with positive real part (counted with multiplicity).
    pub unstable_poles: usize,
    /// Degree `n` of the principal (delay-free, highest-degree) term of `χ`.
    pub degree: usize,
    /// Frequency up to which `χ(jω)` was swept before the analytic tail (rad/s).
    pub swept_to_rad_s: f64,
}

impl Stability {
    /// Whether the closed loop is (asymptotically) stable.
    #[must_use]
    pub fn is_stable(&self) -> bool {
        self.unstable_poles == 0
    }
}

/// `χ` with its delays shifted to start at 0, split into the principal term and the rest.
pub(super) struct Retarded {
    /// The delay-free term `p_0`.
    pub principal: Poly,
    /// Roots of `p_0`.
    pub principal_roots: Vec<Complex64>,
    /// The other terms (delays > 0), all of degree below `deg p_0`.
    pub rest: Vec<DelayTerm>,
}

impl Retarded {
    /// Splits `χ`; errors for the zero function or a neutral/advanced one.
    pub(super) fn new(chi: &QuasiPoly) -> Result<Self> {
        let terms = chi.terms();
        let Some(first) = terms.first() else {
            return Err(Error::Singular {
                what: "characteristic function is identically zero".into(),
            });
        };
        let shift = first.delay_s;
        let principal = first.poly.clone();
        let rest: Vec<DelayTerm> = terms[1..]
            .iter()
            .map(|t| DelayTerm {
                poly: t.poly.clone(),
                delay_s: t.delay_s - shift,
            })
            .collect();
        let n = principal.degree();
        if let Some(t) = rest.iter().find(|t| t.poly.degree() >= n) {
            return Err(Error::Infeasible {
                reason: format!(
                    "characteristic quasi-polynomial is not retarded: a term delayed by {} s has \
                     degree {} >= {} (the delay-free term's); neutral systems are not supported",
                    t.delay_s,
                    t.poly.degree(),
                    n
                ),
            });
        }
        let principal_roots = principal.roots()?;
        Ok(Self {
            principal,
            principal_roots,
            rest,
        })
    }

    /// The value at `jω` (of the shifted function).
    pub(super) fn eval(&self, freq_rad_s: f64) -> Complex64 {
        self.eval_with_share(freq_rad_s).0
    }

    /// The value at `jω` and the delayed terms' share `Σ_k |p_k(jω)| / |p_0(jω)|`.
    fn eval_with_share(&self, freq_rad_s: f64) -> (Complex64, f64) {
        let p0 = self.principal.eval_imag_axis(freq_rad_s);
        let (mut sum, mut abs) = (p0, 0.0);
        for t in &self.rest {
            let v = t.freq_response(freq_rad_s);
            sum += v;
            abs += v.norm();
        }
        (sum, abs / p0.norm())
    }

    /// The largest delay of the shifted function.
    pub(super) fn max_delay_s(&self) -> f64 {
        self.rest.iter().map(|t| t.delay_s).fold(0.0, f64::max)
    }

    /// A frequency above which the principal term dominates by a factor 2, given an extra
    /// family of terms `extra` (scaled by `extra_gain`) that may be added to `rest`.
    pub(super) fn dominance_freq(&self, extra: &[&Poly], extra_gain: f64) -> Result<f64> {
        let mut bounds: Vec<(f64, Vec<f64>)> = Vec::new();
        for p in self.rest.iter().map(|t| &t.poly) {
            bounds.push((p.leading().abs(), root_magnitudes(p)?));
        }
        for p in extra {
            bounds.push((p.leading().abs() * extra_gain, root_magnitudes(p)?));
        }
        let r0: Vec<f64> = self.principal_roots.iter().map(|r| r.norm()).collect();
        let lead0 = self.principal.leading().abs();
        let r0_max = r0.iter().copied().fold(0.0, f64::max);
        let ratio = |w: f64| -> f64 {
            bounds
                .iter()
                .map(|(lead, roots)| {
                    let mut x = lead / lead0;
                    for (i, r0i) in r0.iter().enumerate() {
                        let num = roots.get(i).map_or(1.0, |r| w + r);
                        x *= num / (w - r0i);
                    }
                    x
                })
                .sum()
        };
        let mut w = (2.0 * r0_max).max(1e-3);
        for _ in 0..400 {
            if ratio(w) < 0.5 {
                return Ok(w);
            }
            w *= 1.25;
        }
        Err(Error::Numerical {
            what: "no frequency found where the delay-free term of χ dominates".into(),
        })
    }

    /// `Δarg p_0(jω)` from `w` to `∞` (valid for `w > max |r_0|`).
    pub(super) fn principal_tail(&self, w: f64) -> f64 {
        self.principal_roots
            .iter()
            .map(|r| PI / 2.0 - (w - r.im).atan2(-r.re))
            .sum()
    }
}

fn root_magnitudes(p: &Poly) -> Result<Vec<f64>> {
    Ok(p.roots()?.iter().map(|r| r.norm()).collect())
}

/// Counts the right-half-plane zeros of a retarded characteristic quasi-polynomial by the
/// argument principle along the imaginary axis (see the module docs).
///
/// # Errors
/// [`Error::Infeasible`] for a neutral or advanced `χ`; [`Error::Singular`] for `χ ≡ 0`;
/// [`Error::Numerical`] when `χ` vanishes (numerically) on the imaginary axis — a closed-loop
/// pole on the stability boundary — or the count is not an integer.
pub fn rhp_zeros(chi: &QuasiPoly) -> Result<Stability> {
    let rt = Retarded::new(chi)?;
    let n = rt.principal.degree();
    let w_end = rt.dominance_freq(&[], 0.0)?;
    let tau = rt.max_delay_s();
    let delta = sweep(|w| rt.eval_with_share(w), w_end, tau)?;
    let z_end = rt.eval(w_end);
    let tail =
        rt.principal_tail(w_end) - (z_end / rt.principal.eval(Complex64::new(0.0, w_end))).arg();
    let count = n as f64 / 2.0 - (delta + tail) / PI;
    let rounded = count.round();
    if (count - rounded).abs() > 0.05 || rounded < 0.0 {
        return Err(Error::Numerical {
            what: format!("argument principle gave a non-integer count {count}"),
        });
    }
    Ok(Stability {
        unstable_poles: rounded as usize,
        degree: n,
        swept_to_rad_s: w_end,
    })
}

/// Unwrapped phase change of `χ(jω)` over `[0, w_end]` by adaptive steps; `f(ω)` returns
/// `χ(jω)` and the share `ρ(ω)` of the delayed terms (largest delay `tau_s`).
///
/// A step is accepted when `χ` changes by less than 30 % between its ends and midpoint and
/// the delayed terms rotate by at most 0.3 rad relative to `p_0` (`τ·h·ρ ≤ 0.3` with `ρ`
/// the largest of the three sampled shares, and never a step over `0.3/τ` where `ρ ≥ 1`):
/// where the delayed terms are a small share of `χ` (high frequency), their rotation cannot
/// wind `χ` around 0, so the step grows with `1/ρ`, up to 2 % of ω (and `w_end/50`).
fn sweep(f: impl Fn(f64) -> (Complex64, f64), w_end: f64, tau_s: f64) -> Result<f64> {
    const REL: f64 = 0.3;
    const ROTATION: f64 = 0.3;
    let (mut z0, mut rho0) = f(0.0);
    if z0.norm() == 0.0 || !z0.norm().is_finite() {
        return Err(Error::Numerical {
            what: "characteristic function vanishes at s = 0: closed-loop pole at the origin"
                .into(),
        });
    }
    let cap = w_end / 50.0;
    let rotation_cap = if tau_s > 0.0 { ROTATION / tau_s } else { cap };
    // The largest step allowed at `w` for a delayed share `rho`.
    let h_max = |w: f64, rho: f64| -> f64 {
        if tau_s <= 0.0 {
            return cap;
        }
        let by_share = if rho < 1.0 {
            (ROTATION / (tau_s * rho)).min(0.02 * w)
        } else {
            0.0
        };
        rotation_cap.max(by_share).min(cap)
    };
    let mut w = 0.0;
    let mut h = h_max(0.0, rho0) / 16.0;
    let mut total = 0.0;
    while w < w_end {
        let step = h.min(w_end - w);
        let w1 = if w + step >= w_end { w_end } else { w + step };
        let (z1, rho1) = f(w1);
        let (zm, rhom) = f(0.5 * (w + w1));
        let close = |a: Complex64, b: Complex64| (a - b).norm() <= REL * a.norm().min(b.norm());
        let rho = rho0.max(rhom).max(rho1);
        let rotation_ok = w1 - w <= h_max(w, rho) * (1.0 + 1e-12);
        if rotation_ok && close(z0, zm) && close(zm, z1) && close(z0, z1) {
            total += (z1 / z0).arg();
            let change = (z1 - z0).norm() / z0.norm();
            w = w1;
            z0 = z1;
            rho0 = rho1;
            if change < 0.05 {
                h *= 2.0;
            }
            h = h.min(h_max(w, rho0));
        } else {
            h = if rotation_ok {
                0.5 * h
            } else {
                (0.5 * h).min(h_max(w, rho))
            };
            if h < 1e-13 * (1.0 + w) {
                return Err(Error::Numerical {
                    what: format!(
                        "characteristic function vanishes on the imaginary axis near ω = {w}                          rad/s: closed-loop pole on the stability boundary"
                    ),
                });
            }
        }
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomial_counts() {
        // (s − 1)(s + 2)(s² − 0.2s + 4): 3 RHP zeros.
        let p = Poly::new(vec![-1.0, 1.0])
            * Poly::new(vec![2.0, 1.0])
            * Poly::new(vec![4.0, -0.2, 1.0]);
        let v = rhp_zeros(&QuasiPoly::from_poly(p)).expect("counted");
        assert_eq!(v.unstable_poles, 3);
        let q = Poly::new(vec![1.0, 1.0]) * Poly::second_order(3.0, 0.01);
        assert_eq!(
            rhp_zeros(&QuasiPoly::from_poly(q))
                .expect("counted")
                .unstable_poles,
            0
        );
    }

    #[test]
    fn neutral_is_rejected() {
        let chi = QuasiPoly::new(vec![
            (Poly::new(vec![1.0, 1.0]), 0.0),
            (Poly::new(vec![0.0, 0.5]), 0.3),
        ])
        .expect("valid");
        assert!(matches!(rhp_zeros(&chi), Err(Error::Infeasible { .. })));
    }

    #[test]
    fn zero_on_the_axis_is_reported() {
        // s² + 4 has zeros at ±2j.
        let chi = QuasiPoly::from_poly(Poly::new(vec![4.0, 0.0, 1.0]));
        assert!(matches!(rhp_zeros(&chi), Err(Error::Numerical { .. })));
    }
}
