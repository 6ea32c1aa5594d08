//! `flexarm sweep SCENE --vary PARAM=LO:HI[:N] … [--samples N --seed S] [--freeze-controllers]
//! [--shard I/N | --shard auto [--shards N]] [--output FILE [--resume]] [--threads T]
//! [--backend rapier|linear] [--duration S]`: a grid or Monte Carlo study over scene
//! parameters, one full closed-loop run of the scene per point, one JSON line per point.
//! `flexarm sweep-summary FILE|GLOB…` ([`summary::run`]) checks and merges such lines.
//!
//! ```text
//! SCENE ─ read ─ toml::Table (the scene's own value tree) ─ Scene::parse (base check)
//! --freeze-controllers: identify + design once on the base scene, controllers made explicit
//!   ([`freeze`]); otherwise every point designs its controllers from its own plant
//! --vary axes ─ parse + check (LO ≤ HI, N ≥ 1, the path exists, LO and HI give valid scenes)
//! points: grid = Cartesian product (first axis slowest, N each, default 5)
//!         Monte Carlo = --samples N, uniform per axis from SplitMix64 keyed by (seed, index)
//! --shard I/N (or auto: Slurm / Kubernetes, [`shard`]) keeps index % N == I-1
//! --resume: points already in FILE / FILE.partial are skipped ([`output`])
//! rayon pool (--threads) ─ per point:
//!     edit the tree (set every PARAM) ─ Scene::parse (the scene's own errors) ─
//!     pipeline::run_scene (identify → design → runs; no MCAP) ─ JSON line
//! stdout (or FILE, atomically): the lines in index order · stderr: a progress bar on a terminal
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
//! "disturbance_residual"}], "controllers": "frozen" | "redesigned", "frozen": {name: {"model",
//! "design"}} (frozen only), "points" (of the whole study), "study" (fingerprint of the scene
//! and the flags that define the points), "digest" (of the whole line: [`output::line_digest`],
//! checked by `--resume` and `sweep-summary`)}` (a metric that does not apply or was not
//! reached is `null`). A point whose scene is invalid or whose pipeline fails has `"error"` and no runs.

pub mod freeze;
pub mod glob;
pub mod output;
pub mod params;
pub mod points;
pub mod shard;
pub mod summary;

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::Ordering;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Map, Value, json};

use flexarm_plant::Backend;
use flexarm_scenario::pipeline::{self, RunOptions};
use flexarm_scenario::plan::budget;
use flexarm_scenario::scene::{CaseKind, SceneError};
use flexarm_scenario::{LoadOptions, LoadedScene, ScenePlan};

use crate::exit::EXIT_OK;

pub use params::{set_duration, set_param};
pub use points::{DEFAULT_GRID_POINTS, Sampling, SweepAxis, point_count, point_values};
pub use shard::Shard;
pub use summary::{SweepSummaryArgs, run as summary};

/// Most points of one sweep process (a larger study is split with `--shard`).
pub const MAX_POINTS: usize = 1_000_000;
/// Default memory budget of the points in flight (GB): `--max-memory-gb`.
pub const DEFAULT_MAX_MEMORY_GB: f64 = 4.0;
/// Most worker threads per core.
pub const MAX_THREADS_PER_CORE: usize = 8;

/// Flags of `flexarm sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The scene every point starts from.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// A swept parameter: dotted scene path, range and (grid only) number of points, e.g.
    /// `arm.gain=10:30:5`, `controller.proposed.a=0.5:2` (an element by name) or
    /// `arm.segment.1.mass_kg=0.05:0.1:3` (by index from 0). Repeat for more axes.
    #[arg(long = "vary", value_name = "PARAM=LO:HI[:N]", required = true)]
    pub vary: Vec<String>,
    /// Monte Carlo: this many points, uniform in every range (`:N` of `--vary` is ignored).
    #[arg(long)]
    pub samples: Option<usize>,
    /// Seed of the Monte Carlo points (needs `--samples`; default 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Design every controller once from the base scene (identified or nominal, as the scene
    /// says) and hold it fixed while the plant varies (robustness of one design). Without
    /// it, every point redesigns its controllers from its own plant.
    #[arg(long)]
    pub freeze_controllers: bool,
    /// Run only the points with index % N == I-1 (1 ≤ I ≤ N), e.g. `2/3`; `auto` reads I and
    /// N from a Slurm job array or a Kubernetes Indexed Job (see docs/cluster.md).
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// The number of shards of `--shard auto` on Kubernetes (default: $FLEXARM_SHARDS); on
    /// Slurm it must agree with SLURM_ARRAY_TASK_COUNT.
    #[arg(long, value_name = "N")]
    pub shards: Option<usize>,
    /// Write the lines to FILE (atomically, when every point is done) instead of stdout;
    /// finished lines are kept in FILE.partial meanwhile.
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Skip the points already in FILE or FILE.partial (of the same study): a preempted job
    /// restarts without redoing work. Needs `--output`.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Memory budget of the points in flight (GB, > 0): worker threads × a point's kept
    /// samples must fit (the default thread count is lowered to fit).
    #[arg(long = "max-memory-gb", value_name = "GB", default_value_t = DEFAULT_MAX_MEMORY_GB)]
    pub max_memory_gb: f64,
    /// Simulation backend for every point (default: the scene's `sim.backend`).
    #[arg(long, value_name = "rapier|linear")]
    pub backend: Option<Backend>,
    /// The limits that protect the machine (`--max-samples`, `--max-rapier-cpu-s`).
    #[command(flatten)]
    pub limits: super::LimitArgs,
    /// Duration of every case (s): sets `sim.duration_s` and every case's `duration_s`.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
}

