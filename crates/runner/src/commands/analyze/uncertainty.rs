//! `flexarm analyze uncertainty`: multiplicative perturbations against `1/|T0|` and the
//! robust-stability test (23) (the paper's Figs. 10 and 12) for the controller the flags
//! describe, with the paper's R0 (`PlantModel::paper`, ζ̃1 = 0.22); or, with `--scene FILE`,
//! for a proposed controller of that scene on its design model (identified as `flexarm run`
//! does), exactly as `flexarm report` studies it
//! ([`flexarm_report::study::scene`]). Every output states the model studied: its source
//! and parameters. The study itself is [`flexarm_report::study::uncertainty`].

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::Args;
use serde_json::{Value, json};

use flexarm_control::analysis::{FreqGrid, RobustStability};
use flexarm_control::{BaselineTuning, PlantModel};
use flexarm_plant::Backend;
use flexarm_report::study::scene::{self, UncertaintySettings};
use flexarm_report::study::uncertainty::{
    PARAMETERS, UncertaintyReport, UncertaintyStudy, compute, fig10_svg, fig12_svg, model_text,
    verdict,
};
use flexarm_scenario::{LoadedScene, pipeline};

use super::{ControllerArgs, num, write_file};
use crate::exit::EXIT_OK;

/// Flags of `flexarm analyze uncertainty`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct UncertaintyArgs {
    /// Relative variation v of each parameter, applied as ×(1 − v) and ×(1 + v) (in (0, 1)).
    #[arg(long, default_value_t = 0.2)]
    pub variation: f64,
    /// Number of random combinations (every parameter × (1 + v·u), u uniform in [−1, 1]).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub random: usize,
    /// Seed of the random combinations.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Relative increase m of K and Td in the Fig. 12 check (≥ 0; paper: 0.25).
    #[arg(long, default_value_t = 0.25)]
    pub mismatch: f64,
    /// Number of log-spaced frequencies of test (23) in [1e-3, 3e3] rad/s (≥ 100; the grid
    /// is refined where a delay turns Δm quickly).
    #[arg(long = "freq-points", default_value_t = 20_000)]
    pub freq_points: usize,
    /// The controller (its model K̂, T̂d with the paper's R0 is the nominal plant P0).
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Study a proposed controller of this scene on its design model (identified, nominal
    /// or explicit, as `flexarm run` designs it) instead of the flags' controller: the
    /// study `flexarm report` draws (Figs. 10, 12) and writes to report.json.
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with_all = ["gain_hat", "delay_hat_s", "a", "e", "f", "disturbance_freq_rad_s", "epsilon_s"]
    )]
    pub scene: Option<PathBuf>,
    /// With --scene: the proposed controller to study (default: the scene's first proposed
    /// one, as the report).
    #[arg(long = "controller", value_name = "NAME", requires = "scene")]
    pub controller_name: Option<String>,
    /// With --scene: backend of the identification experiment (default: the scene's
    /// `sim.backend`, as `flexarm run` and `flexarm report`).
    #[arg(long, value_name = "rapier|linear", requires = "scene")]
    pub backend: Option<Backend>,
    /// The limits that protect the machine (`--max-samples`, `--max-rapier-cpu-s`).
    #[command(flatten)]
    pub limits: crate::commands::LimitArgs,
    /// Write the Fig. 10 figure (every |Δm| and 1/|T0|) to this SVG file.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Write the Fig. 12 figure to this SVG file (default with --svg: FILE's stem +
    /// `-mismatch.svg`).
    #[arg(long = "svg-mismatch", value_name = "FILE")]
    pub svg_mismatch: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `flexarm analyze uncertainty`.
///
/// # Errors
/// See [`super::run`].
pub fn run(args: &UncertaintyArgs) -> Result<u8> {
    let (study, controller) = match &args.scene {
        Some(path) => {
            check_freq_points(args)?;
            let (s, c) = scene_study(args, path)?;
            (s, Some(c))
        }
        None => (study(args)?, None),
    };
    let report = compute(&study).map_err(|e| match e {
        // The study names its parameters as the flags do, without the dashes.
        flexarm_report::Error::Invalid(m) => anyhow::anyhow!("--{m}"),
        other => anyhow::Error::from(other),
    })?;
    let mismatch_svg = args.svg_mismatch.clone().or_else(|| {
        args.svg.as_deref().map(|p| {
            let stem = p.file_stem().map_or_else(
                || "uncertainty".to_string(),
                |s| s.to_string_lossy().into_owned(),
            );
            p.with_file_name(format!("{stem}-mismatch.svg"))
        })
    });
    if let Some(path) = &args.svg {
        write_file("--svg", path, &fig10_svg(&report)?)?;
    }
    if let Some(path) = &mismatch_svg {
        write_file("--svg-mismatch", path, &fig12_svg(&report)?)?;
    }
    if args.json {
        let mut v = to_json(args, &report, args.svg.as_deref(), mismatch_svg.as_deref());
        if let Some(c) = &controller {
            v["controller"] = c.clone();
        }
        crate::outln!("{}", serde_json::to_string(&v)?);
    } else {
        print_table(args, &report);
    }
    Ok(EXIT_OK)
}

