//! Nothing holds `flexarm` hostage, and nothing it starts outlives it, run as a real
//! binary: SIGINT ends a run whose external controller answers slowly (50 ms a sample) or
//! not at all (inside a 4 s timeout) within seconds, with exit 2 and "interrupted"; the
//! controller's process group — a grandchild it started included — is ended with the run;
//! an interrupted `tune` writes no `--write-scene`; a FIFO given as a scene is refused at
//! once; an interrupted `analyze vm-map` exits 2 and writes nothing. Every child is
//! waited for with a deadline (killed and reported past it), so a regression fails here
//! instead of hanging the suite.

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The paper's arm on the linear backend at 1 ms for `duration_s`, one external controller
/// running `command` (a TOML array) with `timeout_s`, one step case.
fn external_scene(duration_s: f64, command: &str, timeout_s: f64) -> String {
    format!(
        r#"[sim]
dt_s = 0.001
substeps = 4
duration_s = {duration_s}
seed = 1
backend = "linear"

[arm]
gain = 20.0
antiresonance_rad_s = 115.0
resonance_rad_s = 125.0
resonance_damping = 0.06
segments = 1
length_m = 0.5

[motor]
freq_rad_s = 95.0
damping = 0.15

[delay]
input_s = 0.1
output_s = 0.1

[sensor]
noise_std_rad_s = 0.0

[[controller]]
kind = "external"
name = "ext"
command = {command}
timeout_s = {timeout_s}

[[case]]
name = "step"
kind = "step"
"#
    )
}

/// Starts `flexarm args` with stdout discarded and stderr collected by a thread.
fn spawn(args: &[&str]) -> (Child, std::thread::JoinHandle<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn flexarm");
    let mut err = child.stderr.take().expect("stderr");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    (child, reader)
}

/// Waits at most `limit` for `child`; past it the child is killed and the test fails.
fn wait_within(
    mut child: Child,
    reader: std::thread::JoinHandle<String>,
    limit: Duration,
    what: &str,
) -> (ExitStatus, String, Duration) {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            let stderr = reader.join().expect("stderr reader");
            return (status, stderr, start.elapsed());
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {limit:?} (killed)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "kill {sig} {}", child.id());
}

fn have_kill() -> bool {
    Path::new("/bin/kill").exists() || Path::new("/usr/bin/kill").exists()
}

