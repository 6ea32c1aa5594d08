//! The model the fit compares with the data: `K/s · R0(s) · e^{-Td s}`, continuous or sampled.
//!
//! ```text
//! PlantModel ─┬─ dt = None    : P0(jω) = K/(jω) · R0(jω) · e^{-jωTd}       (exact delay)
//!             └─ dt = Some(T) : H(e^{jωT}) = Σ_i r_i · z^{-m} (γ0,i + γ1,i z^{-1}) / (z − e^{p_i T})
//! ```
//! The sampled form is the exact zero-order-hold equivalent of `P0` with a *fractional*
//! delay `Td = (m + φ)T`, `0 ≤ φ < 1` (modified z-transform), in the timing of
//! [`flexarm_control::Plant::step`] as the control crate defines it: `u[k]` is held on
//! `[kT, (k+1)T)` and the value returned by the same call, `y[k]`, is the rate at the *end*
//! of the step, `t = (k+1)T` (hence the factor `z`: `H = z · ZOH{P0}`). `p_i` are the poles of
//! `K/s · R0` (the integrator and one pair per second-order factor), `r_i` their residues,
//! `γ1 = (e^{pT} − e^{p(1−φ)T})/p` and `γ0 = (e^{p(1−φ)T} − 1)/p` (`φT` and `(1−φ)T` at
//! `p = 0`). So the identified `Td` is the plant's own continuous delay (input + output
//! delay lines, `(d_in + d_out)·T` for the flexarm plant); the half-sample of the hold and
//! the end-of-step sampling are modelled, not absorbed into `Td`.

use flexarm_control::PlantModel;
use num_complex::Complex64;

use crate::error::{Error, Result};

/// Frequency response of `model` at `freq_rad_s`: continuous (`dt_s = None`) or the exact
/// ZOH-sampled response (`dt_s = Some(T)`).
///
/// # Errors
/// [`Error::Control`] for an invalid model, [`Error::InvalidParameter`] for a frequency
/// that is not positive or not below the Nyquist frequency.
pub fn response(
    model: &PlantModel,
    freq_rad_s: &[f64],
    dt_s: Option<f64>,
) -> Result<Vec<Complex64>> {
    model.validate()?;
    let nyquist = dt_s.map_or(f64::INFINITY, |dt| std::f64::consts::PI / dt);
    if let Some(dt) = dt_s {
        crate::error::check_positive("dt_s", dt)?;
    }
    for (i, &w) in freq_rad_s.iter().enumerate() {
        if !(w.is_finite() && w > 0.0 && w < nyquist) {
            return Err(Error::invalid(
                format!("freq_rad_s[{i}]"),
                w,
                format!("in (0, {nyquist})"),
            ));
        }
    }
    let mut out = vec![Complex64::new(0.0, 0.0); freq_rad_s.len()];
    response_into(model, freq_rad_s, dt_s, &mut out);
    Ok(out)
}

/// The response without validation (the fit calls this with trial parameters).
pub(crate) fn response_into(
    model: &PlantModel,
    freq_rad_s: &[f64],
    dt_s: Option<f64>,
    out: &mut [Complex64],
) {
    match dt_s {
        None => {
            for (o, &w) in out.iter_mut().zip(freq_rad_s) {
                *o = model.freq_response(w);
            }
        }
        Some(dt) => sampled_into(model, freq_rad_s, dt, out),
    }
}

/// The two roots of `s² + 2ζωs + ω²`: a conjugate pair for `ζ < 1`, two real roots for
/// `ζ ≥ 1` (a critically damped factor is split by a relative 1e-7 so the residues stay
/// finite; the response changes by about 1e-9 relative).
fn roots_of(freq_rad_s: f64, damping: f64) -> [Complex64; 2] {
    if damping < 1.0 - 1e-7 {
        let z = damping.max(-1.0 + 1e-12);
        let p = Complex64::new(-z * freq_rad_s, freq_rad_s * (1.0 - z * z).sqrt());
        [p, p.conj()]
    } else {
        let z = damping.max(1.0 + 1e-7);
        let r = (z * z - 1.0).sqrt();
        let fast = -freq_rad_s * (z + r);
        [
            Complex64::new(freq_rad_s * freq_rad_s / fast, 0.0),
            Complex64::new(fast, 0.0),
        ]
    }
}

