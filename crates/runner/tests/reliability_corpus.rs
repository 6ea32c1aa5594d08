//! The reliability corpus (`tests/corpus/reliability/`): malformed, extreme and hostile
//! scenes — the reproducers of every crash, hang and unbounded allocation found so far and
//! more of the same kind — each with the exit code and a fragment of the message that
//! `flexarm` must give (`EXPECTED`: `file | command | exit | fragment`). No panic (101), no
//! abort (134), no exit outside {0, 1, 2}; scenes `check` refuses are refused with
//! `file:line:col` before any work. Inputs that are not files of the corpus (a file larger
//! than the limit, `/dev/zero`, a full stdout) are made here.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::flexarm;

struct Case {
    file: PathBuf,
    command: String,
    exit: i32,
    fragment: String,
}

fn corpus() -> Vec<Case> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/reliability");
    let listing = std::fs::read_to_string(dir.join("EXPECTED")).expect("EXPECTED");
    listing
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let parts: Vec<&str> = l.splitn(4, '|').map(str::trim).collect();
            assert_eq!(parts.len(), 4, "bad EXPECTED line: {l}");
            Case {
                file: dir.join(parts[0]),
                command: parts[1].to_string(),
                exit: parts[2].parse().expect("exit code"),
                fragment: parts[3].to_string(),
            }
        })
        .collect()
}

#[test]
fn the_corpus_has_at_least_sixty_files() {
    let cases = corpus();
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/reliability");
    let files = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(Result::ok)
        .filter(|e| e.path().extension().is_some_and(|x| x == "toml"))
        .count();
    assert_eq!(
        files,
        cases.len(),
        "every corpus file is listed once in EXPECTED"
    );
}

#[test]
fn every_corpus_case_ends_with_its_exit_code_and_message() {
    let out = tempfile::tempdir().expect("tempdir");
    for c in corpus() {
        let f = c.file.to_string_lossy().into_owned();
        let o = out.path().join("out").to_string_lossy().into_owned();
        let args: Vec<&str> = match c.command.as_str() {
            "check" => vec!["check", &f],
            "run" => vec!["run", &f, "--backend", "linear", "--out", &o, "--json"],
            other => panic!("unknown command {other}"),
        };
        let p = flexarm(&args);
        let stderr = String::from_utf8_lossy(&p.stderr);
        let stdout = String::from_utf8_lossy(&p.stdout);
        assert_eq!(
            p.status.code(),
            Some(c.exit),
            "{} {}: stderr {stderr}",
            c.command,
            c.file.display()
        );
        assert!(
            stderr.contains(&c.fragment) || stdout.contains(&c.fragment),
            "{} {}: expected `{}` in {stderr}{stdout}",
            c.command,
            c.file.display(),
            c.fragment
        );
        if c.exit == 2 && c.command == "check" && stderr.contains(".toml:") {
            // A located error names the file, a line and a column.
            let name = c.file.display().to_string();
            assert!(stderr.contains(&format!("{name}:")), "{stderr}");
        }
    }
}

#[test]
fn a_scene_larger_than_the_limit_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let big = dir.path().join("big.toml");
    std::fs::write(&big, format!("# {}\n", "x".repeat(1 << 20))).expect("write");
    let p = flexarm(&["check", big.to_str().expect("utf-8")]);
    assert_eq!(p.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&p.stderr).contains("larger than"));
}

#[test]
fn an_endless_input_is_refused() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    let p = flexarm(&["check", "/dev/zero"]);
    assert_eq!(p.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&p.stderr).contains("larger than"));
}

#[test]
fn a_full_stdout_is_exit_2_and_a_closed_one_exit_0() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml");
    let s = scene.to_str().expect("utf-8");
    if Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full");
        let p = Command::new(env!("CARGO_BIN_EXE_flexarm"))
            .args(["check", s])
            .stdout(full)
            .output()
            .expect("runs");
        assert_eq!(
            p.status.code(),
            Some(2),
            "{}",
            String::from_utf8_lossy(&p.stderr)
        );
        assert!(String::from_utf8_lossy(&p.stderr).contains("standard output"));
    }
    // A reader that closes at once (`| head -c 0`). The output (2,000 random perturbations as
    // JSON, several hundred kB) is far larger than a pipe's buffer, so writing it must meet
    // the closed pipe whatever the timing.
    let (code, stderr) = exit_with_closed_stdout(&[
        "analyze",
        "uncertainty",
        "--random",
        "2000",
        "--freq-points",
        "1000",
        "--json",
    ]);
    assert!(stderr.is_empty(), "{stderr}");
    assert_eq!(code, Some(0));
}

