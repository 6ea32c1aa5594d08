//! The exact stability verdict of the **sampled** closed loop of a discrete controller: the
//! eigenvalues of the finite-dimensional closed-loop system, found without forming its
//! (ill-conditioned) characteristic polynomial, each enclosed by a certified disc.
//!
//! ```text
//! plant  P(s) = K/s · 1/D_0 · Π N_i/D_i (the model's own factors) ─ scaled sections ─
//!        exact ZOH at dt (matrix exponential) ─▶ (Ap, Bp, Cp, Dp)
//! controller C(z) (state space, or a z⁻¹ transfer function realised in observer form)
//!   series  e ─▶ C ─▶ P ─▶ y:  A0 = [Ac 0; Bp Cc Ap], B0 = [Bc; Bp Dc], C0 = [Dp Cc  Cp]
//!   loop    e[k] = −y[k − d],  d = plant delay + controller delay (whole samples)
//! closed loop: m + d states (A0 and a shift register of d samples); its characteristic
//!   polynomial, by the determinant lemma,
//!     χ(z) = det(zI − A_cl) = a(z)·(z^d + G(z)),  a(z) = det(zI − A0),  G = C0 (zI − A0)⁻¹ B0 + D0
//! A0 = Q T Q*  (complex Schur, once):  a(z) = Π (z − T_ii),  G(z) by back substitution
//! roots:       Aberth–Ehrlich on all m + d roots, χ'/χ evaluated from that form, O(m²)
//! certificate: discs |z − x_i| ≤ (m + d)·(|χ(x_i)| + rounding allowance)/Π_{j≠i}|x_i − x_j|
//!              (Braess–Hadeler: their union holds every root, each connected component of
//!              k discs exactly k); a component inside |z| < 1 − tol is stable, outside
//!              |z| > 1 + tol unstable, across the circle undecidable (an error, never a guess)
//! verdict:     unstable poles = roots in the outside components; spectral radius max |x_i|
//! ```
//!
//! Why not the coefficients of `χ`: the former verdict counted the zeros of the expanded
//! `Dp·Dc + q^d Np·Nc` by the argument principle. Its `Np` was the difference of two
//! characteristic polynomials with nearly equal coefficients (`Np` is `O(dt)` smaller than
//! `Dp`), and the plant's sections came from the roots of the expanded `R0` (the paper's
//! motor pole at 1 ms was off by 7·10⁻⁸ in `z`, more than the 4-segment arm's closed-loop
//! margin allows to be spent carelessly: its largest pole is at |z| = 0.99961). It said
//! UNSTABLE for loops that settle (`scenes/four_segments.toml`, `scenes/aluminium_link.toml`
//! with a discrete PI) and refused `scenes/three_segments.toml` at its cap. Here nothing is
//! expanded: the plant is realised from the model's factors, `T` is a backward-stable Schur
//! form of the series realisation, and every evaluation of `χ` is a product of
//! well-conditioned factors.
//!
//! # Cost
//!
//! One complex Schur form of the `m × m` series matrix (`m` = plant + controller order, ≈ 10),
//! then per Aberth sweep `O((m + d)·(m² + m + d))`: the `O((m + d)²)` Ehrlich sums dominate
//! for long delays. Roots are frozen once their step is at rounding level, so the later
//! sweeps are cheaper; the delay's roots start from the fixed point of `z^d = −G(z)` on the
//! unit circle, so a handful of sweeps suffices. The certificate is one more `O((m + d)²)`
//! pass. The dense alternative, the eigenvalues of the `(m + d) × (m + d)` closed-loop
//! matrix, is `O((m + d)³)`.
//!
//! Measured figures (this verdict against the former count and dense eigenvalues) are in
//! the workspace's `benches/README.md`, section *Analysis*.
//!
//! **Second start.** A controller of high order (`scenes/baseline_tf.toml`: a transfer
//! function of order 201, whose poles form a ring next to the delay's roots) makes the
//! factored evaluation noisy and Aberth stall (500 sweeps, 83 s, no verdict). Above
//! controller order 40, or when the first pass has not converged in 60 sweeps, the roots
//! start from the eigenvalues of the assembled closed-loop matrix (real Schur, at most
//! [`DENSE_START_MAX_ORDER`] states), are polished for 10 sweeps and certified as above;
//! where the discs stay too wide the dense eigenvalues (backward stable) decide, and only
//! when every one keeps 1e-6 from the unit circle. `check` of that scene: 2.8 s.
//!
//! [`MAX_SAMPLED_ORDER`] and [`MAX_ROOT_SWEEPS`] are safety nets far above real scenes (the
//! shipped ones have 200-sample delays); reaching one is reported as
//! [`Error::NotConverged`], naming the cap. At the order cap (50 000 states) a verdict would
//! take ≈ 100× the 5000-sample figure, i.e. minutes: the cap bounds the work, it is not a
//! target.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::Stability;
use crate::error::{Error, Result};
use crate::plant_model::PlantModel;
use crate::poly::Poly;
use crate::realtime::DiscreteBlock;
use crate::realtime::sections::realise_factors;
use crate::ss::DiscreteSs;
use crate::tf::Tf;

