//! An MCAP log written by `McapLog` reads back with the `mcap` crate: channels, schemas,
//! message counts, non-decreasing log times, metadata and attachment; a log that is not
//! finished leaves no file behind; NaN is refused.

use std::collections::BTreeMap;
use std::path::Path;

use flexarm_log::{
    FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA, FlatSchema, McapLog, McapLogError, SCENE_UPDATE,
    arm_scene_update, frame_transforms, scene_update_schema,
};

const MS: u64 = 1_000_000;

/// Writes two overlaid runs (logged one after the other, both from t = 0), poses and scene,
/// metadata and the scene attachment.
fn write_example(path: &Path) -> flexarm_log::FinishedLog {
    let mut log = McapLog::create(path).expect("create");
    let loop_schema =
        FlatSchema::new("flexarm.LoopSignals", &["t", "r", "y", "u"]).expect("schema");
    let a = log
        .channel(
            "/loop/proposed/step",
            &loop_schema.name,
            &loop_schema.json_schema(),
        )
        .expect("channel a");
    let b = log
        .channel(
            "/loop/baseline/step",
            &loop_schema.name,
            &loop_schema.json_schema(),
        )
        .expect("channel b");
    let again = log
        .channel(
            "/loop/proposed/step",
            &loop_schema.name,
            &loop_schema.json_schema(),
        )
        .expect("same topic");
    assert_eq!(a, again, "channels are deduplicated by topic");
    let tf = log
        .channel("/tf", FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA)
        .expect("tf");
    let scene = log
        .channel("/arm", SCENE_UPDATE, scene_update_schema())
        .expect("scene");

    log.log(
        scene,
        0,
        &arm_scene_update(0, &[("hub", 0.05, 0.08), ("link1", 0.5, 0.01)]),
    )
    .expect("scene msg");
    for ch in [a, b] {
        for k in 0..100u64 {
            let t = k as f64 * 0.01;
            log.log_flat(
                ch,
                k * 10 * MS,
                &loop_schema,
                &[t, 1.0, 1.0 - (-t).exp(), 0.1],
            )
            .expect("loop msg");
        }
    }
    for k in 0..50u64 {
        let angle = k as f64 * 0.01;
        let q = [0.0, 0.0, (angle / 2.0).sin(), (angle / 2.0).cos()];
        let msg = frame_transforms(
            k * 20 * MS,
            &[
                ("world", "hub", [0.0; 3], q),
                ("hub", "link1", [0.0; 3], [0.0, 0.0, 0.0, 1.0]),
            ],
        );
        log.log(tf, k * 20 * MS, &msg).expect("tf msg");
    }
    log.metadata(
        "scene",
        BTreeMap::from([("name".to_string(), "example".to_string())]),
    )
    .expect("metadata");
    log.attach("scene.toml", "application/toml", b"[sim]\ndt_s = 0.001\n")
        .expect("attach");
    let tmp = log.temp_path().to_path_buf();
    assert!(tmp.exists(), "written to the temporary path");
    assert_eq!(tmp.parent(), path.parent(), "beside the final path");
    assert!(!path.exists(), "nothing at the final path before finish()");
    let finished = log.finish().expect("finish");
    assert!(!tmp.exists());
    finished
}

#[test]
fn finished_log_reads_back_in_time_order() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("example.mcap");
    let finished = write_example(&path);
    assert_eq!(finished.message_count, 1 + 200 + 50);
    assert_eq!(finished.channel_count, 4);
    let bytes = std::fs::read(&path).expect("read");
    assert_eq!(finished.size_bytes, bytes.len() as u64);

    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has a summary");
    let stats = summary.stats.as_ref().expect("stats");
    assert_eq!(stats.message_count, 251);
    assert_eq!(stats.channel_count, 4);
    assert_eq!(stats.schema_count, 3);
    assert_eq!(stats.metadata_count, 1);
    assert_eq!(stats.attachment_count, 1);
    assert!(stats.chunk_count >= 1);
    let mut topics: Vec<(String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_ref().expect("schema");
            assert_eq!(schema.encoding, "jsonschema");
            assert_eq!(c.message_encoding, "json");
            (
                c.topic.clone(),
                schema.name.clone(),
                format!("{}", stats.channel_message_counts[&c.id]),
            )
        })
        .collect();
    topics.sort();
    assert_eq!(
        topics,
        vec![
            ("/arm".into(), "foxglove.SceneUpdate".into(), "1".into()),
            (
                "/loop/baseline/step".into(),
                "flexarm.LoopSignals".into(),
                "100".into()
            ),
            (
                "/loop/proposed/step".into(),
                "flexarm.LoopSignals".into(),
                "100".into()
            ),
            ("/tf".into(), "foxglove.FrameTransforms".into(), "50".into()),
        ]
    );
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression.is_empty()) // the default: chunks stored
    );

    // File order is non-decreasing in log time, even though the runs were logged one after
    // the other; every message is JSON without nulls.
    let mut last = 0u64;
    let mut count = 0usize;
    for message in mcap::MessageStream::new(&bytes).expect("stream") {
        let message = message.expect("message");
        assert!(message.log_time >= last, "log time decreased");
        assert_eq!(message.publish_time, message.log_time);
        last = message.log_time;
        let value: serde_json::Value = serde_json::from_slice(&message.data).expect("json");
        assert!(!value.to_string().contains("null"));
        count += 1;
    }
    assert_eq!(count, 251);
    assert_eq!(last, 99 * 10 * MS);

    let meta_index = &summary.metadata_indexes[0];
    let meta = mcap::read::metadata(&bytes, meta_index).expect("metadata");
    assert_eq!(meta.name, "scene");
    assert_eq!(meta.metadata["name"], "example");
    let att = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).expect("attachment");
    assert_eq!(att.name, "scene.toml");
    assert_eq!(att.media_type, "application/toml");
    assert_eq!(&att.data[..], b"[sim]\ndt_s = 0.001\n");
}

