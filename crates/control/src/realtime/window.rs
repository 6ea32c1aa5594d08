//! The moving-window integral `(1 − e^{−T s})/s` as an FIR filter.
//!
//! ```text
//! v[k] ──push──▶ ring buffer of the last N (+1) samples
//!                running sum S of the newest N samples, re-summed exactly every L pushes
//! value() = dt · (S + α · v[k−N−1])          (α = fractional part of T/dt)
//! ```
//!
//! For a signal held constant over each sample (zero-order hold), the integral of `v` over
//! the window `[t_k − T, t_k]` is exactly `dt · (v[k−1] + … + v[k−N]) + α·dt·v[k−N−1]`
//! when `T = (N + α)·dt`. So [`MovingWindowIntegral::value`] is the **exact ZOH equivalent**
//! of `(1 − e^{−Ts})/s`: strictly causal (it only holds past samples, so there is no algebraic
//! loop with a feed-through in front of it), with the fractional last tap weighting the
//! sample that is only partly inside the window.
//!
//! It is never an integrator minus a delayed integrator: the running sum only ever holds
//! the samples inside the window, and it is recomputed from the buffer once per window
//! length so that rounding cannot accumulate.

use crate::error::{Error, Result};
use crate::samples::WholeSamplesError;

/// Splits a duration into whole samples and a fractional remainder in `[0, 1)`.
///
/// `T/dt` within [`WHOLE_SAMPLE_TOL`](crate::samples::WHOLE_SAMPLE_TOL) of an integer is
/// rounded to it (fraction 0).
///
/// # Errors
/// [`Error::InvalidParameter`] for a non-positive or non-finite `dt_s`, a negative or
/// non-finite `duration_s`, or a duration over 10⁸ samples.
pub fn split_samples(duration_s: f64, dt_s: f64) -> Result<(usize, f64)> {
    crate::error::check_positive("dt_s", dt_s)?;
    crate::error::check_non_negative("window_s", duration_s)?;
    let ratio = duration_s / dt_s;
    if ratio > 1e8 {
        return Err(Error::invalid(
            "window_s",
            duration_s,
            format!("at most 1e8 samples of dt_s = {dt_s}"),
        ));
    }
    match crate::samples::whole_samples(duration_s, dt_s) {
        Ok(n) => Ok((n, 0.0)),
        Err(WholeSamplesError::NotWhole { .. }) => {
            let whole = ratio.floor();
            // Cast is exact: `whole` is a non-negative integer below 1e8.
            Ok((whole as usize, ratio - whole))
        }
        Err(e) => Err(e.invalid_parameter("window_s").into()),
    }
}

/// The taps of a [`MovingWindowIntegral`]: `T = (full_taps + fraction)·dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WindowTaps {
    /// Whole taps `N` (each weighting one past sample by `dt`).
    pub full_taps: usize,
    /// Weight `α ∈ [0, 1)` of the fractional last tap (the sample `N + 1` back).
    pub fraction: f64,
}

impl WindowTaps {
    /// Samples the ring holds: the `N` whole taps and one more for a fractional tap.
    #[must_use]
    pub fn ring_len(&self) -> usize {
        self.full_taps + usize::from(self.fraction > 0.0)
    }

    /// The window length `(N + α)·dt` (s) at sample time `dt_s`.
    #[must_use]
    pub fn window_s(&self, dt_s: f64) -> f64 {
        (self.full_taps as f64 + self.fraction) * dt_s
    }
}

/// A moving-window integral over the last `T = (N + α)·dt` seconds of a sampled,
/// zero-order-held signal: `dt · Σ_{i=1..N} v[k−i] + α·dt·v[k−N−1]`.
///
/// [`push`](Self::push) and [`value`](Self::value) do not allocate.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingWindowIntegral {
    buf: Vec<f64>,
    /// Index of the oldest sample (the next one to be overwritten).
    head: usize,
    full_taps: usize,
    fraction: f64,
    sum: f64,
    pushes_since_resum: usize,
    dt_s: f64,
}

impl MovingWindowIntegral {
    /// A window of `window_s` seconds at sample time `dt_s`, initially all zero.
    /// A window that is not a whole number of samples gets a fractional last tap.
    ///
    /// # Errors
    /// As [`split_samples`].
    pub fn new(window_s: f64, dt_s: f64) -> Result<Self> {
        let (full_taps, fraction) = split_samples(window_s, dt_s)?;
        Self::from_taps(
            WindowTaps {
                full_taps,
                fraction,
            },
            dt_s,
        )
    }

