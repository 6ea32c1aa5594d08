//! Tuning a planned proposed controller: the scene's model (identified, nominal or explicit,
//! as for `run`) and the plant's nominal model → [`flexarm_tune`] → the same
//! controller plan with the tuned `a`, `e`, `f` (and τ).
//!
//! ```text
//! ControllerPlan (kind proposed) ─ design_model ─ design_modes ─▶ DesignParams (template)
//!   TuneProblem { base, plant: nominal, dt: scene's, duration: 40 s (as `flexarm design`) }
//!   ─▶ tune / pareto ─▶ TuneOutcome ─▶ tuned ControllerPlan (a, e, f; prefilter τ if tuned)
//! ```
//!
//! This glue is the scenario layer's, not `flexarm-tune`'s: it reads the controller plan
//! (its model choice, the design band's modes, the scene's sample time), reports with the
//! scene's fields and writes the JSON with the scenario's margin rule
//! ([`crate::verdict::LoopVerdict`]); the tuner knows only the design and the plant.

use flexarm_control::PlantModel;
use flexarm_control::design::{DesignParams, Prefilter, R0Hat};
use flexarm_control::reduction::design_modes;
use flexarm_tune::{
    Evaluation, TuneOutcome, TuneProblem, TuneSpec, pareto_from_with_stop, tune_with_stop,
};

use crate::error::{Error, Result};
use crate::plan::{ControllerPlan, DESIGN_BAND_RAD_S, TunePlan, Tuning};

/// Length of the simulated step of the objective (s): the default of `flexarm design`.
pub const TUNE_DURATION_S: f64 = 40.0;

/// The tuning problem of a proposed controller.
///
/// # Errors
/// [`Error::Control`] naming the controller: not a proposed controller, or a model whose
/// modes cannot be reduced.
pub fn problem(
    c: &ControllerPlan,
    nominal: &PlantModel,
    identified: Option<&PlantModel>,
    dt_s: f64,
) -> Result<TuneProblem> {
    let fail = |e: flexarm_control::Error| Error::Control {
        context: format!("controller[{}] `{}`: tuning", c.index, c.name),
        field: Some(c.field_of(&e)),
        cause: e,
    };
    let Tuning::Proposed(p) = c.tuning else {
        return Err(fail(flexarm_control::Error::Infeasible {
            reason: "only a proposed controller can be tuned".into(),
        }));
    };
    let model = c.design_model(nominal, identified);
    // As `design_controller`: R̂0 from the modes the design band keeps.
    let r0_hat = if c.ignore_flexible_modes {
        None
    } else {
        let reduced = design_modes(&model, DESIGN_BAND_RAD_S).map_err(fail)?;
        Some(R0Hat::from_model(&reduced.model))
    };
    Ok(TuneProblem {
        base: DesignParams {
            a: p.a,
            e: p.e,
            f: p.f,
            disturbance_freq_rad_s: p.disturbance_freq_rad_s,
            gain_hat: model.gain,
            delay_hat_s: model.delay_s,
            r0_hat,
            epsilon_s: p.epsilon_s,
            prefilter: p.prefilter,
        },
        plant: nominal.clone(),
        dt_s,
        duration_s: TUNE_DURATION_S,
    })
}

/// A tuned controller: the outcome and the plan with the tuned parameters.
#[derive(Debug, Clone)]
pub struct Tuned {
    /// The search's result.
    pub outcome: TuneOutcome,
    /// The controller plan with `a`, `e`, `f` (and τ when tuned) replaced.
    pub plan: ControllerPlan,
    /// The trade-off curve, when asked for (most robust first).
    pub pareto: Option<Vec<Evaluation>>,
}

/// The plan with the parameters of an evaluated design.
#[must_use]
pub fn with_design(c: &ControllerPlan, e: &Evaluation) -> ControllerPlan {
    let mut out = c.clone();
    if let Tuning::Proposed(p) = &mut out.tuning {
        p.a = e.params.a;
        p.e = e.params.e;
        p.f = e.params.f;
        if let Prefilter::TimeConstant { tau_s } = e.params.prefilter {
            p.prefilter = Prefilter::TimeConstant { tau_s };
        }
    }
    out
}

