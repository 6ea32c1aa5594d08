//! Sweeps as array jobs and with frozen controllers, as a real binary: `--freeze-controllers`
//! on `scenes/fig3_setpoint.toml` equals `run` of scenes with explicit controllers;
//! `--shard auto` under Slurm-like and Kubernetes-like environments equals `--shard I/N`;
//! shards written with `--output` and merged by `sweep-summary` equal the one-process sweep;
//! missing and duplicated shards are reported; a resumed sweep equals an uninterrupted one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

use crate::common;

use common::flexarm;

/// Environment variables of the array-job engines, removed from every child so that the
/// test's own environment cannot pick a shard.
const ENGINE_VARS: [&str; 7] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
    "FLEXARM_SHARDS",
];

fn flexarm_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flexarm"));
    c.args(args);
    for v in ENGINE_VARS {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the flexarm binary runs")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}, stderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).expect("utf-8")
}

fn fails(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr {err}");
    assert!(err.contains(needle), "`{needle}` not in {err}");
}

fn scene(dir: &Path) -> PathBuf {
    common::write(
        dir,
        "sweep.toml",
        &common::paper_scene(
            "linear",
            20.0,
            3,
            None,
            &format!(
                "{}[[case]]\nname = \"step\"\nkind = \"step\"\n",
                common::both_controllers("nominal")
            ),
        ),
    )
}

/// The Monte Carlo study of these tests: 7 points over K and ω0 of seed 3 (unless `extra`
/// gives `--samples` or `--seed`), 4 s runs on the linear twin.
fn study(scene: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "sweep",
        scene.to_str().expect("path"),
        "--backend",
        "linear",
        "--duration",
        "4",
        "--vary",
        "arm.gain=15:25",
        "--vary",
        "motor.freq_rad_s=85:105",
        "--threads",
        "1",
    ]
    .map(String::from)
    .to_vec();
    // 7 points of seed 3 unless `extra` says otherwise.
    for (flag, default) in [("--samples", "7"), ("--seed", "3")] {
        if !extra.contains(&flag) {
            a.extend([flag.to_string(), default.to_string()]);
        }
    }
    a.extend(extra.iter().map(|s| (*s).to_string()));
    a
}

fn run_study(scene: &Path, extra: &[&str], env: &[(&str, &str)]) -> String {
    let args = study(scene, extra);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&flexarm_env(&refs, env))
}

