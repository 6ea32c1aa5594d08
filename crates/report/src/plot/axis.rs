//! Axes: range, scale and ticks.

use super::{PlotError, Result};

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear, with 1-2-5 ticks.
    Linear,
    /// Base-10 logarithmic, with decade ticks.
    Log10,
    /// Linear in degrees, with ticks at multiples of 15°, 30°, 45°, 90°, 180° or 360°·2ᵏ.
    Degrees,
}

/// One axis: its label (with the unit), range and scale.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Label, e.g. `"Td (s)"`.
    pub label: String,
    /// Lower end of the range (> 0 on a log axis).
    pub min: f64,
    /// Upper end of the range (> `min`).
    pub max: f64,
    /// Scale.
    pub scale: Scale,
}

impl Axis {
    /// A linear axis.
    #[must_use]
    pub fn linear(label: impl Into<String>, min: f64, max: f64) -> Self {
        Self {
            label: label.into(),
            min,
            max,
            scale: Scale::Linear,
        }
    }

    /// A base-10 log axis.
    #[must_use]
    pub fn log10(label: impl Into<String>, min: f64, max: f64) -> Self {
        Self {
            label: label.into(),
            min,
            max,
            scale: Scale::Log10,
        }
    }

    /// A linear axis in degrees with ticks at multiples of 45°, 90°, 180°, … (15° and 30°
    /// for short ranges).
    #[must_use]
    pub fn degrees(label: impl Into<String>, min: f64, max: f64) -> Self {
        Self {
            label: label.into(),
            min,
            max,
            scale: Scale::Degrees,
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let bad = |allowed| {
            Err(PlotError::Axis {
                axis: self.label.clone(),
                min: self.min,
                max: self.max,
                allowed,
            })
        };
        if !(self.min.is_finite() && self.max.is_finite() && self.max > self.min) {
            return bad("finite with max > min");
        }
        if self.scale == Scale::Log10 && self.min <= 0.0 {
            return bad("min > 0 on a log axis");
        }
        Ok(())
    }

    /// Position in [0, 1] along the axis (`None` where the value cannot be placed).
    pub(crate) fn unit(&self, v: f64) -> Option<f64> {
        let t = match self.scale {
            Scale::Linear | Scale::Degrees => (v - self.min) / (self.max - self.min),
            Scale::Log10 => {
                if v <= 0.0 {
                    return None;
                }
                (v.log10() - self.min.log10()) / (self.max.log10() - self.min.log10())
            }
        };
        t.is_finite().then_some(t)
    }

    /// Widens the range about its centre (in axis units) by the factor `k ≥ 1`.
    pub(crate) fn widened(&self, k: f64) -> Self {
        let mut a = self.clone();
        match self.scale {
            Scale::Linear | Scale::Degrees => {
                let (c, h) = (0.5 * (self.min + self.max), 0.5 * (self.max - self.min) * k);
                a.min = c - h;
                a.max = c + h;
            }
            Scale::Log10 => {
                let (l0, l1) = (self.min.log10(), self.max.log10());
                let (c, h) = (0.5 * (l0 + l1), 0.5 * (l1 - l0) * k);
                a.min = 10f64.powf(c - h);
                a.max = 10f64.powf(c + h);
            }
        }
        a
    }

    /// Tick positions and their labels (plain text; log ticks as 10 with a Unicode
    /// superscript exponent, e.g. `10⁻²`).
    #[must_use]
    pub fn ticks(&self) -> Vec<(f64, String)> {
        match self.scale {
            Scale::Linear => {
                let step = nice_step((self.max - self.min) / 6.0);
                linear_ticks(self.min, self.max, step)
            }
            Scale::Degrees => {
                let raw = (self.max - self.min) / 6.0;
                let step = [15.0, 30.0, 45.0, 90.0, 180.0]
                    .into_iter()
                    .find(|&s| s >= raw)
                    .unwrap_or_else(|| {
                        // 360°·2ᵏ
                        let k = (raw / 360.0).log2().ceil().max(0.0);
                        360.0 * 2f64.powf(k)
                    });
                linear_ticks(self.min, self.max, step)
            }
            Scale::Log10 => {
                let first = (self.min.log10() - 1e-9).ceil() as i32;
                let last = (self.max.log10() + 1e-9).floor() as i32;
                (first..=last)
                    .map(|k| (10f64.powi(k), format!("10{}", superscript(k))))
                    .collect()
            }
        }
    }
}

fn linear_ticks(min: f64, max: f64, step: f64) -> Vec<(f64, String)> {
    let first = (min / step - 1e-9).ceil() as i64;
    let last = (max / step + 1e-9).floor() as i64;
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            let v = if v.abs() < 1e-12 * step { 0.0 } else { v };
            let s = format!("{v:.decimals$}");
            // A typographic minus, as in the labels.
            (v, s.replace('-', "−"))
        })
        .collect()
}

