//! The MCAP log of a scene run: what goes into it, and how it is streamed. The writer is
//! [`writer`], the streaming machinery [`sink`] (the [`LogSink`] trait) and [`stream`] (the
//! producers' bounded channels and the log-time merge), the producers [`producer`], the
//! encodings [`encode`], the Foxglove schemas and messages [`foxglove`].
//!
//! ```text
//! /identification                     flexarm.IdentificationSample {t, torque_nm, rate_rad_s}, every sample
//! /loop/<controller>/<case>           flexarm.LoopSignals.<Kind> {t, r, r_filtered, y, u, d, e, c_<internal>…}
//!                                     at [log] signal_rate_hz (default 200 Hz)
//! /arm/<controller>/<case>/tf         foxglove.FrameTransforms: the chain world → <run>/hub → <run>/segment1 → …
//!                                     → <run>/tip, each relative to its parent, at [log] pose_rate_hz (50 Hz)
//! /arm/<controller>/<case>/links      foxglove.SceneUpdate (t = 0): the hub and links, each on its own frame
//! metadata  scene, nominal_model, identified_model, identification (the table of
//!           `identify --json`), design/<name>, metrics/<controller>/<case>,
//!           expectations
//! attachment  the scene file (application/toml)
//! ```
//! Every run starts at `t = 0` on its own topics, so the runs overlay on one time axis.
//!
//! ## Streaming
//! `flexarm run` passes a [`McapLog`] (or a [`Tee`] of it and other sinks) to
//! [`crate::pipeline::run_scene`] through `RunOptions::log`: each run encodes its messages in
//! its own thread and sends them through a bounded channel; one merge writes them in log-time
//! order ([`stream`]), so memory does not grow with the duration and the writing overlaps the
//! simulation. [`finish`] then writes the metadata and the attachment and renames the file.
//! [`write()`] does the same from a finished [`SceneRun`] (replaying its stored samples).
//!
//! ## Performance
//! Medians of 7 whole-process runs (3 for 600 s) with `/usr/bin/time` on the shared 2-core
//! machine (load 6–10 from other builds, so CPU seconds `user + sys` are the comparable
//! figure; wall times are noisy), `flexarm run` of `scenes/paper.toml` on the linear backend,
//! every row from the same build and session, `--no-log` the same-session baseline:
//!
//! | run (linear backend)                   | wall (s) | CPU (s) | peak RSS (MB) | file (MB) |
//! |----------------------------------------|---------:|--------:|--------------:|----------:|
//! | 60 s, `--no-log` (full traces kept)    | 0.23     | 0.08    | 48.6          | —         |
//! | 60 s, JSON, streamed                   | 0.41     | 0.28    | 32.3          | 11.1      |
//! | 60 s, protobuf, streamed               | 0.33     | 0.17    | 30.2          | 10.3      |
//! | 600 s, JSON, streamed                  | 2.24     | 1.58    | 32.4          | 67.7      |
//! | 600 s, `--no-log` (full traces kept)   | 1.64     | 0.72    | 367.6         | —         |
//!
//! **Idle machine** (the lead, load < 0.6, this code, medians of 2 × 7 whole-process runs):
//! `--no-log` 0.07–0.08 s wall, JSON 0.20–0.23 s (+0.13–0.15 s), protobuf 0.15–0.16 s
//! (+0.08 s). The same command before this writer, idle, the same day: JSON 0.36–0.44 s,
//! protobuf 0.24–0.29 s, `--no-log` 0.07 s.
//!
//! The writer ([`writer`], its `file` module) serialises each chunk's records into one buffer
//! and compresses whole chunks (zstd level 1, one call each, reused context) in a thread of its
//! own; the producers encode straight into reused batch buffers. Against the previous writer
//! (the `mcap` crate's, which wrote every record field by field through a streaming zstd
//! encoder on the merge thread), measured earlier in the same session: JSON 0.33–0.40 →
//! 0.24–0.28 s CPU, protobuf 0.25–0.30 → 0.16–0.17 s; the 600 s JSON run 2.30 → 1.58 s; the
//! files keep their size (11.12 and 10.33 MB, as before) and are bit-identical run to run.
//!
//! **What bounds it.** The 60 s log is 46.5 MB of uncompressed chunk records in JSON (27.8 MB
//! in protobuf), and zstd level 1 compresses them at ~400 MB/s on this machine: ~0.11 s
//! (~0.07 s) of CPU for compression alone, more than the whole `--no-log` run (0.08 s CPU).
//! On two cores the log therefore adds well over the 25 % of issue 13 whatever the overlap
//! (measured: +0.09 s CPU protobuf, +0.20 s JSON); `zstd --fast=3` is only ~1.3× faster and
//! 1.5× larger, no compression writes 30–49 MB. Meeting 25 % needs far fewer bytes per
//! sample (lower `[log]` rates, or a columnar encoding Foxglove does not plot), not a faster
//! writer.
//!
//! Before streaming (the lead's measurement of the previous writer, which kept every
//! message until the end): 115 MB peak RSS with the log against 48 MB without for the 60 s
//! scene, and 5.4 GB for a 1e5 s scene; the RSS of a streamed run does not grow with the
//! duration (the runs keep [`crate::pipeline::STREAMED_TRACE_SAMPLES`] samples each,
//! the metrics are folded sample by sample).
//!
//! **Encoding.** Protobuf (one `double` per field, 9 bytes, with the schema as an embedded
//! `FileDescriptorSet`, which Foxglove decodes natively) against JSON (ryu-formatted
//! numbers, ~24 bytes each): 7 % smaller files (10.3 against 11.1 MB for 60 s: zstd shrinks the JSON text well) and 0.11 s less CPU (0.17 against 0.28 s); writing the log adds 1.1× (protobuf) to 2.5× (JSON) the CPU of the linear run without it. What a protobuf log costs its users: `jq`
//! and `json.loads` no longer read the loop signals; Python needs `mcap-protobuf-support`
//! (`mcap_protobuf.decoder.DecoderFactory`), which decodes with the embedded descriptor (as
//! `.ci/check_mcap.py` does). JSON therefore stays the default; `[log] encoding =
//! "protobuf"` (or `--log-encoding protobuf`) is there for long or high-rate logs. The
//! Foxglove messages (`FrameTransforms`, `SceneUpdate`) are JSON in both, validated against
//! the official schemas. Compression is zstd level 1: on these logs it was both faster than
//! the default level 3 and no larger (JSON: 8.79 MB of chunks at level 1 against 9.86 MB at
//! level 3, 153 ms against 192 ms of compression CPU; lz4 is faster, 87 ms, but 16.9 MB).

