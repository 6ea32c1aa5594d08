//! `flexarm run` as a real binary on temporary scenes: the JSON keys of the issue, exit codes
//! 0 / 1 / 2, bit-identical results for a seeded scene, and the MCAP log read back (channels,
//! message counts, time order, metadata, attachment). Bad scenes give one line with
//! file:line:col, exit code 2 and no log (not even a temporary file).

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::Value;

use crate::common;

use common::{flexarm, write};

/// A short two-controller set-point scene on the linear twin.
fn scene(extra_expect: &str) -> String {
    common::paper_scene(
        "linear",
        20.0,
        3,
        None,
        &format!(
            "{}[[case]]\nname = \"step\"\nkind = \"step\"\n[[expect]]\nstable = true\n\
             [[expect]]\ncontroller = \"proposed\"\nsettling_time_max_s = 7.7\n\
             faster_than = \"baseline\"\n{extra_expect}\n",
            common::both_controllers("nominal")
        ),
    )
}

fn run_json(scene: &Path, out: &Path, extra: &[&str]) -> (Output, Value) {
    let mut args = vec![
        "run",
        scene.to_str().expect("utf-8 path"),
        "--out",
        out.to_str().expect("utf-8 path"),
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = flexarm(&args);
    let v = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    (o, v)
}

/// An expectation entry of `run --json`: every key present; `limit` and `value` numbers (or
/// `null`: no number), `expected` and `actual` booleans (or `null`: not a boolean check).
fn assert_typed_expectation(e: &Value) {
    for k in [
        "name",
        "controller",
        "case",
        "metric",
        "op",
        "limit",
        "value",
        "expected",
        "actual",
        "ok",
    ] {
        assert!(e.get(k).is_some(), "expectations[].{k} in {e}");
    }
    for k in ["limit", "value"] {
        assert!(
            e[k].is_number() || e[k].is_null(),
            "{k} must be a number: {e}"
        );
    }
    for k in ["expected", "actual"] {
        assert!(
            e[k].is_boolean() || e[k].is_null(),
            "{k} must be a boolean: {e}"
        );
    }
    assert!(e["ok"].is_boolean(), "{e}");
    let boolean = e["op"] == "==";
    assert_eq!(e["expected"].is_boolean(), boolean, "{e}");
    assert_eq!(e["actual"].is_boolean(), boolean, "{e}");
    if boolean {
        assert!(e["limit"].is_null() && e["value"].is_null(), "{e}");
    }
}

#[test]
fn json_lines_print_one_compact_object_per_scene_for_one_or_many() {
    let dir = tempfile::tempdir().expect("tempdir");
    let short = scene("")
        .replace("duration_s = 20.0", "duration_s = 2.0")
        .replace(
            "[[expect]]\ncontroller = \"proposed\"\nsettling_time_max_s = 7.7\nfaster_than = \"baseline\"\n",
            "",
        );
    let a = write(dir.path(), "a.toml", &short);
    let b = write(dir.path(), "b.toml", &short.replace("seed = 3", "seed = 4"));
    let out = dir.path().join("out");
    let path = |p: &Path| p.to_str().expect("utf-8 path").to_owned();
    for scenes in [vec![path(&a)], vec![path(&a), path(&b)]] {
        let mut args = vec!["run".to_owned()];
        args.extend(scenes.iter().cloned());
        args.extend(["--out".into(), path(&out), "--json".into()]);
        let o = flexarm(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = String::from_utf8(o.stdout).expect("utf-8");
        assert!(text.ends_with('\n'), "each line ends with a newline");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), scenes.len(), "{text}");
        for (line, scene) in lines.iter().zip(&scenes) {
            let v: Value = serde_json::from_str(line).expect("each line parses");
            assert!(v.is_object(), "one object per line, never an array");
            assert_eq!(v["scene"].as_str(), Some(scene.as_str()));
            for e in v["expectations"].as_array().expect("expectations[]") {
                assert_typed_expectation(e);
            }
        }
    }
}

