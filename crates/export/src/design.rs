//! What the export takes: the discrete controller ([`ExportSpec`], control's types) and
//! plain facts about its design ([`ExportedDesign`]), filled in by the scenario layer.

use flexarm_control::design::SmithDesign;
use flexarm_control::realtime::{BaselineDiscrete, LtiSpec, PidSpec, SmithDiscrete};
use flexarm_control::{BaselineTuning, PlantModel};
use serde_json::Value;

/// A linear discrete controller as `flexarm export` writes it.
#[derive(Debug, Clone, PartialEq)]
pub enum ExportSpec {
    /// A PID (its discrete coefficients follow from the parameters and `dt`).
    Pid(PidSpec),
    /// A transfer function or state space, discretised.
    Lti(LtiSpec),
    /// The proposed design's discrete controller, block by block.
    Proposed(SmithDiscrete),
    /// The baseline's discrete controller.
    Baseline(BaselineDiscrete),
}

/// The design a built-in controller was computed from (`design_parameters` in the JSON).
#[derive(Debug, Clone, Copy)]
pub enum DesignKind<'a> {
    /// The paper's design.
    Proposed(&'a SmithDesign),
    /// The reconstructed baseline.
    Baseline(&'a BaselineTuning),
    /// Any other kind (PID, transfer function, state space): no design parameters.
    Other,
}

/// What the document says about a designed controller besides its discrete controller.
#[derive(Debug, Clone)]
pub struct ExportedDesign<'a> {
    /// The controller's name (the scene's).
    pub name: &'a str,
    /// The design it was computed from, for a built-in kind.
    pub kind: DesignKind<'a>,
    /// The design as `run --json` prints it (`design` in the document).
    pub design_json: Value,
    /// The model it was designed on.
    pub model: &'a PlantModel,
    /// The margins on the plant's nominal model, with `closed_loop_stable` beside them
    /// (`None`: not analysed).
    pub margins_json: Option<Value>,
    /// The nominal closed loop's verdict (`None`: not analysed).
    pub stable: Option<bool>,
}
