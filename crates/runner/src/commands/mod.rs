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

/// Worker threads of the closed-loop runs (the machine has two cores).
pub const THREADS: usize = 2;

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
        let probe = path.join(format!(".flexarm-write-test.{}", std::process::id()));
        if let Err(e) = std::fs::write(&probe, b"") {
            out.discard_if_empty();
            return Err(anyhow::anyhow!(
                "the output folder {} is not writable: {e}",
                path.display()
            ));
        }
        let _ = std::fs::remove_file(&probe);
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
}