/// The settling time of `controller`'s run in a sweep line or `run --json` (`null` when it
/// did not settle within the run).
fn settling_value(v: &Value, controller: &str) -> Value {
    v["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .find(|r| r["controller"] == controller)
        .map(|r| r["settling_time_s"].clone())
        .unwrap_or_else(|| panic!("no run of {controller} in {v}"))
}

fn settling(v: &Value, controller: &str) -> f64 {
    settling_value(v, controller)
        .as_f64()
        .unwrap_or_else(|| panic!("no settling time of {controller} in {v}"))
}

#[test]
fn frozen_controllers_on_fig3_equal_runs_with_explicit_controllers() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/fig3_setpoint.toml");
    let base_s = base.to_str().expect("path");
    // 16 s covers both controllers' 2 % settling at K = 20 (7.1 s and 13.1 s).
    let sweep = |extra: &[&str]| {
        let mut a = vec![
            "sweep",
            base_s,
            "--vary",
            "arm.gain=15:25:3",
            "--duration",
            "16",
        ];
        a.extend_from_slice(extra);
        ok(&flexarm(&a))
    };
    let frozen: Vec<Value> = sweep(&["--freeze-controllers"])
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(frozen.len(), 3);
    let times: Vec<f64> = frozen.iter().map(|v| settling(v, "proposed")).collect();
    assert!(
        times[0] != times[1] && times[1] != times[2] && times[0] != times[2],
        "a frozen design settles differently on K = 15, 20, 25: {times:?}"
    );
    // The frozen design is the nominal K = 20 model's, in every line.
    for v in &frozen {
        assert_eq!(v["controllers"], "frozen");
        assert_eq!(
            v["frozen"]["proposed"]["model"]["gain"].as_f64(),
            Some(20.0)
        );
        assert_eq!(v["frozen"]["baseline"]["design"]["kind"], "baseline");
    }

    // The same three plants, each run with controllers written out explicitly.
    let plan = flexarm_scenario::LoadedScene::load(&base)
        .expect("scene")
        .plan;
    let m = &plan.nominal;
    let mut modes = String::new();
    for md in &m.modes {
        modes.push_str(&format!(
            "{{ antiresonance_rad_s = {:?}, antiresonance_damping = {:?}, resonance_rad_s = {:?}, resonance_damping = {:?} }},",
            md.antiresonance_rad_s, md.antiresonance_damping, md.resonance_rad_s, md.resonance_damping
        ));
    }
    let explicit = format!(
        "model = \"explicit\"\ngain_hat = {:?}\ndelay_hat_s = {:?}\nmotor_freq_rad_s = {:?}\n\
         motor_damping = {:?}\nflexible_modes = [{modes}]\n",
        m.gain, m.delay_s, m.motor.freq_rad_s, m.motor.damping
    );
    let text = std::fs::read_to_string(&base).expect("fig3");
    let dir = tempfile::tempdir().expect("tmp");
    for (v, gain) in frozen.iter().zip(["15.0", "20.0", "25.0"]) {
        let scene = text
            .replace("gain = 20.0", &format!("gain = {gain}"))
            .replace("model = \"nominal\"\n", &explicit)
            .replace("duration_s = 40.0", "duration_s = 16.0");
        assert_eq!(scene.matches("model = \"explicit\"").count(), 2);
        let p = common::write(dir.path(), &format!("k{gain}.toml"), &scene);
        let out = flexarm(&[
            "run",
            p.to_str().expect("p"),
            "--json",
            "--out",
            dir.path().to_str().expect("d"),
        ]);
        let run: Value = serde_json::from_slice(&out.stdout).expect("run --json");
        for c in ["proposed", "baseline"] {
            assert_eq!(
                settling_value(v, c),
                settling_value(&run, c),
                "{c} at K = {gain}"
            );
        }
    }

    // Redesigned (the default): every plant gets its own design, and the lines say so.
    let redesigned: Vec<Value> = sweep(&[])
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert!(
        redesigned
            .iter()
            .all(|v| v["controllers"] == "redesigned" && v.get("frozen").is_none())
    );
    assert_eq!(
        settling(&redesigned[1], "proposed"),
        times[1],
        "K = 20 is the base scene"
    );
}

