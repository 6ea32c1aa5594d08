//! Rational transfer functions `N(s)/D(s)` and their zero-pole-gain view.
//!
//! Pure delays are not part of [`Tf`]; the delay-aware objects built on top of it live in
//! [`crate::quasi`]. Evaluating at `s = jω` is exact.

use num_complex::Complex64;

use crate::error::{Error, Result};
use crate::poly::Poly;

/// A rational transfer function `num(s) / den(s)` with real coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct Tf {
    /// Numerator.
    pub num: Poly,
    /// Denominator (never the zero polynomial).
    pub den: Poly,
}

/// Zero-pole-gain form: `gain · Π(s − zᵢ) / Π(s − pᵢ)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Zpk {
    /// Zeros, sorted by real part.
    pub zeros: Vec<Complex64>,
    /// Poles, sorted by real part.
    pub poles: Vec<Complex64>,
    /// Ratio of the leading coefficients of numerator and denominator.
    pub gain: f64,
}

impl Tf {
    /// `num / den`.
    ///
    /// # Errors
    /// [`Error::Singular`] when `den` is the zero polynomial.
    pub fn new(num: Poly, den: Poly) -> Result<Self> {
        if den.is_zero() {
            return Err(Error::Singular {
                what: "transfer function with a zero denominator".into(),
            });
        }
        Ok(Self { num, den })
    }

    /// The constant transfer function `k`.
    #[must_use]
    pub fn constant(k: f64) -> Self {
        Self {
            num: Poly::constant(k),
            den: Poly::one(),
        }
    }

    /// `1/s`.
    #[must_use]
    pub fn integrator() -> Self {
        Self {
            num: Poly::one(),
            den: Poly::s(),
        }
    }

    /// From zeros, poles and gain (complex ones in conjugate pairs).
    #[must_use]
    pub fn from_zpk(zeros: &[Complex64], poles: &[Complex64], gain: f64) -> Self {
        Self {
            num: Poly::from_roots(zeros).scale(gain),
            den: Poly::from_roots(poles),
        }
    }

    /// Value at a complex point `s`.
    #[must_use]
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.num.eval(s) / self.den.eval(s)
    }

    /// Frequency response `G(jω)`.
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64) -> Complex64 {
        self.eval(Complex64::new(0.0, freq_rad_s))
    }

    /// `num(0)/den(0)` (infinite when there is a pole at the origin).
    #[must_use]
    pub fn dc_gain(&self) -> f64 {
        self.num.eval_real(0.0) / self.den.eval_real(0.0)
    }

    /// Whether `deg num ≤ deg den`.
    #[must_use]
    pub fn is_proper(&self) -> bool {
        self.num.degree() <= self.den.degree() || self.num.is_zero()
    }

    /// Whether `deg num < deg den`.
    #[must_use]
    pub fn is_strictly_proper(&self) -> bool {
        self.num.degree() < self.den.degree() || self.num.is_zero()
    }

    /// Zeros (roots of the numerator). The zero function has none.
    ///
    /// # Errors
    /// Propagates root-finding failures.
    pub fn zeros(&self) -> Result<Vec<Complex64>> {
        if self.num.is_zero() {
            return Ok(Vec::new());
        }
        self.num.roots()
    }

    /// Poles (roots of the denominator).
    ///
    /// # Errors
    /// Propagates root-finding failures.
    pub fn poles(&self) -> Result<Vec<Complex64>> {
        self.den.roots()
    }

    /// Zero-pole-gain view.
    ///
    /// # Errors
    /// Propagates root-finding failures.
    pub fn zpk(&self) -> Result<Zpk> {
        Ok(Zpk {
            zeros: self.zeros()?,
            poles: self.poles()?,
            gain: self.num.leading() / self.den.leading(),
        })
    }

    /// The same function with a monic denominator.
    ///
    /// # Errors
    /// Never in practice (the denominator is non-zero); kept fallible for uniformity.
    pub fn normalised(&self) -> Result<Self> {
        let lead = self.den.leading();
        Ok(Self {
            num: self.num.scale(1.0 / lead),
            den: self.den.monic()?,
        })
    }

    /// `1 / self`.
    ///
    /// # Errors
    /// [`Error::Singular`] when the numerator is zero.
    pub fn inverse(&self) -> Result<Self> {
        Self::new(self.den.clone(), self.num.clone())
    }

    /// Negative feedback `self / (1 + self·h)`.
    ///
    /// # Errors
    /// [`Error::Singular`] when the closed-loop denominator vanishes identically.
    pub fn feedback(&self, h: &Tf) -> Result<Self> {
        let num = &self.num * &h.den;
        let den = &(&self.den * &h.den) + &(&self.num * &h.num);
        Self::new(num, den)
    }

    /// Multiplies by a constant.
    #[must_use]
    pub fn scale(&self, k: f64) -> Self {
        Self {
            num: self.num.scale(k),
            den: self.den.clone(),
        }
    }
}

