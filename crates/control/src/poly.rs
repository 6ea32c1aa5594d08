//! Real polynomials in `s`.
//!
//! Coefficients are stored in **ascending** powers: `coeffs[k]` multiplies `s^k`, so
//! `Poly::new(vec![2.0, 3.0, 1.0])` is `s² + 3s + 2`. Evaluation at a complex point uses
//! Horner's rule; roots are the eigenvalues of the companion matrix (through nalgebra's
//! Schur decomposition).

use std::ops::{Add, Mul, Neg, Sub};

use nalgebra::{DMatrix, Schur};
use num_complex::Complex64;

use crate::error::{Error, Result};

/// Iteration cap of the Schur decomposition behind [`Poly::roots`] (per scaling tried).
pub const SCHUR_MAX_ITERATIONS: usize = 100_000;

/// A real polynomial, coefficients in ascending powers of `s`.
///
/// The representation is kept trimmed: the leading coefficient is non-zero unless the
/// polynomial is the zero polynomial, which is stored as `[0.0]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Poly {
    coeffs: Vec<f64>,
}

impl Poly {
    /// A polynomial from ascending coefficients (`coeffs[k]` multiplies `s^k`).
    /// Trailing zeros are trimmed; an empty vector is the zero polynomial.
    #[must_use]
    pub fn new(mut coeffs: Vec<f64>) -> Self {
        while coeffs.len() > 1 && coeffs.last() == Some(&0.0) {
            coeffs.pop();
        }
        if coeffs.is_empty() {
            coeffs.push(0.0);
        }
        Self { coeffs }
    }

    /// A polynomial from descending coefficients, as MATLAB writes them
    /// (`[1, 3, 2]` is `s² + 3s + 2`).
    #[must_use]
    pub fn from_descending(coeffs: &[f64]) -> Self {
        Self::new(coeffs.iter().rev().copied().collect())
    }

    /// The constant polynomial `c`.
    #[must_use]
    pub fn constant(c: f64) -> Self {
        Self::new(vec![c])
    }

    /// The polynomial `s`.
    #[must_use]
    pub fn s() -> Self {
        Self::new(vec![0.0, 1.0])
    }

    /// The zero polynomial.
    #[must_use]
    pub fn zero() -> Self {
        Self::constant(0.0)
    }

    /// The polynomial `1`.
    #[must_use]
    pub fn one() -> Self {
        Self::constant(1.0)
    }

    /// The monic polynomial with the given roots. Complex roots must come in conjugate
    /// pairs (the imaginary part of the product is dropped).
    #[must_use]
    pub fn from_roots(roots: &[Complex64]) -> Self {
        let mut c = vec![Complex64::new(1.0, 0.0)];
        for &r in roots {
            let mut next = vec![Complex64::new(0.0, 0.0); c.len() + 1];
            for (k, &ck) in c.iter().enumerate() {
                next[k + 1] += ck;
                next[k] -= ck * r;
            }
            c = next;
        }
        Self::new(c.into_iter().map(|z| z.re).collect())
    }

    /// `s² + 2ζωs + ω²`, the monic second-order factor with natural frequency
    /// `freq_rad_s` and damping `damping`.
    #[must_use]
    pub fn second_order(freq_rad_s: f64, damping: f64) -> Self {
        Self::new(vec![
            freq_rad_s * freq_rad_s,
            2.0 * damping * freq_rad_s,
            1.0,
        ])
    }

    /// `(s/ω)² + 2ζ(s/ω) + 1`, the second-order factor normalised to 1 at `s = 0`.
    #[must_use]
    pub fn second_order_normalised(freq_rad_s: f64, damping: f64) -> Self {
        Self::new(vec![
            1.0,
            2.0 * damping / freq_rad_s,
            1.0 / (freq_rad_s * freq_rad_s),
        ])
    }

    /// Ascending coefficients.
    #[must_use]
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// Degree (0 for constants, including the zero polynomial).
    #[must_use]
    pub fn degree(&self) -> usize {
        self.coeffs.len() - 1
    }