pub mod encode;
pub mod flat;
pub mod foxglove;
pub mod producer;
pub mod sink;
pub mod stream;
pub mod writer;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use serde_json::Value;

pub use encode::{FlatEncoder, SignalEncoding};
pub use flat::{FlatRecordError, FlatSchema};
pub use foxglove::{
    FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA, FramePose, LinkShape, SCENE_UPDATE,
    arm_scene_update, frame_transforms, frame_transforms_descriptor, frame_transforms_json,
    frame_transforms_json_into, frame_transforms_protobuf_into, scene_update_schema, timestamp,
};
pub use producer::{
    DEFAULT_POSE_RATE_HZ, DEFAULT_SIGNAL_RATE_HZ, LogSettings, RUN_SPACING_M, RunInfo, RunLogger,
    chain_transforms, log_identification, run_frames,
};
pub use sink::{ChannelSpec, LogSink, MemorySink, SinkChannel, Tee};
pub use stream::{MergeStats, SourceReader, SourceWriter, merge, source};
pub use writer::{
    ChannelId, FinishedLog, LogCompression, MESSAGE_ENCODING, McapLog, McapLogError,
    SCHEMA_ENCODING, clean_stale_temps, interrupted_path, temp_path_for,
};

use flexarm_control::sim::Sample;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use crate::design::{ControllerDesign, DesignKind};
use crate::pipeline::{
    IdentOutcome, RunResult, SceneRun, design_json, expectation_json, model_json, run_json,
};
use crate::plan::{LoadedScene, ScenePlan};

/// JSON schema of the `/expectations` message (one at the end of the log).
pub const EXPECTATIONS_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"flexarm.Expectations","type":"object","properties":{"interrupted":{"type":"boolean"},"expectations":{"type":"array","items":{"type":"object","description":"one checked expectation: name, ok, value, limit","properties":{"name":{"type":"string"},"ok":{"type":"boolean"}},"required":["name","ok"]}}},"required":["interrupted","expectations"]}"#;

/// Default rate at which the loop signals are logged (Hz); the plan's
/// [`LogSettings::signal_rate_hz`] decides.
pub const LOOP_RATE_HZ: f64 = DEFAULT_SIGNAL_RATE_HZ;

/// Flattens a JSON value into `prefix.key` → string (numbers as JSON text).
fn flatten(prefix: &str, v: &Value, out: &mut BTreeMap<String, String>) {
    match v {
        Value::Object(map) => {
            for (k, item) in map {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, item, out);
            }
        }
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                flatten(&format!("{prefix}[{i}]"), item, out);
            }
        }
        Value::String(s) => {
            out.insert(prefix.to_string(), s.clone());
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

fn flat(v: &Value) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    flatten("", v, &mut out);
    out
}

