//! Periodic excitation signals: a low-crest-factor multisine (and a log chirp).
//!
//! ```text
//! MultisineSpec (dt, period, band, lines, dense bands, amplitude shape, peak torque, seed)
//!     │ validate
//!     ├─ lines: log-spaced harmonics of ω_P = 2π/period  ∪  dense harmonics around resonances
//!     ├─ amplitudes  ∝ (ω/ω_lo)^slope  (slope 1 flattens the integrator's output spectrum),
//!     │              or ∝ 1/|P(jω)| of a prior model (a flat output spectrum)
//!     ├─ phases: seeded random start → clipping iterations that lower the crest factor
//!     │          (each pass: clip, one forward FFT for the line phases, one inverse FFT)
//!     └─ one period, scaled so that max |u| = peak_torque_nm
//!
//! Multisine::new(spec)     designs it                      O(iterations · N log N)
//! Multisine::shared(spec)  the process-wide shared design  Arc, designed once per spec
//! ```
//! Every line is an exact harmonic of the period, so an integer number of periods has no
//! leakage. There is no DC line: each period has zero mean, which keeps the rate of the
//! integrating plant bounded in open loop. The record is `transient_periods` (discarded by
//! the estimator) followed by `periods` measured periods.
//!
//! Because every line is a harmonic `k` of the `N`-sample period, the lines are exactly the
//! bins `k` of an `N`-point DFT, and synthesis and analysis use an FFT of any length `N`
//! (not only powers of two). The result equals the original direct sums of sines to
//! rounding; that path is kept ([`Multisine::new_direct_sum`], hidden) as the reference of
//! the tests and benchmarks. A sweep whose points share an excitation spec should use
//! [`Multisine::shared`], which designs each spec once per process.

use std::f64::consts::PI;
use std::sync::Arc;

use flexarm_control::SplitMix64;

use crate::error::{Error, Result, check_positive};

mod cache;
mod synth;

pub use cache::SHARED_CAPACITY;
#[cfg(test)]
pub(crate) use synth::Twiddles;
use synth::{DirectSum, FftSynth, Synth, crest_factor, crest_passes, peak};

/// Extra lines around an expected resonance or anti-resonance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseBand {
    /// Centre frequency (rad/s).
    pub center_rad_s: f64,
    /// Half width relative to the centre (e.g. `0.2` for ±20 %).
    pub half_width_rel: f64,
    /// Number of lines spread evenly over the band (all harmonics if there are fewer).
    pub n_lines: usize,
}

/// What the multisine should look like.
#[derive(Debug, Clone, PartialEq)]
pub struct MultisineSpec {
    /// Sample time (s). Default `1e-3`.
    pub dt_s: f64,
    /// Period (s); rounded to a whole number of samples. Default `10.0`.
    pub period_s: f64,
    /// Lowest excited frequency (rad/s). Default `1.0`.
    pub band_lo_rad_s: f64,
    /// Highest excited frequency (rad/s), below the Nyquist frequency `π/dt`. Default `400`.
    pub band_hi_rad_s: f64,
    /// Number of log-spaced lines over the band (duplicates after rounding to harmonics are
    /// merged). Default `120`.
    pub n_lines: usize,
    /// Extra lines around expected resonances. Default: none.
    pub dense: Vec<DenseBand>,
    /// Line amplitude ∝ `(ω/band_lo)^amplitude_slope`. Default `1.0`.
    pub amplitude_slope: f64,
    /// A prior model whose output spectrum the excitation flattens: line amplitudes
    /// ∝ `1/|P(jω)|` instead of the slope (every line then has the same output amplitude, so
    /// the same signal-to-noise ratio; notches get more torque, resonances less). Default
    /// `None`.
    pub flatten_output_of: Option<flexarm_control::PlantModel>,
    /// Peak of the torque signal (N·m), the torque limit. Default `1.0`.
    pub peak_torque_nm: f64,
    /// Measured periods (at least 2, for the noise estimate). Default `5`.
    pub periods: usize,
    /// Leading periods discarded as transient. Default `1`.
    pub transient_periods: usize,
    /// Seed of the random phase start. Default `1`.
    pub seed: u64,
    /// Crest-factor (clipping) iterations. Default `40`.
    pub crest_iterations: usize,
}

