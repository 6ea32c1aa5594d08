//! `tune` on the paper's plant (defaults plus PM ≥ 45°, GM ≥ 2.5, nominal objective): at least 30 % faster
//! than the paper's design, every constraint held, better than the best point of a
//! 6 × 6 × 6 grid under the same constraints, deterministic for a seed; an infeasible VM
//! floor names the constraint and the best VM found. With the default constraints the
//! robust objective's design settles within 10 % of its nominal settling time on the plant
//! with K ±1 %, ±2 % and Td ±1 sample, each simulated here on its own plant; the nominal
//! optimum does not. A raised stop flag ends a search (and a trade-off curve) with
//! `Interrupted` and no result.

use flexarm_control::PlantModel;
use flexarm_control::design::{DEFAULT_EPSILON_S, DesignParams, SmithDesign};
use flexarm_control::realtime::{DiscreteSmith, RealTimeController, SmithSpec};
use flexarm_control::sim::LinearLoop;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use flexarm_tune::{
    Constraint, Error, Neighbourhood, TuneProblem, TuneSpec, evaluate_design,
    pareto_from_with_stop, tune, tune_with_stop,
};

fn problem() -> TuneProblem {
    let plant = PlantModel::paper();
    TuneProblem {
        base: DesignParams {
            epsilon_s: DEFAULT_EPSILON_S,
            ..DesignParams::for_plant(&plant)
        },
        plant,
        dt_s: 1e-3,
        duration_s: 40.0,
    }
}

/// The nominal objective (no neighbourhood): the values of the tuning before the robust
/// objective, kept as they were (the robust default is tested below).
fn spec() -> TuneSpec {
    let mut s = TuneSpec {
        neighbourhood: Neighbourhood::NONE,
        ..TuneSpec::default()
    };
    s.constraints.pm_min_deg = 45.0;
    s.constraints.gm_min = 2.5;
    s
}

#[test]
fn tuned_paper_design_is_faster_than_the_paper_and_the_grid() {
    let (p, s) = (problem(), spec());
    let out = tune(&p, &s).expect("tune");
    assert!(out.feasible, "{out:?}");
    let b = &out.best;
    let ts = b.settling_time_s.expect("settles");
    assert!(ts <= 4.98, "tuned settling {ts} s ({b:?})");
    assert!(b.vm >= 0.6 && b.gm.unwrap_or(f64::INFINITY) >= 2.5);
    assert!(b.pm_deg.unwrap_or(f64::INFINITY) >= 45.0);
    assert!(b.robust_min_ratio > 1.0 && b.mismatch_ratio > 1.0);
    assert_eq!(b.unstable_poles, Some(0));
    // The paper's design for reference: 7.11 s.
    let paper = evaluate_design(&p, &s, &[1.0, 2.0, 2.0]).expect("paper");
    assert!((paper.settling_time_s.expect("settles") - 7.11).abs() < 0.1);
    // The 6 × 6 × 6 grid.
    let lin = |lo: f64, hi: f64, k: usize| lo + (hi - lo) * k as f64 / 5.0;
    let mut grid_best = f64::INFINITY;
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..6 {
                let x = [lin(0.6, 2.0, i), lin(1.0, 4.0, j), lin(1.0, 6.0, k)];
                let e = evaluate_design(&p, &s, &x).expect("grid point");
                if e.feasible() {
                    grid_best = grid_best.min(e.objective.expect("feasible"));
                }
            }
        }
    }
    assert!(grid_best.is_finite());
    // The minimised (robust) objective of both.
    assert!(ts < grid_best, "tuned {ts} s vs grid best {grid_best} s");
    // Deterministic for a seed.
    let again = tune(&p, &s).expect("tune");
    assert_eq!(again.best, out.best);
    assert_eq!(again.evaluations, out.evaluations);
}

#[test]
fn an_infeasible_vector_margin_names_the_constraint_and_the_best_vm() {
    let mut s = spec();
    s.constraints.vm_min = 0.95;
    s.max_evaluations = 150;
    let out = tune(&problem(), &s).expect("tune");
    assert!(!out.feasible);
    let (c, best) = out.binding.expect("binding constraint");
    assert_eq!(c, Constraint::VectorMargin);
    assert!(best > 0.6 && best < 0.95, "best VM {best}");
    assert!(out.evaluations <= 150, "{} designs", out.evaluations);
}

/// The budget is a hard cap, verification included, down to the smallest allowed one.
#[test]
fn the_evaluation_budget_is_never_exceeded() {
    for budget in [20, 33, 60] {
        let mut s = spec();
        s.max_evaluations = budget;
        let out = tune(&problem(), &s).expect("tune");
        assert!(
            out.evaluations <= budget && out.evaluations >= budget / 2,
            "{} designs for a budget of {budget}",
            out.evaluations
        );
        let mut s = spec();
        s.max_evaluations = budget;
        s.constraints.vm_min = 0.95;
        let out = tune(&problem(), &s).expect("tune");
        assert!(!out.feasible);
        assert!(
            out.evaluations <= budget,
            "{} designs (infeasible)",
            out.evaluations
        );
    }
}

