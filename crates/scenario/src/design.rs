//! Designing a planned controller: the model (identified, nominal or explicit, with the
//! overrides) → the paper's design or the baseline's tuning → the feedback controller's
//! open loop on the plant's nominal model → margins and stability verdict (exact delay).
//!
//! ```text
//! ControllerPlan ─ design_model(nominal, identified) ─▶ PlantModel
//!   ├ Tuning::Proposed ─ DesignParams ─▶ SmithDesign ─ c1() ─┐
//!   └ Tuning::Baseline ─ BaselineTuning ─ feedback_controller() ─┤
//!                          OpenLoop::from_plant(nominal, C) ◀────┘ ─▶ Margins, Stability
//! ```

use flexarm_control::analysis::{FreqGrid, Margins, OpenLoop, Stability, check_admissible};
use flexarm_control::design::{DesignParams, R0Hat, SmithDesign};
use flexarm_control::realtime::{DiscreteBaseline, DiscreteSmith, RealTimeController, SmithSpec};
use flexarm_control::reduction::{OmittedMode, design_modes};
use flexarm_control::{BaselineTuning, DelayTf, PlantModel};

use crate::error::{Error, Result};
use crate::plan::{ControllerPlan, Tuning};

/// The band over which an omitted (over-damped) mode's effect on `R0` is reported (rad/s):
/// well above every loop crossover of the shipped designs (a few rad/s) and below the arm's
/// first flexible mode of the paper (115 rad/s).
pub const DESIGN_BAND_RAD_S: f64 = 100.0;

/// What a controller was designed as.
#[derive(Debug, Clone)]
pub enum DesignKind {
    /// The paper's design.
    Proposed(Box<SmithDesign>),
    /// The reconstructed baseline.
    Baseline(BaselineTuning),
}

/// One designed controller with its analysis on the nominal model.
#[derive(Debug, Clone)]
pub struct ControllerDesign {
    /// Name from the scene.
    pub name: String,
    /// The model it was designed from, after the overrides.
    pub model: PlantModel,
    /// Whether the design ignores the motor pair and the flexible modes (`R̂ = 1`).
    pub ignores_flexible_modes: bool,
    /// Indices (in `model.modes`) of the modes `R̂0` models.
    pub design_modes: Vec<usize>,
    /// The modes `R̂0` leaves out (over-damped), each with its effect on `R0` below
    /// [`DESIGN_BAND_RAD_S`].
    pub omitted_modes: Vec<OmittedMode>,
    /// The design.
    pub kind: DesignKind,
    /// Controller torque limit (N·m).
    pub torque_limit_nm: Option<f64>,
    /// The feedback controller's loop on the plant's nominal model (exact delay): what the
    /// margins, the stability verdict and the report's figures are computed from.
    pub open_loop: OpenLoop,
    /// Margins of that loop.
    pub margins: Margins,
    /// Closed-loop stability verdict of that loop.
    pub stability: Stability,
    /// When the scene asked for tuning (`tune = { … }`): the search's result.
    pub tuned: Option<Box<crate::tune::Tuned>>,
}

impl ControllerDesign {
    /// A fresh discrete controller at `dt_s`.
    ///
    /// # Errors
    /// [`Error::Control`] for a design that cannot be realised at `dt_s`.
    pub fn controller(&self, dt_s: f64) -> Result<Box<dyn RealTimeController + Send>> {
        let ctx = || format!("controller `{}` at dt_s = {dt_s}", self.name);
        Ok(match &self.kind {
            DesignKind::Proposed(d) => Box::new(
                DiscreteSmith::new(
                    &SmithSpec::from_design(d).with_torque_limit(self.torque_limit_nm),
                    dt_s,
                )
                .map_err(|e| Error::control(ctx(), e))?,
            ),
            DesignKind::Baseline(t) => Box::new(
                DiscreteBaseline::new(t, dt_s, self.torque_limit_nm)
                    .map_err(|e| Error::control(ctx(), e))?,
            ),
        })
    }