/// Largest number of closed-loop states (delay samples + plant and controller order) the
/// verdict takes on: a delay of 50 s at 1 ms.
pub const MAX_SAMPLED_ORDER: usize = 50_000;

/// Largest number of Aberth sweeps over the closed-loop roots.
pub const MAX_ROOT_SWEEPS: usize = 500;

/// Aberth sweeps from the default start before the verdict starts again from the dense
/// eigenvalues of the closed-loop matrix (the loops of real scenes converge in 8–10).
const FIRST_PASS_SWEEPS: usize = 60;

/// Aberth sweeps that polish the dense eigenvalues before they are certified.
const POLISH_SWEEPS: usize = 10;

/// Controller order above which the roots start from the dense eigenvalues at once.
const DENSE_FIRST_CONTROLLER_ORDER: usize = 40;

/// Largest closed-loop order whose dense eigenvalues are computed as a second start
/// (`O(n³)`: about a second at 1000 states).
pub const DENSE_START_MAX_ORDER: usize = 1500;

/// Distance from the unit circle that a dense eigenvalue must keep for the dense verdict
/// (used only where the certified discs stay too wide).
const DENSE_CLEARANCE: f64 = 1e-6;

/// A closed-loop pole closer than this (plus its certified error disc) to the unit circle
/// cannot be told stable or unstable in floating point: the verdict refuses.
pub const UNIT_CIRCLE_TOLERANCE: f64 = 1e-12;

/// A discrete controller as a state space in `z`: `x[k+1] = A x[k] + B e[k]`,
/// `u[k] = C x[k] + D e[k]`, its output delayed by whole samples.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteController {
    /// `A` (n × n).
    pub a: DMatrix<f64>,
    /// `B` (n).
    pub b: DVector<f64>,
    /// `C` (n).
    pub c: DVector<f64>,
    /// `D`.
    pub d: f64,
    /// Whole samples of delay after the controller.
    pub delay_samples: usize,
}

impl DiscreteController {
    /// A controller block (a state space as it is, a transfer function realised).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for inconsistent dimensions, non-finite numbers or
    /// `den[0] = 0`.
    pub fn from_block(block: &DiscreteBlock, delay_samples: usize) -> Result<Self> {
        match block {
            DiscreteBlock::TransferFunction { num, den } => {
                Self::from_q_tf(num, den, delay_samples)
            }
            DiscreteBlock::StateSpace { a, b, c, d } => {
                let n = b.len();
                if a.len() != n * n || c.len() != n {
                    return Err(Error::invalid(
                        "a",
                        a.len() as f64,
                        format!(
                            "n×n entries with b and c of length n (b has {n}, c {})",
                            c.len()
                        ),
                    ));
                }
                let all_finite = a.iter().chain(b).chain(c).chain([d]).all(|x| x.is_finite());
                if !all_finite {
                    return Err(Error::invalid(
                        "a",
                        f64::NAN,
                        "finite entries of a, b, c, d",
                    ));
                }
                Ok(Self {
                    a: DMatrix::from_row_slice(n, n, a),
                    b: DVector::from_column_slice(b),
                    c: DVector::from_column_slice(c),
                    d: *d,
                    delay_samples,
                })
            }
        }
    }

