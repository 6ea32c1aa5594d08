//! Non-parametric estimate: the frequency response at the excited lines, with its noise.
//!
//! ```text
//! Record ─ drop transient periods ─▶ per period p: U_p(k), Y_p(k) (one FFT per period and
//!          signal, rustfft; the excited lines picked out)
//!        ─▶ G_p = Y_p/U_p ─▶ Ĝ = mean_p G_p,  σ̂² = Σ|G_p − Ĝ|² / (P (P−1))
//!        ─▶ σ̂² smoothed over neighbouring lines (noise spectra are smooth)
//! ```
//! With periodic excitation and whole periods there is no leakage, so `Ĝ` is exact up to
//! noise and transients; `σ̂` is the standard error of `Ĝ` (not of a single period).
//! The estimate keeps the sample time: the fit then models the sampled plant exactly
//! (zero-order hold, sampling instants, fractional delay), see [`crate::model`].

use std::f64::consts::PI;

use flexarm_control::PlantModel;
use num_complex::Complex64;

use crate::error::{Error, Result};
use crate::experiment::Record;
use crate::model;
use rustfft::FftPlanner;

/// A measured (or computed) frequency response at discrete lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Frf {
    /// `Some(dt)` for sampled data (ZOH input, output sampled at the same instants);
    /// `None` for a continuous-time response.
    pub dt_s: Option<f64>,
    /// Line frequencies (rad/s), increasing.
    pub freq_rad_s: Vec<f64>,
    /// Response `Y/U` at each line.
    pub response: Vec<Complex64>,
    /// Complex standard error `√E|Ĝ − G|²` of each response value (0 when unknown or
    /// noise-free); the real and imaginary parts each have `std_err/√2`.
    pub std_err: Vec<f64>,
    /// Periods averaged (0 for a computed response).
    pub periods: usize,
}

/// Options of [`estimate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrfOptions {
    /// Half width (in lines) of the moving average applied to `σ̂²`. Default `4`.
    pub noise_smoothing_lines: usize,
}

/// Signal-to-noise ratio of an estimate over its lines: `|Ĝ|/σ̂` in dB (see [`Frf::snr`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Snr {
    /// Lines of the estimate.
    pub lines: usize,
    /// Lines whose periods agreed to the last bit (`σ̂ = 0`), counted as +∞ dB.
    pub exact_lines: usize,
    /// The lowest ratio (dB).
    pub min_db: f64,
    /// The line where it is lowest (rad/s).
    pub min_freq_rad_s: f64,
    /// The median over the lines (dB).
    pub median_db: f64,
    /// The highest ratio (dB).
    pub max_db: f64,
}

impl Default for FrfOptions {
    fn default() -> Self {
        Self {
            noise_smoothing_lines: 4,
        }
    }
}

impl Frf {
    /// The response of `model` at `freq_rad_s`, sampled at `dt_s` (exact ZOH equivalent) or
    /// continuous (`None`), with zero noise: for tests and what-if studies.
    ///
    /// # Errors
    /// An invalid model or frequency list.
    pub fn from_model(model: &PlantModel, freq_rad_s: &[f64], dt_s: Option<f64>) -> Result<Self> {
        let response = model::response(model, freq_rad_s, dt_s)?;
        Ok(Self {
            dt_s,
            freq_rad_s: freq_rad_s.to_vec(),
            response,
            std_err: vec![0.0; freq_rad_s.len()],
            periods: 0,
        })
    }

    /// Number of lines.
    #[must_use]
    pub fn len(&self) -> usize {
        self.freq_rad_s.len()
    }

