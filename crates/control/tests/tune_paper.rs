//! `tune` on the paper's plant (defaults plus PM ≥ 45°, GM ≥ 2.5): at least 30 % faster
//! than the paper's design, every constraint held, better than the best point of a
//! 6 × 6 × 6 grid under the same constraints, deterministic for a seed; an infeasible VM
//! floor names the constraint and the best VM found.

use flexarm_control::PlantModel;
use flexarm_control::design::{DEFAULT_EPSILON_S, DesignParams};
use flexarm_control::tune::{Constraint, TuneProblem, TuneSpec, evaluate_design, tune};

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

fn spec() -> TuneSpec {
    let mut s = TuneSpec::default();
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
