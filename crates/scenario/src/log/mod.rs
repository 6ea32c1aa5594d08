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
//! /expectations                       JSON, one message at the end: every expectation and its result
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
//! The encoding (`[log] encoding`, `--log-encoding`) applies to the identification samples,
//! the loop signals and the poses: `protobuf` (the default) or `json`. The SceneUpdate, the
//! expectations, the metadata and the attachment are JSON / TOML in both. The chunks are
//! stored as they are (`[log] compression = "none"`, the default) or zstd-compressed
//! (`"zstd"`, `--log-compression zstd`).
//!
//! ## Performance
//! Whole-process wall times of `flexarm run` on the linear backend, `scenes/paper.toml`
//! (6 runs of 60 s at 1 kHz: 140,335 messages) and the same scene with `duration_s = 600`,
//! medians of 15 (60 s) and 5 (600 s) runs interleaved variant by variant
//! (`benches/peers/log_overhead.py`) on the idle 2-core machine. `--no-log` is the same-run
//! baseline: the simulation alone (it keeps every sample in memory, which at 600 s costs
//! more than streaming them to the log):
//!
//! | variant                      | 60 s (ms) | × no-log | file (MB) | 600 s (ms) | × no-log | file (MB) |
//! |------------------------------|----------:|---------:|----------:|-----------:|---------:|----------:|
//! | `--no-log`                   |      49.6 |     1.00 |         — |      270.0 |     1.00 |         — |
//! | protobuf, none (the default) |      56.7 |     1.14 |     24.28 |      244.6 |     0.91 |     208.6 |
//! | protobuf, zstd               |      78.4 |     1.58 |      9.84 |      358.7 |     1.33 |      57.8 |
//! | json, none                   |      78.2 |     1.58 |     48.85 |      403.5 |     1.49 |     429.6 |
//! | json, zstd (the old default) |     130.1 |     2.63 |     11.12 |      726.3 |     2.69 |      67.7 |
//!
//! Peak RSS (`/usr/bin/time -v`, defaults): 28.3 MB for 60 s, 29.7 MB for 600 s (1.05×); with
//! zstd 30.7 and 30.6 MB. The RSS of a streamed run does not grow with the duration (the runs
//! keep [`crate::pipeline::STREAMED_TRACE_SAMPLES`] samples each, the metrics are folded
//! sample by sample). Before streaming (the previous writer kept every message until the
//! end): 115 MB with the log against 48 MB without for 60 s, and 5.4 GB for a 1e5 s scene.
//!
//! **Where the time goes.** The figures of this paragraph and the next are one-off
//! measurements made while the writer was built (patched builds; no bench in the repository
//! reproduces them). With a sink that dropped every message, the streaming machinery
//! (encoding in the run threads, the bounded channels, the log-time merge) cost nothing
//! measurable (60 s: the same wall time as `--no-log`). What costs is the bytes: the 60 s log
//! holds 21.9 MB of chunk records in protobuf and 46.5 MB in JSON (ryu-formatted numbers, ~24
//! bytes each against 9, and repeated keys), and zstd level 1 compresses them at ~550 MB/s on
//! this machine: ~40 ms of CPU for the protobuf records, about as much as the whole linear
//! simulation, on a machine whose two cores the six runs already fill. Stored chunks cost a
//! CRC and a copy into the page cache. Measured before this layout (the same day, idle):
//! JSON poses in protobuf logs, JSON the default, zstd always, and an `fsync` before the
//! rename: 0.20–0.23 s (JSON) and 0.15–0.16 s (protobuf) against 0.07–0.08 s `--no-log`.
//! The pose messages were 13 of the 42 MB of JSON message bytes (three transforms of 720
//! bytes at 50 Hz per run); in protobuf they are 7.3 MB. There is no `fsync`: the rename
//! alone keeps a crash from leaving a partial file at the final path, and a seeded scene
//! re-creates a log bit for bit.
//!
//! The writer ([`writer`], its `file` module) serialises each chunk's records into one buffer
//! and compresses (or stores) whole chunks in a thread of its own, one zstd call per chunk
//! with a reused context; the producers encode straight into reused batch buffers. zstd level
//! 1 was both faster than the default level 3 and no larger on these logs (JSON: 8.79 MB of
//! chunks at level 1 against 9.86 MB at level 3, 153 ms against 192 ms of compression CPU);
//! negative ("fast") levels −1 … −7 were 1.3–1.8× faster and 1.02–1.3× larger, and lz4
//! (which MCAP readers also accept) was larger than level 1 at about the speed of level −3.
//!
//! **Encoding.** Protobuf (one `double` per field, with the schema as an embedded
//! `FileDescriptorSet`, which Foxglove decodes natively; the poses as the official
//! `foxglove.FrameTransforms` message, [`foxglove::frame_transforms_descriptor`]) against JSON:
//! 2.1× fewer bytes before compression, 1.4× (stored) to 1.7× (zstd) less wall time in the
//! table above, and the same numbers bit for bit (ryu
//! prints the shortest string that parses back to the same `f64`). What a protobuf log costs
//! its users: `jq` and `json.loads` no longer read the messages; Python needs
//! `mcap-protobuf-support` (`mcap_protobuf.decoder.DecoderFactory`, as `.ci/check_mcap.py`
//! uses), which decodes with the embedded descriptor. `--log-encoding json` is there for them.
//! **Compression.** Stored by default because the write is then cheap (in the table the
//! log adds 14 % to the 60 s linear run and nothing to the 600 s one; zstd adds 33–58 %);
//! zstd makes the files 2.5–3.6× (protobuf) or 4.4–6.3× (JSON) smaller, for logs that are
//! kept or sent.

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

pub use encode::FlatEncoder;
pub use flat::{FlatRecordError, FlatSchema};
pub use foxglove::{
    FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA, FramePose, LinkShape, SCENE_UPDATE,
    arm_scene_update, frame_transforms, frame_transforms_descriptor, frame_transforms_json,
    frame_transforms_json_into, frame_transforms_protobuf_into, scene_update_schema, timestamp,
};
pub use producer::{
    RUN_SPACING_M, RunInfo, RunLogger, chain_transforms, log_identification, run_frames,
};
pub use sink::{ChannelSpec, LogSink, MemorySink, SinkChannel, Tee};
pub use stream::{MergeStats, SourceReader, SourceWriter, merge, source};
pub use writer::{
    ChannelId, FinishedLog, MESSAGE_ENCODING, McapLog, McapLogError, SCHEMA_ENCODING,
    clean_stale_temps, interrupted_path, temp_path_for,
};

use flexarm_control::sim::Sample;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use crate::design::{ControllerDesign, DesignKind};
use crate::load::LoadedScene;
use crate::pipeline::{
    IdentOutcome, RunResult, SceneRun, design_json, expectation_json, model_json, run_json,
};
use crate::plan::{DEFAULT_SIGNAL_RATE_HZ, ScenePlan};

/// JSON schema of the `/expectations` message (one at the end of the log).
pub const EXPECTATIONS_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"flexarm.Expectations","type":"object","properties":{"interrupted":{"type":"boolean"},"expectations":{"type":"array","items":{"type":"object","description":"one checked expectation: name, ok, value, limit","properties":{"name":{"type":"string"},"ok":{"type":"boolean"}},"required":["name","ok"]}}},"required":["interrupted","expectations"]}"#;

/// Default rate at which the loop signals are logged (Hz); the plan's
/// [`LogSettings::signal_rate_hz`](crate::plan::LogSettings::signal_rate_hz) decides.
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
            // The log records the measurement; the true output is not kept in a trace.
            y_true: sim.y[k],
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
