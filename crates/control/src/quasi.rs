//! Rational functions with pure delays, evaluated exactly (`e^{-jωT}`, no Padé).
//!
//! ```text
//! QuasiPoly   q(s) = Σ_k p_k(s) · e^{-τ_k s}        (Poly terms, delays τ_k ≥ 0 in seconds)
//! DelayTf     G(s) = num(s) / den(s)                (two quasi-polynomials)
//!
//! Tf ──from_tf──▶ DelayTf ──mul/add/feedback──▶ DelayTf ──eval(jω)──▶ Complex64 (exact delay)
//!                 DelayTf::delay(T)        = e^{-Ts}
//!                 DelayTf::fir_integral(T) = (1 − e^{-Ts})/s   (the Smith-predictor FIR)
//! ```
//!
//! The algebra is purely formal: products and sums are formed term by term and **no common
//! factors are cancelled** (except on request: [`DelayTf::cancel_s_factors`] removes a common
//! `s^k`). This is deliberate: the closed-loop characteristic quasi-polynomial `den + num`
//! of a loop built from its blocks then carries every mode of the interconnection.
//!
//! Terms whose delays agree to within `1e-12 s` are merged; terms that become the zero
//! polynomial are dropped.

use std::ops::{Add, Mul, Neg, Sub};

use num_complex::Complex64;

use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::poly::Poly;
use crate::tf::Tf;

/// Delays closer than this (s) are treated as equal when terms are merged.
const DELAY_MERGE_TOL_S: f64 = 1e-12;

/// One term `p(s) · e^{-τ s}` of a [`QuasiPoly`].
#[derive(Debug, Clone, PartialEq)]
pub struct DelayTerm {
    /// The polynomial factor `p(s)`.
    pub poly: Poly,
    /// The delay τ (s, ≥ 0).
    pub delay_s: f64,
}

impl DelayTerm {
    /// `p(s) e^{-τ s}` at a complex point.
    #[must_use]
    pub fn eval(&self, s: Complex64) -> Complex64 {
        let p = self.poly.eval(s);
        if self.delay_s == 0.0 {
            p
        } else {
            p * (-s * self.delay_s).exp()
        }
    }

    /// `p(jω) e^{−jωτ}` (the delay as `cos ωτ − j sin ωτ`, exact).
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64) -> Complex64 {
        let p = self.poly.eval_imag_axis(freq_rad_s);
        if self.delay_s == 0.0 {
            p
        } else {
            let (sin, cos) = (freq_rad_s * self.delay_s).sin_cos();
            p * Complex64::new(cos, -sin)
        }
    }
}

/// A quasi-polynomial `Σ_k p_k(s) e^{-τ_k s}` with real polynomial terms and delays `τ_k ≥ 0`.
///
/// Terms are kept sorted by increasing delay, with distinct delays and non-zero polynomials;
/// the zero quasi-polynomial has no terms.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct QuasiPoly {
    terms: Vec<DelayTerm>,
}

impl QuasiPoly {
    /// From `(polynomial, delay_s)` terms; equal delays are merged.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when a delay is negative or not finite.
    pub fn new(terms: Vec<(Poly, f64)>) -> Result<Self> {
        for (_, delay_s) in &terms {
            check_non_negative("delay_s", *delay_s)?;
        }
        Ok(Self::from_terms_unchecked(
            terms
                .into_iter()
                .map(|(poly, delay_s)| DelayTerm { poly, delay_s })
                .collect(),
        ))
    }

    fn from_terms_unchecked(mut terms: Vec<DelayTerm>) -> Self {
        terms.sort_by(|a, b| a.delay_s.total_cmp(&b.delay_s));
        let mut merged: Vec<DelayTerm> = Vec::with_capacity(terms.len());
        for t in terms {
            match merged.last_mut() {
                Some(last)
                    if (t.delay_s - last.delay_s).abs()
                        <= DELAY_MERGE_TOL_S * last.delay_s.abs().max(1.0) =>
                {
                    last.poly = &last.poly + &t.poly;
                }
                _ => merged.push(t),
            }
        }
        merged.retain(|t| !t.poly.is_zero());
        Self { terms: merged }
    }

    /// The delay-free quasi-polynomial `p(s)`.
    #[must_use]
    pub fn from_poly(p: Poly) -> Self {
        Self::from_terms_unchecked(vec![DelayTerm {
            poly: p,
            delay_s: 0.0,
        }])
    }

