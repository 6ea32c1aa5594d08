//! The JSON of `run --json` and `identify --json` (keys are stable and tested).

use serde_json::{Value, json};

use flexarm_control::PlantModel;
use flexarm_ident::{OrderRule, RelativeErrors};

use super::ident_table::{IdentTable, ModeRow};
use super::{Check, Expectation, IdentOutcome, Metrics, RunResult};
use crate::design::{ControllerDesign, DesignKind};
use crate::plan::DESIGN_BAND_RAD_S;
use crate::scene::CaseKind;
use crate::verdict::LoopVerdict;

/// A finite number, else JSON `null` (a metric that does not apply or was not reached).
pub(crate) fn num(x: Option<f64>) -> Value {
    match x {
        Some(v) if v.is_finite() => json!(v),
        _ => Value::Null,
    }
}

/// The JSON of any domain type that serialises itself (`null` if it cannot be represented).
fn value_of<T: serde::Serialize>(x: &T) -> Value {
    serde_json::to_value(x).unwrap_or(Value::Null)
}

/// A model as the JSON object of `identify --json`: `gain`, `delay_s`, `motor`, `modes[]`
/// (the model type's own serde form).
#[must_use]
pub fn model_json(m: &PlantModel) -> Value {
    value_of(m)
}

/// `(identified − nominal)/|nominal|` in the shape of [`model_json`] (the first
/// `min(len)` modes; a zero nominal value gives `null`): [`RelativeErrors`]'s serde form.
#[must_use]
pub fn relative_error_json(identified: &PlantModel, nominal: &PlantModel) -> Value {
    value_of(&RelativeErrors::new(identified, nominal))
}

/// `nominal`, `identified` (the nominal model when no experiment ran), `relative_error`
/// (against the nominal), `experiment`; `simulated` (the simulated plant's own model) with
/// `simulated_reference`; `parameters[]` (per parameter: nominal, simulated, shift,
/// identified, `std_err`, err and `err_sigmas` against the simulated plant); `undetermined`
/// (the parameters whose standard error is not finite); `modes[]` (every
/// nominal mode, over-damped ones with their real roots, and the fitted mode matched with
/// it); `order` (the chosen number of modes, the rule and every order tried); `design_modes`
/// (which nominal modes a design's `R̂0` keeps and why the others are omitted);
/// `design_modes_identified` (the same for the identified model that `model = "identified"`
/// designs use, with each mode's nominal index and the nominal modes not fitted; `null`
/// without an experiment); `notes` (what the plan left out or changed, and the order
/// search's warnings).
#[must_use]
pub fn identification_json(ident: &IdentOutcome) -> Value {
    let identified = ident.identified_model();
    let t = &ident.table;
    json!({
        "nominal": model_json(&ident.nominal),
        "identified": model_json(identified),
        "relative_error": relative_error_json(identified, &ident.nominal),
        "experiment": ident.identified.is_some(),
        "simulated": model_json(&t.simulated),
        "reference": model_json(&t.reference),
        "simulated_reference": t.reference_text,
        "parameters": parameters_json(t),
        "modes": t.modes.iter().map(mode_json).collect::<Vec<_>>(),
        "order": ident.order.as_ref().map_or(Value::Null, |o| json!({
            "n_modes": o.n_modes,
            "rule": match o.rule {
                OrderRule::Fixed => "fixed",
                OrderRule::NoiseFloor => "noise_floor",
                OrderRule::NoiseFloorBic => "noise_floor_bic",
                OrderRule::Bic => "bic",
            },
            "tried": o.tried.iter().map(|t| json!({
                "n_modes": t.n_modes,
                "parameters": t.parameters,
                "chi2": num(t.chi2),
                "reduced_chi2": num(t.reduced_chi2),
                "bic": num(t.bic),
                "at_noise_floor": t.at_noise_floor,
                "error": t.error,
            })).collect::<Vec<_>>(),
        })),
        "snr": ident.snr.as_ref().map_or(Value::Null, |s| json!({
            "lines": s.lines,
            "exact_lines": s.exact_lines,
            "min_db": num(Some(s.min_db)),
            "min_freq_rad_s": s.min_freq_rad_s,
            "median_db": num(Some(s.median_db)),
            "max_db": num(Some(s.max_db)),
        })),
        "undetermined": t.undetermined(),
        "notes": ident.notes,
        "design_modes": design_modes_json(&ident.nominal),
        "design_modes_identified": ident
            .identified
            .as_ref()
            .map_or(Value::Null, |id| identified_design_modes_json(&id.model, t)),
    })
}

