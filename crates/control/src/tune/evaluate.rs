//! One candidate `(a, e, f[, τ])`: the design, its constraints and (when they all hold) the
//! objective on the discrete closed loop.

use num_complex::Complex64;

use super::{Constraints, Objective, TuneProblem};
use crate::analysis::{FreqGrid, OpenLoop, check_admissible, plant_tf, rigid_plant_tf};
use crate::design::{DesignParams, Prefilter, SmithDesign};
use crate::metrics;
use crate::plant_model::PlantModel;
use crate::realtime::{DiscreteSmith, SmithSpec};
use crate::sim::{LinearLoop, Scenario};

/// Cost of an infeasible candidate: this plus its normalised violations (every feasible
/// objective value is far below).
pub(super) const INFEASIBLE_COST: f64 = 1e6;

/// Frequencies of test (23) during the search (log-spaced over the default band); the
/// result is verified on the dense grid of `flexarm analyze uncertainty`.
pub(super) const SEARCH_FREQ_POINTS: usize = 1500;

/// A constraint of the tuning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Constraint {
    /// The design exists and the analysis can bound it.
    Design,
    /// The closed loop is stable (exact-delay verdict) and its discrete simulation does not
    /// diverge.
    Stability,
    /// The vector margin.
    VectorMargin,
    /// The gain margin.
    GainMargin,
    /// The phase margin.
    PhaseMargin,
    /// The delay margin.
    DelayMargin,
    /// Test (23) for every single-parameter ±v perturbation.
    RobustVariation,
    /// Test (23) for the K/Td mismatch.
    Mismatch,
}

impl Constraint {
    /// The name of the constraint's flag / scene field (`design` and `stability` have none).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Design => "design",
            Self::Stability => "stability",
            Self::VectorMargin => "vm_min",
            Self::GainMargin => "gm_min",
            Self::PhaseMargin => "pm_min_deg",
            Self::DelayMargin => "dm_min_s",
            Self::RobustVariation => "robust_variation",
            Self::Mismatch => "mismatch",
        }
    }

    /// What the constraint's value measures.
    #[must_use]
    pub fn quantity(self) -> &'static str {
        match self {
            Self::Design => "design",
            Self::Stability => "unstable poles",
            Self::VectorMargin => "VM",
            Self::GainMargin => "GM",
            Self::PhaseMargin => "PM (deg)",
            Self::DelayMargin => "DM (s)",
            Self::RobustVariation => "min (1/|T0|)/|Δm| over the ±v perturbations",
            Self::Mismatch => "min (1/|T0|)/|Δm| of the mismatch",
        }
    }
}

/// A constraint that does not hold: its value and its limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// Which.
    pub constraint: Constraint,
    /// The candidate's value.
    pub value: f64,
    /// The limit.
    pub limit: f64,
}

impl Violation {
    /// The normalised amount by which the limit is missed (> 0).
    fn amount(&self) -> f64 {
        match self.constraint {
            Constraint::Design => 1e3,
            Constraint::Stability => 10.0 + self.value,
            _ => ((self.limit - self.value) / self.limit.abs().max(1e-9)).max(1e-9),
        }
    }
}

/// One evaluated candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The design parameters (the tuned `a`, `e`, `f` and prefilter in the base).
    pub params: DesignParams,
    /// The design's prefilter time constant τ (s), `None` without prefilter.
    pub prefilter_tau_s: Option<f64>,
    /// Why the design or its analysis failed, if it did.
    pub error: Option<String>,
    /// Unstable closed-loop poles (exact-delay verdict).
    pub unstable_poles: Option<usize>,
    /// Vector margin (NaN when not computed).
    pub vm: f64,
    /// Gain margin (`None`: no phase crossing).
    pub gm: Option<f64>,
    /// Phase margin (degrees; `None`: no gain crossing).
    pub pm_deg: Option<f64>,
    /// Delay margin (s; `None`: no gain crossing).
    pub dm_s: Option<f64>,
    /// Smallest ratio of test (23) over the ±v perturbations (∞ when not tested).
    pub robust_min_ratio: f64,
    /// The perturbation of that ratio (`"delay_s ×1.2"`).
    pub robust_worst: Option<String>,
    /// Ratio of test (23) for the mismatch (∞ when not tested).
    pub mismatch_ratio: f64,
    /// The constraints that do not hold.
    pub violations: Vec<Violation>,
    /// Set-point step: 2 % settling time (s), when simulated and settled.
    pub settling_time_s: Option<f64>,
    /// Set-point step: overshoot (%).
    pub overshoot_pct: Option<f64>,
    /// Set-point step: IAE.
    pub iae: Option<f64>,
    /// Unit constant input disturbance: peak `|y|`.
    pub disturbance_peak: Option<f64>,
    /// Unit constant input disturbance: recovery time (s).
    pub disturbance_recovery_s: Option<f64>,
    /// The objective's value, when the candidate is feasible and was simulated.
    pub objective: Option<f64>,
    /// The search's cost: the objective when feasible, else
    /// `INFEASIBLE_COST` + the normalised violations.
    pub cost: f64,
}

