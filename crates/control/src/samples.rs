//! The one "a duration is a whole number of samples" rule of the workspace.
//!
//! ```text
//! whole_samples(value_s, dt_s):  n = round(value_s / dt_s)
//!   |value_s/dt_s − n| ≤ WHOLE_SAMPLE_TOL · max(n, 1)  and  n ≤ MAX_WHOLE_SAMPLES  ──▶ Ok(n)
//!   otherwise                                                                    ──▶ Err(WholeSamplesError)
//! ```
//! Used for the plant's transport delays, the linear loop's delay line, the controllers'
//! moving windows and the runner's scene validation, so that a delay accepted in one place
//! is accepted everywhere. The tolerance is relative so that rounding noise of decimal
//! inputs (`0.3 / 0.001 = 299.99999999999994`) passes and a genuine fraction does not.

use crate::check::InvalidParameter;

/// Relative tolerance under which `value_s / dt_s` counts as a whole number of samples:
/// `|ratio − n| ≤ 1e-9 · max(n, 1)` with `n` the nearest integer.
pub const WHOLE_SAMPLE_TOL: f64 = 1e-9;

/// The largest accepted sample count (10⁸ samples: 28 hours at 1 ms).
pub const MAX_WHOLE_SAMPLES: usize = 100_000_000;

/// Why a duration is not a whole number of samples.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WholeSamplesError {
    /// The sample time is not finite and positive.
    #[error("dt_s = {dt_s} must be finite and > 0")]
    BadSampleTime {
        /// The sample time (s).
        dt_s: f64,
    },
    /// The duration is negative or not finite.
    #[error("is {value_s} s; must be finite and >= 0")]
    Negative {
        /// The duration (s).
        value_s: f64,
    },
    /// The duration is not within [`WHOLE_SAMPLE_TOL`] of a whole number of samples.
    #[error(
        "is {value_s} s = {ratio:.4} samples of dt_s = {dt_s}; must be a whole number of samples (e.g. {nearest_s} s)"
    )]
    NotWhole {
        /// The duration (s).
        value_s: f64,
        /// The sample time (s).
        dt_s: f64,
        /// `value_s / dt_s`.
        ratio: f64,
        /// The nearest whole-sample duration (s).
        nearest_s: f64,
    },
    /// More than [`MAX_WHOLE_SAMPLES`] samples.
    #[error("is {value_s} s = {ratio:.0} samples of dt_s = {dt_s}; at most 1e8 samples")]
    TooMany {
        /// The duration (s).
        value_s: f64,
        /// The sample time (s).
        dt_s: f64,
        /// `value_s / dt_s`.
        ratio: f64,
    },
}

impl WholeSamplesError {
    /// The same failure as an [`InvalidParameter`] naming the duration `name` (for a bad
    /// sample time, `dt_s`).
    #[must_use]
    pub fn invalid_parameter(&self, name: &str) -> InvalidParameter {
        match *self {
            Self::BadSampleTime { dt_s } => InvalidParameter::new("dt_s", dt_s, "finite and > 0"),
            Self::Negative { value_s } => InvalidParameter::new(name, value_s, "finite and >= 0"),
            Self::NotWhole {
                value_s,
                dt_s,
                ratio,
                nearest_s,
            } => InvalidParameter::new(
                name,
                value_s,
                format!(
                    "a whole number of samples of dt_s = {dt_s} (value/dt = {ratio}; nearest: {nearest_s} s)"
                ),
            ),
            Self::TooMany { value_s, dt_s, .. } => InvalidParameter::new(
                name,
                value_s,
                format!("at most 1e8 samples of dt_s = {dt_s}"),
            ),
        }
    }
}

/// `value_s` as a whole number of samples of `dt_s` (see the module docs for the rule).
///
/// # Errors
/// [`WholeSamplesError`] for a non-positive or non-finite `dt_s`, a negative or non-finite
/// `value_s`, a count more than [`WHOLE_SAMPLE_TOL`] away from an integer, or more than
/// [`MAX_WHOLE_SAMPLES`] samples.
pub fn whole_samples(value_s: f64, dt_s: f64) -> Result<usize, WholeSamplesError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(WholeSamplesError::BadSampleTime { dt_s });
    }
    if !(value_s.is_finite() && value_s >= 0.0) {
        return Err(WholeSamplesError::Negative { value_s });
    }
    let ratio = value_s / dt_s;
    let n = ratio.round();
    if n > MAX_WHOLE_SAMPLES as f64 {
        return Err(WholeSamplesError::TooMany {
            value_s,
            dt_s,
            ratio,
        });
    }
    if (ratio - n).abs() > WHOLE_SAMPLE_TOL * n.max(1.0) {
        return Err(WholeSamplesError::NotWhole {
            value_s,
            dt_s,
            ratio,
            nearest_s: n * dt_s,
        });
    }
    // Cast is exact: `n` is a non-negative integer ≤ 1e8.
    Ok(n as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_rounding_noise_only() {
        assert_eq!(whole_samples(0.1, 0.001), Ok(100));
        assert_eq!(whole_samples(0.3, 0.001), Ok(300));
        assert_eq!(whole_samples(0.0, 0.001), Ok(0));
        assert_eq!(whole_samples(0.2 + 1e-14, 0.001), Ok(200));
        let e = whole_samples(0.1005, 0.001).expect_err("fraction");
        assert!(matches!(e, WholeSamplesError::NotWhole { .. }), "{e}");
        assert!(e.to_string().contains("e.g. 0.1"), "{e}");
        assert!(matches!(
            whole_samples(-0.1, 0.001),
            Err(WholeSamplesError::Negative { .. })
        ));
        assert!(matches!(
            whole_samples(0.1, 0.0),
            Err(WholeSamplesError::BadSampleTime { .. })
        ));
        assert!(matches!(
            whole_samples(1e6, 1e-3),
            Err(WholeSamplesError::TooMany { .. })
        ));
        assert_eq!(
            whole_samples(1e5, 1e-3),
            Ok(MAX_WHOLE_SAMPLES),
            "the bound itself is accepted"
        );
    }

    #[test]
    fn converts_to_a_named_parameter() {
        let e = whole_samples(0.2003, 0.001).expect_err("fraction");
        let p = e.invalid_parameter("delay_s");
        assert_eq!(p.name, "delay_s");
        assert!(p.allowed.contains("whole number of samples"), "{p}");
    }
}
