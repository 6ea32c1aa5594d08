//! `flexarm export SCENE --controller NAME --format json|c --out DIR`: the discrete
//! controller the run would use, as `DIR/NAME.json` or as C99 `DIR/NAME.h` + `DIR/NAME.c`.
//!
//! ```text
//! SCENE ─ plan ─ [identify, if the controller's model is identified] ─ design_controller
//!       ─ export::to_json (json) | export::to_c (c) ─▶ DIR
//! ```

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use clap::{Args, ValueEnum};

use flexarm_scenario::design::design_controller;
use flexarm_scenario::plan::ModelPlan;
use flexarm_scenario::{LoadedScene, export, pipeline};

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
}

fn write(dir: &Path, file: &str, text: &str) -> Result<PathBuf> {
    let path = dir.join(file);
    let tmp = dir.join(format!(".{file}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            anyhow!("cannot write {}: {e}", path.display())
        })?;
    Ok(path)
}

/// Runs `flexarm export`.
///
/// # Errors
/// An invalid scene, an unknown controller, a kind that cannot be exported, a name that is
/// not a C identifier (for `c`), or a file that cannot be written.
pub fn run(args: &ExportArgs) -> Result<u8> {
    let loaded = LoadedScene::load(&args.scene)?;
    let plan = &loaded.plan;
    let c = plan
        .controllers
        .iter()
        .find(|c| c.name == args.controller)
        .ok_or_else(|| {
            let names: Vec<&str> = plan.controllers.iter().map(|c| c.name.as_str()).collect();
            anyhow!(
                "{}: no controller `{}` (the scene has: {})",
                args.scene.display(),
                args.controller,
                names.join(", ")
            )
        })?;
    let identified = if c.model == ModelPlan::Identified {
        let stop = super::stop_flag();
        pipeline::identify(plan, plan.sim.backend, Some(stop))?
            .and_then(|i| i.identified.map(|m| m.model))
    } else {
        None
    };
    let design = design_controller(c, &plan.nominal, identified.as_ref())
        .with_context(|| format!("{}: design", args.scene.display()))?;
    let dt_s = plan.sim.dt_s;
    let out = OutDir::prepare(&args.out_dir)?;
    let result = (|| -> Result<Vec<PathBuf>> {
        match args.format {
            Format::Json => {
                let doc = export::to_json(&design, dt_s)?;
                let text = serde_json::to_string_pretty(&doc)? + "\n";
                Ok(vec![write(
                    &args.out_dir,
                    &format!("{}.json", c.name),
                    &text,
                )?])
            }
            Format::C => {
                let spec = design.discrete_spec(dt_s)?.ok_or_else(|| {
                    anyhow!(
                        "controller `{}` is kind \"{}\": export writes pid, transfer_function and state_space controllers",
                        c.name,
                        design.kind.name()
                    )
                })?;
                let (h, src) = export::to_c(&c.name, &spec, dt_s)?;
                Ok(vec![
                    write(&args.out_dir, &format!("{}.h", c.name), &h)?,
                    write(&args.out_dir, &format!("{}.c", c.name), &src)?,
                ])
            }
        }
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
