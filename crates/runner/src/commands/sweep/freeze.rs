//! `--freeze-controllers`: every controller is designed once, from the base scene, and held
//! fixed while the swept plant parameters vary.
//!
//! ```text
//! base tree ─ plan ─ identify (when the scene runs an experiment) ─ design_all
//!   └─ per controller: its design model (after the overrides) written back into the tree as
//!      model = "explicit" (gain_hat, delay_hat_s, motor_*, flexible_modes), the experiment
//!      switched off (no controller needs it any more)
//! frozen tree ─ each point: set the axes ─ run (the frozen model's design, on the point's arm)
//! ```
//!
//! The design from a fixed model is deterministic, so each point builds the identical
//! controller (milliseconds) and analyses it on its own plant. A frozen point is exactly
//! `flexarm run` of the base scene with those explicit controllers and the point's values.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use anyhow::{Result, anyhow, bail};
use flexarm_control::PlantModel;
use serde_json::{Map, Value};

use flexarm_scenario::pipeline::{self, design_json, model_json};

use super::SweepAxis;

/// The frozen designs: the tree every point starts from and the designs' JSON (per
/// controller name: `model` and `design`, as `run --json` prints them).
#[derive(Debug, Clone)]
pub struct Frozen {
    /// The base tree with every controller explicit and no experiment.
    pub tree: toml::Table,
    /// `{name: {"model": …, "design": …}}`.
    pub json: Value,
}

fn float(x: f64) -> toml::Value {
    toml::Value::Float(x)
}

/// Writes `model` into a `[[controller]]` table as an explicit model.
fn make_explicit(table: &mut toml::Table, model: &PlantModel) {
    table.insert("model".into(), toml::Value::String("explicit".into()));
    table.insert("gain_hat".into(), float(model.gain));
    table.insert("delay_hat_s".into(), float(model.delay_s));
    table.insert("motor_freq_rad_s".into(), float(model.motor.freq_rad_s));
    table.insert("motor_damping".into(), float(model.motor.damping));
    let modes: Vec<toml::Value> = model
        .modes
        .iter()
        .map(|m| {
            let mut t = toml::Table::new();
            t.insert("antiresonance_rad_s".into(), float(m.antiresonance_rad_s));
            t.insert(
                "antiresonance_damping".into(),
                float(m.antiresonance_damping),
            );
            t.insert("resonance_rad_s".into(), float(m.resonance_rad_s));
            t.insert("resonance_damping".into(), float(m.resonance_damping));
            toml::Value::Table(t)
        })
        .collect();
    table.insert("flexible_modes".into(), toml::Value::Array(modes));
}

/// Refuses axes that a frozen study cannot vary: the identification settings (the
/// experiment ran once, on the base scene).
///
/// # Errors
/// An `identification.*` axis, named.
pub fn check_axes(axes: &[SweepAxis]) -> Result<()> {
    for a in axes {
        if a.path == "identification" || a.path.starts_with("identification.") {
            bail!(
                "--vary {} with --freeze-controllers: the controllers are designed once from the \
                 base scene's identification, so this axis would change nothing; sweep it \
                 without --freeze-controllers",
                a.path
            );
        }
    }
    Ok(())
}

/// Designs every controller of the base tree once (identifying first when the scene says so)
/// and returns the frozen tree. `Ok(None)` when `stop` was raised.
///
/// # Errors
/// The base scene's plan, identification or design failed.
pub fn freeze(
    base: &toml::Table,
    scene_path: &Path,
    options: &flexarm_scenario::LoadOptions,
    stop: &AtomicBool,
) -> Result<Option<Frozen>> {
    let (plan, _) = super::point_scene(base, &[], &[], scene_path, options)?;
    let backend = options.backend.unwrap_or(plan.sim.backend);
    let Some(ident) = pipeline::identify(&plan, backend, Some(stop))? else {
        return Ok(None);
    };
    let Some(designs) = pipeline::design_all(&plan, &ident, &[], Some(stop))? else {
        return Ok(None);
    };
    let mut tree = base.clone();
    let Some(toml::Value::Array(controllers)) = tree.get_mut("controller") else {
        bail!("{}: no [[controller]] array", scene_path.display());
    };
    let mut json = Map::new();
    for d in &designs {
        let table = controllers
            .iter_mut()
            .filter_map(toml::Value::as_table_mut)
            .find(|t| t.get("name").and_then(toml::Value::as_str) == Some(d.name.as_str()))
            .ok_or_else(|| anyhow!("controller `{}` is not in the scene's tree", d.name))?;
        make_explicit(table, &d.model);
        let mut entry = Map::new();
        entry.insert("model".into(), model_json(&d.model));
        entry.insert("design".into(), design_json(d)["design"].clone());
        json.insert(d.name.clone(), Value::Object(entry));
    }
    if let Some(toml::Value::Table(id)) = tree.get_mut("identification") {
        id.insert("mode".into(), toml::Value::String("nominal".into()));
    }
    // The frozen tree must itself be a valid scene (it is what every point starts from).
    let on_backend = flexarm_scenario::LoadOptions {
        backend: Some(backend),
        ..*options
    };
    super::point_scene(&tree, &[], &[], scene_path, &on_backend)?;
    Ok(Some(Frozen {
        tree,
        json: Value::Object(json),
    }))
}
