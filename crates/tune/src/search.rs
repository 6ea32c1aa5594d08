//! The search: a seeded Latin hypercube over the log-scaled box, then Nelder–Mead
//! ([`argmin`], on `Vec<f64>`) from the best distinct starts, then a polish of the best;
//! the best feasible candidates are verified on the dense grid in order.
//!
//! The coordinates are `u ∈ [0, 1]^d` (log scale of each range); a simplex vertex outside
//! the box is evaluated at its projection plus a penalty on the excursion, so the simplex
//! is pulled back. Every evaluation is cached by its parameters and recorded.
//!
//! A stop flag ([`tune_with_stop`]) is looked at before every evaluation: once it is raised
//! no design is evaluated any more (a Nelder–Mead run sees +∞ and ends) and the run returns
//! [`Error::Interrupted`] instead of a result.

use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;

use super::evaluate::{Evaluation, Plants, Thoroughness, evaluate, params_at};
use super::{Constraint, Objective, Range, TuneProblem, TuneSpec};
use crate::error::{Error, Result};
use flexarm_control::rng::SplitMix64;

/// Global samples per tuned dimension.
const SAMPLES_PER_DIM: usize = 16;
/// Distinct starts of the local stage.
const STARTS: usize = 3;
/// Initial simplex size of the local stage (in `u`), and of the polish.
const SIMPLEX: f64 = 0.08;
const POLISH_SIMPLEX: f64 = 0.015;
/// Two starts closer than this (max-norm in `u`) are the same start.
const DISTINCT: f64 = 0.1;
/// Penalty per unit of excursion outside the box (in `u`), added to the cost.
const EXCURSION_PENALTY: f64 = 50.0;
/// Feasible candidates verified on the dense grid before giving up.
const VERIFY_CANDIDATES: usize = 25;
/// A constraint within this relative distance of its limit is reported as active.
const ACTIVE_REL: f64 = 0.02;

/// The outcome of a tuning run.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneOutcome {
    /// The best design, verified on the dense grid with every metric; when nothing is
    /// feasible, the candidate closest to feasibility.
    pub best: Evaluation,
    /// Whether `best` satisfies every constraint.
    pub feasible: bool,
    /// The constraints within 2 % of their limit at `best`.
    pub active: Vec<Constraint>,
    /// When infeasible: the constraint the closest candidate misses most, and the best value
    /// of its quantity among the designs that meet every other constraint (e.g. the largest
    /// VM of those), NaN when none did; for the design and stability, over every design.
    pub binding: Option<(Constraint, f64)>,
    /// Designs evaluated (search and verification; at most the spec's `max_evaluations`).
    pub evaluations: usize,
}

/// What a run minimises: the spec's objective, or `1 − VM` (the most robust design, for the
/// trade-off curve).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Goal {
    Objective(Objective),
    MaxVm,
}

struct Ctx<'a> {
    problem: &'a TuneProblem,
    spec: &'a TuneSpec,
    goal: Goal,
    ranges: Vec<Range>,
    plants: Plants,
    stop: Option<&'a AtomicBool>,
}

impl Ctx<'_> {
    /// Whether the stop flag is raised.
    fn stopped(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// [`Error::Interrupted`] once the stop flag is raised.
    fn check_stop(&self) -> Result<()> {
        if self.stopped() {
            Err(Error::Interrupted)
        } else {
            Ok(())
        }
    }

    fn x_of(&self, u: &[f64]) -> Vec<f64> {
        self.ranges.iter().zip(u).map(|(r, &ui)| r.at(ui)).collect()
    }

    fn evaluate(&self, x: &[f64], thoroughness: Thoroughness, all: bool) -> Evaluation {
        let objective = match self.goal {
            Goal::Objective(o) => o,
            Goal::MaxVm => Objective::Settling,
        };
        let params = params_at(&self.problem.base, x);
        let mut e = match self.goal {
            Goal::Objective(_) => evaluate(
                self.problem,
                &self.plants,
                &self.spec.constraints,
                objective,
                params,
                thoroughness,
                all,
            ),
            Goal::MaxVm => {
                // Constraints only; the simulation is for the verified result.
                let mut e = evaluate(
                    self.problem,
                    &self.plants,
                    &self.spec.constraints,
                    objective,
                    params,
                    thoroughness,
                    all || thoroughness == Thoroughness::Verify,
                );
                if e.violations.is_empty() {
                    // The search does not simulate; a verified design keeps its objective.
                    if e.objective.is_none() {
                        e.objective = Some(1.0 - e.vm);
                    }
                    e.cost = 1.0 - e.vm;
                }
                e
            }
        };
        if e.violations.is_empty() && e.objective.is_none() {
            // Not simulated (cannot happen for a feasible design): keep it infeasible.
            e.cost = f64::INFINITY;
        }
        e
    }
}

