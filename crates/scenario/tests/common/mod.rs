//! Helpers shared by the scenario crate's integration tests: where the repository and its
//! shipped scenes are.

use std::path::{Path, PathBuf};

/// The repository root (the workspace directory).
pub fn root_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shipped scenes' folder, `scenes/`.
pub fn scenes_dir() -> PathBuf {
    root_dir().join("scenes")
}

/// Every shipped scene `scenes/*.toml` with its text, sorted by path (at least five).
pub fn shipped_scenes() -> Vec<(PathBuf, String)> {
    let mut v: Vec<(PathBuf, String)> = std::fs::read_dir(scenes_dir())
        .expect("scenes/")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let t = std::fs::read_to_string(&p).expect("read");
            (p, t)
        })
        .collect();
    v.sort();
    assert!(v.len() >= 5, "the shipped scenes");
    v
}
