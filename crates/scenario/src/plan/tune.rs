//! `controller[i].tune` → [`TunePlan`]: defaults from [`flexarm_control::tune`], every
//! range checked with the field named.

use flexarm_control::tune::{Bounds, Constraints, Objective, Range, TuneSpec};

use crate::scene::tune::{TuneObjective, TuneScene};
use crate::scene::{FieldPath, Issue};
use crate::tune::TunePlan;

/// The checked plan of a scene's `tune` table at `at` (`controller[i].tune`).
pub(super) fn tune_plan(t: &TuneScene, at: &FieldPath) -> Result<TunePlan, Issue> {
    let d = Constraints::default();
    let constraints = Constraints {
        vm_min: t.vm_min.unwrap_or(d.vm_min),
        gm_min: t.gm_min.unwrap_or(d.gm_min),
        pm_min_deg: t.pm_min_deg.unwrap_or(d.pm_min_deg),
        dm_min_s: t.dm_min_s.unwrap_or(d.dm_min_s),
        robust_variation: t.robust_variation.unwrap_or(d.robust_variation),
        mismatch: t.mismatch.unwrap_or(d.mismatch),
    };
    let b = Bounds::default();
    let range =
        |v: Option<[f64; 2]>, default: Range| v.map_or(default, |[lo, hi]| Range::new(lo, hi));
    let bounds = Bounds {
        a: range(t.bounds.a, b.a),
        e: range(t.bounds.e, b.e),
        f: range(t.bounds.f, b.f),
        tau_s: t.bounds.tau_s.map(|[lo, hi]| Range::new(lo, hi)),
    };
    let defaults = TuneSpec::default();
    let spec = TuneSpec {
        objective: match t.objective {
            TuneObjective::Settling => Objective::Settling,
            TuneObjective::Iae => Objective::Iae,
            TuneObjective::DisturbancePeak => Objective::DisturbancePeak,
            TuneObjective::DisturbanceRecovery => Objective::DisturbanceRecovery,
        },
        constraints,
        bounds,
        seed: t.seed.unwrap_or(defaults.seed),
        max_evaluations: t.max_evaluations.unwrap_or(defaults.max_evaluations),
    };
    spec.validate().map_err(|e| {
        let field = match &e {
            flexarm_control::Error::InvalidParameter { name, .. } => match name.split_once('.') {
                Some((range, _)) => at.clone().then("bounds").then(range),
                None => at.clone().then(name),
            },
            _ => at.clone(),
        };
        Issue::new(field, e.to_string())
    })?;
    if let Some(n) = t.pareto
        && !(2..=20).contains(&n)
    {
        return Err(Issue::new(
            at.clone().then("pareto"),
            format!("is {n}; must be in 2 ..= 20"),
        ));
    }
    Ok(TunePlan {
        spec,
        pareto: t.pareto,
    })
}
