//! Single-input single-output state-space systems and their discretisation.
//!
//! ```text
//! Tf ──realise()──▶ StateSpace ──zoh(dt)────────────▶ DiscreteSs ──step(u)──▶ y
//!                              └─tustin(dt, prewarp)─┘
//! ```
//! [`StateSpace::zoh`] is exact for a piecewise-constant input (matrix exponential of the
//! augmented matrix `[[A, B], [0, 0]]·dt`); [`StateSpace::tustin`] is the bilinear map with
//! optional frequency pre-warping. [`DiscreteSs::step`] does not allocate.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::error::{Error, Result, check_positive};
use crate::tf::Tf;

/// `x' = A x + B u`, `y = C x + D u` (SISO).
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix (n × n).
    pub a: DMatrix<f64>,
    /// Input matrix (n × 1).
    pub b: DVector<f64>,
    /// Output matrix (1 × n), stored as a vector.
    pub c: DVector<f64>,
    /// Feed-through.
    pub d: f64,
}

impl StateSpace {
    /// A state-space system from its matrices.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when the dimensions disagree.
    pub fn new(a: DMatrix<f64>, b: DVector<f64>, c: DVector<f64>, d: f64) -> Result<Self> {
        let n = a.nrows();
        if a.ncols() != n || b.len() != n || c.len() != n {
            return Err(Error::invalid(
                "state-space dimensions",
                n as f64,
                format!(
                    "A square n×n with B and C of length n (got A {}×{}, B {}, C {})",
                    a.nrows(),
                    a.ncols(),
                    b.len(),
                    c.len()
                ),
            ));
        }
        Ok(Self { a, b, c, d })
    }

    /// Controllable canonical realisation of a proper transfer function.
    ///
    /// # Errors
    /// [`Error::Improper`] when `deg num > deg den`.
    pub fn realise(tf: &Tf) -> Result<Self> {
        if !tf.is_proper() {
            return Err(Error::Improper {
                what: "state-space realisation".into(),
                num_degree: tf.num.degree(),
                den_degree: tf.den.degree(),
            });
        }
        let tf = tf.normalised()?;
        let n = tf.den.degree();
        let den = tf.den.coeffs();
        let mut num = tf.num.coeffs().to_vec();
        num.resize(n + 1, 0.0);
        let d = num[n];
        let mut a = DMatrix::zeros(n, n);
        let mut b = DVector::zeros(n);
        let mut c = DVector::zeros(n);
        if n > 0 {
            for i in 0..n - 1 {
                a[(i, i + 1)] = 1.0;
            }
            for j in 0..n {
                a[(n - 1, j)] = -den[j];
                c[j] = num[j] - d * den[j];
            }
            b[n - 1] = 1.0;
        }
        Ok(Self { a, b, c, d })
    }

    /// Number of states.
    #[must_use]
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Exact zero-order-hold discretisation at sample time `dt_s`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-positive `dt_s`.
    pub fn zoh(&self, dt_s: f64) -> Result<DiscreteSs> {
        check_positive("dt_s", dt_s)?;
        let n = self.order();
        let mut m = DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * dt_s));
        m.view_mut((0, n), (n, 1)).copy_from(&(&self.b * dt_s));
        let e = m.exp();
        let ad = e.view((0, 0), (n, n)).into_owned();
        let bd = e.view((0, n), (n, 1)).column(0).into_owned();
        Ok(DiscreteSs::new(ad, bd, self.c.clone(), self.d, dt_s))
    }

    /// Tustin (bilinear) discretisation, optionally pre-warped so that the response at
    /// `prewarp_rad_s` is matched exactly.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-positive `dt_s` or a pre-warp frequency at or
    /// above the Nyquist frequency; [`Error::Singular`] when `I − A/c` is singular.
    pub fn tustin(&self, dt_s: f64, prewarp_rad_s: Option<f64>) -> Result<DiscreteSs> {
        check_positive("dt_s", dt_s)?;
        let c = match prewarp_rad_s {
            None => 2.0 / dt_s,
            Some(w) => {
                let nyquist = std::f64::consts::PI / dt_s;
                if !(w.is_finite() && w > 0.0 && w < nyquist) {
                    return Err(Error::invalid(
                        "prewarp_rad_s",
                        w,
                        format!("in (0, {nyquist}) (below the Nyquist frequency)"),
                    ));
                }
                w / (w * dt_s / 2.0).tan()
            }
        };
        let n = self.order();
        let alpha = 1.0 / c;
        let i = DMatrix::<f64>::identity(n, n);
        let inv = (&i - &self.a * alpha)
            .try_inverse()
            .ok_or_else(|| Error::Singular {
                what: "I − A/c in the Tustin map".into(),
            })?;
        let ad = &inv * (&i + &self.a * alpha);
        let root = (2.0 * alpha).sqrt();
        let bd = (&inv * &self.b) * root;
        let c_row = self.c.transpose() * &inv;
        let dd = self.d + alpha * (&c_row * &self.b)[(0, 0)];
        Ok(DiscreteSs::new(ad, bd, c_row.transpose() * root, dd, dt_s))
    }
}

