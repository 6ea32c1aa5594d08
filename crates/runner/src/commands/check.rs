//! `flexarm check SCENE…`: plans scene files without running them.
//!
//! ```text
//! each SCENE ─ LoadedScene::load: read, parse, plan (ranges, cross-references, the plant
//!              crate's validation, the nominal model, every design that does not wait for
//!              the identification with its discrete controller) ─▶ "ok  <path>" | error line
//! ```
//! Every error `flexarm run` can raise from a scene's content is raised here, with
//! `file:line:col` and the field. Exit code 0 when every scene is valid, 2 otherwise (each
//! error printed once, on stderr).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use flexarm_scenario::LoadedScene;

use crate::exit::{EXIT_ERROR, EXIT_OK};

/// Flags of `flexarm check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scene files to validate.
    #[arg(required = true, value_name = "SCENE")]
    pub scenes: Vec<PathBuf>,
    /// The limits `run` will apply (`--max-samples`, `--max-rapier-cpu-s`): check refuses
    /// what run would.
    #[command(flatten)]
    pub limits: super::LimitArgs,
}

/// Runs `flexarm check`.
///
/// # Errors
/// None of its own: invalid scenes are reported and give exit code 2.
pub fn run(args: &CheckArgs) -> Result<u8> {
    let mut code = EXIT_OK;
    let options = args.limits.options(None)?;
    for path in &args.scenes {
        match LoadedScene::load_with(path, &options) {
            Ok(loaded) => {
                crate::outln!(
                    "ok  {}  ({} controller(s), {} case(s), {} expectation rule(s))",
                    path.display(),
                    loaded.plan.controllers.len(),
                    loaded.plan.cases.len(),
                    loaded.plan.expectations.len()
                );
                for note in loaded.plan.notes() {
                    crate::outln!("    note: {note}");
                }
                // `check` never starts a program; say what `run` will need.
                for (name, x) in loaded.plan.external_controllers() {
                    crate::outln!(
                        "    note: controller `{name}` is kind = \"external\" and starts `{}` (not started by check); `run` needs --allow-external",
                        x.command_line()
                    );
                }
            }
            Err(err) => {
                crate::errln!("error: {err}");
                code = EXIT_ERROR;
            }
        }
    }
    Ok(code)
}
