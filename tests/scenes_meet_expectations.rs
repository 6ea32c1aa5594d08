//! Every scene in `scenes/` runs and meets its `[[expect]]` rules: all of them on the linear
//! twin, and `paper.toml` also on the rapier arm. A failure names the scene and the
//! expectation; it means a change in the plant, the identification, the designs, the
//! discrete controllers or the metrics moved a paper result past its scene limit.

use std::path::PathBuf;

use flexarm::pipeline::{RunOptions, run_scene};
use flexarm::scene::{Backend, Scene};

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

fn assert_meets(path: &PathBuf, backend: Backend) {
    let scene = Scene::load(path).expect("valid scene");
    let report = run_scene(
        &scene,
        &RunOptions {
            backend: Some(backend),
            threads: 2,
            ..RunOptions::default()
        },
    )
    .expect("the scene runs");
    let failed: Vec<String> = report
        .expectations
        .iter()
        .filter(|e| !e.ok)
        .map(|e| format!("{} (value {}, limit {})", e.name, e.value, e.limit))
        .collect();
    assert!(
        failed.is_empty(),
        "{} on {backend:?}: {failed:#?}",
        path.display()
    );
    assert!(!report.expectations.is_empty() || scene.expect.is_empty());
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