#[test]
fn json_has_the_issue_keys_and_the_log_reads_back() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = write(dir.path(), "short.toml", &scene(""));
    let out = dir.path().join("out");
    let (o, v) = run_json(&s, &out, &[]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        v["scene"]
            .as_str()
            .is_some_and(|p| p.ends_with("short.toml"))
    );
    for key in ["nominal", "identified", "relative_error"] {
        let m = &v["identification"][key];
        for f in ["gain", "delay_s"] {
            assert!(m[f].is_number(), "{key}.{f} in {m}");
        }
        assert!(m["motor"]["freq_rad_s"].is_number() && m["motor"]["damping"].is_number());
        let mode = &m["modes"][0];
        for f in [
            "antiresonance_rad_s",
            "antiresonance_damping",
            "resonance_rad_s",
            "resonance_damping",
        ] {
            assert!(mode[f].is_number(), "{key}.modes[0].{f}");
        }
    }
    let runs = v["runs"].as_array().expect("runs[]");
    assert_eq!(runs.len(), 2);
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
            assert!(r.get(k).is_some(), "runs[].{k} missing in {r}");
        }
        assert_eq!(r["stable"], Value::Bool(true));
    }
    let ts = |name: &str| {
        runs.iter()
            .find(|r| r["controller"] == name)
            .and_then(|r| r["settling_time_s"].as_f64())
            .expect("settles")
    };
    // Linear plant, paper design: 7.19 s and 13.11 s (docs/paper-reference.md, ±0.15 s).
    assert!((ts("proposed") - 7.19).abs() < 0.15, "{}", ts("proposed"));
    assert!((ts("baseline") - 13.11).abs() < 0.15, "{}", ts("baseline"));
    let ex = v["expectations"].as_array().expect("expectations[]");
    assert_eq!(ex.len(), 4);
    for e in ex {
        assert_typed_expectation(e);
        assert_eq!(e["ok"], Value::Bool(true), "{e}");
    }
    // `stable = true` is a boolean check: its booleans in their own fields, no numbers.
    let stable = ex
        .iter()
        .find(|e| e["metric"] == "stable")
        .expect("a stable check");
    assert_eq!(stable["expected"], Value::Bool(true));
    assert_eq!(stable["actual"], Value::Bool(true));
    assert_eq!(stable["op"], "==");
    let settle = ex
        .iter()
        .find(|e| e["metric"] == "settling_time_s" && e["op"] == "<=")
        .expect("a settling-time bound");
    assert_eq!(settle["limit"].as_f64(), Some(7.7));
    assert!(
        settle["value"].as_f64().is_some_and(|v| v < 7.7),
        "{settle}"
    );

    // The log.
    let mcap_path = PathBuf::from(v["mcap"].as_str().expect("mcap"));
    assert_eq!(mcap_path, out.join("short.mcap"));
    let bytes = std::fs::read(&mcap_path).expect("log written");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("a finished file has a summary");
    let topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    for t in [
        "/loop/proposed/step",
        "/loop/baseline/step",
        "/arm/proposed/step/tf",
        "/arm/baseline/step/links",
    ] {
        assert!(topics.contains(&t), "{t} not in {topics:?}");
    }
    let stats = summary.stats.as_ref().expect("statistics");
    let count = |topic: &str| {
        let id = summary
            .channels
            .values()
            .find(|c| c.topic == topic)
            .map(|c| c.id)
            .expect("channel");
        stats.channel_message_counts.get(&id).copied().unwrap_or(0)
    };
    // 20 s at 1 kHz = 20 001 samples, logged at 200 Hz; poses at 50 Hz; one scene update.
    assert_eq!(count("/loop/proposed/step"), 4001);
    assert_eq!(count("/arm/proposed/step/tf"), 1001);
    assert_eq!(count("/arm/proposed/step/links"), 1);
    let mut last = 0;
    let mut n = 0u64;
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        assert!(m.log_time >= last, "time order");
        last = m.log_time;
        // The default encoding: protobuf, but for the arm's SceneUpdate and the expectations
        // (JSON, once each).
        if m.channel.topic.ends_with("/links") || m.channel.topic == "/expectations" {
            let v: Value = serde_json::from_slice(&m.data).expect("JSON message");
            assert!(v.is_object());
        } else {
            assert_eq!(
                m.channel.message_encoding, "protobuf",
                "{}",
                m.channel.topic
            );
            if !m.channel.topic.ends_with("/tf") {
                let values = common::protobuf_doubles(&m.data).expect("flat record");
                assert!(values.iter().all(|v| v.is_finite()), "{}", m.channel.topic);
            }
        }
        n += 1;
    }
    assert_eq!(n, stats.message_count);
    let meta: Vec<&str> = summary
        .metadata_indexes
        .iter()
        .map(|m| m.name.as_str())
        .collect();
    for name in [
        "scene",
        "nominal_model",
        "identification",
        "design/proposed",
        "metrics/baseline/step",
        "expectations",
    ] {
        assert!(meta.contains(&name), "metadata {name} not in {meta:?}");
    }
    assert!(
        summary
            .attachment_indexes
            .iter()
            .any(|a| a.name == "short.toml")
    );
    assert!(!out.join("short.mcap.tmp").exists());
}