    /// The feedback controller `C(s)` whose loop with the plant is analysed (the proposed
    /// design's `C1`, the baseline's equivalent feedback controller).
    ///
    /// # Errors
    /// [`Error::Control`] when the baseline's feedback controller cannot be formed.
    pub fn feedback(&self) -> Result<DelayTf> {
        match &self.kind {
            DesignKind::Proposed(d) => Ok(d.c1()),
            DesignKind::Baseline(t) => t
                .feedback_controller()
                .map_err(|e| Error::control(format!("controller `{}`", self.name), e)),
        }
    }
}

/// Designs one planned controller from its model and analyses it on `nominal`.
///
/// # Errors
/// [`Error::Control`] naming the controller and, where known, the scene field: a design the
/// control crate refuses, or a failed analysis.
pub fn design_controller(
    c: &ControllerPlan,
    nominal: &PlantModel,
    identified: Option<&PlantModel>,
) -> Result<ControllerDesign> {
    let ctx = || format!("controller[{}] `{}`", c.index, c.name);
    let fail = |what: &str, e: flexarm_control::Error| Error::Control {
        context: format!("{}{what}", ctx()),
        field: Some(c.field_of(&e)),
        cause: e,
    };
    let model = c.design_model(nominal, identified);
    // Only the proposed design models R0, and only when it does not ignore the modes.
    let models_r0 = matches!(c.tuning, Tuning::Proposed(_)) && !c.ignore_flexible_modes;
    let reduced = if models_r0 {
        Some(design_modes(&model, DESIGN_BAND_RAD_S).map_err(|e| fail(": model", e))?)
    } else {
        None
    };
    let (kind, feedback) = match c.tuning {
        Tuning::Proposed(p) => {
            let params = DesignParams {
                a: p.a,
                e: p.e,
                f: p.f,
                disturbance_freq_rad_s: p.disturbance_freq_rad_s,
                gain_hat: model.gain,
                delay_hat_s: model.delay_s,
                r0_hat: reduced.as_ref().map(|r| R0Hat::from_model(&r.model)),
                epsilon_s: p.epsilon_s,
                prefilter: p.prefilter,
            };
            // Refuse what the exact-delay analysis cannot bound (named parameter and limit).
            check_admissible(&params, nominal).map_err(|e| fail("", e))?;
            let design = SmithDesign::new(&params).map_err(|e| fail("", e))?;
            let c1 = design.c1();
            (DesignKind::Proposed(Box::new(design)), c1)
        }
        Tuning::Baseline(o) => {
            let mut t =
                BaselineTuning::default_for(model.gain, model.delay_s).map_err(|e| fail("", e))?;
            if let Some(v) = o.tr_s {
                t.tr_s = v;
            }
            if let Some(v) = o.k0 {
                t.k0 = v;
            }
            if let Some(v) = o.td_s {
                t.td_s = v;
            }
            if let Some(v) = o.n {
                t.n = v;
            }
            let fb = t.feedback_controller().map_err(|e| fail("", e))?;
            (DesignKind::Baseline(t), fb)
        }
    };
    let open_loop = OpenLoop::from_plant(nominal, &feedback)
        .map_err(|e| fail(": open loop on the nominal model", e))?;
    let (margins, _evaluations) = open_loop
        .margins_adaptive(&FreqGrid::adaptive())
        .map_err(|e| fail(": margins", e))?;
    let stability = open_loop
        .stability()
        .map_err(|e| fail(": stability verdict", e))?;
    Ok(ControllerDesign {
        name: c.name.clone(),
        model,
        ignores_flexible_modes: c.ignore_flexible_modes,
        design_modes: reduced.as_ref().map_or_else(Vec::new, |r| r.kept.clone()),
        omitted_modes: reduced.map_or_else(Vec::new, |r| r.omitted),
        kind,
        torque_limit_nm: c.torque_limit_nm,
        open_loop,
        margins,
        stability,
        tuned: None,
    })
}
