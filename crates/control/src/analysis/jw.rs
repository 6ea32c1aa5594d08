//! Fast exact evaluation of quasi-polynomials and delay transfer functions on `s = jω`.
//!
//! ```text
//! p(jω) = Σ_k c_k (jω)^k = E(−ω²) + jω·O(−ω²)     E, O: even/odd coefficients, real Horner
//! q(jω) = Σ_i p_i(jω)·(cos ωτ_i − j sin ωτ_i)      one sincos per distinct delay
//! ```
//! Real Horner on half the degree instead of complex Horner: the same values to rounding.

use num_complex::Complex64;

use crate::quasi::{DelayTf, QuasiPoly};

/// One polynomial term split into even and odd coefficients, with its delay.
#[derive(Debug, Clone, PartialEq)]
struct JwTerm {
    even: Vec<f64>,
    odd: Vec<f64>,
    delay_s: f64,
}

/// A quasi-polynomial prepared for evaluation at `jω`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct JwQuasi {
    terms: Vec<JwTerm>,
}

impl JwQuasi {
    pub(crate) fn new(q: &QuasiPoly) -> Self {
        let terms = q
            .terms()
            .iter()
            .map(|t| {
                let c = t.poly.coeffs();
                JwTerm {
                    even: c.iter().step_by(2).copied().collect(),
                    odd: c.iter().skip(1).step_by(2).copied().collect(),
                    delay_s: t.delay_s,
                }
            })
            .collect();
        Self { terms }
    }

    /// `q(jω)`.
    pub(crate) fn eval(&self, freq_rad_s: f64) -> Complex64 {
        let x = -freq_rad_s * freq_rad_s;
        let mut acc = Complex64::new(0.0, 0.0);
        let mut last_delay = f64::NAN;
        let mut rot = Complex64::new(1.0, 0.0);
        for t in &self.terms {
            let re = t.even.iter().rev().fold(0.0, |a, &c| a * x + c);
            let im = freq_rad_s * t.odd.iter().rev().fold(0.0, |a, &c| a * x + c);
            let p = Complex64::new(re, im);
            if t.delay_s == 0.0 {
                acc += p;
            } else {
                if t.delay_s != last_delay {
                    let (s, c) = (freq_rad_s * t.delay_s).sin_cos();
                    rot = Complex64::new(c, -s);
                    last_delay = t.delay_s;
                }
                acc += p * rot;
            }
        }
        acc
    }
}

/// A delay transfer function prepared for evaluation at `jω`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct JwTf {
    num: JwQuasi,
    den: JwQuasi,
}

impl JwTf {
    pub(crate) fn new(g: &DelayTf) -> Self {
        Self {
            num: JwQuasi::new(&g.num),
            den: JwQuasi::new(&g.den),
        }
    }

    /// `G(jω)`.
    pub(crate) fn eval(&self, freq_rad_s: f64) -> Complex64 {
        self.num.eval(freq_rad_s) / self.den.eval(freq_rad_s)
    }

    /// `(G(jω), D(jω))`: the response and its denominator.
    pub(crate) fn eval_with_den(&self, freq_rad_s: f64) -> (Complex64, Complex64) {
        let d = self.den.eval(freq_rad_s);
        (self.num.eval(freq_rad_s) / d, d)
    }

    /// `D(jω)`, the denominator alone.
    pub(crate) fn den(&self, freq_rad_s: f64) -> Complex64 {
        self.den.eval(freq_rad_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poly::Poly;

    #[test]
    fn matches_complex_horner() {
        let q = QuasiPoly::new(vec![
            (Poly::new(vec![1.0, -2.0, 3.0, 0.5, -0.25]), 0.0),
            (Poly::new(vec![0.3, 1.7, -0.9]), 0.37),
            (Poly::new(vec![2.0]), 1.1),
        ])
        .expect("valid");
        let fast = JwQuasi::new(&q);
        for w in [0.0, 1e-3, 0.7, 3.0, 41.0, 1234.5] {
            let want = q.freq_response(w);
            let got = fast.eval(w);
            assert!(
                (got - want).norm() <= 1e-13 * want.norm().max(1.0),
                "ω = {w}"
            );
        }
    }
}
