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
//! Δarg χ(jω) on [0, W]: where Σ_{k≥1}|p_k| < 0.9|p_0| is proved on an interval from the
//!                       roots (|jω − r| is convex in ω), one step: Δarg p_0 from its roots
//!                       + the end values of arg(χ/p_0), which cannot wind (Re χ/p_0 > 0);
//!                       elsewhere adaptive steps (each accepted step changes χ by < 30 % at
//!                       its midpoint and end, so the phase increment is unambiguous)
//!   + tail [W, ∞): Σ_i (π/2 − arg(jW − r_0,i)) − arg(χ(jW)/p_0(jW))
//!   ▼
//! unstable poles Z = n/2 − Δarg_{0→∞} χ(jω) / π
//! ```
//! Every loop is capped: at most [`MAX_VERDICT_EVALUATIONS`] evaluations of `χ` (then
//! [`Error::NotConverged`]), 400 trial frequencies for `W`, and the Schur iteration of the
//! root finder (see [`crate::poly::Poly::roots`]).
//! The large right half-circle contributes `n·π` because `χ ≈ p_0` there (retarded type);
//! a neutral `χ` (a delayed term of the highest degree) has infinitely many zeros near an
//! asymptotic vertical line and is rejected.

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::error::{Error, Result};
use crate::poly::Poly;
use crate::quasi::{DelayTerm, QuasiPoly};

/// Largest number of evaluations of `χ(jω)` one verdict may use (see [`rhp_zeros_capped`]).
pub const MAX_VERDICT_EVALUATIONS: usize = 400_000;

/// The verdict: the number of closed-loop poles in the open right half-plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// Number of zeros of `χ` with positive real part (counted with multiplicity).
    pub unstable_poles: usize,
    /// Degree `n` of the principal (delay-free, highest-degree) term of `χ`; for a sampled
    /// loop, the order of its closed-loop state (delay samples + plant + controller).
    pub degree: usize,
    /// Frequency up to which `χ(jω)` was swept before the analytic tail (rad/s).
    pub swept_to_rad_s: f64,
    /// Evaluations of `χ(jω)` the verdict used (bounded by the cap).
    pub evaluations: usize,
    /// Largest `|z|` of the closed-loop poles (sampled loops only: the spectral radius of
    /// the closed-loop state matrix, `< 1` iff stable); `None` for a continuous loop.
    pub spectral_radius: Option<f64>,
}

impl Stability {
    /// Whether the closed loop is (asymptotically) stable.
    #[must_use]
    pub fn is_stable(&self) -> bool {
        self.unstable_poles == 0
    }
}

