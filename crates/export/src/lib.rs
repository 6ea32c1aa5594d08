//! # flexarm-export
//!
//! `flexarm export`: the discrete controller a run would use, as JSON (any language) and as
//! dependency-free C99 (`NAME.h`, `NAME.c`: `NAME_init`, `NAME_reset`, `NAME_step`, no
//! allocation).
//!
//! ```text
//! ControllerDesign ─ discrete_spec(dt) ─▶ ExportSpec ─┬─ spec_to_json ──▶ NAME.json ─ from_json ─▶ same controller
//!   (the scenario's)  ─ exported ─▶ ExportedDesign ───┘
//!                                         ExportSpec ─── to_c ─────────▶ NAME.h + NAME.c
//! ```
//!
//! The crate sits below the scenario layer: it takes control's discrete controllers
//! ([`ExportSpec`]) and plain facts about their design ([`ExportedDesign`], which the
//! scenario fills in from its `ControllerDesign`), so reading a document back and writing C
//! need neither the scenario nor the plant.
//!
//! The JSON holds `format` (= [`FORMAT`]), the controller's name, `dt_s`, the discrete
//! controller exactly as the run steps it (`controller`), the design (`design`: the same
//! object as `run --json` prints, and `design_parameters`: what the design was computed
//! from), the model it was designed on (`model`), where that model came from
//! (`model_source`, see [`ModelSource`]) and the margins on the plant's nominal model.
//! The controller kinds:
//! - `pid`: the parameters and the discrete coefficients;
//! - `lti`: every block's matrices or `z⁻¹` polynomials, the delay and the limit;
//! - `proposed`: the prefilter `H`, `C0_d` and `R̂ε⁻¹` as discrete state spaces, `K̂`, the
//!   FIR window's taps and the limit ([`flexarm_control::realtime::SmithDiscrete`]);
//! - `baseline`: the tuning, `Kr`, `M` as a discrete state space, the window's taps and the
//!   limit ([`flexarm_control::realtime::BaselineDiscrete`]).
//!
//! Reading back ([`controller_from_json`]) builds the controller from these matrices (not
//! from the design), so it steps bit for bit as the run's. The C code performs the same
//! floating-point operations in the same order as the Rust `step` (compile without
//! `-ffast-math`; `-std=c99` keeps contractions off), so both agree to rounding (a test
//! requires 1e-9 over 60 s at 1 kHz).
//!
//! Format history: `/1` had the kinds `pid` and `lti`; `/2` adds `proposed`, `baseline`,
//! `design`, `design_parameters` and `model_source` (a `/1` document still reads back).

mod c;
mod c_builtin;
mod design;
mod error;

pub use c::to_c;
pub use design::{DesignKind, ExportSpec, ExportedDesign};
pub use error::{Error, Result};

use flexarm_control::realtime::{
    BaselineDiscrete, DiscreteBaseline, DiscreteLti, DiscretePid, DiscreteSmith, LtiSpec, PidSpec,
    RealTimeController, SmithDiscrete, SmithSpec,
};
use flexarm_control::tf::Tf;
use serde_json::{Value, json};

/// The export format's name and version.
pub const FORMAT: &str = "flexarm-controller-export/2";

/// The earlier version [`spec_from_json`] still reads (kinds `pid` and `lti`).
pub const FORMAT_V1: &str = "flexarm-controller-export/1";

fn invalid(message: impl Into<String>) -> Error {
    Error::Export {
        message: message.into(),
    }
}

/// Where the model a controller was designed on came from (`model_source` in the JSON).
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSource {
    /// Fitted to the scene's identification experiment, run as `flexarm run` runs it.
    Identified {
        /// The backend the experiment ran on.
        backend: String,
        /// The experiment's sensor seed.
        seed: u64,
    },
    /// `model = "identified"` in a scene without an experiment: the plant's nominal model.
    NominalWithoutExperiment,
    /// The plant's nominal (analytic linear) model.
    Nominal,
    /// The scene's explicit model.
    Explicit,
}

