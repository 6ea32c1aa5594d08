//! The streamed log: the messages `run_scene` streams while simulating equal those replayed
//! from the stored results, in log-time order; the arm's frame chain composes back to the
//! rapier bodies' world poses; the `[log]` rates are checked; protobuf records decode.

use std::path::Path;
use std::sync::Mutex;

use flexarm_log::{
    self as log, FRAME_TRANSFORMS, LogSink, McapLog, MemorySink, RunInfo, RunLogger, merge, source,
};
use flexarm_plant::{AnyPlant, Backend, Plant};
use flexarm_scenario::LoadedScene;
use flexarm_scenario::logging::{self, LogObserver, run_log_options};
use flexarm_scenario::pipeline::{Observer, RunOptions, run_scene};
use flexarm_scenario::plan::LogSettings;
use flexarm_scenario::scene::SignalEncoding;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde_json::Value;

/// The paper scene, shortened, on `backend`, with extra `[log]` lines.
fn scene(duration_s: f64, segments: usize, log_section: &str) -> LoadedScene {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml"),
    )
    .expect("paper scene");
    let text = text
        .replace("duration_s = 60.0", &format!("duration_s = {duration_s}"))
        .replace("segments = 1", &format!("segments = {segments}"))
        .replace("mode = \"experiment\"", "mode = \"nominal\"")
        .replace("model = \"identified\"", "model = \"nominal\"");
    // Expectations are about the 60 s scene; drop them.
    let text = text
        .split("[[expect]]")
        .next()
        .unwrap_or_default()
        .to_string()
        + log_section;
    LoadedScene::from_text(text, Path::new("short.toml")).expect("scene plans")
}

fn run(
    loaded: &LoadedScene,
    sink: Option<&mut dyn LogSink>,
) -> flexarm_scenario::pipeline::SceneRun {
    let observer = sink.map(|s| Mutex::new(LogObserver::new(s)));
    run_scene(
        &loaded.plan,
        &RunOptions {
            backend: Some(Backend::Linear),
            threads: 2,
            log: observer.as_ref().map(|o| o as &Mutex<dyn Observer>),
            ..RunOptions::default()
        },
    )
    .expect("runs")
}

#[test]
fn streamed_messages_equal_the_replayed_ones_in_time_order() {
    let loaded = scene(3.0, 1, "");
    let mut streamed = MemorySink::default();
    let report = run(&loaded, Some(&mut streamed));
    assert!(
        report.runs.iter().all(|r| r.poses.is_empty()),
        "poses not kept when streamed"
    );

    let stored = run(&loaded, None);
    let mut replayed = MemorySink::default();
    logging::replay(
        &loaded.plan,
        &stored.ident,
        &stored.designs,
        &stored.runs,
        &mut replayed,
        None,
    )
    .expect("replay");
    assert_eq!(streamed.channels, replayed.channels);
    assert_eq!(streamed.messages.len(), replayed.messages.len());
    assert!(
        streamed.messages == replayed.messages,
        "same bytes, same order"
    );
    assert!(streamed.messages.windows(2).all(|w| w[0].1 <= w[1].1));
    // 6 runs × (loop, tf, links); 3 s at 200 Hz → 601 loop messages per run, 151 poses.
    assert_eq!(streamed.channels.len(), 18);
    let count = |topic: &str| {
        let id = streamed
            .channels
            .iter()
            .position(|c| c.topic == topic)
            .expect("topic");
        streamed
            .messages
            .iter()
            .filter(|m| m.0.0 as usize == id)
            .count()
    };
    assert_eq!(count("/loop/proposed/step"), 601);
    assert_eq!(count("/arm/baseline/sine_disturbance/tf"), 151);
    assert_eq!(count("/arm/baseline/sine_disturbance/links"), 1);
}

