//! `flexarm report SCENE --out DIR [--backend rapier|linear] [--mcap]`: runs a scene as
//! `flexarm run` does and writes its figures (SVG), an `index.html` that shows them with
//! captions, and a `report.json` with the metrics.
//!
//! ```text
//! SCENE ─ LoadedScene::load (plan) ─ pipeline::run_scene (identify → design → runs → metrics)
//!   ├─ per case:        y(t) of every controller, reference dashed   ─▶ case-<i>-y.svg
//!   │                   control torque u(t) of every controller       ─▶ case-<i>-u.svg
//!   ├─ every design:    G(jω) = P0(jω)·C(jω) on the nominal model (OpenLoop, exact delay)
//!   │                   ─▶ bode-magnitude.svg, bode-phase.svg (crossings + GM/PM marked)
//!   │                   ─▶ nyquist.svg (near −1, circle of radius VM around −1 per design)
//!   ├─ first proposed:  the VM-map study of the controller that ran, plants with the
//!   │                   scene's nominal R0 ─▶ vm-map.svg
//!   │                   the uncertainty study (Figs. 10 and 12)  ─▶ uncertainty.svg, mismatch.svg
//!   ├─ [identification] FRF estimate at the excited lines vs identified and nominal models
//!   │                   ─▶ ident-magnitude.svg, ident-phase.svg
//!   └─ index.html (figures + captions + metric tables), report.json, [<stem>.mcap]
//! every file staged in a temporary folder inside DIR, renamed into DIR once all are written
//! (crate::files::Staged): a failed or interrupted report leaves DIR as it was
//! ```
//!
//! Exit codes as `flexarm run`: 0 every expectation holds, 1 one failed, 2 error.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use serde_json::{Value, json};

use flexarm_plant::Backend;
use flexarm_report::{figures, html::index_html};
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{self, Phase, RunOptions};

use std::sync::atomic::{AtomicBool, Ordering};

use super::progress::SceneProgress;
use super::{OutDir, cores, stop_flag};
use crate::exit::{EXIT_EXPECTATION_FAILED, EXIT_OK};
use crate::files::Staged;

/// Flags of `flexarm report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The scene file to run and report.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// Folder of the report (created if missing): SVG figures, index.html, report.json.
    #[arg(long = "out", value_name = "DIR")]
    pub out_dir: PathBuf,
    /// Simulation backend (default: the scene's `sim.backend`).
    #[arg(long, value_name = "rapier|linear")]
    pub backend: Option<Backend>,
    /// The limits that protect the machine (`--max-samples`, `--max-rapier-cpu-s`).
    #[command(flatten)]
    pub limits: super::LimitArgs,
    /// Allow the scene's `kind = "external"` controllers to start their programs.
    #[arg(long)]
    pub allow_external: bool,
    /// Also write the MCAP log of the runs as `DIR/<scene stem>.mcap`.
    #[arg(long)]
    pub mcap: bool,
}

/// Runs `flexarm report`.
///
/// # Errors
/// An invalid scene (before anything is written), a failed run, study or figure, or a file
/// that cannot be written.
pub fn run(args: &ReportArgs) -> Result<u8> {
    let loaded = LoadedScene::load_with(&args.scene, &args.limits.options(args.backend)?)?;
    let stop = stop_flag();
    let out_dir = OutDir::prepare(&args.out_dir)?;
    let bar = SceneProgress::new(
        args.scene.display().to_string(),
        loaded.plan.total_samples(),
    );
    let tick = |n: u64| bar.tick(n);
    let phase = |p: Phase<'_>| bar.phase(p);
    let scene_dir = flexarm_external::scene_dir(&args.scene);
    let options = RunOptions {
        backend: args.backend,
        threads: cores(),
        stop: Some(stop),
        progress: Some(&tick),
        phase: Some(&phase),
        log: None,
        external_dir: args.allow_external.then_some(scene_dir.as_path()),
        designs: &loaded.designs,
    };
    let result = report(args, &loaded, &options, stop, &bar);
    bar.finish();
    if result.is_err() {
        out_dir.discard_if_empty();
    }
    result
}

fn report(
    args: &ReportArgs,
    loaded: &LoadedScene,
    options: &RunOptions<'_>,
    stop: &AtomicBool,
    bar: &SceneProgress,
) -> Result<u8> {
    let report = pipeline::run_scene(&loaded.plan, options)
        .with_context(|| format!("{}: run failed", args.scene.display()))?;
    bar.message("figures and studies");
    if report.interrupted || stop.load(Ordering::SeqCst) {
        anyhow::bail!("interrupted: no report was written");
    }
    let (figs, robustness) = figures(&loaded.plan, &report)?;
    // The studies take a fraction of a second; a signal during them writes no report.
    if stop.load(Ordering::SeqCst) {
        anyhow::bail!("interrupted: no report was written");
    }
    // Every file is written into a staging folder inside DIR and renamed into DIR only
    // once all are written: a failure (a full disk, a signal) leaves DIR as it was.
    let mut staged = Staged::new(&args.out_dir)?;
    for f in &figs {
        staged.write(&f.file, f.svg.as_bytes())?;
    }
    bar.message("writing");
    let mcap = if args.mcap {
        let stem = args
            .scene
            .file_stem()
            .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
        let name = format!("{stem}.mcap");
        flexarm_scenario::logging::write(&staged.path(&name), loaded, &report, Some(stop))
            .context("cannot write the MCAP log")?;
        staged.add(&name)?;
        Value::String(staged.final_path(&name).display().to_string())
    } else {
        Value::Null
    };
    let html = index_html(&loaded.plan, &args.scene, &report, &figs);
    let index = staged.write("index.html", html.as_bytes())?;
    let doc = json!({
        "scene": args.scene.display().to_string(),
        "backend": report.backend.as_str(),
        "identification": pipeline::identification_json(&report.ident),
        "designs": report.designs.iter().map(pipeline::design_json).collect::<Vec<_>>(),
        "runs": report.runs.iter().map(pipeline::run_json).collect::<Vec<_>>(),
        "expectations": report.expectations.iter().map(pipeline::expectation_json).collect::<Vec<_>>(),
        "robustness": robustness,
        "figures": figs.iter().map(|f| json!({"file": f.file, "section": f.section, "caption": f.caption})).collect::<Vec<_>>(),
        "mcap": mcap,
    });
    staged.write(
        "report.json",
        serde_json::to_string_pretty(&doc)?.as_bytes(),
    )?;
    if stop.load(Ordering::SeqCst) {
        anyhow::bail!("interrupted: no report was written");
    }
    staged.commit()?;
    crate::outln!("report: {} ({} figures)", index.display(), figs.len());
    Ok(if report.all_ok() {
        EXIT_OK
    } else {
        EXIT_EXPECTATION_FAILED
    })
}