    /// A window of `taps.full_taps` whole taps and a fractional last tap `taps.fraction ∈
    /// [0, 1)` at sample time `dt_s`, initially all zero: the window [`Self::new`] makes for
    /// `window_s = (full_taps + fraction)·dt_s`, given by its taps (an exported controller's
    /// window reads back bit for bit).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-positive `dt_s`, a `fraction` outside `[0, 1)`
    /// or more than 10⁸ taps.
    pub fn from_taps(taps: WindowTaps, dt_s: f64) -> Result<Self> {
        let WindowTaps {
            full_taps,
            fraction,
        } = taps;
        crate::error::check_positive("dt_s", dt_s)?;
        if !(0.0..1.0).contains(&fraction) {
            return Err(Error::invalid("fraction", fraction, "in [0, 1)"));
        }
        if full_taps > 100_000_000 {
            return Err(Error::invalid("full_taps", full_taps as f64, "at most 1e8"));
        }
        Ok(Self {
            buf: vec![0.0; taps.ring_len()],
            head: 0,
            full_taps,
            fraction,
            sum: 0.0,
            pushes_since_resum: 0,
            dt_s,
        })
    }

    /// The taps ([`Self::from_taps`] makes the same window from them).
    #[must_use]
    pub fn taps(&self) -> WindowTaps {
        WindowTaps {
            full_taps: self.full_taps,
            fraction: self.fraction,
        }
    }

    /// Number of whole taps `N`.
    #[must_use]
    pub fn full_taps(&self) -> usize {
        self.full_taps
    }

    /// Weight `α ∈ [0, 1)` of the fractional last tap.
    #[must_use]
    pub fn fraction(&self) -> f64 {
        self.fraction
    }

    /// The window length `(N + α)·dt` (s).
    #[must_use]
    pub fn window_s(&self) -> f64 {
        self.taps().window_s(self.dt_s)
    }

    /// The integral over the window of the samples pushed so far (strictly causal: the
    /// sample pushed last is the newest one inside the window).
    #[must_use]
    pub fn value(&self) -> f64 {
        let partial = if self.fraction > 0.0 {
            self.fraction * self.buf[self.head]
        } else {
            0.0
        };
        self.dt_s * (self.sum + partial)
    }

    /// Appends the sample held over the interval that just ended.
    pub fn push(&mut self, v: f64) {
        let len = self.buf.len();
        if len == 0 {
            return;
        }
        if self.full_taps > 0 {
            // The sample that leaves the whole-tap part: the oldest one without a
            // fractional tap, or the N-th newest one (which becomes the fractional tap).
            let leaving = (self.head + len - self.full_taps) % len;
            self.sum += v - self.buf[leaving];
        }
        self.buf[self.head] = v;
        self.head = (self.head + 1) % len;
        self.pushes_since_resum += 1;
        if self.pushes_since_resum >= len {
            self.resum();
        }
    }

    /// Recomputes the running sum exactly from the buffer.
    fn resum(&mut self) {
        let len = self.buf.len();
        let skip = len - self.full_taps;
        // The newest N samples are everything except the `skip` oldest ones.
        self.sum = (skip..len)
            .map(|i| self.buf[(self.head + i) % len])
            .sum::<f64>();
        self.pushes_since_resum = 0;
    }

    /// Clears the window.
    pub fn reset(&mut self) {
        self.buf.iter_mut().for_each(|v| *v = 0.0);
        self.head = 0;
        self.sum = 0.0;
        self.pushes_since_resum = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct evaluation of the window on a history (newest last).
    fn direct(history: &[f64], full: usize, frac: f64, dt: f64) -> f64 {
        let n = history.len();
        let mut s = 0.0;
        for i in 1..=full {
            if i <= n {
                s += history[n - i];
            }
        }
        if frac > 0.0 && full < n {
            s += frac * history[n - full - 1];
        }
        dt * s
    }

    /// A small deterministic generator (no external randomness).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((*state >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn whole_and_fractional_splits() {
        assert_eq!(split_samples(0.2, 1e-3).expect("valid"), (200, 0.0));
        let (n, a) = split_samples(0.2005, 1e-3).expect("valid");
        assert_eq!(n, 200);
        assert!((a - 0.5).abs() < 1e-9);
        assert_eq!(split_samples(0.0, 1e-3).expect("valid"), (0, 0.0));
        assert!(split_samples(0.2, 0.0).is_err());
        assert!(split_samples(-0.1, 1e-3).is_err());
        assert!(split_samples(f64::NAN, 1e-3).is_err());
    }