/// A discrete-time SISO system `x[k+1] = Ad x[k] + Bd u[k]`, `y[k] = Cd x[k] + Dd u[k]`,
/// with its state, ready to be stepped.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteSs {
    n: usize,
    /// Row-major `Ad`.
    ad: Vec<f64>,
    bd: Vec<f64>,
    cd: Vec<f64>,
    dd: f64,
    dt_s: f64,
    x: Vec<f64>,
    scratch: Vec<f64>,
}

impl DiscreteSs {
    /// From discrete matrices (state starts at zero).
    #[must_use]
    pub fn new(ad: DMatrix<f64>, bd: DVector<f64>, cd: DVector<f64>, dd: f64, dt_s: f64) -> Self {
        let n = ad.nrows();
        let mut row_major = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                row_major.push(ad[(i, j)]);
            }
        }
        Self {
            n,
            ad: row_major,
            bd: bd.iter().copied().collect(),
            cd: cd.iter().copied().collect(),
            dd,
            dt_s,
            x: vec![0.0; n],
            scratch: vec![0.0; n],
        }
    }

    /// Sample time (s).
    #[must_use]
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Number of states.
    #[must_use]
    pub fn order(&self) -> usize {
        self.n
    }

    /// Feed-through `Dd`.
    #[must_use]
    pub fn feedthrough(&self) -> f64 {
        self.dd
    }

    /// The state.
    #[must_use]
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// `Ad` as a matrix.
    #[must_use]
    pub fn ad(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.n, self.n, &self.ad)
    }

    /// `Ad`, row-major (`n·n`), as stepped.
    #[must_use]
    pub fn ad_row_major(&self) -> &[f64] {
        &self.ad
    }

    /// `Bd`.
    #[must_use]
    pub fn bd(&self) -> &[f64] {
        &self.bd
    }

    /// `Cd`.
    #[must_use]
    pub fn cd(&self) -> &[f64] {
        &self.cd
    }

    /// The transfer function `Cd (zI − Ad)⁻¹ Bd + Dd` at a complex point `z`.
    ///
    /// # Errors
    /// [`Error::Singular`] when `z` is an eigenvalue of `Ad`.
    pub fn eval_z(&self, z: Complex64) -> Result<Complex64> {
        let n = self.n;
        let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let a = Complex64::new(self.ad[i * n + j], 0.0);
            if i == j { z - a } else { -a }
        });
        let b =
            DVector::<Complex64>::from_iterator(n, self.bd.iter().map(|&v| Complex64::new(v, 0.0)));
        let x = m.lu().solve(&b).ok_or_else(|| Error::Singular {
            what: format!("zI − Ad at z = {z}"),
        })?;
        let y: Complex64 = self.cd.iter().zip(x.iter()).map(|(&c, &xi)| xi * c).sum();
        Ok(y + self.dd)
    }

    /// Sets the state to zero.
    pub fn reset(&mut self) {
        self.x.iter_mut().for_each(|v| *v = 0.0);
    }

    /// The output `Cd x + Dd u` for input `u` without advancing the state.
    #[must_use]
    pub fn output(&self, u: f64) -> f64 {
        self.cd.iter().zip(&self.x).map(|(c, x)| c * x).sum::<f64>() + self.dd * u
    }

    /// The output that does not depend on the current input, `Cd x`.
    #[must_use]
    pub fn output_free(&self) -> f64 {
        self.cd.iter().zip(&self.x).map(|(c, x)| c * x).sum::<f64>()
    }

    /// Advances the state with input `u` (without computing the output).
    pub fn advance(&mut self, u: f64) {
        /// `x ← Ad x + Bd u` for a compile-time order `N` (unrolled, no bounds checks in the
        /// loops); `false` if the slices are shorter than `N` (never, by construction).
        fn fixed<const N: usize>(ad: &[f64], bd: &[f64], x: &mut [f64], u: f64) -> bool {
            let (Some(ad), Some(bd), Some(x)) = (ad.get(..N * N), bd.get(..N), x.get_mut(..N))
            else {
                return false;
            };
            let Ok(x) = <&mut [f64; N]>::try_from(x) else {
                return false;
            };
            let old = *x;
            for ((next, row), b) in x.iter_mut().zip(ad.chunks_exact(N)).zip(bd) {
                let Ok(row) = <&[f64; N]>::try_from(row) else {
                    return false;
                };
                let mut acc = -0.0;
                for j in 0..N {
                    acc += row[j] * old[j];
                }
                *next = acc + b * u;
            }
            true
        }

        // Every path sums `Ad[i][0] x[0] + … + Ad[i][n−1] x[n−1]` in this order from −0.0
        // (as `Iterator::sum` does) and then adds `Bd[i] u`: the results are bit-identical.
        let n = self.n;
        let done = match n {
            0 => true,
            1 => fixed::<1>(&self.ad, &self.bd, &mut self.x, u),
            2 => fixed::<2>(&self.ad, &self.bd, &mut self.x, u),
            3 => fixed::<3>(&self.ad, &self.bd, &mut self.x, u),
            4 => fixed::<4>(&self.ad, &self.bd, &mut self.x, u),
            5 => fixed::<5>(&self.ad, &self.bd, &mut self.x, u),
            6 => fixed::<6>(&self.ad, &self.bd, &mut self.x, u),
            7 => fixed::<7>(&self.ad, &self.bd, &mut self.x, u),
            8 => fixed::<8>(&self.ad, &self.bd, &mut self.x, u),
            10 => fixed::<10>(&self.ad, &self.bd, &mut self.x, u),
            12 => fixed::<12>(&self.ad, &self.bd, &mut self.x, u),
            14 => fixed::<14>(&self.ad, &self.bd, &mut self.x, u),
            16 => fixed::<16>(&self.ad, &self.bd, &mut self.x, u),
            18 => fixed::<18>(&self.ad, &self.bd, &mut self.x, u),
            20 => fixed::<20>(&self.ad, &self.bd, &mut self.x, u),
            _ => false,
        };
        if done {
            return;
        }
        let x = &self.x[..n];
        let rows = self.ad[..n * n].chunks_exact(n);
        for ((next, row), b) in self.scratch[..n].iter_mut().zip(rows).zip(&self.bd[..n]) {
            let mut acc = -0.0;
            for (a, xj) in row.iter().zip(x) {
                acc += a * xj;
            }
            *next = acc + b * u;
        }
        std::mem::swap(&mut self.x, &mut self.scratch);
    }

    /// One sample: returns `y[k] = Cd x[k] + Dd u[k]` and advances to `x[k+1]`.
    pub fn step(&mut self, u: f64) -> f64 {
        let y = self.output(u);
        self.advance(u);
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poly::Poly;

    fn second_order() -> Tf {
        // 2(s + 3) / (s² + 0.4 s + 4)
        Tf::new(Poly::new(vec![6.0, 2.0]), Poly::new(vec![4.0, 0.4, 1.0])).expect("tf")
    }

    #[test]
    fn realisation_matches_transfer_function() {
        let g = second_order();
        let ss = StateSpace::realise(&g).expect("proper");
        for w in [0.1, 1.0, 2.0, 10.0] {
            let s = Complex64::new(0.0, w);
            let n = ss.order();
            let m = DMatrix::<Complex64>::identity(n, n) * s - ss.a.map(Complex64::from);
            let inv = m.try_inverse().expect("regular");
            let x = inv * ss.b.map(Complex64::from);
            let y = ss.c.map(Complex64::from).dot(&x) + ss.d;
            assert!((y - g.eval(s)).norm() < 1e-12, "ω = {w}");
        }
    }

    #[test]
    fn zoh_of_integrator_is_exact() {
        let ss = StateSpace::realise(&Tf::integrator()).expect("proper");
        let mut d = ss.zoh(0.01).expect("dt > 0");
        let mut y = 0.0;
        for _ in 0..100 {
            y = d.step(1.0);
        }
        // After 100 samples of unit input the integral is 1.0; y lags by one sample.
        assert!((y - 0.99).abs() < 1e-12);
        assert!((d.output_free() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn zoh_first_order_matches_closed_form() {
        // 1/(s + 2): x[k+1] = e^{-2h} x + (1 - e^{-2h})/2 u
        let g = Tf::new(Poly::one(), Poly::new(vec![2.0, 1.0])).expect("tf");
        let d = StateSpace::realise(&g)
            .expect("proper")
            .zoh(0.1)
            .expect("dt");
        let a = d.ad()[(0, 0)];
        assert!((a - (-0.2f64).exp()).abs() < 1e-14);
        let gain = d.bd()[0] * d.cd()[0];
        assert!((gain - (1.0 - (-0.2f64).exp()) / 2.0).abs() < 1e-14);
    }

    #[test]
    fn tustin_matches_at_prewarp_frequency() {
        let g = second_order();
        let ss = StateSpace::realise(&g).expect("proper");
        let dt = 0.05;
        let w = 2.0;
        let d = ss.tustin(dt, Some(w)).expect("valid");
        let z = Complex64::from_polar(1.0, w * dt);
        let n = d.order();
        let m = DMatrix::<Complex64>::identity(n, n) * z - d.ad().map(Complex64::from);
        let x = m.try_inverse().expect("regular")
            * DVector::from_column_slice(d.bd()).map(Complex64::from);
        let y = DVector::from_column_slice(d.cd())
            .map(Complex64::from)
            .dot(&x)
            + d.feedthrough();
        let want = g.freq_response(w);
        assert!((y - want).norm() < 1e-10 * want.norm(), "{y} vs {want}");
        assert!(ss.tustin(dt, Some(100.0)).is_err());
    }

    #[test]
    fn eval_z_matches_tustin_at_prewarp_frequency() {
        let g = second_order();
        let dt = 0.05;
        let w = 1.3;
        let d = StateSpace::realise(&g)
            .expect("proper")
            .tustin(dt, Some(w))
            .expect("valid");
        let got = d
            .eval_z(Complex64::from_polar(1.0, w * dt))
            .expect("regular");
        let want = g.freq_response(w);
        assert!((got - want).norm() < 1e-10 * want.norm(), "{got} vs {want}");
    }

    #[test]
    fn improper_and_bad_dt_are_errors() {
        let g = Tf::new(Poly::new(vec![0.0, 0.0, 1.0]), Poly::new(vec![1.0, 1.0])).expect("tf");
        assert!(matches!(
            StateSpace::realise(&g),
            Err(Error::Improper { .. })
        ));
        let ss = StateSpace::realise(&second_order()).expect("proper");
        assert!(ss.zoh(0.0).is_err());
        assert!(ss.zoh(f64::NAN).is_err());
    }
}