    /// `q^delay · (num[0] + num[1] q + …)/(den[0] + den[1] q + …)`, `q = z⁻¹`, realised in
    /// observer form (order `max(len) − 1`).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for `den[0] = 0`, an empty polynomial or non-finite
    /// coefficients.
    pub fn from_q_tf(num: &[f64], den: &[f64], delay_samples: usize) -> Result<Self> {
        let d0 = den.first().copied().unwrap_or(0.0);
        if !(d0.is_finite() && d0 != 0.0) {
            return Err(Error::invalid(
                "den",
                d0,
                "den[0] finite and non-zero (causal)",
            ));
        }
        if let Some(x) = num.iter().chain(den).find(|x| !x.is_finite()) {
            return Err(Error::invalid("num", *x, "finite coefficients"));
        }
        let k = num.len().max(den.len()).saturating_sub(1);
        let at = |p: &[f64], i: usize| p.get(i).copied().unwrap_or(0.0) / d0;
        let feed = at(num, 0);
        let mut a = DMatrix::zeros(k, k);
        let mut b = DVector::zeros(k);
        let mut c = DVector::zeros(k);
        for i in 0..k {
            a[(i, 0)] = -at(den, i + 1);
            if i + 1 < k {
                a[(i, i + 1)] = 1.0;
            }
            b[i] = at(num, i + 1) - feed * at(den, i + 1);
        }
        if k > 0 {
            c[0] = 1.0;
        }
        Ok(Self {
            a,
            b,
            c,
            d: feed,
            delay_samples,
        })
    }
}

/// The plant's exact ZOH realisation `(Ad, Bd, Cd, Dd)` at `dt_s` and its whole-sample delay.
fn plant_realisation(plant: &PlantModel, dt_s: f64) -> Result<(DiscreteSs, usize)> {
    plant.validate()?;
    let dp = crate::samples::whole_samples(plant.delay_s, dt_s)
        .map_err(|e| Error::from(e.invalid_parameter("delay_s")))?;
    // From the model's own factors (the roots of the expanded R0 would cost ≈ 1e-7 in the
    // poles, more than the margin of a lightly damped closed-loop pole).
    let mut factors = vec![
        Tf {
            num: Poly::constant(plant.gain),
            den: Poly::s(),
        },
        Tf {
            num: Poly::one(),
            den: Poly::second_order_normalised(plant.motor.freq_rad_s, plant.motor.damping),
        },
    ];
    for m in &plant.modes {
        factors.push(Tf {
            num: Poly::second_order_normalised(m.antiresonance_rad_s, m.antiresonance_damping),
            den: Poly::second_order_normalised(m.resonance_rad_s, m.resonance_damping),
        });
    }
    Ok((realise_factors(&factors)?.zoh(dt_s)?, dp))
}

/// `χ` in the factored form of the module docs.
struct Factored {
    /// Schur form `T` of the series matrix (upper triangular).
    t: DMatrix<Complex64>,
    diag: Vec<Complex64>,
    /// `Q* B0`.
    b: Vec<Complex64>,
    /// `C0 Q`.
    c: Vec<Complex64>,
    d0: f64,
    delay: usize,
    /// Relative rounding allowance of one evaluation.
    allowance: f64,
}

/// One evaluation of `χ` at `z`.
struct Eval {
    /// `χ'(z)/χ(z)` (not finite at an exact root).
    log_derivative: Complex64,
    /// `ln |χ(z)|`.
    ln_abs: f64,
    /// `ln` of the rounding allowance on `|χ(z)|`.
    ln_noise: f64,
}

