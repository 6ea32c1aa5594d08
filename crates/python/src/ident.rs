//! `identify`: the identified model `K/s · R0(s) · e^{-Td s}` with σ from a periodic
//! (multisine) record, by the identification crate's estimator.
//!
//! ```text
//! t, torque, rate ─ dt (uniform t) ─ period (given, or the torque's shortest exact
//!   repetition) ─ excited lines (given, or the torque's non-zero DFT lines of one period)
//!   ─ Record ─ flexarm_ident::estimate (FRF, σ per line) ─ fit_order (fixed or "auto")
//!   ─▶ model, σ of every parameter, fit quality, orders tried
//! ```

use num_complex::Complex64;
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use flexarm_ident::{FitOptions, FrfOptions, ModelOrder, OrderRule, Record};

use crate::{check_finite, guarded};

/// Registers the functions of this module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    Ok(())
}

/// The highest order `modes="auto"` tries (as a scene's `modes = "auto"`): 4, and what the
/// lines can identify (four parameters per mode, four more for K, Td and the drive).
const AUTO_MAX_MODES: usize = 4;

/// Relative tolerance of "the same sample time" and "the same torque one period later".
const REPEAT_TOL: f64 = 1e-9;

/// The sample time of uniformly spaced times `t`.
fn sample_time(t: &[f64]) -> Result<f64, String> {
    if t.len() < 8 {
        return Err(format!("t: {} samples; at least 8 are needed", t.len()));
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if !(dt.is_finite() && dt > 0.0) {
        return Err("t: must increase".into());
    }
    if let Some(k) = (1..t.len()).find(|&k| ((t[k] - t[k - 1]) - dt).abs() > 1e-6 * dt) {
        return Err(format!(
            "t: not uniformly sampled (t[{k}] − t[{}] = {} s, the mean step is {dt} s)",
            k - 1,
            t[k] - t[k - 1]
        ));
    }
    Ok(dt)
}

/// The shortest `P ≥ 4` with `u[k + P] = u[k]` for every `k` (to [`REPEAT_TOL`] of max |u|),
/// with at least two whole periods.
fn detect_period(u: &[f64]) -> Result<usize, String> {
    let scale = u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if scale == 0.0 {
        return Err("torque: is zero everywhere (no excitation)".into());
    }
    let tol = REPEAT_TOL * scale;
    (4..=u.len() / 2)
        .find(|&p| (0..u.len() - p).all(|k| (u[k + p] - u[k]).abs() <= tol))
        .ok_or_else(|| {
            "torque: not periodic with at least two whole periods (give period_s for a \
             multisine record)"
                .to_string()
        })
}

/// The excited lines: harmonics `1 ≤ k < P/2` of one period of `u` whose magnitude exceeds
/// 1e-6 of the largest.
fn detect_harmonics(u: &[f64], period: usize, first: usize) -> Result<Vec<usize>, String> {
    let start = first * period;
    let seg = u
        .get(start..start + period)
        .ok_or("torque: shorter than the transient periods and one period")?;
    let mut buf: Vec<Complex64> = seg.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    rustfft::FftPlanner::<f64>::new()
        .plan_fft_forward(period)
        .process(&mut buf);
    let top = (1..period.div_ceil(2)).fold(0.0_f64, |m, k| m.max(buf[k].norm()));
    let lines: Vec<usize> = (1..period.div_ceil(2))
        .filter(|&k| top > 0.0 && buf[k].norm() > 1e-6 * top)
        .collect();
    if lines.is_empty() {
        return Err("torque: no excited line between DC and the Nyquist frequency".into());
    }
    Ok(lines)
}

/// Identifies the model from a periodic record: see `flexarm.identify`.
#[pyfunction]
#[pyo3(signature = (t, torque, rate, modes, period_s=None, harmonics=None, transient_periods=1,
                    drive_hint_rad_s=None))]