#[test]
fn log_rates_follow_the_scene_and_are_checked() {
    let loaded = scene(
        2.0,
        1,
        "\n[log]\nsignal_rate_hz = 50.0\npose_rate_hz = 10.0\n",
    );
    assert_eq!(loaded.plan.log.signal_rate_hz, 50.0);
    let mut sink = MemorySink::default();
    run(&loaded, Some(&mut sink));
    let id = sink
        .channels
        .iter()
        .position(|c| c.topic == "/loop/proposed/step")
        .expect("loop");
    let tf = sink
        .channels
        .iter()
        .position(|c| c.topic == "/arm/proposed/step/tf")
        .expect("tf");
    let n = |id: usize| {
        sink.messages
            .iter()
            .filter(|m| m.0.0 as usize == id)
            .count()
    };
    assert_eq!((n(id), n(tf)), (101, 21));

    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml"),
    )
    .expect("paper scene")
        + "\n[log]\nsignal_rate_hz = 2000.0\n";
    let err = LoadedScene::from_text(text, Path::new("fast.toml")).expect_err("above 1/dt");
    let msg = err.to_string();
    assert!(
        msg.contains("log.signal_rate_hz") && msg.contains("(0, 1000]"),
        "{msg}"
    );
    assert!(msg.contains("fast.toml:"), "{msg}");
}

#[test]
fn protobuf_loop_records_hold_the_logged_doubles() {
    let loaded = scene(1.0, 1, "\n[log]\nencoding = \"protobuf\"\n");
    let mut sink = MemorySink::default();
    let report = run(&loaded, Some(&mut sink));
    let id = sink
        .channels
        .iter()
        .position(|c| c.topic == "/loop/proposed/step")
        .expect("loop");
    assert_eq!(sink.channels[id].message_encoding, "protobuf");
    let run = &report.runs[0];
    let fields = 7 + run.sim.signal_names.len();
    let msgs: Vec<&Vec<u8>> = sink
        .messages
        .iter()
        .filter(|m| m.0.0 as usize == id)
        .map(|m| &m.2)
        .collect();
    // Sample 5 (t = 5 ms, the second record at 200 Hz): field 4 is y.
    let rec = msgs[1];
    assert_eq!(rec.len(), 9 * fields);
    let field = |i: usize| {
        let at = 9 * i + 1;
        f64::from_le_bytes(rec[at..at + 8].try_into().expect("8 bytes"))
    };
    assert_eq!(field(0), run.sim.t_s[5]);
    assert_eq!(field(3), run.sim.y[5]);
    assert_eq!(field(4), run.sim.u[5]);
}

fn iso(v: &Value) -> Isometry3<f64> {
    let t = &v["translation"];
    let q = &v["rotation"];
    let f = |x: &Value| x.as_f64().expect("number");
    Isometry3::from_parts(
        Translation3::new(f(&t["x"]), f(&t["y"]), f(&t["z"])),
        UnitQuaternion::from_quaternion(Quaternion::new(
            f(&q["w"]),
            f(&q["x"]),
            f(&q["y"]),
            f(&q["z"]),
        )),
    )
}