    /// Whether there are no lines.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.freq_rad_s.is_empty()
    }

    /// `20 log10(|Ĝ|/σ̂)` over the lines: lowest (and where), median, highest. `None` for
    /// an estimate from fewer than two periods (no noise estimate) or with no lines.
    #[must_use]
    pub fn snr(&self) -> Option<Snr> {
        if self.periods < 2 || self.is_empty() {
            return None;
        }
        let db: Vec<f64> = self
            .response
            .iter()
            .zip(&self.std_err)
            .map(|(g, s)| {
                if *s == 0.0 {
                    f64::INFINITY
                } else {
                    20.0 * (g.norm() / s).log10()
                }
            })
            .collect();
        let (min_i, min_db) = db
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let mut sorted = db.clone();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median_db = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        Some(Snr {
            lines: n,
            exact_lines: self.std_err.iter().filter(|s| **s == 0.0).count(),
            min_db,
            min_freq_rad_s: self.freq_rad_s[min_i],
            median_db,
            max_db: sorted[n - 1],
        })
    }

    /// Checks lengths, ordering and finiteness.
    ///
    /// # Errors
    /// [`Error::Inconsistent`], [`Error::NonFinite`] or [`Error::InvalidParameter`].
    pub fn validate(&self) -> Result<()> {
        let n = self.freq_rad_s.len();
        if self.response.len() != n || self.std_err.len() != n {
            return Err(Error::Inconsistent {
                what: format!(
                    "{n} frequencies, {} responses, {} standard errors",
                    self.response.len(),
                    self.std_err.len()
                ),
            });
        }
        if n == 0 {
            return Err(Error::Inconsistent {
                what: "empty frequency response".into(),
            });
        }
        if let Some(dt) = self.dt_s {
            crate::error::check_positive("dt_s", dt)?;
        }
        for (i, w) in self.freq_rad_s.iter().enumerate() {
            let nyq = self.dt_s.map_or(f64::INFINITY, |dt| PI / dt);
            if !(w.is_finite() && *w > 0.0 && *w < nyq) {
                return Err(Error::invalid(
                    format!("freq_rad_s[{i}]"),
                    *w,
                    format!("in (0, {nyq}) (below the Nyquist frequency)"),
                ));
            }
            if i > 0 && *w <= self.freq_rad_s[i - 1] {
                return Err(Error::Inconsistent {
                    what: format!("frequencies not increasing at line {i}"),
                });
            }
        }
        if let Some(i) = self
            .response
            .iter()
            .position(|z| !(z.re.is_finite() && z.im.is_finite()))
        {
            return Err(Error::NonFinite {
                signal: "response".into(),
                index: i,
            });
        }
        if let Some(i) = self
            .std_err
            .iter()
            .position(|s| !(s.is_finite() && *s >= 0.0))
        {
            return Err(Error::NonFinite {
                signal: "std_err".into(),
                index: i,
            });
        }
        Ok(())
    }
}