#[allow(clippy::too_many_arguments)]
fn identify<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    torque: PyReadonlyArray1<'py, f64>,
    rate: PyReadonlyArray1<'py, f64>,
    modes: Option<usize>,
    period_s: Option<f64>,
    harmonics: Option<Vec<usize>>,
    transient_periods: usize,
    drive_hint_rad_s: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let t = t.as_slice()?.to_vec();
    let torque = torque.as_slice()?.to_vec();
    let rate = rate.as_slice()?.to_vec();
    let (order, dt_s, period_samples) = guarded(py, move || {
        check_finite("t", &t)?;
        check_finite("torque", &torque)?;
        check_finite("rate", &rate)?;
        if t.len() != torque.len() || t.len() != rate.len() {
            return Err(format!(
                "t, torque, rate: {}, {} and {} samples; they must have the same length",
                t.len(),
                torque.len(),
                rate.len()
            ));
        }
        let dt_s = sample_time(&t)?;
        let period = match period_s {
            Some(p) => {
                let n = (p / dt_s).round();
                if !(p.is_finite() && n >= 4.0 && ((n * dt_s - p).abs() <= 1e-6 * p)) {
                    return Err(format!(
                        "period_s = {p}: must be a whole number (>= 4) of samples of {dt_s} s"
                    ));
                }
                n as usize
            }
            None => detect_period(&torque)?,
        };
        let harmonics = match harmonics {
            Some(h) => h,
            None => detect_harmonics(&torque, period, transient_periods)?,
        };
        let lines = harmonics.len();
        let record = Record::new(dt_s, torque, rate, period, transient_periods, harmonics)
            .map_err(|e| format!("record: {e}"))?;
        let frf = flexarm_ident::estimate(&record, &FrfOptions::default())
            .map_err(|e| format!("FRF estimate: {e}"))?;
        let order = match modes {
            Some(n) => ModelOrder::Fixed(n),
            None => ModelOrder::Auto {
                max_modes: AUTO_MAX_MODES.min(lines.saturating_sub(4) / 4),
            },
        };
        let options = FitOptions {
            n_modes: match order {
                ModelOrder::Fixed(n) => n,
                ModelOrder::Auto { .. } => 1,
            },
            drive_hint_rad_s,
            ..FitOptions::default()
        };
        let order = flexarm_ident::fit_order(&frf, &options, order)
            .map_err(|e| format!("model fit: {e}"))?;
        Ok((order, dt_s, period))
    })?;
    let id = &order.identified;
    let out = PyDict::new(py);
    let m = &id.model;
    out.set_item("gain", m.gain)?;
    out.set_item("delay_s", m.delay_s)?;
    out.set_item("motor", (m.motor.freq_rad_s, m.motor.damping))?;
    let modes = PyList::empty(py);
    for f in &m.modes {
        modes.append((
            f.antiresonance_rad_s,
            f.antiresonance_damping,
            f.resonance_rad_s,
            f.resonance_damping,
        ))?;
    }
    out.set_item("modes", modes)?;
    let estimates = PyList::empty(py);
    for e in flexarm_ident::estimates(id) {
        estimates.append((e.name, e.value, e.std_err))?;
    }
    out.set_item("estimates", estimates)?;
    let q = &id.quality;
    let quality = PyDict::new(py);
    quality.set_item("chi2", q.chi2)?;
    quality.set_item("dof", q.dof)?;
    quality.set_item("reduced_chi2", q.reduced_chi2)?;
    quality.set_item("rms_rel_error", q.rms_rel_error)?;
    quality.set_item("max_rel_error", q.max_rel_error)?;
    quality.set_item("iterations", q.iterations)?;
    out.set_item("quality", quality)?;
    out.set_item(
        "order_rule",
        match order.rule {
            OrderRule::Fixed => "fixed",
            OrderRule::NoiseFloor => "noise_floor",
            OrderRule::NoiseFloorBic => "noise_floor_bic",
            OrderRule::Bic => "bic",
        },
    )?;
    out.set_item("warnings", order.warnings.clone())?;
    let plant = flexarm_control::analysis::plant_tf(m)
        .map_err(|e| crate::FlexarmError::new_err(format!("identified model: {e}")))?;
    out.set_item("transfer", crate::design::delay_tf_terms(py, &plant)?)?;
    out.set_item("dt_s", dt_s)?;
    out.set_item("period_samples", period_samples)?;
    Ok(out)
}