impl Factored {
    fn new(
        series_a: &DMatrix<f64>,
        series_b: &DVector<f64>,
        series_c: &DVector<f64>,
        d0: f64,
        delay: usize,
    ) -> Result<Self> {
        let m = series_a.nrows();
        let (q, t) = series_a
            .map(Complex64::from)
            .try_schur(1e-15, 100_000)
            .ok_or_else(|| Error::Numerical {
                what: "Schur form of the sampled loop's state matrix".into(),
            })?
            .unpack();
        let b = q.adjoint() * series_b.map(Complex64::from);
        let c = series_c.map(Complex64::from).transpose() * &q;
        let diag = (0..m).map(|i| t[(i, i)]).collect();
        let powers = (usize::BITS - delay.leading_zeros()) as f64;
        Ok(Self {
            t,
            diag,
            b: b.iter().copied().collect(),
            c: c.iter().copied().collect(),
            d0,
            delay,
            allowance: 16.0 * (m as f64 + 4.0 + 2.0 * powers) * f64::EPSILON,
        })
    }

    fn order(&self) -> usize {
        self.diag.len()
    }

    /// `(zI − T)⁻¹ v` by back substitution, with the same solve in absolute values (the
    /// componentwise bound of its rounding).
    fn solve(&self, z: Complex64, v: &[Complex64], v_abs: &[f64]) -> (Vec<Complex64>, Vec<f64>) {
        let m = self.order();
        let mut y = vec![Complex64::new(0.0, 0.0); m];
        let mut y_abs = vec![0.0; m];
        for i in (0..m).rev() {
            let mut s = v[i];
            let mut s_abs = v_abs[i];
            for j in i + 1..m {
                let t = self.t[(i, j)];
                s += t * y[j];
                s_abs += t.norm() * y_abs[j];
            }
            let pivot = z - self.diag[i];
            y[i] = s / pivot;
            y_abs[i] = s_abs / pivot.norm();
        }
        (y, y_abs)
    }

    /// `χ'/χ`, `ln |χ|` and its rounding allowance at `z`; `None` at a pole of the
    /// factorisation (an eigenvalue of `T` hit exactly) or where the allowance is not finite.
    fn eval(&self, z: Complex64) -> Option<Eval> {
        let b_abs: Vec<f64> = self.b.iter().map(|x| x.norm()).collect();
        let (y, y_abs) = self.solve(z, &self.b, &b_abs);
        let (w, _) = self.solve(z, &y, &y_abs);
        let dot = |u: &[Complex64]| {
            self.c
                .iter()
                .zip(u)
                .fold(Complex64::new(0.0, 0.0), |acc, (c, x)| acc + c * x)
        };
        let g = dot(&y) + self.d0;
        let g_prime = -dot(&w);
        let g_abs = self
            .c
            .iter()
            .zip(&y_abs)
            .map(|(c, y)| c.norm() * y)
            .sum::<f64>()
            + self.d0.abs();
        let mut a_log_derivative = Complex64::new(0.0, 0.0);
        let mut ln_abs_a = 0.0;
        for l in &self.diag {
            let f = z - l;
            a_log_derivative += f.inv();
            ln_abs_a += f.norm().ln();
        }
        let d = self.delay;
        let (log_derivative, ln_abs, scale) = if z.norm() <= 1.0 || d == 0 {
            // χ = a·(z^d + G)
            let (u, u_prime) = if d == 0 {
                (Complex64::new(1.0, 0.0), Complex64::new(0.0, 0.0))
            } else {
                let zd1 = z.powi((d - 1) as i32);
                (zd1 * z, zd1 * d as f64)
            };
            let h = u + g;
            (
                a_log_derivative + (u_prime + g_prime) / h,
                ln_abs_a + h.norm().ln(),
                ln_abs_a + (u.norm() + 2.0 * g_abs + h.norm()).ln(),
            )
        } else {
            // χ = a·z^d·(1 + z^{−d} G), safe from overflow for |z| > 1
            let v = z.inv().powi(d as i32);
            let h = 1.0 + v * g;
            let h_prime = -(d as f64) * v * g / z + v * g_prime;
            let ln_zd = d as f64 * z.norm().ln();
            (
                a_log_derivative + d as f64 / z + h_prime / h,
                ln_abs_a + ln_zd + h.norm().ln(),
                ln_abs_a + ln_zd + (1.0 + 2.0 * v.norm() * g_abs + h.norm()).ln(),
            )
        };
        let ln_noise = scale + self.allowance.ln();
        // An exact root (h = 0) has ln |χ| = −∞ and no finite log-derivative: still a value.
        (ln_noise.is_finite() && !ln_abs.is_nan()).then_some(Eval {
            log_derivative,
            ln_abs,
            ln_noise,
        })
    }
}

