//! `flexarm check` sees everything `flexarm run` would reject in a scene's content: each file
//! of `tests/corpus/check/` is valid TOML with one content error (the field it breaks is
//! listed in `EXPECTED`), and `check` exits 2 with one line `file:line:col: \`field\`: …`;
//! `run` on the same file refuses it with the same line before any simulation, writing no
//! log.

use crate::common;

use std::path::{Path, PathBuf};

use common::flexarm;

fn corpus() -> Vec<(PathBuf, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/check");
    let listing = std::fs::read_to_string(dir.join("EXPECTED")).expect("EXPECTED");
    listing
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (file, field) = l.split_once('|').expect("file | field");
            (dir.join(file.trim()), field.trim().to_string())
        })
        .collect()
}

/// The single error line, checked for `path:line:col: \`field\`:`.
fn assert_located(path: &Path, field: &str, stderr: &str) -> String {
    let line = stderr
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or_else(|| panic!("{}: no error line in {stderr:?}", path.display()));
    let rest = line
        .strip_prefix(&format!("error: {}:", path.display()))
        .unwrap_or_else(|| panic!("{}: error does not name the file: {line}", path.display()));
    let mut parts = rest.splitn(3, ':');
    let (l, c) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    assert!(
        l.parse::<usize>().is_ok_and(|v| v > 0) && c.parse::<usize>().is_ok_and(|v| v > 0),
        "{}: no line:col in {line}",
        path.display()
    );
    let tail = parts.next().unwrap_or("");
    assert!(
        tail.starts_with(&format!(" `{field}`:")),
        "{}: expected field `{field}` in {line}",
        path.display()
    );
    line.to_string()
}

#[test]
fn the_corpus_is_large_enough() {
    let all = corpus();
    assert!(all.len() >= 30, "{} files", all.len());
    for (path, _) in &all {
        assert!(path.exists(), "{} listed but missing", path.display());
    }
}

#[test]
fn check_refuses_every_corpus_scene_with_its_field_located() {
    for (path, field) in corpus() {
        let p = path.to_string_lossy().into_owned();
        let out = flexarm(&["check", &p]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{p}: {stderr}");
        assert_located(&path, &field, &stderr);
    }
}

#[test]
fn run_refuses_every_corpus_scene_before_any_work() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (path, field) in corpus() {
        let p = path.to_string_lossy().into_owned();
        let check = flexarm(&["check", &p]);
        let out_dir = dir.path().join("out");
        let o = out_dir.to_string_lossy().into_owned();
        let checked = assert_located(&path, &field, &String::from_utf8_lossy(&check.stderr));
        // On the scene's own backend (what `check` checks), and on the linear one unless the
        // refusal is the scene backend's (`--backend` plans for the backend that runs).
        let mut runs = vec![vec!["run", &p, "--out", &o]];
        if !BACKEND_DEPENDENT.iter().any(|f| path.ends_with(f)) {
            runs.push(vec!["run", &p, "--backend", "linear", "--out", &o]);
        }
        for args in runs {
            let run = flexarm(&args);
            let stderr = String::from_utf8_lossy(&run.stderr);
            assert_eq!(run.status.code(), Some(2), "{args:?}: {stderr}");
            let line = assert_located(&path, &field, &stderr);
            assert_eq!(line, checked, "{args:?}: run and check disagree");
            assert!(!out_dir.exists(), "{p}: run created its output folder");
        }
    }
}

/// Corpus scenes refused for their own `sim.backend` only: `run --backend linear` plans them
/// for the linear backend, which accepts them.
const BACKEND_DEPENDENT: [&str; 1] = ["arm_tf_on_rapier.toml"];

#[test]
fn a_backend_refusal_is_the_backend_that_runs() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/check");
    let out = tempfile::tempdir().expect("tempdir");
    for f in BACKEND_DEPENDENT {
        let p = dir.join(f).to_string_lossy().into_owned();
        let o = out.path().join("out").to_string_lossy().into_owned();
        let run = flexarm(&["run", &p, "--backend", "linear", "--out", &o, "--no-log"]);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            matches!(run.status.code(), Some(0 | 1)),
            "{p} on the linear backend: {stderr}"
        );
    }
}
