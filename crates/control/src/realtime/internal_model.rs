//! The discrete `C0`, designed in the δ-domain so that the discrete controller meets
//! conditions (3) and (4) exactly in discrete time.
//!
//! ```text
//! continuous C0 = N0/D0 ──χ(s) = s·D0 + N0 (closed-loop poles p_i)──▶ w_i = (e^{p_i dt} − 1)/dt
//!                                                                      │
//!   δ-operator w = (z − 1)/dt:  (z − 1)·D + dt·N = dt·(w·D̃(w) + Ñ(w)) = dt·χ̃(w),  χ̃ = Π (w − w_i)
//!                                                                      │
//!   D̃ = q + m,  Ñ = χ̃(0) − w·m   (q = χ̃ div w; m real, deg m ≤ n − 1)
//!   m = m_ref + δ0 + δ1 w + δ2 w²  (m_ref: the poles of C0 mapped by e^{p dt})
//!       δ0      ← DC:  C0_d(1)·W(1) = C0(0)·T̂d             (type 1, condition (3))
//!       δ1, δ2  ← ωd:  1 + C0_d(z_d)·W(z_d) = 0, z_d = e^{jωd dt}   (condition (4))
//! ```
//!
//! With the exact moving window `W(z) = dt (z⁻¹ + … + z⁻ᴺ)` of a whole-sample `T̂d = N dt`
//! and a matching plant `K/s · e^{−Td s}` under zero-order hold, the discrete loop reduces to
//! `1 + C0_d(z)·dt/(z − 1) = 0`, i.e. `χ̃(w) = 0`: its poles are **exactly** the continuous
//! design's closed-loop poles mapped by `z = e^{p dt}` (all inside the unit circle), the
//! controller `C1_d = C0_d/(1 + C0_d W)` has poles at `z = 1` and `z = e^{±jωd dt}` exactly,
//! and so a constant and a sinusoid at ωd entering at the plant input are rejected exactly —
//! for every ωd below the Nyquist frequency and every window length, with no correction
//! filter whose gain would grow at low `ωd` or long `T̂d`.
//!
//! **Why it always has a solution.** The homogeneous solutions of `w·D̃ + Ñ = χ̃` are
//! `(m, −w·m)`; the DC condition fixes `m(0)` (via `Ñ(0) = χ̃(0)`), and the ωd condition
//! reads `m(w_d)·(1 − w_d W_d) = −(q(w_d) + χ̃(0)·W_d)` with `1 − w_d W_d = z_d^{−N}` (whole
//! window; `(1 − α) z_d^{−N} + α z_d^{−N−1}` with a fractional tap), never zero below the
//! Nyquist frequency. The remaining 2 × 2 real system for `(δ1, δ2)` has determinant
//! `|w_d|² Im w_d = |w_d|² sin(ωd dt)/dt > 0` for `0 < ωd < π/dt`. So the only requirements
//! are `deg D0 ≥ 3` (three free coefficients; eq. 13 has exactly 3, so the solution is unique
//! and tends to `C0` as `dt → 0`) and `C0(0)` finite and non-zero.
//!
//! **Conditioning.** In the δ-domain the coefficients are those of a continuous-time
//! transfer function (roots `w_i → p_i` as `dt → 0`), not of a polynomial in `z` with every
//! root clustered at `z ≈ 1`. `C0_d(w)` is realised in series form and mapped by the
//! δ-operator `x[k+1] = x[k] + dt·(A x[k] + B v[k])`, which realises exactly `C0_d` at
//! `w = (z − 1)/dt`.

use nalgebra::{DMatrix, Matrix2, Vector2};
use num_complex::Complex64;

use crate::error::{Error, Result};
use crate::poly::Poly;
use crate::ss::DiscreteSs;
use crate::tf::Tf;

use super::sections::realise_series;
use super::window::MovingWindowIntegral;

/// `(e^{p dt} − 1)/dt` without cancellation for small `|p dt|`.
fn delta_image(p: Complex64, dt_s: f64) -> Complex64 {
    let (re, im) = (p.re * dt_s, p.im * dt_s);
    // e^{re + j im} − 1 = expm1(re)·cos(im) + (cos(im) − 1) + j e^{re} sin(im).
    let half = (im / 2.0).sin();
    let real = re.exp_m1() * im.cos() - 2.0 * half * half;
    let imag = re.exp() * im.sin();
    Complex64::new(real, imag) / dt_s
}

/// The monic real polynomial with the given roots (conjugate pairs assumed; the imaginary
/// rounding of the product is dropped).
fn real_poly_from_roots(roots: &[Complex64]) -> Poly {
    let mut coeffs = vec![Complex64::new(1.0, 0.0)];
    for &r in roots {
        let mut next = vec![Complex64::new(0.0, 0.0); coeffs.len() + 1];
        for (i, &c) in coeffs.iter().enumerate() {
            next[i + 1] += c;
            next[i] -= c * r;
        }
        coeffs = next;
    }
    Poly::new(coeffs.iter().map(|c| c.re).collect())
}