/// `ln(e^a + e^b)`.
fn ln_add(a: f64, b: f64) -> f64 {
    let (hi, lo) = if a > b { (a, b) } else { (b, a) };
    if hi == f64::NEG_INFINITY {
        hi
    } else {
        hi + (lo - hi).exp().ln_1p()
    }
}

/// The first guesses: near every eigenvalue of the series matrix, and the delay's roots at
/// the fixed point of `z = e^{j(π + 2πk + ∠G)/d}·|G|^{1/d}` started on the unit circle.
fn initial_guesses(f: &Factored) -> Vec<Complex64> {
    let m = f.order();
    let d = f.delay;
    let mut x = Vec::with_capacity(m + d);
    for (i, l) in f.diag.iter().enumerate() {
        let r = 1e-3 * l.norm().max(1e-2);
        x.push(l + Complex64::from_polar(r, 0.7 + 2.4 * i as f64));
    }
    let offset = 0.37 / d.max(1) as f64;
    for k in 0..d {
        let theta0 = (std::f64::consts::PI * (2 * k + 1) as f64) / d as f64 + offset;
        let mut z = Complex64::from_polar(1.0, theta0);
        if d >= 8 {
            for _ in 0..2 {
                let (y, _) = f.solve(z, &f.b, &vec![0.0; m]);
                let g = y
                    .iter()
                    .zip(&f.c)
                    .fold(Complex64::new(f.d0, 0.0), |acc, (y, c)| acc + c * y);
                if !(g.norm().is_finite() && g.norm() > 0.0) {
                    break;
                }
                let theta = (std::f64::consts::PI * (2 * k + 1) as f64 + g.arg()) / d as f64;
                let r = g.norm().powf(1.0 / d as f64).clamp(0.5, 2.0);
                z = Complex64::from_polar(r, theta + offset * 1e-3);
            }
        }
        x.push(z);
    }
    x
}