/// The message of an infeasible tuning: the constraint and the best value reached.
#[must_use]
pub fn infeasible_message(c: &ControllerPlan, spec: &TuneSpec, o: &TuneOutcome) -> String {
    let limits = &spec.constraints;
    match o.binding {
        Some((k, best)) => {
            let limit = match k.name() {
                "vm_min" => format!(" = {}", limits.vm_min),
                "gm_min" => format!(" = {}", limits.gm_min),
                "pm_min_deg" => format!(" = {}", limits.pm_min_deg),
                "dm_min_s" => format!(" = {}", limits.dm_min_s),
                "robust_variation" => {
                    format!(" = {} (test (23) ratio > 1)", limits.robust_variation)
                }
                "mismatch" => format!(" = {} (test (23) ratio > 1)", limits.mismatch),
                _ => String::new(),
            };
            let found = if best.is_nan() {
                "no design met the other constraints".to_owned()
            } else {
                format!(
                    "the best {} among the designs meeting the other constraints is {best:.4}",
                    k.quantity()
                )
            };
            format!(
                "controller `{}`: tuning is infeasible: {}{limit} cannot be met; {found} \
                 ({} designs evaluated)",
                c.name,
                k.name(),
                o.evaluations
            )
        }
        None => format!(
            "controller `{}`: tuning is infeasible ({} designs evaluated)",
            c.name, o.evaluations
        ),
    }
}

/// Tunes one planned controller; `stop` is looked at before every evaluation.
///
/// # Errors
/// See [`problem`]; [`Error::Tune`] for an invalid spec or an infeasible request (the
/// message names the constraint and the best value reached), and with
/// [`flexarm_tune::Error::Interrupted`] once `stop` is raised.
pub fn tune_controller(
    c: &ControllerPlan,
    plan: &TunePlan,
    nominal: &PlantModel,
    identified: Option<&PlantModel>,
    dt_s: f64,
    stop: Option<&std::sync::atomic::AtomicBool>,
) -> Result<Tuned> {
    let fail = |e: flexarm_tune::Error| Error::Tune {
        context: format!("controller[{}] `{}`: tuning", c.index, c.name),
        field: Some(
            crate::scene::FieldPath::key("controller")
                .index(c.index)
                .then("tune"),
        ),
        cause: e,
    };
    let pb = problem(c, nominal, identified, dt_s)?;
    let outcome = tune_with_stop(&pb, &plan.spec, stop).map_err(fail)?;
    if !outcome.feasible {
        return Err(fail(flexarm_tune::Error::Infeasible {
            reason: infeasible_message(c, &plan.spec, &outcome),
        }));
    }
    let curve = match plan.pareto {
        Some(n) => {
            Some(pareto_from_with_stop(&pb, &plan.spec, n, outcome.clone(), stop).map_err(fail)?)
        }
        None => None,
    };
    Ok(Tuned {
        plan: with_design(c, &outcome.best),
        outcome,
        pareto: curve,
    })
}

fn num(x: Option<f64>) -> serde_json::Value {
    match x {
        Some(v) if v.is_finite() => serde_json::json!(v),
        _ => serde_json::Value::Null,
    }
}

