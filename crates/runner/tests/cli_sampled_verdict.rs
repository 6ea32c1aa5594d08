//! The sampled loop's verdict through the real binary (issue 25, item 1): the shipped
//! `scenes/four_segments.toml` and `scenes/aluminium_link.toml` with the discrete PI
//! added pass `check`, and `run --backend linear` says the discrete PI's loop is stable (its
//! `stable = true` expectations pass, exit 0), with the spectral radius in the JSON
//! (`designs[].spectral_radius`, `null` for the continuous designs) and in the table; on
//! `scenes/three_segments.toml`, which the former count refused, it is decided unstable,
//! as its simulation diverges.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::common;

use common::{flexarm, write};

const DISCRETE_PI: &str = "\n[[controller]]\nkind = \"transfer_function\"\nname = \"dpi\"\n\
    discrete = true\nnum = [0.0500125, -0.05]\nden = [1.0, -1.0]\n";

/// The shipped scene `name` with the discrete PI, written to `dir`.
fn scene_with_pi(dir: &Path, name: &str) -> PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name);
    let text = std::fs::read_to_string(&shipped).expect("shipped scene");
    write(dir, name, &format!("{text}{DISCRETE_PI}"))
}

fn design<'a>(v: &'a Value, name: &str) -> &'a Value {
    v["designs"]
        .as_array()
        .expect("designs[]")
        .iter()
        .find(|d| d["name"] == name)
        .unwrap_or_else(|| panic!("no design {name} in {v}"))
}

/// `check` and `run --json` of the scene; the discrete PI's spectral radius.
fn stable_with_radius(name: &str) -> f64 {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = scene_with_pi(dir.path(), name);
    let path = scene.to_str().expect("utf-8 path");
    let check = flexarm(&["check", path]);
    assert!(
        check.status.success(),
        "check {name}: {}",
        String::from_utf8_lossy(&check.stderr)
    );
    let out = dir.path().join("out");
    let run = flexarm(&[
        "run",
        path,
        "--backend",
        "linear",
        "--json",
        "--out",
        out.to_str().expect("utf-8 path"),
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "run {name}: exit {:?}: {stdout}\n{}",
        run.status,
        String::from_utf8_lossy(&run.stderr)
    );
    let v: Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    let dpi = design(&v, "dpi");
    assert_eq!(dpi["sampled_loop"], true);
    assert_eq!(dpi["stable"], true, "{dpi}");
    assert_eq!(dpi["unstable_poles"], 0);
    assert!(
        design(&v, "proposed")["spectral_radius"].is_null(),
        "a continuous loop has no spectral radius"
    );
    for e in v["expectations"].as_array().expect("expectations[]") {
        assert_eq!(e["ok"], true, "{e}");
    }
    let runs = v["runs"].as_array().expect("runs[]");
    assert!(
        runs.iter()
            .filter(|r| r["controller"] == "dpi")
            .all(|r| r["stable"] == true),
        "{runs:?}"
    );
    let rho = dpi["spectral_radius"]
        .as_f64()
        .unwrap_or_else(|| panic!("spectral_radius is not a number in {dpi}"));
    assert!(rho > 0.9 && rho < 1.0, "{name}: spectral radius {rho}");
    rho
}

#[test]
fn four_segments_with_a_discrete_pi_is_stable() {
    let rho = stable_with_radius("four_segments.toml");
    // The figure: largest closed-loop |z| = 0.99961 (its lightly damped mode).
    assert!((rho - 0.99961).abs() < 5e-6, "spectral radius {rho}");
}

#[test]
fn aluminium_link_with_a_discrete_pi_is_stable() {
    stable_with_radius("aluminium_link.toml");
}

#[test]
fn the_table_prints_the_spectral_radius_beside_the_verdict() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = scene_with_pi(dir.path(), "four_segments.toml");
    let out = dir.path().join("out");
    let run = flexarm(&[
        "run",
        scene.to_str().expect("utf-8 path"),
        "--backend",
        "linear",
        "--out",
        out.to_str().expect("utf-8 path"),
    ]);
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{text}");
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("dpi ") && l.contains("discrete"))
        .unwrap_or_else(|| panic!("no dpi design line in {text}"));
    assert!(
        line.contains(" stable (") && line.contains("largest closed-loop |z| 0.9996"),
        "{line}"
    );
}

#[test]
fn three_segments_with_a_discrete_pi_is_decided_unstable_not_refused() {
    // The argument-principle count refused this scene at `check` ("did not converge …
    // (cap: 2000000)"); the loop is unstable (GM < 1) and its simulation diverges.
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = scene_with_pi(dir.path(), "three_segments.toml");
    let path = scene.to_str().expect("utf-8 path");
    let check = flexarm(&["check", path]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let out = dir.path().join("out");
    let run = flexarm(&[
        "run",
        path,
        "--backend",
        "linear",
        "--json",
        "--out",
        out.to_str().expect("utf-8 path"),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: Value =
        serde_json::from_str(String::from_utf8_lossy(&run.stdout).trim()).expect("one JSON line");
    let dpi = design(&v, "dpi");
    assert_eq!(dpi["stable"], false, "{dpi}");
    let rho = dpi["spectral_radius"].as_f64().expect("spectral radius");
    assert!(rho > 1.0, "{rho}");
    let runs = v["runs"].as_array().expect("runs[]");
    assert!(
        runs.iter()
            .filter(|r| r["controller"] == "dpi")
            .all(|r| r["stable"] == false),
        "the simulated loop is unstable too: {runs:?}"
    );
}
