//! The MCAP log of a scene run: what goes into it. The writer is [`writer`], the Foxglove
//! schemas and messages are [`foxglove`].
//!
//! ```text
//! /identification                     flexarm.IdentificationSample {t, torque_nm, rate_rad_s}, every sample
//! /loop/<controller>/<case>           flexarm.LoopSignals.<Kind> {t, r, r_filtered, y, u, d, e, c_<internal>…}
//!                                     at LOOP_RATE_HZ
//! /arm/<controller>/<case>/tf         foxglove.FrameTransforms  world → <controller>/<case>/{hub, segment<i>}
//!                                     at POSE_RATE_HZ (each run's arm offset along y)
//! /arm/<controller>/<case>/links      foxglove.SceneUpdate (t = 0): the hub and links, frame-locked
//! metadata  scene, nominal_model, identified_model, design/<name>, metrics/<controller>/<case>,
//!           expectations
//! attachment  the scene file (application/toml)
//! ```
//! Every run starts at `t = 0` on its own topics, so the runs overlay on one time axis.

pub mod flat;
pub mod foxglove;
pub mod writer;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use serde_json::Value;

pub use flat::{FlatRecordError, FlatSchema};
pub use foxglove::{
    FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA, FramePose, LinkShape, SCENE_UPDATE,
    arm_scene_update, frame_transforms, scene_update_schema, timestamp,
};
pub use writer::{
    ChannelId, FinishedLog, MESSAGE_ENCODING, McapLog, McapLogError, SCHEMA_ENCODING,
    clean_stale_temps, interrupted_path, temp_path_for,
};

use crate::design::DesignKind;
use crate::pipeline::{RunResult, SceneRun, design_json, expectation_json, model_json, run_json};
use crate::plan::LoadedScene;

/// Rate at which the loop signals are logged (Hz); the simulation runs at `1/dt`.
pub const LOOP_RATE_HZ: f64 = 200.0;

/// Distance between the arms of consecutive runs in the 3D view (m).
const RUN_SPACING_M: f64 = 1.0;

