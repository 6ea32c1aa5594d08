//! The frequency response of a measured record: periodic (lines averaged over periods) or
//! H1 (windowed, overlapped spectra), on `Δy` so that the integrator's ramps and random walk
//! drop out; see [`super`] for the pipeline and the messy cases.

use std::f64::consts::PI;
use std::ops::Range;

use flexarm_control::PlantModel;
use num_complex::Complex64;
use rustfft::FftPlanner;

use super::MeasuredRecord;
use crate::error::{Error, Result};
use crate::frf::Frf;

/// Options of [`estimate_record`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateOptions {
    /// `Some(false)` forces the H1 estimate on a periodic record; `Some(true)` refuses a
    /// record whose torque is not periodic; `None` (default) decides from the torque.
    pub periodic: Option<bool>,
    /// H1 window length (samples, a power of two ≥ 256); `None` (default): the longest
    /// power of two that gives at least `2·MIN_WINDOWS − 1` overlapping windows ([`MIN_WINDOWS`]
    pub window_samples: Option<usize>,
    /// Half width (lines) of the moving average of the noise estimate. Default `4`.
    pub noise_smoothing_lines: usize,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        Self {
            periodic: None,
            window_samples: None,
            noise_smoothing_lines: 4,
        }
    }
}

/// Which estimator ran, with its layout.
#[derive(Debug, Clone, PartialEq)]
pub enum Estimator {
    /// The torque repeats with a period: lines averaged over the clean periods.
    Periodic {
        /// Samples per period.
        period_samples: usize,
        /// Periods averaged (the first, transient one and those touching missing samples
        /// left out).
        periods_used: usize,
        /// Periods left out because they touch missing samples.
        periods_skipped: usize,
    },
    /// Any other broadband torque: Hann windows, 50 % overlap, `S_yu/S_uu`.
    H1 {
        /// Window length (samples).
        window_samples: usize,
        /// Windows averaged.
        windows_used: usize,
        /// Windows left out because they touch missing samples.
        windows_skipped: usize,
        /// The window's leakage factor the response was divided by (see
        /// [`h1_delay_factor`]; 1 until [`DataFrf::correct_for_delay`]).
        delay_factor: f64,
    },
}

impl Estimator {
    /// `periodic` or `h1`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Periodic { .. } => "periodic",
            Self::H1 { .. } => "h1",
        }
    }
}

/// A measured record's frequency response and what produced it.
#[derive(Debug, Clone, PartialEq)]
pub struct DataFrf {
    /// The estimate (sampled: `dt_s` is the record's).
    pub frf: Frf,
    /// Which estimator ran.
    pub estimator: Estimator,
    /// Coherence `γ²` per line (`|Σ Y U*|² / (Σ|U|² Σ|Y|²)` over periods or windows).
    pub coherence: Vec<f64>,
    /// What the estimate did with the record, in words (offset, drift, left-out periods).
    pub notes: Vec<String>,
}

/// H1 bins within this relative width of the first are pooled into one line.
pub const GROUP_REL_WIDTH: f64 = 0.005;

/// Fewest windows the H1 estimate averages.
pub const MIN_WINDOWS: usize = 8;

/// Longest automatic H1 window.
pub const MAX_AUTO_WINDOW: usize = 1 << 16;

/// The torque is periodic when its normalised autocorrelation reaches this at the period.
pub const PERIODIC_CORRELATION: f64 = 0.999;

/// ... and the samples one period apart differ by at most this, relative to the rms.
pub const PERIODIC_REL_DIFF: f64 = 1e-3;

/// The H1 response of a delay of `delay_samples` through windows of `window_samples`:
/// `Σ w[n] w[n+m] / Σ w[n]²` (Hann), the factor by which the windowed cross-spectrum of a
/// white input underestimates the gain. Dividing by it is the estimate's one correction.
#[must_use]
pub fn h1_delay_factor(window_samples: usize, delay_samples: f64) -> f64 {
    let n = window_samples;
    let w = |i: f64| {
        if (0.0..n as f64).contains(&i) {
            (PI * i / n as f64).sin().powi(2)
        } else {
            0.0
        }
    };
    let m = delay_samples.max(0.0);
    let (m0, frac) = (m.floor(), m - m.floor());
    let mut num = 0.0;
    let mut den = 0.0;
    for i in 0..n {
        let x = i as f64;
        num += w(x) * ((1.0 - frac) * w(x + m0) + frac * w(x + m0 + 1.0));
        den += w(x) * w(x);
    }
    num / den
}

