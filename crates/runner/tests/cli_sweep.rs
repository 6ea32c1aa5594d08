//! `flexarm sweep` and `flexarm sweep-summary` as a real binary on a temporary linear-twin
//! scene (trimmed from `scenes/paper.toml`, short runs): the JSON line format, determinism for
//! a seed, `--threads 1` vs every core, 1 shard vs 3 shards concatenated, bad `--vary` /
//! `--shard` → exit 2 with a clear message, and the summary's numbers on a hand-written file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

use crate::common;

use common::flexarm;

fn scene_text() -> String {
    common::paper_scene(
        "linear",
        20.0,
        3,
        None,
        &format!(
            "{}[[case]]\nname = \"step\"\nkind = \"step\"\n[[case]]\n\
             name = \"constant_disturbance\"\nkind = \"constant_disturbance\"\n",
            common::both_controllers("nominal")
        ),
    )
}

fn scene(dir: &Path) -> PathBuf {
    let p = dir.join("sweep.toml");
    std::fs::write(&p, scene_text()).expect("write scene");
    p
}

fn stdout(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}, stderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).expect("utf-8")
}

fn sweep(scene: &Path, extra: &[&str]) -> String {
    let s = scene.to_str().expect("path");
    let mut args = vec!["sweep", s, "--backend", "linear", "--duration", "6"];
    args.extend_from_slice(extra);
    stdout(&flexarm(&args))
}

fn index_of(line: &str) -> u64 {
    let v: Value = serde_json::from_str(line).expect("json line");
    v["index"].as_u64().expect("index")
}

#[test]
fn grid_lines_have_the_issue_keys_in_index_order_and_the_grid_values() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = scene(dir.path());
    let out = sweep(
        &p,
        &[
            "--vary",
            "arm.gain=10:30:3",
            "--vary",
            "controller.proposed.a=0.5:1.0:2",
        ],
    );
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 6);
    let gains = [10.0, 10.0, 20.0, 20.0, 30.0, 30.0];
    let a = [0.5, 1.0, 0.5, 1.0, 0.5, 1.0];
    for (i, l) in lines.iter().enumerate() {
        let v: Value = serde_json::from_str(l).expect("json");
        assert_eq!(v["index"].as_u64(), Some(i as u64));
        assert_eq!(v["params"]["arm.gain"].as_f64(), Some(gains[i]));
        assert_eq!(v["params"]["controller.proposed.a"].as_f64(), Some(a[i]));
        let runs = v["runs"].as_array().expect("runs");
        assert_eq!(runs.len(), 4, "2 controllers × 2 cases");
        for r in runs {
            for k in [
                "controller",
                "case",
                "stable",
                "settling_time_s",
                "overshoot_pct",
                "disturbance_peak",
                "disturbance_residual",
            ] {
                assert!(r.get(k).is_some(), "{k} missing in {r}");
            }
            assert_eq!(r["stable"], Value::Bool(true), "{r}");
            if r["case"] == "step" {
                assert!(r["overshoot_pct"].is_number() && r["disturbance_residual"].is_null());
            } else {
                assert!(r["disturbance_peak"].as_f64().expect("peak") > 0.0);
                assert!(r["disturbance_residual"].is_number());
            }
        }
    }
    // The proposed controller's disturbance peak changes with its pole a.
    let peak = |l: &str| {
        let v: Value = serde_json::from_str(l).expect("json");
        v["runs"][1]["disturbance_peak"].as_f64().expect("peak")
    };
    assert_ne!(peak(lines[2]), peak(lines[3]));
}

#[test]
fn monte_carlo_is_deterministic_for_a_seed_and_thread_independent() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = scene(dir.path());
    let vary = [
        "--vary",
        "arm.gain=15:25",
        "--vary",
        "motor.damping=0.1:0.3",
        "--samples",
        "6",
    ];
    let run = |seed: &str, threads: Option<&str>| {
        let mut a = vary.to_vec();
        a.extend_from_slice(&["--seed", seed]);
        if let Some(t) = threads {
            a.extend_from_slice(&["--threads", t]);
        }
        sweep(&p, &a)
    };
    let one = run("11", Some("1"));
    assert_eq!(one.lines().count(), 6);
    assert_eq!(one, run("11", None), "--threads 1 vs default");
    assert_eq!(one, run("11", Some("3")), "--threads 1 vs 3");
    assert_ne!(one, run("12", Some("2")), "another seed gives other points");
    for l in one.lines() {
        let v: Value = serde_json::from_str(l).expect("json");
        let k = v["params"]["arm.gain"].as_f64().expect("gain");
        let z = v["params"]["motor.damping"].as_f64().expect("damping");
        assert!((15.0..25.0).contains(&k) && (0.1..0.3).contains(&z), "{v}");
    }
}