/// `χ` with its delays shifted to start at 0, split into the principal term and the rest.
#[derive(Debug, Clone)]
pub(super) struct Retarded {
    /// The delay-free term `p_0`.
    pub principal: Poly,
    /// Roots of `p_0`.
    pub principal_roots: Vec<Complex64>,
    /// The other terms (delays > 0), all of degree below `deg p_0`.
    pub rest: Vec<DelayTerm>,
    /// Roots of each term of `rest`.
    pub rest_roots: Vec<Vec<Complex64>>,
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
        let rest_roots = rest
            .iter()
            .map(|t| t.poly.roots())
            .collect::<Result<Vec<_>>>()?;
        let principal_roots = principal.roots()?;
        Self::from_parts(principal, principal_roots, rest, rest_roots)
    }

    /// From a principal term and the other terms with their (already computed) roots.
    pub(super) fn from_parts(
        principal: Poly,
        principal_roots: Vec<Complex64>,
        rest: Vec<DelayTerm>,
        rest_roots: Vec<Vec<Complex64>>,
    ) -> Result<Self> {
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
        Ok(Self {
            principal,
            principal_roots,
            rest,
            rest_roots,
        })
    }

    /// The value at `jω` (of the shifted function).
    pub(super) fn eval(&self, freq_rad_s: f64) -> Complex64 {
        let s = Complex64::new(0.0, freq_rad_s);
        self.rest
            .iter()
            .fold(self.principal.eval(s), |acc, t| acc + t.eval(s))
    }

    /// The largest delay of the shifted function.
    pub(super) fn max_delay_s(&self) -> f64 {
        self.rest.iter().map(|t| t.delay_s).fold(0.0, f64::max)
    }

    /// A frequency above which the principal term dominates by a factor 2, given an extra
    /// family of terms `extra` (scaled by `extra_gain`) that may be added to `rest`.
    pub(super) fn dominance_freq(&self, extra: &[&Poly], extra_gain: f64) -> Result<f64> {
        let mut bounds: Vec<(f64, Vec<f64>)> = Vec::new();
        for (t, roots) in self.rest.iter().zip(&self.rest_roots) {
            bounds.push((
                t.poly.leading().abs(),
                roots.iter().map(|r| r.norm()).collect(),
            ));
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
        Err(Error::NotConverged {
            what: format!(
                "no frequency up to {w:.3e} rad/s found where the delay-free term of χ \
                 dominates the delayed ones"
            ),
            limit: 400,
        })
    }

    /// `Δarg p_0(jω)` from `w` to `∞` (valid for `w > max |r_0|`).
    pub(super) fn principal_tail(&self, w: f64) -> f64 {
        self.principal_roots
            .iter()
            .map(|r| PI / 2.0 - (w - r.im).atan2(-r.re))
            .sum()
    }

    /// `Δarg p_0(jω)` from `a` to `b`, continuous; `None` when a root of `p_0` lies on the
    /// imaginary axis between them.
    fn principal_arg_change(&self, a: f64, b: f64) -> Option<f64> {
        let mut total = 0.0;
        for r in &self.principal_roots {
            let x = -r.re;
            let (ya, yb) = (a - r.im, b - r.im);
            if x == 0.0 {
                if (ya > 0.0) != (yb > 0.0) || ya == 0.0 || yb == 0.0 {
                    return None;
                }
            } else {
                total += (yb / x).atan() - (ya / x).atan();
            }
        }
        Some(total)
    }

    /// Whether `Σ_k |p_k(jω)| < 0.9·|p_0(jω)|` on all of `[a, b]`, proved from the roots:
    /// `|jω − r|` is convex in ω, so its sup is at an end and its inf is `|Re r|` when
    /// `Im r ∈ [a, b]` and at an end otherwise. Then `Re(χ/p_0) > 0` on `[a, b]`, so
    /// `arg(χ/p_0)` cannot wind there.
    fn dominated(&self, a: f64, b: f64) -> bool {
        let sup = |r: &Complex64| {
            let ja = Complex64::new(-r.re, a - r.im).norm();
            let jb = Complex64::new(-r.re, b - r.im).norm();
            ja.max(jb)
        };
        let inf = |r: &Complex64| {
            if (a..=b).contains(&r.im) {
                r.re.abs()
            } else {
                let ja = Complex64::new(-r.re, a - r.im).norm();
                let jb = Complex64::new(-r.re, b - r.im).norm();
                ja.min(jb)
            }
        };
        let mut lower0 = self.principal.leading().abs();
        for r in &self.principal_roots {
            lower0 *= inf(r);
        }
        if !(lower0 > 0.0 && lower0.is_finite()) {
            return false;
        }
        let mut upper = 0.0;
        for (t, roots) in self.rest.iter().zip(&self.rest_roots) {
            let mut u = t.poly.leading().abs();
            for r in roots {
                u *= sup(r);
            }
            upper += u;
            if upper.is_nan() || upper >= 0.9 * lower0 {
                return false;
            }
        }
        true
    }
}

fn root_magnitudes(p: &Poly) -> Result<Vec<f64>> {
    Ok(p.roots()?.iter().map(|r| r.norm()).collect())
}

/// Counts the right-half-plane zeros of a retarded characteristic quasi-polynomial by the
/// argument principle along the imaginary axis (see the module docs), with at most
/// [`MAX_VERDICT_EVALUATIONS`] evaluations of `χ`.
///
/// # Errors
/// [`Error::Infeasible`] for a neutral or advanced `χ`; [`Error::Singular`] for `χ ≡ 0`;
/// [`Error::Numerical`] when `χ` vanishes (numerically) on the imaginary axis — a closed-loop
/// pole on the stability boundary — or the count is not an integer; [`Error::NotConverged`]
/// when the sweep would need more evaluations than the cap (dynamics far faster than the
/// delays allow to resolve; see [`super::check_admissible`]).
pub fn rhp_zeros(chi: &QuasiPoly) -> Result<Stability> {
    rhp_zeros_capped(chi, MAX_VERDICT_EVALUATIONS)
}

/// [`rhp_zeros`] with an explicit cap on the evaluations of `χ(jω)`.
///
/// # Errors
/// See [`rhp_zeros`]; [`Error::NotConverged`] when `max_evaluations` is reached.
pub fn rhp_zeros_capped(chi: &QuasiPoly, max_evaluations: usize) -> Result<Stability> {
    let rt = Retarded::new(chi)?;
    let w_end = rt.dominance_freq(&[], 0.0)?;
    verdict(&rt, w_end, max_evaluations)
}