impl DataFrf {
    /// Divides an H1 estimate by [`h1_delay_factor`] of `delay_s` (a no-op for a periodic
    /// one, which has no leakage); replaces an earlier correction.
    pub fn correct_for_delay(&mut self, delay_s: f64) {
        if let Estimator::H1 {
            window_samples,
            delay_factor,
            ..
        } = &mut self.estimator
        {
            let dt = self.frf.dt_s.unwrap_or(1.0);
            let f = h1_delay_factor(*window_samples, delay_s / dt);
            if f.is_finite() && f > 0.0 {
                let change = *delay_factor / f;
                for (g, s) in self.frf.response.iter_mut().zip(&mut self.frf.std_err) {
                    *g *= change;
                    *s *= change;
                }
                *delay_factor = f;
            }
        }
    }

    /// Refuses a model whose sharpest factors the estimate does not resolve: every pole and
    /// zero pair with `ζ < 0.5` needs two lines in its half-power band `ω(1 ± ζ)`.
    ///
    /// # Errors
    /// [`Error::BadRecord`] naming the factor, the lines it got and the record it needs.
    pub fn check_resolution(&self, model: &PlantModel) -> Result<()> {
        let mut factors = vec![("the drive pair".to_owned(), model.motor)];
        for (k, m) in model.modes.iter().enumerate() {
            factors.push((format!("mode {} (zeros)", k + 1), m.antiresonance()));
            factors.push((format!("mode {} (poles)", k + 1), m.resonance()));
        }
        let w = &self.frf.freq_rad_s;
        for (name, p) in factors {
            if p.damping >= 0.5 {
                continue;
            }
            let (lo, hi) = (
                p.freq_rad_s * (1.0 - p.damping),
                p.freq_rad_s * (1.0 + p.damping),
            );
            let lines = w.iter().filter(|&&x| (lo..=hi).contains(&x)).count();
            if lines < 2 {
                let spacing = self.line_spacing_rad_s();
                let need = match self.estimator {
                    Estimator::Periodic { .. } => format!(
                        "a period of at least {:.1} s (lines {:.3} rad/s apart)",
                        2.0 * PI / (p.damping * p.freq_rad_s),
                        p.damping * p.freq_rad_s
                    ),
                    Estimator::H1 { .. } => {
                        let win = 4.0 * PI / (p.damping * p.freq_rad_s);
                        format!(
                            "windows of at least {win:.1} s, so a record of at least {:.0} s",
                            win * (MIN_WINDOWS as f64 + 1.0) / 2.0
                        )
                    }
                };
                return Err(Error::record(
                    None,
                    format!(
                        "the record is too short for {name} at {:.3} rad/s, ζ {:.4}: its \
                         half-power band {:.3}–{:.3} rad/s holds {lines} line(s) of the \
                         estimate, {spacing:.3} rad/s apart; at least 2 are needed: {need}",
                        p.freq_rad_s, p.damping, lo, hi
                    ),
                ));
            }
        }
        Ok(())
    }

    fn line_spacing_rad_s(&self) -> f64 {
        let dt = self.frf.dt_s.unwrap_or(1.0);
        match self.estimator {
            Estimator::Periodic { period_samples, .. } => 2.0 * PI / (period_samples as f64 * dt),
            Estimator::H1 { window_samples, .. } => 4.0 * PI / (window_samples as f64 * dt),
        }
    }
}

