//! Synthesis of one multisine period and the crest-factor (clipping) passes.
//!
//! ```text
//! lines k_i, amplitudes A_i, phases φ_i
//!   synthesise:  x[n] = Σ_i A_i cos(2π k_i n / N + φ_i)
//!                FFT:    X[k_i] = A_i e^{jφ_i}, other bins 0, x = Re IFFT(X)   O(N log N)
//!                direct: one cos/sin table walk per line                       O(L·N)
//!   line phases: φ_i = arg Σ_n x[n] e^{-j2π k_i n/N}
//!                FFT:    one forward FFT, read the bins k_i                    O(N log N)
//!                direct: one table walk per line                               O(L·N)
//!   crest pass:  clip x at 0.85·max|x| → take the clipped signal's line phases → resynthesise
//! ```
//! Every excited line is an exact harmonic `k_i` of the period (`1 ≤ k_i ≤ (N−1)/2`), so the
//! lines sit exactly on the bins of an `N`-point DFT of one period and the FFT computes the
//! same sums as the direct path, only in another order (agreement to rounding, ~1e-15
//! relative per pass). `N` is the period in samples, any length (rustfft plans mixed-radix,
//! Rader or Bluestein transforms for lengths that are not powers of two).
//!
//! The direct path is the original implementation, kept as the reference that the FFT
//! path is tested and benchmarked against.

use std::f64::consts::PI;
use std::sync::Arc;

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

/// A cos/sin table of one period, `cos(2π i/N)`, `sin(2π i/N)`.
pub(crate) struct Twiddles {
    cos: Vec<f64>,
    sin: Vec<f64>,
}

impl Twiddles {
    pub(crate) fn new(n: usize) -> Self {
        let (cos, sin) = (0..n)
            .map(|i| {
                let a = 2.0 * PI * i as f64 / n as f64;
                (a.cos(), a.sin())
            })
            .unzip();
        Self { cos, sin }
    }

    /// `Σ_n x[n] e^{-j2πkn/N}` as `(re, im)`.
    pub(crate) fn dft_line(&self, x: &[f64], k: usize) -> (f64, f64) {
        let n = self.cos.len();
        let (mut re, mut im) = (0.0, 0.0);
        let mut idx = 0usize;
        for &v in x {
            re += v * self.cos[idx];
            im -= v * self.sin[idx];
            idx += k;
            if idx >= n {
                idx -= n;
            }
        }
        (re, im)
    }
}

/// How one period is synthesised and analysed.
pub(crate) trait Synth {
    /// `out[n] = Σ_i A_i cos(2π k_i n/N + φ_i)`, `out.len() == N`.
    fn synthesise(
        &mut self,
        harmonics: &[usize],
        amplitudes: &[f64],
        phases: &[f64],
        out: &mut [f64],
    );
    /// Sets `phases[i] = arg X[k_i]` of the DFT of `x` (left unchanged where `X[k_i] = 0`).
    fn line_phases(&mut self, x: &[f64], harmonics: &[usize], phases: &mut [f64]);
}

/// The O(L·N) reference: one table walk per line.
pub(crate) struct DirectSum {
    tw: Twiddles,
}

impl DirectSum {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            tw: Twiddles::new(n),
        }
    }
}

impl Synth for DirectSum {
    fn synthesise(
        &mut self,
        harmonics: &[usize],
        amplitudes: &[f64],
        phases: &[f64],
        out: &mut [f64],
    ) {
        let n = out.len();
        out.fill(0.0);
        for ((&k, &a), &p) in harmonics.iter().zip(amplitudes).zip(phases) {
            let (c, s) = (a * p.cos(), a * p.sin());
            let mut idx = 0usize;
            for v in out.iter_mut() {
                // A cos(θ + φ) = A cos φ cos θ − A sin φ sin θ
                *v += c * self.tw.cos[idx] - s * self.tw.sin[idx];
                idx += k;
                if idx >= n {
                    idx -= n;
                }
            }
        }
    }

    fn line_phases(&mut self, x: &[f64], harmonics: &[usize], phases: &mut [f64]) {
        for (i, &k) in harmonics.iter().enumerate() {
            let (re, im) = self.tw.dft_line(x, k);
            // x = Σ A cos(ω n + φ) has DFT (N/2) A e^{jφ} at line k.
            if re != 0.0 || im != 0.0 {
                phases[i] = im.atan2(re);
            }
        }
    }
}

/// The O(N log N) path: one complex FFT of the period per synthesis or analysis.
pub(crate) struct FftSynth {
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    buf: Vec<Complex64>,
    scratch: Vec<Complex64>,
}

impl FftSynth {
    pub(crate) fn new(n: usize) -> Self {
        let mut planner = FftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(n);
        let inverse = planner.plan_fft_inverse(n);
        let scratch_len = forward
            .get_inplace_scratch_len()
            .max(inverse.get_inplace_scratch_len());
        Self {
            forward,
            inverse,
            buf: vec![Complex64::new(0.0, 0.0); n],
            scratch: vec![Complex64::new(0.0, 0.0); scratch_len],
        }
    }
}

impl Synth for FftSynth {
    fn synthesise(
        &mut self,
        harmonics: &[usize],
        amplitudes: &[f64],
        phases: &[f64],
        out: &mut [f64],
    ) {
        self.buf.fill(Complex64::new(0.0, 0.0));
        // Re Σ_k X[k] e^{+j2πkn/N} with X[k_i] = A_i e^{jφ_i} is Σ A_i cos(2πk_i n/N + φ_i):
        // only the positive-frequency bins are filled and the real part is taken.
        for ((&k, &a), &p) in harmonics.iter().zip(amplitudes).zip(phases) {
            self.buf[k] += Complex64::from_polar(a, p);
        }
        self.inverse
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        for (o, z) in out.iter_mut().zip(&self.buf) {
            *o = z.re;
        }
    }

