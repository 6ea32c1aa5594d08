//! `flexarm sweep SCENE --vary PARAM=LO:HI[:N] … [--samples N --seed S] [--shard I/N]
//! [--threads T] [--backend rapier|linear] [--duration S]`: a grid or Monte Carlo study over
//! scene parameters, one full closed-loop run of the scene per point, one JSON line per point.
//! `flexarm sweep-summary FILE…` ([`summary::run`]) reads such lines back.
//!
//! ```text
//! SCENE ─ read ─ toml::Table (the scene's own value tree) ─ Scene::parse (base check)
//! --vary axes ─ parse + check (LO ≤ HI, N ≥ 1, the path exists, LO and HI give valid scenes)
//! points: grid = Cartesian product (first axis slowest, N each, default 5)
//!         Monte Carlo = --samples N, uniform per axis from SplitMix64 keyed by (seed, index)
//! --shard I/N keeps index % N == I-1 ─ rayon pool (--threads) ─ per point:
//!     edit the tree (set every PARAM) ─ Scene::parse (the scene's own errors) ─
//!     pipeline::run_scene (identify → design → runs; no MCAP) ─ JSON line
//! stdout: the lines in index order · stderr: a progress bar when it is a terminal
//! ```
//!
//! A parameter path is dotted: `arm.gain`, `delay.input_s`, `motor.damping`; the arrays of
//! tables `controller` and `case` take an element **name** (`controller.proposed.a`,
//! `case.step.amplitude`); other arrays take a 0-based index (`identification.band_rad_s.1`).
//! The last key may be absent from the scene (it is added, and the scene parser decides
//! whether it is allowed); every key before it must exist. An integer field gets the value
//! rounded to the nearest integer (the line shows the value used).
//!
//! Each point's parameters depend only on the flags and its index, and each run is seeded by
//! the scene, so the lines do not depend on the number of threads or shards: the shards'
//! lines, concatenated and sorted by `index`, are the unsharded output byte for byte.
//!
//! One line: `{"index", "params": {path: value}, "stable" (every run), "runs": [{"controller",
//! "case", "stable", "settling_time_s", "overshoot_pct", "disturbance_peak",
//! "disturbance_residual"}]}` (a metric that does not apply or was not reached is `null`).
//! A point whose scene is invalid or whose pipeline fails has `"error"` and no runs.

pub mod summary;

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use flexarm_control::SplitMix64;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Map, Value, json};

use flexarm_plant::Backend;
use flexarm_scenario::pipeline::{self, RunOptions};
use flexarm_scenario::scene::{CaseKind, SceneError};
use flexarm_scenario::{LoadedScene, ScenePlan};

use crate::exit::EXIT_OK;

pub use summary::{SweepSummaryArgs, run as summary};

/// Most points of one sweep process (a larger study is split with `--shard`).
pub const MAX_POINTS: usize = 1_000_000;
/// Most worker threads per core.
pub const MAX_THREADS_PER_CORE: usize = 8;

/// Points per grid axis when `--vary` gives no `:N`.
pub const DEFAULT_GRID_POINTS: usize = 5;

/// Flags of `flexarm sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The scene every point starts from.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// A swept parameter: dotted scene path, range and (grid only) number of points, e.g.
    /// `arm.gain=10:30:5` or `controller.proposed.a=0.5:2`. Repeat for more axes.
    #[arg(long = "vary", value_name = "PARAM=LO:HI[:N]", required = true)]
    pub vary: Vec<String>,
    /// Monte Carlo: this many points, uniform in every range (`:N` of `--vary` is ignored).
    #[arg(long)]
    pub samples: Option<usize>,
    /// Seed of the Monte Carlo points (needs `--samples`; default 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run only the points with index % N == I-1 (1 ≤ I ≤ N), e.g. `2/3`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Simulation backend for every point (default: the scene's `sim.backend`).
    #[arg(long, value_name = "rapier|linear")]
    pub backend: Option<Backend>,
    /// Duration of every case (s): sets `sim.duration_s` and every case's `duration_s`.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
}

