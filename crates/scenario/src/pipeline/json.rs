//! The JSON of `run --json` and `identify --json` (keys are stable and tested).

use serde_json::{Value, json};

use flexarm_control::PlantModel;
use flexarm_ident::RelativeErrors;

use super::{Expectation, IdentOutcome, RunResult};
use crate::design::{ControllerDesign, DesignKind};
use crate::scene::CaseKind;

/// A finite number, else JSON `null` (a metric that does not apply or was not reached).
pub(crate) fn num(x: Option<f64>) -> Value {
    match x {
        Some(v) if v.is_finite() => json!(v),
        _ => Value::Null,
    }
}

/// The JSON of any domain type that serialises itself (`null` if it cannot be represented).
fn value_of<T: serde::Serialize>(x: &T) -> Value {
    serde_json::to_value(x).unwrap_or(Value::Null)
}

/// A model as the JSON object of `identify --json`: `gain`, `delay_s`, `motor`, `modes[]`
/// (the model type's own serde form).
#[must_use]
pub fn model_json(m: &PlantModel) -> Value {
    value_of(m)
}

/// `(identified − nominal)/|nominal|` in the shape of [`model_json`] (the first
/// `min(len)` modes; a zero nominal value gives `null`): [`RelativeErrors`]'s serde form.
#[must_use]
pub fn relative_error_json(identified: &PlantModel, nominal: &PlantModel) -> Value {
    value_of(&RelativeErrors::new(identified, nominal))
}

/// `nominal`, `identified` (the nominal model when no experiment ran) and `relative_error`.
#[must_use]
pub fn identification_json(ident: &IdentOutcome) -> Value {
    let identified = ident.identified_model();
    json!({
        "nominal": model_json(&ident.nominal),
        "identified": model_json(identified),
        "relative_error": relative_error_json(identified, &ident.nominal),
        "experiment": ident.identified.is_some(),
    })
}

/// `{"kind": kind, …fields of v}`.
fn with_kind(kind: &str, v: Value) -> Value {
    let mut map = serde_json::Map::new();
    map.insert("kind".into(), json!(kind));
    if let Value::Object(fields) = v {
        map.extend(fields);
    }
    Value::Object(map)
}

/// A design as JSON: the model, `b`, `c`, `d`, prefilter / tuning, margins, stability.
#[must_use]
pub fn design_json(d: &ControllerDesign) -> Value {
    let m = &d.margins;
    let specific = match &d.kind {
        DesignKind::Proposed(s) => {
            let mut v = with_kind("proposed", value_of(&s.summary()));
            v["prefilter"] = json!({
                "tau_s": num(s.prefilter_tau_s()),
                "rule": s.prefilter_rule().as_str(),
                "reason": s.prefilter_rule().reason(),
            });
            v
        }
        DesignKind::Baseline(t) => with_kind("baseline", value_of(t)),
    };
    let mut v = json!({
        "name": d.name,
        "design": specific,
        "model": model_json(&d.model),
        "ignore_flexible_modes": d.ignores_flexible_modes,
        "design_modes": d.design_modes,
        "omitted_modes": d.omitted_modes.iter().map(|m| json!({
            "index": m.index,
            "reason": m.to_string(),
        })).collect::<Vec<_>>(),
        "torque_limit_nm": num(d.torque_limit_nm),
        "margins": value_of(&m.summary()),
        "stable": d.stability.is_stable(),
        "unstable_poles": d.stability.unstable_poles,
    });
    // Only for a controller the scene asked to tune (`tune = { … }`).
    if let Some((t, p)) = d
        .tuned
        .as_ref()
        .and_then(|t| t.plan.tune.as_ref().map(|p| (t, p)))
    {
        v["tuned"] = crate::tune::tuned_json(&p.spec, &t.outcome, t.pareto.as_deref());
    }
    v
}

/// A run as the JSON object of `run --json` (`runs[]`).
#[must_use]
pub fn run_json(r: &RunResult) -> Value {
    let m = &r.metrics;
    json!({
        "controller": r.controller,
        "case": r.case,
        "stable": r.stable,
        "settling_time_s": num(m.settling_time_s),
        "overshoot_pct": num(m.overshoot_pct),
        "rise_time_s": num(m.rise_time_s),
        "iae": num(m.iae),
        "disturbance_peak": num(m.disturbance_peak),
        "disturbance_peak_time_s": num(m.disturbance_peak_time_s),
        "recovery_time_s": num(m.recovery_time_s),
        "disturbance_residual": if r.kind == CaseKind::Step { Value::Null } else { num(m.residual) },
        "residual": num(m.residual),
        "diverged": r.sim.diverged(),
        "diverged_at_s": num(r.diverged().map(|d| d.0)),
        "growing": r.growing,
        "interrupted": r.interrupted,
    })
}

/// An expectation as JSON (`name`, `limit`, `value`, `ok`).
#[must_use]
pub fn expectation_json(e: &Expectation) -> Value {
    json!({"name": e.name, "limit": e.limit, "value": e.value, "ok": e.ok})
}
