//! One module per subcommand; each parses its flags, calls the library crates and prints.
//! What several commands share (the backend flag, the worker count) is here.

pub mod analyze;
pub mod check;
pub mod completions;
pub mod design;
pub mod diff;
pub mod excitation;
pub mod export;
pub mod identify;
pub mod identify_data;
pub mod progress;
pub mod report;
pub mod run;
pub mod schema;
pub mod sweep;
pub mod tune;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use flexarm_scenario::LoadOptions;
use flexarm_scenario::plan::budget;

/// The machine's cores ([`std::thread::available_parallelism`], 1 when it cannot tell): the
/// worker threads of the closed-loop runs and a sweep's default pool.
#[must_use]
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

/// The flag raised by SIGINT, SIGTERM or SIGHUP (the handler is installed once per process):
/// every long loop polls it, and an interrupted command exits 2.
pub fn stop_flag() -> &'static AtomicBool {
    static FLAG: OnceLock<&'static AtomicBool> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag: &'static AtomicBool = Box::leak(Box::new(AtomicBool::new(false)));
        // Without a handler (e.g. one already installed) a signal simply ends the process.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
        flag
    })
}

/// The limits that protect the machine, raised on the command line only: a scene's
/// `sim.max_samples` may lower the sample cap, never raise it
/// (`flexarm_scenario::plan::budget`).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct LimitArgs {
    /// Most closed-loop samples over every (controller, case) run of a scene (≥ 1; every
    /// sample is kept and logged, ~104 bytes each).
    #[arg(
        long = "max-samples",
        value_name = "N",
        default_value_t = budget::DEFAULT_MAX_SAMPLES,
        value_parser = clap::value_parser!(u64).range(1..)
    )]
    pub max_samples: u64,
    /// Most estimated CPU time of a scene on the rapier backend (s, > 0): segments ×
    /// sub-steps × samples × the measured cost of one segment sub-step.
    #[arg(
        long = "max-rapier-cpu-s",
        value_name = "S",
        default_value_t = budget::DEFAULT_MAX_RAPIER_CPU_S
    )]
    pub max_rapier_cpu_s: f64,
}

impl LimitArgs {
    /// The load options of a command: these limits and its `--backend`.
    ///
    /// # Errors
    /// `--max-rapier-cpu-s` not a finite number > 0.
    pub fn options(&self, backend: Option<flexarm_plant::Backend>) -> Result<LoadOptions> {
        let s = self.max_rapier_cpu_s;
        if !(s.is_finite() && s > 0.0) {
            anyhow::bail!("--max-rapier-cpu-s {s}: must be a finite time > 0 s");
        }
        Ok(LoadOptions {
            backend,
            limits: budget::Limits {
                max_samples: self.max_samples,
                max_rapier_cpu_s: s,
            },
        })
    }
}

/// An output folder, checked for writing before any work.
#[derive(Debug)]
pub struct OutDir {
    path: PathBuf,
    created: bool,
}

impl OutDir {
    /// Creates the folder if missing and checks that a file can be written in it.
    ///
    /// # Errors
    /// The folder cannot be created or written, named.
    pub fn prepare(path: &Path) -> Result<Self> {
        let created = !path.exists();
        std::fs::create_dir_all(path)
            .with_context(|| format!("cannot create the output folder {}", path.display()))?;
        let out = Self {
            path: path.to_path_buf(),
            created,
        };
        // An unpredictable, O_EXCL name: a link planted in the folder is never followed.
        if let Err(e) = crate::files::probe_dir(path) {
            out.discard_if_empty();
            return Err(anyhow::anyhow!(
                "the output folder {} is not writable: {e}",
                path.display()
            ));
        }
        Ok(out)
    }

    /// Removes the folder if this command created it and left it empty.
    pub fn discard_if_empty(&self) {
        if self.created {
            let _ = std::fs::remove_dir(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_created_folder_is_discarded_only_while_empty_and_an_existing_one_never() {
        let dir = tempfile::tempdir().expect("tempdir");
        let new = dir.path().join("new");
        OutDir::prepare(&new).expect("prepare").discard_if_empty();
        assert!(!new.exists(), "a created, empty folder is removed");

        let kept = OutDir::prepare(&new).expect("prepare");
        std::fs::write(new.join("paper.mcap"), b"x").expect("write");
        kept.discard_if_empty();
        assert!(
            new.join("paper.mcap").exists(),
            "a folder with files is kept"
        );

        let existing = OutDir::prepare(dir.path()).expect("prepare");
        std::fs::remove_dir_all(&new).expect("clean");
        existing.discard_if_empty();
        assert!(
            dir.path().exists(),
            "a folder that existed before is never removed"
        );
        assert_eq!(
            std::fs::read_dir(dir.path()).expect("dir").count(),
            0,
            "the write probe is removed"
        );
    }

    /// The closed-loop runs use as many threads as the machine has cores (not a constant).
    #[test]
    fn the_run_threads_are_the_machines_cores() {
        let machine = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
        assert_eq!(cores(), machine);
        assert!(cores() >= 1);
    }
}
