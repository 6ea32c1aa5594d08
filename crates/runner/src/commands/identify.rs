//! `flexarm identify SCENE`: runs the scene's identification experiment and prints the
//! identified model against the plant's nominal one.
//!
//! ```text
//! SCENE ─ Scene::load ─ pipeline::identify (fresh plant, multisine, FRF, fit) ─▶ Comparison
//!       ─▶ table (parameter, nominal, identified, σ, errors) | --json {nominal, identified, relative_error}
//! ```

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use crate::cli::EXIT_OK;
use crate::pipeline;
use crate::scene::{Backend, IdentMode, Scene};

/// Flags of `flexarm identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// The scene file (its `[identification]` must have `mode = "experiment"`).
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// Simulation backend (default: the scene's `sim.backend`).
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `--backend` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// The rapier3d multibody arm.
    Rapier,
    /// The exact-ZOH linear twin.
    Linear,
}

impl From<BackendArg> for Backend {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Rapier => Backend::Rapier,
            BackendArg::Linear => Backend::Linear,
        }
    }
}

/// Runs `flexarm identify`.
///
/// # Errors
/// An invalid scene (file:line:col), a scene without experiment, or a failed experiment/fit.
pub fn run(args: &IdentifyArgs) -> Result<u8> {
    let scene = Scene::load(&args.scene)?;
    if scene.identification.mode != IdentMode::Experiment {
        bail!(
            "{}: `identification.mode` is \"nominal\": nothing to identify; set \
             [identification] mode = \"experiment\" with band_rad_s, lines, periods, amplitude_nm, modes",
            args.scene.display()
        );
    }
    let backend = args.backend.map_or(scene.sim.backend, Backend::from);
    let ident = pipeline::identify(&scene, backend)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&pipeline::identification_json(&ident))?
        );
        return Ok(EXIT_OK);
    }
    println!(
        "Identification of {} ({} backend)",
        args.scene.display(),
        format!("{backend:?}").to_lowercase()
    );
    if let Some(cmp) = &ident.comparison {
        print!("{cmp}");
    }
    if let Some(id) = &ident.identified {
        println!(
            "fit: rms relative error {:.3e}, max {:.3e}, {} iterations",
            id.quality.rms_rel_error, id.quality.max_rel_error, id.quality.iterations
        );
    }
    Ok(EXIT_OK)
}
