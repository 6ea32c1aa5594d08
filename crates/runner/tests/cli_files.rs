//! Every file `flexarm` writes (besides the MCAP log) is written whole or not at all, and a
//! planted link cannot redirect it: symlinks to a victim file outside the output are planted
//! at every temporary name the writers used to take (`<final>.<pid>.tmp`, `FILE.tmp.<pid>`,
//! `.flexarm-write-test.<pid>`, for every pid the next process may get) and at the final
//! paths themselves; the victim is untouched and every output is a regular file. A write
//! that fails (a file size limit of 0, `ulimit -f 0`) leaves the old file and no temporary.
//! Inputs have sizes, and a device is never replaced by a regular file.

use crate::common;

use std::os::unix::fs::{FileTypeExt, symlink};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use common::flexarm;

/// How many of the next pids get a planted link.
const PIDS: u32 = 400;

fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus/reliability")
        .join(name)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8")
}

fn last_pid() -> Option<u32> {
    std::fs::read_to_string("/proc/sys/kernel/ns_last_pid")
        .ok()?
        .trim()
        .parse()
        .ok()
}

/// Runs `flexarm args` with a symlink to `victim` planted at every `names(pid)` for the next
/// [`PIDS`] pids (retrying until the child's pid is one of them), and returns its output.
fn run_planted(args: &[&str], names: &dyn Fn(u32) -> Vec<PathBuf>, victim: &Path) -> Output {
    for _ in 0..5 {
        let Some(base) = last_pid() else {
            return flexarm(args);
        };
        let range = base + 1..=base + PIDS;
        let planted: Vec<PathBuf> = range.clone().flat_map(names).collect();
        for p in &planted {
            let _ = symlink(victim, p);
        }
        let child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        let pid = child.id();
        let out = child.wait_with_output().expect("wait");
        for p in &planted {
            let _ = std::fs::remove_file(p);
        }
        if range.contains(&pid) {
            return out;
        }
    }
    panic!("the child's pid was never among the planted ones");
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A regular file (not a link) that is not the victim's text.
fn regular(p: &Path) {
    let m = std::fs::symlink_metadata(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert!(m.is_file(), "{} is not a regular file", p.display());
    assert_ne!(
        std::fs::read(p).expect("read"),
        b"victim",
        "{}",
        p.display()
    );
}

/// The names in `dir` that look like temporaries.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') || n.contains(".tmp"))
        .collect()
}

fn setup() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let victim = dir.path().join("victim");
    std::fs::write(&victim, b"victim").expect("victim");
    (dir, victim)
}