    /// Whether this is the zero polynomial.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        self.coeffs.len() == 1 && self.coeffs[0] == 0.0
    }

    /// Leading coefficient (of `s^degree`).
    #[must_use]
    pub fn leading(&self) -> f64 {
        self.coeffs[self.coeffs.len() - 1]
    }

    /// Value at a real point.
    #[must_use]
    pub fn eval_real(&self, x: f64) -> f64 {
        self.coeffs.iter().rev().fold(0.0, |acc, &c| acc * x + c)
    }

    /// Value at a complex point (Horner's rule).
    #[must_use]
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.coeffs
            .iter()
            .rev()
            .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c)
    }

    /// Value on the imaginary axis, `p(jω)`: the even and the odd coefficients are evaluated
    /// as real polynomials in `−ω²`, `p(jω) = E(−ω²) + jω·O(−ω²)` (a real Horner step each
    /// instead of a complex one; same result as [`Self::eval`] at `s = jω` up to rounding).
    #[must_use]
    pub fn eval_imag_axis(&self, freq_rad_s: f64) -> Complex64 {
        let x = -freq_rad_s * freq_rad_s;
        let (mut even, mut odd) = (0.0, 0.0);
        for (k, &c) in self.coeffs.iter().enumerate().rev() {
            if k % 2 == 0 {
                even = even * x + c;
            } else {
                odd = odd * x + c;
            }
        }
        Complex64::new(even, freq_rad_s * odd)
    }

    /// The derivative `dp/ds`.
    #[must_use]
    pub fn derivative(&self) -> Self {
        if self.coeffs.len() == 1 {
            return Self::zero();
        }
        Self::new(
            self.coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, &c)| k as f64 * c)
                .collect(),
        )
    }

    /// Multiplies every coefficient by `k`.
    #[must_use]
    pub fn scale(&self, k: f64) -> Self {
        Self::new(self.coeffs.iter().map(|c| c * k).collect())
    }

    /// `p(s)^n`.
    #[must_use]
    pub fn powi(&self, n: u32) -> Self {
        (0..n).fold(Self::one(), |acc, _| &acc * self)
    }

    /// The polynomial divided by its leading coefficient.
    ///
    /// # Errors
    /// [`Error::Singular`] for the zero polynomial.
    pub fn monic(&self) -> Result<Self> {
        if self.is_zero() {
            return Err(Error::Singular {
                what: "monic form of the zero polynomial".into(),
            });
        }
        Ok(self.scale(1.0 / self.leading()))
    }

    /// Roots: the eigenvalues of the companion matrix. A constant has no roots.
    ///
    /// Roots are returned sorted by real part, then imaginary part.
    ///
    /// # Errors
    /// [`Error::Singular`] for the zero polynomial (every point is a root);
    /// [`Error::NotConverged`] when the Schur iteration does not converge within
    /// [`SCHUR_MAX_ITERATIONS`] or gives non-finite eigenvalues.
    pub fn roots(&self) -> Result<Vec<Complex64>> {
        if self.is_zero() {
            return Err(Error::Singular {
                what: "roots of the zero polynomial".into(),
            });
        }
        let n = self.degree();
        if n == 0 {
            return Ok(Vec::new());
        }
        // Exact zero roots first (keeps `s·p(s)` exact).
        let zeros_at_origin = self.coeffs.iter().take_while(|&&c| c == 0.0).count();
        let reduced = &self.coeffs[zeros_at_origin..];
        let m = reduced.len() - 1;
        let mut roots = vec![Complex64::new(0.0, 0.0); zeros_at_origin];
        if m > 0 {
            // Scale s = σ·t so that the roots of q(t) cluster around |t| = 1 (σ = the geometric
            // mean of the root magnitudes); unscaled companion matrices of polynomials whose
            // roots span many decades (e.g. a double root at −1/ε next to roots near 1) make
            // the Schur iteration fail.
            let lead = reduced[m];
            let geometric = (reduced[0] / lead).abs().powf(1.0 / m as f64);
            let scales = [geometric, 1.0];
            let mut found = None;
            for sigma in scales.into_iter().filter(|s| s.is_finite() && *s > 0.0) {
                let mut companion = DMatrix::<f64>::zeros(m, m);
                for i in 1..m {
                    companion[(i, i - 1)] = 1.0;
                }
                for (i, &c) in reduced.iter().take(m).enumerate() {
                    // q_i = c_i σ^i / (lead σ^m)
                    companion[(i, m - 1)] = -c / lead * sigma.powi(i as i32 - m as i32);
                }
                let eig = Schur::try_new(companion, f64::EPSILON, SCHUR_MAX_ITERATIONS)
                    .map(|schur| schur.complex_eigenvalues());
                if let Some(eig) =
                    eig.filter(|e| e.iter().all(|z| z.re.is_finite() && z.im.is_finite()))
                {
                    found = Some(eig.iter().map(|z| z * sigma).collect::<Vec<_>>());
                    break;
                }
            }
            let found = found.ok_or_else(|| Error::NotConverged {
                what: format!(
                    "roots of a degree-{m} polynomial (Schur iteration of the companion matrix)"
                ),
                limit: SCHUR_MAX_ITERATIONS,
            })?;
            roots.extend(found);
        }
        roots.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        Ok(roots)
    }
}

impl Add for &Poly {
    type Output = Poly;
    fn add(self, rhs: &Poly) -> Poly {
        let n = self.coeffs.len().max(rhs.coeffs.len());
        Poly::new(
            (0..n)
                .map(|k| {
                    self.coeffs.get(k).copied().unwrap_or(0.0)
                        + rhs.coeffs.get(k).copied().unwrap_or(0.0)
                })
                .collect(),
        )
    }
}

impl Sub for &Poly {
    type Output = Poly;
    fn sub(self, rhs: &Poly) -> Poly {
        self + &(-rhs)
    }
}

impl Neg for &Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.scale(-1.0)
    }
}