/// One `--vary` axis.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepAxis {
    /// Dotted scene path.
    pub path: String,
    /// Lower end of the range.
    pub lo: f64,
    /// Upper end of the range (≥ `lo`).
    pub hi: f64,
    /// Grid points (≥ 1).
    pub points: usize,
}

impl SweepAxis {
    /// Parses `PARAM=LO:HI[:N]`.
    ///
    /// # Errors
    /// A missing `=`, an empty path, numbers that do not parse or are not finite, LO > HI,
    /// N = 0 or more than three `:` fields.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: String| anyhow!("--vary `{spec}`: {why}; expected PARAM=LO:HI[:N]");
        let (path, range) = spec.split_once('=').ok_or_else(|| bad("no `=`".into()))?;
        let path = path.trim();
        if path.is_empty() || path.split('.').any(str::is_empty) {
            return Err(bad(format!("`{path}` is not a dotted scene path")));
        }
        let fields: Vec<&str> = range.split(':').map(str::trim).collect();
        if !(2..=3).contains(&fields.len()) {
            return Err(bad(format!("`{range}` has {} `:` fields", fields.len())));
        }
        let num = |name: &str, s: &str| -> Result<f64> {
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(format!("{name} `{s}` is not a finite number"))),
            }
        };
        let lo = num("LO", fields[0])?;
        let hi = num("HI", fields[1])?;
        if lo > hi {
            return Err(bad(format!("LO {lo} > HI {hi}; must be LO ≤ HI")));
        }
        let points = match fields.get(2) {
            None => DEFAULT_GRID_POINTS,
            Some(s) => match s.parse::<usize>() {
                Ok(0) => return Err(bad("N is 0; must be ≥ 1".into())),
                Ok(n) => n,
                Err(_) => return Err(bad(format!("N `{s}` is not a whole number ≥ 1"))),
            },
        };
        Ok(Self {
            path: path.to_string(),
            lo,
            hi,
            points,
        })
    }

    /// The `j`-th of the axis's grid points (`lo` when it has one point).
    #[must_use]
    pub fn grid_value(&self, j: usize) -> f64 {
        if self.points <= 1 {
            self.lo
        } else {
            self.lo + (self.hi - self.lo) * j as f64 / (self.points - 1) as f64
        }
    }
}

/// A shard `I/N` (1-based `index` ≤ `count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` with 1 ≤ I ≤ N.
    ///
    /// # Errors
    /// Anything else, with the allowed form in the message.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: &str| anyhow!("--shard `{spec}`: {why}; expected I/N with 1 ≤ I ≤ N");
        let (i, n) = spec.split_once('/').ok_or_else(|| bad("no `/`"))?;
        let i: usize = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a whole number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if n == 0 {
            return Err(bad("N is 0"));
        }
        if i == 0 || i > n {
            return Err(bad("I is out of range"));
        }
        Ok(Self { index: i, count: n })
    }

    /// Whether point `index` belongs to this shard.
    #[must_use]
    pub fn contains(&self, index: usize) -> bool {
        index % self.count == self.index - 1
    }
}

/// How the points are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// The Cartesian product of the axes' grids.
    Grid,
    /// `samples` uniform points from `seed`.
    MonteCarlo {
        /// Number of points.
        samples: usize,
        /// Seed.
        seed: u64,
    },
}

/// Number of points of a study.
///
/// # Errors
/// A grid whose size overflows.
pub fn point_count(axes: &[SweepAxis], design: Sampling) -> Result<usize> {
    match design {
        Sampling::MonteCarlo { samples, .. } => Ok(samples),
        Sampling::Grid => axes.iter().try_fold(1usize, |acc, a| {
            acc.checked_mul(a.points)
                .ok_or_else(|| anyhow!("the grid has too many points"))
        }),
    }
}