    /// `p(s) e^{-τ s}`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when `delay_s` is negative or not finite.
    pub fn delayed(p: Poly, delay_s: f64) -> Result<Self> {
        Self::new(vec![(p, delay_s)])
    }

    /// The zero quasi-polynomial.
    #[must_use]
    pub fn zero() -> Self {
        Self { terms: Vec::new() }
    }

    /// The constant `1`.
    #[must_use]
    pub fn one() -> Self {
        Self::from_poly(Poly::one())
    }

    /// The terms, sorted by increasing delay (distinct delays, non-zero polynomials).
    #[must_use]
    pub fn terms(&self) -> &[DelayTerm] {
        &self.terms
    }

    /// Whether this is the zero quasi-polynomial.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// The largest polynomial degree among the terms (0 for the zero quasi-polynomial).
    #[must_use]
    pub fn degree(&self) -> usize {
        self.terms
            .iter()
            .map(|t| t.poly.degree())
            .max()
            .unwrap_or(0)
    }

    /// The largest delay among the terms (0 when there are none).
    #[must_use]
    pub fn max_delay_s(&self) -> f64 {
        self.terms.last().map_or(0.0, |t| t.delay_s)
    }

    /// The smallest delay among the terms (0 when there are none).
    #[must_use]
    pub fn min_delay_s(&self) -> f64 {
        self.terms.first().map_or(0.0, |t| t.delay_s)
    }

    /// The polynomial when there is a single delay-free term (or none: the zero polynomial).
    #[must_use]
    pub fn as_poly(&self) -> Option<Poly> {
        match self.terms.as_slice() {
            [] => Some(Poly::zero()),
            [t] if t.delay_s == 0.0 => Some(t.poly.clone()),
            _ => None,
        }
    }

    /// Value at a complex point, every delay evaluated exactly as `e^{-τ s}`.
    #[must_use]
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.terms
            .iter()
            .fold(Complex64::new(0.0, 0.0), |acc, t| acc + t.eval(s))
    }

    /// Value at `s = jω`.
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64) -> Complex64 {
        self.terms.iter().fold(Complex64::new(0.0, 0.0), |acc, t| {
            acc + t.freq_response(freq_rad_s)
        })
    }

    /// Multiplies every term by `k`.
    #[must_use]
    pub fn scale(&self, k: f64) -> Self {
        Self::from_terms_unchecked(
            self.terms
                .iter()
                .map(|t| DelayTerm {
                    poly: t.poly.scale(k),
                    delay_s: t.delay_s,
                })
                .collect(),
        )
    }

    /// Multiplies every term by the polynomial `p`.
    #[must_use]
    pub fn mul_poly(&self, p: &Poly) -> Self {
        Self::from_terms_unchecked(
            self.terms
                .iter()
                .map(|t| DelayTerm {
                    poly: &t.poly * p,
                    delay_s: t.delay_s,
                })
                .collect(),
        )
    }

    /// Multiplies by `e^{-τ s}` (adds `τ` to every delay).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when `delay_s` is negative or not finite.
    pub fn delay_by(&self, delay_s: f64) -> Result<Self> {
        check_non_negative("delay_s", delay_s)?;
        Ok(Self::from_terms_unchecked(
            self.terms
                .iter()
                .map(|t| DelayTerm {
                    poly: t.poly.clone(),
                    delay_s: t.delay_s + delay_s,
                })
                .collect(),
        ))
    }

    /// The largest `k` such that `s^k` divides every term (0 for the zero quasi-polynomial).
    #[must_use]
    pub fn s_multiplicity(&self) -> usize {
        self.terms
            .iter()
            .map(|t| t.poly.coeffs().iter().take_while(|&&c| c == 0.0).count())
            .min()
            .unwrap_or(0)
    }

    /// Divides every term by `s^k`. Only exact when `k ≤` [`Self::s_multiplicity`]; lower
    /// coefficients are dropped otherwise.
    #[must_use]
    pub fn div_s_power(&self, k: usize) -> Self {
        Self::from_terms_unchecked(
            self.terms
                .iter()
                .map(|t| DelayTerm {
                    poly: Poly::new(t.poly.coeffs().iter().skip(k).copied().collect()),
                    delay_s: t.delay_s,
                })
                .collect(),
        )
    }
}

impl From<Poly> for QuasiPoly {
    fn from(p: Poly) -> Self {
        Self::from_poly(p)
    }
}

