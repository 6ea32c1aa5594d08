//! `flexarm check SCENE…`: validates scene files without running them.
//!
//! ```text
//! each SCENE ─ Scene::load (format, ranges, cross-references; file:line:col errors)
//!            └ plant_params (the arm the plant crate builds from it) ─▶ "ok  <path>" | error line
//! ```
//! Exit code 0 when every scene is valid, 2 otherwise (each error printed once, on stderr).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::cli::{EXIT_ERROR, EXIT_OK};
use crate::pipeline;
use crate::scene::Scene;

/// Flags of `flexarm check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scene files to validate.
    #[arg(required = true, value_name = "SCENE")]
    pub scenes: Vec<PathBuf>,
}

/// Runs `flexarm check`.
///
/// # Errors
/// None of its own: invalid scenes are reported and give exit code 2.
pub fn run(args: &CheckArgs) -> Result<u8> {
    let mut code = EXIT_OK;
    for path in &args.scenes {
        let checked = Scene::load(path)
            .map_err(anyhow::Error::from)
            .and_then(|scene| pipeline::plant_params(&scene).map(|_| scene));
        match checked {
            Ok(scene) => println!(
                "ok  {}  ({} controller(s), {} case(s), {} expectation rule(s))",
                path.display(),
                scene.controller.len(),
                scene.case.len(),
                scene.expect.len()
            ),
            Err(err) => {
                eprintln!("error: {err:#}");
                code = EXIT_ERROR;
            }
        }
    }
    Ok(code)
}