/// The parameter values of point `index` (one per axis, in axis order). Grid: the last axis
/// varies fastest. Monte Carlo: a SplitMix64 seeded from `seed` and `index` only.
#[must_use]
pub fn point_values(axes: &[SweepAxis], design: Sampling, index: usize) -> Vec<f64> {
    match design {
        Sampling::Grid => {
            let mut rest = index;
            let mut v = vec![0.0; axes.len()];
            for (k, a) in axes.iter().enumerate().rev() {
                v[k] = a.grid_value(rest % a.points.max(1));
                rest /= a.points.max(1);
            }
            v
        }
        Sampling::MonteCarlo { seed, .. } => {
            // Key the generator by the point: mix the index into the seed, then decorrelate.
            let mut key =
                SplitMix64::new(seed ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
            let mut rng = SplitMix64::new(key.next_u64());
            axes.iter()
                .map(|a| a.lo + (a.hi - a.lo) * rng.next_f64())
                .collect()
        }
    }
}

/// Sets `path` (dotted; names for `controller`/`case`, indices for other arrays) in a scene
/// value tree; returns the value written (rounded for an integer field).
///
/// # Errors
/// A key before the last that does not exist (naming what exists), or one that is not a table
/// or an array, or a last key whose present value is not a number.
pub fn set_param(root: &mut toml::Table, path: &str, value: f64) -> Result<f64> {
    let keys: Vec<&str> = path.split('.').collect();
    let Some((last, parents)) = keys.split_last() else {
        bail!("`{path}`: empty parameter path");
    };
    let mut table: &mut toml::Table = root;
    let mut k = 0;
    while k < parents.len() {
        let key = parents[k];
        let here = keys[..k].join(".");
        let known = |t: &toml::Table| t.keys().cloned().collect::<Vec<_>>().join(", ");
        if !table.contains_key(key) {
            let at = if here.is_empty() {
                "the scene".into()
            } else {
                format!("`{here}`")
            };
            bail!("`{path}`: {at} has no `{key}` (it has: {})", known(table));
        }
        let Some(next) = table.get_mut(key) else {
            bail!("`{path}`: no `{key}`");
        };
        match next {
            toml::Value::Table(t) => {
                table = t;
                k += 1;
            }
            toml::Value::Array(items) => {
                let Some(sel) = keys.get(k + 1) else {
                    bail!("`{path}`: `{key}` is an array; name an element");
                };
                let is_tables = items.iter().all(toml::Value::is_table);
                let pos = if is_tables && !items.is_empty() {
                    items
                        .iter()
                        .position(|v| v.get("name").and_then(toml::Value::as_str) == Some(*sel))
                } else {
                    sel.parse::<usize>().ok().filter(|&i| i < items.len())
                };
                let Some(pos) = pos else {
                    let names: Vec<String> = items
                        .iter()
                        .enumerate()
                        .map(|(i, v)| {
                            v.get("name")
                                .and_then(toml::Value::as_str)
                                .map_or_else(|| i.to_string(), str::to_string)
                        })
                        .collect();
                    bail!(
                        "`{path}`: `{key}` has no element `{sel}` (it has: {})",
                        names.join(", ")
                    );
                };
                if k + 1 == parents.len() {
                    // The element itself is the value (an array of numbers).
                    return set_leaf(&mut items[pos], path, value);
                }
                match &mut items[pos] {
                    toml::Value::Table(t) => {
                        table = t;
                        k += 2;
                    }
                    _ => bail!("`{path}`: `{key}.{sel}` is not a table"),
                }
            }
            _ => bail!("`{path}`: `{key}` is a value, not a table"),
        }
    }
    match table.get_mut(*last) {
        Some(v) => set_leaf(v, path, value),
        None => {
            table.insert((*last).to_string(), toml::Value::Float(value));
            Ok(value)
        }
    }
}

fn set_leaf(slot: &mut toml::Value, path: &str, value: f64) -> Result<f64> {
    match slot {
        toml::Value::Integer(_) => {
            let r = value.round();
            *slot = toml::Value::Integer(r as i64);
            Ok(r)
        }
        toml::Value::Float(_) => {
            *slot = toml::Value::Float(value);
            Ok(value)
        }
        other => bail!(
            "`{path}`: is a {} in the scene, not a number",
            other.type_str()
        ),
    }
}

/// The plan of one point: the tree with every axis set, through the scene parser and the
/// plan's checks.
///
/// # Errors
/// As [`set_param`], or the scene's own message when the point is not a valid scene.
pub fn point_scene(
    base: &toml::Table,
    axes: &[SweepAxis],
    values: &[f64],
    scene_path: &std::path::Path,
) -> Result<(ScenePlan, Vec<f64>)> {
    let mut tree = base.clone();
    let mut used = Vec::with_capacity(axes.len());
    for (a, &v) in axes.iter().zip(values) {
        used.push(set_param(&mut tree, &a.path, v)?);
    }
    let text = toml::to_string(&tree).context("cannot write the edited scene")?;
    let loaded = LoadedScene::from_text(text, scene_path).map_err(|e| match e {
        // The line and column refer to the edited text, not the file: name the field only.
        SceneError::Invalid { field, message, .. } => {
            anyhow!("{}: `{field}`: {message}", scene_path.display())
        }
        other => anyhow!(other),
    })?;
    Ok((loaded.plan, used))
}

fn set_duration(tree: &mut toml::Table, duration_s: f64) -> Result<()> {
    set_param(tree, "sim.duration_s", duration_s)?;
    if let Some(toml::Value::Array(cases)) = tree.get_mut("case") {
        for c in cases.iter_mut() {
            if let toml::Value::Table(t) = c
                && t.contains_key("duration_s")
            {
                t.insert("duration_s".into(), toml::Value::Float(duration_s));
            }
        }
    }
    Ok(())
}

fn number(x: Option<f64>) -> Value {
    x.filter(|v| v.is_finite()).map_or(Value::Null, Value::from)
}

/// Runs one point and returns its JSON line (as a value). A point that is not a valid scene
/// or whose pipeline fails (e.g. a design error) is a line with `"error"` (the message),
/// `"stable": false` and no runs, so one bad point does not end a long study.
///
/// # Errors
/// None at present (kept for future I/O); failures are reported in the line.
pub fn run_point(
    base: &toml::Table,
    axes: &[SweepAxis],
    design: Sampling,
    index: usize,
    scene_path: &std::path::Path,
    backend: Option<Backend>,
) -> Result<Value> {
    let values = point_values(axes, design, index);
    let mut params = Map::new();
    let failed = |params: Map<String, Value>, err: anyhow::Error| {
        json!({
            "index": index,
            "params": params,
            "stable": false,
            "error": format!("{err:#}"),
            "runs": [],
        })
    };
    let (scene, used) = match point_scene(base, axes, &values, scene_path) {
        Ok(x) => x,
        Err(e) => {
            for (a, v) in axes.iter().zip(&values) {
                params.insert(a.path.clone(), Value::from(*v));
            }
            return Ok(failed(params, e));
        }
    };
    for (a, v) in axes.iter().zip(&used) {
        params.insert(a.path.clone(), Value::from(*v));
    }
    let options = RunOptions {
        backend,
        threads: 1,
        // A signal stops the points in flight too (their loops poll it).
        stop: Some(super::stop_flag()),
        progress: None,
        // A sweep never starts a scene's external program.
        external_dir: None,
    };
    let report = match pipeline::run_scene(&scene, &options) {
        Ok(r) => r,
        Err(e) => return Ok(failed(params, e.into())),
    };
    let runs: Vec<Value> = report
        .runs
        .iter()
        .map(|r| {
            let m = &r.metrics;
            json!({
                "controller": r.controller,
                "case": r.case,
                "stable": r.stable,
                "settling_time_s": number(m.settling_time_s),
                "overshoot_pct": number(m.overshoot_pct),
                "disturbance_peak": number(m.disturbance_peak),
                "disturbance_residual": if r.kind == CaseKind::Step {
                    Value::Null
                } else {
                    number(m.residual)
                },
            })
        })
        .collect();
    Ok(json!({
        "index": index,
        "params": params,
        "stable": report.runs.iter().all(|r| r.stable),
        "runs": runs,
    }))
}

/// Runs `flexarm sweep`.
///
/// # Errors
/// Bad flags (`--vary`, `--shard`, `--seed` without `--samples`, `--threads 0`, a bad
/// `--duration`), an invalid scene or point, or a failed run.
pub fn run(args: &SweepArgs) -> Result<u8> {
    let axes = args
        .vary
        .iter()
        .map(|s| SweepAxis::parse(s))
        .collect::<Result<Vec<_>>>()?;
    for (i, a) in axes.iter().enumerate() {
        if axes[..i].iter().any(|b| b.path == a.path) {
            bail!("--vary `{}` is given twice", a.path);
        }
    }
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let design = match (args.samples, args.seed) {
        (Some(0), _) => bail!("--samples is 0; must be ≥ 1"),
        (Some(samples), seed) => Sampling::MonteCarlo {
            samples,
            seed: seed.unwrap_or(0),
        },
        (None, Some(_)) => bail!("--seed needs --samples (a grid has no randomness)"),
        (None, None) => Sampling::Grid,
    };
    if args.threads == Some(0) {
        bail!("--threads is 0; must be ≥ 1");
    }
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    if let Some(t) = args.threads
        && t > MAX_THREADS_PER_CORE * cores
    {
        bail!(
            "--threads {t}: at most {} on this machine ({MAX_THREADS_PER_CORE} per core, {cores} cores)",
            MAX_THREADS_PER_CORE * cores
        );
    }
    let stop = super::stop_flag();
    // The file itself must be a valid scene (its own file:line:col messages).
    let text = LoadedScene::load(&args.scene)?.text;
    let mut base: toml::Table = text
        .parse()
        .with_context(|| format!("{}: cannot read the value tree", args.scene.display()))?;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration {d}: must be a finite time > 0 s");
        }
        set_duration(&mut base, d)?;
    }
    // Every axis path must exist, and both ends of its range must give valid scenes.
    for a in &axes {
        for v in [a.lo, a.hi] {
            point_scene(&base, std::slice::from_ref(a), &[v], &args.scene)
                .with_context(|| format!("--vary {} = {v}", a.path))?;
        }
    }
    let total = point_count(&axes, design)?;
    if total > MAX_POINTS {
        bail!(
            "the sweep has {total} points; the limit is {MAX_POINTS} (split it with --shard I/N \
             or use fewer points per axis)"
        );
    }
    let indices: Vec<usize> = (0..total)
        .filter(|&i| shard.is_none_or(|s| s.contains(i)))
        .collect();
    let backend = args.backend;
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(indices.len() as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    if let Ok(style) =
        ProgressStyle::with_template("sweep [{bar:30}] {pos}/{len} points ({elapsed}, eta {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = args.threads {
        builder = builder.num_threads(t);
    }
    let pool = builder.build().context("cannot start the worker threads")?;
    let lines: Vec<Result<String>> = pool.install(|| {
        indices
            .par_iter()
            .map(|&i| {
                if stop.load(std::sync::atomic::Ordering::Relaxed) {
                    return Err(anyhow!("interrupted"));
                }
                let line = run_point(&base, &axes, design, i, &args.scene, backend)
                    .and_then(|v| serde_json::to_string(&v).map_err(Into::into));
                bar.inc(1);
                line
            })
            .collect()
    });
    bar.finish_and_clear();
    if stop.load(std::sync::atomic::Ordering::SeqCst) {
        bail!("interrupted: no line was written");
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut errors = 0usize;
    let closed = |e: &std::io::Error| e.kind() == std::io::ErrorKind::BrokenPipe;
    for line in lines {
        let line = line?;
        if line.contains("\"error\":") {
            errors += 1;
        }
        match writeln!(out, "{line}") {
            Err(e) if closed(&e) => return Ok(EXIT_OK),
            r => r.context("cannot write to standard output")?,
        }
    }
    match out.flush() {
        Err(e) if closed(&e) => return Ok(EXIT_OK),
        r => r.context("cannot write to standard output")?,
    }
    if errors > 0 {
        crate::errln!("warning: {errors} point(s) failed; their lines carry an `error` field");
    }
    Ok(EXIT_OK)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_parses_ranges_and_rejects_bad_ones() {
        let a = SweepAxis::parse("arm.gain=10:30:3").expect("axis");
        assert_eq!((a.lo, a.hi, a.points), (10.0, 30.0, 3));
        assert_eq!(
            [a.grid_value(0), a.grid_value(1), a.grid_value(2)],
            [10.0, 20.0, 30.0]
        );
        assert_eq!(
            SweepAxis::parse("motor.damping=0.1:0.2")
                .expect("axis")
                .points,
            5
        );
        for bad in [
            "arm.gain",
            "arm.gain=3:1",
            "arm.gain=1:2:0",
            "=1:2",
            "a..b=1:2",
            "x=1",
            "x=1:nan",
        ] {
            assert!(SweepAxis::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn shard_parses_and_partitions() {
        let s = Shard::parse("2/3").expect("shard");
        assert!(s.contains(1) && s.contains(4) && !s.contains(0));
        for bad in ["0/3", "4/3", "1/0", "1", "a/b"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn grid_is_the_cartesian_product_last_axis_fastest() {
        let axes = [
            SweepAxis::parse("a=0:1:2").expect("a"),
            SweepAxis::parse("b=0:2:3").expect("b"),
        ];
        assert_eq!(point_count(&axes, Sampling::Grid).expect("n"), 6);
        assert_eq!(point_values(&axes, Sampling::Grid, 0), vec![0.0, 0.0]);
        assert_eq!(point_values(&axes, Sampling::Grid, 2), vec![0.0, 2.0]);
        assert_eq!(point_values(&axes, Sampling::Grid, 4), vec![1.0, 1.0]);
    }

    #[test]
    fn monte_carlo_points_depend_on_seed_and_index_only() {
        let axes = [
            SweepAxis::parse("a=2:3").expect("a"),
            SweepAxis::parse("b=-1:1").expect("b"),
        ];
        let d = Sampling::MonteCarlo {
            samples: 10,
            seed: 4,
        };
        let p = point_values(&axes, d, 7);
        assert_eq!(p, point_values(&axes, d, 7));
        assert_ne!(p, point_values(&axes, d, 6));
        assert_ne!(
            p,
            point_values(
                &axes,
                Sampling::MonteCarlo {
                    samples: 10,
                    seed: 5
                },
                7
            )
        );
        for i in 0..100 {
            let v = point_values(&axes, d, i);
            assert!((2.0..3.0).contains(&v[0]) && (-1.0..1.0).contains(&v[1]));
        }
    }

    #[test]
    fn set_param_walks_tables_named_elements_and_indices() {
        let mut t: toml::Table = r#"
[arm]
gain = 20.0
segments = 1
[identification]
band_rad_s = [0.5, 400.0]
[[controller]]
name = "p"
a = 1.0
[[controller]]
name = "b"
"#
        .parse()
        .expect("toml");
        assert_eq!(set_param(&mut t, "arm.gain", 12.5).expect("gain"), 12.5);
        assert_eq!(
            set_param(&mut t, "arm.segments", 2.6).expect("segments"),
            3.0
        );
        set_param(&mut t, "controller.b.gain_hat", 7.0).expect("new key");
        set_param(&mut t, "identification.band_rad_s.1", 300.0).expect("index");
        assert_eq!(t["arm"]["gain"].as_float(), Some(12.5));
        assert_eq!(t["arm"]["segments"].as_integer(), Some(3));
        assert_eq!(t["controller"][1]["gain_hat"].as_float(), Some(7.0));
        assert_eq!(t["identification"]["band_rad_s"][1].as_float(), Some(300.0));
        let e = set_param(&mut t, "controller.x.a", 1.0).expect_err("no element");
        assert!(e.to_string().contains("no element `x`"), "{e}");
        let e = set_param(&mut t, "motor.damping", 1.0).expect_err("no table");
        assert!(e.to_string().contains("no `motor`"), "{e}");
        assert!(set_param(&mut t, "controller.p.name", 1.0).is_err());
    }
}
