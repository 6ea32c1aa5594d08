//! An interrupted `flexarm run` never loses a log: SIGINT (and SIGTERM, SIGHUP) at any time
//! of `run scenes/paper.toml` into a folder that holds a complete log leaves that log
//! byte-identical and exits 2 (a run that finished before the signal exits 0 and rewrites the
//! same bytes: the log is deterministic); the partial log goes to `paper.mcap.interrupted`;
//! no temporary file survives the next run. Signals are sent with `kill`.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

/// `run scenes/paper.toml` on its own backend (rapier: about 1.5 s on an idle 2-core
/// machine, so the signals below fall inside it; the linear backend now takes 0.06 s).
fn flexarm_run(out: &Path) -> std::process::Child {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml");
    Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args([
            "run",
            scene.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn flexarm")
}

fn no_temporary_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn a_signal_at_any_time_leaves_the_complete_log_untouched_and_exits_2() {
    if !Path::new("/bin/kill").exists() && !Path::new("/usr/bin/kill").exists() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let first = flexarm_run(&out).wait_with_output().expect("first run");
    assert_eq!(
        first.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let log = out.join("paper.mcap");
    let complete = std::fs::read(&log).expect("the complete log");
    let mut interrupted = 0;
    for (delay_ms, signal) in [(150, "-INT"), (400, "-TERM"), (700, "-HUP"), (250, "-INT")] {
        let child = flexarm_run(&out);
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status();
        let done = child.wait_with_output().expect("wait");
        let code = done.status.code();
        assert!(
            code == Some(2) || code == Some(0),
            "{signal} after {delay_ms} ms: exit {code:?}: {}",
            String::from_utf8_lossy(&done.stderr)
        );
        if code == Some(2) {
            interrupted += 1;
            assert!(String::from_utf8_lossy(&done.stderr).contains("interrupted"));
        }
        assert_eq!(
            std::fs::read(&log).expect("log"),
            complete,
            "{signal} after {delay_ms} ms changed the complete log"
        );
    }
    assert!(
        interrupted > 0,
        "no run was interrupted: the scene finished too fast"
    );
    let again = flexarm_run(&out).wait_with_output().expect("clean run");
    assert_eq!(again.status.code(), Some(0));
    assert_eq!(no_temporary_files(&out), Vec::<String>::new());
}

#[test]
fn a_stale_temporary_file_of_a_killed_run_is_removed_by_the_next_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).expect("mkdir");
    // A pid above the kernel's limit cannot be running.
    std::fs::write(out.join("paper.mcap.4294967295.tmp"), b"partial").expect("write");
    std::fs::write(out.join("paper.mcap.tmp"), b"legacy").expect("write");
    let run = flexarm_run(&out).wait_with_output().expect("run");
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(no_temporary_files(&out), Vec::<String>::new());
}

#[test]
fn a_refused_scene_creates_no_output_folder() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = dir.path().join("bad.toml");
    // Refused while planning, before the output folder is prepared. (A failure after it is
    // prepared removes the folder it created: `OutDir`'s unit tests.)
    std::fs::write(&scene, "[sim]\ndt_s = 0.001\nduration_s = 1.0\n").expect("write");
    let out = dir.path().join("never");
    let p = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args([
            "run",
            scene.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ])
        .output()
        .expect("run");
    assert_eq!(p.status.code(), Some(2));
    assert!(!out.exists());
}

/// A sweep stops its points in flight and exits 2, writing no line. (4,000 points: about
/// 2.5 s on an idle 2-core machine, so the signal at 0.3 s falls inside the sweep; 400 points
/// ended around 0.25 s, and a signal just after the lines were printed still gave exit 2.)
#[test]
fn an_interrupted_sweep_exits_2_without_output() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/reliability/mini.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args([
            "sweep",
            scene.to_str().expect("utf-8"),
            "--vary",
            "arm.gain=15:25:4000",
            "--threads",
            "2",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    std::thread::sleep(Duration::from_millis(300));
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let done = child.wait_with_output().expect("wait");
    assert_eq!(
        done.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert!(done.stdout.is_empty());
}