    #[test]
    fn moving_sum_matches_direct_evaluation() {
        for (window, dt) in [(0.2, 1e-3), (0.2005, 1e-3), (0.0104, 1e-3), (0.0005, 1e-3)] {
            let mut w = MovingWindowIntegral::new(window, dt).expect("valid");
            let mut history = Vec::new();
            let mut seed = 7;
            for _ in 0..1000 {
                let v = lcg(&mut seed);
                w.push(v);
                history.push(v);
                let want = direct(&history, w.full_taps(), w.fraction(), dt);
                assert!((w.value() - want).abs() < 1e-15, "window {window}");
            }
        }
    }

    #[test]
    fn exact_value_of_a_short_window() {
        // T = 3.5 dt: the three newest samples fully, the fourth with weight 1/2.
        let mut w = MovingWindowIntegral::new(0.35, 0.1).expect("valid");
        for v in [1.0, 2.0, 4.0, 8.0, 16.0] {
            w.push(v);
        }
        // 0.1 · (16 + 8 + 4 + 0.5·2)
        assert!((w.value() - 2.9).abs() < 1e-14, "{}", w.value());
        assert!((w.window_s() - 0.35).abs() < 1e-15);
    }

    #[test]
    fn integral_of_constant_is_exact_for_a_full_window() {
        let mut w = MovingWindowIntegral::new(0.2, 1e-3).expect("valid");
        for _ in 0..199 {
            w.push(1.0);
        }
        assert!((w.value() - 0.199).abs() < 1e-15);
        w.push(1.0);
        assert!((w.value() - 0.2).abs() < 1e-15);
        w.push(1.0);
        assert!((w.value() - 0.2).abs() < 1e-15);
    }

    #[test]
    fn no_drift_over_ten_million_steps() {
        // 0.1 is not representable: a naive running sum would random-walk.
        let mut w = MovingWindowIntegral::new(0.2, 1e-3).expect("valid");
        let mut seed = 11;
        for _ in 0..10_000_000 {
            w.push(0.1 + 1e-3 * lcg(&mut seed));
        }
        // A count that is not a multiple of the window: the sum is mid-cycle.
        for _ in 0..237 {
            w.push(0.1);
        }
        let want = (0..200).map(|_| 0.1).sum::<f64>();
        // In units of the sum (≈ 20, ulp 3.6e-15): at most one window of rounding.
        let got = w.value() / 1e-3;
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }

    fn taps(full_taps: usize, fraction: f64) -> WindowTaps {
        WindowTaps {
            full_taps,
            fraction,
        }
    }

    #[test]
    fn the_ring_holds_the_whole_taps_and_one_for_a_fraction() {
        assert_eq!(taps(200, 0.0).ring_len(), 200);
        assert_eq!(taps(200, 0.5).ring_len(), 201);
        assert_eq!(taps(0, 0.0).ring_len(), 0);
        assert_eq!(taps(200, 0.5).window_s(1e-3), 200.5 * 1e-3);
        let w = MovingWindowIntegral::new(0.2005, 1e-3).expect("valid");
        assert_eq!(w.window_s(), w.taps().window_s(1e-3));
    }

    #[test]
    fn a_window_from_its_taps_is_the_same_window() {
        for (window, dt) in [(0.2, 1e-3), (0.2005, 1e-3), (0.0, 1e-3)] {
            let w = MovingWindowIntegral::new(window, dt).expect("valid");
            let v = MovingWindowIntegral::from_taps(w.taps(), dt).expect("valid");
            assert_eq!(w, v);
        }
        assert!(MovingWindowIntegral::from_taps(taps(3, 1.0), 1e-3).is_err());
        assert!(MovingWindowIntegral::from_taps(taps(3, f64::NAN), 1e-3).is_err());
        assert!(MovingWindowIntegral::from_taps(taps(3, 0.5), 0.0).is_err());
    }

    #[test]
    fn reset_clears_the_window() {
        let mut w = MovingWindowIntegral::new(0.01, 1e-3).expect("valid");
        w.push(3.0);
        w.reset();
        assert_eq!(w.value(), 0.0);
        let mut z = MovingWindowIntegral::new(0.0, 1e-3).expect("valid");
        z.push(5.0);
        assert_eq!(z.value(), 0.0);
    }
}