impl Evaluation {
    /// Every constraint holds and the objective was computed.
    #[must_use]
    pub fn feasible(&self) -> bool {
        self.violations.is_empty() && self.objective.is_some()
    }

    /// The value of a constraint's quantity (NaN when unknown; ∞ for an absent margin).
    #[must_use]
    pub fn value_of(&self, c: Constraint) -> f64 {
        match c {
            Constraint::Design => f64::from(u8::from(self.error.is_none())),
            Constraint::Stability => self.unstable_poles.map_or(f64::NAN, |u| u as f64),
            Constraint::VectorMargin => self.vm,
            Constraint::GainMargin => self.gm.unwrap_or(f64::INFINITY),
            Constraint::PhaseMargin => self.pm_deg.unwrap_or(f64::INFINITY),
            Constraint::DelayMargin => self.dm_s.unwrap_or(f64::INFINITY),
            Constraint::RobustVariation => self.robust_min_ratio,
            Constraint::Mismatch => self.mismatch_ratio,
        }
    }

    /// The constraints within `rel` (relative) of their limit: the active ones.
    #[must_use]
    pub fn active(&self, c: &Constraints, rel: f64) -> Vec<Constraint> {
        let near = |v: f64, limit: f64| v.is_finite() && limit > 0.0 && v <= limit * (1.0 + rel);
        let mut out = Vec::new();
        for (k, limit) in [
            (Constraint::VectorMargin, c.vm_min),
            (Constraint::GainMargin, c.gm_min),
            (Constraint::PhaseMargin, c.pm_min_deg),
            (Constraint::DelayMargin, c.dm_min_s),
        ] {
            if near(self.value_of(k), limit) {
                out.push(k);
            }
        }
        if c.robust_variation > 0.0 && near(self.robust_min_ratio, 1.0) {
            out.push(Constraint::RobustVariation);
        }
        if c.mismatch > 0.0 && near(self.mismatch_ratio, 1.0) {
            out.push(Constraint::Mismatch);
        }
        out
    }

    fn failed(params: DesignParams, error: String) -> Self {
        Self {
            params,
            prefilter_tau_s: None,
            error: Some(error),
            unstable_poles: None,
            vm: f64::NAN,
            gm: None,
            pm_deg: None,
            dm_s: None,
            robust_min_ratio: f64::NAN,
            robust_worst: None,
            mismatch_ratio: f64::NAN,
            violations: vec![Violation {
                constraint: Constraint::Design,
                value: 0.0,
                limit: 1.0,
            }],
            settling_time_s: None,
            overshoot_pct: None,
            iae: None,
            disturbance_peak: None,
            disturbance_recovery_s: None,
            objective: None,
            cost: INFEASIBLE_COST + 1e3,
        }
    }
}

/// The 8 single-parameter perturbations of a plant model, ±v: (name, model). The mode
/// parameters are perturbed on the first mode only, and only when the model has one.
pub fn perturbations(plant: &PlantModel, v: f64) -> Vec<(String, PlantModel)> {
    let mut out = Vec::new();
    let keys = [
        "gain",
        "delay_s",
        "motor.freq_rad_s",
        "motor.damping",
        "modes[0].antiresonance_rad_s",
        "modes[0].antiresonance_damping",
        "modes[0].resonance_rad_s",
        "modes[0].resonance_damping",
    ];
    for (k, key) in keys.iter().enumerate() {
        if k >= 4 && plant.modes.is_empty() {
            break;
        }
        for factor in [1.0 - v, 1.0 + v] {
            let mut p = plant.clone();
            match k {
                0 => p.gain *= factor,
                1 => p.delay_s *= factor,
                2 => p.motor.freq_rad_s *= factor,
                3 => p.motor.damping *= factor,
                _ => {
                    if let Some(m) = p.modes.first_mut() {
                        match k {
                            4 => m.antiresonance_rad_s *= factor,
                            5 => m.antiresonance_damping *= factor,
                            6 => m.resonance_rad_s *= factor,
                            _ => m.resonance_damping *= factor,
                        }
                    }
                }
            }
            out.push((format!("{key} ×{factor}"), p));
        }
    }
    out
}

/// The frequencies of test (23): `points` log-spaced over the default band, refined (as
/// [`crate::analysis::robust_stability_with`] does) when `refine_delay_s > 0`.
fn test_freqs(points: usize, refine_delay_s: f64) -> crate::Result<Vec<f64>> {
    let grid = FreqGrid {
        points,
        ..FreqGrid::default()
    };
    crate::analysis::refined_frequencies(&grid, refine_delay_s)
}