/// The 2 % settling time of the unit set-point step of `design` on `plant`, computed here:
/// the plant and the controller stepped by hand, the settling time the first sample after
/// the last one outside `[0.98, 1.02]`.
fn settling_on(plant: &PlantModel, design: &SmithDesign, dt_s: f64, duration_s: f64) -> f64 {
    let mut lp = LinearLoop::new(plant, dt_s).expect("plant");
    let mut ctl = DiscreteSmith::new(&SmithSpec::from_design(design), dt_s).expect("controller");
    let n = (duration_s / dt_s).round() as usize;
    let mut y = 0.0;
    let mut last_out = None;
    for k in 0..=n {
        if (y - 1.0_f64).abs() > 0.02 {
            last_out = Some(k);
        }
        assert!(y.is_finite() && y.abs() < 1e6, "diverged at sample {k}");
        let u = ctl.step(1.0, y);
        lp.advance(u);
        y = lp.output();
    }
    let k = last_out.expect("starts outside the band");
    assert!(k < n, "never settles");
    (k + 1) as f64 * dt_s
}

/// Issue 25 item 6: the default tuning (the defaults of `flexarm tune`) of the paper's plant
/// settles in ≤ 5 s and within 10 % of that with the plant gain 1 % and 2 % off and the
/// delay one sample off, each plant simulated here independently of the tuner.
#[test]
fn the_default_tuned_design_survives_a_small_change_of_the_plant() {
    let p = problem();
    let s = TuneSpec::default();
    assert_eq!(s.neighbourhood, Neighbourhood::default());
    let out = tune(&p, &s).expect("tune");
    assert!(out.feasible, "{out:?}");
    let b = &out.best;
    // Today's constraints.
    assert!(b.vm >= 0.6 && b.gm.unwrap_or(f64::INFINITY) >= 2.0, "{b:?}");
    assert!(b.pm_deg.unwrap_or(f64::INFINITY) >= 40.0, "{b:?}");
    assert!(b.robust_min_ratio > 1.0 && b.mismatch_ratio > 1.0, "{b:?}");
    assert_eq!(b.unstable_poles, Some(0));
    let design = SmithDesign::new(&b.params).expect("design");
    let nominal = settling_on(&p.plant, &design, p.dt_s, p.duration_s);
    // The tuner's own nominal figure agrees to a sample.
    let reported = b.settling_time_s.expect("settles");
    assert!(
        (nominal - reported).abs() <= 1.5 * p.dt_s,
        "{nominal} vs {reported}"
    );
    assert!(nominal <= 5.0, "nominal settling {nominal} s");
    let mut cases: Vec<(String, PlantModel)> = Vec::new();
    for factor in [0.98, 0.99, 1.01, 1.02] {
        let mut q = p.plant.clone();
        q.gain *= factor;
        cases.push((format!("K ×{factor}"), q));
    }
    for samples in [-1.0, 1.0] {
        let mut q = p.plant.clone();
        q.delay_s = (0.2 / p.dt_s + samples) * p.dt_s;
        cases.push((format!("Td {samples:+} sample"), q));
    }
    for (name, q) in &cases {
        let ts = settling_on(q, &design, p.dt_s, p.duration_s);
        assert!(
            ts <= 1.1 * nominal,
            "{name}: settles in {ts} s, nominal {nominal} s (> 1.1×)"
        );
    }
    // The sensitivity reported: the worst of the six neighbours over the nominal value.
    assert_eq!(b.neighbours.len(), 6);
    let worst = b
        .neighbours
        .iter()
        .map(|n| n.objective)
        .fold(reported, f64::max);
    assert_eq!(b.objective, Some(worst));
    assert_eq!(b.sensitivity(), Some(worst / reported));
    // The optimum of the nominal objective (this design with the neighbourhood off) sits
    // on the edge of the band: 1 % less gain costs more than 10 %.
    let mut nominal_only = s;
    nominal_only.neighbourhood = Neighbourhood::NONE;
    let old = tune(&p, &nominal_only).expect("tune");
    let old_design = SmithDesign::new(&old.best.params).expect("design");
    let old_nominal = settling_on(&p.plant, &old_design, p.dt_s, p.duration_s);
    let mut q = p.plant.clone();
    q.gain *= 0.99;
    let old_low = settling_on(&q, &old_design, p.dt_s, p.duration_s);
    assert!(
        old_low > 1.1 * old_nominal,
        "nominal optimum: {old_low} s at K ×0.99 vs {old_nominal} s"
    );
    assert!(old.best.neighbours.is_empty() && old.best.sensitivity() == Some(1.0));
}

/// The stop flag is looked at before every evaluation: raised before the search, nothing is
/// evaluated; raised while it runs (50 ms into a search of 600 designs), the search ends
/// with `Interrupted` instead of a result; the trade-off curve's runs too.
#[test]
fn a_raised_stop_flag_ends_the_search_without_a_result() {
    let (p, s) = (problem(), spec());
    let raised = AtomicBool::new(true);
    assert!(matches!(
        tune_with_stop(&p, &s, Some(&raised)),
        Err(Error::Interrupted)
    ));
    let stop = AtomicBool::new(false);
    let during = std::thread::scope(|scope| {
        scope.spawn(|| {
            std::thread::sleep(Duration::from_millis(50));
            stop.store(true, Ordering::Relaxed);
        });
        tune_with_stop(&p, &s, Some(&stop))
    });
    assert!(matches!(during, Err(Error::Interrupted)), "{during:?}");
    // A small search (the smallest budget) for the curve's starting point.
    let small = TuneSpec {
        max_evaluations: 20,
        ..s
    };
    let lowered = AtomicBool::new(false);
    let fastest = tune_with_stop(&p, &small, Some(&lowered)).expect("an unraised flag: a result");
    assert!(matches!(
        pareto_from_with_stop(&p, &small, 3, fastest, Some(&raised)),
        Err(Error::Interrupted)
    ));
}
