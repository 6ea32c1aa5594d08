//! Checking `[[expect]]` rules against the runs: one [`Expectation`] per (rule, selected run,
//! limit); a rule that selects no applicable run is itself a failed expectation.

use serde_json::{Value, json};

use super::RunResult;
use super::json::num;
use crate::plan::ScenePlan;
use crate::scene::CaseKind;

/// One checked `[[expect]]` limit on one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Expectation {
    /// What was checked, e.g. `proposed/step: settling_time_s ≤ 7.7`.
    pub name: String,
    /// The limit (a number, or a boolean for `stable`).
    pub limit: Value,
    /// The measured value (`null` when there is none, e.g. a run that never settled).
    pub value: Value,
    /// Whether it holds.
    pub ok: bool,
}

/// Checks every `[[expect]]` rule against the runs.
#[must_use]
pub fn check_expectations(plan: &ScenePlan, runs: &[RunResult]) -> Vec<Expectation> {
    let mut out = Vec::new();
    for (i, rule) in plan.expectations.iter().enumerate() {
        let selected: Vec<&RunResult> = runs
            .iter()
            .filter(|r| rule.controller.as_ref().is_none_or(|c| *c == r.controller))
            .filter(|r| rule.case.as_ref().is_none_or(|c| *c == r.case))
            .collect();
        let before = out.len();
        let other =
            |name: &str, case: &str| runs.iter().find(|o| o.controller == name && o.case == case);
        for r in &selected {
            let id = format!("{}/{}", r.controller, r.case);
            let mut push = |what: String, limit: Value, value: Value, ok: bool| {
                out.push(Expectation {
                    name: format!("{id}: {what}"),
                    limit,
                    value,
                    ok,
                });
            };
            let m = &r.metrics;
            let is_step = r.kind == CaseKind::Step;
            if let Some(want) = rule.stable {
                push(
                    format!("stable = {want}"),
                    json!(want),
                    json!(r.stable),
                    r.stable == want,
                );
            }
            if let Some(lim) = rule.settling_time_max_s
                && is_step
            {
                let v = m.settling_time_s;
                push(
                    format!("settling_time_s ≤ {lim}"),
                    json!(lim),
                    num(v),
                    v.is_some_and(|v| v <= lim),
                );
            }
            if let Some(lim) = rule.overshoot_max_pct
                && is_step
            {
                let v = m.overshoot_pct;
                push(
                    format!("overshoot_pct ≤ {lim}"),
                    json!(lim),
                    num(v),
                    v.is_some_and(|v| v <= lim) && !r.sim.diverged(),
                );
            }
            if let Some(lim) = rule.peak_max
                && !is_step
            {
                let v = m.disturbance_peak;
                push(
                    format!("disturbance_peak ≤ {lim}"),
                    json!(lim),
                    num(v),
                    v.is_some_and(|v| v <= lim) && !r.sim.diverged(),
                );
            }
            if let Some(lim) = rule.residual_max {
                let v = m.residual;
                push(
                    format!("residual ≤ {lim}"),
                    json!(lim),
                    num(v),
                    v.is_some_and(|v| v <= lim),
                );
            }
            if let (Some(lim), Some(rel)) = (rule.residual_ratio_max, &rule.relative_to) {
                let ratio = match (
                    m.residual,
                    other(rel, &r.case).and_then(|o| o.metrics.residual),
                ) {
                    (Some(a), Some(b)) if b > 0.0 => Some(a / b),
                    _ => None,
                };
                push(
                    format!("residual / residual of {rel} ≤ {lim}"),
                    json!(lim),
                    num(ratio),
                    ratio.is_some_and(|v| v <= lim),
                );
            }
            if let Some(rel) = &rule.faster_than
                && is_step
            {
                let theirs = other(rel, &r.case).and_then(|o| {
                    if o.stable {
                        o.metrics.settling_time_s
                    } else {
                        None
                    }
                });
                let mine = m.settling_time_s;
                // Faster than a run that never settles counts as faster.
                let ok = match (mine, theirs) {
                    (Some(a), Some(b)) => a < b,
                    (Some(_), None) => true,
                    _ => false,
                };
                push(
                    format!("settling_time_s < settling_time_s of {rel}"),
                    num(theirs),
                    num(mine),
                    ok,
                );
            }
        }
        if out.len() == before {
            out.push(Expectation {
                name: format!("expect[{i}]: selects at least one applicable run"),
                limit: json!(1),
                value: json!(0),
                ok: false,
            });
        }
    }
    out
}