#[test]
fn nan_and_infinity_are_refused_with_the_field_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("nan.mcap");
    let mut log = McapLog::create(&path).expect("create");
    let schema = FlatSchema::new("flexarm.Loop", &["t", "y"]).expect("schema");
    let ch = log
        .channel("/loop", &schema.name, &schema.json_schema())
        .expect("channel");
    let err = log
        .log_flat(ch, 0, &schema, &[0.0, f64::NAN])
        .expect_err("NaN refused");
    assert!(
        matches!(&err, McapLogError::NonFinite { field, topic, .. } if field == "y" && topic == "/loop"),
        "{err}"
    );
    #[derive(serde::Serialize)]
    struct Inner {
        x: f64,
    }
    #[derive(serde::Serialize)]
    struct Msg {
        inner: Vec<Inner>,
    }
    let err = log
        .log(
            ch,
            0,
            &Msg {
                inner: vec![Inner { x: 1.0 }, Inner { x: f64::INFINITY }],
            },
        )
        .expect_err("inf refused");
    assert!(err.to_string().contains("`inner[1].x`"), "{err}");
    let tf = log
        .channel("/tf", FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA)
        .expect("tf");
    let err = log
        .log(
            tf,
            0,
            &frame_transforms(0, &[("a", "b", [f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])]),
        )
        .expect_err("NaN pose refused");
    assert!(err.to_string().contains("translation.x"), "{err}");
    let finished = log.finish().expect("finish");
    assert_eq!(
        finished.message_count, 0,
        "refused messages are not written"
    );
}

#[test]
fn unfinished_log_leaves_no_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("dropped.mcap");
    let tmp;
    {
        let mut log = McapLog::create(&path).expect("create");
        let schema = FlatSchema::new("flexarm.Loop", &["t"]).expect("schema");
        let ch = log
            .channel("/loop", &schema.name, &schema.json_schema())
            .expect("channel");
        for k in 0..1000 {
            log.log_flat(ch, k, &schema, &[k as f64]).expect("log");
        }
        log.flush_until(500).expect("flush");
        tmp = log.temp_path().to_path_buf();
        assert!(tmp.exists());
        // dropped here, e.g. because the run failed
    }
    assert!(!path.exists(), "no file at the final path");
    assert!(!tmp.exists(), "temporary file removed");
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
}

#[test]
fn finish_error_leaves_no_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    // The final path is an existing non-empty directory: the rename must fail.
    let path = dir.path().join("occupied.mcap");
    std::fs::create_dir(&path).expect("mkdir");
    std::fs::write(path.join("keep"), b"x").expect("write");
    let log = McapLog::create(&path).expect("create");
    let tmp = log.temp_path().to_path_buf();
    let err = log.finish().expect_err("rename onto a directory fails");
    assert!(matches!(err, McapLogError::Io { .. }), "{err}");
    assert!(!tmp.exists(), "temporary file removed");
    assert!(path.is_dir(), "the final path is untouched");
}

#[test]
fn create_in_a_missing_folder_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let err = McapLog::create(dir.path().join("no/such/dir/a.mcap")).expect_err("missing dir");
    assert!(
        err.to_string().contains("cannot create the temporary file"),
        "{err}"
    );
}

#[test]
fn messages_before_a_flushed_time_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("order.mcap");
    let mut log = McapLog::create(&path).expect("create");
    let schema = FlatSchema::new("flexarm.Loop", &["t"]).expect("schema");
    let ch = log
        .channel("/loop", &schema.name, &schema.json_schema())
        .expect("channel");
    log.log_flat(ch, 30, &schema, &[3.0]).expect("log");
    log.log_flat(ch, 10, &schema, &[1.0])
        .expect("earlier but not flushed yet: buffered");
    log.flush_until(20).expect("flush");
    assert_eq!(log.buffered_bytes(), r#"{"t":3.0}"#.len());
    let err = log
        .log_flat(ch, 19, &schema, &[1.9])
        .expect_err("before the flushed time");
    assert!(
        matches!(
            err,
            McapLogError::OutOfOrder {
                time_ns: 19,
                flushed_ns: 20,
                ..
            }
        ),
        "{err}"
    );
    log.log_flat(ch, 20, &schema, &[2.0])
        .expect("at the flushed time is fine");
    let other = FlatSchema::new("flexarm.Other", &["z"]).expect("schema");
    let err = log
        .channel("/loop", &other.name, &other.json_schema())
        .expect_err("conflict");
    assert!(matches!(err, McapLogError::Conflict { .. }), "{err}");
    let err = log
        .channel("/x", "bad", "{not json")
        .expect_err("bad schema");
    assert!(matches!(err, McapLogError::Json { .. }), "{err}");
    log.finish().expect("finish");
    let bytes = std::fs::read(&path).expect("read");
    let times: Vec<u64> = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| m.expect("message").log_time)
        .collect();
    assert_eq!(times, vec![10, 20, 30]);
}