/// One evaluated design as JSON: parameters, margins, tests (23), metrics (on the nominal
/// plant), the robust objective (`objective`: the worst over the nominal plant and its
/// neighbours), the nominal one, their ratio and the objective on each neighbour.
#[must_use]
pub fn evaluation_json(e: &Evaluation) -> serde_json::Value {
    let tau = match e.params.prefilter {
        Prefilter::TimeConstant { tau_s } => Some(tau_s),
        _ => e.prefilter_tau_s,
    };
    serde_json::json!({
        "a": e.params.a,
        "e": e.params.e,
        "f": e.params.f,
        "prefilter_tau_s": num(tau),
        "prefilter_tuned": matches!(e.params.prefilter, Prefilter::TimeConstant { .. }),
        "feasible": e.feasible(),
        "stable": e.unstable_poles == Some(0),
        "unstable_poles": e.unstable_poles,
        "margins": crate::verdict::LoopVerdict::continuous(e.unstable_poles).margins_json(
            serde_json::json!({
                "vector": num(Some(e.vm)),
                "gain": num(e.gm),
                "phase_deg": num(e.pm_deg),
                "delay_s": num(e.dm_s),
            })
        ),
        "robust_variation_min_ratio": num(Some(e.robust_min_ratio)),
        "robust_variation_worst": e.robust_worst,
        "mismatch_ratio": num(Some(e.mismatch_ratio)),
        "settling_time_s": num(e.settling_time_s),
        "overshoot_pct": num(e.overshoot_pct),
        "iae": num(e.iae),
        "disturbance_peak": num(e.disturbance_peak),
        "disturbance_recovery_s": num(e.disturbance_recovery_s),
        "objective": num(e.objective),
        "nominal_objective": num(e.nominal_objective),
        "objective_worst_over_nominal": num(e.sensitivity()),
        "neighbours": e.neighbours.iter().map(|n| serde_json::json!({
            "gain_factor": n.gain_factor,
            "delay_offset_samples": n.delay_offset_samples,
            "delay_s": n.delay_s,
            "objective": num(Some(n.objective)),
            "over_nominal": num(e.nominal_objective.filter(|v| *v > 0.0).map(|v| n.objective / v)),
        })).collect::<Vec<_>>(),
        "violations": e.violations.iter().map(|v| serde_json::json!({
            "constraint": v.constraint.name(), "value": num(Some(v.value)), "limit": v.limit,
        })).collect::<Vec<_>>(),
        "error": e.error,
    })
}

/// The spec as JSON (objective, constraints, bounds, seed, budget, neighbourhood).
#[must_use]
pub fn spec_json(s: &TuneSpec) -> serde_json::Value {
    let c = &s.constraints;
    let r = |r: flexarm_tune::Range| serde_json::json!([r.lo, r.hi]);
    serde_json::json!({
        "objective": s.objective.name(),
        "constraints": {
            "vm_min": c.vm_min, "gm_min": c.gm_min, "pm_min_deg": c.pm_min_deg,
            "dm_min_s": c.dm_min_s, "robust_variation": c.robust_variation,
            "mismatch": c.mismatch,
        },
        "bounds": {
            "a": r(s.bounds.a), "e": r(s.bounds.e), "f": r(s.bounds.f),
            "tau_s": s.bounds.tau_s.map(r),
        },
        "seed": s.seed,
        "max_evaluations": s.max_evaluations,
        "neighbourhood": {
            "gain": s.neighbourhood.gain_rel,
            "delay_samples": s.neighbourhood.delay_samples,
            "nominal_only": s.neighbourhood.is_empty(),
        },
    })
}

/// A tuning result as JSON: the spec, the best design, the active constraints, the number
/// of evaluations and the trade-off curve (when computed).
#[must_use]
pub fn tuned_json(
    spec: &TuneSpec,
    o: &TuneOutcome,
    curve: Option<&[Evaluation]>,
) -> serde_json::Value {
    serde_json::json!({
        "spec": spec_json(spec),
        "feasible": o.feasible,
        "best": evaluation_json(&o.best),
        "active_constraints": o.active.iter().map(|c| c.name()).collect::<Vec<_>>(),
        "binding": o.binding.map(|(c, v)| serde_json::json!({
            "constraint": c.name(), "quantity": c.quantity(), "best_value": num(Some(v)),
        })),
        "evaluations": o.evaluations,
        "pareto": curve.map(|c| c.iter().map(evaluation_json).collect::<Vec<_>>()),
    })
}