/// `W(z)` of the moving window at `z = e^{jx}`, `x = ω dt ∈ (0, π)`:
/// `dt (Σ_{i=1..N} z^{−i} + α z^{−N−1})`, the sum in closed form
/// `e^{−jx(N+1)/2} sin(Nx/2)/sin(x/2)` (no cancellation near `z = 1`).
#[must_use]
pub fn window_at(window: &MovingWindowIntegral, x: f64, dt_s: f64) -> Complex64 {
    let n = window.full_taps() as f64;
    let sum = Complex64::from_polar((n * x / 2.0).sin() / (x / 2.0).sin(), -x * (n + 1.0) / 2.0);
    let tail = Complex64::from_polar(window.fraction(), -x * (n + 1.0));
    (sum + tail) * dt_s
}

/// The δ-domain numerator and denominator `(Ñ, D̃)` of the discrete `C0_d` (see the module
/// docs); `C0_d(z) = Ñ(w)/D̃(w)` at `w = (z − 1)/dt`.
///
/// # Errors
/// [`Error::InvalidParameter`] for `ωd` outside `(0, π/dt)` or a `C0` of order below 3;
/// [`Error::Singular`] when `C0(0)` is zero or infinite; root-finding failures.
pub fn discrete_c0_delta(
    c0: &Tf,
    window: &MovingWindowIntegral,
    td_hat_s: f64,
    wd: f64,
    dt_s: f64,
) -> Result<(Poly, Poly)> {
    let nyquist = std::f64::consts::PI / dt_s;
    if !(wd.is_finite() && wd > 0.0 && wd < nyquist) {
        return Err(Error::invalid(
            "disturbance_freq_rad_s",
            wd,
            format!("in (0, {nyquist}) (below the Nyquist frequency π/dt_s)"),
        ));
    }
    let c0 = c0.normalised()?;
    let n = c0.den.degree();
    if n < 3 || c0.num.degree() > n {
        return Err(Error::invalid(
            "c0 order",
            n as f64,
            "a proper C0 with a denominator of degree ≥ 3 (eq. 13 has 3) for the exact \
             discrete internal model of ωd",
        ));
    }
    let (n0_dc, d0_dc) = (c0.num.eval_real(0.0), c0.den.eval_real(0.0));
    if n0_dc == 0.0 || !n0_dc.is_finite() || !d0_dc.is_finite() {
        return Err(Error::Singular {
            what: "discrete internal model: C0(0) is zero (the closed loop has a pole at s = 0)"
                .into(),
        });
    }
    // χ(s) = s·D0 + N0 (monic, degree n + 1) and its δ-domain image χ̃.
    let chi = &(&Poly::s() * &c0.den) + &c0.num;
    let w_roots: Vec<Complex64> = chi
        .roots()?
        .into_iter()
        .map(|p| delta_image(p, dt_s))
        .collect();
    let chi_d = real_poly_from_roots(&w_roots);
    let r0 = chi_d.coeffs()[0];
    let q = Poly::new(chi_d.coeffs()[1..].to_vec());
    // Reference: C0's own poles mapped by e^{p dt}.
    let poles_d: Vec<Complex64> = c0
        .den
        .roots()?
        .into_iter()
        .map(|p| delta_image(p, dt_s))
        .collect();
    let m_ref = &real_poly_from_roots(&poles_d) - &q;

    // DC: Ñ(0)/D̃(0) = C0(0)·T̂d/W(1)  ⇔  D̃(0) = r0·D0(0)·W(1)/(N0(0)·T̂d).
    let w1 = window.window_s();
    let m0 = r0 * d0_dc * w1 / (n0_dc * td_hat_s) - q.eval_real(0.0);
    let delta0 = m0 - m_ref.eval_real(0.0);
    // ωd: m(w_d)·(1 − w_d W_d) = −(q(w_d) + r0·W_d).
    let x = wd * dt_s;
    let w_d = delta_image(Complex64::new(0.0, wd), dt_s);
    let big_w = window_at(window, x, dt_s);
    let m_wd = -(q.eval(w_d) + big_w * r0) / (1.0 - w_d * big_w);
    let rhs = m_wd - m_ref.eval(w_d) - delta0;
    let w2 = w_d * w_d;
    let mat = Matrix2::new(w_d.re, w2.re, w_d.im, w2.im);
    let sol = mat
        .lu()
        .solve(&Vector2::new(rhs.re, rhs.im))
        .ok_or_else(|| Error::Singular {
            what: format!("discrete internal model at ωd = {wd} rad/s"),
        })?;
    let (delta1, delta2) = (sol[0], sol[1]);
    let m = &m_ref + &Poly::new(vec![delta0, delta1, delta2]);
    let den = &q + &m;
    let num = &Poly::constant(r0) - &(&Poly::s() * &m);
    if !(den
        .coeffs()
        .iter()
        .chain(num.coeffs())
        .all(|c| c.is_finite()))
    {
        return Err(Error::Numerical {
            what: format!("discrete internal model at ωd = {wd} rad/s is not finite"),
        });
    }
    Ok((num, den))
}

