//! Closed-loop metrics on sampled signals: 2 % settling, overshoot, rise time, IAE,
//! disturbance peak, recovery, residual amplitude.
//!
//! ```text
//! (t, y) from sim::SimResult or a recording
//!   ├─ step response:  settling_time_s (±2 % of the target), overshoot_pct, rise_time_s (10–90 %)
//!   ├─ disturbance:    peak_deviation, recovery_time_s (absolute band), iae
//!   └─ steady state:   residual_max_abs / residual_half_peak_to_peak over the last window
//! ```
//!
//! All functions are pure. Times are interpolated linearly between samples where a band or
//! level is crossed. Inputs are checked: empty or mismatched slices, non-positive bands or
//! windows are [`Error::InvalidParameter`]. "Never settled" is not an error but `None`.

use crate::error::{Error, Result, check_positive};

fn check_pair(t: &[f64], y: &[f64]) -> Result<()> {
    if t.is_empty() {
        return Err(Error::invalid("t.len()", 0.0, ">= 1 sample"));
    }
    if y.len() != t.len() {
        return Err(Error::invalid(
            "y.len()",
            y.len() as f64,
            format!("equal to t.len() = {}", t.len()),
        ));
    }
    Ok(())
}

/// Time after which `|y − target| ≤ band` holds for good: the (interpolated) instant the
/// signal last enters the band. `Some(t[0])` when it never leaves it; `None` when the last
/// sample is outside it (not settled).
///
/// # Errors
/// [`Error::InvalidParameter`] for empty or mismatched input or a non-positive `band`.
pub fn recovery_time_s(t: &[f64], y: &[f64], target: f64, band: f64) -> Result<Option<f64>> {
    check_pair(t, y)?;
    check_positive("band", band)?;
    // NaN counts as outside.
    let inside = |v: f64| (v - target).abs() <= band;
    let outside = |v: f64| !inside(v);
    let Some(last) = y.iter().rposition(|&v| outside(v)) else {
        return Ok(Some(t[0]));
    };
    if last + 1 == y.len() {
        return Ok(None);
    }
    // Interpolate the crossing of the band edge between samples `last` and `last + 1`.
    let (y0, y1) = (y[last] - target, y[last + 1] - target);
    let edge = if y0 > 0.0 { band } else { -band };
    let frac = if (y1 - y0).abs() > 0.0 && y0.is_finite() {
        ((edge - y0) / (y1 - y0)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    Ok(Some(t[last] + frac * (t[last + 1] - t[last])))
}

/// 2 %-style settling time: [`recovery_time_s`] with the band `band_frac · |target|`
/// (e.g. `band_frac = 0.02`).
///
/// # Errors
/// [`Error::InvalidParameter`] for empty or mismatched input, a non-positive `band_frac`,
/// or a zero target (use [`recovery_time_s`] with an absolute band).
pub fn settling_time_s(t: &[f64], y: &[f64], target: f64, band_frac: f64) -> Result<Option<f64>> {
    check_positive("band_frac", band_frac)?;
    if !(target.is_finite() && target != 0.0) {
        return Err(Error::invalid(
            "target",
            target,
            "finite and non-zero (use recovery_time_s for an absolute band)",
        ));
    }
    recovery_time_s(t, y, target, band_frac * target.abs())
}

/// Overshoot in percent of the step `target − initial`: how far `y` goes beyond `target`
/// in the direction of the step (0 when it never does).
///
/// # Errors
/// [`Error::InvalidParameter`] for an empty `y` or `target == initial`.
pub fn overshoot_pct(y: &[f64], initial: f64, target: f64) -> Result<f64> {
    if y.is_empty() {
        return Err(Error::invalid("y.len()", 0.0, ">= 1 sample"));
    }
    let step = target - initial;
    if !(step.is_finite() && step != 0.0) {
        return Err(Error::invalid(
            "target - initial",
            step,
            "finite and non-zero",
        ));
    }
    let excess = y
        .iter()
        .map(|&v| (v - target) / step)
        .fold(0.0_f64, f64::max);
    Ok(100.0 * excess)
}

/// First (interpolated) time `y` reaches `initial + level·(target − initial)`.
fn first_crossing(t: &[f64], y: &[f64], initial: f64, target: f64, level: f64) -> Option<f64> {
    let step = target - initial;
    let p = |v: f64| (v - initial) / step;
    let k = y.iter().position(|&v| p(v) >= level)?;
    if k == 0 {
        return Some(t[0]);
    }
    let (p0, p1) = (p(y[k - 1]), p(y[k]));
    let frac = ((level - p0) / (p1 - p0)).clamp(0.0, 1.0);
    Some(t[k - 1] + frac * (t[k] - t[k - 1]))
}

/// 10–90 % rise time of a step from `initial` to `target`; `None` when 90 % is never
/// reached.
///
/// # Errors
/// [`Error::InvalidParameter`] for empty or mismatched input or `target == initial`.
pub fn rise_time_s(t: &[f64], y: &[f64], initial: f64, target: f64) -> Result<Option<f64>> {
    check_pair(t, y)?;
    let step = target - initial;
    if !(step.is_finite() && step != 0.0) {
        return Err(Error::invalid(
            "target - initial",
            step,
            "finite and non-zero",
        ));
    }
    let (Some(t10), Some(t90)) = (
        first_crossing(t, y, initial, target, 0.1),
        first_crossing(t, y, initial, target, 0.9),
    ) else {
        return Ok(None);
    };
    Ok(Some(t90 - t10))
}

/// Integral of the absolute error `∫ |y − target| dt` (trapezoidal rule).
///
/// # Errors
/// [`Error::InvalidParameter`] for empty or mismatched input.
pub fn iae(t: &[f64], y: &[f64], target: f64) -> Result<f64> {
    check_pair(t, y)?;
    Ok(t.windows(2)
        .zip(y.windows(2))
        .map(|(tw, yw)| 0.5 * (tw[1] - tw[0]) * ((yw[0] - target).abs() + (yw[1] - target).abs()))
        .sum())
}

/// The largest deviation from a value and when it happens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Time of the peak (s).
    pub time_s: f64,
    /// `|y − target|` there.
    pub value: f64,
}

/// Peak `|y − target|` (the first one when several are equal).
///
/// # Errors
/// [`Error::InvalidParameter`] for empty or mismatched input.
pub fn peak_deviation(t: &[f64], y: &[f64], target: f64) -> Result<Peak> {
    check_pair(t, y)?;
    let mut best = Peak {
        time_s: t[0],
        value: (y[0] - target).abs(),
    };
    for (&ti, &yi) in t.iter().zip(y).skip(1) {
        let v = (yi - target).abs();
        if v > best.value || v.is_nan() {
            best = Peak {
                time_s: ti,
                value: v,
            };
        }
    }
    Ok(best)
}

/// The samples with `t ≥ t_last − window_s`.
fn last_window<'a>(t: &[f64], y: &'a [f64], window_s: f64) -> Result<&'a [f64]> {
    check_pair(t, y)?;
    check_positive("window_s", window_s)?;
    let t_end = t[t.len() - 1];
    let start = t.partition_point(|&ti| ti < t_end - window_s - 1e-12 * window_s);
    Ok(&y[start..])
}