#[test]
fn three_shards_concatenated_equal_one_sweep() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = scene(dir.path());
    let vary = [
        "--vary",
        "motor.freq_rad_s=85:105:4",
        "--vary",
        "arm.gain=18:22:2",
    ];
    let whole = sweep(&p, &vary);
    assert_eq!(whole.lines().count(), 8);
    let mut lines: Vec<String> = Vec::new();
    for i in 1..=3 {
        let shard = format!("{i}/3");
        let mut a = vary.to_vec();
        a.extend_from_slice(&["--shard", &shard, "--threads", "1"]);
        let out = sweep(&p, &a);
        for l in out.lines() {
            assert_eq!(index_of(l) % 3, i - 1, "shard {shard}");
            lines.push(l.to_string());
        }
    }
    lines.sort_by_key(|l| index_of(l));
    let joined: Vec<&str> = whole.lines().collect();
    assert_eq!(lines, joined);
}

fn fails(args: &[&str], needle: &str) {
    let o = flexarm(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: stderr {err}");
    assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
    assert!(o.stdout.is_empty(), "{args:?}: no output on error");
}

#[test]
fn bad_vary_and_shard_exit_2_with_a_clear_message() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = scene(dir.path());
    let s = p.to_str().expect("path");
    fails(&["sweep", s, "--vary", "arm.mass=1:2"], "arm.mass");
    fails(
        &["sweep", s, "--vary", "hub.gain=1:2"],
        "the scene has no `hub`",
    );
    fails(
        &["sweep", s, "--vary", "controller.nope.a=1:2"],
        "`controller` has no element `nope`",
    );
    fails(&["sweep", s, "--vary", "arm.gain=30:10"], "LO 30 > HI 10");
    fails(&["sweep", s, "--vary", "arm.gain=10:30:0"], "N is 0");
    fails(
        &["sweep", s, "--vary", "arm.gain"],
        "expected PARAM=LO:HI[:N]",
    );
    fails(
        &["sweep", s, "--vary", "arm.gain=10:30", "--shard", "4/3"],
        "--shard `4/3`",
    );
    fails(
        &["sweep", s, "--vary", "arm.gain=10:30", "--shard", "0/3"],
        "1 ≤ I ≤ N",
    );
    fails(
        &["sweep", s, "--vary", "arm.gain=10:30", "--shard", "x"],
        "expected I/N",
    );
    // A range end outside what the scene allows: the scene's own message names the field.
    fails(
        &["sweep", s, "--vary", "motor.damping=0.5:1.5"],
        "motor.damping",
    );
    fails(
        &["sweep", s, "--vary", "arm.gain=10:30", "--seed", "1"],
        "--seed needs --samples",
    );
}

const HAND_WRITTEN: &str = r#"{"index":0,"params":{"arm.gain":1.0},"stable":true,"runs":[{"controller":"p","case":"step","stable":true,"settling_time_s":2.0,"overshoot_pct":1.0,"disturbance_peak":null,"disturbance_residual":null},{"controller":"p","case":"dist","stable":true,"settling_time_s":null,"overshoot_pct":null,"disturbance_peak":0.5,"disturbance_residual":0.001}]}
{"index":2,"params":{"arm.gain":3.0},"stable":false,"runs":[{"controller":"p","case":"step","stable":false,"settling_time_s":null,"overshoot_pct":null,"disturbance_peak":null,"disturbance_residual":null},{"controller":"p","case":"dist","stable":true,"settling_time_s":null,"overshoot_pct":null,"disturbance_peak":0.7,"disturbance_residual":0.003}]}

{"index":1,"params":{"arm.gain":2.0},"stable":true,"runs":[{"controller":"p","case":"step","stable":true,"settling_time_s":6.0,"overshoot_pct":3.0,"disturbance_peak":null,"disturbance_residual":null},{"controller":"p","case":"dist","stable":true,"settling_time_s":null,"overshoot_pct":null,"disturbance_peak":1.2,"disturbance_residual":0.002}]}
{"index":3,"params":{"arm.gain":4.0},"stable":true,"runs":[{"controller":"p","case":"step","stable":true,"settling_time_s":3.0,"overshoot_pct":0.0,"disturbance_peak":null,"disturbance_residual":null},{"controller":"p","case":"dist","stable":false,"settling_time_s":null,"overshoot_pct":null,"disturbance_peak":0.6,"disturbance_residual":null}]}
"#;