fn ns(t_s: f64) -> u64 {
    (t_s * 1e9).round().max(0.0) as u64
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

/// The frame ids of one run's bodies: hub, then one per segment.
fn frames(run: &RunResult, bodies: usize) -> Vec<String> {
    (0..bodies)
        .map(|i| {
            if i == 0 {
                format!("{}/{}/hub", run.controller, run.case)
            } else {
                format!("{}/{}/segment{i}", run.controller, run.case)
            }
        })
        .collect()
}

/// Writes the log of `report` to `path` (through a temporary file renamed by `finish()`).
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
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let mut interrupted = report.interrupted;
    let target = if interrupted {
        interrupted_path(path)
    } else {
        path.to_path_buf()
    };
    let mut log = McapLog::create(&target)?;
    let plan = &loaded.plan;
    let params = &plan.plant;
    let scene_path = loaded.path.as_path();
    let dt = plan.sim.dt_s;

    // The identification experiment.
    if let Some(rec) = &report.ident.record {
        let schema = FlatSchema::new(
            "flexarm.IdentificationSample",
            &["t", "torque_nm", "rate_rad_s"],
        )?
        .with_descriptions(&[
            "time (s)",
            "excitation torque command (N·m)",
            "measured hub rate (rad/s)",
        ])?;
        let ch = log.channel("/identification", &schema.name, &schema.json_schema())?;
        for (k, (u, y)) in rec.torque_nm.iter().zip(&rec.rate_rad_s).enumerate() {
            let t = k as f64 * rec.dt_s;
            log.log_flat(ch, ns(t), &schema, &[t, *u, *y])?;
        }
    }

    // The loop signals and poses of every run.
    let stride = ((1.0 / (LOOP_RATE_HZ * dt)).round() as usize).max(1);
    let tf_schema = FRAME_TRANSFORMS_SCHEMA;
    let su_schema = scene_update_schema();
    for (index, run) in report.runs.iter().enumerate() {
        if stopped() {
            interrupted = true;
            break;
        }
        let kind = report
            .designs
            .iter()
            .find(|d| d.name == run.controller)
            .map_or("Controller", |d| match d.kind {
                DesignKind::Proposed(_) => "Proposed",
                DesignKind::Baseline(_) => "Baseline",
                DesignKind::Pid(_) => "Pid",
                DesignKind::ContinuousLti(_) | DesignKind::DiscreteLti(_) => "Lti",
                DesignKind::External(_) => "External",
            });
        let internal: Vec<String> = run
            .sim
            .signal_names
            .iter()
            .map(|n| format!("c_{n}"))
            .collect();
        let mut fields: Vec<&str> = vec!["t", "r", "r_filtered", "y", "u", "d", "e"];
        fields.extend(internal.iter().map(String::as_str));
        let schema = FlatSchema::new(&format!("flexarm.LoopSignals.{kind}"), &fields)?;
        let topic = format!("/loop/{}/{}", run.controller, run.case);
        let ch = log.channel(&topic, &schema.name, &schema.json_schema())?;
        let rf = run.r_filtered();
        let mut values = vec![0.0; fields.len()];
        let sim = &run.sim;
        for k in (0..sim.t_s.len()).step_by(stride) {
            values[0] = sim.t_s[k];
            values[1] = sim.r[k];
            values[2] = rf[k];
            values[3] = sim.y[k];
            values[4] = sim.u[k];
            values[5] = sim.d[k];
            values[6] = rf[k] - sim.y[k];
            for (v, s) in values[7..].iter_mut().zip(&sim.signals) {
                *v = s[k];
            }
            log.log_flat(ch, ns(sim.t_s[k]), &schema, &values)?;
        }

        let bodies = run.poses.first().map_or(0, |(_, p)| p.len());
        if bodies == 0 {
            continue;
        }
        let ids = frames(run, bodies);
        let offset_y = RUN_SPACING_M * index as f64;
        let tf_ch = log.channel(
            &format!("/arm/{}/{}/tf", run.controller, run.case),
            FRAME_TRANSFORMS,
            tf_schema,
        )?;
        for (t, pose) in &run.poses {
            let poses: Vec<FramePose<'_>> = ids
                .iter()
                .zip(pose)
                .map(|(id, p)| {
                    (
                        "world",
                        id.as_str(),
                        [p[0], p[1] + offset_y, p[2]],
                        [p[3], p[4], p[5], p[6]],
                    )
                })
                .collect();
            log.log(tf_ch, ns(*t), &frame_transforms(ns(*t), &poses))?;
        }
        let links: Vec<LinkShape<'_>> = ids
            .iter()
            .enumerate()
            .map(|(i, id)| {
                if i == 0 {
                    (id.as_str(), 0.04, 0.05)
                } else {
                    let len = params.arm.segments.get(i - 1).map_or(0.1, |s| s.length_m);
                    (id.as_str(), len, 0.01)
                }
            })
            .collect();
        let su_ch = log.channel(
            &format!("/arm/{}/{}/links", run.controller, run.case),
            SCENE_UPDATE,
            su_schema,
        )?;
        log.log(su_ch, 0, &arm_scene_update(0, &links))?;
    }

    // Metadata and the scene file.
    let mut scene_meta = BTreeMap::new();
    scene_meta.insert("path".into(), scene_path.display().to_string());
    if let Some(d) = &plan.description {
        scene_meta.insert("description".into(), d.clone());
    }
    scene_meta.insert("backend".into(), report.backend.as_str().to_string());
    scene_meta.insert("dt_s".into(), dt.to_string());
    scene_meta.insert("seed".into(), plan.sim.seed.to_string());
    // Decided once: a stop raised from here on only ends the command (the runs are all in).
    interrupted |= stopped();
    scene_meta.insert("interrupted".into(), interrupted.to_string());
    log.metadata("scene", scene_meta)?;
    log.metadata("nominal_model", flat(&model_json(&report.ident.nominal)))?;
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
        log.metadata("identified_model", m)?;
    }
    for d in &report.designs {
        log.metadata(&format!("design/{}", d.name), flat(&design_json(d)))?;
    }
    for r in &report.runs {
        log.metadata(
            &format!("metrics/{}/{}", r.controller, r.case),
            flat(&run_json(r)),
        )?;
    }
    let mut ex = BTreeMap::new();
    for (i, e) in report.expectations.iter().enumerate() {
        ex.insert(format!("{i:03}"), expectation_json(e).to_string());
    }
    log.metadata("expectations", ex)?;
    let name = scene_path
        .file_name()
        .map_or_else(|| "scene.toml".into(), |n| n.to_string_lossy().into_owned());
    log.attach(&name, "application/toml", loaded.text.as_bytes())?;
    if interrupted {
        log.set_final_path(interrupted_path(path));
    }
    log.finish()
}
