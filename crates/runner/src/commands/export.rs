//! `flexarm export SCENE --controller NAME --format json|c --out DIR`: the discrete
//! controller the run would use, as `DIR/NAME.json` or as C99 `DIR/NAME.h` + `DIR/NAME.c`.
//!
//! ```text
//! SCENE ─ plan ─ [identify as `run` does, if the controller's model is identified]
//!       ─ pipeline::design_one (tuned if the scene asks, as `run`)
//!       ─ exported::exportable (discretised once), exported::exported (the design's facts)
//!       ─ flexarm_export::spec_to_json (json) | flexarm_export::to_c (c) ─▶ DIR
//! ```
//!
//! A controller designed on the identified model waits for the scene's identification
//! experiment (on the scene's backend, or `--backend`): export runs it first, saying so on
//! stderr with its duration, and names the model's source in the JSON (`model_source`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};

use flexarm_export::ModelSource;
use flexarm_plant::Backend;
use flexarm_scenario::pipeline::IdentOutcome;
use flexarm_scenario::plan::ModelPlan;
use flexarm_scenario::{LoadedScene, exported, pipeline};

use super::OutDir;
use crate::exit::EXIT_OK;

/// Output format of `flexarm export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// `DIR/NAME.json`.
    Json,
    /// `DIR/NAME.h` and `DIR/NAME.c` (C99).
    C,
}

/// Flags of `flexarm export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The scene file.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// The controller's name in the scene.
    #[arg(long, value_name = "NAME")]
    pub controller: String,
    /// `json` or `c`.
    #[arg(long, value_enum)]
    pub format: Format,
    /// Output folder (created if missing).
    #[arg(long = "out", value_name = "DIR")]
    pub out_dir: PathBuf,
    /// Backend of the identification experiment, when the controller's model is identified
    /// (default: the scene's `[sim] backend`, as `flexarm run`).
    #[arg(long, value_name = "rapier|linear")]
    pub backend: Option<Backend>,
    /// The limits that protect the machine (`--max-samples`, `--max-rapier-cpu-s`).
    #[command(flatten)]
    pub limits: super::LimitArgs,
}

/// Runs `flexarm export`.
///
/// # Errors
/// An invalid scene, an unknown controller, a kind that cannot be exported, a name that is
/// not a C identifier (for `c`), a failed identification or design, or a file that cannot
/// be written.
pub fn run(args: &ExportArgs) -> Result<u8> {
    let loaded = LoadedScene::load_with(&args.scene, &args.limits.options(args.backend)?)?;
    let plan = &loaded.plan;
    let scene = args.scene.display();
    let index = plan
        .controllers
        .iter()
        .position(|c| c.name == args.controller)
        .ok_or_else(|| {
            let names: Vec<&str> = plan.controllers.iter().map(|c| c.name.as_str()).collect();
            anyhow!(
                "{scene}: no controller `{}` (the scene has: {})",
                args.controller,
                names.join(", ")
            )
        })?;
    let c = &plan.controllers[index];
    let backend = args.backend.unwrap_or(plan.sim.backend);
    let (ident, source) = match (&c.model, &plan.ident) {
        (ModelPlan::Identified, Some(id)) => {
            crate::errln!(
                "{scene}: controller `{}` is designed on the identified model: running the identification experiment on the {backend} backend, as `flexarm run` does",
                c.name
            );
            let started = Instant::now();
            let Some(ident) = pipeline::identify(plan, backend, Some(super::stop_flag()))
                .with_context(|| format!("{scene}: identification"))?
            else {
                bail!("{scene}: interrupted during the identification");
            };
            crate::errln!(
                "{scene}: identified in {:.1} s",
                started.elapsed().as_secs_f64()
            );
            let source = ModelSource::Identified {
                backend: backend.to_string(),
                seed: id.seed,
            };
            (ident, source)
        }
        (ModelPlan::Identified, None) => (
            IdentOutcome::nominal_only(plan.nominal.clone()),
            ModelSource::NominalWithoutExperiment,
        ),
        (ModelPlan::Nominal, _) => (
            IdentOutcome::nominal_only(plan.nominal.clone()),
            ModelSource::Nominal,
        ),
        (ModelPlan::Explicit(_), _) => (
            IdentOutcome::nominal_only(plan.nominal.clone()),
            ModelSource::Explicit,
        ),
    };
    let design = pipeline::design_one(plan, &ident, &loaded.designs, index)
        .with_context(|| format!("{scene}: design"))?;
    let dt_s = plan.sim.dt_s;
    let spec = exported::exportable(&design, dt_s)?;
    let out = OutDir::prepare(&args.out_dir)?;
    // The files (one, or the .h/.c pair) appear together or not at all.
    let result = (|| -> Result<Vec<PathBuf>> {
        let mut staged = crate::files::Staged::new(&args.out_dir)?;
        match args.format {
            Format::Json => {
                let doc = flexarm_export::spec_to_json(
                    &exported::exported(&design)?,
                    &spec,
                    dt_s,
                    &source,
                )?;
                let text = serde_json::to_string_pretty(&doc)? + "\n";
                staged.write(&format!("{}.json", c.name), text.as_bytes())?;
            }
            Format::C => {
                let (h, src) = flexarm_export::to_c(&c.name, &spec, dt_s)?;
                staged.write(&format!("{}.h", c.name), h.as_bytes())?;
                staged.write(&format!("{}.c", c.name), src.as_bytes())?;
            }
        }
        staged.commit()
    })();
    match result {
        Ok(paths) => {
            for p in paths {
                crate::outln!("wrote {}", p.display());
            }
            Ok(EXIT_OK)
        }
        Err(e) => {
            out.discard_if_empty();
            Err(e)
        }
    }
}
