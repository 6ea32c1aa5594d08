//! Well-conditioned realisations: a transfer function as a series of first- and
//! second-order sections, assembled into **one** continuous state-space system.
//!
//! ```text
//! Tf ──zpk──▶ sections G1 … Gm (each ≤ 2nd order, proper) ──series──▶ StateSpace ──zoh(dt)
//! ```
//!
//! A controllable canonical realisation of a high-order polynomial with a wide spread of
//! root magnitudes (e.g. `R̂0⁻¹/(1 + εs)²` with poles at `1/ε` and zeros at 95…125 rad/s)
//! has coefficients spanning many decades and a badly conditioned matrix exponential. The
//! series form keeps every block small, and because the sections are joined in
//! continuous time before the single [`StateSpace::zoh`], the result is still the exact
//! ZOH equivalent of the whole product (not a product of ZOH equivalents).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::error::{Error, Result};
use crate::poly::Poly;
use crate::ss::StateSpace;
use crate::tf::Tf;

/// Series connection `second ∘ first` (the output of `first` drives `second`).
#[must_use]
pub fn series(first: &StateSpace, second: &StateSpace) -> StateSpace {
    let n1 = first.order();
    let n2 = second.order();
    let n = n1 + n2;
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    let mut c = DVector::zeros(n);
    a.view_mut((0, 0), (n1, n1)).copy_from(&first.a);
    a.view_mut((n1, n1), (n2, n2)).copy_from(&second.a);
    // x2' = A2 x2 + B2 (C1 x1 + D1 u)
    a.view_mut((n1, 0), (n2, n1))
        .copy_from(&(&second.b * first.c.transpose()));
    b.rows_mut(0, n1).copy_from(&first.b);
    b.rows_mut(n1, n2).copy_from(&(&second.b * first.d));
    // y = C2 x2 + D2 (C1 x1 + D1 u)
    c.rows_mut(0, n1).copy_from(&(&first.c * second.d));
    c.rows_mut(n1, n2).copy_from(&second.c);
    StateSpace {
        a,
        b,
        c,
        d: second.d * first.d,
    }
}

/// A scaled realisation of a proper section whose denominator has degree ≤ 2 (higher
/// degrees fall back to [`StateSpace::realise`]).
///
/// With the monic denominator `s² + a1 s + a0` and `σ = √|a0|` (or `max(|a1|, 1)` when
/// `a0 = 0`), the section is realised as `A = [[0, σ], [−a0/σ, −a1]]`, `B = [0, σ]ᵀ`,
/// so that every entry scales with the section's own frequency (the controllable
/// canonical form has entries of order `a0`, which ruins the matrix exponential of a
/// series of fast sections). First order: `A = [p]`, `B = [max(|p|, 1)]`.
///
/// # Errors
/// [`Error::Improper`] when the section is improper.
pub fn realise_section(tf: &Tf) -> Result<StateSpace> {
    if !tf.is_proper() {
        return Err(Error::Improper {
            what: "section realisation".into(),
            num_degree: tf.num.degree(),
            den_degree: tf.den.degree(),
        });
    }
    let tf = tf.normalised()?;
    let n = tf.den.degree();
    if n > 2 {
        return StateSpace::realise(&tf);
    }
    let den = tf.den.coeffs();
    let mut num = tf.num.coeffs().to_vec();
    num.resize(n + 1, 0.0);
    let d = num[n];
    // Strictly proper remainder β(s) = num − d·den (degree < n).
    let beta: Vec<f64> = (0..n).map(|k| num[k] - d * den[k]).collect();
    match n {
        0 => Ok(StateSpace {
            a: DMatrix::zeros(0, 0),
            b: DVector::zeros(0),
            c: DVector::zeros(0),
            d,
        }),
        1 => {
            let p = -den[0];
            let scale = p.abs().max(1.0);
            Ok(StateSpace {
                a: DMatrix::from_element(1, 1, p),
                b: DVector::from_element(1, scale),
                c: DVector::from_element(1, beta[0] / scale),
                d,
            })
        }
        _ => {
            let (a0, a1) = (den[0], den[1]);
            let sigma = if a0 != 0.0 {
                a0.abs().sqrt()
            } else {
                a1.abs().max(1.0)
            };
            // (sI − A)⁻¹ B = [σ², σ s]ᵀ / (s² + a1 s + a0)  ⇒  C = [β0/σ², β1/σ].
            Ok(StateSpace {
                a: DMatrix::from_row_slice(2, 2, &[0.0, sigma, -a0 / sigma, -a1]),
                b: DVector::from_column_slice(&[0.0, sigma]),
                c: DVector::from_column_slice(&[beta[0] / (sigma * sigma), beta[1] / sigma]),
                d,
            })
        }
    }
}