impl Default for MultisineSpec {
    fn default() -> Self {
        Self {
            dt_s: 1e-3,
            period_s: 10.0,
            band_lo_rad_s: 1.0,
            band_hi_rad_s: 400.0,
            n_lines: 120,
            dense: Vec::new(),
            amplitude_slope: 1.0,
            flatten_output_of: None,
            peak_torque_nm: 1.0,
            periods: 5,
            transient_periods: 1,
            seed: 1,
            crest_iterations: 40,
        }
    }
}

/// A designed multisine: its lines and one period of samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Multisine {
    spec: MultisineSpec,
    period_samples: usize,
    harmonics: Vec<usize>,
    amplitudes_nm: Vec<f64>,
    phases_rad: Vec<f64>,
    period: Vec<f64>,
}

impl MultisineSpec {
    /// Checks the spec.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field: non-positive times, a band that is empty,
    /// below the period's fundamental or at/above the Nyquist frequency, fewer than two
    /// measured periods, a non-positive torque, a dense band outside the band.
    pub fn validate(&self) -> Result<()> {
        check_positive("dt_s", self.dt_s)?;
        check_positive("period_s", self.period_s)?;
        check_positive("peak_torque_nm", self.peak_torque_nm)?;
        let n = (self.period_s / self.dt_s).round();
        if n < 4.0 {
            return Err(Error::invalid(
                "period_s",
                self.period_s,
                format!(">= 4 samples of dt_s = {}", self.dt_s),
            ));
        }
        let w_p = 2.0 * PI / (n * self.dt_s);
        let nyquist = PI / self.dt_s;
        if !(self.band_lo_rad_s.is_finite() && self.band_lo_rad_s >= w_p * (1.0 - 1e-9)) {
            return Err(Error::invalid(
                "band_lo_rad_s",
                self.band_lo_rad_s,
                format!(">= the period's fundamental {w_p} rad/s"),
            ));
        }
        if !(self.band_hi_rad_s.is_finite()
            && self.band_hi_rad_s > self.band_lo_rad_s
            && self.band_hi_rad_s < nyquist)
        {
            return Err(Error::invalid(
                "band_hi_rad_s",
                self.band_hi_rad_s,
                format!(
                    "in ({}, {nyquist}) (above band_lo_rad_s, below the Nyquist frequency π/dt)",
                    self.band_lo_rad_s
                ),
            ));
        }
        if self.n_lines == 0 {
            return Err(Error::invalid("n_lines", 0.0, ">= 1"));
        }
        if !self.amplitude_slope.is_finite() {
            return Err(Error::invalid(
                "amplitude_slope",
                self.amplitude_slope,
                "finite",
            ));
        }
        if let Some(m) = &self.flatten_output_of {
            m.validate()?;
        }
        if self.periods < 2 {
            return Err(Error::invalid(
                "periods",
                self.periods as f64,
                ">= 2 (the noise estimate needs two periods)",
            ));
        }
        for (i, d) in self.dense.iter().enumerate() {
            if !(d.center_rad_s.is_finite()
                && d.center_rad_s >= self.band_lo_rad_s
                && d.center_rad_s <= self.band_hi_rad_s)
            {
                return Err(Error::invalid(
                    format!("dense[{i}].center_rad_s"),
                    d.center_rad_s,
                    format!(
                        "in [{}, {}] (inside the band)",
                        self.band_lo_rad_s, self.band_hi_rad_s
                    ),
                ));
            }
            if !(d.half_width_rel.is_finite() && d.half_width_rel > 0.0 && d.half_width_rel < 1.0) {
                return Err(Error::invalid(
                    format!("dense[{i}].half_width_rel"),
                    d.half_width_rel,
                    "in (0, 1)",
                ));
            }
        }
        Ok(())
    }
}

