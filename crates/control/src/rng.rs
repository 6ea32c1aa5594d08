//! The one seeded random generator of the workspace: SplitMix64 (Steele, Lea & Flood 2014).
//!
//! ```text
//! seed ─▶ next_u64 ─┬─▶ next_f64     uniform in [0, 1)   (multisine phases, sweep points)
//!                   ├─▶ next_open01  uniform in (0, 1)
//!                   └─▶ next_normal  N(0, 1), Box–Muller pairs   (sensor and test noise)
//! ```
//! Small, fast and portable: the same seed gives the same sequence on every platform, which is
//! what makes seeded scenes bit-identical run after run.

use std::f64::consts::PI;

/// SplitMix64 with a Box–Muller spare for [`Self::next_normal`].
#[derive(Debug, Clone, PartialEq)]
pub struct SplitMix64 {
    state: u64,
    /// The second (sine) value of the last Box–Muller pair, returned by the next
    /// `next_normal` call.
    spare_normal: Option<f64>,
}

impl SplitMix64 {
    /// A generator from `seed`.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare_normal: None,
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` (53 random bits).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in the open interval `(0, 1)`: 53 random bits offset by half an ulp, so 0 is
    /// never returned.
    pub fn next_open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal by Box–Muller: each pair of uniforms gives two values, the cosine one
    /// now and the sine one on the next call.
    pub fn next_normal(&mut self) -> f64 {
        if let Some(v) = self.spare_normal.take() {
            return v;
        }
        let u1 = self.next_open01();
        let u2 = self.next_open01();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * PI * u2).sin_cos();
        self.spare_normal = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_outputs_match_the_reference_splitmix64() {
        // Reference values of splitmix64 seeded with 0 (Vigna's C implementation).
        let mut g = SplitMix64::new(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(g.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn uniforms_stay_in_their_intervals() {
        let mut g = SplitMix64::new(3);
        for _ in 0..100_000 {
            let a = g.next_f64();
            assert!((0.0..1.0).contains(&a), "{a}");
            let b = g.next_open01();
            assert!(b > 0.0 && b < 1.0, "{b}");
        }
    }

    #[test]
    fn normal_has_unit_variance_and_is_reproducible() {
        let mut g = SplitMix64::new(42);
        let xs: Vec<f64> = (0..200_000).map(|_| g.next_normal()).collect();
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
        let mut h = SplitMix64::new(42);
        assert_eq!(h.next_normal(), xs[0]);
        assert_eq!(h.next_normal(), xs[1]);
    }

    #[test]
    fn different_seeds_give_different_sequences() {
        assert_ne!(SplitMix64::new(1).next_u64(), SplitMix64::new(2).next_u64());
    }
}
