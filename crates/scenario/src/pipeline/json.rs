//! The JSON of `run --json` and `identify --json` (keys are stable and tested).

use serde_json::{Value, json};

use flexarm_control::PlantModel;

use super::{Expectation, IdentOutcome, RunResult};
use crate::design::{ControllerDesign, DesignKind};
use crate::scene::CaseKind;

fn num(x: Option<f64>) -> Value {
    match x {
        Some(v) if v.is_finite() => json!(v),
        _ => Value::Null,
    }
}

/// A model as the JSON object of `identify --json`: `gain`, `delay_s`, `motor`, `modes[]`.
#[must_use]
pub fn model_json(m: &PlantModel) -> Value {
    json!({
        "gain": m.gain,
        "delay_s": m.delay_s,
        "motor": {"freq_rad_s": m.motor.freq_rad_s, "damping": m.motor.damping},
        "modes": m.modes.iter().map(|f| json!({
            "antiresonance_rad_s": f.antiresonance_rad_s,
            "antiresonance_damping": f.antiresonance_damping,
            "resonance_rad_s": f.resonance_rad_s,
            "resonance_damping": f.resonance_damping,
        })).collect::<Vec<_>>(),
    })
}

/// `(identified − nominal)/|nominal|` in the shape of [`model_json`] (the first
/// `min(len)` modes; a zero nominal value gives `null`).
#[must_use]
pub fn relative_error_json(identified: &PlantModel, nominal: &PlantModel) -> Value {
    let rel = |a: f64, b: f64| num(Some((a - b) / b.abs()).filter(|_| b != 0.0));
    json!({
        "gain": rel(identified.gain, nominal.gain),
        "delay_s": rel(identified.delay_s, nominal.delay_s),
        "motor": {
            "freq_rad_s": rel(identified.motor.freq_rad_s, nominal.motor.freq_rad_s),
            "damping": rel(identified.motor.damping, nominal.motor.damping),
        },
        "modes": identified.modes.iter().zip(&nominal.modes).map(|(a, b)| json!({
            "antiresonance_rad_s": rel(a.antiresonance_rad_s, b.antiresonance_rad_s),
            "antiresonance_damping": rel(a.antiresonance_damping, b.antiresonance_damping),
            "resonance_rad_s": rel(a.resonance_rad_s, b.resonance_rad_s),
            "resonance_damping": rel(a.resonance_damping, b.resonance_damping),
        })).collect::<Vec<_>>(),
    })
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

/// A design as JSON: the model, `b`, `c`, `d`, prefilter / tuning, margins, stability.
#[must_use]
pub fn design_json(d: &ControllerDesign) -> Value {
    let m = &d.margins;
    let specific = match &d.kind {
        DesignKind::Proposed(s) => json!({
            "kind": "proposed",
            "a": s.params().a, "e": s.params().e, "f": s.params().f,
            "disturbance_freq_rad_s": s.disturbance_freq_rad_s(),
            "epsilon_s": s.epsilon_s(),
            "b": s.b(), "c": s.c(), "d": s.d(),
            "prefilter_tau_s": num(s.prefilter_tau_s()),
        }),
        DesignKind::Baseline(t) => json!({
            "kind": "baseline",
            "kv": t.kv, "theta_s": t.theta_s, "tr_s": t.tr_s, "k0": t.k0, "td_s": t.td_s, "n": t.n,
        }),
    };
    json!({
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
        "margins": {
            "gain": num(m.gm()),
            "gain_db": num(m.gm_db()),
            "phase_deg": num(m.pm_deg()),
            "delay_s": num(m.dm_s()),
            "vector": num(Some(m.vector_margin)),
        },
        "stable": d.stability.is_stable(),
        "unstable_poles": d.stability.unstable_poles,
    })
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