/// How thoroughly test (23) is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Thoroughness {
    /// The search's grid ([`SEARCH_FREQ_POINTS`], not refined).
    Search,
    /// The grid of `flexarm analyze uncertainty` (20 000 points, refined for the delays).
    Verify,
}

/// Evaluates one candidate.
pub(super) fn evaluate(
    problem: &TuneProblem,
    constraints: &Constraints,
    objective: Objective,
    params: DesignParams,
    thoroughness: Thoroughness,
    all_metrics: bool,
) -> Evaluation {
    match evaluate_inner(
        problem,
        constraints,
        objective,
        &params,
        thoroughness,
        all_metrics,
    ) {
        Ok(e) => e,
        Err(e) => Evaluation::failed(params, e.to_string()),
    }
}

fn evaluate_inner(
    problem: &TuneProblem,
    c: &Constraints,
    objective: Objective,
    params: &DesignParams,
    thoroughness: Thoroughness,
    all_metrics: bool,
) -> crate::Result<Evaluation> {
    check_admissible(params, &problem.plant)?;
    let design = SmithDesign::new(params)?;
    let c1 = design.c1();
    let ol = OpenLoop::from_plant(&problem.plant, &c1)?;
    let (margins, _) = ol.margins_adaptive(&FreqGrid::adaptive())?;
    let unstable = ol.stability()?.unstable_poles;
    let mut e = Evaluation {
        params: params.clone(),
        prefilter_tau_s: design.prefilter_tau_s(),
        error: None,
        unstable_poles: Some(unstable),
        vm: margins.vector_margin,
        gm: margins.gm(),
        pm_deg: margins.pm_deg(),
        dm_s: margins.dm_s(),
        robust_min_ratio: f64::INFINITY,
        robust_worst: None,
        mismatch_ratio: f64::INFINITY,
        violations: Vec::new(),
        settling_time_s: None,
        overshoot_pct: None,
        iae: None,
        disturbance_peak: None,
        disturbance_recovery_s: None,
        objective: None,
        cost: 0.0,
    };
    let mut violate = |constraint, value: f64, limit: f64| {
        // NaN (not computed) fails too.
        if value.is_nan() || value < limit {
            e.violations.push(Violation {
                constraint,
                value,
                limit,
            });
        }
    };
    if unstable > 0 {
        violate(Constraint::Stability, unstable as f64, 0.0);
    }
    violate(Constraint::VectorMargin, margins.vector_margin, c.vm_min);
    violate(
        Constraint::GainMargin,
        margins.gm().unwrap_or(f64::INFINITY),
        c.gm_min,
    );
    violate(
        Constraint::PhaseMargin,
        margins.pm_deg().unwrap_or(f64::INFINITY),
        c.pm_min_deg,
    );
    if c.dm_min_s > 0.0 {
        violate(
            Constraint::DelayMargin,
            margins.dm_s().unwrap_or(f64::INFINITY),
            c.dm_min_s,
        );
    }
    // Test (23): the ±v perturbations of the plant, on the loop P·C1.
    let (points, verify) = match thoroughness {
        Thoroughness::Search => (SEARCH_FREQ_POINTS, false),
        Thoroughness::Verify => (FreqGrid::default().points, true),
    };
    if c.robust_variation > 0.0 {
        let cases = perturbations(&problem.plant, c.robust_variation);
        let tau = if verify {
            cases
                .iter()
                .map(|p| p.1.delay_s)
                .fold(problem.plant.delay_s, f64::max)
                + ol.transfer().num.max_delay_s()
                + ol.transfer().den.max_delay_s()
        } else {
            0.0
        };
        let mut ratios = vec![f64::INFINITY; cases.len()];
        for w in test_freqs(points, tau)? {
            let g = ol.freq_response(w);
            let t0_inv = if g.norm().is_finite() {
                (1.0 + g).norm() / g.norm()
            } else {
                1.0
            };
            let p0 = problem.plant.freq_response(w);
            for (r, (_, p)) in ratios.iter_mut().zip(&cases) {
                let dm: Complex64 = p.freq_response(w) / p0 - 1.0;
                let ratio = t0_inv / dm.norm();
                if ratio < *r {
                    *r = ratio;
                }
            }
        }
        if let Some((k, &worst)) = ratios.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) {
            e.robust_min_ratio = worst;
            e.robust_worst = Some(cases[k].0.clone());
        }
        let r = e.robust_min_ratio;
        if r.is_nan() || r <= 1.0 {
            e.violations.push(Violation {
                constraint: Constraint::RobustVariation,
                value: r,
                limit: 1.0,
            });
        }
    }
    // Test (23) for the mismatch: the controller's own model (rigid when it ignores the
    // modes) against that model with K̂(1 + m), T̂d(1 + m) and the plant's R0.
    if c.mismatch > 0.0 {
        let p0 = match &params.r0_hat {
            None => rigid_plant_tf(params.gain_hat, params.delay_hat_s)?,
            Some(r0) => plant_tf(&PlantModel {
                gain: params.gain_hat,
                delay_s: params.delay_hat_s,
                motor: r0.motor,
                modes: r0.modes.clone(),
            })?,
        };
        let perturbed = plant_tf(&PlantModel {
            gain: params.gain_hat * (1.0 + c.mismatch),
            delay_s: params.delay_hat_s * (1.0 + c.mismatch),
            ..problem.plant.clone()
        })?;
        let nominal = OpenLoop::series(&p0, &c1)?;
        let grid = FreqGrid {
            points,
            ..FreqGrid::default()
        };
        let test = if verify {
            crate::analysis::robust_stability(&nominal, &p0, &perturbed, &grid)?
        } else {
            crate::analysis::robust_stability_with(
                &nominal,
                |w| perturbed.freq_response(w) / p0.freq_response(w) - 1.0,
                &grid,
                0.0,
            )?
        };
        e.mismatch_ratio = test.min_ratio;
        if !test.passed {
            e.violations.push(Violation {
                constraint: Constraint::Mismatch,
                value: test.min_ratio,
                limit: 1.0,
            });
        }
    }
    if !e.violations.is_empty() {
        e.cost = INFEASIBLE_COST + e.violations.iter().map(Violation::amount).sum::<f64>();
        return Ok(e);
    }
    simulate(problem, &design, objective, all_metrics, &mut e)?;
    Ok(e)
}

