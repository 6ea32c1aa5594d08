//! One candidate `(a, e, f[, τ])`: the design, its constraints and (when they all hold) the
//! objective on the discrete closed loop, on the nominal plant and on its neighbours (the
//! robust objective, [`super::Neighbourhood`]).

use num_complex::Complex64;

use super::{Constraints, Neighbourhood, Objective, TuneProblem};
use flexarm_control::analysis::{
    FreqGrid, OpenLoop, check_admissible, loop_analysis, plant_tf, rigid_plant_tf,
};
use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::metrics;
use flexarm_control::plant_model::PlantModel;
use flexarm_control::realtime::{DiscreteSmith, SmithSpec};
use flexarm_control::sim::{Keep, LinearLoop, Scenario, run_closed_loop_observed};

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
    /// The objective on the nominal plant, when the candidate is feasible and was simulated.
    pub nominal_objective: Option<f64>,
    /// The objective on each neighbour of the nominal plant, in the order of
    /// [`Neighbourhood::points`] (empty without neighbourhood or when not simulated).
    pub neighbours: Vec<NeighbourObjective>,
    /// The robust objective, minimised: the worst of the nominal objective and the
    /// neighbours' (the nominal one without neighbourhood); when the candidate is feasible
    /// and was simulated.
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

    /// The neighbour with the worst objective, if any is worse than the nominal plant.
    #[must_use]
    pub fn worst_neighbour(&self) -> Option<&NeighbourObjective> {
        let nominal = self.nominal_objective?;
        self.neighbours
            .iter()
            .filter(|n| n.objective > nominal)
            .max_by(|a, b| a.objective.total_cmp(&b.objective))
    }

    /// The objective's sensitivity to the neighbourhood: robust (worst) over nominal
    /// objective (1: no neighbour is worse; `None` when not simulated or the nominal
    /// objective is not a positive finite number).
    #[must_use]
    pub fn sensitivity(&self) -> Option<f64> {
        let (worst, nominal) = (self.objective?, self.nominal_objective?);
        (nominal.is_finite() && nominal > 0.0).then(|| worst / nominal)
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
            nominal_objective: None,
            neighbours: Vec::new(),
            objective: None,
            cost: INFEASIBLE_COST + 1e3,
        }
    }
}

/// The objective on one neighbour of the nominal plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighbourObjective {
    /// Factor of the plant gain (1: unchanged).
    pub gain_factor: f64,
    /// Change of the plant delay in samples (0: unchanged).
    pub delay_offset_samples: i64,
    /// The plant delay (s).
    pub delay_s: f64,
    /// The objective on this plant (+∞ when its simulation diverged).
    pub objective: f64,
}

/// A neighbour of the nominal plant, discretised.
#[derive(Debug, Clone)]
struct NeighbourLoop {
    gain_factor: f64,
    delay_offset_samples: i64,
    delay_s: f64,
    plant: LinearLoop,
}

/// The linear plants of the objective, discretised once per tuning run (the work every
/// candidate shares): the nominal plant and its neighbours.
#[derive(Debug, Clone)]
pub(super) struct Plants {
    nominal: LinearLoop,
    neighbours: Vec<NeighbourLoop>,
}