/// The pid a fixture wrote to `file` (waiting up to 10 s for it).
fn pid_in(file: &Path) -> i32 {
    let until = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(p) = std::fs::read_to_string(file)
            .ok()
            .and_then(|s| s.trim().parse().ok())
        {
            return p;
        }
        assert!(Instant::now() < until, "{} never written", file.display());
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A process is gone, or a zombie its (new) parent has not reaped yet.
fn gone_or_zombie(pid: i32) -> bool {
    let until = Instant::now() + Duration::from_secs(3);
    loop {
        let done = match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
            Err(_) => true,
            Ok(s) => s
                .rsplit_once(')')
                .is_some_and(|(_, rest)| rest.trim_start().starts_with(['Z', 'X'])),
        };
        if done || Instant::now() > until {
            return done;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run_args<'a>(scene: &'a Path, out: &'a Path) -> Vec<&'a str> {
    vec![
        "run",
        scene.to_str().expect("utf-8"),
        "--allow-external",
        "--backend",
        "linear",
        "--out",
        out.to_str().expect("utf-8"),
    ]
}

/// Writes the scene into a fresh folder (the program's working folder).
fn scene_in(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("ext.toml");
    std::fs::write(&p, text).expect("write scene");
    p
}

/// 50 ms a sample for 20,000 samples: the loop used to look at the stop flag every 1000
/// samples (50 s). Now SIGINT ends it within seconds, exit 2, and the program is gone.
#[test]
fn sigint_ends_a_run_with_a_slow_external_controller_at_once() {
    if !have_kill() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let command = r#"["sh", "-c", "echo $$ > ctl.pid; read hello; echo flexarm-controller 1; while read l; do sleep 0.05; echo 0; done"]"#;
    let scene = scene_in(dir.path(), &external_scene(20.0, command, 1.0));
    let out = dir.path().join("out");
    let (child, reader) = spawn(&run_args(&scene, &out));
    let program = pid_in(&dir.path().join("ctl.pid"));
    std::thread::sleep(Duration::from_millis(800));
    signal(&child, "-INT");
    let (status, stderr, took) = wait_within(child, reader, Duration::from_secs(20), "slow");
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(took < Duration::from_secs(5), "exit {took:?} after SIGINT");
    assert!(
        gone_or_zombie(program),
        "the controller {program} still runs"
    );
}

/// A program that stops answering (and reading) inside a 4 s sample timeout: SIGINT ends
/// the wait itself, not the timeout; the message says interrupted, not a failed controller.
#[test]
fn sigint_ends_the_wait_for_an_answer_before_the_timeout() {
    if !have_kill() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let command =
        r#"["sh", "-c", "read hello; echo flexarm-controller 1; read l; echo 0; sleep 100"]"#;
    let scene = scene_in(dir.path(), &external_scene(2.0, command, 4.0));
    let out = dir.path().join("out");
    let (child, reader) = spawn(&run_args(&scene, &out));
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "-INT");
    let (status, stderr, took) = wait_within(child, reader, Duration::from_secs(20), "silent");
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(!stderr.contains("did not answer"), "{stderr}");
    assert!(
        took < Duration::from_millis(2500),
        "exit {took:?} after SIGINT"
    );
}

/// SIGTERM too: the same stop flag.
#[test]
fn sigterm_ends_a_run_with_a_slow_external_controller_at_once() {
    if !have_kill() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let command = r#"["sh", "-c", "read hello; echo flexarm-controller 1; while read l; do sleep 0.05; echo 0; done"]"#;
    let scene = scene_in(dir.path(), &external_scene(20.0, command, 1.0));
    let out = dir.path().join("out");
    let (child, reader) = spawn(&run_args(&scene, &out));
    std::thread::sleep(Duration::from_millis(1000));
    signal(&child, "-TERM");
    let (status, stderr, took) = wait_within(child, reader, Duration::from_secs(20), "term");
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(took < Duration::from_secs(5), "exit {took:?} after SIGTERM");
}

/// A controller that starts a helper (`sleep 300 &`, which keeps its pipes): the run ends
/// with exit 0, and the helper is ended with the controller's process group.
#[test]
fn a_grandchild_of_an_external_controller_does_not_outlive_the_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let command = r#"["sh", "-c", "sleep 300 & echo $! > grandchild.pid; read hello; echo flexarm-controller 1; while read l; do echo 0; done"]"#;
    let scene = scene_in(dir.path(), &external_scene(0.5, command, 1.0));
    let out = dir.path().join("out");
    let (child, reader) = spawn(&run_args(&scene, &out));
    let (status, stderr, _) = wait_within(child, reader, Duration::from_secs(60), "orphan");
    assert!(
        status.code() == Some(0) || status.code() == Some(1),
        "{stderr}"
    );
    let grandchild = pid_in(&dir.path().join("grandchild.pid"));
    assert!(
        gone_or_zombie(grandchild),
        "the grandchild {grandchild} still runs"
    );
}

/// `tune` with a search far longer than the test (100,000 evaluations), SIGINT after 1.5 s:
/// exit 2 within seconds, "interrupted", and no `--write-scene` file.
#[test]
fn an_interrupted_tune_writes_no_scene_and_exits_2() {
    if !have_kill() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml");
    let tuned = dir.path().join("tuned.toml");
    let (child, reader) = spawn(&[
        "tune",
        scene.to_str().expect("utf-8"),
        "--backend",
        "linear",
        "--max-evaluations",
        "100000",
        "--write-scene",
        tuned.to_str().expect("utf-8"),
    ]);
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "-INT");
    let (status, stderr, took) = wait_within(child, reader, Duration::from_secs(60), "tune");
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(took < Duration::from_secs(5), "exit {took:?} after SIGINT");
    assert!(
        !tuned.exists(),
        "an interrupted tune wrote {}",
        tuned.display()
    );
}

/// A FIFO as the scene: refused at once (opening it used to wait for a writer forever,
/// deaf to signals), naming the file type; `run` and `check` alike.
#[test]
fn a_fifo_scene_is_refused_at_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fifo = dir.path().join("scene.toml");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    if !made {
        println!("skipped: no mkfifo");
        return;
    }
    let f = fifo.to_str().expect("utf-8");
    let out = dir.path().join("out");
    for args in [
        vec!["check", f],
        vec!["run", f, "--out", out.to_str().expect("utf-8")],
    ] {
        let (child, reader) = spawn(&args);
        let (status, stderr, _) = wait_within(child, reader, Duration::from_secs(10), "fifo");
        assert_eq!(status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("not a regular file (a FIFO)"),
            "{args:?}: {stderr}"
        );
    }
}

/// `analyze vm-map` at the largest grid its flags accept (hours of work): SIGINT after
/// 1.5 s ends it within seconds, exit 2, "interrupted", and no `--csv` file.
#[test]
fn an_interrupted_vm_map_exits_2_and_writes_nothing() {
    if !have_kill() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("map.csv");
    let (child, reader) = spawn(&[
        "analyze",
        "vm-map",
        "--k-points",
        "2000",
        "--td-points",
        "2000",
        "--freq-points",
        "200000",
        "--csv",
        csv.to_str().expect("utf-8"),
    ]);
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "-INT");
    let (status, stderr, took) = wait_within(child, reader, Duration::from_secs(60), "vm-map");
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(took < Duration::from_secs(5), "exit {took:?} after SIGINT");
    assert!(!csv.exists());
}