impl ModelSource {
    /// The JSON object: `kind` and a sentence.
    #[must_use]
    pub fn to_json(&self) -> Value {
        match self {
            Self::Identified { backend, seed } => json!({
                "kind": "identified",
                "backend": backend,
                "seed": seed,
                "text": format!("identified: the scene's experiment on the {backend} backend (seed {seed}), fitted as `flexarm run` does"),
            }),
            Self::NominalWithoutExperiment => json!({
                "kind": "nominal",
                "text": "model = \"identified\" but the scene plans no experiment: the plant's nominal model (as `flexarm run` uses)",
            }),
            Self::Nominal => json!({
                "kind": "nominal",
                "text": "the plant's nominal (analytic linear) model",
            }),
            Self::Explicit => json!({
                "kind": "explicit",
                "text": "the scene's explicit model",
            }),
        }
    }
}

/// A continuous transfer function as `{num, den}`, ascending powers of `s`.
fn tf_json(tf: &Tf) -> Value {
    json!({ "num": tf.num.coeffs(), "den": tf.den.coeffs() })
}

/// How [`DiscreteSmith::new`] discretises `C0`: designed in discrete time with a
/// disturbance frequency, else the zero-order hold.
fn c0_discretisation(disturbance_freq_rad_s: Option<f64>) -> &'static str {
    if disturbance_freq_rad_s.is_some() {
        "designed in discrete time: the nominal discrete loop's poles are the design's mapped by z = e^{p dt}, type 1 and the internal model of ωd exact"
    } else {
        "zoh"
    }
}

/// What a built-in design was computed from (besides the model), for the JSON.
fn design_parameters(design: &ExportedDesign<'_>) -> Result<Value> {
    Ok(match design.kind {
        DesignKind::Proposed(d) => json!({
            "params": to_value(d.params())?,
            "c0_s": tf_json(&d.c0()),
            "r_eps_inv_s": tf_json(&d.r_eps_inv()),
            "prefilter_s": d.prefilter_tau_s().map(|_| tf_json(&d.prefilter())),
            "disturbance_freq_rad_s": d.disturbance_freq_rad_s(),
            "c0_discretisation": c0_discretisation(SmithSpec::from_design(d).disturbance_freq_rad_s),
            "r_eps_inv_discretisation": "tustin",
            "prefilter_discretisation": d.prefilter_tau_s().map(|_| "zoh"),
        }),
        DesignKind::Baseline(t) => json!({
            "tuning": to_value(t)?,
            "m_s": tf_json(&t.m()),
            "m_discretisation": "tustin",
        }),
        DesignKind::Other => Value::Null,
    })
}

/// The JSON document of a designed controller whose discrete controller at `dt_s` is
/// `spec`, designed on a model from `source`.
///
/// # Errors
/// A PID's coefficients the control crate refuses; a value that does not serialise.
pub fn spec_to_json(
    design: &ExportedDesign<'_>,
    spec: &ExportSpec,
    dt_s: f64,
    source: &ModelSource,
) -> Result<Value> {
    let controller = match spec {
        ExportSpec::Pid(p) => {
            let k = p
                .coefficients(dt_s)
                .map_err(|e| Error::control("export", e))?;
            json!({ "kind": "pid", "parameters": to_value(p)?, "coefficients": to_value(&k)? })
        }
        ExportSpec::Lti(l) => json!({ "kind": "lti", "lti": to_value(l)? }),
        ExportSpec::Proposed(s) => json!({
            "kind": "proposed",
            "proposed": to_value(s)?,
            "window_s": s.window.window_s(dt_s),
        }),
        ExportSpec::Baseline(b) => json!({
            "kind": "baseline",
            "baseline": to_value(b)?,
            "window_s": b.window.window_s(dt_s),
        }),
    };
    Ok(json!({
        "format": FORMAT,
        "name": design.name,
        "dt_s": dt_s,
        "controller": controller,
        "design": design.design_json,
        "design_parameters": design_parameters(design)?,
        "model": to_value(&design.model)?,
        "model_source": source.to_json(),
        "margins": design.margins_json,
        "stable": design.stable,
    }))
}

