//! Unit tests of the MCAP writer.

use super::*;
use serde_json::json;

#[test]
fn non_finite_paths_name_the_field() {
    let v = serde_json::to_value(json!({"a": {"b": [1.0, f64::NAN]}})).expect("value");
    assert_eq!(
        first_non_finite(&v, &mut String::new()).as_deref(),
        Some("a.b[1]")
    );
    assert_eq!(first_non_finite(&json!({"a": 1}), &mut String::new()), None);
}

#[test]
fn temp_path_appends_the_pid_and_tmp() {
    assert_eq!(
        temp_path_for(Path::new("out/a.mcap")),
        PathBuf::from(format!("out/a.mcap.{}.tmp", std::process::id()))
    );
    assert_eq!(
        interrupted_path(Path::new("out/a.mcap")),
        PathBuf::from("out/a.interrupted.mcap")
    );
}

#[test]
fn stale_temporary_files_of_dead_processes_are_removed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let final_path = dir.path().join("a.mcap");
    // A pid that cannot be running (above the kernel's pid_max), ours, a legacy name,
    // an interrupted twin's, and an unrelated file.
    let dead = dir.path().join("a.mcap.4294967295.tmp");
    let ours = temp_path_for(&final_path);
    let legacy = dir.path().join("a.mcap.tmp");
    let twin = dir.path().join("a.interrupted.mcap.4294967294.tmp");
    let other = dir.path().join("b.mcap.4294967295.tmp");
    for p in [&dead, &ours, &legacy, &twin, &other] {
        std::fs::write(p, b"x").expect("write");
    }
    assert_eq!(clean_stale_temps(&final_path), 3);
    assert!(!dead.exists() && !legacy.exists() && !twin.exists());
    assert!(ours.exists() && other.exists());
}
