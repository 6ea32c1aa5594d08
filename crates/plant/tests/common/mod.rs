//! Shared helpers for the behaviour tests: periodic multisine excitation and its DFT.
#![allow(dead_code)]

use flexarm_plant::Plant;
use num_complex::Complex64;

/// A periodic multisine with `period` samples on the given harmonic indices.
pub struct Multisine {
    /// Samples per period.
    pub period: usize,
    /// Harmonic indices (line k has frequency k·2π/(period·dt)).
    pub lines: Vec<usize>,
    /// Amplitude per line (N·m).
    pub amps: Vec<f64>,
    /// Schroeder phases.
    pub phases: Vec<f64>,
}

impl Multisine {
    /// Log-spaced lines from `w_min` to `w_max` (rad/s), plus `extra` frequencies, with torque
    /// amplitude `rate_amp · ω / gain` so that the integrator part gives `rate_amp` per line.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        dt: f64,
        period: usize,
        count: usize,
        w_min: f64,
        w_max: f64,
        extra: &[f64],
        rate_amp: f64,
        gain: f64,
    ) -> Self {
        let wb = 2.0 * std::f64::consts::PI / (period as f64 * dt);
        let mut lines: Vec<usize> = (0..count)
            .map(|i| {
                let w = w_min * (w_max / w_min).powf(i as f64 / (count - 1) as f64);
                ((w / wb).round() as usize).max(1)
            })
            .chain(extra.iter().map(|w| (w / wb).round() as usize))
            .collect();
        lines.sort_unstable();
        lines.dedup();
        let n = lines.len();
        let phases = (0..n)
            .map(|k| -std::f64::consts::PI * (k * (k + 1)) as f64 / n as f64)
            .collect();
        let amps = lines
            .iter()
            .map(|&k| rate_amp * k as f64 * wb / gain)
            .collect();
        Self {
            period,
            lines,
            amps,
            phases,
        }
    }

    /// Line frequency (rad/s).
    pub fn freq(&self, i: usize, dt: f64) -> f64 {
        self.lines[i] as f64 * 2.0 * std::f64::consts::PI / (self.period as f64 * dt)
    }

    /// Sample `k` of the excitation.
    pub fn sample(&self, k: usize) -> f64 {
        let t = (k % self.period) as f64 / self.period as f64;
        self.lines
            .iter()
            .zip(&self.amps)
            .zip(&self.phases)
            .map(|((&l, &a), &p)| a * (2.0 * std::f64::consts::PI * l as f64 * t + p).sin())
            .sum()
    }
}

/// DFT of `x` (one period) at harmonic `line`.
pub fn dft(x: &[f64], line: usize) -> Complex64 {
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(k, &v)| {
            v * Complex64::from_polar(
                1.0,
                -2.0 * std::f64::consts::PI * line as f64 * k as f64 / n,
            )
        })
        .sum()
}

/// Runs `transient` + `measured` periods and returns the estimated response at every line
/// (returned rate / command, i.e. including the plant's one-sample output timing).
pub fn measure(
    plant: &mut dyn Plant,
    ms: &Multisine,
    transient: usize,
    measured: usize,
) -> Vec<Complex64> {
    let p = ms.period;
    for k in 0..transient * p {
        plant.step(ms.sample(k));
    }
    let mut u = vec![0.0; p];
    let mut y = vec![0.0; p];
    let mut acc = vec![Complex64::new(0.0, 0.0); ms.lines.len()];
    for m in 0..measured {
        for k in 0..p {
            let kk = (transient + m) * p + k;
            u[k] = ms.sample(kk);
            y[k] = plant.step(u[k]);
        }
        for (i, &l) in ms.lines.iter().enumerate() {
            acc[i] += dft(&y, l) / dft(&u, l);
        }
    }
    acc.iter().map(|h| h / measured as f64).collect()
}
