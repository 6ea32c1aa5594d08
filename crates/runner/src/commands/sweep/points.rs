//! The points of a study: `--vary` axes, grid or Monte Carlo sampling, the values of a point.

use anyhow::{Result, anyhow};
use flexarm_control::SplitMix64;

/// Points per grid axis when `--vary` gives no `:N`.
pub const DEFAULT_GRID_POINTS: usize = 5;

/// One `--vary` axis.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepAxis {
    /// Dotted scene path.
    pub path: String,
    /// Lower end of the range.
    pub lo: f64,
    /// Upper end of the range (≥ `lo`).
    pub hi: f64,
    /// Grid points (≥ 1).
    pub points: usize,
}

impl SweepAxis {
    /// Parses `PARAM=LO:HI[:N]`.
    ///
    /// # Errors
    /// A missing `=`, an empty path, numbers that do not parse or are not finite, LO > HI,
    /// N = 0 or more than three `:` fields.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: String| anyhow!("--vary `{spec}`: {why}; expected PARAM=LO:HI[:N]");
        let (path, range) = spec.split_once('=').ok_or_else(|| bad("no `=`".into()))?;
        let path = path.trim();
        if path.is_empty() || path.split('.').any(str::is_empty) {
            return Err(bad(format!("`{path}` is not a dotted scene path")));
        }
        let fields: Vec<&str> = range.split(':').map(str::trim).collect();
        if !(2..=3).contains(&fields.len()) {
            return Err(bad(format!("`{range}` has {} `:` fields", fields.len())));
        }
        let num = |name: &str, s: &str| -> Result<f64> {
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(format!("{name} `{s}` is not a finite number"))),
            }
        };
        let lo = num("LO", fields[0])?;
        let hi = num("HI", fields[1])?;
        if lo > hi {
            return Err(bad(format!("LO {lo} > HI {hi}; must be LO ≤ HI")));
        }
        let points = match fields.get(2) {
            None => DEFAULT_GRID_POINTS,
            Some(s) => match s.parse::<usize>() {
                Ok(0) => return Err(bad("N is 0; must be ≥ 1".into())),
                Ok(n) => n,
                Err(_) => return Err(bad(format!("N `{s}` is not a whole number ≥ 1"))),
            },
        };
        Ok(Self {
            path: path.to_string(),
            lo,
            hi,
            points,
        })
    }

    /// The `j`-th of the axis's grid points (`lo` when it has one point).
    #[must_use]
    pub fn grid_value(&self, j: usize) -> f64 {
        if self.points <= 1 {
            self.lo
        } else {
            self.lo + (self.hi - self.lo) * j as f64 / (self.points - 1) as f64
        }
    }
}

/// How the points are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// The Cartesian product of the axes' grids.
    Grid,
    /// `samples` uniform points from `seed`.
    MonteCarlo {
        /// Number of points.
        samples: usize,
        /// Seed.
        seed: u64,
    },
}

/// Number of points of a study.
///
/// # Errors
/// A grid whose size overflows.
pub fn point_count(axes: &[SweepAxis], design: Sampling) -> Result<usize> {
    match design {
        Sampling::MonteCarlo { samples, .. } => Ok(samples),
        Sampling::Grid => axes.iter().try_fold(1usize, |acc, a| {
            acc.checked_mul(a.points)
                .ok_or_else(|| anyhow!("the grid has too many points"))
        }),
    }
}

/// The parameter values of point `index` (one per axis, in axis order). Grid: the last axis
/// varies fastest. Monte Carlo: a SplitMix64 seeded from `seed` and `index` only.
#[must_use]
pub fn point_values(axes: &[SweepAxis], design: Sampling, index: usize) -> Vec<f64> {
    match design {
        Sampling::Grid => {
            let mut rest = index;
            let mut v = vec![0.0; axes.len()];
            for (k, a) in axes.iter().enumerate().rev() {
                v[k] = a.grid_value(rest % a.points.max(1));
                rest /= a.points.max(1);
            }
            v
        }
        Sampling::MonteCarlo { seed, .. } => {
            // Key the generator by the point: mix the index into the seed, then decorrelate.
            let mut key =
                SplitMix64::new(seed ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
            let mut rng = SplitMix64::new(key.next_u64());
            axes.iter()
                .map(|a| a.lo + (a.hi - a.lo) * rng.next_f64())
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_parses_ranges_and_rejects_bad_ones() {
        let a = SweepAxis::parse("arm.gain=10:30:3").expect("axis");
        assert_eq!((a.lo, a.hi, a.points), (10.0, 30.0, 3));
        assert_eq!(
            [a.grid_value(0), a.grid_value(1), a.grid_value(2)],
            [10.0, 20.0, 30.0]
        );
        assert_eq!(
            SweepAxis::parse("motor.damping=0.1:0.2")
                .expect("axis")
                .points,
            5
        );
        for bad in [
            "arm.gain",
            "arm.gain=3:1",
            "arm.gain=1:2:0",
            "=1:2",
            "a..b=1:2",
            "x=1",
            "x=1:nan",
        ] {
            assert!(SweepAxis::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn grid_is_the_cartesian_product_last_axis_fastest() {
        let axes = [
            SweepAxis::parse("a=0:1:2").expect("a"),
            SweepAxis::parse("b=0:2:3").expect("b"),
        ];
        assert_eq!(point_count(&axes, Sampling::Grid).expect("n"), 6);
        assert_eq!(point_values(&axes, Sampling::Grid, 0), vec![0.0, 0.0]);
        assert_eq!(point_values(&axes, Sampling::Grid, 2), vec![0.0, 2.0]);
        assert_eq!(point_values(&axes, Sampling::Grid, 4), vec![1.0, 1.0]);
    }

    #[test]
    fn monte_carlo_points_depend_on_seed_and_index_only() {
        let axes = [
            SweepAxis::parse("a=2:3").expect("a"),
            SweepAxis::parse("b=-1:1").expect("b"),
        ];
        let d = Sampling::MonteCarlo {
            samples: 10,
            seed: 4,
        };
        let p = point_values(&axes, d, 7);
        assert_eq!(p, point_values(&axes, d, 7));
        assert_ne!(p, point_values(&axes, d, 6));
        assert_ne!(
            p,
            point_values(
                &axes,
                Sampling::MonteCarlo {
                    samples: 10,
                    seed: 5
                },
                7
            )
        );
        for i in 0..100 {
            let v = point_values(&axes, d, i);
            assert!((2.0..3.0).contains(&v[0]) && (-1.0..1.0).contains(&v[1]));
        }
    }
}