/// The study of `--scene`: identify as `flexarm run` does, design the chosen proposed
/// controller, and build its study as `flexarm report` does (with the flags' settings), with
/// the controller's JSON (name and design).
///
/// # Errors
/// An invalid scene, no such (proposed) controller, a failed experiment or design.
fn scene_study(args: &UncertaintyArgs, path: &Path) -> Result<(UncertaintyStudy, Value)> {
    let loaded = LoadedScene::load_with(path, &args.limits.options(args.backend)?)?;
    let plan = &loaded.plan;
    let scene_text = path.display();
    let backend = args.backend.unwrap_or(plan.sim.backend);
    let stop = crate::commands::stop_flag();
    let Some(ident) = pipeline::identify(plan, backend, Some(stop))
        .map_err(|e| anyhow::anyhow!("{scene_text}: identification: {e}"))?
    else {
        bail!("interrupted: the identification experiment was stopped");
    };
    let proposed: Vec<usize> = plan
        .controllers
        .iter()
        .enumerate()
        .filter(|(_, c)| matches!(c.tuning, flexarm_scenario::plan::Tuning::Proposed(_)))
        .map(|(i, _)| i)
        .collect();
    let names = || {
        plan.controllers
            .iter()
            .map(|c| c.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let index = match &args.controller_name {
        None => *proposed.first().ok_or_else(|| {
            anyhow::anyhow!(
                "{scene_text}: no proposed controller to study (the scene has: {})",
                names()
            )
        })?,
        Some(name) => {
            let i = plan
                .controllers
                .iter()
                .position(|c| &c.name == name)
                .ok_or_else(|| {
                    anyhow::anyhow!(
                        "--controller {name}: {scene_text} has no such controller (it has: {})",
                        names()
                    )
                })?;
            if !proposed.contains(&i) {
                bail!(
                    "--controller {name}: the uncertainty study needs a kind = \"proposed\" controller"
                );
            }
            i
        }
    };
    let design = pipeline::design_one(plan, &ident, &loaded.designs, index)
        .map_err(|e| anyhow::anyhow!("{scene_text}: design: {e}"))?;
    let Some((d, smith)) = scene::first_proposed(std::slice::from_ref(&design)) else {
        bail!(
            "{scene_text}: controller `{}` is not a proposed design",
            design.name
        );
    };
    let source = scene::model_source(plan, d, &ident, backend);
    let settings = UncertaintySettings {
        variation: args.variation,
        random: args.random,
        seed: args.seed,
        mismatch: args.mismatch,
        freq_points: args.freq_points,
    };
    let study = scene::uncertainty_study(d, smith, source, &settings, Some(stop))?;
    let controller = json!({
        "scene": scene_text.to_string(),
        "name": d.name,
        "design": pipeline::design_json(d)["design"].clone(),
    });
    Ok((study, controller))
}

/// Validates the flags and builds the study: the nominal plant is the controller's model
/// K̂, T̂d with the paper's R0; Fig. 12 compares the proposed design for the rigid model with
/// the baseline's default tuning.
///
/// # Errors
/// A flag out of range, named.
pub fn study(args: &UncertaintyArgs) -> Result<UncertaintyStudy> {
    check_freq_points(args)?;
    let c = &args.controller;
    let design = c.design(true)?;
    let rigid = c.design(false)?;
    let baseline = BaselineTuning::default_for(c.gain_hat, c.delay_hat_s)
        .and_then(|b| b.feedback_controller())
        .map_err(|e| anyhow::anyhow!("baseline controller: {e}"))?;
    Ok(UncertaintyStudy {
        nominal: PlantModel {
            gain: c.gain_hat,
            delay_s: c.delay_hat_s,
            ..PlantModel::paper()
        },
        model_source: "the paper's model (eqs. 17-18) with K̂ = --gain-hat, T̂d = --delay-hat \
                       (not a scene's: use --scene FILE for the model a scene's controller \
                       was designed on)"
            .into(),
        controller: design.c1(),
        variation: args.variation,
        random: args.random,
        seed: args.seed,
        mismatch: args.mismatch,
        grid: FreqGrid {
            points: args.freq_points,
            ..FreqGrid::default()
        },
        rigid_controllers: vec![
            ("proposed".to_string(), rigid.c1()),
            ("baseline".to_string(), baseline),
        ],
        stop: Some(crate::commands::stop_flag()),
    })
}

/// `--freq-points` in range.
fn check_freq_points(args: &UncertaintyArgs) -> Result<()> {
    if !(100..=1_000_000).contains(&args.freq_points) {
        bail!(
            "--freq-points = {}: must be in 100 ..= 1000000",
            args.freq_points
        );
    }
    Ok(())
}

fn test_json(t: &RobustStability) -> Value {
    json!({"passed": t.passed, "min_ratio": num(t.min_ratio), "worst_freq_rad_s": t.worst_freq_rad_s})
}

/// The JSON report.
#[must_use]
pub fn to_json(
    args: &UncertaintyArgs,
    r: &UncertaintyReport,
    svg: Option<&Path>,
    svg_mismatch: Option<&Path>,
) -> Value {
    let singles = r.perturbations.iter().filter(|p| p.parameter.is_some());
    let randoms = r.perturbations.iter().filter(|p| p.parameter.is_none());
    let single_json: Vec<Value> = singles
        .clone()
        .map(|p| {
            let k = p.parameter.unwrap_or(0);
            json!({
                "parameter": PARAMETERS[k].0, "symbol": PARAMETERS[k].1,
                "factor": p.factors[k],
                "test": test_json(&p.test),
            })
        })
        .collect();
    let random_json: Vec<Value> = randoms
        .clone()
        .map(|p| {
            let factors: serde_json::Map<String, Value> = PARAMETERS
                .iter()
                .zip(p.factors)
                .map(|((key, _), f)| ((*key).to_string(), json!(f)))
                .collect();
            json!({"name": p.name, "factors": factors, "test": test_json(&p.test)})
        })
        .collect();
    json!({
        "controller": args.controller.to_json(true),
        "variation": args.variation,
        "nominal_plant": {"gain": r.nominal.gain, "delay_s": r.nominal.delay_s},
        // The model studied (source, parameters) and every verdict, in report.json's shape.
        "model": scene::model_json(r),
        "verdicts": scene::verdicts_json(r),
        "single": single_json,
        "all_single_passed": singles.clone().all(|p| p.test.passed),
        "random": {"seed": args.seed, "count": random_json.len(), "cases": random_json,
                   "all_passed": randoms.clone().all(|p| p.test.passed)},
        "mismatch": {
            "relative_increase": args.mismatch,
            "plant": {"gain": r.mismatch_plant.gain, "delay_s": r.mismatch_plant.delay_s},
            "cases": r.mismatch.iter().map(|c| json!({"controller": c.controller, "test": test_json(&c.test)})).collect::<Vec<_>>(),
        },
        "svg": svg.map(|p| p.display().to_string()),
        "svg_mismatch": svg_mismatch.map(|p| p.display().to_string()),
    })
}

fn print_table(args: &UncertaintyArgs, r: &UncertaintyReport) {
    crate::outln!(
        "Test (23) |Δm(jω)| < 1/|T0(jω)|  controller K̂ = {}, T̂d = {} s, variation ±{} %",
        r.nominal.gain,
        r.nominal.delay_s,
        100.0 * args.variation
    );
    crate::outln!("  P0 = {}", r.model_source);
    crate::outln!("       {}", model_text(&r.nominal));
    crate::outln!();
    crate::outln!(
        "  {:<34} {:>8} {:>12} {:>16}",
        "perturbation",
        "verdict",
        "min ratio",
        "worst ω (rad/s)"
    );
    for p in &r.perturbations {
        let name = match p.parameter {
            Some(k) => format!("{} ×{:.3}", PARAMETERS[k].1, p.factors[k]),
            None => p.name.clone(),
        };
        crate::outln!(
            "  {:<34} {:>8} {:>12.4} {:>16.4}",
            name,
            verdict(&p.test),
            p.test.min_ratio,
            p.test.worst_freq_rad_s
        );
    }
    crate::outln!();
    crate::outln!(
        "  Fig. 12: flexible modes unmodelled (P0 = K̂/s·e^(-T̂d s)), plant K = {}, Td = {} s with R0",
        r.mismatch_plant.gain,
        r.mismatch_plant.delay_s
    );
    for m in &r.mismatch {
        crate::outln!(
            "  {:<34} {:>8} {:>12.4} {:>16.4}",
            m.controller,
            verdict(&m.test),
            m.test.min_ratio,
            m.test.worst_freq_rad_s
        );
    }
}