#[test]
fn planted_links_redirect_no_writer() {
    let (dir, victim) = setup();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).expect("out");
    let mini = corpus("mini.toml");

    // export: the write probe and the exported file.
    let file = out.join("proposed.json");
    symlink(&victim, &file).expect("final link");
    let names = |pid: u32| {
        vec![
            out.join(format!(".flexarm-write-test.{pid}")),
            out.join(format!(".proposed.json.{pid}.tmp")),
        ]
    };
    let args = [
        "export",
        s(&mini),
        "--controller",
        "proposed",
        "--format",
        "json",
        "--out",
        s(&out),
    ];
    ok(&run_planted(&args, &names, &victim));
    regular(&file);

    // report: its figures, index.html and report.json.
    let report = dir.path().join("report");
    std::fs::create_dir(&report).expect("report");
    symlink(&victim, report.join("index.html")).expect("final link");
    let names = |pid: u32| {
        let mut v = vec![report.join(format!(".flexarm-write-test.{pid}"))];
        for f in ["index.html", "report.json", "case-1-y.svg", "nyquist.svg"] {
            v.push(report.join(format!(".{f}.{pid}.tmp")));
        }
        v
    };
    let args = [
        "report",
        s(&mini),
        "--backend",
        "linear",
        "--out",
        s(&report),
    ];
    ok(&run_planted(&args, &names, &victim));
    for f in ["index.html", "report.json", "case-1-y.svg"] {
        regular(&report.join(f));
    }
    assert!(
        temporaries(&report).is_empty(),
        "{:?}",
        temporaries(&report)
    );

    // sweep --output and its partial file; sweep-summary --merge.
    let lines = dir.path().join("s.jsonl");
    symlink(&victim, &lines).expect("final link");
    symlink(&victim, dir.path().join("s.jsonl.partial")).expect("partial link");
    let names = |pid: u32| {
        vec![
            dir.path().join(format!("s.jsonl.tmp.{pid}")),
            dir.path().join(format!("s.jsonl.partial.tmp.{pid}")),
        ]
    };
    let args = [
        "sweep",
        s(&mini),
        "--backend",
        "linear",
        "--duration",
        "2",
        "--vary",
        "arm.gain=15:25:2",
        "--threads",
        "1",
        "--output",
        s(&lines),
    ];
    ok(&run_planted(&args, &names, &victim));
    regular(&lines);
    assert!(!dir.path().join("s.jsonl.partial").exists());
    let merged = dir.path().join("m.jsonl");
    symlink(&victim, &merged).expect("final link");
    let names = |pid: u32| vec![dir.path().join(format!("m.jsonl.tmp.{pid}"))];
    let args = ["sweep-summary", s(&lines), "--merge", s(&merged)];
    ok(&run_planted(&args, &names, &victim));
    regular(&merged);
    assert_eq!(
        std::fs::read(&merged).expect("merged"),
        std::fs::read(&lines).expect("lines")
    );

    // analyze --csv / --svg, tune --write-scene, man --out: links at the final paths.
    let csv = dir.path().join("map.csv");
    let svg = dir.path().join("map.svg");
    symlink(&victim, &csv).expect("link");
    symlink(&victim, &svg).expect("link");
    ok(&flexarm(&[
        "analyze",
        "vm-map",
        "--k-points",
        "6",
        "--td-points",
        "5",
        "--freq-points",
        "500",
        "--csv",
        s(&csv),
        "--svg",
        s(&svg),
    ]));
    regular(&csv);
    regular(&svg);
    let tuned = dir.path().join("tuned.toml");
    symlink(&victim, &tuned).expect("link");
    ok(&flexarm(&[
        "tune",
        s(&mini),
        "--max-evaluations",
        "20",
        "--write-scene",
        s(&tuned),
    ]));
    regular(&tuned);
    let man = dir.path().join("man");
    std::fs::create_dir(&man).expect("man");
    symlink(&victim, man.join("flexarm.1")).expect("link");
    ok(&flexarm(&["man", "--out", s(&man)]));
    regular(&man.join("flexarm.1"));
    regular(&man.join("flexarm-run.1"));
    assert!(temporaries(&man).is_empty(), "{:?}", temporaries(&man));

    assert_eq!(std::fs::read(&victim).expect("victim"), b"victim");
    assert!(
        temporaries(dir.path()).is_empty(),
        "{:?}",
        temporaries(dir.path())
    );
}

/// Runs `flexarm args` under a file size limit of 0 bytes (`ulimit -f 0`, SIGXFSZ ignored):
/// every write into a file fails with EFBIG.
fn no_file_space(args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 0; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .output()
        .expect("sh runs")
}

fn failed(o: &Output, fragment: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(fragment), "expected `{fragment}` in {err}");
}

#[test]
fn a_failed_write_leaves_the_old_file_or_nothing() {
    let (dir, _) = setup();
    let mini = corpus("mini.toml");
    let old = b"old contents".as_slice();

    let svg = dir.path().join("map.svg");
    let csv = dir.path().join("map.csv");
    std::fs::write(&csv, old).expect("old");
    let o = no_file_space(&[
        "analyze",
        "vm-map",
        "--k-points",
        "6",
        "--td-points",
        "5",
        "--freq-points",
        "500",
        "--csv",
        s(&csv),
        "--svg",
        s(&svg),
    ]);
    failed(&o, "--csv");
    assert_eq!(std::fs::read(&csv).expect("csv"), old, "not truncated");
    assert!(!svg.exists());

    let tuned = dir.path().join("tuned.toml");
    std::fs::write(&tuned, old).expect("old");
    let o = no_file_space(&[
        "tune",
        s(&mini),
        "--max-evaluations",
        "20",
        "--write-scene",
        s(&tuned),
    ]);
    failed(&o, "--write-scene");
    assert_eq!(std::fs::read(&tuned).expect("tuned"), old, "not truncated");

    let man = dir.path().join("man");
    let o = no_file_space(&["man", "--out", s(&man)]);
    failed(&o, "cannot write");
    assert_eq!(std::fs::read_dir(&man).expect("man").count(), 0, "no page");

    let report = dir.path().join("report");
    std::fs::create_dir(&report).expect("report");
    std::fs::write(report.join("index.html"), old).expect("old");
    let o = no_file_space(&[
        "report",
        s(&mini),
        "--backend",
        "linear",
        "--out",
        s(&report),
    ]);
    failed(&o, "cannot write");
    let left: Vec<_> = std::fs::read_dir(&report)
        .expect("report")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("index.html")]);
    assert_eq!(std::fs::read(report.join("index.html")).expect("old"), old);

    assert!(
        temporaries(dir.path()).is_empty(),
        "{:?}",
        temporaries(dir.path())
    );
}