/// The discrete `C0_d` of [`discrete_c0_delta`], realised with the δ-operator.
///
/// # Errors
/// As [`discrete_c0_delta`] and [`realise_series`].
pub fn discrete_c0(
    c0: &Tf,
    window: &MovingWindowIntegral,
    td_hat_s: f64,
    wd: f64,
    dt_s: f64,
) -> Result<DiscreteSs> {
    let (num, den) = discrete_c0_delta(c0, window, td_hat_s, wd, dt_s)?;
    let ss = realise_series(&Tf::new(num, den)?)?;
    let n = ss.order();
    let ad = DMatrix::identity(n, n) + &ss.a * dt_s;
    let bd = &ss.b * dt_s;
    Ok(DiscreteSs::new(ad, bd, ss.c, ss.d, dt_s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::SmithDesign;

    #[test]
    fn delta_image_is_accurate_for_small_steps() {
        let p = Complex64::new(-0.7, 2.0);
        for dt in [1e-2, 1e-4, 1e-7] {
            let want = ((p * dt).exp() - 1.0) / dt;
            let got = delta_image(p, dt);
            assert!(
                (got - want).norm() <= 1e-6 * want.norm() + 1e-12,
                "{got} {want}"
            );
        }
        assert!((delta_image(p, 1e-9) - p).norm() < 1e-8);
    }

    #[test]
    fn window_closed_form_matches_the_sum() {
        for (t, dt, wd) in [
            (0.2, 1e-3, 1.5),
            (0.2005, 1e-3, 40.0),
            (0.772, 1e-3, 0.3259),
        ] {
            let w = MovingWindowIntegral::new(t, dt).expect("window");
            let x = wd * dt;
            let z = Complex64::from_polar(1.0, x);
            let mut want = Complex64::new(0.0, 0.0);
            for i in 1..=w.full_taps() {
                want += z.powi(-(i as i32));
            }
            want += z.powi(-(w.full_taps() as i32) - 1) * w.fraction();
            want *= dt;
            let got = window_at(&w, x, dt);
            assert!(
                (got - want).norm() < 1e-12 * want.norm().max(dt),
                "{got} {want}"
            );
        }
    }

    #[test]
    fn conditions_hold_exactly_and_the_nominal_poles_are_the_mapped_design_poles() {
        let d = SmithDesign::paper().expect("paper");
        let dt = 1e-3;
        let w = MovingWindowIntegral::new(0.2, dt).expect("window");
        let (num, den) = discrete_c0_delta(&d.c0(), &w, 0.2, 1.5, dt).expect("discrete C0");
        // 1 + C0_d W = 0 at z = 1 and z = e^{jωd dt}.
        let dc = num.eval_real(0.0) / den.eval_real(0.0) * w.window_s();
        assert!((1.0 + dc).abs() < 1e-12, "{dc}");
        let wd_w = delta_image(Complex64::new(0.0, 1.5), dt);
        let c0d = num.eval(wd_w) / den.eval(wd_w);
        let res = 1.0 + c0d * window_at(&w, 1.5 * dt, dt);
        assert!(res.norm() < 1e-12, "{res}");
        // w·D̃ + Ñ has the roots (e^{p dt} − 1)/dt of (s² + 2s + 2)(s + 1)².
        let chi = &(&Poly::s() * &den) + &num;
        for p in [
            Complex64::new(-1.0, 1.0),
            Complex64::new(-1.0, -1.0),
            Complex64::new(-1.0, 0.0),
        ] {
            let v = chi.eval(delta_image(p, dt));
            assert!(v.norm() < 1e-9, "χ̃ at the image of {p}: {v}");
        }
        // And it is close to the continuous C0 (O(dt)).
        let c0 = d.c0();
        let rel = (c0d - c0.freq_response(1.5)).norm() / c0.freq_response(1.5).norm();
        assert!(rel < 1e-2, "{rel}");
    }

    #[test]
    fn out_of_range_frequency_and_low_order_c0_are_refused() {
        let d = SmithDesign::paper().expect("paper");
        let w = MovingWindowIntegral::new(0.2, 1e-3).expect("window");
        let err = discrete_c0_delta(&d.c0(), &w, 0.2, 3200.0, 1e-3).expect_err("above Nyquist");
        assert!(err.to_string().contains("Nyquist"), "{err}");
        let low = Tf::new(Poly::new(vec![1.0, 2.0]), Poly::new(vec![1.0, 1.0])).expect("tf");
        let err = discrete_c0_delta(&low, &w, 0.2, 1.5, 1e-3).expect_err("order 1");
        assert!(err.to_string().contains("degree ≥ 3"), "{err}");
    }
}