/// The plan of one point: the tree with every axis set, through the scene parser and the
/// plan's checks (those of `options`: the `--backend` flag, when given, and the command
/// line's limits).
///
/// # Errors
/// As [`set_param`], or the scene's own message when the point is not a valid scene.
pub fn point_scene(
    base: &toml::Table,
    axes: &[SweepAxis],
    values: &[f64],
    scene_path: &std::path::Path,
    options: &LoadOptions,
) -> Result<(ScenePlan, Vec<f64>)> {
    let mut tree = base.clone();
    let mut used = Vec::with_capacity(axes.len());
    for (a, &v) in axes.iter().zip(values) {
        used.push(set_param(&mut tree, &a.path, v)?);
    }
    let text = toml::to_string(&tree).context("cannot write the edited scene")?;
    let loaded = LoadedScene::from_text_with(text, scene_path, options).map_err(|e| match e {
        // The line and column refer to the edited text, not the file: name the field only.
        SceneError::Invalid { field, message, .. } => {
            anyhow!("{}: `{field}`: {message}", scene_path.display())
        }
        other => anyhow!(other),
    })?;
    Ok((loaded.plan, used))
}

fn number(x: Option<f64>) -> Value {
    x.filter(|v| v.is_finite()).map_or(Value::Null, Value::from)
}