/// The discrete closed loop on the exact-ZOH linear plant: the set-point step (settling,
/// overshoot, IAE) and / or the unit constant input disturbance (peak, recovery).
fn simulate(
    problem: &TuneProblem,
    design: &SmithDesign,
    objective: Objective,
    all_metrics: bool,
    e: &mut Evaluation,
) -> crate::Result<()> {
    let step = all_metrics || matches!(objective, Objective::Settling | Objective::Iae);
    let disturbance = all_metrics
        || matches!(
            objective,
            Objective::DisturbancePeak | Objective::DisturbanceRecovery
        );
    let mut lp = LinearLoop::new(&problem.plant, problem.dt_s)?;
    let mut diverged = false;
    if step {
        let mut ctl = DiscreteSmith::new(&SmithSpec::from_design(design), problem.dt_s)?;
        let run = lp.run(&mut ctl, &Scenario::setpoint_step(problem.duration_s))?;
        if run.diverged() {
            diverged = true;
        } else {
            e.settling_time_s = metrics::settling_time_s(&run.t_s, &run.y, 1.0, 0.02)?;
            e.overshoot_pct = Some(metrics::overshoot_pct(&run.y, 0.0, 1.0)?);
            e.iae = Some(metrics::iae(&run.t_s, &run.y, 1.0)?);
        }
    }
    if disturbance && !diverged {
        lp.reset();
        let mut ctl = DiscreteSmith::new(&SmithSpec::from_design(design), problem.dt_s)?;
        let run = lp.run(&mut ctl, &Scenario::input_step(problem.duration_s, 1.0))?;
        if run.diverged() {
            diverged = true;
        } else {
            let peak = metrics::peak_deviation(&run.t_s, &run.y, 0.0)?;
            e.disturbance_peak = Some(peak.value);
            e.disturbance_recovery_s = if peak.value > 0.0 {
                metrics::recovery_time_s(&run.t_s, &run.y, 0.0, 0.02 * peak.value)?
            } else {
                Some(0.0)
            };
        }
    }
    if diverged {
        e.violations.push(Violation {
            constraint: Constraint::Stability,
            value: 1.0,
            limit: 0.0,
        });
        e.cost = INFEASIBLE_COST + 11.0;
        return Ok(());
    }
    // A response that never settles costs twice the simulated time.
    let never = 2.0 * problem.duration_s;
    let value = match objective {
        Objective::Settling => e.settling_time_s.unwrap_or(never),
        Objective::Iae => e.iae.unwrap_or(f64::INFINITY),
        Objective::DisturbancePeak => e.disturbance_peak.unwrap_or(f64::INFINITY),
        Objective::DisturbanceRecovery => e.disturbance_recovery_s.unwrap_or(never),
    };
    e.objective = Some(value);
    e.cost = value;
    Ok(())
}

/// The candidate's design parameters: the base with `x = (a, e, f[, τ])`.
pub(super) fn params_at(base: &DesignParams, x: &[f64]) -> DesignParams {
    let mut p = base.clone();
    p.a = x[0];
    p.e = x[1];
    p.f = x[2];
    if let Some(&tau_s) = x.get(3) {
        p.prefilter = Prefilter::TimeConstant { tau_s };
    }
    p
}
