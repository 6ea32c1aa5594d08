//! A designed controller as `flexarm-export`'s plain inputs: the discrete controller the
//! run steps ([`exportable`]) and the facts its document records ([`exported`]: the design
//! as `run --json` prints it, the margins with the scenario's verdict rule).
//!
//! ```text
//! ControllerDesign ─ exportable(dt) ─▶ ExportSpec ─┬─ flexarm_export::spec_to_json ─▶ JSON
//!                  ─ exported ─▶ ExportedDesign ───┘
//!                                      ExportSpec ─── flexarm_export::to_c ─▶ C99
//! ```

use flexarm_export::{ExportSpec, ExportedDesign, ModelSource};
use serde_json::Value;

use crate::design::{ControllerDesign, DesignKind};
use crate::error::{Error, Result};
use crate::pipeline::design_json;
use crate::verdict::LoopVerdict;

/// The discrete controller of a design, or why there is none.
///
/// # Errors
/// [`Error::Export`] for an external program; the discretisation's errors.
pub fn exportable(design: &ControllerDesign, dt_s: f64) -> Result<ExportSpec> {
    design.discrete_spec(dt_s)?.ok_or_else(|| Error::Export {
        message: format!(
            "controller `{}` is kind \"{}\": an external program has no discrete controller to export (export writes proposed, baseline, pid, transfer_function and state_space controllers)",
            design.name,
            design.kind.name()
        ),
    })
}

/// What the export document records of `design` besides its discrete controller.
///
/// # Errors
/// [`Error::Export`] when the margins do not serialise.
pub fn exported(design: &ControllerDesign) -> Result<ExportedDesign<'_>> {
    let kind = match &design.kind {
        DesignKind::Proposed(d) => flexarm_export::DesignKind::Proposed(d),
        DesignKind::Baseline(t) => flexarm_export::DesignKind::Baseline(t),
        _ => flexarm_export::DesignKind::Other,
    };
    let margins_json = design
        .analysis
        .as_ref()
        .map(|a| {
            serde_json::to_value(a.margins.summary())
                .map(|m| LoopVerdict::of_analysis(a).margins_json(m))
                .map_err(|e| Error::Export {
                    message: format!("cannot serialise: {e}"),
                })
        })
        .transpose()?;
    Ok(ExportedDesign {
        name: &design.name,
        kind,
        design_json: design_json(design),
        model: &design.model,
        margins_json,
        stable: design.analysis.as_ref().map(|a| a.stability.is_stable()),
    })
}

/// The JSON document of a designed controller at `dt_s`, designed on a model from
/// `source`: [`exportable`], [`exported`], then [`flexarm_export::spec_to_json`].
///
/// # Errors
/// As [`exportable`] and [`exported`]; the export's errors ([`Error::Export`],
/// [`Error::Control`]).
pub fn to_json(design: &ControllerDesign, dt_s: f64, source: &ModelSource) -> Result<Value> {
    let spec = exportable(design, dt_s)?;
    Ok(flexarm_export::spec_to_json(
        &exported(design)?,
        &spec,
        dt_s,
        source,
    )?)
}