fn iso(p: &[f64; 7]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::new_unchecked(Quaternion::new(p[6], p[3], p[4], p[5])),
    )
}

/// Replays one finished run's stored samples and poses into its source.
fn replay_run(out: SourceWriter, run: &RunResult, kind: &str, index: usize, plan: &ScenePlan) {
    let info = RunInfo {
        controller: &run.controller,
        case: &run.case,
        kind,
        signal_names: &run.sim.signal_names,
        index,
    };
    let mut log = match RunLogger::new(out, &info, &plan.plant, &plan.log) {
        Ok(l) => l,
        Err(_) => return,
    };
    let sim = &run.sim;
    let mut scratch = vec![0.0; sim.signals.len()];
    let mut poses = run.poses.iter().peekable();
    for k in 0..sim.t_s.len() {
        let t = sim.t_s[k];
        for (v, s) in scratch.iter_mut().zip(&sim.signals) {
            *v = s[k];
        }
        log.sample(&Sample {
            k,
            t_s: t,
            r: sim.r[k],
            y: sim.y[k],
            u: sim.u[k],
            d: sim.d[k],
            signals: &scratch,
        });
        while let Some((tp, pose)) = poses.next_if(|(tp, _)| *tp <= t + 1e-12) {
            let world: Vec<Isometry3<f64>> = pose.iter().map(iso).collect();
            log.pose(*tp, &world);
        }
    }
    log.finish();
}

/// Writes the log of a finished `report` to `path` (through a temporary file renamed at the
/// end), replaying its stored samples through the same producers and merge as the streaming
/// path (so the file is the same as the one `flexarm run` streams).
///
/// An interrupted run (or a `stop` raised while the log is written: the remaining runs are
/// then left out) goes to [`interrupted_path`]`(path)` instead, so a complete log at `path`
/// is never replaced by a partial one; [`FinishedLog::path`] says where it went.
///
/// # Errors
/// Any MCAP or I/O failure; the temporary file is then removed and nothing is left at `path`.
pub fn write(
    path: &Path,
    loaded: &LoadedScene,
    report: &SceneRun,
    stop: Option<&AtomicBool>,
) -> Result<FinishedLog, McapLogError> {
    let mut log = McapLog::create_with(path, loaded.plan.log.compression)?;
    replay(
        &loaded.plan,
        &report.ident,
        &report.designs,
        &report.runs,
        &mut log,
        stop,
    )?;
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    // The runs left out by a stop make the log partial.
    let partial = !report.runs.is_empty() && stopped();
    finish_inner(log, path, loaded, report, stop, partial)
}

/// Replays finished runs (their stored samples and poses) and the identification record
/// into `sink` through the producers and the merge of the streaming path. A raised `stop`
/// leaves out the runs not started yet.
///
/// # Errors
/// What the merge or the sink reports.
pub fn replay(
    plan: &ScenePlan,
    ident: &IdentOutcome,
    designs: &[ControllerDesign],
    runs: &[RunResult],
    sink: &mut dyn LogSink,
    stop: Option<&AtomicBool>,
) -> Result<MergeStats, McapLogError> {
    let encoding = plan.log.encoding;
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    std::thread::scope(|s| {
        let mut readers = Vec::new();
        if let Some(rec) = &ident.record {
            let (w, r) = source();
            readers.push(r);
            s.spawn(move || log_identification(w, rec, encoding));
        }
        for (index, run) in runs.iter().enumerate() {
            if stopped() {
                break;
            }
            let (w, r) = source();
            readers.push(r);
            let kind =
                designs
                    .iter()
                    .find(|d| d.name == run.controller)
                    .map_or("Controller", |d| match d.kind {
                        DesignKind::Proposed(_) => "Proposed",
                        DesignKind::Baseline(_) => "Baseline",
                        DesignKind::Pid(_) => "Pid",
                        DesignKind::ContinuousLti(_) | DesignKind::DiscreteLti(_) => "Lti",
                        DesignKind::External(_) => "External",
                    });
            s.spawn(move || replay_run(w, run, kind, index, plan));
        }
        merge(readers, sink)
    })
}

/// Finishes a log that was streamed during [`crate::pipeline::run_scene`] (through
/// `RunOptions::log`): the metadata and the attachment ([`write_records`]), then the summary
/// and the rename to `path`, or to [`interrupted_path`]`(path)` when the run was interrupted
/// (or `stop` is raised now).
///
/// # Errors
/// Any MCAP or I/O failure; the temporary file is then removed and nothing is left at `path`.
pub fn finish(
    log: McapLog,
    path: &Path,
    loaded: &LoadedScene,
    report: &SceneRun,
    stop: Option<&AtomicBool>,
) -> Result<FinishedLog, McapLogError> {
    finish_inner(log, path, loaded, report, stop, false)
}