/// The frequency response of `record` (consumed: its rate becomes `Δy` in place, so a
/// 10-million-sample record needs no third column).
///
/// # Errors
/// [`Error::BadRecord`]: a clipped segment (with its lines), a record too short for the
/// periods or windows, a torque without excitation, a periodic torque asked for that is
/// not periodic.
pub fn estimate_record(mut record: MeasuredRecord, options: &EstimateOptions) -> Result<DataFrf> {
    let n = record.len();
    if n < 64 {
        return Err(Error::record(
            None,
            format!("the record has {n} samples: at least 64 are needed"),
        ));
    }
    super::clip::check_clipping(&record, true)?;
    super::clip::check_clipping(&record, false)?;
    // Δy in place; sample 0 and the sample after each missing run have no Δy.
    let y = &mut record.rate_rad_s;
    for k in (1..n).rev() {
        y[k] -= y[k - 1];
    }
    y[0] = 0.0;
    let mut bad: Vec<Range<usize>> = Vec::with_capacity(record.missing.len() + 1);
    bad.push(0..1);
    for m in &record.missing {
        let r = m.start..(m.end + 1).min(n);
        match bad.last_mut() {
            Some(last) if r.start <= last.end => last.end = last.end.max(r.end),
            _ => bad.push(r),
        }
    }
    let sig = Signals {
        u: &record.torque_nm,
        dy: &record.rate_rad_s,
        bad: &bad,
        dt_s: record.dt_s,
    };
    let mut notes = Vec::new();
    let period = match options.periodic {
        Some(false) => None,
        _ => sig.period(),
    };
    if options.periodic == Some(true) && period.is_none() {
        return Err(Error::record(
            None,
            "the torque does not repeat with a period (normalised autocorrelation below \
             0.999, or samples one period apart differ by more than 1e-3 of the rms): use \
             the H1 estimate",
        ));
    }
    let mut out = match period {
        Some(p) => sig.periodic(p, options, &mut notes)?,
        None => sig.h1(options, &mut notes)?,
    };
    let mut all = std::mem::take(&mut record.notes);
    all.append(&mut notes);
    out.notes = all;
    Ok(out)
}

/// The record's signals for the estimators.
struct Signals<'a> {
    u: &'a [f64],
    dy: &'a [f64],
    bad: &'a [Range<usize>],
    dt_s: f64,
}

