//! `flexarm tune SCENE`: chooses `a`, `e`, `f` (and τ) of a proposed controller for the best
//! response that keeps the robustness asked for.
//!
//! ```text
//! SCENE ─ plan ─ controller (--controller, else the first proposed one)
//!   ─ model: identified (the scene's experiment) | nominal | explicit, as `run`
//!   ─ scenario::tune::problem ─ flexarm_tune::{tune, pareto}: the robust objective (worst
//!     over the plant and its neighbours, K ±g/2, ±g and Td ±1..n samples; --nominal-only)
//!   ─▶ table | --json (with the objective on every neighbour); --write-scene OUT.toml (a copy with the tuned controller)
//!   infeasible ─▶ exit 2 naming the constraint and the best value reached
//! ```

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde_json::json;

use flexarm_control::design::Prefilter;
use flexarm_plant::Backend;
use flexarm_scenario::plan::{ControllerPlan, Tuning};
use flexarm_scenario::tune::{infeasible_message, problem, tuned_json};
use flexarm_scenario::{LoadedScene, pipeline};
use flexarm_tune::{
    Bounds, Constraints, Evaluation, Neighbourhood, Objective, Range, TuneSpec,
    pareto_from_with_stop, tune_with_stop,
};

use crate::exit::EXIT_OK;

/// Flags of `flexarm tune`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct TuneArgs {
    /// The scene file.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// The proposed controller to tune (default: the scene's first proposed controller).
    #[arg(long, value_name = "NAME")]
    pub controller: Option<String>,
    /// What to minimise: settling | iae | disturbance_peak | disturbance_recovery.
    #[arg(long, default_value = "settling")]
    pub objective: String,
    /// Smallest vector margin, in [0, 1].
    #[arg(long = "vm-min", default_value_t = 0.6)]
    pub vm_min: f64,
    /// Smallest gain margin, ≥ 1.
    #[arg(long = "gm-min", default_value_t = 2.0)]
    pub gm_min: f64,
    /// Smallest phase margin (degrees), in [0, 180).
    #[arg(long = "pm-min-deg", default_value_t = 40.0)]
    pub pm_min_deg: f64,
    /// Smallest delay margin (s), ≥ 0 (0: not constrained).
    #[arg(long = "dm-min-s", default_value_t = 0.0)]
    pub dm_min_s: f64,
    /// Relative variation v of every plant parameter in test (23), in [0, 1) (0: no test).
    #[arg(long = "robust-variation", default_value_t = 0.2)]
    pub robust_variation: f64,
    /// Relative increase m of K̂ and T̂d in the mismatch test (23), in [0, 10] (0: no test).
    #[arg(long, default_value_t = 0.25)]
    pub mismatch: f64,
    /// The search box, e.g. `a=0.5:3,e=1:6,f=1:10,tau=0.1:5` (each part optional; `tau`
    /// tunes the prefilter, which otherwise stays as the scene sets it). Defaults: a 0.2:5,
    /// e 0.5:10, f 0.5:20.
    #[arg(long, value_name = "NAME=LO:HI,…")]
    pub bounds: Option<String>,
    /// Seed of the search.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Evaluation budget: at most this many designs per tuning run, verification included
    /// (20 ..= 100000).
    #[arg(long = "max-evaluations", default_value_t = 600)]
    pub max_evaluations: usize,
    /// Robust objective: relative change g of the plant gain, in [0, 0.5]; the objective is
    /// the worst over the nominal plant and the plant with K·(1 ± g/2), K·(1 ± g) and Td ± 1
    /// ..= --neighbourhood-delay-samples samples (each changed alone).
    #[arg(long = "neighbourhood-gain", default_value_t = Neighbourhood::default().gain_rel)]
    pub neighbourhood_gain: f64,
    /// Robust objective: largest change of the plant delay in samples, in 0 ..= 20 and below
    /// the plant's delay in samples.
    #[arg(
        long = "neighbourhood-delay-samples",
        default_value_t = Neighbourhood::default().delay_samples
    )]
    pub neighbourhood_delay_samples: usize,
    /// Tune the objective on the nominal plant only (no neighbourhood: the pre-robust
    /// tuning, whose optimum may sit where a 1 % change of the plant moves the objective).
    #[arg(
        long = "nominal-only",
        conflicts_with_all = ["neighbourhood_gain", "neighbourhood_delay_samples"]
    )]
    pub nominal_only: bool,
    /// Also N designs from the most robust to the fastest (VM vs the objective), 2 ..= 20.
    #[arg(long, value_name = "N")]
    pub pareto: Option<usize>,
    /// Simulation backend of the identification experiment (default: the scene's).
    #[arg(long, value_name = "rapier|linear")]
    pub backend: Option<Backend>,
    /// The limits that protect the machine (`--max-samples`, `--max-rapier-cpu-s`).
    #[command(flatten)]
    pub limits: super::LimitArgs,
    /// Write a copy of the scene with the tuned controller to this file (comments are not
    /// kept).
    #[arg(long = "write-scene", value_name = "OUT.toml")]
    pub write_scene: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Parses `--bounds`.