#[test]
fn the_frame_chain_composes_to_the_rapier_bodies_world_poses() {
    let loaded = scene(1.0, 3, "");
    let params = &loaded.plan.plant;
    let mut plant = AnyPlant::new(params, Backend::Rapier).expect("rapier plant");
    for _ in 0..300 {
        plant.step(0.5);
    }
    let world = plant.world_from_bodies();
    assert_eq!(world.len(), 4);
    // One pose message of run index 2 in `settings`: its channel and bytes.
    let pose = |settings: &LogSettings| {
        let (w, r) = source();
        let info = RunInfo {
            controller: "c",
            case: "k",
            kind: "Proposed",
            signal_names: &[],
            index: 2,
        };
        let options = run_log_options(settings, params.sim.dt_s);
        let mut logger = RunLogger::new(w, &info, params, &options).expect("logger");
        logger.pose(0.3, &world);
        logger.finish();
        let mut sink = MemorySink::default();
        merge(vec![r], &mut sink).expect("merge");
        let tf = sink
            .channels
            .iter()
            .position(|c| c.schema_name == FRAME_TRANSFORMS)
            .expect("tf");
        let msg = sink
            .messages
            .iter()
            .find(|m| m.0.0 as usize == tf)
            .expect("a pose");
        (sink.channels[tf].clone(), msg.2.clone())
    };
    let json = LogSettings {
        encoding: SignalEncoding::Json,
        ..LogSettings::default()
    };
    let (_, msg) = pose(&json);
    let v: Value = serde_json::from_slice(&msg).expect("json");
    let transforms = v["transforms"].as_array().expect("array");
    let expected = [
        "c/k/hub",
        "c/k/segment1",
        "c/k/segment2",
        "c/k/segment3",
        "c/k/tip",
    ];
    assert_eq!(transforms.len(), expected.len());
    let shift = Isometry3::translation(0.0, 2.0, 0.0); // run index 2, 1 m apart
    let mut acc = Isometry3::identity();
    let mut parent = "world".to_string();
    for (i, t) in transforms.iter().enumerate() {
        assert_eq!(t["parent_frame_id"], parent.as_str());
        assert_eq!(t["child_frame_id"], expected[i]);
        parent = expected[i].into();
        acc *= iso(t);
        let want = match world.get(i) {
            Some(b) => shift * b,
            None => {
                let len = params.arm.segments[2].length_m;
                shift * world[3] * Isometry3::translation(len, 0.0, 0.0)
            }
        };
        let err = (acc.to_homogeneous() - want.to_homogeneous()).abs().max();
        assert!(
            err < 1e-9,
            "frame {}: composed pose off by {err}",
            expected[i]
        );
    }
    // The arm bends: the segments are not all aligned with the hub.
    let rel = iso(&transforms[2]);
    assert!(rel.rotation.angle() > 1e-6 || rel.translation.vector.norm() > 0.0);

    // The default (protobuf) pose message: foxglove.FrameTransforms with the descriptor of
    // the official schema, holding the same frame ids and doubles.
    let (spec, pb) = pose(&LogSettings::default());
    assert_eq!(
        (spec.schema_encoding, spec.message_encoding),
        ("protobuf", "protobuf")
    );
    assert_eq!(&spec.schema[..], &log::frame_transforms_descriptor()[..]);
    // Byte for byte the JSON message's frames and numbers (checked against the bodies
    // above), encoded as protobuf.
    let num = |x: &Value| x.as_f64().expect("number");
    let poses: Vec<_> = transforms
        .iter()
        .map(|t| {
            let (p, q) = (&t["translation"], &t["rotation"]);
            (
                t["parent_frame_id"].as_str().expect("parent"),
                t["child_frame_id"].as_str().expect("child"),
                [num(&p["x"]), num(&p["y"]), num(&p["z"])],
                [num(&q["x"]), num(&q["y"]), num(&q["z"]), num(&q["w"])],
            )
        })
        .collect();
    let mut expected_pb = Vec::new();
    log::frame_transforms_protobuf_into(&mut expected_pb, 300_000_000, &poses);
    assert!(pb == expected_pb, "protobuf pose differs from the JSON one");
}

#[test]
fn a_streamed_mcap_reads_back_with_expectations_at_the_end() {
    let loaded = scene(2.0, 1, "");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("short.mcap");
    let mut log = McapLog::create(&path).expect("create");
    let report = run(&loaded, Some(&mut log));
    let done = logging::finish(log, &path, &loaded, &report, None).expect("finish");
    assert_eq!(done.path, path);
    let bytes = std::fs::read(&path).expect("read");
    let mut last = 0;
    let mut topics = std::collections::BTreeSet::new();
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        assert!(m.log_time >= last);
        last = m.log_time;
        topics.insert(m.channel.topic.clone());
    }
    assert!(topics.contains("/expectations") && topics.contains("/loop/baseline/step"));
    assert_eq!(last, 2_000_000_000);
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has summary");
    assert_eq!(summary.channels.len(), 19);
}
