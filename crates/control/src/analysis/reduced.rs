//! The stability verdict for plants with many modes: the verdict on a reduced plant,
//! transferred to the full plant by a small-gain certificate.
//!
//! ```text
//! P = P_r · F,   F = Π_{k replaced} F_k,   F_k(s) = (ω_k²/ω̃_k²)·(s² + 2ζ̃ω̃ s + ω̃²)/(s² + 2ζω s + ω²)
//! verdict on P_r·C (few modes: a well-conditioned χ)
//! certificate  max_ω |T_r(jω)| · |F(jω) − 1| < 1,   T_r = L_r/(1 + L_r)
//!   ⇒ 1 + L_r(1 + θ(F − 1)) ≠ 0 on the jω axis for every θ ∈ [0, 1], F stable
//!   ⇒ the full loop has exactly as many unstable poles as the reduced one
//! ```
//! The characteristic quasi-polynomial of a loop is formed by expanding products of every
//! factor; for a chain of eight or more bars (sixteen and more poles spread over four decades)
//! its coefficients span more than f64 can resolve and the argument-principle count goes
//! wrong. The high modes of such a chain nearly cancel (`ω̃_k ≈ ω_k`), so replacing them by
//! their unit-DC-gain factor `1` is a small multiplicative perturbation, and the homotopy
//! argument above makes the reduced count exact for the full loop as long as the certificate
//! holds. It is evaluated with the delay exact on a log grid (200 points per decade from
//! 1e-3 rad/s to 100 × the highest mode) refined around every replaced mode (±5 dampings,
//! 201 points each side); when it fails, the full plant's verdict is used.

use super::{FreqGrid, Margins, OpenLoop, Stability};
use crate::error::{Error, Result};
use crate::plant_model::PlantModel;
use crate::quasi::DelayTf;

/// Plants with more modes than this get the reduced verdict (when it can be certified).
pub const VERDICT_MAX_MODES: usize = 4;

/// A stability verdict, with the reduction it was computed on.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantVerdict {
    /// The verdict (for the full plant: directly, or through the certificate).
    pub stability: Stability,
    /// Indices of the plant's modes replaced by 1 in the loop the verdict was computed on
    /// (empty: the full plant).
    pub replaced_modes: Vec<usize>,
    /// `max_ω |T_r(jω)|·|F(jω) − 1|` of the certificate (< 1) when modes were replaced.
    pub certificate: Option<f64>,
}

/// The closed-loop verdict of `plant` with `controller` in feedback: on the full plant when
/// it has at most [`VERDICT_MAX_MODES`] modes; otherwise on the plant with its highest modes
/// replaced by 1, certified by small gain (module docs), falling back to the full plant when
/// the certificate fails.
///
/// # Errors
/// As [`OpenLoop::from_plant`] and [`OpenLoop::stability`].
pub fn plant_verdict(plant: &PlantModel, controller: &DelayTf) -> Result<PlantVerdict> {
    verdict_of(plant, controller, None)
}

/// [`plant_verdict`], with the full loop already formed when the caller has it.
fn verdict_of(
    plant: &PlantModel,
    controller: &DelayTf,
    open_loop: Option<&OpenLoop>,
) -> Result<PlantVerdict> {
    let full = || -> Result<PlantVerdict> {
        let stability = match open_loop {
            Some(ol) => ol.stability()?,
            None => OpenLoop::from_plant(plant, controller)?.stability()?,
        };
        Ok(PlantVerdict {
            stability,
            replaced_modes: Vec::new(),
            certificate: None,
        })
    };
    if plant.modes.len() <= VERDICT_MAX_MODES {
        return full();
    }
    let replaced: Vec<usize> = (VERDICT_MAX_MODES..plant.modes.len()).collect();
    let reduced = PlantModel {
        modes: plant.modes[..VERDICT_MAX_MODES].to_vec(),
        ..plant.clone()
    };
    let reduced_loop = OpenLoop::from_plant(&reduced, controller)?;
    let certificate = super::band::small_gain(
        |w| reduced_loop.freq_response(w),
        &plant.modes[VERDICT_MAX_MODES..],
        plant.max_freq_rad_s(),
    );
    if certificate.is_nan() || certificate >= 1.0 {
        return full();
    }
    Ok(PlantVerdict {
        stability: reduced_loop.stability()?,
        replaced_modes: replaced,
        certificate: Some(certificate),
    })
}

/// The step of [`loop_analysis`] that failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopStep {
    /// Forming `G = P·C` ([`OpenLoop::from_plant`]).
    OpenLoop,
    /// The margins ([`OpenLoop::margins_adaptive`]).
    Margins,
    /// The closed-loop verdict ([`plant_verdict`]).
    Verdict,
}

impl std::fmt::Display for LoopStep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::OpenLoop => "open loop",
            Self::Margins => "margins",
            Self::Verdict => "stability verdict",
        })
    }
}

/// A continuous controller's loop with a plant, analysed: the open loop, its margins and
/// the closed-loop verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousLoop {
    /// `G = P·C`.
    pub open_loop: OpenLoop,
    /// Every crossing and margin, from the adaptive grid ([`FreqGrid::adaptive`]).
    pub margins: Margins,
    /// The verdict, reduced and certified for many modes ([`plant_verdict`]).
    pub verdict: PlantVerdict,
}