impl Mul for &Poly {
    type Output = Poly;
    fn mul(self, rhs: &Poly) -> Poly {
        let mut c = vec![0.0; self.coeffs.len() + rhs.coeffs.len() - 1];
        for (i, &a) in self.coeffs.iter().enumerate() {
            for (j, &b) in rhs.coeffs.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly::new(c)
    }
}

macro_rules! forward_owned {
    ($tr:ident, $f:ident) => {
        impl $tr for Poly {
            type Output = Poly;
            fn $f(self, rhs: Poly) -> Poly {
                (&self).$f(&rhs)
            }
        }
        impl $tr<&Poly> for Poly {
            type Output = Poly;
            fn $f(self, rhs: &Poly) -> Poly {
                (&self).$f(rhs)
            }
        }
    };
}
forward_owned!(Add, add);
forward_owned!(Sub, sub);
forward_owned!(Mul, mul);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trims_and_evaluates() {
        let p = Poly::new(vec![2.0, 3.0, 1.0, 0.0]);
        assert_eq!(p.degree(), 2);
        assert_eq!(p.eval_real(1.0), 6.0);
        let z = p.eval(Complex64::new(0.0, 1.0));
        assert!((z - Complex64::new(1.0, 3.0)).norm() < 1e-15);
    }

    #[test]
    fn imaginary_axis_evaluation_matches_horner() {
        let p = Poly::new(vec![0.3, -2.0, 5.0, 1.5, -0.25, 4.0, 1e-3]);
        for w in [0.0, 1e-4, 0.7, 3.0, 125.0, 3e3] {
            let want = p.eval(Complex64::new(0.0, w));
            let got = p.eval_imag_axis(w);
            assert!(
                (got - want).norm() <= 1e-14 * want.norm().max(1.0),
                "{w}: {got} {want}"
            );
        }
        assert_eq!(
            Poly::constant(2.5).eval_imag_axis(7.0),
            Complex64::new(2.5, 0.0)
        );
    }

    #[test]
    fn multiplies_and_adds() {
        let a = Poly::new(vec![1.0, 1.0]);
        let b = Poly::new(vec![2.0, 1.0]);
        assert_eq!((&a * &b).coeffs(), &[2.0, 3.0, 1.0]);
        assert_eq!((&a + &b).coeffs(), &[3.0, 2.0]);
        assert!((&a - &a).is_zero());
    }

    #[test]
    fn roots_of_known_polynomial() {
        // (s + 1)(s + 2)(s² + 2s + 5): roots -1, -2, -1 ± 2j.
        let p = Poly::new(vec![1.0, 1.0])
            * Poly::new(vec![2.0, 1.0])
            * Poly::second_order(5f64.sqrt(), 1.0 / 5f64.sqrt());
        let r = p.roots().expect("non-zero polynomial");
        let expected = [
            Complex64::new(-2.0, 0.0),
            Complex64::new(-1.0, -2.0),
            Complex64::new(-1.0, 0.0),
            Complex64::new(-1.0, 2.0),
        ];
        assert_eq!(r.len(), 4);
        for want in expected {
            assert!(
                r.iter().any(|got| (got - want).norm() < 1e-9),
                "{want} not among {r:?}"
            );
        }
    }

    #[test]
    fn from_roots_round_trips() {
        let roots = [
            Complex64::new(-0.5, 1.5),
            Complex64::new(-0.5, -1.5),
            Complex64::new(0.0, 0.0),
        ];
        let p = Poly::from_roots(&roots);
        assert_eq!(p.degree(), 3);
        for r in roots {
            assert!(p.eval(r).norm() < 1e-12);
        }
        assert!((p.roots().expect("roots")[0] - Complex64::new(-0.5, -1.5)).norm() < 1e-12);
    }

    #[test]
    fn roots_spanning_many_decades_are_finite() {
        // The principal term of a closed-loop characteristic quasi-polynomial with ε = 1e-4:
        // a double root at −1e4 next to roots between 1.4 and 125 rad/s. Unscaled, the Schur
        // iteration of its companion matrix does not converge (NaN eigenvalues).
        let p = Poly::new(vec![
            45.0,
            105.2375052631579,
            103.06580820861363,
            50.5681570479873,
            10.290472975087896,
            0.06578887015893063,
            0.00262854096403143,
            9.474341424753244e-6,
            2.1172211941658343e-7,
            3.7021138946493377e-10,
            5.429854038621136e-12,
            1.0757067746073968e-15,
            5.3621268373400913e-20,
        ]);
        let r = p.roots().expect("converges");
        assert_eq!(r.len(), 12);
        let big = r.iter().filter(|z| (z.norm() - 1e4).abs() < 1.0).count();
        assert_eq!(big, 2, "{r:?}");
        for z in &r {
            assert!(z.re.is_finite() && z.im.is_finite());
            assert!(z.re < 0.0, "stable roots only: {z}");
        }
    }

    #[test]
    fn derivative_and_zero_roots_error() {
        let p = Poly::from_descending(&[1.0, 0.0, -4.0]);
        assert_eq!(p.derivative().coeffs(), &[0.0, 2.0]);
        assert!(Poly::zero().roots().is_err());
        assert!(Poly::constant(3.0).roots().expect("constant").is_empty());
    }
}