/// The verdict of the sampled closed loop of `controller` on the ZOH of `plant` at `dt_s`
/// (module docs): unstable poles, the order `m + d`, the root evaluations used and the
/// spectral radius. `swept_to_rad_s` is the Nyquist frequency `π/dt`.
///
/// # Errors
/// [`Error::InvalidParameter`] for a plant delay that is not a whole number of samples;
/// [`Error::Singular`] for an algebraic loop (`1 + D = 0` without delay);
/// [`Error::Numerical`] when a closed-loop pole lies within rounding of the unit circle;
/// [`Error::NotConverged`] at [`MAX_SAMPLED_ORDER`] or [`MAX_ROOT_SWEEPS`].
pub fn sampled_stability(
    plant: &PlantModel,
    controller: &DiscreteController,
    dt_s: f64,
) -> Result<Stability> {
    let (zoh, dp) = plant_realisation(plant, dt_s)?;
    let (ap, bp, cp, dp_feed) = (
        zoh.ad(),
        DVector::from_column_slice(zoh.bd()),
        DVector::from_column_slice(zoh.cd()),
        zoh.feedthrough(),
    );
    let (np, nc) = (ap.nrows(), controller.a.nrows());
    let m = np + nc;
    let delay = dp + controller.delay_samples;
    let n = m + delay;
    if n > MAX_SAMPLED_ORDER {
        return Err(Error::NotConverged {
            what: format!(
                "stability verdict of the sampled loop: {n} closed-loop states ({delay} samples \
                 of delay + {m}) above the verdict's size cap"
            ),
            limit: MAX_SAMPLED_ORDER,
        });
    }
    // Series e → controller → plant → y.
    let mut a0 = DMatrix::zeros(m, m);
    a0.view_mut((0, 0), (nc, nc)).copy_from(&controller.a);
    a0.view_mut((nc, nc), (np, np)).copy_from(&ap);
    a0.view_mut((nc, 0), (np, nc))
        .copy_from(&(&bp * controller.c.transpose()));
    let mut b0 = DVector::zeros(m);
    b0.rows_mut(0, nc).copy_from(&controller.b);
    b0.rows_mut(nc, np).copy_from(&(&bp * controller.d));
    let mut c0 = DVector::zeros(m);
    c0.rows_mut(0, nc).copy_from(&(&controller.c * dp_feed));
    c0.rows_mut(nc, np).copy_from(&cp);
    let d0 = dp_feed * controller.d;
    let leading = if delay == 0 { 1.0 + d0 } else { 1.0 };
    if leading.abs() < 1e-12 {
        return Err(Error::Singular {
            what: "the sampled loop without delay is an algebraic loop (1 + D = 0)".into(),
        });
    }
    let f = Factored::new(&a0, &b0, &c0, d0, delay)?;
    // A controller of high order (a long FIR-like transfer function) makes the factored
    // evaluation noisy: its roots start from the dense eigenvalues directly.
    let dense_first = nc > DENSE_FIRST_CONTROLLER_ORDER && n <= DENSE_START_MAX_ORDER;
    let mut x = initial_guesses(&f);
    let (mut evaluations, sweeps) = if dense_first {
        (0, FIRST_PASS_SWEEPS)
    } else {
        aberth(&f, &mut x, FIRST_PASS_SWEEPS)
    };
    let mut verdict = if dense_first {
        Certified::OnCircle {
            modulus: 1.0,
            radius: f64::INFINITY,
        }
    } else {
        certify(&f, &x, leading.abs())?
    };
    let mut converged = sweeps < FIRST_PASS_SWEEPS;
    if !converged && matches!(verdict, Certified::OnCircle { .. }) && n <= DENSE_START_MAX_ORDER {
        // A start that does not converge (e.g. a controller of order ~200 whose poles form a
        // ring next to the delay's): start again from the eigenvalues of the assembled
        // closed-loop matrix (backward stable), polish and certify them the same way.
        if let Some(dense) = closed_loop_eigenvalues(&a0, &b0, &c0, d0, delay) {
            let mut polished = dense.clone();
            let (more, sweeps) = aberth(&f, &mut polished, POLISH_SWEEPS);
            evaluations += more;
            verdict = certify(&f, &polished, leading.abs())?;
            converged = sweeps < POLISH_SWEEPS;
            if matches!(verdict, Certified::OnCircle { .. }) {
                // The discs of this factorisation stay too wide to certify: the dense
                // eigenvalues decide, but only when every one is clear of the circle.
                verdict = dense_verdict(&dense);
                converged = true;
            }
        }
    }
    match verdict {
        Certified::Decided {
            unstable,
            spectral_radius,
        } => Ok(Stability {
            unstable_poles: unstable,
            degree: n,
            swept_to_rad_s: std::f64::consts::PI / dt_s,
            evaluations,
            spectral_radius: Some(spectral_radius),
        }),
        Certified::OnCircle { modulus, radius } if radius <= 1e-9 || converged => {
            Err(Error::Numerical {
                what: format!(
                    "the sampled closed loop has a pole at |z| = {modulus:.15} (±{radius:.1e}), \
                     within rounding of the unit circle: its stability cannot be decided"
                ),
            })
        }
        Certified::OnCircle { .. } => Err(Error::NotConverged {
            what: "the roots of the sampled closed loop (Aberth sweeps)".into(),
            limit: MAX_ROOT_SWEEPS,
        }),
    }
}

