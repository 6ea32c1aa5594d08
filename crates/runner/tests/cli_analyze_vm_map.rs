//! `flexarm analyze vm-map` run as a real binary: the nominal point carries the VM of
//! `flexarm design --json` (exactly by the margins, to the map's frequency resolution on its
//! own grid), the detuned K̂ = 28.5 design gives 0.716 (`docs/paper-reference.md`), every point
//! next to the stability boundary agrees with the adaptive verdict, the CSV and SVG are
//! complete, and bad flags exit 2 naming the flag.

use serde_json::Value;

use crate::common;

use common::{assert_well_formed_svg, flexarm, num, success_json};

/// A small map (the default 200 × 200 is for the figure, not the test).
const SMALL: [&str; 6] = [
    "--k-points",
    "24",
    "--td-points",
    "20",
    "--freq-points",
    "2000",
];

fn vm_map(extra: &[&str]) -> Value {
    let mut args = vec!["analyze", "vm-map"];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(extra);
    args.push("--json");
    success_json(&args)
}

#[test]
fn nominal_vm_equals_the_design_vm() {
    let design = success_json(&common::paper_design_args(&["--json"]));
    let want = num(&design, "margins.vector");
    let map = vm_map(&[]);
    assert!((num(&map, "nominal.vm") - want).abs() < 1e-9, "{map}");
    // On the map's own (coarser, unrefined) frequency grid the minimum is at or above it.
    let grid = num(&map, "nominal.vm_map_grid");
    assert!(
        grid >= want - 1e-9 && grid <= want + 0.005,
        "{grid} vs {want}"
    );
    assert!((want - 0.6263).abs() < 0.002);
    assert_eq!(map["nominal"]["stable"], true);
}

#[test]
fn detuned_gain_gives_the_papers_vm() {
    let map = vm_map(&["--gain-hat", "28.5"]);
    let vm = num(&map, "nominal.vm");
    assert!((vm - 0.716).abs() <= 0.002, "margins: {vm}");
    let grid = num(&map, "nominal.vm_map_grid");
    assert!((grid - 0.716).abs() <= 0.002, "map grid: {grid}");
    assert_eq!(num(&map, "controller.gain_hat"), 28.5);
    assert_eq!(num(&map, "nominal.gain"), 20.0);
}

#[test]
fn boundary_agrees_with_the_stability_verdict_and_csv_is_complete() {
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = dir.path().join("vm.csv");
    let csv_s = csv.to_str().expect("utf-8 path");
    let map = vm_map(&["--csv", csv_s]);
    assert!(num(&map, "boundary.points_checked") > 10.0, "{map}");
    assert_eq!(
        map["boundary"]["disagree"].as_array().map(Vec::len),
        Some(0)
    );
    let frac = num(&map, "stable_fraction");
    assert!(frac > 0.3 && frac < 0.95, "{frac}");
    let text = std::fs::read_to_string(&csv).expect("csv written");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("gain,delay_s,vm,unstable_poles,stable"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 24 * 20);
    let mut stable = 0;
    for r in &rows {
        let vm: f64 = r[2].parse().expect("vm");
        let poles: u32 = r[3].parse().expect("poles");
        assert_eq!(r[4] == "true", poles == 0, "{r:?}");
        if poles == 0 {
            stable += 1;
            assert!(vm > 0.0, "{r:?}");
        } else {
            assert_eq!(vm, 0.0, "{r:?}");
        }
    }
    assert!((stable as f64 / rows.len() as f64 - frac).abs() < 1e-12);
    // K = 60, Td = 0.55 s is unstable; K = 1, Td = 0 stable (the paper's Fig. 7).
    assert_eq!(rows[0][4], "true");
    assert_eq!(rows[rows.len() - 1][4], "false");
}

#[test]
fn svg_heat_map_has_contours_boundary_axes_and_the_nominal_point() {
    let dir = tempfile::tempdir().expect("temp dir");
    let svg = dir.path().join("vm.svg");
    let map = vm_map(&["--svg", svg.to_str().expect("utf-8 path")]);
    assert!(map["svg"].is_string());
    let text = std::fs::read_to_string(&svg).expect("svg written");
    assert!(text.starts_with("<svg"), "{}", &text[..80]);
    assert_well_formed_svg("vm-map.svg", &text);
    for label in [
        "plant gain K",
        "plant delay Td (s)",
        "vector margin",
        "stability boundary",
        "unstable",
        "nominal K = 20, Td = 0.2 s",
        "VM = 0.2",
        "VM = 0.6",
    ] {
        assert!(text.contains(label), "missing {label}");
    }
    // Contour paths: the three VM levels and the boundary, each with path data.
    let contours: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("class=\"contour\""))
        .collect();
    assert_eq!(contours.len(), 4, "{contours:?}");
    for c in contours {
        let d = c.split(" d=\"").nth(1).expect("d attribute");
        assert!(d.starts_with('M') && d.contains('L'), "{c}");
    }
    assert!(text.matches("<rect").count() > 24, "heat-map cells");
}

#[test]
fn bad_flags_exit_2_naming_the_flag() {
    for (args, flag) in [
        (vec!["--k-points", "0"], "--k-points"),
        (vec!["--k-min", "0"], "--k-min"),
        (vec!["--k-min", "10", "--k-max", "5"], "--k-max"),
        (vec!["--td-min", "-0.1"], "--td-min"),
        (vec!["--freq-points", "1"], "--freq-points"),
        (vec!["--gain-hat", "-1"], "--gain-hat"),
        (vec!["--plant-gain", "0"], "--plant-gain"),
        (vec!["--k-max", "lots"], "--k-max"),
    ] {
        let mut all = vec!["analyze", "vm-map"];
        all.extend_from_slice(&args);
        let out = flexarm(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
}
