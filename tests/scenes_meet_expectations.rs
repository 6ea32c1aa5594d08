//! Every scene in `scenes/` runs and meets its `[[expect]]` rules: all of them on the linear
//! twin, and `paper.toml` also on the rapier arm. A failure names the scene and the
//! expectation; it means a change in the plant, the identification, the designs, the
//! discrete controllers or the metrics moved a paper result past its scene limit.

use std::path::{Path, PathBuf};

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{RunOptions, SceneRun, run_scene};

fn scenes() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("scenes/")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn assert_meets(path: &Path, backend: Backend) {
    let scene = LoadedScene::load(path).expect("valid scene");
    // The shipped external-controller scene runs its Python program: the test allows it
    // (as `flexarm run --allow-external` does), in the scene's folder.
    let dir = flexarm_external::scene_dir(path);
    let report = run_scene(
        &scene.plan,
        &RunOptions {
            backend: Some(backend),
            threads: 2,
            external_dir: Some(&dir),
            ..RunOptions::default()
        },
    )
    .expect("the scene runs");
    let failed: Vec<String> = report
        .expectations
        .iter()
        .filter(|e| !e.ok)
        .map(|e| {
            format!(
                "{} (value {}, limit {})",
                e.name,
                e.value_text(),
                e.limit_text()
            )
        })
        .collect();
    assert!(
        failed.is_empty(),
        "{} on {backend:?}: {failed:#?}",
        path.display()
    );
    // Every rule of the file is checked (a scene without rules would pass vacuously): the plan
    // holds one rule per `[[expect]]` table of the text, each answered by at least one entry,
    // and every entry is about a run the scene made.
    let text = std::fs::read_to_string(path).expect("read the scene");
    let tables = text.lines().filter(|l| l.trim() == "[[expect]]").count();
    assert!(tables > 0, "{} has no [[expect]] rule", path.display());
    assert_eq!(scene.plan.expectations.len(), tables, "{}", path.display());
    assert!(
        report.expectations.len() >= tables,
        "{}: {} entries for {tables} rules",
        path.display(),
        report.expectations.len()
    );
    for e in &report.expectations {
        assert!(
            report
                .runs
                .iter()
                .any(|r| Some(&r.controller) == e.controller.as_ref()
                    && Some(&r.case) == e.case.as_ref()),
            "{}: `{}` is about no run of the scene",
            path.display(),
            e.name
        );
    }
    assert!(
        report.all_ok(),
        "{}: all_ok disagrees with the entries",
        path.display()
    );
}

fn run_linear(path: &Path) -> SceneRun {
    let scene = LoadedScene::load(path).expect("valid scene");
    run_scene(
        &scene.plan,
        &RunOptions {
            backend: Some(Backend::Linear),
            threads: 2,
            ..RunOptions::default()
        },
    )
    .expect("the scene runs")
}

/// The check above can fail: a scene with an impossible settling limit reports exactly that
/// expectation as failed (and the one that holds as ok).
#[test]
fn an_impossible_expectation_is_reported_as_failed() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/must_fail.toml");
    let report = run_linear(&path);
    let failed: Vec<&str> = report
        .expectations
        .iter()
        .filter(|e| !e.ok)
        .map(|e| e.name.as_str())
        .collect();
    assert_eq!(
        failed,
        ["proposed/step: settling_time_s ≤ 1"],
        "{:#?}",
        report.expectations
    );
    assert!(
        report
            .expectations
            .iter()
            .any(|e| e.ok && e.name.contains("stable"))
    );
    assert!(!report.all_ok());
}

#[test]
fn every_scene_meets_its_expectations_on_the_linear_twin() {
    let all = scenes();
    assert!(all.len() >= 7, "{all:?}");
    for p in &all {
        assert_meets(p, Backend::Linear);
    }
}

#[test]
fn the_paper_scene_meets_its_expectations_on_the_rapier_arm() {
    let p = scenes()
        .into_iter()
        .find(|p| p.ends_with("paper.toml"))
        .expect("scenes/paper.toml");
    assert_meets(&p, Backend::Rapier);
}

/// The physical example arms (drive pair above the first mode, identified by experiment)
/// meet their expectations on the rapier arm too (20 s cases, a 30 s experiment each).
#[test]
fn the_physical_example_arms_meet_their_expectations_on_the_rapier_arm() {
    for name in ["two_segments.toml", "three_segments.toml"] {
        let p = scenes()
            .into_iter()
            .find(|p| p.ends_with(name))
            .unwrap_or_else(|| panic!("scenes/{name}"));
        assert_meets(&p, Backend::Rapier);
    }
}

/// The link from material data (`scenes/aluminium_link.toml`: 6 bars, first mode below the
/// drive pair) is identified and controlled on the rapier arm within its expectations.
#[test]
fn the_aluminium_link_meets_its_expectations_on_the_rapier_arm() {
    let p = scenes()
        .into_iter()
        .find(|p| p.ends_with("aluminium_link.toml"))
        .expect("scenes/aluminium_link.toml");
    assert_meets(&p, Backend::Rapier);
}