impl Multisine {
    /// Designs the multisine (FFT synthesis, O(N log N) per crest-factor pass).
    ///
    /// A sweep that designs the same spec for many points should call
    /// [`Multisine::shared`] instead.
    ///
    /// # Errors
    /// Whatever [`MultisineSpec::validate`] reports; [`Error::ZeroExcitation`] if the
    /// period has no energy.
    pub fn new(spec: MultisineSpec) -> Result<Self> {
        Self::design(spec, FftSynth::new)
    }

    /// The design of `spec` shared by the whole process: every call with a bit-identical
    /// spec (the sample time included) returns the same `Arc`, designed on the first call.
    /// Thread-safe; concurrent first calls for one spec design it once. The result is the
    /// value [`Multisine::new`] returns (the design is deterministic). The cache keeps the
    /// [`SHARED_CAPACITY`] most recently used designs.
    ///
    /// # Errors
    /// As [`Multisine::new`]; an invalid spec is rejected before the cache is consulted and
    /// a failed design is not cached.
    pub fn shared(spec: MultisineSpec) -> Result<Arc<Self>> {
        spec.validate()?;
        cache::SHARED.get_or_design(spec, Self::new)
    }

    /// The same design with the original O(L·N) direct sums of sines per crest-factor pass
    /// (L lines, N samples per period): the reference the FFT path is tested and
    /// benchmarked against. Not part of the stable API.
    ///
    /// # Errors
    /// As [`Multisine::new`].
    #[doc(hidden)]
    pub fn new_direct_sum(spec: MultisineSpec) -> Result<Self> {
        Self::design(spec, DirectSum::new)
    }

    fn design<S: Synth>(spec: MultisineSpec, synth: impl FnOnce(usize) -> S) -> Result<Self> {
        let lines = Lines::new(&spec)?;
        let n = lines.period_samples;
        let (phases, x) = crest_passes(
            &mut synth(n),
            n,
            &lines.harmonics,
            &lines.amplitudes,
            lines.start_phases,
            spec.crest_iterations,
        );
        let peak = peak(&x);
        if peak.is_nan() || peak <= 0.0 {
            return Err(Error::ZeroExcitation {
                what: "the multisine has no energy".into(),
            });
        }
        let scale = spec.peak_torque_nm / peak;
        let period: Vec<f64> = x.iter().map(|v| v * scale).collect();
        let amplitudes_nm = lines.amplitudes.iter().map(|a| a * scale).collect();
        Ok(Self {
            spec,
            period_samples: n,
            harmonics: lines.harmonics,
            amplitudes_nm,
            phases_rad: phases,
            period,
        })
    }

    /// The spec it was designed from.
    #[must_use]
    pub fn spec(&self) -> &MultisineSpec {
        &self.spec
    }

    /// Sample time (s).
    #[must_use]
    pub fn dt_s(&self) -> f64 {
        self.spec.dt_s
    }

    /// Samples per period.
    #[must_use]
    pub fn period_samples(&self) -> usize {
        self.period_samples
    }

    /// Harmonic indices of the excited lines (line frequency = index · 2π/(N·dt)).
    #[must_use]
    pub fn harmonics(&self) -> &[usize] {
        &self.harmonics
    }

    /// Excited frequencies (rad/s).
    #[must_use]
    pub fn freq_rad_s(&self) -> Vec<f64> {
        let w_p = 2.0 * PI / (self.period_samples as f64 * self.spec.dt_s);
        self.harmonics.iter().map(|&k| k as f64 * w_p).collect()
    }

    /// Line amplitudes (N·m).
    #[must_use]
    pub fn amplitudes_nm(&self) -> &[f64] {
        &self.amplitudes_nm
    }

    /// Line phases (rad), `u = Σ A cos(ω t + φ)`.
    #[must_use]
    pub fn phases_rad(&self) -> &[f64] {
        &self.phases_rad
    }

    /// One period of torque samples (N·m).
    #[must_use]
    pub fn period(&self) -> &[f64] {
        &self.period
    }

    /// Crest factor `max|u| / rms(u)`.
    #[must_use]
    pub fn crest_factor(&self) -> f64 {
        crest_factor(&self.period)
    }

    /// Samples in the whole record: `(transient_periods + periods) · N`.
    #[must_use]
    pub fn total_samples(&self) -> usize {
        (self.spec.transient_periods + self.spec.periods) * self.period_samples
    }