/// Estimates the frequency response from a periodic record.
///
/// # Errors
/// [`Error::RecordTooShort`] with fewer than two whole periods after the transient;
/// [`Error::ZeroExcitation`] when the input has no energy at a line;
/// [`Error::NonFinite`] / [`Error::Inconsistent`] from the record's validation.
pub fn estimate(record: &Record, options: &FrfOptions) -> Result<Frf> {
    record.validate()?;
    let n = record.period_samples;
    let periods = record.usable_periods();
    if periods < 2 {
        return Err(Error::RecordTooShort {
            samples: record.torque_nm.len(),
            period_samples: n,
            periods,
            needed: 2,
        });
    }
    let lines = record.harmonics.len();
    let mut per_period = vec![Vec::with_capacity(periods); lines];
    let mut u_mean = vec![Complex64::new(0.0, 0.0); lines];
    // One FFT per period and signal: O(N log N) instead of O(lines · N) for per-line DFTs.
    let fft = FftPlanner::<f64>::new().plan_fft_forward(n);
    let mut scratch = vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    let mut ub = vec![Complex64::new(0.0, 0.0); n];
    let mut yb = vec![Complex64::new(0.0, 0.0); n];
    for p in 0..periods {
        let start = (record.transient_periods + p) * n;
        let u = &record.torque_nm[start..start + n];
        let y = &record.rate_rad_s[start..start + n];
        for ((bu, by), (&uu, &yy)) in ub.iter_mut().zip(yb.iter_mut()).zip(u.iter().zip(y)) {
            *bu = Complex64::new(uu, 0.0);
            *by = Complex64::new(yy, 0.0);
        }
        fft.process_with_scratch(&mut ub, &mut scratch);
        fft.process_with_scratch(&mut yb, &mut scratch);
        for (i, &k) in record.harmonics.iter().enumerate() {
            u_mean[i] += ub[k];
            per_period[i].push((ub[k], yb[k]));
        }
    }
    let u_peak = u_mean.iter().fold(0.0f64, |m, z| m.max(z.norm()));
    if u_peak.is_nan() || u_peak <= 0.0 {
        return Err(Error::ZeroExcitation {
            what: "the torque has no energy at any excited line".into(),
        });
    }
    let mut response = Vec::with_capacity(lines);
    let mut var = Vec::with_capacity(lines);
    for (i, data) in per_period.iter().enumerate() {
        if u_mean[i].norm() <= 1e-9 * u_peak {
            return Err(Error::ZeroExcitation {
                what: format!("no torque at line {i} (harmonic {})", record.harmonics[i]),
            });
        }
        let g: Vec<Complex64> = data.iter().map(|(u, y)| y / u).collect();
        let mean = g.iter().sum::<Complex64>() / periods as f64;
        let ss: f64 = g.iter().map(|z| (z - mean).norm_sqr()).sum();
        response.push(mean);
        var.push(ss / (periods as f64 * (periods as f64 - 1.0)));
    }
    let h = options.noise_smoothing_lines;
    let std_err = (0..lines)
        .map(|i| {
            let a = i.saturating_sub(h);
            let b = (i + h).min(lines - 1);
            (var[a..=b].iter().sum::<f64>() / (b - a + 1) as f64).sqrt()
        })
        .collect();
    let w_p = 2.0 * PI / (n as f64 * record.dt_s);
    Ok(Frf {
        dt_s: Some(record.dt_s),
        freq_rad_s: record.harmonics.iter().map(|&k| k as f64 * w_p).collect(),
        response,
        std_err,
        periods,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::Twiddles;

    /// The ratio per line, its lowest line, median and highest; none without a noise estimate.
    #[test]
    fn snr_summarises_the_lines() {
        let mut frf = Frf {
            dt_s: None,
            freq_rad_s: vec![1.0, 2.0, 3.0, 4.0],
            response: vec![Complex64::new(10.0, 0.0); 4],
            std_err: vec![1.0, 0.1, 0.0, 10.0],
            periods: 3,
        };
        let s = frf.snr().expect("three periods");
        assert_eq!(s.lines, 4);
        assert_eq!(s.exact_lines, 1);
        assert!((s.min_db - 0.0).abs() < 1e-12, "{s:?}");
        assert_eq!(s.min_freq_rad_s, 4.0);
        // Sorted: 0, 20, 40, ∞ dB; the median of an even count is the mean of the middle two.
        assert!((s.median_db - 30.0).abs() < 1e-12, "{s:?}");
        assert_eq!(s.max_db, f64::INFINITY);
        frf.periods = 1;
        assert_eq!(frf.snr(), None);
    }

    /// The FFT picks out the same line values as a direct DFT at each line.
    #[test]
    fn fft_lines_match_the_direct_dft() {
        let n = 97; // prime: rustfft's Bluestein/Rader path
        let harmonics = vec![1, 5, 17, 48];
        let u: Vec<f64> = (0..3 * n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
        let y: Vec<f64> = (0..3 * n)
            .map(|i| ((i * 104_729) % 11) as f64 - 5.0)
            .collect();
        let rec = Record::new(1e-3, u.clone(), y.clone(), n, 1, harmonics.clone()).expect("rec");
        let frf = estimate(&rec, &FrfOptions::default()).expect("frf");
        let tw = Twiddles::new(n);
        for (i, &k) in harmonics.iter().enumerate() {
            let mut g = Complex64::new(0.0, 0.0);
            for p in 1..3 {
                let (ur, ui) = tw.dft_line(&u[p * n..(p + 1) * n], k);
                let (yr, yi) = tw.dft_line(&y[p * n..(p + 1) * n], k);
                g += Complex64::new(yr, yi) / Complex64::new(ur, ui);
            }
            g /= 2.0;
            assert!((frf.response[i] - g).norm() < 1e-10 * g.norm(), "line {k}");
        }
    }
}