/// `Mul`, `Add`, `Neg` and `Sub` on references of a ratio type `$t { num, den }` whose
/// numerator and denominator multiply and add by reference and which has `scale(k)`:
/// [`Tf`] here and [`crate::quasi::DelayTf`] (written once for both). `a + b` keeps a common
/// denominator as it is; otherwise it cross-multiplies.
macro_rules! ratio_ops {
    ($t:ident) => {
        impl std::ops::Mul for &$t {
            type Output = $t;
            fn mul(self, rhs: &$t) -> $t {
                $t {
                    num: &self.num * &rhs.num,
                    den: &self.den * &rhs.den,
                }
            }
        }

        impl std::ops::Add for &$t {
            type Output = $t;
            fn add(self, rhs: &$t) -> $t {
                if self.den == rhs.den {
                    return $t {
                        num: &self.num + &rhs.num,
                        den: self.den.clone(),
                    };
                }
                $t {
                    num: &(&self.num * &rhs.den) + &(&rhs.num * &self.den),
                    den: &self.den * &rhs.den,
                }
            }
        }

        impl std::ops::Neg for &$t {
            type Output = $t;
            fn neg(self) -> $t {
                self.scale(-1.0)
            }
        }

        impl std::ops::Sub for &$t {
            type Output = $t;
            fn sub(self, rhs: &$t) -> $t {
                self + &(-rhs)
            }
        }
    };
}
pub(crate) use ratio_ops;

ratio_ops!(Tf);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feedback_of_integrator() {
        // k/s with unity feedback → k/(s + k).
        let g = Tf::integrator().scale(3.0);
        let t = g.feedback(&Tf::constant(1.0)).expect("well-posed");
        assert!((t.dc_gain() - 1.0).abs() < 1e-15);
        let p = t.poles().expect("poles");
        assert!((p[0] - Complex64::new(-3.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn zpk_round_trip() {
        let zeros = [Complex64::new(-0.5, 0.0)];
        let poles = [
            Complex64::new(-1.0, 1.0),
            Complex64::new(-1.0, -1.0),
            Complex64::new(-3.0, 0.0),
        ];
        let g = Tf::from_zpk(&zeros, &poles, 2.5);
        let z = g.zpk().expect("zpk");
        assert!((z.gain - 2.5).abs() < 1e-12);
        assert!((z.zeros[0] - zeros[0]).norm() < 1e-12);
        assert!((z.poles[0] - poles[2]).norm() < 1e-12);
    }

    #[test]
    fn sum_and_product_evaluate_pointwise() {
        let a = Tf::new(Poly::new(vec![1.0]), Poly::new(vec![1.0, 1.0])).expect("tf");
        let b = Tf::new(Poly::new(vec![0.0, 2.0]), Poly::new(vec![4.0, 0.0, 1.0])).expect("tf");
        let s = Complex64::new(0.3, 2.1);
        assert!(((&a + &b).eval(s) - (a.eval(s) + b.eval(s))).norm() < 1e-12);
        assert!(((&a * &b).eval(s) - a.eval(s) * b.eval(s)).norm() < 1e-12);
        assert!(((&a - &b).eval(s) - (a.eval(s) - b.eval(s))).norm() < 1e-12);
    }

    #[test]
    fn zero_denominator_is_an_error() {
        assert!(Tf::new(Poly::one(), Poly::zero()).is_err());
    }
}