/// The eigenvalues of the closed-loop matrix of the series realisation `(A0, B0, C0, D0)` in
/// negative feedback through `delay` samples: `m + delay` states, the shift register holding
/// `y[k − 1], …, y[k − delay]` (`e[k] = −y[k − delay]`); `None` when the Schur iteration does
/// not converge.
fn closed_loop_eigenvalues(
    a0: &DMatrix<f64>,
    b0: &DVector<f64>,
    c0: &DVector<f64>,
    d0: f64,
    delay: usize,
) -> Option<Vec<Complex64>> {
    let m = a0.nrows();
    let n = m + delay;
    let mut a = DMatrix::zeros(n, n);
    if delay == 0 {
        // e = −(C0 x + D0 e)  ⇒  e = −C0 x/(1 + D0)
        let k = 1.0 / (1.0 + d0);
        a.copy_from(&(a0 - b0 * c0.transpose() * k));
    } else {
        let last = m + delay - 1;
        a.view_mut((0, 0), (m, m)).copy_from(a0);
        // x[k+1] = A0 x − B0 w_d
        for i in 0..m {
            a[(i, last)] = -b0[i];
        }
        // w_1[k+1] = y[k] = C0 x − D0 w_d
        for j in 0..m {
            a[(m, j)] = c0[j];
        }
        a[(m, last)] -= d0;
        // w_i[k+1] = w_{i−1}[k]
        for i in 1..delay {
            a[(m + i, m + i - 1)] = 1.0;
        }
    }
    let schur = nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 200 * n.max(1))?;
    Some(schur.complex_eigenvalues().iter().copied().collect())
}

/// The verdict of uncertified dense eigenvalues: decided only when every one keeps
/// [`DENSE_CLEARANCE`] from the unit circle, else reported as on the circle.
fn dense_verdict(eigenvalues: &[Complex64]) -> Certified {
    if let Some(z) = eigenvalues
        .iter()
        .find(|z| (z.norm() - 1.0).abs() < DENSE_CLEARANCE)
    {
        return Certified::OnCircle {
            modulus: z.norm(),
            radius: DENSE_CLEARANCE,
        };
    }
    Certified::Decided {
        unstable: eigenvalues.iter().filter(|z| z.norm() > 1.0).count(),
        spectral_radius: eigenvalues.iter().map(|z| z.norm()).fold(0.0, f64::max),
    }
}

/// Aberth–Ehrlich sweeps (Gauss–Seidel) until every step is at rounding level, or the
/// steps stagnate at noise level, or [`MAX_ROOT_SWEEPS`]; the evaluations and the sweeps.
fn aberth(f: &Factored, x: &mut [Complex64], max_sweeps: usize) -> (usize, usize) {
    let n = x.len();
    let mut done = vec![false; n];
    let mut evaluations = 0;
    let mut quiet = 0;
    for sweep in 1..=max_sweeps {
        let mut largest = 0.0_f64;
        for i in 0..n {
            if done[i] {
                continue;
            }
            let xi = x[i];
            evaluations += 1;
            let Some(e) = f.eval(xi) else {
                // On an eigenvalue of T exactly: step off it.
                x[i] = xi + Complex64::new(1e-10, 1e-10) * xi.norm().max(1e-3);
                largest = f64::INFINITY;
                continue;
            };
            if e.ln_abs == f64::NEG_INFINITY {
                done[i] = true;
                continue;
            }
            let mut s = Complex64::new(0.0, 0.0);
            for (j, xj) in x.iter().enumerate() {
                if j != i {
                    let dz = xi - xj;
                    s += dz.conj() / dz.norm_sqr();
                }
            }
            let step = (e.log_derivative - s).inv();
            if !(step.re.is_finite() && step.im.is_finite()) {
                x[i] = xi + Complex64::new(1e-10, -1e-10) * xi.norm().max(1e-3);
                largest = f64::INFINITY;
                continue;
            }
            x[i] = xi - step;
            let relative = step.norm() / xi.norm().max(1e-3);
            largest = largest.max(relative);
            if relative <= 4.0 * f64::EPSILON {
                done[i] = true;
            }
        }
        if done.iter().all(|d| *d) {
            return (evaluations, sweep);
        }
        quiet = if largest < 1e-11 { quiet + 1 } else { 0 };
        if quiet >= 3 {
            return (evaluations, sweep);
        }
    }
    (evaluations, max_sweeps)
}

