//! `flexarm completions SHELL` and `flexarm man [--out DIR]`: shell completions
//! (clap_complete) and man pages (clap_mangen), both generated from the one clap definition
//! of [`crate::cli::Cli`], so they list every subcommand and flag there is.
//!
//! ```text
//! flexarm completions bash > ~/.local/share/bash-completion/completions/flexarm
//! flexarm completions zsh  > "${fpath[1]}/_flexarm"
//! flexarm man | man -l -                  # the main page (every subcommand)
//! flexarm man --out man/                  # flexarm.1 and flexarm-<subcommand>.1 pages
//! ```

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, CommandFactory};
use clap_complete::Shell;

use crate::cli::Cli;
use crate::exit::EXIT_OK;

/// Flags of `flexarm completions`.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell: bash, zsh, fish, powershell or elvish.
    #[arg(value_name = "SHELL")]
    pub shell: Shell,
}

/// Flags of `flexarm man`.
#[derive(Debug, Args)]
pub struct ManArgs {
    /// Write `flexarm.1` and one `flexarm-<subcommand>.1` page per subcommand into this
    /// folder (created if missing) instead of printing the main page.
    #[arg(long = "out", value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
}

/// Prints the completion script of `args.shell`.
///
/// # Errors
/// The script is not UTF-8 (it always is).
pub fn completions(args: &CompletionsArgs) -> Result<u8> {
    let mut cmd = Cli::command();
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "flexarm", &mut script);
    crate::out!(
        "{}",
        String::from_utf8(script).context("the completion script is not UTF-8")?
    );
    Ok(EXIT_OK)
}

/// The main man page (roff): name, synopsis, every subcommand with its summary, flags,
/// version.
///
/// # Errors
/// Rendering failed (it writes to memory only).
pub fn main_page() -> Result<String> {
    let mut page = Vec::new();
    clap_mangen::Man::new(Cli::command())
        .render(&mut page)
        .context("cannot render the man page")?;
    String::from_utf8(page).context("the man page is not UTF-8")
}

/// Every page `clap_mangen::generate_to` writes (`flexarm.1` and one per visible
/// subcommand, recursively), as (file name, roff) rendered in memory.
///
/// # Errors
/// Rendering failed (it writes to memory only).
pub fn pages() -> Result<Vec<(String, Vec<u8>)>> {
    fn collect(cmd: clap::Command, out: &mut Vec<(String, Vec<u8>)>) -> Result<()> {
        for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()).cloned() {
            collect(sub, out)?;
        }
        let man = clap_mangen::Man::new(cmd);
        let mut page = Vec::new();
        man.render(&mut page)
            .context("cannot render the man pages")?;
        out.push((man.get_filename(), page));
        Ok(())
    }
    let mut cmd = Cli::command().disable_help_subcommand(true);
    cmd.build();
    let mut out = Vec::new();
    collect(cmd, &mut out)?;
    Ok(out)
}

/// Prints the main page, or writes every page into `--out`.
///
/// # Errors
/// The folder or a page cannot be written.
pub fn man(args: &ManArgs) -> Result<u8> {
    match &args.out_dir {
        None => crate::out!("{}", main_page()?),
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create the folder {}", dir.display()))?;
            // Every page rendered in memory and staged: all of them appear, or none.
            let mut staged = crate::files::Staged::new(dir)?;
            for (name, page) in pages()? {
                staged.write(&name, &page)?;
            }
            staged.commit()?;
            crate::outln!("man pages written to {}", dir.display());
        }
    }
    Ok(EXIT_OK)
}