/// Records every evaluation of one search thread, cached by parameters.
struct Log<'a> {
    ctx: &'a Ctx<'a>,
    seen: RefCell<HashMap<Vec<u64>, f64>>,
    evaluations: RefCell<Vec<Evaluation>>,
    /// Designs this log may evaluate; past it a new point costs +∞ without a design.
    cap: usize,
}

impl<'a> Log<'a> {
    fn new(ctx: &'a Ctx<'a>, cap: usize) -> Self {
        Self {
            ctx,
            seen: RefCell::new(HashMap::new()),
            evaluations: RefCell::new(Vec::new()),
            cap,
        }
    }

    fn cost_at(&self, u: &[f64]) -> f64 {
        let clamped: Vec<f64> = u.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        let excursion: f64 = u.iter().zip(&clamped).map(|(a, b)| (a - b).abs()).sum();
        let x = self.ctx.x_of(&clamped);
        let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        let cached = self.seen.borrow().get(&key).copied();
        if cached.is_none() && (self.evaluations.borrow().len() >= self.cap || self.ctx.stopped()) {
            return f64::INFINITY;
        }
        let cost = cached.unwrap_or_else(|| {
            let e = self.ctx.evaluate(&x, Thoroughness::Search, false);
            let c = e.cost;
            self.seen.borrow_mut().insert(key, c);
            self.evaluations.borrow_mut().push(e);
            c
        });
        cost + EXCURSION_PENALTY * excursion
    }
}

fn threads() -> usize {
    std::thread::available_parallelism()
        .map_or(1, std::num::NonZeroUsize::get)
        .clamp(1, 4)
}

/// Latin hypercube in `[0, 1]^d`: `n` points, one per stratum along every axis.
fn latin_hypercube(n: usize, d: usize, rng: &mut SplitMix64) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![0.0; d]; n];
    for axis in 0..d {
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = (rng.next_f64() * (i + 1) as f64) as usize;
            perm.swap(i, j.min(i));
        }
        for (p, &k) in pts.iter_mut().zip(&perm) {
            p[axis] = (k as f64 + rng.next_f64()) / n as f64;
        }
    }
    pts
}

