//! The scenario's side of the MCAP log ([`flexarm_log`]): the adapter that implements the
//! pipeline's [`Observer`](crate::pipeline::Observer) on top of a [`LogSink`]
//! ([`LogObserver`]), the replay of finished runs (`flexarm report`, [`write()`]), and what
//! follows the streamed messages ([`finish`], [`write_records`]: the expectations, the
//! metadata, the scene file), with the conversion of the plan's [`LogSettings`] into the
//! log's own options.
//!
//! `flexarm run` passes a [`LogObserver`] over a [`McapLog`] (or a
//! [`Tee`](flexarm_log::Tee) of it and other sinks) to [`crate::pipeline::run_scene`]
//! through `RunOptions::log`: each run encodes its messages in its own thread and sends them
//! through a bounded channel; one merge writes them in log-time order, so memory does not
//! grow with the duration (the runs keep [`crate::pipeline::STREAMED_TRACE_SAMPLES`] samples
//! each, the metrics are folded sample by sample). [`finish`] then writes the metadata and
//! the attachment and renames the file. [`write()`] does the same from a finished
//! [`SceneRun`] (replaying its stored samples).

mod observer;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use flexarm_control::sim::Sample;
use flexarm_log::{
    ChannelSpec, Compression, EXPECTATIONS_SCHEMA, Encoding, FinishedLog, LogSink, McapLog,
    McapLogError, MergeStats, RunInfo, RunLogOptions, RunLogger, SinkChannel, SourceWriter,
    interrupted_path, log_identification, merge, source,
};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde_json::Value;

pub use observer::LogObserver;

use crate::design::ControllerDesign;
use crate::load::LoadedScene;
use crate::pipeline::{
    IdentOutcome, RunResult, SceneRun, design_json, expectation_json, model_json, run_json,
    run_kind,
};
use crate::plan::{LogSettings, ScenePlan};
use crate::scene::{LogCompression, SignalEncoding};

/// The log's encoding for the scene's `[log] encoding`.
#[must_use]
pub fn encoding(e: SignalEncoding) -> Encoding {
    match e {
        SignalEncoding::Json => Encoding::Json,
        SignalEncoding::Protobuf => Encoding::Protobuf,
    }
}

/// The log's compression for the scene's `[log] compression`.
#[must_use]
pub fn compression(c: LogCompression) -> Compression {
    match c {
        LogCompression::Zstd => Compression::Zstd,
        LogCompression::None => Compression::None,
    }
}

/// How a run of a plan with sample time `dt_s` is logged under `settings`.
#[must_use]
pub fn run_log_options(settings: &LogSettings, dt_s: f64) -> RunLogOptions {
    RunLogOptions {
        signal_stride: LogSettings::stride(settings.signal_rate_hz, dt_s),
        pose_stride: LogSettings::stride(settings.pose_rate_hz, dt_s),
        encoding: encoding(settings.encoding),
    }
}

/// Starts the MCAP log of `plan` at `path` (written to a temporary file until [`finish`]),
/// compressed as the plan's `[log] compression` says.
///
/// # Errors
/// What [`McapLog::create_with`] reports.
pub fn create(path: &Path, plan: &ScenePlan) -> Result<McapLog, McapLogError> {
    McapLog::create_with(path, compression(plan.log.compression))
}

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
    let options = run_log_options(&plan.log, plan.plant.sim.dt_s);
    let mut log = match RunLogger::new(out, &info, &plan.plant, &options) {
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
    let mut log = create(path, &loaded.plan)?;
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
    let encoding = encoding(plan.log.encoding);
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
            let kind = designs
                .iter()
                .find(|d| d.name == run.controller)
                .map_or("Controller", |d| run_kind(&d.kind));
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
