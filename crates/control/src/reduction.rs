//! Which modes of a plant model the design's `R̂0` keeps, and why the others are omitted.
//!
//! ```text
//! PlantModel (every mode of the chain: pairs and over-damped real pole/zero pairs)
//!   └─ design_modes(model, band) ─▶ DesignModes { model (kept modes), kept, omitted[i]: reason }
//! ```
//! An over-damped mode (a real pole pair and a real zero pair, damping ≥ 1) does not ring; its
//! pole/zero pairs nearly cancel and sit far above the loop, but keeping it in `R̂0` would
//! force the roll-off of `R̂ε⁻¹` below `1/ω_max` (ε < 1/12 529 s for a four-segment beam),
//! far below a realisable sample time. So it is omitted, and its effect on `R0` below the
//! band of interest (the crossover, say) is computed and reported with it.

use std::fmt;

use num_complex::Complex64;

use crate::error::{Result, check_positive};
use crate::plant_model::{FlexMode, PlantModel, PolePair};
use crate::poly::Poly;

/// Why a mode is not in the design model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OmitReason {
    /// Over-damped (a real pole and/or zero pair): no resonance for `R̂ε⁻¹` to cancel.
    OverDamped {
        /// The band `(0, band_rad_s]` over which the effect was measured (rad/s).
        band_rad_s: f64,
        /// `max |(|F(jω)| − 1)|` over the band, `F` the mode's zero/pole factor (relative).
        max_magnitude_effect: f64,
        /// `max |∠F(jω)|` over the band (degrees).
        max_phase_effect_deg: f64,
    },
}

/// A mode of the plant model that the design model leaves out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OmittedMode {
    /// Index of the mode in the plant model.
    pub index: usize,
    /// The mode itself.
    pub mode: FlexMode,
    /// Why it is omitted, with its effect.
    pub reason: OmitReason,
}

/// The model the design uses and what it left out.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignModes {
    /// The plant model with the kept modes only (gain, delay and drive pair unchanged).
    pub model: PlantModel,
    /// Indices (in the plant model) of the kept modes.
    pub kept: Vec<usize>,
    /// The omitted modes, each with its reason.
    pub omitted: Vec<OmittedMode>,
}

fn describe(p: PolePair) -> String {
    match p.real_roots() {
        Some((a, b)) => format!("real {a:.0}, {b:.0} rad/s"),
        None => format!("ω {:.1} rad/s, ζ {:.3}", p.freq_rad_s, p.damping),
    }
}

impl fmt::Display for OmittedMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.reason {
            OmitReason::OverDamped {
                band_rad_s,
                max_magnitude_effect,
                max_phase_effect_deg,
            } => write!(
                f,
                "mode {} over-damped (zeros {}; poles {}): omitted from R̂0; its effect on R0 below {band_rad_s} rad/s is < {:.3} % in magnitude and {:.3}° in phase",
                self.index + 1,
                describe(self.mode.antiresonance()),
                describe(self.mode.resonance()),
                100.0 * max_magnitude_effect,
                max_phase_effect_deg
            ),
        }
    }
}

/// The factor `F(jω)` of one mode: zero factor over pole factor (unit DC gain).
fn factor(m: &FlexMode, w: f64) -> Complex64 {
    let s = Complex64::new(0.0, w);
    Poly::second_order_normalised(m.antiresonance_rad_s, m.antiresonance_damping).eval(s)
        / Poly::second_order_normalised(m.resonance_rad_s, m.resonance_damping).eval(s)
}

/// Splits `model`'s modes into those the design's `R̂0` keeps (every under-damped mode) and
/// those it omits (over-damped modes), each omitted one with its effect on `R0` over
/// `(0, band_rad_s]` (evaluated on 400 log-spaced points from `band_rad_s·1e-4`; the effect
/// of a unit-DC factor grows with frequency, so this is its maximum over the band).
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for an invalid model or a non-positive band.
pub fn design_modes(model: &PlantModel, band_rad_s: f64) -> Result<DesignModes> {
    model.validate()?;
    check_positive("band_rad_s", band_rad_s)?;
    let mut kept = Vec::new();
    let mut omitted = Vec::new();
    for (index, mode) in model.modes.iter().enumerate() {
        if !mode.is_overdamped() {
            kept.push(index);
            continue;
        }
        let (mut mag, mut phase) = (0.0f64, 0.0f64);
        for i in 0..400 {
            let w = band_rad_s * 10f64.powf(-4.0 + 4.0 * f64::from(i) / 399.0);
            let f = factor(mode, w);
            mag = mag.max((f.norm() - 1.0).abs());
            phase = phase.max(f.arg().to_degrees().abs());
        }
        omitted.push(OmittedMode {
            index,
            mode: *mode,
            reason: OmitReason::OverDamped {
                band_rad_s,
                max_magnitude_effect: mag,
                max_phase_effect_deg: phase,
            },
        });
    }
    let reduced = PlantModel {
        modes: kept.iter().map(|&i| model.modes[i]).collect(),
        ..model.clone()
    };
    Ok(DesignModes {
        model: reduced,
        kept,
        omitted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overdamped_modes_are_omitted_with_their_effect() {
        let mut p = PlantModel::paper();
        // A nearly cancelling real pole/zero pair far above the loop.
        p.modes.push(FlexMode {
            antiresonance_rad_s: 2000.0,
            antiresonance_damping: 2.5,
            resonance_rad_s: 2200.0,
            resonance_damping: 2.6,
        });
        let d = design_modes(&p, 10.0).expect("valid");
        assert_eq!(d.kept, vec![0]);
        assert_eq!(d.model.modes, vec![p.modes[0]]);
        assert_eq!(d.omitted.len(), 1);
        let OmitReason::OverDamped {
            max_magnitude_effect,
            max_phase_effect_deg,
            ..
        } = d.omitted[0].reason;
        // Independent: at the band edge the factor is ≈ 1 + j·10·(2ζ̃/ω̃ − 2ζ/ω).
        let slope: f64 = 2.0 * 2.5 / 2000.0 - 2.0 * 2.6 / 2200.0;
        assert!(
            (max_phase_effect_deg - (10.0 * slope).atan().to_degrees()).abs() < 1e-3,
            "{max_phase_effect_deg}"
        );
        assert!(max_magnitude_effect < 1e-3, "{max_magnitude_effect}");
        let text = d.omitted[0].to_string();
        assert!(
            text.contains("mode 2 over-damped") && text.contains("omitted"),
            "{text}"
        );
        d.model.validate().expect("kept modes interlace");
    }

    #[test]
    fn underdamped_models_are_kept_whole() {
        let p = PlantModel::paper();
        let d = design_modes(&p, 10.0).expect("valid");
        assert!(d.omitted.is_empty());
        assert_eq!(d.model, p);
    }
}
