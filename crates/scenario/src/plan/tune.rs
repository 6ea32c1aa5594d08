//! `controller[i].tune` → [`TunePlan`]: defaults from [`flexarm_tune`], every
//! range checked with the field named.

use flexarm_tune::{Bounds, Constraints, Neighbourhood, Objective, Range, TuneSpec};

use crate::scene::tune::{TuneObjective, TuneScene};
use crate::scene::{FieldPath, Issue};

/// What a scene's `tune = { … }` asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TunePlan {
    /// Objective, constraints, bounds, seed and budget.
    pub spec: TuneSpec,
    /// `pareto = N`: also the trade-off curve of N designs (for `flexarm report`).
    pub pareto: Option<usize>,
}

/// The checked plan of a scene's `tune` table at `at` (`controller[i].tune`), for a plant
/// of delay `delay_s` sampled at `dt_s` (the delay neighbourhood must stay above 0).
pub(super) fn tune_plan(
    t: &TuneScene,
    at: &FieldPath,
    delay_s: f64,
    dt_s: f64,
) -> Result<TunePlan, Issue> {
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
    if t.nominal_only {
        for (set, name) in [
            (t.neighbourhood_gain.is_some(), "neighbourhood_gain"),
            (
                t.neighbourhood_delay_samples.is_some(),
                "neighbourhood_delay_samples",
            ),
        ] {
            if set {
                return Err(Issue::new(
                    at.clone().then(name),
                    "is set with nominal_only = true: choose one (nominal_only tunes \
                     without neighbourhood)",
                ));
            }
        }
    }
    let neighbourhood = if t.nominal_only {
        Neighbourhood::NONE
    } else {
        let d = defaults.neighbourhood;
        Neighbourhood {
            gain_rel: t.neighbourhood_gain.unwrap_or(d.gain_rel),
            delay_samples: t.neighbourhood_delay_samples.unwrap_or(d.delay_samples),
        }
    };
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
        neighbourhood,
    };
    spec.validate().map_err(|e| {
        let field = match &e {
            flexarm_tune::Error::InvalidParameter { name, .. } => match name.split_once('.') {
                Some((range, _)) => at.clone().then("bounds").then(range),
                None => at.clone().then(name),
            },
            _ => at.clone(),
        };
        Issue::new(field, e.to_string())
    })?;
    let samples = (delay_s / dt_s).round();
    if spec.neighbourhood.delay_samples as f64 >= samples {
        return Err(Issue::new(
            at.clone().then("neighbourhood_delay_samples"),
            format!(
                "is {}; must be below the plant's delay in samples ({samples}: Td = {delay_s} \
                 s at dt_s = {dt_s} s)",
                spec.neighbourhood.delay_samples
            ),
        ));
    }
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