/// The messages of `topic` in the MCAP file at `path`: `(log time, bytes)`.
fn messages(path: &Path, topic: &str) -> Vec<(u64, Vec<u8>)> {
    let bytes = std::fs::read(path).expect("log written");
    mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| m.expect("message"))
        .filter(|m| m.channel.topic == topic)
        .map(|m| (m.log_time, m.data.to_vec()))
        .collect()
}

#[test]
fn protobuf_and_json_logs_hold_the_same_numbers_compressed_or_not() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write(dir.path(), "short.toml", &scene(""));
    let log = |flags: &[&str], name: &str| {
        let out = dir.path().join(name);
        let (o, _) = run_json(&path, &out, flags);
        assert_eq!(o.status.code(), Some(0), "{flags:?}");
        out.join("short.mcap")
    };
    let pb = log(&[], "pb");
    let json = log(
        &["--log-encoding", "json", "--log-compression", "zstd"],
        "json",
    );
    let pb_zstd = log(&["--log-compression", "zstd"], "pb-zstd");
    // The same bytes whatever the compression; smaller with zstd.
    for topic in [
        "/loop/proposed/step",
        "/arm/baseline/step/tf",
        "/identification",
    ] {
        assert_eq!(messages(&pb, topic), messages(&pb_zstd, topic), "{topic}");
    }
    let size = |p: &Path| std::fs::metadata(p).expect("size").len();
    assert!(
        size(&pb_zstd) * 2 < size(&pb),
        "{} vs {}",
        size(&pb_zstd),
        size(&pb)
    );
    // Every loop signal of the protobuf log equals the JSON log's, bit for bit.
    let fields = [
        "t",
        "r",
        "r_filtered",
        "y",
        "u",
        "d",
        "e",
        "c_r_filtered",
        "c_error",
    ];
    let (p, j) = (
        messages(&pb, "/loop/proposed/step"),
        messages(&json, "/loop/proposed/step"),
    );
    assert_eq!(p.len(), 4001);
    assert_eq!(p.len(), j.len());
    for ((tp, bp), (tj, bj)) in p.iter().zip(&j) {
        assert_eq!(tp, tj);
        let values = common::protobuf_doubles(bp).expect("flat record");
        let v: Value = serde_json::from_slice(bj).expect("JSON record");
        for (i, f) in fields.iter().enumerate() {
            let x = v[*f].as_f64().expect("number");
            assert_eq!(values[i].to_bits(), x.to_bits(), "{f} at {tp} ns");
        }
    }
    // The poses: every protobuf message is, byte for byte, the JSON message's frames,
    // numbers and time in protobuf.
    let (p, j) = (
        messages(&pb, "/arm/proposed/step/tf"),
        messages(&json, "/arm/proposed/step/tf"),
    );
    assert!(!p.is_empty());
    assert_eq!(p.len(), j.len());
    for ((tp, bp), (tj, bj)) in p.iter().zip(&j) {
        assert_eq!(tp, tj);
        let v: Value = serde_json::from_slice(bj).expect("JSON FrameTransforms");
        assert!(*bp == common::protobuf_of_json_poses(&v), "pose at {tp} ns");
    }
}