///
/// # Errors
/// A malformed part, named.
pub fn parse_bounds(text: Option<&str>) -> Result<Bounds> {
    let mut b = Bounds::default();
    let Some(text) = text else {
        return Ok(b);
    };
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, range) = part
            .split_once('=')
            .ok_or_else(|| anyhow!("--bounds: `{part}` is not NAME=LO:HI"))?;
        let (lo, hi) = range
            .split_once(':')
            .ok_or_else(|| anyhow!("--bounds: `{part}` is not NAME=LO:HI"))?;
        let parse = |s: &str| -> Result<f64> {
            s.trim()
                .parse::<f64>()
                .map_err(|_| anyhow!("--bounds: `{s}` in `{part}` is not a number"))
        };
        let r = Range::new(parse(lo)?, parse(hi)?);
        match name.trim() {
            "a" => b.a = r,
            "e" => b.e = r,
            "f" => b.f = r,
            "tau" | "tau_s" => b.tau_s = Some(r),
            other => bail!("--bounds: unknown parameter `{other}` (a, e, f, tau)"),
        }
    }
    b.validate().map_err(|e| anyhow!("--bounds: {e}"))?;
    Ok(b)
}

/// The spec of the flags.
///
/// # Errors
/// A flag out of range, named.
pub fn spec(args: &TuneArgs) -> Result<TuneSpec> {
    let objective = Objective::from_name(&args.objective).ok_or_else(|| {
        anyhow!(
            "--objective `{}`: must be one of {}",
            args.objective,
            Objective::ALL.map(Objective::name).join(", ")
        )
    })?;
    let s = TuneSpec {
        objective,
        constraints: Constraints {
            vm_min: args.vm_min,
            gm_min: args.gm_min,
            pm_min_deg: args.pm_min_deg,
            dm_min_s: args.dm_min_s,
            robust_variation: args.robust_variation,
            mismatch: args.mismatch,
        },
        bounds: parse_bounds(args.bounds.as_deref())?,
        seed: args.seed,
        max_evaluations: args.max_evaluations,
        neighbourhood: if args.nominal_only {
            Neighbourhood::NONE
        } else {
            Neighbourhood {
                gain_rel: args.neighbourhood_gain,
                delay_samples: args.neighbourhood_delay_samples,
            }
        },
    };
    s.validate().map_err(flag_error)?;
    if let Some(n) = args.pareto
        && !(2..=20).contains(&n)
    {
        bail!("--pareto = {n}: must be in 2 ..= 20");
    }
    Ok(s)
}

/// A tuning error naming the flag of its parameter (`--neighbourhood-gain: …`).
fn flag_error(e: flexarm_tune::Error) -> anyhow::Error {
    match e.parameter() {
        Some(name) => anyhow!("--{}: {e}", name.replace('_', "-")),
        None => anyhow!("{e}"),
    }
}

/// What an interrupted search says: no final output is written (exit 2).
const INTERRUPTED: &str = "interrupted: the tuning was stopped; nothing was written";

fn pick<'a>(plans: &'a [ControllerPlan], name: Option<&str>) -> Result<&'a ControllerPlan> {
    let proposed = |c: &&ControllerPlan| matches!(c.tuning, Tuning::Proposed(_));
    match name {
        Some(n) => {
            let c = plans
                .iter()
                .find(|c| c.name == n)
                .ok_or_else(|| anyhow!("--controller `{n}`: no controller of that name"))?;
            if !proposed(&c) {
                bail!("--controller `{n}`: only a proposed controller can be tuned");
            }
            Ok(c)
        }
        None => plans
            .iter()
            .find(proposed)
            .ok_or_else(|| anyhow!("the scene has no proposed controller to tune")),
    }
}