    fn line_phases(&mut self, x: &[f64], harmonics: &[usize], phases: &mut [f64]) {
        for (b, &v) in self.buf.iter_mut().zip(x) {
            *b = Complex64::new(v, 0.0);
        }
        self.forward
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        for (i, &k) in harmonics.iter().enumerate() {
            let z = self.buf[k];
            if z.re != 0.0 || z.im != 0.0 {
                phases[i] = z.im.atan2(z.re);
            }
        }
    }
}

/// `max |x|`.
pub(crate) fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Crest factor `max|x| / rms(x)` (∞ for a zero signal).
pub(crate) fn crest_factor(x: &[f64]) -> f64 {
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
    if rms > 0.0 {
        peak(x) / rms
    } else {
        f64::INFINITY
    }
}

/// Runs `iterations` clipping passes from `phases` and returns the phases of the lowest
/// crest factor seen (the start included) with the period they synthesise.
pub(crate) fn crest_passes<S: Synth>(
    synth: &mut S,
    n: usize,
    harmonics: &[usize],
    amplitudes: &[f64],
    mut phases: Vec<f64>,
    iterations: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    synth.synthesise(harmonics, amplitudes, &phases, &mut x);
    let mut best_cf = crest_factor(&x);
    let mut best = (phases.clone(), x.clone());
    for _ in 0..iterations {
        let level = 0.85 * peak(&x);
        for v in &mut x {
            *v = v.clamp(-level, level);
        }
        synth.line_phases(&x, harmonics, &mut phases);
        synth.synthesise(harmonics, amplitudes, &phases, &mut x);
        let cf = crest_factor(&x);
        if cf < best_cf {
            best_cf = cf;
            best.0.clone_from(&phases);
            best.1.clone_from(&x);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(n: usize) -> (Vec<usize>, Vec<f64>, Vec<f64>) {
        let h: Vec<usize> = vec![1, 2, 3, 7, 19, 40, (n - 1) / 2];
        let a = h.iter().map(|&k| 0.5 + k as f64 / 10.0).collect();
        let p = h.iter().map(|&k| 0.37 * k as f64).collect();
        (h, a, p)
    }

    /// Sizes: a power of two, a composite, a prime (Rader/Bluestein) and an even non-power.
    const SIZES: [usize; 4] = [1024, 1000, 1009, 2002];

    #[test]
    fn fft_synthesis_equals_the_direct_sum() {
        for n in SIZES {
            let (h, a, p) = lines(n);
            let (mut d, mut f) = (vec![0.0; n], vec![0.0; n]);
            DirectSum::new(n).synthesise(&h, &a, &p, &mut d);
            FftSynth::new(n).synthesise(&h, &a, &p, &mut f);
            let scale = peak(&d);
            let err = d
                .iter()
                .zip(&f)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(
                err < 1e-12 * scale,
                "N = {n}: max error {err} of peak {scale}"
            );
            // And the sum is the closed form, sample by sample.
            for i in [0, 1, n / 3, n - 1] {
                let t = 2.0 * PI * i as f64 / n as f64;
                let exact: f64 = h
                    .iter()
                    .zip(&a)
                    .zip(&p)
                    .map(|((&k, &ai), &pi)| ai * (k as f64 * t + pi).cos())
                    .sum();
                assert!((f[i] - exact).abs() < 1e-12 * scale, "N = {n}, sample {i}");
            }
        }
    }

    #[test]
    fn fft_line_phases_equal_the_direct_dft() {
        for n in SIZES {
            // A clipped multisine, as a crest-factor pass sees it.
            let (h, a, p) = lines(n);
            let mut x = vec![0.0; n];
            DirectSum::new(n).synthesise(&h, &a, &p, &mut x);
            let level = 0.7 * peak(&x);
            x.iter_mut().for_each(|v| *v = v.clamp(-level, level));
            let (mut pd, mut pf) = (vec![0.0; h.len()], vec![0.0; h.len()]);
            DirectSum::new(n).line_phases(&x, &h, &mut pd);
            FftSynth::new(n).line_phases(&x, &h, &mut pf);
            for (i, (u, v)) in pd.iter().zip(&pf).enumerate() {
                assert!(
                    (u - v).sin().abs() < 1e-9,
                    "N = {n}, line {}: {u} vs {v}",
                    h[i]
                );
            }
        }
    }

    #[test]
    fn crest_passes_agree_and_do_not_raise_the_crest_factor() {
        let n = 1009;
        let (h, a, p) = lines(n);
        let (pd, xd) = crest_passes(&mut DirectSum::new(n), n, &h, &a, p.clone(), 10);
        let (pf, xf) = crest_passes(&mut FftSynth::new(n), n, &h, &a, p.clone(), 10);
        let scale = peak(&xd);
        let err = xd
            .iter()
            .zip(&xf)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(err < 1e-9 * scale, "max error {err}");
        assert!(pd.iter().zip(&pf).all(|(u, v)| (u - v).sin().abs() < 1e-9));
        let mut x0 = vec![0.0; n];
        FftSynth::new(n).synthesise(&h, &a, &p, &mut x0);
        assert!(crest_factor(&xf) <= crest_factor(&x0));
    }
}