#[test]
fn shard_auto_reads_slurm_and_kubernetes_environments() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = scene(dir.path());
    let explicit = run_study(&p, &["--shard", "3/3"], &[]);
    assert_eq!(explicit.lines().count(), 2, "indices 2 and 5");
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "12"),
        ("SLURM_ARRAY_TASK_MIN", "10"),
        ("SLURM_ARRAY_TASK_MAX", "12"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    assert_eq!(run_study(&p, &["--shard", "auto"], &slurm), explicit);
    let k8s = [("JOB_COMPLETION_INDEX", "2"), ("FLEXARM_SHARDS", "3")];
    assert_eq!(run_study(&p, &["--shard", "auto"], &k8s), explicit);
    let k8s_flag = [("JOB_COMPLETION_INDEX", "0")];
    assert_eq!(
        run_study(&p, &["--shard", "auto", "--shards", "3"], &k8s_flag),
        run_study(&p, &["--shard", "1/3"], &[])
    );
    let args = study(&p, &["--shard", "auto"]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    fails(&flexarm_env(&refs, &[]), "no array-job environment");
    fails(&flexarm_env(&refs, &k8s_flag), "FLEXARM_SHARDS");
}

#[test]
fn shards_merged_by_sweep_summary_equal_one_process_and_gaps_are_reported() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = scene(dir.path());
    let whole = run_study(&p, &[], &[]);
    assert_eq!(whole.lines().count(), 7);
    let shard_file = |i: usize| dir.path().join(format!("shard-{i}.jsonl"));
    for i in 1..=3 {
        let f = shard_file(i);
        let out = run_study(
            &p,
            &[
                "--shard",
                &format!("{i}/3"),
                "--output",
                f.to_str().expect("f"),
            ],
            &[],
        );
        assert!(out.is_empty(), "--output writes nothing on stdout");
        assert!(f.exists() && !dir.path().join(format!("shard-{i}.jsonl.partial")).exists());
    }
    let pattern = dir.path().join("shard-*.jsonl");
    let merged = dir.path().join("merged.jsonl");
    let pat = pattern.to_str().expect("p");
    let summary = ok(&flexarm(&[
        "sweep-summary",
        pat,
        "--json",
        "--merge",
        merged.to_str().expect("m"),
    ]));
    assert_eq!(std::fs::read_to_string(&merged).expect("merged"), whole);
    let whole_file = common::write(dir.path(), "whole.jsonl", &whole);
    let one = ok(&flexarm(&[
        "sweep-summary",
        whole_file.to_str().expect("w"),
        "--json",
    ]));
    assert_eq!(
        summary, one,
        "the shards' summary is the one-process summary"
    );
    let v: Value = serde_json::from_str(&one).expect("json");
    assert_eq!(
        (v["points"].as_u64(), v["total"].as_u64()),
        (Some(7), Some(7))
    );
    assert_eq!(v["controllers"], "redesigned");

    // A missing shard: shards 1 and 3 leave out indices 1 and 4.
    let (s1, s2, s3) = (shard_file(1), shard_file(2), shard_file(3));
    let (s1, s2, s3) = (
        s1.to_str().expect("1"),
        s2.to_str().expect("2"),
        s3.to_str().expect("3"),
    );
    fails(
        &flexarm(&["sweep-summary", s1, s3]),
        "2 of the study's 7 points are missing: 1, 4",
    );
    let partial = flexarm(&["sweep-summary", s1, s3, "--partial", "--json"]);
    let v: Value = serde_json::from_str(&ok(&partial)).expect("json");
    assert_eq!(
        (v["points"].as_u64(), v["missing"].as_u64()),
        (Some(5), Some(2))
    );
    // A duplicated shard: the pattern already holds shard 2.
    fails(&flexarm(&["sweep-summary", pat, s2]), "appears twice");
    // Another study (another seed) is refused.
    let other = dir.path().join("other.jsonl");
    run_study(
        &p,
        &[
            "--seed",
            "4",
            "--shard",
            "2/3",
            "--output",
            other.to_str().expect("o"),
        ],
        &[],
    );
    fails(
        &flexarm(&["sweep-summary", s1, other.to_str().expect("o"), s3]),
        "not one study",
    );
}