fn sampled_into(model: &PlantModel, freq_rad_s: &[f64], dt: f64, out: &mut [Complex64]) {
    // Poles of K/s · R0: 0, the drive pair, each mode's resonance pair.
    let mut poles = Vec::with_capacity(3 + 2 * model.modes.len());
    poles.push(Complex64::new(0.0, 0.0));
    poles.extend(roots_of(model.motor.freq_rad_s, model.motor.damping));
    for m in &model.modes {
        poles.extend(roots_of(m.resonance_rad_s, m.resonance_damping));
    }
    // Numerator of K/s · R0 over the monic denominator Π (s − p_i).
    let mut scale = model.gain * model.motor.freq_rad_s.powi(2);
    for m in &model.modes {
        scale *= m.resonance_rad_s.powi(2);
    }
    let num = |s: Complex64| {
        let mut v = Complex64::new(scale, 0.0);
        for m in &model.modes {
            let x = s / m.antiresonance_rad_s;
            v *= x * x + 2.0 * m.antiresonance_damping * x + 1.0;
        }
        v
    };
    let delay = model.delay_s.max(0.0) / dt;
    let m_int = delay.floor();
    let phi = delay - m_int;
    let terms: Vec<(Complex64, Complex64, Complex64, Complex64)> = poles
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let mut d = Complex64::new(1.0, 0.0);
            for (j, &q) in poles.iter().enumerate() {
                if j != i {
                    d *= p - q;
                }
            }
            let r = num(p) / d;
            let a = (p * dt).exp();
            let (g1, g0) = if p.norm() * dt < 1e-12 {
                (
                    Complex64::new(phi * dt, 0.0),
                    Complex64::new((1.0 - phi) * dt, 0.0),
                )
            } else {
                let e1 = (p * ((1.0 - phi) * dt)).exp();
                ((a - e1) / p, (e1 - 1.0) / p)
            };
            (r, a, g0, g1)
        })
        .collect();
    for (o, &w) in out.iter_mut().zip(freq_rad_s) {
        let z = Complex64::from_polar(1.0, w * dt);
        let zinv = z.conj();
        let mut h = Complex64::new(0.0, 0.0);
        for &(r, a, g0, g1) in &terms {
            h += r * (g0 + g1 * zinv) / (z - a);
        }
        *o = h * Complex64::from_polar(1.0, -w * dt * (m_int - 1.0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexarm_control::ss::StateSpace;
    use nalgebra::{DMatrix, DVector};

    fn discrete_reference(model: &PlantModel, dt: f64, delay_samples: usize, w: f64) -> Complex64 {
        let d = StateSpace::realise(&model.delay_free())
            .expect("proper")
            .zoh(dt)
            .expect("dt");
        let z = Complex64::from_polar(1.0, w * dt);
        let n = d.order();
        let m = DMatrix::<Complex64>::identity(n, n) * z - d.ad().map(Complex64::from);
        let x = m
            .lu()
            .solve(&DVector::from_column_slice(d.bd()).map(Complex64::from));
        let x = x.expect("regular");
        let y = DVector::from_column_slice(d.cd())
            .map(Complex64::from)
            .dot(&x);
        y * z.powi(1 - delay_samples as i32)
    }

    #[test]
    fn integer_delay_matches_the_zoh_state_space() {
        let p = PlantModel::paper();
        let dt = 1e-3;
        let w: Vec<f64> = [0.7, 5.0, 50.0, 95.0, 115.0, 125.0, 600.0].to_vec();
        let h = response(&p, &w, Some(dt)).expect("valid");
        for (hi, &wi) in h.iter().zip(&w) {
            let r = discrete_reference(&p, dt, 200, wi);
            assert!((hi - r).norm() < 1e-7 * r.norm(), "ω = {wi}: {hi} vs {r}");
        }
    }

    #[test]
    fn fractional_delay_is_continuous_across_samples() {
        let mut p = PlantModel::paper();
        let dt = 1e-3;
        let w = [3.0, 120.0, 900.0];
        p.delay_s = 0.005 - 1e-13;
        let a = response(&p, &w, Some(dt)).expect("valid");
        p.delay_s = 0.005;
        let b = response(&p, &w, Some(dt)).expect("valid");
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).norm() < 1e-8 * y.norm());
        }
    }

    #[test]
    fn sampled_tends_to_continuous_with_a_half_sample_lead() {
        let p = PlantModel::paper();
        let dt = 1e-5;
        for w in [1.0, 95.0, 125.0] {
            let h = response(&p, &[w], Some(dt)).expect("valid")[0];
            let c = p.freq_response(w) * Complex64::from_polar(1.0, w * dt / 2.0);
            assert!((h - c).norm() < 1e-6 * c.norm(), "ω = {w}");
        }
    }
}