    /// The whole record of torque commands (N·m).
    #[must_use]
    pub fn signal(&self) -> Vec<f64> {
        let total = self.total_samples();
        self.period.iter().copied().cycle().take(total).collect()
    }
}

/// The line layout of a spec before the crest-factor passes: harmonics, relative
/// amplitudes and the seeded random start phases.
pub(crate) struct Lines {
    pub(crate) period_samples: usize,
    pub(crate) harmonics: Vec<usize>,
    pub(crate) amplitudes: Vec<f64>,
    pub(crate) start_phases: Vec<f64>,
}

impl Lines {
    pub(crate) fn new(spec: &MultisineSpec) -> Result<Self> {
        spec.validate()?;
        let n = (spec.period_s / spec.dt_s).round() as usize;
        let w_p = 2.0 * PI / (n as f64 * spec.dt_s);
        let k_lo = ((spec.band_lo_rad_s / w_p) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
        let k_hi = ((spec.band_hi_rad_s / w_p) * (1.0 + 1e-12)).floor() as usize;
        let k_hi = k_hi.min((n - 1) / 2);
        if k_hi < k_lo {
            return Err(Error::invalid(
                "band_hi_rad_s",
                spec.band_hi_rad_s,
                format!("wide enough to hold a harmonic of {w_p} rad/s"),
            ));
        }
        let mut harmonics = Vec::new();
        let count = spec.n_lines;
        let (l0, l1) = ((k_lo as f64).ln(), (k_hi as f64).ln());
        for i in 0..count {
            let t = if count == 1 {
                0.0
            } else {
                i as f64 / (count - 1) as f64
            };
            harmonics.push((l0 + t * (l1 - l0)).exp().round() as usize);
        }
        for d in &spec.dense {
            let a = ((d.center_rad_s * (1.0 - d.half_width_rel) / w_p).ceil() as usize).max(k_lo);
            let b = ((d.center_rad_s * (1.0 + d.half_width_rel) / w_p).floor() as usize).min(k_hi);
            if b < a || d.n_lines == 0 {
                continue;
            }
            let span = b - a;
            let m = d.n_lines.min(span + 1);
            for i in 0..m {
                let t = if m == 1 {
                    0.5
                } else {
                    i as f64 / (m - 1) as f64
                };
                harmonics.push(a + (t * span as f64).round() as usize);
            }
        }
        harmonics.retain(|&k| (k_lo..=k_hi).contains(&k));
        harmonics.sort_unstable();
        harmonics.dedup();

        let amplitudes: Vec<f64> = harmonics
            .iter()
            .map(|&k| {
                let w = k as f64 * w_p;
                match &spec.flatten_output_of {
                    Some(m) => 1.0 / m.freq_response(w).norm().max(1e-300),
                    None => (w / spec.band_lo_rad_s).powf(spec.amplitude_slope),
                }
            })
            .collect();
        let mut rng = SplitMix64::new(spec.seed);
        let phases: Vec<f64> = harmonics
            .iter()
            .map(|_| 2.0 * PI * rng.next_f64())
            .collect();

        Ok(Self {
            period_samples: n,
            harmonics,
            amplitudes,
            start_phases: phases,
        })
    }
}

/// The crest-factor passes of a spec alone (line layout done once), for the benchmarks.
/// Not part of the stable API.
#[doc(hidden)]
pub struct CrestPasses {
    lines: Lines,
    iterations: usize,
}

impl CrestPasses {
    /// Lays out the lines of `spec`.
    ///
    /// # Errors
    /// As [`Multisine::new`].
    pub fn new(spec: &MultisineSpec) -> Result<Self> {
        Ok(Self {
            lines: Lines::new(spec)?,
            iterations: spec.crest_iterations,
        })
    }

    /// Runs the passes with FFT synthesis (planning included); returns the unscaled period.
    #[must_use]
    pub fn run_fft(&self) -> Vec<f64> {
        self.run(FftSynth::new(self.lines.period_samples))
    }

