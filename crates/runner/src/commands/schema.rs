//! `flexarm schema [--markdown]`: the JSON Schema of scene files (draft 7, for editors with
//! TOML schema support: taplo, Even Better TOML), or the scene reference in Markdown (the text
//! of `docs/scenes.md`). Both are generated from the scene structs and the plan's reference
//! table ([`flexarm_scenario::schema`]).
//!
//! ```text
//! flexarm schema > docs/scene.schema.json
//! flexarm schema --markdown > docs/scenes.md
//! ```

use anyhow::Result;
use clap::Args;

use flexarm_scenario::schema;

use crate::exit::EXIT_OK;

/// Flags of `flexarm schema`.
#[derive(Debug, Args)]
pub struct SchemaArgs {
    /// Print the scene reference (Markdown, `docs/scenes.md`) instead of the JSON Schema.
    #[arg(long)]
    pub markdown: bool,
}

/// Runs `flexarm schema`.
///
/// # Errors
/// None in practice (the output is built in memory).
pub fn run(args: &SchemaArgs) -> Result<u8> {
    if args.markdown {
        crate::out!("{}", schema::markdown());
    } else {
        crate::out!("{}", schema::json_schema_text());
    }
    Ok(EXIT_OK)
}