/// The series realisation of a product of proper factors (applied left to right), each
/// realised by [`realise_section`].
///
/// # Errors
/// [`Error::Improper`] when a factor is improper.
pub fn realise_factors(factors: &[Tf]) -> Result<StateSpace> {
    let mut acc: Option<StateSpace> = None;
    for f in factors {
        let ss = realise_section(f)?;
        acc = Some(match acc {
            None => ss,
            Some(prev) => series(&prev, &ss),
        });
    }
    Ok(acc.unwrap_or_else(|| StateSpace {
        a: DMatrix::zeros(0, 0),
        b: DVector::zeros(0),
        c: DVector::zeros(0),
        d: 1.0,
    }))
}

/// Splits a proper transfer function into first- and second-order proper sections with
/// real coefficients (the gain goes into the first section).
///
/// Poles are grouped as complex-conjugate pairs, then real poles two by two; complex zero
/// pairs go to second-order sections first, real zeros fill the remaining places.
///
/// # Errors
/// [`Error::Improper`] for an improper `tf`; [`Error::Numerical`] when the computed roots
/// do not come in conjugate pairs.
pub fn sections(tf: &Tf) -> Result<Vec<Tf>> {
    if !tf.is_proper() {
        return Err(Error::Improper {
            what: "series realisation".into(),
            num_degree: tf.num.degree(),
            den_degree: tf.den.degree(),
        });
    }
    if tf.num.is_zero() {
        return Ok(vec![Tf::constant(0.0)]);
    }
    let zpk = tf.zpk()?;
    let (pole_pairs, pole_reals) = split_roots(&zpk.poles, "poles")?;
    let (zero_pairs, mut zero_reals) = split_roots(&zpk.zeros, "zeros")?;

    // Pole groups: conjugate pairs, then real poles two by two, then a leftover single.
    // Groups and zeros are sorted by magnitude so that each section pairs poles and zeros
    // of similar frequency (moderate section gains, well-scaled states).
    let mut groups: Vec<Vec<Complex64>> = pole_pairs.iter().map(|&p| vec![p, p.conj()]).collect();
    let mut pole_reals = pole_reals;
    pole_reals.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    for chunk in pole_reals.chunks(2) {
        groups.push(chunk.iter().map(|&r| Complex64::new(r, 0.0)).collect());
    }
    groups.sort_by(|a, b| a[0].norm().total_cmp(&b[0].norm()));
    let mut zero_pairs = zero_pairs;
    zero_pairs.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    // Popped from the back: largest last ⇒ sort descending so the smallest comes first.
    zero_reals.sort_by(|a, b| b.abs().total_cmp(&a.abs()));
    let mut zeros_of: Vec<Vec<Complex64>> = vec![Vec::new(); groups.len()];
    // Complex zero pairs need a second-order group; there are always enough of them
    // because #zeros ≤ #poles and every group but at most one is second order.
    let mut zero_pairs = zero_pairs.into_iter();
    for (g, z) in groups.iter().zip(zeros_of.iter_mut()) {
        if g.len() == 2 {
            match zero_pairs.next() {
                Some(p) => z.extend([p, p.conj()]),
                None => break,
            }
        }
    }
    if zero_pairs.next().is_some() {
        return Err(Error::Numerical {
            what: "grouping complex zeros into second-order sections".into(),
        });
    }
    for (g, z) in groups.iter().zip(zeros_of.iter_mut()) {
        while z.len() < g.len() {
            match zero_reals.pop() {
                Some(r) => z.push(Complex64::new(r, 0.0)),
                None => break,
            }
        }
    }
    if !zero_reals.is_empty() {
        return Err(Error::Numerical {
            what: "grouping real zeros into sections".into(),
        });
    }
    if groups.is_empty() {
        return Ok(vec![Tf::constant(zpk.gain)]);
    }
    let mut out = Vec::with_capacity(groups.len());
    for (k, (g, z)) in groups.iter().zip(&zeros_of).enumerate() {
        let gain = if k == 0 { zpk.gain } else { 1.0 };
        out.push(Tf {
            num: Poly::from_roots(z).scale(gain),
            den: Poly::from_roots(g),
        });
    }
    Ok(out)
}

/// The series realisation of a proper transfer function (see the module docs).
///
/// # Errors
/// As [`sections`].
pub fn realise_series(tf: &Tf) -> Result<StateSpace> {
    realise_factors(&sections(tf)?)
}

