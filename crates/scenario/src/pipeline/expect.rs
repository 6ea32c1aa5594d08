//! Checking `[[expect]]` rules against the runs: one [`Expectation`] per (rule, selected run,
//! limit); a rule that selects no applicable run is itself a failed expectation.

use super::RunResult;
use crate::plan::ScenePlan;
use crate::scene::CaseKind;

/// One checked `[[expect]]` limit on one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Expectation {
    /// What was checked, e.g. `proposed/step: settling_time_s ≤ 7.7`.
    pub name: String,
    /// The controller of the run (`None` for a rule that selected no run).
    pub controller: Option<String>,
    /// The case of the run (`None` for a rule that selected no run).
    pub case: Option<String>,
    /// The metric compared: a key of `runs[]` in `run --json` (`stable`, `settling_time_s`,
    /// `overshoot_pct`, `disturbance_peak`, `residual`), or `residual_ratio` or
    /// `selected_runs`.
    pub metric: &'static str,
    /// The comparison, typed: a number against a numeric limit, or a boolean.
    pub check: Check,
    /// Whether it holds.
    pub ok: bool,
}

/// The comparison of an [`Expectation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Check {
    /// `value op limit`; `None` where there is no number (a run that never settled, a
    /// comparison run without one).
    Bound {
        /// The comparison that must hold.
        op: Op,
        /// The limit.
        limit: Option<f64>,
        /// The measured value.
        value: Option<f64>,
    },
    /// A boolean property (`stable`) must equal `expected`.
    Flag {
        /// The required value.
        expected: bool,
        /// The measured value.
        actual: bool,
    },
}

/// The comparison operator of a [`Check::Bound`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// `value ≤ limit`.
    AtMost,
    /// `value < limit`.
    Below,
    /// `value ≥ limit`.
    AtLeast,
}

impl Op {
    /// The ASCII operator of the JSON output: `<=`, `<` or `>=`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::AtMost => "<=",
            Self::Below => "<",
            Self::AtLeast => ">=",
        }
    }
}

impl Expectation {
    /// The measured value as text (`—` when there is none).
    #[must_use]
    pub fn value_text(&self) -> String {
        match self.check {
            Check::Bound { value, .. } => number_text(value),
            Check::Flag { actual, .. } => actual.to_string(),
        }
    }

    /// The limit as text (`—` when there is none).
    #[must_use]
    pub fn limit_text(&self) -> String {
        match self.check {
            Check::Bound { op, limit, .. } => format!("{} {}", op.as_str(), number_text(limit)),
            Check::Flag { expected, .. } => format!("== {expected}"),
        }
    }
}

fn number_text(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.6}"),
        _ => "—".into(),
    }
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
            let mut push = |what: String, metric: &'static str, check: Check, ok: bool| {
                out.push(Expectation {
                    name: format!("{id}: {what}"),
                    controller: Some(r.controller.clone()),
                    case: Some(r.case.clone()),
                    metric,
                    check,
                    ok,
                });
            };
            let at_most = |limit: f64, value: Option<f64>| Check::Bound {
                op: Op::AtMost,
                limit: Some(limit),
                value,
            };
            let m = &r.metrics;
            let is_step = r.kind == CaseKind::Step;
            if let Some(want) = rule.stable {
                push(
                    format!("stable = {want}"),
                    "stable",
                    Check::Flag {
                        expected: want,
                        actual: r.stable,
                    },
                    r.stable == want,
                );
            }
            if let Some(lim) = rule.settling_time_max_s
                && is_step
            {
                let v = m.settling_time_s;
                push(
                    format!("settling_time_s ≤ {lim}"),
                    "settling_time_s",
                    at_most(lim, v),
                    v.is_some_and(|v| v <= lim),
                );
            }
            if let Some(lim) = rule.overshoot_max_pct
                && is_step
            {
                let v = m.overshoot_pct;
                push(
                    format!("overshoot_pct ≤ {lim}"),
                    "overshoot_pct",
                    at_most(lim, v),
                    v.is_some_and(|v| v <= lim) && !r.sim.diverged(),
                );
            }
            if let Some(lim) = rule.peak_max
                && !is_step
            {
                let v = m.disturbance_peak;
                push(
                    format!("disturbance_peak ≤ {lim}"),
                    "disturbance_peak",
                    at_most(lim, v),
                    v.is_some_and(|v| v <= lim) && !r.sim.diverged(),
                );
            }
            if let Some(lim) = rule.residual_max {
                let v = m.residual;
                push(
                    format!("residual ≤ {lim}"),
                    "residual",
                    at_most(lim, v),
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
                    "residual_ratio",
                    at_most(lim, ratio),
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
                    "settling_time_s",
                    Check::Bound {
                        op: Op::Below,
                        limit: theirs,
                        value: mine,
                    },
                    ok,
                );
            }
        }
        if out.len() == before {
            out.push(Expectation {
                name: format!("expect[{i}]: selects at least one applicable run"),
                controller: None,
                case: None,
                metric: "selected_runs",
                check: Check::Bound {
                    op: Op::AtLeast,
                    limit: Some(1.0),
                    value: Some(0.0),
                },
                ok: false,
            });
        }
    }
    out
}