/// Residual amplitude as `max |y − target|` over the last `window_s` seconds.
///
/// # Errors
/// [`Error::InvalidParameter`] for empty or mismatched input or a non-positive window.
pub fn residual_max_abs(t: &[f64], y: &[f64], target: f64, window_s: f64) -> Result<f64> {
    Ok(last_window(t, y, window_s)?
        .iter()
        .map(|&v| (v - target).abs())
        .fold(0.0, f64::max))
}

/// Residual amplitude as half the peak-to-peak of `y` over the last `window_s` seconds
/// (insensitive to a constant offset).
///
/// # Errors
/// [`Error::InvalidParameter`] for empty or mismatched input or a non-positive window.
pub fn residual_half_peak_to_peak(t: &[f64], y: &[f64], window_s: f64) -> Result<f64> {
    let w = last_window(t, y, window_s)?;
    let (lo, hi) = w
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    Ok(0.5 * (hi - lo))
}

/// Mean of `y` over the last `window_s` seconds (a final-value estimate).
///
/// # Errors
/// [`Error::InvalidParameter`] for empty or mismatched input or a non-positive window.
pub fn final_value(t: &[f64], y: &[f64], window_s: f64) -> Result<f64> {
    let w = last_window(t, y, window_s)?;
    Ok(w.iter().sum::<f64>() / w.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(tau: f64, n: usize, dt: f64) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let y = t.iter().map(|&ti| 1.0 - (-ti / tau).exp()).collect();
        (t, y)
    }

    #[test]
    fn first_order_lag_has_textbook_metrics() {
        let tau = 2.0;
        let (t, y) = first_order(tau, 30_001, 1e-3);
        let ts = settling_time_s(&t, &y, 1.0, 0.02)
            .expect("valid")
            .expect("settles");
        assert!((ts - tau * 50f64.ln()).abs() < 1e-6, "{ts}");
        let tr = rise_time_s(&t, &y, 0.0, 1.0)
            .expect("valid")
            .expect("rises");
        assert!((tr - tau * 9f64.ln()).abs() < 1e-6, "{tr}");
        assert_eq!(overshoot_pct(&y, 0.0, 1.0).expect("valid"), 0.0);
        // ∫(e^{−t/τ}) over 30 s ≈ τ.
        let a = iae(&t, &y, 1.0).expect("valid");
        assert!((a - tau * (1.0 - (-15f64).exp())).abs() < 1e-6, "{a}");
    }

    #[test]
    fn overshoot_and_peak() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [0.0, 0.8, 1.25, 0.95, 1.0];
        assert!((overshoot_pct(&y, 0.0, 1.0).expect("valid") - 25.0).abs() < 1e-12);
        let p = peak_deviation(&t, &y, 1.0).expect("valid");
        assert_eq!(p.time_s, 0.0);
        assert_eq!(p.value, 1.0);
        // Downward step: overshoot below the target.
        let yd = [1.0, 0.2, -0.1, 0.0];
        assert!((overshoot_pct(&yd, 1.0, 0.0).expect("valid") - 10.0).abs() < 1e-12);
    }

    #[test]
    fn recovery_and_residuals() {
        let t: Vec<f64> = (0..=100).map(f64::from).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&ti| if ti < 40.0 { 1.0 } else { 0.01 * (ti).sin() })
            .collect();
        let rec = recovery_time_s(&t, &y, 0.0, 0.05).expect("valid");
        let rec = rec.expect("recovers");
        assert!((39.0..=40.0).contains(&rec), "{rec}");
        let res = residual_max_abs(&t, &y, 0.0, 10.0).expect("valid");
        assert!(res <= 0.01 && res > 0.009);
        let hp = residual_half_peak_to_peak(&t, &y, 10.0).expect("valid");
        assert!(hp <= 0.01 && hp > 0.009);
        // Still outside at the end: not settled.
        let bad = [0.0, 0.5, 0.9];
        assert_eq!(
            settling_time_s(&[0.0, 1.0, 2.0], &bad, 1.0, 0.02).expect("valid"),
            None
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(settling_time_s(&[], &[], 1.0, 0.02).is_err());
        let err = iae(&[0.0, 1.0], &[0.0], 0.0).expect_err("mismatch");
        assert!(err.to_string().contains("y.len()"), "{err}");
        assert!(settling_time_s(&[0.0], &[0.0], 0.0, 0.02).is_err());
        assert!(settling_time_s(&[0.0], &[0.0], 1.0, 0.0).is_err());
        assert!(overshoot_pct(&[], 0.0, 1.0).is_err());
        assert!(overshoot_pct(&[1.0], 1.0, 1.0).is_err());
        assert!(residual_max_abs(&[0.0], &[0.0], 0.0, -1.0).is_err());
        assert!(rise_time_s(&[0.0], &[0.0, 1.0], 0.0, 1.0).is_err());
    }
}