/// The verdict for a split `χ`, swept up to `w_end` (where `p_0` provably dominates by 2).
pub(super) fn verdict(rt: &Retarded, w_end: f64, max_evaluations: usize) -> Result<Stability> {
    let n = rt.principal.degree();
    let tau = rt.max_delay_s();
    let h_max = if tau > 0.0 {
        (0.3 / tau).min(w_end / 50.0)
    } else {
        w_end / 50.0
    };
    let (delta, evaluations) = sweep(rt, w_end, h_max, max_evaluations)?;
    let z_end = rt.eval(w_end);
    let tail =
        rt.principal_tail(w_end) - (z_end / rt.principal.eval(Complex64::new(0.0, w_end))).arg();
    let count = n as f64 / 2.0 - (delta + tail) / PI;
    let rounded = count.round();
    if (count - rounded).abs() > 0.05 || rounded < 0.0 {
        return Err(Error::Numerical {
            what: format!(
                "argument principle gave a non-integer count {count}: a closed-loop pole lies \
                 on or within round-off of the imaginary axis (e.g. a design pole −a very close \
                 to 0), so the verdict cannot be decided"
            ),
        });
    }
    Ok(Stability {
        unstable_poles: rounded as usize,
        degree: n,
        swept_to_rad_s: w_end,
        evaluations: evaluations + 1,
        spectral_radius: None,
    })
}

/// Unwrapped phase change of `χ(jω)` over `[0, w_end]`, and the evaluations used.
///
/// Intervals where the principal term provably dominates (see `Retarded::dominated`) are
/// crossed in one step, their phase change taken from the roots of `p_0` and the end
/// values; elsewhere adaptive steps of at most `h_max` are taken (each accepted step changes
/// `χ` by < 30 % at its midpoint and end, so the phase increment is unambiguous).
fn sweep(rt: &Retarded, w_end: f64, h_max: f64, cap: usize) -> Result<(f64, usize)> {
    const REL: f64 = 0.3;
    let p0 = |w: f64| rt.principal.eval(Complex64::new(0.0, w));
    let mut w = 0.0;
    let mut z0 = rt.eval(0.0);
    let mut evals = 1usize;
    if z0.norm() == 0.0 || !z0.norm().is_finite() {
        return Err(Error::Numerical {
            what: "characteristic function vanishes at s = 0: closed-loop pole at the origin"
                .into(),
        });
    }
    let mut h = h_max / 16.0;
    let mut total = 0.0;
    while w < w_end {
        if evals >= cap {
            return Err(Error::NotConverged {
                what: format!(
                    "stability verdict: sweeping χ(jω) up to {w_end:.3e} rad/s (where its \
                     delay-free term dominates) in steps of at most {h_max:.3e} rad/s (delays up \
                     to {:.3e} s) stopped at ω = {w:.3e} rad/s; the loop has dynamics too fast \
                     for its delays",
                    rt.max_delay_s()
                ),
                limit: cap,
            });
        }
        let w1 = if w + h >= w_end { w_end } else { w + h };
        if w1 <= w {
            return Err(Error::Numerical {
                what: format!("stability verdict: step below the resolution of ω = {w} rad/s"),
            });
        }
        if rt.dominated(w, w1)
            && let Some(dp0) = rt.principal_arg_change(w, w1)
        {
            let z1 = rt.eval(w1);
            evals += 1;
            total += dp0 + (z1 / p0(w1)).arg() - (z0 / p0(w)).arg();
            w = w1;
            z0 = z1;
            h *= 2.0;
            continue;
        }
        if h > h_max {
            h = (0.5 * h).max(h_max);
            continue;
        }
        let z1 = rt.eval(w1);
        let zm = rt.eval(0.5 * (w + w1));
        evals += 2;
        let close = |a: Complex64, b: Complex64| (a - b).norm() <= REL * a.norm().min(b.norm());
        if close(z0, zm) && close(zm, z1) && close(z0, z1) {
            total += (z1 / z0).arg();
            let change = (z1 - z0).norm() / z0.norm();
            w = w1;
            z0 = z1;
            if change < 0.05 {
                h = (2.0 * h).min(h_max);
            }
        } else {
            h *= 0.5;
            if h < 1e-13 * (1.0 + w) {
                return Err(Error::Numerical {
                    what: format!(
                        "characteristic function vanishes on the imaginary axis near ω = {w} \
                         rad/s: closed-loop pole on the stability boundary"
                    ),
                });
            }
        }
    }
    Ok((total, evals))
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