/// The one sequence every continuous loop is judged by (the design stage, `flexarm design`,
/// the tuner): `G = P·C`, its margins on the adaptive grid ([`FreqGrid::adaptive`]: the
/// dense grid's crossings and values to 1e-6 relative at a tenth of the cost), then the
/// verdict ([`plant_verdict`]: on the full loop up to [`VERDICT_MAX_MODES`] modes, reduced
/// and certified beyond).
///
/// # Errors
/// The step that failed and its error.
pub fn loop_analysis(
    plant: &PlantModel,
    controller: &DelayTf,
) -> std::result::Result<ContinuousLoop, (LoopStep, Error)> {
    let open_loop = OpenLoop::from_plant(plant, controller).map_err(|e| (LoopStep::OpenLoop, e))?;
    let (margins, _evaluations) = open_loop
        .margins_adaptive(&FreqGrid::adaptive())
        .map_err(|e| (LoopStep::Margins, e))?;
    let verdict =
        verdict_of(plant, controller, Some(&open_loop)).map_err(|e| (LoopStep::Verdict, e))?;
    Ok(ContinuousLoop {
        open_loop,
        margins,
        verdict,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{DesignParams, SmithDesign};
    use crate::plant_model::FlexMode;

    /// The paper's plant with extra high, nearly cancelling modes (a long chain's).
    fn long_chain(extra: usize) -> PlantModel {
        let mut p = PlantModel::paper();
        for k in 0..extra {
            let w = 400.0 * 1.8f64.powi(k as i32);
            let z = 0.1 + 0.1 * k as f64;
            p.modes.push(FlexMode {
                antiresonance_rad_s: w * 0.995,
                antiresonance_damping: z * 0.995,
                resonance_rad_s: w,
                resonance_damping: z,
            });
        }
        p
    }

    #[test]
    fn few_modes_use_the_full_plant() {
        let p = PlantModel::paper();
        let d = SmithDesign::new(&DesignParams::for_plant(&p)).expect("design");
        let v = plant_verdict(&p, &d.c1()).expect("verdict");
        assert!(v.replaced_modes.is_empty() && v.certificate.is_none());
        assert!(v.stability.is_stable());
    }

    #[test]
    fn many_nearly_cancelling_modes_are_certified_and_stable() {
        let p = long_chain(6);
        let model = PlantModel::paper();
        let d = SmithDesign::new(&DesignParams::for_plant(&model)).expect("design");
        let v = plant_verdict(&p, &d.c1()).expect("verdict");
        assert_eq!(v.replaced_modes, (4..7).collect::<Vec<_>>());
        let c = v.certificate.expect("certified");
        assert!(c < 0.1, "certificate {c}");
        assert!(v.stability.is_stable(), "{v:?}");
    }

    #[test]
    fn the_reduced_count_equals_the_full_count_where_both_are_reliable() {
        // Five modes: the full χ is still well conditioned, so both verdicts can be compared,
        // for a stable loop and for the same controller with 4× the gain (unstable).
        let p = long_chain(4);
        let model = PlantModel::paper();
        let d = SmithDesign::new(&DesignParams::for_plant(&model)).expect("design");
        for gain in [1.0, 4.0] {
            let c = d.c1().scale(gain);
            let v = plant_verdict(&p, &c).expect("verdict");
            let full = OpenLoop::from_plant(&p, &c)
                .expect("loop")
                .stability()
                .expect("full verdict");
            assert_eq!(v.replaced_modes, vec![4], "gain {gain}");
            assert_eq!(
                v.stability.unstable_poles, full.unstable_poles,
                "gain {gain}: {v:?} vs {full:?}"
            );
        }
        let unstable = plant_verdict(&p, &d.c1().scale(4.0)).expect("verdict");
        assert!(!unstable.stability.is_stable());
    }

    /// The one sequence: the adaptive margins of `P·C`, then the verdict of
    /// [`plant_verdict`] (full loop for few modes, reduced and certified for many).
    #[test]
    fn the_loop_analysis_is_margins_then_the_plant_verdict() {
        let model = PlantModel::paper();
        let d = SmithDesign::new(&DesignParams::for_plant(&model)).expect("design");
        for p in [model.clone(), long_chain(6)] {
            let a = loop_analysis(&p, &d.c1()).expect("analysis");
            let ol = OpenLoop::from_plant(&p, &d.c1()).expect("loop");
            let (margins, _) = ol.margins_adaptive(&FreqGrid::adaptive()).expect("margins");
            assert_eq!(a.open_loop, ol);
            assert_eq!(a.margins, margins);
            assert_eq!(a.verdict, plant_verdict(&p, &d.c1()).expect("verdict"));
        }
        assert!(
            loop_analysis(&long_chain(6), &d.c1()).is_ok_and(|a| a.verdict.certificate.is_some())
        );
        let bad = PlantModel {
            gain: -1.0,
            ..model
        };
        let (step, _) = loop_analysis(&bad, &d.c1()).expect_err("a negative gain");
        assert_eq!(step, LoopStep::OpenLoop);
        assert_eq!(LoopStep::Verdict.to_string(), "stability verdict");
    }
}
