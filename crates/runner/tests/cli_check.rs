//! `flexarm check` as a real binary: every shipped scene is valid (exit 0, one `ok` line
//! each); an invalid scene gives one error line with file:line:col and exit 2, while the
//! valid scenes given with it are still reported.

use crate::common;

use common::{flexarm, shipped_scenes};

#[test]
fn every_shipped_scene_is_valid() {
    let scenes = shipped_scenes();
    assert!(scenes.len() >= 7, "{scenes:?}");
    let args: Vec<&str> = std::iter::once("check")
        .chain(scenes.iter().map(|p| p.to_str().expect("utf-8")))
        .collect();
    let o = flexarm(&args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        out.lines().filter(|l| l.starts_with("ok")).count(),
        scenes.len()
    );
}

#[test]
fn an_invalid_scene_exits_2_with_its_location() {
    let dir = tempfile::tempdir().expect("tempdir");
    let good = shipped_scenes()
        .into_iter()
        .find(|p| p.ends_with("paper.toml"))
        .expect("paper.toml");
    let text = std::fs::read_to_string(&good)
        .expect("read")
        .replace("damping = 0.15", "damping = 1.5");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, text).expect("write");
    let o = flexarm(&[
        "check",
        good.to_str().expect("utf-8"),
        bad.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    let line = err.lines().next().unwrap_or_default();
    assert!(line.contains("bad.toml:"), "{line}");
    assert!(line.contains("motor.damping"), "{line}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("ok") && out.contains("paper.toml"), "{out}");
}