#[test]
fn a_bad_log_compression_is_refused_with_its_field() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = format!("{}\n[log]\ncompression = \"lz9\"\n", scene(""));
    let path = write(dir.path(), "bad.toml", &text);
    let (o, _) = run_json(&path, &dir.path().join("out"), &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("compression"),
        "{err}"
    );
    let (o, _) = run_json(
        &write(dir.path(), "ok.toml", &scene("")),
        &dir.path().join("out2"),
        &["--log-compression", "lz9"],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("none") && err.contains("zstd"), "{err}");
}

#[test]
fn a_failed_expectation_exits_1_and_still_writes_the_log() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = write(
        dir.path(),
        "strict.toml",
        &scene("[[expect]]\ncontroller = \"baseline\"\nsettling_time_max_s = 5.0\n"),
    );
    let out = dir.path().join("out");
    let (o, v) = run_json(&s, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    let failed: Vec<&Value> = v["expectations"]
        .as_array()
        .expect("expectations")
        .iter()
        .filter(|e| e["ok"] == Value::Bool(false))
        .collect();
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert!(
        failed[0]["name"]
            .as_str()
            .is_some_and(|n| n.contains("baseline"))
    );
    assert!(out.join("strict.mcap").exists());
}

#[test]
fn a_seeded_scene_gives_bit_identical_results_on_rapier() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = scene("")
        .replace("duration_s = 20.0", "duration_s = 3.0")
        .replace("[[expect]]\ncontroller = \"proposed\"\nsettling_time_max_s = 7.7\nfaster_than = \"baseline\"\n", "")
        .replace("[sim]\n", "[sim]\nsubsteps = 4\n")
        .replace("backend = \"linear\"", "backend = \"rapier\"")
        + "[sensor]\nnoise_std_rad_s = 0.01\n";
    let s = write(dir.path(), "seeded.toml", &text);
    let (a_out, b_out) = (dir.path().join("a"), dir.path().join("b"));
    let (oa, a) = run_json(&s, &a_out, &[]);
    let (ob, b) = run_json(&s, &b_out, &[]);
    assert_eq!(
        oa.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&oa.stderr)
    );
    assert_eq!(ob.status.code(), Some(0));
    assert_eq!(a["runs"], b["runs"]);
    assert_eq!(a["identification"], b["identification"]);
    let fa = std::fs::read(a_out.join("seeded.mcap")).expect("log a");
    let fb = std::fs::read(b_out.join("seeded.mcap")).expect("log b");
    assert!(fa == fb, "the two logs differ");
}

