//! The hub-rate sensor: additive seeded Gaussian noise, then quantisation.
//!
//! ```text
//! true rate ──(+ σ·N(0,1), SplitMix64 + Box–Muller)──(round to q)──▶ measured rate
//! ```
//! Deterministic: the same seed gives the same noise sequence on every platform.

use crate::params::SensorParams;

/// SplitMix64, a small, fast, well-mixed 64-bit generator (Steele, Lea & Flood 2014).
#[derive(Debug, Clone, PartialEq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator from `seed`.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in the open interval (0, 1).
    pub fn next_open01(&mut self) -> f64 {
        // 53 random bits, offset by half an ulp so that 0 is never returned.
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal by Box–Muller (the sine branch is cached).
    pub fn next_gaussian(&mut self, cache: &mut Option<f64>) -> f64 {
        if let Some(v) = cache.take() {
            return v;
        }
        let u1 = self.next_open01();
        let u2 = self.next_open01();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        *cache = Some(r * s);
        r * c
    }
}

/// The sensor model with its noise state.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    params: SensorParams,
    rng: SplitMix64,
    cache: Option<f64>,
}

impl Sensor {
    /// A sensor (parameters validated by the caller).
    #[must_use]
    pub fn new(params: SensorParams) -> Self {
        Self {
            params,
            rng: SplitMix64::new(params.seed),
            cache: None,
        }
    }

    /// Measures `true_rate_rad_s`.
    pub fn measure(&mut self, true_rate_rad_s: f64) -> f64 {
        let mut y = true_rate_rad_s;
        if self.params.noise_std_rad_s > 0.0 {
            y += self.params.noise_std_rad_s * self.rng.next_gaussian(&mut self.cache);
        }
        if self.params.quantum_rad_s > 0.0 {
            y = self.params.quantum_rad_s * (y / self.params.quantum_rad_s).round();
        }
        y
    }

    /// Re-seeds the noise.
    pub fn reset(&mut self) {
        self.rng = SplitMix64::new(self.params.seed);
        self.cache = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_has_unit_variance_and_is_reproducible() {
        let mut g = SplitMix64::new(42);
        let mut c = None;
        let xs: Vec<f64> = (0..200_000).map(|_| g.next_gaussian(&mut c)).collect();
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
        let mut h = SplitMix64::new(42);
        let mut c2 = None;
        assert_eq!(h.next_gaussian(&mut c2), xs[0]);
    }

    #[test]
    fn quantises_to_the_step() {
        let mut s = Sensor::new(SensorParams {
            noise_std_rad_s: 0.0,
            quantum_rad_s: 0.01,
            seed: 1,
        });
        assert!((s.measure(0.123_4) - 0.12).abs() < 1e-12);
        assert!((s.measure(-0.126) + 0.13).abs() < 1e-12);
    }
}