/// Evaluates points on worker threads; the results are in the order of the points (fewer
/// once the stop flag is raised).
fn evaluate_all(ctx: &Ctx<'_>, points: &[Vec<f64>]) -> Vec<Evaluation> {
    let t = threads().min(points.len()).max(1);
    let chunk = points.len().div_ceil(t).max(1);
    std::thread::scope(|s| {
        let handles: Vec<_> = points
            .chunks(chunk)
            .map(|part| {
                s.spawn(move || {
                    part.iter()
                        .take_while(|_| !ctx.stopped())
                        .map(|u| ctx.evaluate(&ctx.x_of(u), Thoroughness::Search, false))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    })
}

/// One Nelder–Mead run from `start` with a simplex of `size`; the evaluations it made.
/// Nelder–Mead from `start` (simplex edge `size`), evaluating at most `max_evaluations`
/// designs.
fn local(ctx: &Ctx<'_>, start: &[f64], size: f64, max_evaluations: usize) -> Vec<Evaluation> {
    if max_evaluations == 0 {
        return Vec::new();
    }
    let log = Log::new(ctx, max_evaluations);
    let mut simplex = vec![start.to_vec()];
    for axis in 0..start.len() {
        let mut v = start.to_vec();
        // Step inwards when the start is near the upper edge.
        v[axis] += if v[axis] + size <= 1.0 { size } else { -size };
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex);
    let solver = match solver.with_sd_tolerance(1e-4) {
        Ok(s) => s,
        Err(_) => return log.evaluations.into_inner(),
    };
    // The run's result is the recorded evaluations; its own error (none is raised by the
    // cost) would only end the run early.
    // Every iteration evaluates at least one new point or ends (tolerance or the cap's +∞).
    let _ = Executor::new(&log, solver)
        .configure(|s| s.max_iters(max_evaluations as u64))
        .run();
    log.evaluations.into_inner()
}

impl CostFunction for &Log<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.cost_at(u))
    }
}

fn u_of(ctx: &Ctx<'_>, e: &Evaluation) -> Vec<f64> {
    let p = &e.params;
    let mut x = vec![p.a, p.e, p.f];
    if ctx.ranges.len() > 3 {
        x.push(match p.prefilter {
            flexarm_control::design::Prefilter::TimeConstant { tau_s } => tau_s,
            _ => ctx.ranges[3].lo,
        });
    }
    ctx.ranges
        .iter()
        .zip(&x)
        .map(|(r, &v)| r.coordinate(v))
        .collect()
}

fn run(
    problem: &TuneProblem,
    spec: &TuneSpec,
    goal: Goal,
    stop: Option<&AtomicBool>,
) -> Result<TuneOutcome> {
    problem.validate()?;
    spec.validate()?;
    let ctx = Ctx {
        problem,
        spec,
        goal,
        ranges: spec.bounds.ranges(),
        plants: Plants::new(problem, &spec.neighbourhood)?,
        stop,
    };
    let d = ctx.ranges.len();
    // The budget is a hard cap: the verification of the best candidates (or the report of
    // the closest infeasible one) is kept back from the search.
    let reserve = VERIFY_CANDIDATES.min(spec.max_evaluations / 10).max(2);
    let budget = spec.max_evaluations - reserve;
    let mut rng = SplitMix64::new(spec.seed);
    let n_global = (SAMPLES_PER_DIM * d).min(budget / 3).max(4);
    let mut points = latin_hypercube(n_global, d, &mut rng);
    // The base design's own point (the scene's or the paper's values), when in the box.
    let base = &problem.base;
    let mut x0 = vec![base.a, base.e, base.f];
    if let (Some(r), flexarm_control::design::Prefilter::TimeConstant { tau_s }) =
        (ctx.ranges.get(3), base.prefilter)
    {
        x0.push(tau_s.clamp(r.lo, r.hi));
    } else if let Some(r) = ctx.ranges.get(3) {
        x0.push((r.lo * r.hi).sqrt());
    }
    let inside = ctx
        .ranges
        .iter()
        .zip(&x0)
        .all(|(r, &v)| v >= r.lo && v <= r.hi);
    if inside {
        points.push(
            ctx.ranges
                .iter()
                .zip(&x0)
                .map(|(r, &v)| r.coordinate(v))
                .collect(),
        );
    }
    let mut history = evaluate_all(&ctx, &points);
    ctx.check_stop()?;
    // Local stage: the best distinct starts, one thread each.
    let mut order: Vec<usize> = (0..history.len()).collect();
    order.sort_by(|&a, &b| history[a].cost.total_cmp(&history[b].cost));
    let mut starts: Vec<Vec<f64>> = Vec::new();
    for &k in &order {
        let u = u_of(&ctx, &history[k]);
        if starts
            .iter()
            .all(|s| s.iter().zip(&u).any(|(a, b)| (a - b).abs() > DISTINCT))
        {
            starts.push(u);
        }
        if starts.len() == STARTS {
            break;
        }
    }
    let remaining = budget.saturating_sub(history.len());
    let per_start = (remaining * 3 / 4) / starts.len().max(1);
    let locals: Vec<Vec<Evaluation>> = std::thread::scope(|s| {
        let handles: Vec<_> = starts
            .iter()
            .map(|u| {
                let ctx = &ctx;
                s.spawn(move || local(ctx, u, SIMPLEX, per_start))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect()
    });
    for l in locals {
        history.extend(l);
    }
    ctx.check_stop()?;
    // Polish the best with a small simplex.
    if let Some(best) = history.iter().min_by(|a, b| a.cost.total_cmp(&b.cost)) {
        let u = u_of(&ctx, best);
        let left = budget.saturating_sub(history.len());
        history.extend(local(&ctx, &u, POLISH_SIMPLEX, left));
    }
    ctx.check_stop()?;
    finish(&ctx, history, reserve)
}

/// The best verified candidate (at most `reserve − 1` verifications), or the closest
/// infeasible one re-evaluated (one more).
fn finish(ctx: &Ctx<'_>, history: Vec<Evaluation>, reserve: usize) -> Result<TuneOutcome> {
    let mut evaluations = history.len();
    let mut feasible: Vec<&Evaluation> = history.iter().filter(|e| e.feasible()).collect();
    feasible.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let x_of = |e: &Evaluation| {
        let mut x = vec![e.params.a, e.params.e, e.params.f];
        if let (true, flexarm_control::design::Prefilter::TimeConstant { tau_s }) =
            (ctx.ranges.len() > 3, e.params.prefilter)
        {
            x.push(tau_s);
        }
        x
    };
    for cand in feasible.iter().take(reserve - 1) {
        ctx.check_stop()?;
        let v = ctx.evaluate(&x_of(cand), Thoroughness::Verify, true);
        evaluations += 1;
        if v.feasible() {
            let active = v.active(&ctx.spec.constraints, ACTIVE_REL);
            return Ok(TuneOutcome {
                best: v,
                feasible: true,
                active,
                binding: None,
                evaluations,
            });
        }
    }
    // Nothing feasible: the candidate closest to feasibility and its worst constraint.
    let closest = history
        .iter()
        .min_by(|a, b| a.cost.total_cmp(&b.cost))
        .ok_or_else(|| Error::Infeasible {
            reason: "tuning: no candidate was evaluated".into(),
        })?;
    let worst = closest
        .violations
        .iter()
        .max_by(|a, b| {
            let amount = |v: &super::Violation| {
                (v.limit - v.value) / v.limit.abs().max(1e-9)
                    + f64::from(u8::from(matches!(
                        v.constraint,
                        Constraint::Design | Constraint::Stability
                    ))) * 1e3
            };
            amount(a).total_cmp(&amount(b))
        })
        .map(|v| v.constraint);
    // For a margin or test (23): its best value among the designs that meet every other
    // constraint (a design with a larger VM that fails the gain margin says nothing about
    // the VM floor), NaN when no design met all the others. For the design and stability:
    // the best over every design.
    let binding = worst.map(|c| {
        let structural = matches!(c, Constraint::Design | Constraint::Stability);
        let values: Vec<f64> = history
            .iter()
            .filter(|e| {
                e.error.is_none() && (structural || e.violations.iter().all(|v| v.constraint == c))
            })
            .map(|e| e.value_of(c))
            .filter(|v| !v.is_nan())
            .collect();
        let best = if values.is_empty() {
            f64::NAN
        } else if c == Constraint::Stability {
            values.iter().copied().fold(f64::INFINITY, f64::min)
        } else {
            values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        };
        (c, best)
    });
    ctx.check_stop()?;
    let best = ctx.evaluate(&x_of(closest), Thoroughness::Verify, false);
    evaluations += 1;
    Ok(TuneOutcome {
        active: Vec::new(),
        best,
        feasible: false,
        binding,
        evaluations,
    })
}

/// Tunes `(a, e, f[, τ])` of `problem` for `spec`.
///
/// # Errors
/// [`Error::InvalidParameter`] for an invalid problem or spec ([`Error::Control`] for an
/// invalid plant or one whose delay is not a whole number of samples). An infeasible
/// request is not an error: see [`TuneOutcome::feasible`] and [`TuneOutcome::binding`].
pub fn tune(problem: &TuneProblem, spec: &TuneSpec) -> Result<TuneOutcome> {
    tune_with_stop(problem, spec, None)
}

/// [`tune`], looking at `stop` before every evaluation (a signal handler's flag).
///
/// # Errors
/// As [`tune`]; [`Error::Interrupted`] once `stop` is raised (no result: the search did not
/// finish).
pub fn tune_with_stop(
    problem: &TuneProblem,
    spec: &TuneSpec,
    stop: Option<&AtomicBool>,
) -> Result<TuneOutcome> {
    run(problem, spec, Goal::Objective(spec.objective), stop)
}

/// The trade-off between robustness and the objective: `n ≥ 2` designs from the most
/// robust (largest VM under the other constraints) to the best objective (the result of
/// [`tune`]), with the VM floor raised evenly between them (ε-constraint method). Each
/// design is a full tuning run with the spec's seed and budget.
///
/// # Errors
/// As [`tune`]; [`Error::InvalidParameter`] for `n` outside `2 ..= 20`;
/// [`Error::Infeasible`] when the spec itself is infeasible.
pub fn pareto(problem: &TuneProblem, spec: &TuneSpec, n: usize) -> Result<Vec<Evaluation>> {
    if !(2..=20).contains(&n) {
        return Err(Error::invalid("pareto", n as f64, "in 2 ..= 20"));
    }
    let fastest = tune(problem, spec)?;
    pareto_from(problem, spec, n, fastest)
}

/// [`pareto`] with the result of [`tune`] for `spec` already computed.
///
/// # Errors
/// As [`pareto`].
pub fn pareto_from(
    problem: &TuneProblem,
    spec: &TuneSpec,
    n: usize,
    fastest: TuneOutcome,
) -> Result<Vec<Evaluation>> {
    pareto_from_with_stop(problem, spec, n, fastest, None)
}

/// [`pareto_from`], looking at `stop` before every evaluation of every run.
///
/// # Errors
/// As [`pareto_from`]; [`Error::Interrupted`] once `stop` is raised.
pub fn pareto_from_with_stop(
    problem: &TuneProblem,
    spec: &TuneSpec,
    n: usize,
    fastest: TuneOutcome,
    stop: Option<&AtomicBool>,
) -> Result<Vec<Evaluation>> {
    if !(2..=20).contains(&n) {
        return Err(Error::invalid("pareto", n as f64, "in 2 ..= 20"));
    }
    let robust = run(problem, spec, Goal::MaxVm, stop)?;
    if !(fastest.feasible && robust.feasible) {
        let (c, v) = fastest
            .binding
            .or(robust.binding)
            .unwrap_or((Constraint::Design, 0.0));
        let found = if v.is_nan() {
            "no design met the other constraints".to_owned()
        } else {
            format!(
                "best {} among the designs meeting the others: {v}",
                c.quantity()
            )
        };
        return Err(Error::Infeasible {
            reason: format!("tuning: {} cannot be met ({found})", c.name()),
        });
    }
    let (vm_fast, vm_robust) = (fastest.best.vm, robust.best.vm);
    let mut out = vec![robust.best];
    for k in (1..n - 1).rev() {
        let level = vm_fast + (vm_robust - vm_fast) * k as f64 / (n - 1) as f64;
        let mut s = *spec;
        s.constraints.vm_min = s.constraints.vm_min.max(level);
        let r = tune_with_stop(problem, &s, stop)?;
        if r.feasible {
            out.push(r.best);
        }
    }
    out.push(fastest.best);
    Ok(out)
}

/// One design `x = (a, e, f[, τ])` of `problem` evaluated as the tuning's result is: every
/// constraint of `spec` on the dense grid, every metric (a grid search or a re-check).
///
/// # Errors
/// As [`tune`] for an invalid problem or spec; [`Error::InvalidParameter`] for an `x`
/// whose length is not the number of tuned parameters.
pub fn evaluate_design(problem: &TuneProblem, spec: &TuneSpec, x: &[f64]) -> Result<Evaluation> {
    problem.validate()?;
    spec.validate()?;
    let ctx = Ctx {
        problem,
        spec,
        goal: Goal::Objective(spec.objective),
        ranges: spec.bounds.ranges(),
        plants: Plants::new(problem, &spec.neighbourhood)?,
        stop: None,
    };
    if x.len() != ctx.ranges.len() {
        return Err(Error::invalid(
            "x",
            x.len() as f64,
            format!("{} values (a, e, f[, tau_s])", ctx.ranges.len()),
        ));
    }
    Ok(ctx.evaluate(x, Thoroughness::Verify, true))
}