/// What a `model = "identified"` design uses: [`design_modes_json`] of the identified model,
/// with the nominal mode each identified mode was matched with (`nominal_index`, `null`
/// when unmatched) and the nominal modes the fit has no mode for (`not_fitted`).
fn identified_design_modes_json(identified: &PlantModel, t: &IdentTable) -> Value {
    let nominal_of = |i: usize| t.modes.iter().find(|m| m.identified_index == Some(i));
    let mut v = design_modes_json(identified);
    let not_fitted: Vec<usize> = t
        .modes
        .iter()
        .filter(|m| m.identified_index.is_none())
        .map(|m| m.index)
        .collect();
    if let Value::Object(map) = &mut v {
        map.insert(
            "nominal_index".into(),
            json!(
                (0..identified.modes.len())
                    .map(|i| nominal_of(i).map(|m| m.index))
                    .collect::<Vec<_>>()
            ),
        );
        map.insert("not_fitted".into(), json!(not_fitted));
    }
    v
}

fn parameters_json(t: &IdentTable) -> Value {
    t.rows
        .iter()
        .map(|r| {
            json!({
                "name": r.name,
                "nominal": num(Some(r.nominal)),
                "simulated": num(Some(r.simulated)),
                "shift_rel": num(r.shift_rel),
                "reference": num(Some(r.reference)),
                "identified": num(r.identified),
                "std_err": num(r.std_err),
                "err": num(r.err),
                "err_rel": num(r.err_rel),
                "err_sigmas": num(r.err_sigmas),
                "sigma_floored": r.sigma_floored,
                "continuum": num(r.continuum),
            })
        })
        .collect()
}

fn pair_json(p: flexarm_control::PolePair) -> Value {
    match p.real_roots() {
        Some((a, b)) => json!({
            "freq_rad_s": p.freq_rad_s, "damping": p.damping, "real_roots_rad_s": [a, b],
        }),
        None => json!({"freq_rad_s": p.freq_rad_s, "damping": p.damping}),
    }
}

fn mode_json(m: &ModeRow) -> Value {
    json!({
        "index": m.index,
        "kind": if m.overdamped { "over_damped" } else { "resonant" },
        "zeros": pair_json(m.nominal.antiresonance()),
        "poles": pair_json(m.nominal.resonance()),
        "simulated": m.simulated.map_or(Value::Null, |s| json!({
            "zeros": pair_json(s.antiresonance()),
            "poles": pair_json(s.resonance()),
        })),
        "identified_index": m.identified_index,
    })
}

/// Which modes of `nominal` a design's `R̂0` keeps, the omitted ones each with its reason,
/// and one sentence for all of them (see [`design_modes_summary`]).
#[must_use]
pub fn design_modes_json(nominal: &PlantModel) -> Value {
    match flexarm_control::reduction::design_modes(nominal, DESIGN_BAND_RAD_S) {
        Ok(d) => json!({
            "kept": d.kept,
            "omitted": d.omitted.iter().map(|m| json!({
                "index": m.index,
                "reason": m.to_string(),
            })).collect::<Vec<_>>(),
            "summary": design_modes_summary(nominal, &d),
        }),
        Err(e) => json!({"error": e.to_string()}),
    }
}