/// Separates roots into complex pairs (returned by their upper member) and real roots.
fn split_roots(roots: &[Complex64], what: &str) -> Result<(Vec<Complex64>, Vec<f64>)> {
    let mut upper = Vec::new();
    let mut lower = 0usize;
    let mut reals = Vec::new();
    for &r in roots {
        let tol = 1e-9 * r.norm().max(1e-300);
        if r.im > tol {
            upper.push(r);
        } else if r.im < -tol {
            lower += 1;
        } else {
            reals.push(r.re);
        }
    }
    if upper.len() != lower {
        return Err(Error::Numerical {
            what: format!("{what} do not come in conjugate pairs"),
        });
    }
    Ok((upper, reals))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn response(ss: &StateSpace, w: f64) -> Complex64 {
        let n = ss.order();
        let s = Complex64::new(0.0, w);
        if n == 0 {
            return Complex64::new(ss.d, 0.0);
        }
        let m = DMatrix::<Complex64>::identity(n, n) * s - ss.a.map(Complex64::from);
        let x = m.try_inverse().expect("regular") * ss.b.map(Complex64::from);
        ss.c.map(Complex64::from).dot(&x) + ss.d
    }

    #[test]
    fn series_realisation_matches_the_transfer_function() {
        // R0⁻¹/(1 + εs)² of the paper's plant: degree 4 over 4, wide root spread.
        let r0 = crate::PlantModel::paper().r0();
        let eps = 1e-3;
        let lag = Tf {
            num: Poly::one(),
            den: Poly::new(vec![1.0, eps]).powi(2),
        };
        let g = &r0.inverse().expect("non-zero") * &lag;
        let ss = realise_series(&g).expect("proper");
        assert_eq!(ss.order(), 4);
        for w in [0.0, 0.3, 3.0, 95.0, 115.0, 125.0, 1e3, 1e4] {
            let want = g.freq_response(w);
            let got = response(&ss, w);
            assert!(
                (got - want).norm() < 1e-9 * want.norm(),
                "ω = {w}: {got} vs {want}"
            );
        }
    }

    /// Frequency response of a discrete system at `z = e^{jω dt}`.
    fn discrete_response(d: &crate::ss::DiscreteSs, w: f64) -> Complex64 {
        let n = d.order();
        let z = Complex64::from_polar(1.0, w * d.dt_s());
        let m = DMatrix::<Complex64>::identity(n, n) * z - d.ad().map(Complex64::from);
        let x = m.try_inverse().expect("regular")
            * DVector::from_column_slice(d.bd()).map(Complex64::from);
        DVector::from_column_slice(d.cd())
            .map(Complex64::from)
            .dot(&x)
            + d.feedthrough()
    }

    #[test]
    fn tustin_of_a_stiff_series_is_the_bilinear_substitution() {
        // R̂ε⁻¹ with ε = 1 ms: poles at −1000, zeros at 95 and 125 rad/s, feed-through ≈ 94.
        let r0 = crate::PlantModel::paper().r0();
        let lag = Tf {
            num: Poly::one(),
            den: Poly::new(vec![1.0, 1e-3]).powi(2),
        };
        let g = &r0.inverse().expect("non-zero") * &lag;
        let dt = 1e-3;
        let d = realise_series(&g)
            .expect("proper")
            .tustin(dt, None)
            .expect("dt");
        for w in [0.0, 0.1, 1.0, 10.0, 100.0, 120.0, 1000.0] {
            let z = Complex64::from_polar(1.0, w * dt);
            let want = g.eval((z - 1.0) / (z + 1.0) * (2.0 / dt));
            let got = discrete_response(&d, w);
            assert!(
                (got - want).norm() < 1e-9 * want.norm(),
                "ω = {w}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn mixed_real_and_complex_roots() {
        // (s + 1)(s² + s + 4) / ((s + 2)(s + 3)(s + 5)(s² + 0.2 s + 9))
        let num = &Poly::new(vec![1.0, 1.0]) * &Poly::new(vec![4.0, 1.0, 1.0]);
        let den = &(&(&Poly::new(vec![2.0, 1.0]) * &Poly::new(vec![3.0, 1.0]))
            * &Poly::new(vec![5.0, 1.0]))
            * &Poly::new(vec![9.0, 0.2, 1.0]);
        let g = Tf {
            num: num.scale(3.0),
            den,
        };
        let secs = sections(&g).expect("proper");
        assert_eq!(secs.len(), 3);
        assert!(secs.iter().all(Tf::is_proper));
        let ss = realise_series(&g).expect("proper");
        for w in [0.0, 0.5, 3.0, 30.0] {
            let want = g.freq_response(w);
            assert!((response(&ss, w) - want).norm() < 1e-10 * want.norm().max(1e-3));
        }
    }

    #[test]
    fn constants_and_improper_functions() {
        let ss = realise_series(&Tf::constant(2.5)).expect("constant");
        assert_eq!(ss.order(), 0);
        assert_eq!(ss.d, 2.5);
        let improper = Tf {
            num: Poly::new(vec![1.0, 0.0, 1.0]),
            den: Poly::new(vec![1.0, 1.0]),
        };
        assert!(matches!(
            realise_series(&improper),
            Err(Error::Improper { .. })
        ));
    }
}
