//! `[log]` → [`LogSettings`]: the rates, the encoding and the compression of the MCAP log,
//! each rate checked against the loop's sample time. Plain data: the log (and the
//! command-line flags that override it) reads them.

use crate::scene::{FieldPath, Issue, LogCompression, LogSection, SignalEncoding};

/// Default rate of the loop signals in the log (Hz).
pub const DEFAULT_SIGNAL_RATE_HZ: f64 = 200.0;
/// Default rate of the arm poses in the log (Hz).
pub const DEFAULT_POSE_RATE_HZ: f64 = 50.0;

/// What the log records and how (scene `[log]`, overridden by command-line flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogSettings {
    /// Loop-signal rate (Hz); logged every `round(1/(rate·dt))` samples.
    pub signal_rate_hz: f64,
    /// Arm-pose rate (Hz).
    pub pose_rate_hz: f64,
    /// Encoding of the loop signals, the identification samples and the arm poses.
    pub encoding: SignalEncoding,
    /// Compression of the log's chunks.
    pub compression: LogCompression,
}

impl Default for LogSettings {
    fn default() -> Self {
        Self {
            signal_rate_hz: DEFAULT_SIGNAL_RATE_HZ,
            pose_rate_hz: DEFAULT_POSE_RATE_HZ,
            encoding: SignalEncoding::default(),
            compression: LogCompression::default(),
        }
    }
}

impl LogSettings {
    /// Checks the rates against the loop's sample time: each in `(0, 1/dt_s]` Hz. Returns
    /// the offending field (`signal_rate_hz` or `pose_rate_hz`) and why.
    ///
    /// # Errors
    /// `(field, message)` for a rate out of range.
    pub fn check(&self, dt_s: f64) -> Result<(), (&'static str, String)> {
        let max = 1.0 / dt_s;
        for (field, v) in [
            ("signal_rate_hz", self.signal_rate_hz),
            ("pose_rate_hz", self.pose_rate_hz),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= max * (1.0 + 1e-9)) {
                return Err((
                    field,
                    format!(
                        "is {v} Hz; must be in (0, {max}] Hz (at most the loop's sample rate 1/dt_s)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Samples between two logged values at `rate_hz` with sample time `dt_s` (at least 1).
    #[must_use]
    pub fn stride(rate_hz: f64, dt_s: f64) -> usize {
        let s = (1.0 / (rate_hz * dt_s)).round();
        if s.is_finite() && s >= 1.0 {
            s as usize
        } else {
            1
        }
    }
}

/// `[log]`: each rate in (0, 1/dt] (the loop runs at 1/dt; a stride of whole samples).
pub(super) fn log_settings(section: &LogSection, dt_s: f64) -> Result<LogSettings, Issue> {
    let d = LogSettings::default();
    let settings = LogSettings {
        signal_rate_hz: section.signal_rate_hz.unwrap_or(d.signal_rate_hz),
        pose_rate_hz: section.pose_rate_hz.unwrap_or(d.pose_rate_hz),
        encoding: section.encoding.unwrap_or(d.encoding),
        compression: section.compression.unwrap_or(d.compression),
    };
    settings
        .check(dt_s)
        .map_err(|(field, msg)| Issue::new(FieldPath::key("log").then(field), msg))?;
    Ok(settings)
}

#[cfg(test)]
mod tests {
    use super::LogSettings;

    #[test]
    fn strides_round_and_never_reach_zero() {
        assert_eq!(LogSettings::stride(200.0, 0.001), 5);
        assert_eq!(LogSettings::stride(50.0, 0.001), 20);
        assert_eq!(LogSettings::stride(5000.0, 0.001), 1);
        assert_eq!(LogSettings::stride(0.0, 0.001), 1);
    }
}