/// Runs `flexarm tune`.
///
/// # Errors
/// A bad scene or flag, a failed identification, or an infeasible request (naming the
/// constraint and the best value reached): exit 2.
pub fn run(args: &TuneArgs) -> Result<u8> {
    let spec = spec(args)?;
    let loaded = LoadedScene::load_with(&args.scene, &args.limits.options(args.backend)?)?;
    let plan = &loaded.plan;
    let c = pick(&plan.controllers, args.controller.as_deref())?;
    let start = Instant::now();
    let identified = if c.model == flexarm_scenario::plan::ModelPlan::Identified {
        let backend = args.backend.unwrap_or(plan.sim.backend);
        let Some(ident) = pipeline::identify(plan, backend, Some(super::stop_flag()))? else {
            bail!("interrupted: the experiment was stopped");
        };
        ident.identified.map(|i| i.model)
    } else {
        None
    };
    let pb = problem(c, &plan.nominal, identified.as_ref(), plan.sim.dt_s)?;
    // The search looks at the stop flag before every evaluation; an interrupted one has no
    // result, so neither the table nor `--write-scene` is written.
    let stop = super::stop_flag();
    let interrupted = |e: flexarm_tune::Error| match e {
        flexarm_tune::Error::Interrupted => anyhow!(INTERRUPTED),
        e => flag_error(e),
    };
    let outcome = tune_with_stop(&pb, &spec, Some(stop)).map_err(interrupted)?;
    if !outcome.feasible {
        bail!("{}", infeasible_message(c, &spec, &outcome));
    }
    let curve: Option<Vec<Evaluation>> = match args.pareto {
        Some(n) => Some(
            pareto_from_with_stop(&pb, &spec, n, outcome.clone(), Some(stop))
                .map_err(interrupted)?,
        ),
        None => None,
    };
    if stop.load(std::sync::atomic::Ordering::SeqCst) {
        bail!(INTERRUPTED);
    }
    let elapsed_s = start.elapsed().as_secs_f64();
    if let Some(out) = &args.write_scene {
        let text = std::fs::read_to_string(&args.scene)
            .with_context(|| format!("cannot read {}", args.scene.display()))?;
        let tuned = tuned_scene(&text, c.index, &outcome.best)?;
        crate::files::write_atomic(out, tuned.as_bytes())
            .map_err(|e| anyhow!("--write-scene: {e:#}"))?;
    }
    if args.json {
        let mut v = tuned_json(&spec, &outcome, curve.as_deref());
        v["controller"] = json!(c.name);
        v["model"] = pipeline::model_json(&pb.plant);
        // The controller's model (R̂0 from the modes the design band keeps): what a scene
        // with `model = "explicit"` needs to run the tuned controller on another plant.
        let r0 = pb.base.r0_hat.as_ref().map(|r| {
            pipeline::model_json(&flexarm_control::PlantModel {
                gain: pb.base.gain_hat,
                delay_s: pb.base.delay_hat_s,
                motor: r.motor,
                modes: r.modes.clone(),
            })
        });
        v["design_model"] = json!({"gain": pb.base.gain_hat, "delay_s": pb.base.delay_hat_s,
            "models_flexible_modes": pb.base.r0_hat.is_some(),
            "motor": r0.as_ref().map(|m| m["motor"].clone()),
            "modes": r0.as_ref().map(|m| m["modes"].clone())});
        v["elapsed_s"] = json!(elapsed_s);
        v["write_scene"] = json!(args.write_scene.as_ref().map(|p| p.display().to_string()));
        crate::outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(c, &spec, &outcome, curve.as_deref(), elapsed_s);
    }
    Ok(EXIT_OK)
}

/// A copy of the scene text with controller `index` set to the tuned design (its `tune`
/// table removed, so the copy runs the tuned values as they are).
///
/// # Errors
/// A scene text that is not TOML or has no such controller.
pub fn tuned_scene(text: &str, index: usize, best: &Evaluation) -> Result<String> {
    let mut doc: toml::Table = text
        .parse()
        .context("--write-scene: the scene is not TOML")?;
    let ctl = doc
        .get_mut("controller")
        .and_then(toml::Value::as_array_mut)
        .and_then(|a| a.get_mut(index))
        .and_then(toml::Value::as_table_mut)
        .ok_or_else(|| anyhow!("--write-scene: the scene has no controller[{index}]"))?;
    ctl.insert("a".into(), toml::Value::Float(best.params.a));
    ctl.insert("e".into(), toml::Value::Float(best.params.e));
    ctl.insert("f".into(), toml::Value::Float(best.params.f));
    if let Prefilter::TimeConstant { tau_s } = best.params.prefilter {
        ctl.insert("prefilter".into(), toml::Value::Float(tau_s));
    }
    ctl.remove("tune");
    Ok(toml::to_string(&doc)?)
}

fn opt(x: Option<f64>, unit: &str) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.4}{unit}"),
        _ => "—".into(),
    }
}

/// The objective's unit in the table.
fn unit(o: Objective) -> &'static str {
    match o {
        Objective::Settling | Objective::DisturbanceRecovery => " s",
        Objective::Iae | Objective::DisturbancePeak => "",
    }
}