/// [`HAND_WRITTEN`] with each line's digest, as `flexarm sweep` writes it (blank lines kept).
fn hand_written() -> String {
    HAND_WRITTEN
        .lines()
        .map(|l| {
            if l.trim().is_empty() {
                String::new()
            } else {
                flexarm::commands::sweep::output::seal(serde_json::from_str(l).expect("json"))
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[test]
fn summary_numbers_on_a_hand_written_file() {
    let dir = tempfile::tempdir().expect("tmp");
    // Two "shards": lines 1-2 (indices 0, 2) and the rest (a blank line, indices 1, 3).
    let text = hand_written();
    let all: Vec<&str> = text.lines().collect();
    let (a, b) = all.split_at(2);
    let f1 = dir.path().join("shard1.jsonl");
    let f2 = dir.path().join("shard2.jsonl");
    std::fs::write(&f1, a.join("\n")).expect("write");
    std::fs::write(&f2, b.join("\n")).expect("write");
    let out = stdout(&flexarm(&[
        "sweep-summary",
        "--json",
        f1.to_str().expect("p"),
        f2.to_str().expect("p"),
    ]));
    let v: Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["points"], 4);
    let groups = v["groups"].as_array().expect("groups");
    assert_eq!(groups.len(), 2);
    let step = &groups[0];
    assert_eq!(
        (step["controller"].as_str(), step["case"].as_str()),
        (Some("p"), Some("step"))
    );
    assert_eq!(
        (step["runs"].as_u64(), step["stable"].as_u64()),
        (Some(4), Some(3))
    );
    assert_eq!(step["stable_fraction"].as_f64(), Some(0.75));
    let st = &step["metrics"]["settling_time_s"];
    assert_eq!(st["n"], 3);
    assert_eq!(
        [&st["min"], &st["median"], &st["mean"], &st["max"]].map(|x| x.as_f64()),
        [Some(2.0), Some(3.0), Some(11.0 / 3.0), Some(6.0)]
    );
    assert!(step["metrics"]["disturbance_peak"].is_null());
    let dist = &groups[1];
    assert_eq!(dist["stable_fraction"].as_f64(), Some(0.75));
    let pk = &dist["metrics"]["disturbance_peak"];
    let got = [&pk["n"], &pk["min"], &pk["median"], &pk["mean"], &pk["max"]]
        .map(|x| x.as_f64().expect("number"));
    for (g, want) in got.iter().zip([4.0, 0.5, 0.65, 0.75, 1.2]) {
        assert!((g - want).abs() < 1e-12, "{got:?}");
    }
    let res = &dist["metrics"]["disturbance_residual"];
    assert_eq!(res["n"], 3);
    assert_eq!(res["median"].as_f64(), Some(0.002));

    // The table, from stdin.
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(["sweep-summary", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("stdin");
        stdin.write_all(text.as_bytes()).expect("write stdin");
    }
    let o = child.wait_with_output().expect("wait");
    let table = stdout(&o);
    assert!(table.contains("4 points (0 failed)"), "{table}");
    assert!(table.contains("p / step: stable 3/4 (75.0 %)"), "{table}");
    assert!(table.contains("settling_time_s"), "{table}");

    // The same shard twice is refused.
    let o = flexarm(&[
        "sweep-summary",
        f1.to_str().expect("p"),
        f1.to_str().expect("p"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("appears twice"));
}

/// An unnamed `[[arm.segment]]` is swept by its index: the segment's mass reaches the
/// runs (their metrics change), and an index past the end exits 2 listing the indices.
#[test]
fn a_segment_of_a_physical_arm_is_swept_by_index() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/three_segments.toml");
    let out = sweep(&scene, &["--vary", "arm.segment.1.mass_kg=0.2:0.4:2"]);
    let lines: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect();
    assert_eq!(lines.len(), 2, "{out}");
    assert_eq!(
        lines[0]["params"]["arm.segment.1.mass_kg"].as_f64(),
        Some(0.2)
    );
    assert_eq!(
        lines[1]["params"]["arm.segment.1.mass_kg"].as_f64(),
        Some(0.4)
    );
    assert_ne!(lines[0]["runs"], lines[1]["runs"], "{out}");
    let s = scene.to_str().expect("path");
    let o = flexarm(&[
        "sweep",
        s,
        "--backend",
        "linear",
        "--vary",
        "arm.segment.3.mass_kg=0.2:0.4:2",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no element `3` (it has: 0, 1, 2)"), "{err}");
}

/// `--backend linear` lifts the scene's own (rapier) 32-segment limit for every point, as
/// it does for `run`; without it the scene is refused at the field (a fuzz finding: the
/// limit was the scene backend's).
#[test]
fn the_segment_limit_is_the_one_of_the_backend_that_runs() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus/reliability/run_err_backend_override_segments33.toml");
    let s = scene.to_str().expect("path");
    let out = sweep(&scene, &["--vary", "controller.pid.kp=0.005:0.01:2"]);
    assert_eq!(out.lines().count(), 2, "{out}");
    for line in out.lines() {
        let v: Value = serde_json::from_str(line).expect("json line");
        assert!(v.get("error").is_none(), "{line}");
    }
    let o = flexarm(&["sweep", s, "--vary", "controller.pid.kp=0.005:0.01:2"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("`arm.beam.segments`") && err.contains("rapier backend"),
        "{err}"
    );
}
