//! Bring your own data, as a real binary: `flexarm excitation` writes the scene's multisine
//! (CSV or JSON, atomically); `flexarm identify --data` on a record of `scenes/paper.toml`'s
//! arm (the linear twin playing that very CSV, with sensor noise) identifies it with the
//! periodic estimator, `--write-scene` writes a scene that `flexarm run --backend linear`
//! takes and whose proposed controller settles within 2 % of the paper's 7.11 s; a chirp
//! record runs the H1 estimator; a bad record exits 2 naming its line.

use std::path::{Path, PathBuf};

use flexarm_control::Plant;
use flexarm_plant::LinearTwin;
use flexarm_scenario::LoadedScene;
use serde_json::Value;

use crate::common::{self, flexarm};

fn paper() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml")
}

/// The torque column of an excitation CSV.
fn torque_of(csv: &str) -> Vec<f64> {
    csv.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("time_s"))
        .map(|l| {
            l.split(',')
                .nth(1)
                .and_then(|v| v.parse().ok())
                .expect("a torque cell")
        })
        .collect()
}

/// The paper scene's arm (its linear twin) playing `torque`, with sensor noise of
/// `noise_std` rad/s (seed 11); the record as CSV text.
fn record_of_paper_arm(torque: &[f64], noise_std: f64) -> String {
    let mut params = LoadedScene::load(&paper()).expect("paper").plan.plant;
    params.sensor.noise_std_rad_s = noise_std;
    params.sensor.seed = 11;
    let mut twin = LinearTwin::new(&params).expect("twin");
    twin.reset();
    let mut s = String::from("time_s,torque_nm,hub_rate_rad_s\n");
    for (k, &u) in torque.iter().enumerate() {
        s.push_str(&format!("{},{u},{}\n", k as f64 * 1e-3, twin.step(u)));
    }
    s
}

#[test]
fn excitation_writes_the_planned_multisine_as_csv_and_json() {
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("ex.csv");
    let out = flexarm(&[
        "excitation",
        paper().to_str().expect("utf-8"),
        "--out",
        csv.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).expect("written");
    let comments: Vec<&str> = text.lines().take_while(|l| l.starts_with('#')).collect();
    assert!(comments.contains(&"# dt_s = 0.001"), "{comments:?}");
    assert!(
        comments.contains(&"# period_samples = 12579"),
        "{comments:?}"
    );
    assert!(comments.contains(&"# offset_nm = 0"), "{comments:?}");
    assert_eq!(text.lines().nth(comments.len()), Some("time_s,torque_nm"));
    let u = torque_of(&text);
    assert_eq!(u.len(), 4 * 12579, "1 transient + 3 measured periods");
    assert!((u.iter().fold(0.0f64, |m, v| m.max(v.abs())) - 0.05).abs() < 1e-12);
    assert!(
        u[..12579].iter().zip(&u[12579..]).all(|(a, b)| a == b),
        "periodic"
    );
    let json = dir.path().join("ex.json");
    let out = flexarm(&[
        "excitation",
        paper().to_str().expect("utf-8"),
        "--out",
        json.to_str().expect("utf-8"),
        "--format",
        "json",
        "--offset-nm",
        "0.01",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).expect("json"))
        .expect("one JSON object");
    assert_eq!(v["period_samples"], 12579);
    assert_eq!(v["offset_nm"], 0.01);
    let t = v["torque_nm"].as_array().expect("torque_nm[]");
    assert_eq!(t.len(), u.len());
    assert!((t[0].as_f64().expect("number") - (u[0] + 0.01)).abs() < 1e-15);
    // Only the two files: the temporary ones were renamed.
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 2);
}

#[test]
fn identify_data_round_trip_of_the_paper_arm_settles_as_the_paper_scene() {
    let dir = tempfile::tempdir().expect("tempdir");
    let ex = dir.path().join("ex.csv");
    let out = flexarm(&[
        "excitation",
        paper().to_str().expect("utf-8"),
        "--out",
        ex.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let u = torque_of(&std::fs::read_to_string(&ex).expect("excitation"));
    let rec = common::write(dir.path(), "rec.csv", &record_of_paper_arm(&u, 2e-4));
    let scene = dir.path().join("identified.toml");
    let v = common::success_json(&[
        "identify",
        "--data",
        rec.to_str().expect("utf-8"),
        "--modes",
        "1",
        "--json",
        "--write-scene",
        scene.to_str().expect("utf-8"),
    ]);
    assert_eq!(v["estimator"]["name"], "periodic", "{v}");
    assert_eq!(v["identified_ok"], true);
    let k = common::num(&v, "identified.gain");
    assert!((k - 20.0).abs() < 0.1, "K {k}");
    let td = common::num(&v, "identified.delay_s");
    assert!((td - 0.2).abs() < 1e-3, "Td {td}");
    assert!(v["bands"].as_array().is_some_and(|b| !b.is_empty()));
    let run = common::success_json(&[
        "run",
        scene.to_str().expect("utf-8"),
        "--backend",
        "linear",
        "--json",
    ]);
    let ts = run["runs"]
        .as_array()
        .expect("runs[]")
        .iter()
        .find(|r| r["controller"] == "proposed" && r["case"] == "step")
        .and_then(|r| r["settling_time_s"].as_f64())
        .expect("the proposed step settles");
    println!("settling {ts} s");
    assert!(
        (ts - 7.11).abs() <= 0.02 * 7.11,
        "settling {ts} s vs 7.11 s"
    );
}

#[test]
fn identify_data_of_a_chirp_runs_the_h1_estimator_and_a_bad_record_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (lo, hi, dur) = (0.5f64, 400.0f64, 200.0f64);
    let r = (hi / lo).ln() / dur;
    let u: Vec<f64> = (0..(dur / 1e-3) as usize)
        .map(|i| {
            let t = i as f64 * 1e-3;
            0.05 * (lo * (r * t).exp() / hi) * (lo * ((r * t).exp() - 1.0) / r).sin()
        })
        .collect();
    let rec = common::write(dir.path(), "chirp.csv", &record_of_paper_arm(&u, 1e-5));
    let out = flexarm(&[
        "identify",
        "--data",
        rec.to_str().expect("utf-8"),
        "--modes",
        "1",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("estimator: h1: "), "{text}");
    assert!(text.contains("coherence γ²"), "{text}");
    let bad = common::write(
        dir.path(),
        "bad.csv",
        "time_s,torque_nm,hub_rate_rad_s\n0,1,1\n0.001,oops,1\n",
    );
    let out = flexarm(&["identify", "--data", bad.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr).trim(),
        format!(
            "error: {}: line 3: `torque_nm` = \"oops\" is not a number",
            bad.display()
        )
    );
}