enum Certified {
    Decided {
        unstable: usize,
        spectral_radius: f64,
    },
    OnCircle {
        modulus: f64,
        radius: f64,
    },
}

/// The inclusion discs of the module docs, their components and the verdict.
fn certify(f: &Factored, x: &[Complex64], leading: f64) -> Result<Certified> {
    let n = x.len();
    let ln_n = (n as f64).ln() - leading.ln();
    let mut radius = vec![f64::INFINITY; n];
    for (i, xi) in x.iter().enumerate() {
        let Some(e) = f.eval(*xi) else {
            continue;
        };
        // ln Π_{j≠i} |x_i − x_j|, from squared distances renormalised as they go.
        let (mut ln_prod2, mut acc) = (0.0, 1.0_f64);
        for (j, xj) in x.iter().enumerate() {
            if j != i {
                acc *= (xi - xj).norm_sqr();
                if !(1e-250..=1e250).contains(&acc) {
                    ln_prod2 += acc.ln();
                    acc = 1.0;
                }
            }
        }
        let ln_prod = 0.5 * (ln_prod2 + acc.ln());
        let ln_r = ln_n + ln_add(e.ln_abs, e.ln_noise) - ln_prod;
        if ln_r.is_finite() || ln_r == f64::NEG_INFINITY {
            radius[i] = ln_r.exp();
        }
    }
    // Connected components of the discs (union–find).
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for i in 0..n {
        for j in i + 1..n {
            let reach = radius[i] + radius[j];
            if (x[i] - x[j]).norm_sqr() <= reach * reach {
                let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                if ri != rj {
                    parent[ri] = rj;
                }
            }
        }
    }
    let mut inner = vec![f64::NEG_INFINITY; n];
    let mut outer = vec![f64::INFINITY; n];
    let mut size = vec![0usize; n];
    for i in 0..n {
        let r = root(&mut parent, i);
        inner[r] = inner[r].max(x[i].norm() + radius[i]);
        outer[r] = outer[r].min(x[i].norm() - radius[i]);
        size[r] += 1;
    }
    let mut unstable = 0;
    for r in 0..n {
        if size[r] == 0 {
            continue;
        }
        if inner[r] < 1.0 - UNIT_CIRCLE_TOLERANCE {
            continue;
        }
        if outer[r] > 1.0 + UNIT_CIRCLE_TOLERANCE {
            unstable += size[r];
            continue;
        }
        // Across the circle: the disc nearest to it.
        let (k, _) = x
            .iter()
            .enumerate()
            .filter(|(i, _)| root(&mut parent.clone(), *i) == r)
            .map(|(i, z)| (i, (z.norm() - 1.0).abs()))
            .fold((r, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        return Ok(Certified::OnCircle {
            modulus: x[k].norm(),
            radius: radius[k],
        });
    }
    let spectral_radius = x.iter().map(|z| z.norm()).fold(0.0, f64::max);
    Ok(Certified::Decided {
        unstable,
        spectral_radius,
    })
}

#[cfg(test)]
mod tests;
