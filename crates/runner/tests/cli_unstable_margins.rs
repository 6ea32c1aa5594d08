//! An unstable loop never looks robust: the tutorial's soft-link arm (docs/scenes.md, the
//! link stiffness 259.2 → 64.8 N·m/rad, ω̃ = 60 rad/s below the drive pair) makes the
//! baseline unstable. `run` prints its margins as not meaningful with the count of unstable
//! poles (the stable proposed design keeps its numbers), `run --json` keeps the numbers with
//! `closed_loop_stable: false` beside them, and the simulated runs confirm the verdict; the
//! same for `design` on a plant far off its model.

use crate::common;

use common::{flexarm, paper_design_args, success_json, write};

/// The tutorial's final scene (docs/scenes.md), on the soft link, for `duration_s`.
fn soft_link_scene(duration_s: f64) -> String {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scenes.md"),
    )
    .expect("docs/scenes.md");
    let body = doc
        .split("<!-- tutorial: final scene -->")
        .nth(1)
        .and_then(|a| a.split("```toml\n").nth(1))
        .and_then(|b| b.split("\n```").next())
        .expect("the tutorial's final scene");
    assert!(body.contains("joint_stiffness_nm_per_rad = 259.2"));
    assert!(body.contains("duration_s = 20.0"));
    body.replace(
        "joint_stiffness_nm_per_rad = 259.2",
        "joint_stiffness_nm_per_rad = 64.8",
    )
    .replace("duration_s = 20.0", &format!("duration_s = {duration_s:?}"))
}

#[test]
fn run_prints_no_margins_beside_an_unstable_loop() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = write(dir.path(), "soft.toml", &soft_link_scene(8.0));
    let s = scene.to_str().expect("utf-8");
    let logs = dir.path().join("logs");
    let out = logs.to_str().expect("utf-8");
    // The scene expects every loop stable: the baseline's failure exits 1.
    let o = flexarm(&["run", s, "--backend", "linear", "--out", out, "--json"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let design = |name: &str| {
        json["designs"]
            .as_array()
            .expect("designs")
            .iter()
            .find(|d| d["name"] == name)
            .cloned()
            .unwrap_or_else(|| panic!("design {name}"))
    };
    let (baseline, proposed) = (design("baseline"), design("proposed"));
    // The verdict is borne out by simulation: the baseline's runs grow or diverge.
    for r in json["runs"].as_array().expect("runs") {
        if r["controller"] == "baseline" {
            assert_eq!(r["stable"], false, "{r}");
            assert!(r["diverged"] == true || r["growing"] == true, "{r}");
        }
    }
    let m = &baseline["margins"];
    assert_eq!(m["closed_loop_stable"], false, "{m}");
    let poles = m["unstable_poles"].as_u64().expect("unstable poles");
    assert!(poles >= 1);
    // The numbers stay in the JSON, beside the verdict.
    let gm = m["gain"].as_f64().expect("the GM number stays");
    let vm = m["vector"].as_f64().expect("the VM number stays");
    assert_eq!(proposed["margins"]["closed_loop_stable"], true);
    let proposed_gm = common::num(&proposed, "margins.gain");

    let o = flexarm(&["run", s, "--backend", "linear", "--out", out]);
    assert_eq!(o.status.code(), Some(1));
    let table = String::from_utf8_lossy(&o.stdout);
    let row = |name: &str| {
        table
            .lines()
            .find(|l| l.trim_start().starts_with(name) && l.contains(" (DM "))
            .unwrap_or_else(|| panic!("no {name} row in\n{table}"))
            .to_string()
    };
    let b = row("baseline");
    let plural = if poles == 1 { "pole" } else { "poles" };
    assert!(
        b.contains(&format!(
            "UNSTABLE ({poles} {plural} in the right half-plane; margins not meaningful)"
        )),
        "{b}"
    );
    for shown in [format!("{gm:.3}"), format!("{vm:.4}")] {
        assert!(
            !b.contains(&shown),
            "a margin of the unstable loop in `{b}`"
        );
    }
    assert!(b.contains("(DM — s;"), "{b}");
    let p = row("proposed");
    assert!(
        p.contains(&format!("{proposed_gm:.3}")) && p.contains(" stable "),
        "{p}"
    );
}

#[test]
fn design_says_when_its_margins_are_not_meaningful() {
    // The paper's design on a plant with 3× its model's gain: the loop is unstable.
    let args = paper_design_args(&["--plant-gain", "60", "--json"]);
    let json = success_json(&args);
    assert_eq!(json["stable"], false, "{json}");
    let m = &json["margins"];
    assert_eq!(m["closed_loop_stable"], false);
    assert!(m["vector"].as_f64().is_some(), "the number stays");
    let poles = json["unstable_poles"].as_u64().expect("poles");
    let o = flexarm(&paper_design_args(&["--plant-gain", "60"]));
    assert!(o.status.success());
    let table = String::from_utf8_lossy(&o.stdout);
    let plural = if poles == 1 { "pole" } else { "poles" };
    let note = format!("— (unstable: {poles} {plural} in the right half-plane)");
    for margin in ["gain ", "phase (deg)", "delay (s)", "vector"] {
        let line = table
            .lines()
            .find(|l| l.trim_start().starts_with(margin))
            .unwrap_or_else(|| panic!("no `{margin}` row in\n{table}"));
        assert!(line.contains(&note), "{line}");
    }
    // The stable nominal design keeps its numbers.
    let stable = success_json(&paper_design_args(&["--json"]));
    assert_eq!(stable["margins"]["closed_loop_stable"], true);
    let o = flexarm(&paper_design_args(&[]));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(!table.contains("unstable:"), "{table}");
}