impl Add for &QuasiPoly {
    type Output = QuasiPoly;
    fn add(self, rhs: &QuasiPoly) -> QuasiPoly {
        QuasiPoly::from_terms_unchecked(self.terms.iter().chain(&rhs.terms).cloned().collect())
    }
}

impl Neg for &QuasiPoly {
    type Output = QuasiPoly;
    fn neg(self) -> QuasiPoly {
        self.scale(-1.0)
    }
}

impl Sub for &QuasiPoly {
    type Output = QuasiPoly;
    fn sub(self, rhs: &QuasiPoly) -> QuasiPoly {
        self + &(-rhs)
    }
}

impl Mul for &QuasiPoly {
    type Output = QuasiPoly;
    fn mul(self, rhs: &QuasiPoly) -> QuasiPoly {
        let mut terms = Vec::with_capacity(self.terms.len() * rhs.terms.len());
        for a in &self.terms {
            for b in &rhs.terms {
                terms.push(DelayTerm {
                    poly: &a.poly * &b.poly,
                    delay_s: a.delay_s + b.delay_s,
                });
            }
        }
        QuasiPoly::from_terms_unchecked(terms)
    }
}

/// A ratio of two quasi-polynomials, `num(s)/den(s)`: a transfer function with pure delays.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayTf {
    /// Numerator.
    pub num: QuasiPoly,
    /// Denominator (never the zero quasi-polynomial).
    pub den: QuasiPoly,
}

impl DelayTf {
    /// `num / den`.
    ///
    /// # Errors
    /// [`Error::Singular`] when `den` is the zero quasi-polynomial.
    pub fn new(num: QuasiPoly, den: QuasiPoly) -> Result<Self> {
        if den.is_zero() {
            return Err(Error::Singular {
                what: "delay transfer function with a zero denominator".into(),
            });
        }
        Ok(Self { num, den })
    }

    /// The rational function `tf` (no delay).
    #[must_use]
    pub fn from_tf(tf: &Tf) -> Self {
        Self {
            num: QuasiPoly::from_poly(tf.num.clone()),
            den: QuasiPoly::from_poly(tf.den.clone()),
        }
    }

    /// The constant `k`.
    #[must_use]
    pub fn constant(k: f64) -> Self {
        Self::from_tf(&Tf::constant(k))
    }

    /// The pure delay `e^{-T s}`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when `delay_s` is negative or not finite.
    pub fn delay(delay_s: f64) -> Result<Self> {
        Ok(Self {
            num: QuasiPoly::delayed(Poly::one(), delay_s)?,
            den: QuasiPoly::one(),
        })
    }

    /// The FIR `(1 − e^{-T s})/s`: the integral of the input over the last `window_s` seconds.
    /// It is entire (the zero of the numerator at `s = 0` removes the pole), with value `T` at 0.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when `window_s` is not finite and `> 0`.
    pub fn fir_integral(window_s: f64) -> Result<Self> {
        check_positive("window_s", window_s)?;
        Ok(Self {
            num: QuasiPoly::new(vec![(Poly::one(), 0.0), (Poly::constant(-1.0), window_s)])?,
            den: QuasiPoly::from_poly(Poly::s()),
        })
    }

    /// Value at a complex point (delays exact).
    #[must_use]
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.num.eval(s) / self.den.eval(s)
    }

    /// Frequency response `G(jω)` with every delay evaluated as `e^{-jωτ}`.
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64) -> Complex64 {
        self.num.freq_response(freq_rad_s) / self.den.freq_response(freq_rad_s)
    }

    /// Multiplies by a constant.
    #[must_use]
    pub fn scale(&self, k: f64) -> Self {
        Self {
            num: self.num.scale(k),
            den: self.den.clone(),
        }
    }

    /// `1 / self`.
    ///
    /// # Errors
    /// [`Error::Singular`] when the numerator is zero.
    pub fn inverse(&self) -> Result<Self> {
        Self::new(self.den.clone(), self.num.clone())
    }

    /// Negative feedback `self / (1 + self·h)`, formed without cancellation:
    /// `num·h.den / (den·h.den + num·h.num)`.
    ///
    /// # Errors
    /// [`Error::Singular`] when the closed-loop denominator vanishes identically.
    pub fn feedback(&self, h: &DelayTf) -> Result<Self> {
        let num = &self.num * &h.den;
        let den = &(&self.den * &h.den) + &(&self.num * &h.num);
        Self::new(num, den)
    }

    /// Removes the common factor `s^k` of numerator and denominator (exact: only exactly-zero
    /// low coefficients are removed).
    #[must_use]
    pub fn cancel_s_factors(&self) -> Self {
        let k = if self.num.is_zero() {
            self.den.s_multiplicity()
        } else {
            self.num.s_multiplicity().min(self.den.s_multiplicity())
        };
        if k == 0 {
            return self.clone();
        }
        Self {
            num: self.num.div_s_power(k),
            den: self.den.div_s_power(k),
        }
    }

    /// Whether the numerator degree is below the denominator degree.
    #[must_use]
    pub fn is_strictly_proper(&self) -> bool {
        self.num.is_zero() || self.num.degree() < self.den.degree()
    }
}