#[test]
fn a_man_page_name_taken_by_a_folder_writes_no_page() {
    let (dir, _) = setup();
    let man = dir.path().join("man");
    std::fs::create_dir_all(man.join("flexarm-run.1")).expect("a folder in the way");
    let o = flexarm(&["man", "--out", s(&man)]);
    failed(&o, "a directory");
    assert_eq!(std::fs::read_dir(&man).expect("man").count(), 1, "no page");
}

#[test]
fn a_device_is_written_directly_or_refused_never_replaced() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let is_device = || {
        std::fs::symlink_metadata("/dev/full")
            .expect("/dev/full")
            .file_type()
            .is_char_device()
    };
    let mini = corpus("mini.toml");
    let o = flexarm(&[
        "sweep",
        s(&mini),
        "--backend",
        "linear",
        "--vary",
        "arm.gain=15:25:3",
        "--output",
        "/dev/full",
    ]);
    failed(&o, "--output /dev/full: not a regular file");
    assert!(is_device());
    assert!(!Path::new("/dev/full.partial").exists());
    let o = flexarm(&[
        "analyze",
        "vm-map",
        "--k-points",
        "6",
        "--td-points",
        "5",
        "--freq-points",
        "500",
        "--csv",
        "/dev/full",
    ]);
    failed(&o, "/dev/full");
    assert!(is_device());
}

#[test]
fn inputs_have_sizes() {
    let (dir, _) = setup();
    for args in [
        vec!["diff", "/dev/zero", "/dev/zero"],
        vec!["sweep-summary", "/dev/zero"],
    ] {
        let o = flexarm(&args);
        failed(&o, "/dev/zero is a character device, not a regular file");
    }
    let big = dir.path().join("big.json");
    std::fs::write(&big, vec![b' '; 4096]).expect("big");
    let o = flexarm(&["diff", s(&big), s(&big), "--max-input-bytes", "1000"]);
    failed(
        &o,
        "the limit is 1000 bytes (raise it with --max-input-bytes)",
    );
    let o = flexarm(&["sweep-summary", s(&big), "--max-input-bytes", "1000"]);
    failed(&o, "the limit is 1000 bytes");
}

#[test]
fn a_scene_cannot_raise_its_budget_but_the_command_line_can() {
    let (dir, _) = setup();
    let raised = corpus("budget_raised_by_scene.toml");
    let out = dir.path().join("out");
    let o = flexarm(&["run", s(&raised), "--out", s(&out)]);
    failed(&o, "--max-samples");
    assert!(!out.exists(), "nothing written");
    ok(&flexarm(&[
        "check",
        s(&raised),
        "--max-samples",
        "1000000000",
    ]));
    let rapier = corpus("rapier_cpu_weeks.toml");
    let o = flexarm(&["run", s(&rapier), "--out", s(&out)]);
    failed(&o, "days of CPU");
    ok(&flexarm(&[
        "check",
        s(&rapier),
        "--max-rapier-cpu-s",
        "1e7",
    ]));
}

#[test]
fn a_sweep_thread_count_beyond_the_memory_budget_is_refused() {
    let mini = corpus("mini.toml");
    let o = flexarm(&[
        "sweep",
        s(&mini),
        "--backend",
        "linear",
        "--vary",
        "arm.gain=15:25:2",
        "--threads",
        "2",
        "--max-memory-gb",
        "0.0001",
    ]);
    failed(&o, "--threads 2: 2 points in flight");
}