/// Runs one point and returns its JSON line (as a value). A point that is not a valid scene
/// or whose pipeline fails (e.g. a design error) is a line with `"error"` (the message),
/// `"stable": false` and no runs, so one bad point does not end a long study.
///
/// `common` holds the fields every line of the study carries (`study`, `points`,
/// `controllers`, `frozen`).
///
/// # Errors
/// None at present (kept for future I/O); failures are reported in the line.
pub fn run_point(
    base: &toml::Table,
    axes: &[SweepAxis],
    design: Sampling,
    index: usize,
    scene_path: &std::path::Path,
    options: &LoadOptions,
    common: &Map<String, Value>,
) -> Result<Value> {
    let values = point_values(axes, design, index);
    let mut params = Map::new();
    let with_common = |mut v: Value| {
        if let Value::Object(m) = &mut v {
            m.extend(common.clone());
        }
        v
    };
    let failed = |params: Map<String, Value>, err: anyhow::Error| {
        with_common(json!({
            "index": index,
            "params": params,
            "stable": false,
            "error": format!("{err:#}"),
            "runs": [],
        }))
    };
    let (scene, used) = match point_scene(base, axes, &values, scene_path, options) {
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
    let run_options = RunOptions {
        backend: options.backend,
        threads: 1,
        // A signal stops the points in flight too (their loops poll it).
        stop: Some(super::stop_flag()),
        // A sweep never starts a scene's external program.
        external_dir: None,
        ..RunOptions::default()
    };
    let report = match pipeline::run_scene(&scene, &run_options) {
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
    Ok(with_common(json!({
        "index": index,
        "params": params,
        "stable": report.runs.iter().all(|r| r.stable),
        "runs": runs,
    })))
}

/// The shard of `--shard I/N` or `--shard auto` (with `--shards`).
///
/// # Errors
/// A bad `--shard`, `--shards` without `--shard auto`, or an `auto` environment that does
/// not give a shard ([`shard::from_env`]).
pub fn shard_of(args: &SweepArgs) -> Result<Option<Shard>> {
    match args.shard.as_deref().map(str::trim) {
        None if args.shards.is_some() => bail!("--shards needs --shard auto"),
        None => Ok(None),
        Some("auto") => {
            let (s, engine) = shard::from_env(|k| std::env::var(k).ok(), args.shards)?;
            crate::errln!(
                "sweep: shard {}/{} from the {} environment",
                s.index,
                s.count,
                engine.name()
            );
            Ok(Some(s))
        }
        Some(_) if args.shards.is_some() => {
            bail!("--shards applies to --shard auto only (--shard I/N gives N)")
        }
        Some(spec) => Shard::parse(spec).map(Some),
    }
}

/// The study fingerprint of every line: FNV-1a of the base scene's value tree (after
/// `--duration`) and of the flags that define the points and their runs (axes, sampling,
/// backend, frozen or not), as 16 hex digits. Shards and resumed runs of one study share
/// it; `sweep-summary` and `--resume` refuse lines of another.
///
/// # Errors
/// The tree cannot be written as TOML.
pub fn study_id(
    base: &toml::Table,
    axes: &[SweepAxis],
    design: Sampling,
    backend: Option<Backend>,
    frozen: bool,
) -> Result<String> {
    let mut s = toml::to_string(base).context("cannot write the scene's value tree")?;
    for a in axes {
        let n = if design == Sampling::Grid {
            a.points
        } else {
            0
        };
        s.push_str(&format!("\nvary {} {:?} {:?} {n}", a.path, a.lo, a.hi));
    }
    s.push_str(&format!(
        "\nsampling {design:?}\nbackend {backend:?}\nfrozen {frozen}"
    ));
    Ok(format!("{:016x}", output::fnv1a64(&s)))
}

/// Bytes a point keeps while it runs: its closed-loop samples (every run's signals) and its
/// identification record, at [`budget::BYTES_PER_SAMPLE`] each (an estimate).
fn plan_bytes(plan: &ScenePlan) -> f64 {
    let record = plan.ident.as_ref().map_or(0.0, |i| {
        i.excitation.periods as f64 * i.excitation.period_s / plan.sim.dt_s
    });
    (plan.total_samples() as f64 + record) * budget::BYTES_PER_SAMPLE
}

/// The worker threads: `--threads` (or every core) within the memory budget of the points
/// in flight, `--max-memory-gb` (default [`DEFAULT_MAX_MEMORY_GB`]): threads × a point's
/// bytes. The default is lowered to fit (with a note); an explicit `--threads` beyond it is
/// refused. One thread is always allowed (a point alone is bounded by `--max-samples`).
fn threads_within_budget(args: &SweepArgs, cores: usize, point_bytes: f64) -> Result<usize> {
    let gb = args.max_memory_gb;
    if !(gb.is_finite() && gb > 0.0) {
        bail!("--max-memory-gb {gb}: must be a finite size > 0 GB");
    }
    let fit = ((gb * 1e9 / point_bytes.max(1.0)).floor() as usize).max(1);
    match args.threads {
        Some(t) if t > fit => bail!(
            "--threads {t}: {t} points in flight would keep ~{:.2} GB ({:.3} GB per point); the \
             budget is --max-memory-gb {gb}: use --threads {fit} or fewer, or raise \
             --max-memory-gb",
            t as f64 * point_bytes / 1e9,
            point_bytes / 1e9
        ),
        Some(t) => Ok(t),
        None if cores > fit => {
            crate::errln!(
                "sweep: {fit} worker thread(s), not {cores}: a point keeps ~{:.3} GB and the \
                 budget is --max-memory-gb {gb}",
                point_bytes / 1e9
            );
            Ok(fit)
        }
        None => Ok(cores),
    }
}

/// Runs `flexarm sweep`.
///
/// # Errors
/// Bad flags (`--vary`, `--shard`, `--seed` without `--samples`, `--threads 0`, a bad
/// `--duration`, `--resume` without `--output`), an invalid scene or point, a failed frozen
/// design, an output file that cannot be written, or a failed run.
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
    let shard = shard_of(args)?;
    if args.resume && args.output.is_none() {
        bail!("--resume needs --output FILE (the file whose points are skipped)");
    }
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
    let cores = super::cores();
    if let Some(t) = args.threads
        && t > MAX_THREADS_PER_CORE * cores
    {
        bail!(
            "--threads {t}: at most {} on this machine ({MAX_THREADS_PER_CORE} per core, {cores} cores)",
            MAX_THREADS_PER_CORE * cores
        );
    }
    if args.freeze_controllers {
        freeze::check_axes(&axes)?;
    }
    let stop = super::stop_flag();
    // The file itself must be a valid scene on the backend that runs (its own
    // file:line:col messages).
    let load = args.limits.options(args.backend)?;
    let loaded = LoadedScene::load_with(&args.scene, &load)?;
    let (text, base_plan) = (loaded.text, loaded.plan);
    let mut base: toml::Table = text
        .parse()
        .with_context(|| format!("{}: cannot read the value tree", args.scene.display()))?;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration {d}: must be a finite time > 0 s");
        }
        set_duration(&mut base, d)?;
    }
    let total = point_count(&axes, design)?;
    if total > MAX_POINTS {
        bail!(
            "the sweep has {total} points; the limit is {MAX_POINTS} (split it with --shard I/N \
             or use fewer points per axis)"
        );
    }
    let study = study_id(&base, &axes, design, args.backend, args.freeze_controllers)?;
    let belongs = |i: usize| shard.is_none_or(|s| s.contains(i));
    // The output file is checked (and a resumed one read) before any work.
    if let Some(f) = &args.output {
        output::check_output_path(f)?;
    }
    let out = args
        .output
        .as_deref()
        .map(|f| output::Output::open(f, args.resume, &study, belongs))
        .transpose()?;
    let frozen = if args.freeze_controllers {
        let Some(f) = freeze::freeze(&base, &args.scene, &load, stop)
            .context("--freeze-controllers: the base scene's design")?
        else {
            bail!("interrupted: no line was written");
        };
        Some(f)
    } else {
        None
    };
    let tree = frozen.as_ref().map_or(&base, |f| &f.tree);
    // Every axis path must exist, and both ends of its range must give valid scenes; the
    // largest of them sizes a point's memory.
    let mut point_bytes = plan_bytes(&base_plan);
    for a in &axes {
        for v in [a.lo, a.hi] {
            let (plan, _) = point_scene(tree, std::slice::from_ref(a), &[v], &args.scene, &load)
                .with_context(|| format!("--vary {} = {v}", a.path))?;
            point_bytes = point_bytes.max(plan_bytes(&plan));
        }
    }
    let threads = threads_within_budget(args, cores, point_bytes)?;
    let mut common = Map::new();
    common.insert(
        "controllers".into(),
        json!(if frozen.is_some() {
            "frozen"
        } else {
            "redesigned"
        }),
    );
    if let Some(f) = &frozen {
        common.insert("frozen".into(), f.json.clone());
    }
    common.insert("points".into(), json!(total));
    common.insert("study".into(), json!(study));
    let indices: Vec<usize> = (0..total)
        .filter(|&i| belongs(i) && !out.as_ref().is_some_and(|o| o.has(i)))
        .collect();
    if let Some(o) = &out
        && o.kept() > 0
    {
        crate::errln!(
            "sweep: resuming: {} point(s) already done, {} to run",
            o.kept(),
            indices.len()
        );
    }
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
    let builder = rayon::ThreadPoolBuilder::new().num_threads(threads);
    let pool = builder.build().context("cannot start the worker threads")?;
    let lines: Vec<Result<(usize, String)>> = pool.install(|| {
        indices
            .par_iter()
            .map(|&i| {
                if stop.load(Ordering::Relaxed) {
                    return Err(anyhow!("interrupted"));
                }
                let line = run_point(tree, &axes, design, i, &args.scene, &load, &common)
                    .map(output::seal)?;
                // A point counts as done once it is in the partial file.
                if !stop.load(Ordering::Relaxed)
                    && let Some(o) = &out
                {
                    o.append(&line)?;
                }
                bar.inc(1);
                Ok((i, line))
            })
            .collect()
    });
    bar.finish_and_clear();
    if stop.load(Ordering::SeqCst) {
        if let Some(o) = &out {
            bail!(
                "interrupted: {} not written; the finished points are in {} (rerun with --resume)",
                args.output
                    .as_deref()
                    .map_or_else(String::new, |p| p.display().to_string()),
                o.partial().display()
            );
        }
        bail!("interrupted: no line was written");
    }
    let lines = lines.into_iter().collect::<Result<Vec<_>>>()?;
    let errors = lines
        .iter()
        .filter(|(_, l)| l.contains("\"error\":"))
        .count();
    if errors > 0 {
        crate::errln!("warning: {errors} point(s) failed; their lines carry an `error` field");
    }
    if let Some(o) = out {
        o.finish(lines)?;
        return Ok(EXIT_OK);
    }
    let stdout = std::io::stdout();
    let mut w = std::io::BufWriter::new(stdout.lock());
    let closed = |e: &std::io::Error| e.kind() == std::io::ErrorKind::BrokenPipe;
    for (_, line) in lines {
        match writeln!(w, "{line}") {
            Err(e) if closed(&e) => return Ok(EXIT_OK),
            r => r.context("cannot write to standard output")?,
        }
    }
    match w.flush() {
        Err(e) if closed(&e) => Ok(EXIT_OK),
        r => r
            .context("cannot write to standard output")
            .map(|()| EXIT_OK),
    }
}