/// One sentence on the design model: every mode kept, or e.g. "modes 3–4 over-damped (real
/// poles and zeros at 1136 rad/s and above): omitted from R̂0; their effect on |R0| below
/// 100 rad/s is < 1.2e-4 % (phase < 8.1e-3°)", the effect being that of all omitted factors
/// together, `max |(|R0/R̂0| − 1)|` on 400 log-spaced points of `(band·1e-4, band]`.
#[must_use]
pub fn design_modes_summary(
    nominal: &PlantModel,
    d: &flexarm_control::reduction::DesignModes,
) -> String {
    if d.omitted.is_empty() {
        return format!("every mode ({}) is used for design", nominal.modes.len());
    }
    let idx: Vec<usize> = d.omitted.iter().map(|m| m.index + 1).collect();
    let names = match (idx.first(), idx.last()) {
        (Some(a), Some(b)) if idx.len() > 1 && b - a + 1 == idx.len() => format!("modes {a}–{b}"),
        (Some(a), _) if idx.len() == 1 => format!("mode {a}"),
        _ => format!(
            "modes {}",
            idx.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let slowest = d
        .omitted
        .iter()
        .flat_map(|m| [m.mode.antiresonance(), m.mode.resonance()])
        .map(|p| p.real_roots().map_or(p.freq_rad_s, |(a, _)| a.abs()))
        .fold(f64::INFINITY, f64::min);
    let (mut mag, mut phase) = (0.0f64, 0.0f64);
    for i in 0..400 {
        let w = DESIGN_BAND_RAD_S * 10f64.powf(-4.0 + 4.0 * f64::from(i) / 399.0);
        let ratio = nominal.r0_response(w) / d.model.r0_response(w);
        mag = mag.max((ratio.norm() - 1.0).abs());
        phase = phase.max(ratio.arg().to_degrees().abs());
    }
    format!(
        "{names} over-damped (real poles and zeros at {slowest:.0} rad/s and above): omitted \
         from R̂0; their effect on |R0| below {DESIGN_BAND_RAD_S} rad/s is < {:.3e} % (phase < \
         {phase:.3e}°)",
        100.0 * mag
    )
}

/// `{"kind": kind, …fields of v}`.
fn with_kind(kind: &str, v: Value) -> Value {
    let mut map = serde_json::Map::new();
    map.insert("kind".into(), json!(kind));
    if let Value::Object(fields) = v {
        map.extend(fields);
    }
    Value::Object(map)
}

/// A design as JSON: the model, `b`, `c`, `d`, prefilter / tuning, margins, stability, and
/// `analysis_omitted_modes` (the nominal modes above Nyquist its analysed loop left out, their
/// effect below Nyquist, the small-gain certificate and the note; `null` for the whole plant).
#[must_use]
pub fn design_json(d: &ControllerDesign) -> Value {
    let analysis = d.analysis.as_ref();
    let specific = match &d.kind {
        DesignKind::Proposed(s) => {
            let mut v = with_kind("proposed", value_of(&s.summary()));
            v["prefilter"] = json!({
                "tau_s": num(s.prefilter_tau_s()),
                "rule": s.prefilter_rule().as_str(),
                "reason": s.prefilter_rule().reason(),
            });
            v
        }
        DesignKind::Baseline(t) => with_kind("baseline", value_of(t)),
        DesignKind::Pid(p) => with_kind("pid", value_of(p)),
        DesignKind::ContinuousLti(c) => json!({
            "kind": "continuous_lti",
            "delay_s": c.delay_s,
            "discretisation": value_of(&c.method),
            "prefilter": c.prefilter.is_some(),
        }),
        DesignKind::DiscreteLti(l) => with_kind("discrete_lti", value_of(l)),
        DesignKind::External(x) => json!({
            "kind": "external",
            "command": x.command,
            "timeout_s": x.timeout_s,
        }),
    };
    let mut v = json!({
        "name": d.name,
        "design": specific,
        "model": model_json(&d.model),
        "ignore_flexible_modes": d.ignores_flexible_modes,
        "design_modes": d.design_modes,
        "omitted_modes": d.omitted_modes.iter().map(|m| json!({
            "index": m.index,
            "reason": m.to_string(),
        })).collect::<Vec<_>>(),
        "analysis_omitted_modes": analysis
            .and_then(|a| a.omitted_above_nyquist.as_ref())
            .map_or(Value::Null, |o| json!({
                "modes": o.band.omitted,
                "nyquist_rad_s": o.band.nyquist_rad_s,
                "max_magnitude_effect": o.band.max_magnitude_effect,
                "max_phase_effect_deg": o.band.max_phase_effect_deg,
                "certificate": o.certificate,
                "note": o.note(),
            })),
        "torque_limit_nm": num(d.torque_limit_nm),
        // The numbers as computed, with the verdict beside them (crate::verdict).
        "margins": analysis.map(|a| {
            LoopVerdict::of_analysis(a).margins_json(value_of(&a.margins.summary()))
        }),
        "sampled_loop": analysis.map(|a| a.sampled),
        "stable": analysis.map(|a| a.stability.is_stable()),
        "unstable_poles": analysis.map(|a| a.stability.unstable_poles),
        // The sampled loop's largest closed-loop |z| (null for a continuous loop).
        "spectral_radius": analysis.map(|a| num(a.stability.spectral_radius)),
    });
    // Only for a controller the scene asked to tune (`tune = { … }`).
    if let Some((t, p)) = d
        .tuned
        .as_ref()
        .and_then(|t| t.plan.tune.as_ref().map(|p| (t, p)))
    {
        v["tuned"] = crate::tune::tuned_json(&p.spec, &t.outcome, t.pareto.as_deref());
    }
    v
}

/// The metric keys of a run (of one output).
fn metrics_json(m: &Metrics, kind: CaseKind) -> Value {
    json!({
        "settling_time_s": num(m.settling_time_s),
        "overshoot_pct": num(m.overshoot_pct),
        "rise_time_s": num(m.rise_time_s),
        "iae": num(m.iae),
        "disturbance_peak": num(m.disturbance_peak),
        "disturbance_peak_time_s": num(m.disturbance_peak_time_s),
        "recovery_time_s": num(m.recovery_time_s),
        "disturbance_residual": if kind == CaseKind::Step { Value::Null } else { num(m.residual) },
        "residual": num(m.residual),
    })
}

/// A run as the JSON object of `run --json` (`runs[]`): the metrics of the true output
/// (the hub rate before the sensor's noise and quantisation; what expectations judge) at
/// the top level, the same keys of the measured output under `measured` (equal for an
/// exact sensor).
#[must_use]
pub fn run_json(r: &RunResult) -> Value {
    let mut v = json!({
        "controller": r.controller,
        "case": r.case,
        "stable": r.stable,
    });
    if let (Value::Object(map), Value::Object(metrics)) = (&mut v, metrics_json(&r.metrics, r.kind))
    {
        map.extend(metrics);
    }
    let rest = json!({
        "measured": metrics_json(&r.measured, r.kind),
        "diverged": r.sim.diverged(),
        "diverged_at_s": num(r.diverged().map(|d| d.0)),
        "growing": r.growing,
        "interrupted": r.interrupted,
    });
    if let (Value::Object(map), Value::Object(rest)) = (&mut v, rest) {
        map.extend(rest);
    }
    v
}

/// An expectation as JSON, typed: `name`, `controller`, `case`, `metric`, `op` (`<=`, `<`,
/// `>=` or `==`), `limit` and `value` (numbers, `null` where there is no number; `null` for a
/// boolean check), `expected` and `actual` (booleans of a boolean check, else `null`), `ok`.
#[must_use]
pub fn expectation_json(e: &Expectation) -> Value {
    let (op, limit, value, expected, actual) = match e.check {
        Check::Bound { op, limit, value } => (
            op.as_str(),
            num(limit),
            num(value),
            Value::Null,
            Value::Null,
        ),
        Check::Flag { expected, actual } => (
            "==",
            Value::Null,
            Value::Null,
            json!(expected),
            json!(actual),
        ),
    };
    json!({
        "name": e.name,
        "controller": e.controller,
        "case": e.case,
        "metric": e.metric,
        "op": op,
        "limit": limit,
        "value": value,
        "expected": expected,
        "actual": actual,
        "ok": e.ok,
    })
}