    /// Runs the passes with direct sums (table included); returns the unscaled period.
    #[must_use]
    pub fn run_direct_sum(&self) -> Vec<f64> {
        self.run(DirectSum::new(self.lines.period_samples))
    }

    fn run<S: Synth>(&self, mut synth: S) -> Vec<f64> {
        let l = &self.lines;
        crest_passes(
            &mut synth,
            l.period_samples,
            &l.harmonics,
            &l.amplitudes,
            l.start_phases.clone(),
            self.iterations,
        )
        .1
    }
}

/// One period of a zero-mean logarithmic chirp from `lo_rad_s` to `hi_rad_s` (an
/// alternative excitation; its energy is spread over all harmonics, not concentrated on
/// chosen lines).
///
/// # Errors
/// [`Error::InvalidParameter`] for non-positive times or amplitude, or a band that is empty
/// or reaches the Nyquist frequency.
pub fn log_chirp(
    dt_s: f64,
    period_s: f64,
    lo_rad_s: f64,
    hi_rad_s: f64,
    amplitude_nm: f64,
) -> Result<Vec<f64>> {
    check_positive("dt_s", dt_s)?;
    check_positive("period_s", period_s)?;
    check_positive("lo_rad_s", lo_rad_s)?;
    check_positive("amplitude_nm", amplitude_nm)?;
    let nyquist = PI / dt_s;
    if !(hi_rad_s.is_finite() && hi_rad_s > lo_rad_s && hi_rad_s < nyquist) {
        return Err(Error::invalid(
            "hi_rad_s",
            hi_rad_s,
            format!("in ({lo_rad_s}, {nyquist}) (below the Nyquist frequency)"),
        ));
    }
    let n = (period_s / dt_s).round() as usize;
    let r = (hi_rad_s / lo_rad_s).ln() / period_s;
    let mut x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 * dt_s;
            amplitude_nm * (lo_rad_s * ((r * t).exp() - 1.0) / r).sin()
        })
        .collect();
    let mean = x.iter().sum::<f64>() / n.max(1) as f64;
    x.iter_mut().for_each(|v| *v -= mean);
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_harmonics_inside_the_band_with_dense_bands() {
        let spec = MultisineSpec {
            dense: vec![DenseBand {
                center_rad_s: 120.0,
                half_width_rel: 0.1,
                n_lines: 30,
            }],
            ..MultisineSpec::default()
        };
        let ms = Multisine::new(spec).expect("valid");
        let w = ms.freq_rad_s();
        assert!(w.windows(2).all(|p| p[1] > p[0]));
        assert!(w[0] >= 1.0 - 1e-9 && *w.last().expect("lines") <= 400.0 + 1e-9);
        let near = w.iter().filter(|&&x| (108.0..=132.0).contains(&x)).count();
        assert!(near >= 30, "{near} lines near 120 rad/s");
    }

    #[test]
    fn period_is_zero_mean_peak_limited_and_low_crest() {
        let ms = Multisine::new(MultisineSpec::default()).expect("valid");
        let p = ms.period();
        let mean = p.iter().sum::<f64>() / p.len() as f64;
        assert!(mean.abs() < 1e-12, "mean {mean}");
        let peak = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((peak - 1.0).abs() < 1e-12);
        let raw = Multisine::new(MultisineSpec {
            crest_iterations: 0,
            ..MultisineSpec::default()
        })
        .expect("valid");
        assert!(
            ms.crest_factor() < 0.95 * raw.crest_factor() && ms.crest_factor() < 3.5,
            "crest factor {} (random phases: {})",
            ms.crest_factor(),
            raw.crest_factor()
        );
    }

    #[test]
    fn line_amplitudes_and_phases_reproduce_the_period() {
        let ms = Multisine::new(MultisineSpec {
            n_lines: 20,
            crest_iterations: 3,
            ..MultisineSpec::default()
        })
        .expect("valid");
        let n = ms.period_samples();
        let tw = Twiddles::new(n);
        for ((&k, &a), &ph) in ms
            .harmonics()
            .iter()
            .zip(ms.amplitudes_nm())
            .zip(ms.phases_rad())
        {
            let (re, im) = tw.dft_line(ms.period(), k);
            let z = num_complex::Complex64::new(re, im) * (2.0 / n as f64);
            assert!((z.norm() - a).abs() < 1e-9 * a.max(1e-12));
            assert!((z.arg() - ph).sin().abs() < 1e-9);
        }
    }

    #[test]
    fn deterministic_for_a_seed() {
        let a = Multisine::new(MultisineSpec::default()).expect("valid");
        let b = Multisine::new(MultisineSpec::default()).expect("valid");
        assert_eq!(a.period(), b.period());
        let c = Multisine::new(MultisineSpec {
            seed: 2,
            ..MultisineSpec::default()
        })
        .expect("valid");
        assert_ne!(a.period(), c.period());
    }

    #[test]
    fn band_above_nyquist_and_short_records_are_errors() {
        let e = Multisine::new(MultisineSpec {
            band_hi_rad_s: 4000.0,
            ..MultisineSpec::default()
        })
        .expect_err("above Nyquist");
        assert!(e.to_string().contains("band_hi_rad_s"), "{e}");
        assert!(
            Multisine::new(MultisineSpec {
                periods: 1,
                ..MultisineSpec::default()
            })
            .is_err()
        );
        assert!(
            Multisine::new(MultisineSpec {
                band_lo_rad_s: 0.1,
                ..MultisineSpec::default()
            })
            .is_err()
        );
    }

    #[test]
    fn fft_design_equals_the_direct_sum_design() {
        let specs = [
            MultisineSpec::default(),
            MultisineSpec {
                dense: vec![
                    DenseBand {
                        center_rad_s: 95.0,
                        half_width_rel: 0.25,
                        n_lines: 40,
                    },
                    DenseBand {
                        center_rad_s: 120.0,
                        half_width_rel: 0.15,
                        n_lines: 40,
                    },
                ],
                ..MultisineSpec::default()
            },
            // N = 10007 samples, a prime period length.
            MultisineSpec {
                period_s: 10.007,
                n_lines: 60,
                ..MultisineSpec::default()
            },
        ];
        for spec in specs {
            let f = Multisine::new(spec.clone()).expect("valid");
            let d = Multisine::new_direct_sum(spec).expect("valid");
            assert_eq!(f.harmonics(), d.harmonics());
            let err = f
                .period()
                .iter()
                .zip(d.period())
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            println!("N = {}: max |fft − direct| = {err:e}", f.period_samples());
            // Both are scaled to max |u| = 1 N·m, so this is relative to the peak.
            assert!(err < 1e-9, "N = {}: max error {err}", f.period_samples());
            for (x, y) in f.amplitudes_nm().iter().zip(d.amplitudes_nm()) {
                assert!((x - y).abs() < 1e-9 * y);
            }
            for (x, y) in f.phases_rad().iter().zip(d.phases_rad()) {
                assert!((x - y).sin().abs() < 1e-9);
            }
        }
    }

    #[test]
    fn crest_pass_hook_matches_the_design() {
        let spec = MultisineSpec {
            n_lines: 40,
            crest_iterations: 8,
            ..MultisineSpec::default()
        };
        let passes = CrestPasses::new(&spec).expect("valid");
        let (f, d) = (passes.run_fft(), passes.run_direct_sum());
        let ms = Multisine::new(spec).expect("valid");
        let scale = ms.period()[0] / f[0];
        let err = f
            .iter()
            .zip(ms.period())
            .fold(0.0f64, |m, (x, y)| m.max((x * scale - y).abs()));
        assert!(err < 1e-12, "{err}");
        let peak = peak(&d);
        assert!(f.iter().zip(&d).all(|(x, y)| (x - y).abs() < 1e-9 * peak));
    }

    #[test]
    fn chirp_is_zero_mean_and_checks_nyquist() {
        let c = log_chirp(1e-3, 10.0, 1.0, 300.0, 0.5).expect("valid");
        assert_eq!(c.len(), 10_000);
        assert!(c.iter().sum::<f64>().abs() < 1e-9);
        assert!(log_chirp(1e-3, 10.0, 1.0, 3200.0, 0.5).is_err());
    }
}
