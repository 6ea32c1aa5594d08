//! The uncertainty study of a scene's design, built in one place for `flexarm report`
//! (Figs. 10 and 12, `report.json`) and `flexarm analyze uncertainty --scene`, so that both
//! study the same model and give the same verdicts.
//!
//! ```text
//! ScenePlan + IdentOutcome ─ pipeline::design_one ─▶ ControllerDesign (proposed)
//!   └ uncertainty_study(design, settings) ─▶ UncertaintyStudy { P0 = the design's model,
//!        C = its C1, Fig. 12: the same parameters for the rigid model, the baseline's
//!        default tuning; model_source = model_source(plan, design, ident, backend) }
//!   └ uncertainty::compute ─▶ UncertaintyReport ─ verdicts_json ─▶ report.json / --json
//! ```

use serde_json::{Value, json};

use flexarm_control::analysis::FreqGrid;
use flexarm_control::{BaselineTuning, SmithDesign};
use flexarm_plant::Backend;
use flexarm_scenario::design::{ControllerDesign, DesignKind};
use flexarm_scenario::pipeline::{self, IdentOutcome};
use flexarm_scenario::plan::{ModelPlan, ScenePlan};
use std::sync::atomic::AtomicBool;

use super::uncertainty::{PARAMETERS, UncertaintyReport, UncertaintyStudy, model_text, verdict};
use crate::error::{Error, Result};

/// The study's knobs (those of `flexarm analyze uncertainty`'s flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UncertaintySettings {
    /// Relative variation v of each parameter.
    pub variation: f64,
    /// Number of seeded random combinations.
    pub random: usize,
    /// Their seed.
    pub seed: u64,
    /// Relative increase m of K and Td in the Fig. 12 check.
    pub mismatch: f64,
    /// Frequencies of test (23).
    pub freq_points: usize,
}

impl UncertaintySettings {
    /// What `flexarm report` uses (the paper's ±20 % and +25 %, 5000 frequencies).
    pub const REPORT: Self = Self {
        variation: 0.2,
        random: 0,
        seed: 1,
        mismatch: 0.25,
        freq_points: 5000,
    };

    /// As JSON (the flag names without dashes).
    #[must_use]
    pub fn to_json(&self) -> Value {
        json!({
            "variation": self.variation, "random": self.random, "seed": self.seed,
            "mismatch": self.mismatch, "freq_points": self.freq_points,
        })
    }
}

/// The first proposed design of a run: the one the report's robustness figures study.
#[must_use]
pub fn first_proposed(designs: &[ControllerDesign]) -> Option<(&ControllerDesign, &SmithDesign)> {
    designs.iter().find_map(|d| match &d.kind {
        DesignKind::Proposed(s) => Some((d, &**s)),
        _ => None,
    })
}

/// Where a design's model comes from, in words, e.g. "the identified model of “proposed”
/// (model = "identified": fitted to the scene's experiment on the linear backend)".
#[must_use]
pub fn model_source(
    plan: &ScenePlan,
    design: &ControllerDesign,
    ident: &IdentOutcome,
    backend: Backend,
) -> String {
    let name = format!("“{}”", design.name);
    let Some(c) = plan.controllers.iter().find(|c| c.name == design.name) else {
        return format!("the design model of {name}");
    };
    let mut s = match (&c.model, &ident.identified) {
        (ModelPlan::Identified, Some(_)) => format!(
            "the identified model of {name} (model = \"identified\": fitted to the scene's \
             experiment on the {} backend)",
            backend.as_str()
        ),
        (ModelPlan::Identified, None) => format!(
            "the plant's nominal model ({name} has model = \"identified\" but the scene plans \
             no experiment)"
        ),
        (ModelPlan::Nominal, _) => {
            format!("the plant's nominal model ({name}, model = \"nominal\")")
        }
        (ModelPlan::Explicit(_), _) => format!("the scene's explicit model of {name}"),
    };
    if c.gain_hat.is_some() || c.delay_hat_s.is_some() {
        s.push_str(", with the controller's gain_hat / delay_hat_s");
    }
    s
}

/// The uncertainty study of a proposed design: `P0` its model, `C` its `C1`; Fig. 12 the same
/// design parameters for the rigid model and the baseline's default tuning for `K̂, T̂d`.
///
/// # Errors
/// [`Error::Control`] when the rigid design or the baseline cannot be formed.
pub fn uncertainty_study(
    design: &ControllerDesign,
    smith: &SmithDesign,
    model_source: String,
    settings: &UncertaintySettings,
    stop: Option<&'static AtomicBool>,
) -> Result<UncertaintyStudy> {
    let controller = design.feedback()?;
    let mut rigid_params = smith.params().clone();
    rigid_params.r0_hat = None;
    rigid_params.prefilter = flexarm_control::Prefilter::None;
    let rigid = SmithDesign::new(&rigid_params)
        .map_err(|e| Error::control("proposed design for the rigid model", e))?;
    let baseline = BaselineTuning::default_for(design.model.gain, design.model.delay_s)
        .and_then(|b| b.feedback_controller())
        .map_err(|e| Error::control("baseline controller", e))?;
    Ok(UncertaintyStudy {
        nominal: design.model.clone(),
        model_source,
        controller,
        variation: settings.variation,
        random: settings.random,
        seed: settings.seed,
        mismatch: settings.mismatch,
        grid: FreqGrid {
            points: settings.freq_points,
            ..FreqGrid::default()
        },
        rigid_controllers: vec![
            ("proposed".to_string(), rigid.c1()),
            ("baseline".to_string(), baseline),
        ],
        stop,
    })
}

/// The model an uncertainty study used: `source` (words), `text` ([`model_text`]) and
/// `parameters` (the model's JSON form, as `identify --json` writes models).
#[must_use]
pub fn model_json(r: &UncertaintyReport) -> Value {
    json!({
        "source": r.model_source,
        "text": model_text(&r.nominal),
        "parameters": pipeline::model_json(&r.nominal),
    })
}

/// Every verdict of an uncertainty study, in one shape for `report.json` and
/// `analyze uncertainty --json`: `model` ([`model_json`]), `single[]` (parameter, factor,
/// passed, `min_ratio`), `mismatch[]` (controller, passed, `min_ratio`, `worst_freq_rad_s`).
#[must_use]
pub fn verdicts_json(r: &UncertaintyReport) -> Value {
    let finite = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    json!({
        "model": model_json(r),
        "single": r.perturbations.iter().filter_map(|p| p.parameter.map(|k| json!({
            "parameter": PARAMETERS[k].0,
            "factor": p.factors[k],
            "passed": p.test.passed,
            "verdict": verdict(&p.test),
            "min_ratio": finite(p.test.min_ratio),
        }))).collect::<Vec<_>>(),
        "mismatch": r.mismatch.iter().map(|m| json!({
            "controller": m.controller,
            "passed": m.test.passed,
            "verdict": verdict(&m.test),
            "min_ratio": finite(m.test.min_ratio),
            "worst_freq_rad_s": m.test.worst_freq_rad_s,
        })).collect::<Vec<_>>(),
    })
}