impl Signals<'_> {
    fn touches(&self, r: &Range<usize>) -> bool {
        let i = self.bad.partition_point(|m| m.end <= r.start);
        self.bad
            .get(i)
            .is_some_and(|m| m.start < r.end && r.start < m.end)
    }

    /// The longest stretch without bad samples.
    fn longest_clean(&self) -> Range<usize> {
        let mut best = 0..0;
        let mut start = 0;
        for b in self
            .bad
            .iter()
            .chain(std::iter::once(&(self.u.len()..self.u.len())))
        {
            if b.start > start && b.start - start > best.len() {
                best = start..b.start;
            }
            start = start.max(b.end);
        }
        best
    }

    /// The torque's period (samples), if it repeats.
    fn period(&self) -> Option<usize> {
        let clean = self.longest_clean();
        // At most 2²⁰ samples: the zero-padded FFT is 32 MB.
        let w = clean.len().min(1 << 20);
        if w < 32 {
            return None;
        }
        let x = &self.u[clean.start..clean.start + w];
        let mean = x.iter().sum::<f64>() / w as f64;
        let m = (2 * w).next_power_of_two();
        let mut buf: Vec<Complex64> = (0..m)
            .map(|i| Complex64::new(if i < w { x[i] - mean } else { 0.0 }, 0.0))
            .collect();
        let mut planner = FftPlanner::<f64>::new();
        planner.plan_fft_forward(m).process(&mut buf);
        for z in &mut buf {
            *z = Complex64::new(z.norm_sqr(), 0.0);
        }
        planner.plan_fft_inverse(m).process(&mut buf);
        let mut prefix = Vec::with_capacity(w + 1);
        prefix.push(0.0);
        for v in x {
            let last = prefix.last().copied().unwrap_or(0.0);
            prefix.push(last + (v - mean) * (v - mean));
        }
        let r = |lag: usize| {
            let e0 = prefix[w - lag];
            let e1 = prefix[w] - prefix[lag];
            let den = (e0 * e1).sqrt();
            if den > 0.0 {
                buf[lag].re / m as f64 / den
            } else {
                0.0
            }
        };
        let lag = (8..=2 * w / 3).find(|&l| {
            let v = r(l);
            v >= PERIODIC_CORRELATION && v >= r(l - 1) && v >= r(l + 1)
        })?;
        // Checked over the whole record, sample by sample.
        let (mut diff, mut energy) = (0.0, 0.0);
        for k in 0..self.u.len() - lag {
            if self.touches(&(k..k + 1)) || self.touches(&(k + lag..k + lag + 1)) {
                continue;
            }
            diff += (self.u[k + lag] - self.u[k]).powi(2);
            energy += (self.u[k] - mean).powi(2);
        }
        (energy > 0.0 && diff <= PERIODIC_REL_DIFF.powi(2) * energy).then_some(lag)
    }

    fn periodic(
        &self,
        n: usize,
        options: &EstimateOptions,
        notes: &mut Vec<String>,
    ) -> Result<DataFrf> {
        let total = self.u.len() / n;
        let clean: Vec<usize> = (1..total)
            .filter(|&p| !self.touches(&(p * n..(p + 1) * n)))
            .collect();
        let skipped = total.saturating_sub(1) - clean.len();
        if clean.len() < 2 {
            return Err(Error::record(
                None,
                format!(
                    "the torque repeats every {n} samples ({:.3} s), but the record holds {} \
                     whole period(s) after the first (transient) one, {} of them free of \
                     missing samples; at least 2 are needed for the noise estimate: record \
                     at least {:.1} s",
                    n as f64 * self.dt_s,
                    total.saturating_sub(1),
                    clean.len(),
                    3.0 * n as f64 * self.dt_s
                ),
            ));
        }
        // Linear drift from the period means (the periodic part has the same mean in every
        // period, so the slope is exact).
        let means = |x: &[f64]| -> Vec<(f64, f64)> {
            clean
                .iter()
                .map(|&p| {
                    (
                        p as f64,
                        x[p * n..(p + 1) * n].iter().sum::<f64>() / n as f64,
                    )
                })
                .collect()
        };
        let (u_mean, u_slope) = line_fit(&means(self.u));
        let (_, dy_slope) = line_fit(&means(self.dy));
        let rms_u = rms_about(&self.u[clean[0] * n..(clean[0] + 1) * n]);
        offset_notes(u_mean, u_slope * clean.len() as f64, rms_u, notes);
        let fft = FftPlanner::<f64>::new().plan_fft_forward(n);
        let mut scratch = vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        let mut ub = vec![Complex64::new(0.0, 0.0); n];
        let mut yb = vec![Complex64::new(0.0, 0.0); n];
        let mut lines: Vec<usize> = Vec::new();
        let mut data: Vec<Vec<(Complex64, Complex64)>> = Vec::new();
        for (i, &p) in clean.iter().enumerate() {
            for j in 0..n {
                let k = p * n + j;
                // The drift per sample: slope per period / n.
                let ramp = p as f64 + j as f64 / n as f64;
                ub[j] = Complex64::new(self.u[k] - u_slope * ramp, 0.0);
                yb[j] = Complex64::new(self.dy[k] - dy_slope * ramp, 0.0);
            }
            fft.process_with_scratch(&mut ub, &mut scratch);
            fft.process_with_scratch(&mut yb, &mut scratch);
            if i == 0 {
                lines = excited_bins(&ub[..n.div_ceil(2)]);
                if lines.len() < 4 {
                    return Err(Error::record(
                        None,
                        format!(
                            "the periodic torque excites {} line(s): at least 4 are needed",
                            lines.len()
                        ),
                    ));
                }
                data = vec![Vec::with_capacity(clean.len()); lines.len()];
            }
            for (d, &k) in data.iter_mut().zip(&lines) {
                d.push((ub[k], yb[k]));
            }
        }
        let periods = clean.len() as f64;
        let mut response = Vec::new();
        let mut var = Vec::new();
        let mut coherence = Vec::new();
        for d in &data {
            let g: Vec<Complex64> = d.iter().map(|(u, y)| y / u).collect();
            let mean = g.iter().sum::<Complex64>() / periods;
            let ss: f64 = g.iter().map(|z| (z - mean).norm_sqr()).sum();
            response.push(mean);
            var.push(ss / (periods * (periods - 1.0)));
            let syu: Complex64 = d.iter().map(|(u, y)| y * u.conj()).sum();
            let suu: f64 = d.iter().map(|(u, _)| u.norm_sqr()).sum();
            let syy: f64 = d.iter().map(|(_, y)| y.norm_sqr()).sum();
            coherence.push(syu.norm_sqr() / (suu * syy).max(f64::MIN_POSITIVE));
        }
        if skipped > 0 {
            notes.push(format!(
                "{skipped} period(s) touching missing samples left out of the average"
            ));
        }
        let w_p = 2.0 * PI / (n as f64 * self.dt_s);
        let freq: Vec<f64> = lines.iter().map(|&k| k as f64 * w_p).collect();
        Ok(self.finish(
            freq,
            response,
            var,
            coherence,
            clean.len(),
            options,
            Estimator::Periodic {
                period_samples: n,
                periods_used: clean.len(),
                periods_skipped: skipped,
            },
        ))
    }

    fn h1(&self, options: &EstimateOptions, notes: &mut Vec<String>) -> Result<DataFrf> {
        let len = self.u.len();
        let n = match options.window_samples {
            Some(w) => {
                if !(w >= 256 && w.is_power_of_two()) {
                    return Err(Error::invalid(
                        "window_samples",
                        w as f64,
                        "a power of two >= 256",
                    ));
                }
                w
            }
            None => {
                // Windows of `c` samples at 50 % overlap in the record.
                let windows = |c: usize| if len >= c { (len - c) / (c / 2) + 1 } else { 0 };
                let mut w = 256usize;
                while 2 * w <= MAX_AUTO_WINDOW && windows(2 * w) >= 2 * MIN_WINDOWS - 1 {
                    w *= 2;
                }
                w
            }
        };
        let hop = n / 2;
        // From sample 1: sample 0 has no Δy.
        let starts: Vec<usize> = (0..)
            .map(|j| 1 + j * hop)
            .take_while(|s| s + n <= len)
            .collect();
        let used: Vec<usize> = starts
            .iter()
            .copied()
            .filter(|&s| !self.touches(&(s..s + n)))
            .collect();
        let skipped = starts.len() - used.len();
        if used.len() < MIN_WINDOWS {
            return Err(Error::record(
                None,
                format!(
                    "the record is too short for the H1 estimate: {} clean window(s) of {n} \
                     samples ({:.3} s, 50 % overlap); at least {MIN_WINDOWS} are needed: \
                     record at least {:.1} s without missing samples",
                    used.len(),
                    n as f64 * self.dt_s,
                    (MIN_WINDOWS + 1) as f64 * hop as f64 * self.dt_s
                ),
            ));
        }
        // Global linear trends of u and Δy (a torque offset or drift), over the valid samples.
        let trend = |x: &[f64]| -> (f64, f64) {
            line_fit_iter(
                used.iter()
                    .flat_map(|&s| (s..s + hop).map(move |k| (k as f64, x[k]))),
            )
        };
        let (u_mean, u_slope) = trend(self.u);
        let (_, dy_slope) = trend(self.dy);
        let rms_u = rms_about(&self.u[used[0]..used[0] + n]);
        offset_notes(u_mean, u_slope * len as f64, rms_u, notes);
        let win: Vec<f64> = (0..n)
            .map(|i| (PI * i as f64 / n as f64).sin().powi(2))
            .collect();
        let fft = FftPlanner::<f64>::new().plan_fft_forward(n);
        let mut scratch = vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        let mut ub = vec![Complex64::new(0.0, 0.0); n];
        let mut yb = vec![Complex64::new(0.0, 0.0); n];
        let bins: Vec<usize> = (1..n / 4).map(|i| 2 * i).collect();
        let mut suu = vec![0.0; bins.len()];
        let mut syy = vec![0.0; bins.len()];
        let mut syu = vec![Complex64::new(0.0, 0.0); bins.len()];
        for &s in &used {
            let (mut mu, mut my) = (0.0, 0.0);
            for k in s..s + n {
                mu += self.u[k] - u_slope * k as f64;
                my += self.dy[k] - dy_slope * k as f64;
            }
            mu /= n as f64;
            my /= n as f64;
            for j in 0..n {
                let k = s + j;
                ub[j] = Complex64::new((self.u[k] - u_slope * k as f64 - mu) * win[j], 0.0);
                yb[j] = Complex64::new((self.dy[k] - dy_slope * k as f64 - my) * win[j], 0.0);
            }
            fft.process_with_scratch(&mut ub, &mut scratch);
            fft.process_with_scratch(&mut yb, &mut scratch);
            for (i, &k) in bins.iter().enumerate() {
                suu[i] += ub[k].norm_sqr();
                syy[i] += yb[k].norm_sqr();
                syu[i] += yb[k] * ub[k].conj();
            }
        }
        let peak = suu.iter().fold(0.0f64, |m, v| m.max(*v));
        if peak.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(Error::record(
                None,
                "the torque has no energy below the Nyquist frequency",
            ));
        }
        // Windows overlapping by half are correlated: (Σ w[n] w[n+N/2] / Σ w²)² = 1/9 for Hann.
        let n_eff = used.len() as f64 / (1.0 + 2.0 / 9.0);
        let w0 = 2.0 * PI / (n as f64 * self.dt_s);
        let (mut freq, mut response, mut var, mut coherence) = (vec![], vec![], vec![], vec![]);
        // Neighbouring bins closer than GROUP_REL_WIDTH of their frequency are one line:
        // their sums are pooled (a long record's thousands of high bins become a few hundred
        // lines, each with the variance of its bins' average).
        let kept: Vec<usize> = (0..bins.len()).filter(|&i| suu[i] >= 1e-4 * peak).collect();
        let mut g = 0;
        while g < kept.len() {
            let first = bins[kept[g]] as f64 * w0;
            let mut end = g + 1;
            while end < kept.len()
                && kept[end] == kept[end - 1] + 1
                && bins[kept[end]] as f64 * w0 - first <= GROUP_REL_WIDTH * first
            {
                end += 1;
            }
            let group = &kept[g..end];
            let su: f64 = group.iter().map(|&i| suu[i]).sum();
            let sy: f64 = group.iter().map(|&i| syy[i]).sum();
            let syx: Complex64 = group.iter().map(|&i| syu[i]).sum();
            let g2 = (syx.norm_sqr() / (su * sy).max(f64::MIN_POSITIVE)).min(1.0);
            let w = group.iter().map(|&i| bins[i] as f64 * w0).sum::<f64>() / group.len() as f64;
            freq.push(w);
            response.push(syx / su);
            var.push(sy * (1.0 - g2) / (su * n_eff * group.len() as f64));
            coherence.push(g2);
            g = end;
        }
        if freq.len() < 4 {
            return Err(Error::record(
                None,
                format!(
                    "the torque excites {} line(s) of the H1 estimate: at least 4 are needed",
                    freq.len()
                ),
            ));
        }
        if skipped > 0 {
            notes.push(format!(
                "{skipped} window(s) touching missing samples left out of the average"
            ));
        }
        Ok(self.finish(
            freq,
            response,
            var,
            coherence,
            used.len(),
            options,
            Estimator::H1 {
                window_samples: n,
                windows_used: used.len(),
                windows_skipped: skipped,
                delay_factor: 1.0,
            },
        ))
    }

    /// `G = H_Δ / (1 − e^{−jωdt})`, the noise smoothed over neighbouring lines.
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        freq: Vec<f64>,
        response: Vec<Complex64>,
        var: Vec<f64>,
        coherence: Vec<f64>,
        averages: usize,
        options: &EstimateOptions,
        estimator: Estimator,
    ) -> DataFrf {
        let h = options.noise_smoothing_lines;
        let lines = freq.len();
        let mut resp = Vec::with_capacity(lines);
        let mut std_err = Vec::with_capacity(lines);
        for i in 0..lines {
            let a = i.saturating_sub(h);
            let b = (i + h).min(lines - 1);
            let s = (var[a..=b].iter().sum::<f64>() / (b - a + 1) as f64).sqrt();
            let d = Complex64::new(1.0, 0.0) - Complex64::from_polar(1.0, -freq[i] * self.dt_s);
            resp.push(response[i] / d);
            std_err.push(s / d.norm());
        }
        DataFrf {
            frf: Frf {
                dt_s: Some(self.dt_s),
                freq_rad_s: freq,
                response: resp,
                std_err,
                periods: averages,
            },
            estimator,
            coherence,
            notes: Vec::new(),
        }
    }
}