fn to_value<T: serde::Serialize>(v: &T) -> Result<Value> {
    serde_json::to_value(v).map_err(|e| invalid(format!("cannot serialise: {e}")))
}

/// The discrete controller of an exported JSON document.
///
/// # Errors
/// [`Error::Export`] for another format, a missing or malformed field, or a controller the
/// control crate refuses.
pub fn spec_from_json(v: &Value) -> Result<(ExportSpec, f64)> {
    let format = v.get("format").and_then(Value::as_str);
    if format != Some(FORMAT) && format != Some(FORMAT_V1) {
        return Err(invalid(format!(
            "not a {FORMAT} (or {FORMAT_V1}) document (field `format`)"
        )));
    }
    let dt_s = v
        .get("dt_s")
        .and_then(Value::as_f64)
        .ok_or_else(|| invalid("field `dt_s` missing"))?;
    let c = v
        .get("controller")
        .ok_or_else(|| invalid("field `controller` missing"))?;
    fn parse<T: serde::de::DeserializeOwned>(c: &Value, key: &str) -> Result<T> {
        let v = c
            .get(key)
            .cloned()
            .ok_or_else(|| invalid(format!("field `controller.{key}` missing")))?;
        serde_json::from_value::<T>(v).map_err(|e| invalid(format!("`controller.{key}`: {e}")))
    }
    let kind = c.get("kind").and_then(Value::as_str);
    let spec = match kind {
        Some("pid") => ExportSpec::Pid(parse::<PidSpec>(c, "parameters")?),
        Some("lti") => ExportSpec::Lti(parse::<LtiSpec>(c, "lti")?),
        Some("proposed") if format == Some(FORMAT) => {
            ExportSpec::Proposed(parse::<SmithDiscrete>(c, "proposed")?)
        }
        Some("baseline") if format == Some(FORMAT) => {
            ExportSpec::Baseline(parse::<BaselineDiscrete>(c, "baseline")?)
        }
        Some(k @ ("proposed" | "baseline")) => {
            return Err(invalid(format!(
                "controller kind \"{k}\" needs format {FORMAT}; a {FORMAT_V1} document has the kinds \"pid\" and \"lti\""
            )));
        }
        Some(k) => {
            return Err(invalid(format!(
                "unknown controller kind \"{k}\" (field `controller.kind`: \"pid\", \"lti\", \"proposed\" or \"baseline\")"
            )));
        }
        None => return Err(invalid("field `controller.kind` missing (or not a string)")),
    };
    let inner_dt = match &spec {
        ExportSpec::Pid(_) => None,
        ExportSpec::Lti(l) => Some(l.dt_s),
        ExportSpec::Proposed(s) => Some(s.dt_s),
        ExportSpec::Baseline(b) => Some(b.dt_s),
    };
    if let Some(inner) = inner_dt
        && (inner - dt_s).abs() > 1e-12 * dt_s
    {
        return Err(invalid(format!(
            "`dt_s` = {dt_s} differs from the controller's `dt_s` = {inner}"
        )));
    }
    Ok((spec, dt_s))
}

/// A running controller from an exported JSON document.
///
/// # Errors
/// As [`spec_from_json`].
pub fn controller_from_json(v: &Value) -> Result<Box<dyn RealTimeController + Send>> {
    let (spec, dt_s) = spec_from_json(v)?;
    let e = |e| Error::control("export", e);
    Ok(match spec {
        ExportSpec::Pid(p) => Box::new(DiscretePid::new(&p, dt_s).map_err(e)?),
        ExportSpec::Lti(l) => Box::new(DiscreteLti::new(&l).map_err(e)?),
        ExportSpec::Proposed(s) => Box::new(DiscreteSmith::from_discrete(&s).map_err(e)?),
        ExportSpec::Baseline(b) => Box::new(DiscreteBaseline::from_discrete(&b).map_err(e)?),
    })
}

#[cfg(test)]
mod tests;