impl From<&Tf> for DelayTf {
    fn from(tf: &Tf) -> Self {
        Self::from_tf(tf)
    }
}

crate::tf::ratio_ops!(DelayTf);

#[cfg(test)]
mod tests {
    use super::*;

    fn j(w: f64) -> Complex64 {
        Complex64::new(0.0, w)
    }

    #[test]
    fn delay_phase_is_exact() {
        let d = DelayTf::delay(0.37).expect("valid delay");
        for w in [0.01, 1.0, 17.0, 1234.5] {
            let g = d.freq_response(w);
            assert!((g.norm() - 1.0).abs() < 1e-14);
            let expected = Complex64::from_polar(1.0, -w * 0.37);
            assert!((g - expected).norm() < 1e-13, "ω = {w}");
        }
    }

    #[test]
    fn fir_integral_matches_closed_form() {
        let t = 0.2;
        let fir = DelayTf::fir_integral(t).expect("valid window");
        for w in [1e-3, 0.5, 1.5, 31.4] {
            let expected = (Complex64::new(1.0, 0.0) - (-j(w) * t).exp()) / j(w);
            assert!((fir.freq_response(w) - expected).norm() < 1e-13);
        }
        // Near 0 it tends to T.
        assert!((fir.freq_response(1e-7) - Complex64::new(t, 0.0)).norm() < 1e-7);
        assert!(DelayTf::fir_integral(0.0).is_err());
    }

    #[test]
    fn algebra_evaluates_pointwise() {
        let a = DelayTf::from_tf(
            &Tf::new(Poly::new(vec![1.0, 2.0]), Poly::new(vec![3.0, 1.0, 1.0])).expect("tf"),
        );
        let b = &DelayTf::delay(0.3).expect("delay") * &DelayTf::fir_integral(0.1).expect("fir");
        let s = Complex64::new(0.2, 3.1);
        assert!(((&a * &b).eval(s) - a.eval(s) * b.eval(s)).norm() < 1e-12);
        assert!(((&a + &b).eval(s) - (a.eval(s) + b.eval(s))).norm() < 1e-12);
        assert!(((&a - &b).eval(s) - (a.eval(s) - b.eval(s))).norm() < 1e-12);
        let fb = a.feedback(&b).expect("well-posed");
        let want = a.eval(s) / (1.0 + a.eval(s) * b.eval(s));
        assert!((fb.eval(s) - want).norm() < 1e-12);
    }

    #[test]
    fn equal_delays_merge_and_cancel() {
        let q = QuasiPoly::new(vec![
            (Poly::new(vec![1.0, 1.0]), 0.5),
            (Poly::new(vec![-1.0, -1.0]), 0.5),
            (Poly::one(), 0.0),
        ])
        .expect("valid");
        assert_eq!(q.terms().len(), 1);
        assert_eq!(q.as_poly(), Some(Poly::one()));
        assert!(QuasiPoly::delayed(Poly::one(), -0.1).is_err());
        assert!(DelayTf::new(QuasiPoly::one(), QuasiPoly::zero()).is_err());
    }

    #[test]
    fn cancels_common_s_powers_only() {
        let g = DelayTf::new(
            QuasiPoly::new(vec![(Poly::new(vec![0.0, 0.0, 2.0]), 0.1)]).expect("valid"),
            QuasiPoly::new(vec![
                (Poly::new(vec![0.0, 1.0, 1.0]), 0.0),
                (Poly::new(vec![0.0, 3.0]), 0.2),
            ])
            .expect("valid"),
        )
        .expect("tf");
        let c = g.cancel_s_factors();
        assert_eq!(c.den.s_multiplicity(), 0);
        assert_eq!(c.num.s_multiplicity(), 1);
        let s = Complex64::new(0.3, 0.7);
        assert!((c.eval(s) - g.eval(s)).norm() < 1e-12);
    }
}