fn finish_inner(
    mut log: McapLog,
    path: &Path,
    loaded: &LoadedScene,
    report: &SceneRun,
    stop: Option<&AtomicBool>,
    partial: bool,
) -> Result<FinishedLog, McapLogError> {
    // Decided once: a stop raised from here on only ends the command (the runs are all in).
    let interrupted =
        report.interrupted || partial || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let (next, end_ns) = (log.next_sink_channel(), log.last_time_ns());
    write_records(&mut log, next, end_ns, loaded, report, interrupted)?;
    log.set_final_path(if interrupted {
        interrupted_path(path)
    } else {
        path.to_path_buf()
    });
    log.finish()
}

/// Writes what follows the streamed messages into `sink` (a live sink gets it too): the
/// expectations as one message on `/expectations` (channel `next`, at `end_ns`, the last
/// log time written, so the time order holds), the metadata records and the scene file
/// attachment.
///
/// # Errors
/// What the sink reports.
pub fn write_records(
    sink: &mut dyn LogSink,
    next: SinkChannel,
    end_ns: u64,
    loaded: &LoadedScene,
    report: &SceneRun,
    interrupted: bool,
) -> Result<(), McapLogError> {
    sink.add_channel(
        next,
        &ChannelSpec::json("/expectations", "flexarm.Expectations", EXPECTATIONS_SCHEMA),
    )?;
    // JSON null (a metric that does not exist) is left out: logs never hold null.
    let items: Vec<serde_json::Value> = report
        .expectations
        .iter()
        .map(|e| match expectation_json(e) {
            serde_json::Value::Object(mut m) => {
                m.retain(|_, v| !v.is_null());
                serde_json::Value::Object(m)
            }
            other => other,
        })
        .collect();
    let msg = serde_json::json!({ "interrupted": interrupted, "expectations": items });
    let data = serde_json::to_vec(&msg).map_err(|e| McapLogError::Json {
        what: "cannot serialise the expectations".into(),
        cause: e,
    })?;
    sink.message(next, end_ns, &data)?;
    let plan = &loaded.plan;
    let scene_path = loaded.path.as_path();
    let dt = plan.sim.dt_s;
    // Metadata and the scene file.
    let mut scene_meta = BTreeMap::new();
    scene_meta.insert("path".into(), scene_path.display().to_string());
    if let Some(d) = &plan.description {
        scene_meta.insert("description".into(), d.clone());
    }
    scene_meta.insert("backend".into(), report.backend.as_str().to_string());
    scene_meta.insert("dt_s".into(), dt.to_string());
    scene_meta.insert("seed".into(), plan.sim.seed.to_string());
    scene_meta.insert("interrupted".into(), interrupted.to_string());
    scene_meta.insert(
        "log.signal_rate_hz".into(),
        plan.log.signal_rate_hz.to_string(),
    );
    scene_meta.insert("log.pose_rate_hz".into(), plan.log.pose_rate_hz.to_string());
    scene_meta.insert(
        "log.encoding".into(),
        plan.log.encoding.as_str().to_string(),
    );
    sink.metadata("scene", &scene_meta)?;
    sink.metadata("nominal_model", &flat(&model_json(&report.ident.nominal)))?;
    if let Some(id) = &report.ident.identified {
        let mut m = flat(&model_json(&id.model));
        m.insert(
            "quality.rms_rel_error".into(),
            id.quality.rms_rel_error.to_string(),
        );
        m.insert(
            "quality.max_rel_error".into(),
            id.quality.max_rel_error.to_string(),
        );
        sink.metadata("identified_model", &m)?;
    }
    // The identification table (simulated arm, reference, σ, err/σ per parameter; every
    // mode; the order tried; the design modes), as `run --json`'s `identification`.
    sink.metadata(
        "identification",
        &flat(&crate::pipeline::identification_json(&report.ident)),
    )?;
    for d in &report.designs {
        sink.metadata(&format!("design/{}", d.name), &flat(&design_json(d)))?;
    }
    for r in &report.runs {
        sink.metadata(
            &format!("metrics/{}/{}", r.controller, r.case),
            &flat(&run_json(r)),
        )?;
    }
    let mut ex = BTreeMap::new();
    for (i, e) in report.expectations.iter().enumerate() {
        ex.insert(format!("{i:03}"), expectation_json(e).to_string());
    }
    sink.metadata("expectations", &ex)?;
    let name = scene_path
        .file_name()
        .map_or_else(|| "scene.toml".into(), |n| n.to_string_lossy().into_owned());
    sink.attachment(&name, "application/toml", loaded.text.as_bytes())?;
    Ok(())
}
