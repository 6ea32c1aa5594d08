//! `[[case]]` → [`CasePlan`] (a [`flexarm_control::sim::Scenario`] and its sample count)
//! and `[[expect]]` rules with every name they use resolved.

use flexarm_control::sim::Scenario;

use super::checks::{non_negative, opt, positive};
use super::{SimPlan, case_scenario};
use crate::scene::{CaseKind, Expect, FieldPath, Issue, Scene};

/// One case of the scene, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct CasePlan {
    /// Unique name.
    pub name: String,
    /// Kind.
    pub kind: CaseKind,
    /// Amplitude (rad/s for a step, N·m for a disturbance).
    pub amplitude: f64,
    /// Start time (s).
    pub start_s: f64,
    /// Sine frequency (rad/s), sine disturbances only.
    pub freq_rad_s: Option<f64>,
    /// Duration (s).
    pub duration_s: f64,
    /// Samples simulated: `floor(duration_s/dt_s) + 1`.
    pub samples: usize,
    /// The reference, the disturbance and the duration as the closed loop runs them.
    pub scenario: Scenario,
}

pub(super) fn cases(scene: &Scene, sim: &SimPlan) -> Result<Vec<CasePlan>, Issue> {
    let this = scene;
    let mut out = Vec::with_capacity(this.case.len());
    if this.case.is_empty() {
        return Err(Issue::new(
            FieldPath::key("case"),
            "at least one [[case]] is required",
        ));
    }
    for (i, c) in this.case.iter().enumerate() {
        let p = |f: &str| FieldPath::key("case").index(i).then(f);
        super::checks::name(&c.name, p("name"))?;
        if this.case[..i].iter().any(|o| o.name == c.name) {
            return Err(Issue::new(
                p("name"),
                format!(
                    "`{}` is used by an earlier case; names must be unique",
                    c.name
                ),
            ));
        }
        if !c.amplitude.is_finite() {
            return Err(Issue::new(p("amplitude"), "must be a finite number"));
        }
        let duration = c.duration_s.unwrap_or(this.sim.duration_s);
        if !(duration.is_finite() && duration > sim.dt_s) {
            return Err(Issue::new(
                p("duration_s"),
                format!("is {duration}; must be > sim.dt_s = {}", sim.dt_s),
            ));
        }
        if !(c.start_s.is_finite() && c.start_s >= 0.0 && c.start_s < duration) {
            return Err(Issue::new(
                p("start_s"),
                format!("is {}; must be in [0, duration_s = {duration})", c.start_s),
            ));
        }
        match (c.kind, c.freq_rad_s) {
            (CaseKind::SineDisturbance, None) => {
                return Err(Issue::new(
                    p("freq_rad_s"),
                    "is required for kind = \"sine_disturbance\"",
                ));
            }
            (CaseKind::SineDisturbance, Some(w)) => positive(w, p("freq_rad_s"))?,
            (_, Some(_)) => {
                return Err(Issue::new(
                    p("freq_rad_s"),
                    "applies to kind = \"sine_disturbance\" only",
                ));
            }
            (_, None) => {}
        }
        let Some(samples) = super::budget::samples_of(duration, sim.dt_s) else {
            return Err(Issue::new(
                p("duration_s"),
                format!("is {duration} s: too many samples of dt_s = {}", sim.dt_s),
            ));
        };
        let scenario = case_scenario(
            c.kind,
            c.amplitude,
            c.start_s,
            c.freq_rad_s.unwrap_or(0.0),
            duration,
        );
        // The closed loop's own checks, so `check` refuses what `run` would (e.g. an
        // amplitude whose divergence bound overflows, more samples than the loop runs).
        if let Err(e) = scenario.check(sim.dt_s) {
            let field = match &e {
                flexarm_control::Error::InvalidParameter { name, .. } if name == "duration_s" => {
                    if c.duration_s.is_some() {
                        p("duration_s")
                    } else {
                        FieldPath::key("sim").then("duration_s")
                    }
                }
                flexarm_control::Error::InvalidParameter { name, .. }
                    if name == "divergence_bound" =>
                {
                    return Err(Issue::new(
                        p("amplitude"),
                        format!(
                            "is {:e}; the run's divergence bound {:e} × |amplitude| must be \
                             finite, so |amplitude| must be at most {:e}",
                            c.amplitude,
                            Scenario::DEFAULT_BOUND,
                            f64::MAX / Scenario::DEFAULT_BOUND
                        ),
                    ));
                }
                _ => p("amplitude"),
            };
            return Err(Issue::new(
                field,
                format!("the closed loop refuses it: {e}"),
            ));
        }
        out.push(CasePlan {
            name: c.name.clone(),
            kind: c.kind,
            amplitude: c.amplitude,
            start_s: c.start_s,
            freq_rad_s: c.freq_rad_s,
            duration_s: duration,
            // The sample count of the closed loop, floor(duration/dt) + 1 (bounded by the
            // budget checked once every case is planned).
            samples: usize::try_from(samples).unwrap_or(usize::MAX),
            scenario,
        });
    }
    Ok(out)
}

pub(super) fn expectations(scene: &Scene) -> Result<Vec<Expect>, Issue> {
    let this = scene;
    let controller_names = || {
        this.controller
            .iter()
            .map(|c| format!("\"{}\"", c.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (i, x) in this.expect.iter().enumerate() {
        let p = |f: &str| FieldPath::key("expect").index(i).then(f);
        for (field, name) in [
            ("controller", &x.controller),
            ("faster_than", &x.faster_than),
            ("relative_to", &x.relative_to),
        ] {
            if let Some(name) = name
                && !this.controller.iter().any(|c| &c.name == name)
            {
                return Err(Issue::new(
                    p(field),
                    format!(
                        "no controller named \"{name}\"; one of {}",
                        controller_names()
                    ),
                ));
            }
        }
        if let Some(name) = &x.case
            && !this.case.iter().any(|c| &c.name == name)
        {
            let names: Vec<String> = this
                .case
                .iter()
                .map(|c| format!("\"{}\"", c.name))
                .collect();
            return Err(Issue::new(
                p("case"),
                format!("no case named \"{name}\"; one of {}", names.join(", ")),
            ));
        }
        opt(x.settling_time_max_s, p("settling_time_max_s"), positive)?;
        opt(x.overshoot_max_pct, p("overshoot_max_pct"), non_negative)?;
        opt(x.peak_max, p("peak_max"), positive)?;
        opt(x.residual_max, p("residual_max"), positive)?;
        opt(x.residual_ratio_max, p("residual_ratio_max"), positive)?;
        if x.residual_ratio_max.is_some() != x.relative_to.is_some() {
            let field = if x.relative_to.is_some() {
                "residual_ratio_max"
            } else {
                "relative_to"
            };
            return Err(Issue::new(
                p(field),
                "residual_ratio_max and relative_to go together",
            ));
        }
    }
    Ok(this.expect.clone())
}