#[test]
fn a_resumed_sweep_equals_an_uninterrupted_one_and_skips_finished_points() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = scene(dir.path());
    let full = dir.path().join("full.jsonl");
    run_study(&p, &["--output", full.to_str().expect("f")], &[]);
    let whole = std::fs::read_to_string(&full).expect("full");
    let lines: Vec<&str> = whole.lines().collect();
    assert_eq!(lines.len(), 7);

    // A preempted run left points 0 and 3 and half of point 5 in the partial file.
    let res = dir.path().join("resumed.jsonl");
    let partial = dir.path().join("resumed.jsonl.partial");
    let torn = &lines[5][..lines[5].len() / 2];
    std::fs::write(&partial, format!("{}\n{}\n{torn}", lines[3], lines[0])).expect("partial");
    run_study(&p, &["--output", res.to_str().expect("r"), "--resume"], &[]);
    assert_eq!(std::fs::read_to_string(&res).expect("resumed"), whole);
    assert!(
        !partial.exists(),
        "the partial file is removed once FILE is complete"
    );

    // The kept points are not run again: a marked line (sealed again, so that its digest
    // holds) survives the resume.
    let mut v: serde_json::Value = serde_json::from_str(lines[0]).expect("json");
    v["marker"] = serde_json::json!(1);
    let marked = flexarm::commands::sweep::output::seal(v);
    assert_ne!(marked, lines[0]);
    std::fs::write(&partial, format!("{marked}\n")).expect("partial");
    // Against FILE's own line for that point, it is a conflict: neither is preferred.
    let o = flexarm_env(
        &study(&p, &["--output", res.to_str().expect("r"), "--resume"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("different lines for point 0"), "{err}");
    // An edited line (its digest no longer holds) is refused by file and line number.
    let edited = lines[0].replacen("\"index\":0", "\"index\":0,\"marker\":1", 1);
    std::fs::write(&partial, format!("{}\n{edited}\n", lines[1])).expect("partial");
    let o = flexarm_env(
        &study(&p, &["--output", res.to_str().expect("r"), "--resume"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("resumed.jsonl.partial:2: the digest"), "{err}");
    std::fs::remove_file(&res).expect("remove FILE");
    std::fs::write(&partial, format!("{marked}\n")).expect("partial");
    run_study(&p, &["--output", res.to_str().expect("r"), "--resume"], &[]);
    let again = std::fs::read_to_string(&res).expect("resumed");
    assert_eq!(again.lines().next(), Some(marked.as_str()));
    assert_eq!(
        again.lines().skip(1).collect::<Vec<_>>(),
        lines[1..].to_vec()
    );

    // Resuming a complete file runs nothing and keeps it; another study's file is refused.
    run_study(
        &p,
        &["--output", full.to_str().expect("f"), "--resume"],
        &[],
    );
    assert_eq!(std::fs::read_to_string(&full).expect("full"), whole);
    let args = study(
        &p,
        &[
            "--seed",
            "9",
            "--output",
            full.to_str().expect("f"),
            "--resume",
        ],
    );
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    fails(&flexarm_env(&refs, &[]), "not of this study");
    let args = study(&p, &["--resume"]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    fails(&flexarm_env(&refs, &[]), "--resume needs --output");
}

#[test]
fn a_sweep_stopped_by_a_signal_resumes_to_the_uninterrupted_lines() {
    if !Path::new("/bin/kill").exists() && !Path::new("/usr/bin/kill").exists() {
        return;
    }
    let dir = tempfile::tempdir().expect("tmp");
    let p = scene(dir.path());
    let extra = ["--samples", "40"];
    let full = dir.path().join("full.jsonl");
    let mut a = extra.to_vec();
    a.extend_from_slice(&["--output", full.to_str().expect("f")]);
    run_study(&p, &a, &[]);
    let whole = std::fs::read_to_string(&full).expect("full");

    let out = dir.path().join("stopped.jsonl");
    let partial = dir.path().join("stopped.jsonl.partial");
    let mut args = study(&p, &extra);
    args.extend(["--output".to_string(), out.to_str().expect("o").to_string()]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(&args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    // Stop it once a few points are in the partial file (or let it finish on a fast machine).
    let start = std::time::Instant::now();
    while start.elapsed() < std::time::Duration::from_secs(20) {
        let done = std::fs::read_to_string(&partial).map_or(0, |t| t.lines().count());
        if done >= 3 || child.try_wait().expect("wait").is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let status = child.wait().expect("wait");
    if status.code() == Some(2) {
        assert!(!out.exists(), "an interrupted sweep does not write FILE");
        let kept = std::fs::read_to_string(&partial).expect("partial");
        assert!(kept.lines().count() < 40, "interrupted before the end");
    }
    let mut resumed = extra.to_vec();
    resumed.extend_from_slice(&["--output", out.to_str().expect("o"), "--resume"]);
    run_study(&p, &resumed, &[]);
    assert_eq!(std::fs::read_to_string(&out).expect("resumed"), whole);
}