/// A neighbour of the nominal plant: `K ×0.97` or `Td −1 sample (0.199 s)`.
fn neighbour_label(n: &flexarm_tune::NeighbourObjective) -> String {
    if n.delay_offset_samples == 0 {
        format!("K ×{}", n.gain_factor)
    } else {
        let k = n.delay_offset_samples;
        format!(
            "Td {}{} sample{} ({} s)",
            if k < 0 { "−" } else { "+" },
            k.unsigned_abs(),
            if k.unsigned_abs() == 1 { "" } else { "s" },
            n.delay_s
        )
    }
}

/// The robust objective: worst, nominal, their ratio and the value on every neighbour.
fn print_robust(spec: &TuneSpec, b: &Evaluation) {
    let u = unit(spec.objective);
    if spec.neighbourhood.is_empty() {
        crate::outln!(
            "  {} on the nominal plant only (--nominal-only: no neighbourhood)",
            spec.objective.name()
        );
        return;
    }
    crate::outln!(
        "  robust {} (worst of the nominal plant and {} neighbours): {}, nominal {}, \
         worst/nominal {}{}",
        spec.objective.name(),
        b.neighbours.len(),
        opt(b.objective, u),
        opt(b.nominal_objective, u),
        opt(b.sensitivity(), ""),
        b.worst_neighbour()
            .map_or(String::new(), |n| format!(" (at {})", neighbour_label(n)))
    );
    crate::outln!(
        "    neighbours: {}",
        b.neighbours
            .iter()
            .map(|n| format!("{} {}", neighbour_label(n), opt(Some(n.objective), u)))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

fn print_table(
    c: &ControllerPlan,
    spec: &TuneSpec,
    o: &flexarm_tune::TuneOutcome,
    curve: Option<&[Evaluation]>,
    elapsed_s: f64,
) {
    let b = &o.best;
    let k = &spec.constraints;
    crate::outln!(
        "Tuned controller `{}` for {} ({} designs evaluated in {elapsed_s:.2} s, seed {})",
        c.name,
        spec.objective.name(),
        o.evaluations,
        spec.seed
    );
    crate::outln!(
        "  a = {:.6}, e = {:.6}, f = {:.6}, prefilter τ = {}{}",
        b.params.a,
        b.params.e,
        b.params.f,
        opt(b.prefilter_tau_s, " s"),
        if spec.bounds.tau_s.is_some() {
            " (tuned)"
        } else {
            ""
        }
    );
    crate::outln!(
        "  set-point step: 2 % settling {}, overshoot {}, IAE {}",
        opt(b.settling_time_s, " s"),
        opt(b.overshoot_pct, " %"),
        opt(b.iae, "")
    );
    print_robust(spec, b);
    crate::outln!(
        "  unit input disturbance: peak {}, recovery {}",
        opt(b.disturbance_peak, ""),
        opt(b.disturbance_recovery_s, " s")
    );
    // An unstable loop's margins read "— (unstable: …)" (flexarm_scenario::verdict).
    let v = flexarm_scenario::verdict::LoopVerdict::continuous(b.unstable_poles);
    crate::outln!(
        "  margins: VM {} (≥ {}), GM {} (≥ {}), PM {} (≥ {}°), DM {}{}",
        v.margin_or_note(Some(b.vm), |x| format!("{x:.4}")),
        k.vm_min,
        v.margin(b.gm, |x| opt(Some(x), "")),
        k.gm_min,
        v.margin(b.pm_deg, |x| opt(Some(x), "°")),
        k.pm_min_deg,
        v.margin(b.dm_s, |x| opt(Some(x), " s")),
        if k.dm_min_s > 0.0 {
            format!(" (≥ {} s)", k.dm_min_s)
        } else {
            String::new()
        }
    );
    crate::outln!(
        "  test (23): ±{} % per parameter min ratio {:.4} ({}), mismatch +{} % ratio {:.4}",
        100.0 * k.robust_variation,
        b.robust_min_ratio,
        b.robust_worst.as_deref().unwrap_or("—"),
        100.0 * k.mismatch,
        b.mismatch_ratio
    );
    crate::outln!(
        "  active constraints: {}",
        if o.active.is_empty() {
            "none".to_string()
        } else {
            o.active
                .iter()
                .map(|c| c.name())
                .collect::<Vec<_>>()
                .join(", ")
        }
    );
    if let Some(curve) = curve {
        crate::outln!("  trade-off (most robust first):");
        for e in curve {
            crate::outln!(
                "    VM {:.4}  {} {}  (a = {:.4}, e = {:.4}, f = {:.4})",
                e.vm,
                spec.objective.name(),
                opt(e.objective, ""),
                e.params.a,
                e.params.e,
                e.params.f
            );
        }
    }
}