#[test]
fn backend_flag_overrides_the_scene() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = write(
        dir.path(),
        "b.toml",
        &scene("").replace("duration_s = 20.0", "duration_s = 2.0").replace(
            "[[expect]]\ncontroller = \"proposed\"\nsettling_time_max_s = 7.7\nfaster_than = \"baseline\"\n",
            "",
        ),
    );
    let (o, v) = run_json(&s, &dir.path().join("out"), &["--backend", "rapier"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(v["backend"], "rapier");
}

/// Each bad scene: (name, edit of the good scene, the field the message must name).
fn bad_scenes() -> Vec<(&'static str, String, &'static str)> {
    let good = scene("");
    vec![
        (
            "wrong_type",
            good.replace("dt_s = 0.001", "dt_s = \"fast\""),
            "dt_s",
        ),
        (
            "unknown_field",
            good.replace("seed = 3", "seed = 3\nspeed = 2"),
            "speed",
        ),
        (
            "missing_section",
            good.replace("[motor]\nfreq_rad_s = 95.0\ndamping = 0.15\n", ""),
            "motor",
        ),
        (
            "negative_inertia",
            good.replace(
                "gain = 20.0\nantiresonance_rad_s = 115.0\nresonance_rad_s = 125.0\nresonance_damping = 0.06\n",
                "hub_inertia_kg_m2 = -0.04\n[[arm.segment]]\nmass_kg = 0.1\nlength_m = 0.5\ninertia_kg_m2 = 0.002\njoint_stiffness_nm_per_rad = 100.0\njoint_damping_nms_per_rad = 0.01\n",
            ),
            "hub_inertia_kg_m2",
        ),
        (
            "fractional_delay",
            good.replace("input_s = 0.1\n", "input_s = 0.1005\n"),
            "input_s",
        ),
        (
            "zero_disturbance_frequency",
            good.replace(
                "name = \"proposed\"\nmodel = \"nominal\"\n",
                "name = \"proposed\"\nmodel = \"nominal\"\ndisturbance_freq_rad_s = 0.0\n",
            ),
            "disturbance_freq_rad_s",
        ),
    ]
}

#[test]
fn bad_scenes_exit_2_with_one_located_line_and_no_log() {
    for (name, text, field) in bad_scenes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = format!("{name}.toml");
        let s = write(dir.path(), &file, &text);
        let out = dir.path().join("out");
        let o = flexarm(&[
            "run",
            s.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&o.stderr);
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 1, "{name}: {err}");
        // "<path>:<line>:<col>: `field`: message"
        let at = lines[0].find(&file).expect("names the file") + file.len();
        let mut parts = lines[0][at..].splitn(4, ':');
        assert_eq!(parts.next(), Some(""), "{name}: {err}");
        let line: usize = parts.next().and_then(|l| l.parse().ok()).expect("line");
        let col: usize = parts.next().and_then(|c| c.parse().ok()).expect("column");
        assert!(line >= 1 && col >= 1);
        assert!(lines[0].contains(field), "{name}: {err}");
        assert!(o.stdout.is_empty(), "{name}: nothing on stdout");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .expect("dir")
            .filter_map(Result::ok)
            .map(|e| e.file_name())
            .filter(|n| n.to_string_lossy().contains("mcap") || *n == "out")
            .collect();
        assert!(leftovers.is_empty(), "{name}: {leftovers:?}");
    }
}

#[test]
fn a_missing_scene_file_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = flexarm(&[
        "run",
        dir.path().join("nope.toml").to_str().expect("utf-8"),
        "--out",
        dir.path().join("out").to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.toml"));
}

/// The divergence guard scales with the case's amplitude: a 1e6 step on the linear twin is
/// the unit step times 1e6 (stable, the same settling time), not a divergence.
#[test]
fn a_large_step_is_not_called_diverged() {
    let dir = tempfile::tempdir().expect("tempdir");
    let settle = |amplitude: f64| {
        let p = dir.path().join(format!("step_{amplitude:e}.toml"));
        let text = common::paper_scene(
            "linear",
            20.0,
            1,
            None,
            &format!(
                "{}[[case]]\nname = \"step\"\nkind = \"step\"\namplitude = {amplitude:e}\n",
                common::both_controllers("nominal")
            ),
        );
        std::fs::write(&p, text).expect("write");
        let v = common::success_json(&["run", p.to_str().expect("utf-8"), "--no-log", "--json"]);
        let runs = v["runs"].as_array().expect("runs[]").clone();
        assert_eq!(runs.len(), 2, "{v}");
        runs.iter()
            .map(|r| {
                assert_eq!(r["stable"], Value::Bool(true), "amplitude {amplitude}: {r}");
                r["settling_time_s"].as_f64().expect("settles")
            })
            .collect::<Vec<f64>>()
    };
    let unit = settle(1.0);
    let large = settle(1e6);
    for (a, b) in unit.iter().zip(&large) {
        assert!((a - b).abs() < 1e-6, "{unit:?} vs {large:?}");
    }
}