impl Plants {
    /// The exact-ZOH plants of `problem` and of the neighbours of `neighbourhood`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`]: `neighbourhood_delay_samples` when `Td − n·dt`
    /// is not > 0; [`crate::Error::Control`]: `delay_s` when the plant's delay is not a
    /// whole number of samples.
    pub(super) fn new(problem: &TuneProblem, neighbourhood: &Neighbourhood) -> crate::Result<Self> {
        let dt = problem.dt_s;
        let nominal = LinearLoop::new(&problem.plant, dt)?;
        let samples = nominal.delay_samples();
        if neighbourhood.delay_samples >= samples {
            return Err(crate::Error::invalid(
                "neighbourhood_delay_samples",
                neighbourhood.delay_samples as f64,
                format!(
                    "< the plant's delay in samples ({samples}: Td = {} s at dt = {dt} s)",
                    problem.plant.delay_s
                ),
            ));
        }
        let mut neighbours = Vec::new();
        for (gain_factor, offset) in neighbourhood.points() {
            let mut p = problem.plant.clone();
            p.gain *= gain_factor;
            // A whole number of samples: the nominal count plus the offset, times dt.
            p.delay_s = (samples as i64 + offset) as f64 * dt;
            if offset == 0 {
                p.delay_s = problem.plant.delay_s;
            }
            neighbours.push(NeighbourLoop {
                gain_factor,
                delay_offset_samples: offset,
                delay_s: p.delay_s,
                plant: LinearLoop::new(&p, dt)?,
            });
        }
        Ok(Self {
            nominal,
            neighbours,
        })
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
/// [`flexarm_control::analysis::robust_stability_with`] does) when `refine_delay_s > 0`.
fn test_freqs(points: usize, refine_delay_s: f64) -> flexarm_control::Result<Vec<f64>> {
    let grid = FreqGrid {
        points,
        ..FreqGrid::default()
    };
    flexarm_control::analysis::refined_frequencies(&grid, refine_delay_s)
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
    plants: &Plants,
    constraints: &Constraints,
    objective: Objective,
    params: DesignParams,
    thoroughness: Thoroughness,
    all_metrics: bool,
) -> Evaluation {
    match evaluate_inner(
        problem,
        plants,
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
    plants: &Plants,
    c: &Constraints,
    objective: Objective,
    params: &DesignParams,
    thoroughness: Thoroughness,
    all_metrics: bool,
) -> flexarm_control::Result<Evaluation> {
    check_admissible(params, &problem.plant)?;
    let design = SmithDesign::new(params)?;
    let c1 = design.c1();
    let analysis = loop_analysis(&problem.plant, &c1).map_err(|(_, e)| e)?;
    let (ol, margins) = (analysis.open_loop, analysis.margins);
    let unstable = analysis.verdict.stability.unstable_poles;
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
        nominal_objective: None,
        neighbours: Vec::new(),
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
            flexarm_control::analysis::robust_stability(&nominal, &p0, &perturbed, &grid)?
        } else {
            flexarm_control::analysis::robust_stability_with(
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
    simulate(problem, plants, &design, objective, all_metrics, &mut e)?;
    Ok(e)
}

/// The discrete closed loop on the exact-ZOH linear plant: the set-point step (settling,
/// overshoot, IAE) and / or the unit constant input disturbance (peak, recovery) on the
/// nominal plant; then the objective's own response on every neighbour.
fn simulate(
    problem: &TuneProblem,
    plants: &Plants,
    design: &SmithDesign,
    objective: Objective,
    all_metrics: bool,
    e: &mut Evaluation,
) -> flexarm_control::Result<()> {
    let on_step = matches!(objective, Objective::Settling | Objective::Iae);
    let step = all_metrics || on_step;
    let disturbance = all_metrics || !on_step;
    let spec = SmithSpec::from_design(design);
    let mut lp = plants.nominal.clone();
    let mut trace = Trace::default();
    let mut diverged = false;
    if step {
        match step_response(problem, &spec, &mut lp, &mut trace)? {
            None => diverged = true,
            Some(m) => {
                e.settling_time_s = m.settling_time_s;
                e.overshoot_pct = Some(m.overshoot_pct);
                e.iae = Some(m.iae);
            }
        }
    }
    if disturbance && !diverged {
        match disturbance_response(problem, &spec, &mut lp, &mut trace)? {
            None => diverged = true,
            Some(m) => {
                e.disturbance_peak = Some(m.peak);
                e.disturbance_recovery_s = m.recovery_s;
            }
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
    let nominal = objective_value(
        problem,
        objective,
        e.settling_time_s,
        e.iae,
        e.disturbance_peak,
        e.disturbance_recovery_s,
    );
    let mut worst = nominal;
    for n in &plants.neighbours {
        let mut lp = n.plant.clone();
        let value = if on_step {
            step_response(problem, &spec, &mut lp, &mut trace)?.map(|m| {
                objective_value(
                    problem,
                    objective,
                    m.settling_time_s,
                    Some(m.iae),
                    None,
                    None,
                )
            })
        } else {
            disturbance_response(problem, &spec, &mut lp, &mut trace)?.map(|m| {
                objective_value(problem, objective, None, None, Some(m.peak), m.recovery_s)
            })
        }
        .unwrap_or(f64::INFINITY);
        worst = worst.max(value);
        e.neighbours.push(NeighbourObjective {
            gain_factor: n.gain_factor,
            delay_offset_samples: n.delay_offset_samples,
            delay_s: n.delay_s,
            objective: value,
        });
    }
    e.nominal_objective = Some(nominal);
    e.objective = Some(worst);
    e.cost = worst;
    Ok(())
}

/// The objective's value from the metrics of one plant: a response that never settles costs
/// twice the simulated time.
fn objective_value(
    problem: &TuneProblem,
    objective: Objective,
    settling_time_s: Option<f64>,
    iae: Option<f64>,
    disturbance_peak: Option<f64>,
    disturbance_recovery_s: Option<f64>,
) -> f64 {
    let never = 2.0 * problem.duration_s;
    match objective {
        Objective::Settling => settling_time_s.unwrap_or(never),
        Objective::Iae => iae.unwrap_or(f64::INFINITY),
        Objective::DisturbancePeak => disturbance_peak.unwrap_or(f64::INFINITY),
        Objective::DisturbanceRecovery => disturbance_recovery_s.unwrap_or(never),
    }
}

/// Metrics of the unit set-point step.
struct StepMetrics {
    settling_time_s: Option<f64>,
    overshoot_pct: f64,
    iae: f64,
}

/// Metrics of the unit constant input disturbance.
struct DisturbanceMetrics {
    peak: f64,
    recovery_s: Option<f64>,
}

/// The sample times and outputs of one run, the buffers reused by every run of a candidate.
#[derive(Default)]
struct Trace {
    t_s: Vec<f64>,
    y: Vec<f64>,
}

impl Trace {
    /// Runs `scenario` on `lp` (the loop and the controller are reset first) keeping only
    /// `t` and `y` (the values [`LinearLoop::run`] would keep: the same loop, without the
    /// other signals); `false` when the run diverged.
    fn run(
        &mut self,
        problem: &TuneProblem,
        spec: &SmithSpec,
        lp: &mut LinearLoop,
        scenario: &Scenario,
    ) -> flexarm_control::Result<bool> {
        let mut ctl = DiscreteSmith::new(spec, problem.dt_s)?;
        self.t_s.clear();
        self.y.clear();
        let (t_s, y) = (&mut self.t_s, &mut self.y);
        let run = run_closed_loop_observed(lp, &mut ctl, scenario, Keep::AtMost(2), |_, s| {
            t_s.push(s.t_s);
            y.push(s.y);
            std::ops::ControlFlow::Continue(())
        })?;
        Ok(!run.diverged())
    }
}

/// The unit set-point step on `lp`; `None` when it diverged.
fn step_response(
    problem: &TuneProblem,
    spec: &SmithSpec,
    lp: &mut LinearLoop,
    trace: &mut Trace,
) -> flexarm_control::Result<Option<StepMetrics>> {
    if !trace.run(
        problem,
        spec,
        lp,
        &Scenario::setpoint_step(problem.duration_s),
    )? {
        return Ok(None);
    }
    let (t, y) = (&trace.t_s, &trace.y);
    Ok(Some(StepMetrics {
        settling_time_s: metrics::settling_time_s(t, y, 1.0, 0.02)?,
        overshoot_pct: metrics::overshoot_pct(y, 0.0, 1.0)?,
        iae: metrics::iae(t, y, 1.0)?,
    }))
}

/// The unit constant input disturbance on `lp`; `None` when it diverged.
fn disturbance_response(
    problem: &TuneProblem,
    spec: &SmithSpec,
    lp: &mut LinearLoop,
    trace: &mut Trace,
) -> flexarm_control::Result<Option<DisturbanceMetrics>> {
    if !trace.run(
        problem,
        spec,
        lp,
        &Scenario::input_step(problem.duration_s, 1.0),
    )? {
        return Ok(None);
    }
    let (t, y) = (&trace.t_s, &trace.y);
    let peak = metrics::peak_deviation(t, y, 0.0)?;
    let recovery_s = if peak.value > 0.0 {
        metrics::recovery_time_s(t, y, 0.0, 0.02 * peak.value)?
    } else {
        Some(0.0)
    };
    Ok(Some(DisturbanceMetrics {
        peak: peak.value,
        recovery_s,
    }))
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
