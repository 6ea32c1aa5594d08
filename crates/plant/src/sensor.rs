//! The hub-rate sensor: additive seeded Gaussian noise, then quantisation.
//!
//! ```text
//! true rate ──(+ σ·N(0,1), SplitMix64 + Box–Muller)──(round to q)──▶ measured rate
//! ```
//! Deterministic: the same seed gives the same noise sequence on every platform.

use flexarm_control::SplitMix64;

use crate::params::SensorParams;

/// The sensor model with its noise state.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    params: SensorParams,
    rng: SplitMix64,
}

impl Sensor {
    /// A sensor (parameters validated by the caller).
    #[must_use]
    pub fn new(params: SensorParams) -> Self {
        Self {
            params,
            rng: SplitMix64::new(params.seed),
        }
    }

    /// Measures `true_rate_rad_s`.
    pub fn measure(&mut self, true_rate_rad_s: f64) -> f64 {
        let mut y = true_rate_rad_s;
        if self.params.noise_std_rad_s > 0.0 {
            y += self.params.noise_std_rad_s * self.rng.next_normal();
        }
        if self.params.quantum_rad_s > 0.0 {
            y = self.params.quantum_rad_s * (y / self.params.quantum_rad_s).round();
        }
        y
    }

    /// Re-seeds the noise.
    pub fn reset(&mut self) {
        self.rng = SplitMix64::new(self.params.seed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