/// Bins of an excited periodic torque: above `max(1e-6·peak, min(100·median, 1e-3·peak))`
/// (a multisine's empty bins are at round-off, a PRBS excites every bin).
fn excited_bins(spectrum: &[Complex64]) -> Vec<usize> {
    let mags: Vec<f64> = spectrum.iter().skip(1).map(|z| z.norm()).collect();
    let peak = mags.iter().fold(0.0f64, |m, v| m.max(*v));
    let mut sorted = mags.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let threshold = (1e-6 * peak).max((100.0 * median).min(1e-3 * peak));
    mags.iter()
        .enumerate()
        .filter(|(_, m)| **m > threshold)
        .map(|(i, _)| i + 1)
        .collect()
}

/// Least-squares `y = a + b·x` over points: `(mean of y, b)`.
fn line_fit(pts: &[(f64, f64)]) -> (f64, f64) {
    line_fit_iter(pts.iter().copied())
}

/// [`line_fit`] in one pass (sums about the first point, for precision), no allocation.
fn line_fit_iter(pts: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
    let mut pts = pts.peekable();
    let Some(&(x0, y0)) = pts.peek() else {
        return (0.0, 0.0);
    };
    let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, y) in pts {
        let (x, y) = (x - x0, y - y0);
        n += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    let vxx = sxx - sx * sx / n;
    let vxy = sxy - sx * sy / n;
    (y0 + sy / n, if vxx > 0.0 { vxy / vxx } else { 0.0 })
}