/// Runs flexarm with `args` and its stdout a pipe closed before it writes: the exit code
/// and stderr.
fn exit_with_closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    drop(child.stdout.take());
    let done = child.wait_with_output().expect("wait");
    (
        done.status.code(),
        String::from_utf8_lossy(&done.stderr).into_owned(),
    )
}

/// Each cause is printed once (the library errors carry their cause in their own message).
#[test]
fn a_missing_scene_names_its_cause_once() {
    let p = flexarm(&["run", "no/such/scene.toml"]);
    assert_eq!(p.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&p.stderr);
    assert_eq!(stderr.matches("(os error 2)").count(), 1, "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}

/// A closed stdout stops the output, never the verdict (`flexarm run … | head -1` with a
/// failed expectation is exit 1, not 0); help or version that cannot be written is exit 2.
#[test]
fn a_closed_stdout_keeps_the_exit_code_of_the_work() {
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml");
    let text = std::fs::read_to_string(&paper).expect("paper.toml");
    // The proposed step settles in ~7.2 s: a 0.5 s bound fails.
    let failing = text.replacen("settling_time_max_s = 7.7", "settling_time_max_s = 0.5", 1);
    assert_ne!(failing, text, "paper.toml's proposed settling bound moved");
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = dir.path().join("failing.toml");
    std::fs::write(&scene, failing).expect("write scene");
    let scene = scene.to_str().expect("utf-8");
    // Open, a pipe that closes at once: the same verdict as with a reader.
    let open = flexarm(&["run", scene, "--backend", "linear", "--no-log"]);
    assert_eq!(
        open.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&open.stderr)
    );
    let (code, stderr) =
        exit_with_closed_stdout(&["run", scene, "--backend", "linear", "--no-log"]);
    assert_eq!(code, Some(1), "{stderr}");
    let (code, stderr) = exit_with_closed_stdout(&["check", "no/such/scene.toml"]);
    assert_eq!(code, Some(2), "{stderr}");
    // A successful command with a closed stdout is still 0.
    let (code, stderr) = exit_with_closed_stdout(&["check", paper.to_str().expect("utf-8")]);
    assert_eq!(code, Some(0), "{stderr}");
    if Path::new("/dev/full").exists() {
        for flag in ["--help", "--version"] {
            let full = std::fs::OpenOptions::new()
                .write(true)
                .open("/dev/full")
                .expect("/dev/full");
            let p = Command::new(env!("CARGO_BIN_EXE_flexarm"))
                .arg(flag)
                .stdout(full)
                .output()
                .expect("runs");
            assert_eq!(p.status.code(), Some(2), "{flag} into /dev/full");
        }
    }
}

/// A 900 kB case name (a scene under the size limit) is refused at once with a short
/// message: it once aborted the process and turned a 1 MiB scene into a 1.15 GB log.
#[test]
fn a_huge_name_is_refused_with_a_short_message() {
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml");
    let text = std::fs::read_to_string(&paper).expect("paper.toml");
    let huge = "s".repeat(900_000);
    let scene = text.replacen("name = \"step\"", &format!("name = \"{huge}\""), 1);
    assert_ne!(scene, text, "paper.toml has no case named step");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("huge_name.toml");
    std::fs::write(&path, scene).expect("write");
    let p = flexarm(&["check", path.to_str().expect("utf-8")]);
    assert_eq!(p.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&p.stderr);
    assert!(
        stderr.contains("is 900000 characters long; the limit is 64"),
        "{stderr:.300}"
    );
    assert!(stderr.len() < 1000, "{} bytes of message", stderr.len());
}
