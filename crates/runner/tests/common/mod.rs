//! Helpers shared by the runner's integration tests: run the real `flexarm` binary, read the
//! JSON it prints, write scene files, and check that an SVG is a well-formed document.

// Each test file is its own crate and uses a subset of these helpers.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// Runs the `flexarm` binary built for these tests with `args`.
pub fn flexarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .output()
        .expect("the flexarm binary runs")
}

/// Runs `flexarm args`, asserts exit 0 and returns the one JSON object it printed.
pub fn success_json(args: &[&str]) -> Value {
    let out = flexarm(args);
    assert!(
        out.status.success(),
        "{args:?}: exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// The number at the dotted `path` of `v` (panics naming the path if it is not a number).
pub fn num(v: &Value, path: &str) -> f64 {
    path.split('.')
        .fold(v, |v, k| &v[k])
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number in {v}"))
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write scene");
    p
}

/// A minimal XML well-formedness check of the SVG document `name`: it starts with `<svg`,
/// tags balance and every element is closed (`<?…?>` and `<!…>` are not elements).
pub fn assert_well_formed_svg(name: &str, svg: &str) {
    let mut stack: Vec<String> = Vec::new();
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').expect("tag closes") + start;
        let tag = &rest[start + 1..end];
        if let Some(n) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(n.trim()),
                "{name}: closing {n}"
            );
        } else if !tag.ends_with('/') && !tag.starts_with('?') && !tag.starts_with('!') {
            let n = tag.split_whitespace().next().expect("tag name");
            stack.push(n.to_string());
        }
        rest = &rest[end + 1..];
    }
    assert!(stack.is_empty(), "{name}: unclosed {stack:?}");
    assert!(svg.trim_start().starts_with("<svg"), "{name}: not an SVG");
}