fn rms_about(x: &[f64]) -> f64 {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt()
}

/// Notes for a torque offset (mean) above 5 % or a drift (change over the record) above
/// 1 % of the torque's rms (a chirp's own mean over a record is a few per cent).
fn offset_notes(mean: f64, change: f64, rms: f64, notes: &mut Vec<String>) {
    if mean.abs() > 0.05 * rms {
        notes.push(format!(
            "the torque has an offset of {mean:.4e} N·m ({:.1} % of its rms): removed (the \
             integrator turns it into a ramp in rate, which Δy takes out)",
            100.0 * mean.abs() / rms
        ));
    }
    if change.abs() > 0.01 * rms {
        notes.push(format!(
            "the torque drifts by {change:.4e} N·m over the record: the linear drift is removed"
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Hann window's overlap with itself shifted by the delay: 1 at no delay,
    /// 1 − (2π²/3)(m/N)² for a short one, 1/6 at half the window.
    #[test]
    fn the_delay_factor_is_the_window_overlap() {
        assert!((h1_delay_factor(1024, 0.0) - 1.0).abs() < 1e-12);
        assert!((h1_delay_factor(1024, 512.0) - 1.0 / 6.0).abs() < 1e-9);
        let small = 1.0 - 2.0 * PI * PI / 3.0 * (200.0f64 / 16384.0).powi(2);
        assert!((h1_delay_factor(16384, 200.0) - small).abs() < 1e-6);
        let half = 0.5 * (h1_delay_factor(4096, 100.0) + h1_delay_factor(4096, 101.0));
        assert!((h1_delay_factor(4096, 100.5) - half).abs() < 1e-12);
    }

    /// A second correction replaces the first; a periodic estimate is never changed.
    #[test]
    fn the_delay_correction_replaces_an_earlier_one() {
        let frf = Frf {
            dt_s: Some(1e-3),
            freq_rad_s: vec![1.0, 2.0],
            response: vec![Complex64::new(1.0, 0.0); 2],
            std_err: vec![0.1; 2],
            periods: 8,
        };
        let mut h1 = DataFrf {
            frf: frf.clone(),
            estimator: Estimator::H1 {
                window_samples: 4096,
                windows_used: 8,
                windows_skipped: 0,
                delay_factor: 1.0,
            },
            coherence: vec![1.0; 2],
            notes: Vec::new(),
        };
        h1.correct_for_delay(0.3);
        h1.correct_for_delay(0.2);
        let f = h1_delay_factor(4096, 200.0);
        assert!((h1.frf.response[0].re - 1.0 / f).abs() < 1e-9);
        assert!((h1.frf.std_err[1] - 0.1 / f).abs() < 1e-9);
        let mut periodic = DataFrf {
            estimator: Estimator::Periodic {
                period_samples: 1000,
                periods_used: 2,
                periods_skipped: 0,
            },
            ..h1.clone()
        };
        periodic.frf = frf.clone();
        periodic.correct_for_delay(0.2);
        assert_eq!(periodic.frf, frf);
    }
}