/// `k` in Unicode superscript digits (`-2` → `⁻²`).
fn superscript(k: i32) -> String {
    k.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            d => char::from_u32(0x2070 + (d as u32 - '0' as u32)).unwrap_or(d),
        })
        .collect()
}

/// The 1-2-5 step nearest above `raw`.
pub(crate) fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let k = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    k * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_1_2_5() {
        assert_eq!(nice_step(0.09), 0.1);
        assert_eq!(nice_step(0.11), 0.2);
        assert_eq!(nice_step(3.0), 5.0);
        assert_eq!(nice_step(7.0), 10.0);
    }

    #[test]
    fn linear_ticks_cover_the_range() {
        let t = Axis::linear("K", 1.0, 60.0).ticks();
        let v: Vec<f64> = t.iter().map(|p| p.0).collect();
        assert_eq!(v, vec![10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
        let t = Axis::linear("Td (s)", 0.0, 0.55).ticks();
        assert_eq!(t[0].1, "0.0");
        assert_eq!(t.last().map(|p| p.1.as_str()), Some("0.5"));
        let t = Axis::linear("y", -2.0, 2.0).ticks();
        assert_eq!(t[0].1, "−2");
    }

    #[test]
    fn log_ticks_are_decades() {
        let t = Axis::log10("ω (rad/s)", 1e-2, 3e3).ticks();
        assert_eq!(t.len(), 6);
        assert!((t[0].0 - 0.01).abs() < 1e-15);
        assert_eq!(t[0].1, "10⁻²");
        assert_eq!(t[5].1, "10³");
        assert_eq!(superscript(-456), "⁻⁴⁵⁶");
        assert_eq!(superscript(789), "⁷⁸⁹");
    }

    #[test]
    fn degree_ticks_are_multiples_of_45_90_180() {
        for (lo, hi) in [
            (-1080.0, 0.0),
            (-270.0, -80.0),
            (-2000.0, 100.0),
            (-7000.0, 0.0),
        ] {
            let t = Axis::degrees("∠", lo, hi).ticks();
            assert!(t.len() >= 3, "{lo}..{hi}: {t:?}");
            let step = t[1].0 - t[0].0;
            assert!(
                [45.0, 90.0, 180.0].contains(&step) || (step % 360.0 == 0.0),
                "{lo}..{hi}: step {step}"
            );
            for (v, _) in &t {
                assert!(v % 45.0 == 0.0, "{v}");
            }
        }
    }

    #[test]
    fn widening_keeps_the_centre() {
        let a = Axis::linear("x", 0.0, 2.0).widened(2.0);
        assert_eq!((a.min, a.max), (-1.0, 3.0));
        let a = Axis::log10("x", 1.0, 100.0).widened(2.0);
        assert!((a.min - 0.1).abs() < 1e-12 && (a.max - 1000.0).abs() < 1e-9);
    }
}
