//! `flexarm run SCENE… [--out DIR] [--json] [--backend rapier|linear]`: the whole pipeline
//! per scene, tables (or JSON) on stdout, one MCAP log per scene in `--out`.
//!
//! ```text
//! every SCENE ─ LoadedScene::load: read, parse, plan (all of them first: a bad scene stops
//!                before any work, with the same errors as `flexarm check`)
//!   └─ per scene: pipeline::run_scene (identify → design → runs, one thread per core → metrics →
//!                 expectations) ─ log::write (DIR/<scene stem>.mcap) ─ print
//! exit 0: every expectation holds · 1: one failed · 2: error or Ctrl-C (the log is still
//! finished and readable, with the runs cut where they stopped)
//! ```
//! `--json` prints JSON Lines: one compact object per scene, one line each, in scene order (an
//! interrupted run still prints the scene it stopped in, with `"interrupted": true`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde_json::{Value, json};

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::design::DesignKind;
use flexarm_scenario::pipeline::{self, Observer, Phase, RunOptions, SceneRun};
use flexarm_scenario::scene::CaseKind;
use flexarm_scenario::verdict::LoopVerdict;

use flexarm_log::{LogSink, Tee, clean_stale_temps};
use flexarm_scenario::logging::{self, LogObserver};
use flexarm_scenario::scene::{LogCompression, SignalEncoding};

use super::progress::SceneProgress;
use super::{OutDir, cores, stop_flag};
use crate::exit::{EXIT_EXPECTATION_FAILED, EXIT_OK};
use crate::live::LiveServer;
use crate::live_options::{DEFAULT_ADDR, LiveOptions};

/// Flags of `flexarm run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scene files to run, in order.
    #[arg(required = true, value_name = "SCENE")]
    pub scenes: Vec<PathBuf>,
    /// Folder of the MCAP logs (created if missing); one `<scene stem>.mcap` per scene.
    #[arg(long = "out", value_name = "DIR", default_value = "out")]
    pub out_dir: PathBuf,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Simulation backend for every scene (default: each scene's `sim.backend`).
    #[arg(long, value_name = "rapier|linear")]
    pub backend: Option<Backend>,
    /// The limits that protect the machine (`--max-samples`, `--max-rapier-cpu-s`).
    #[command(flatten)]
    pub limits: super::LimitArgs,
    /// Loop-signal log rate (Hz), overriding each scene's `[log] signal_rate_hz`.
    #[arg(long, value_name = "HZ")]
    pub log_rate_hz: Option<f64>,
    /// Arm-pose log rate (Hz), overriding each scene's `[log] pose_rate_hz`.
    #[arg(long, value_name = "HZ")]
    pub pose_rate_hz: Option<f64>,
    /// Encoding of the loop signals, identification samples and poses in the log,
    /// overriding `[log] encoding` (default protobuf).
    #[arg(long, value_name = "protobuf|json")]
    pub log_encoding: Option<SignalEncoding>,
    /// Compression of the log's chunks, overriding `[log] compression` (default none: the
    /// fastest write; zstd: files 2.5–3.6× (protobuf) or 4.4–6.3× (JSON) smaller, slower to write).
    #[arg(long, value_name = "none|zstd")]
    pub log_compression: Option<LogCompression>,
    /// Write no MCAP log (for timing the simulation alone).
    #[arg(long, hide = true)]
    pub no_log: bool,
    /// Allow the scenes' `kind = "external"` controllers to start their programs (in the
    /// scene file's folder). Without it such a scene is refused before any work.
    #[arg(long)]
    pub allow_external: bool,
    /// Stream the runs live to the Foxglove app through a WebSocket server on ADDR
    /// (default 127.0.0.1:8765, loopback only; port 0: any free port). Put it after the
    /// scenes, or give ADDR. Needs a flexarm built with the cargo feature `live`.
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = DEFAULT_ADDR
    )]
    pub live: Option<std::net::SocketAddr>,
    /// With --live: pace the simulation to wall-clock time (= --speed 1).
    #[arg(long, requires = "live")]
    pub realtime: bool,
    /// With --live: pace the simulation at X simulated seconds per wall-clock second.
    #[arg(long, value_name = "X", requires = "live", conflicts_with = "realtime")]
    pub speed: Option<f64>,
    /// With --live: hold each scene's first message until a client has subscribed.
    #[arg(long, requires = "live")]
    pub live_wait_client: bool,
    /// With --live: keep the server open S seconds after the last scene.
    #[arg(long, value_name = "S", requires = "live", default_value_t = 0.0)]
    pub live_linger: f64,
}

fn mcap_path(out_dir: &Path, scene_path: &Path) -> PathBuf {
    let stem = scene_path
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
    out_dir.join(format!("{stem}.mcap"))
}

/// Runs `flexarm run`.
///
/// # Errors
/// An invalid scene (one line with file:line:col, before anything is written), a failed
/// pipeline step or log, or an interruption by SIGINT, SIGTERM or SIGHUP (after the partial
/// log has been finished under its own name).
pub fn run(args: &RunArgs) -> Result<u8> {
    // Installed first: a signal during planning already takes the graceful path.
    let stop = stop_flag();
    let options = args.limits.options(args.backend)?;
    let mut scenes = args
        .scenes
        .iter()
        .map(|p| LoadedScene::load_with(p, &options))
        .collect::<Result<Vec<_>, _>>()?;
    for loaded in &mut scenes {
        apply_log_flags(args, loaded)?;
    }
    let paths: Vec<PathBuf> = args
        .scenes
        .iter()
        .map(|p| mcap_path(&args.out_dir, p))
        .collect();
    for (i, p) in paths.iter().enumerate() {
        if paths[..i].contains(p) {
            bail!(
                "{}: two scenes would write the same log {}; run them separately or rename one",
                args.scenes[i].display(),
                p.display()
            );
        }
    }
    // The folder is checked for writing before any simulation; a run that fails leaves no
    // folder it created behind.
    let out_dir = OutDir::prepare(&args.out_dir)?;
    if stop.load(Ordering::SeqCst) {
        out_dir.discard_if_empty();
        bail!("interrupted before any simulation");
    }
    // The server starts once the scenes are known to be valid (a bad scene opens no port).
    let live = match args.live {
        Some(addr) => Some(LiveServer::start(
            LiveOptions {
                addr,
                speed: if args.realtime { Some(1.0) } else { args.speed },
                wait_client: args.live_wait_client,
                linger_s: args.live_linger,
            },
            stop,
        )?),
        None => None,
    };
    let result = run_all(args, &scenes, &paths, stop, live.as_ref());
    if result.is_err() {
        out_dir.discard_if_empty();
    }
    if let Some(live) = live {
        live.close();
    }
    result
}

/// The `--log-rate-hz`, `--pose-rate-hz` and `--log-encoding` overrides, checked like the
/// scene's `[log]` fields.
fn apply_log_flags(args: &RunArgs, loaded: &mut LoadedScene) -> Result<()> {
    let log = &mut loaded.plan.log;
    if let Some(hz) = args.log_rate_hz {
        log.signal_rate_hz = hz;
    }
    if let Some(hz) = args.pose_rate_hz {
        log.pose_rate_hz = hz;
    }
    if let Some(e) = args.log_encoding {
        log.encoding = e;
    }
    if let Some(c) = args.log_compression {
        log.compression = c;
    }
    if let Err((field, msg)) = log.check(loaded.plan.sim.dt_s) {
        let flag = if field == "signal_rate_hz" {
            "--log-rate-hz"
        } else {
            "--pose-rate-hz"
        };
        bail!(
            "{flag} (or [log] {field} of {}): {msg}",
            loaded.path.display()
        );
    }
    Ok(())
}

fn run_all(
    args: &RunArgs,
    scenes: &[LoadedScene],
    paths: &[PathBuf],
    stop: &'static AtomicBool,
    live: Option<&LiveServer>,
) -> Result<u8> {
    let mut code = EXIT_OK;
    for (loaded, mcap) in scenes.iter().zip(paths) {
        clean_stale_temps(mcap);
        let scene_path = &loaded.path;
        let plan = &loaded.plan;
        let bar = SceneProgress::new(scene_path.display().to_string(), plan.total_samples());
        let tick = |n: u64| bar.tick(n);
        let phase = |p: Phase<'_>| bar.phase(p);
        // The log is streamed while the runs are simulated (to the MCAP file and, with
        // --live, to the server), then finished (metadata, rename).
        let mut mcap_log = if args.no_log {
            None
        } else {
            Some(
                logging::create(mcap, plan)
                    .with_context(|| format!("{}: cannot write the log", scene_path.display()))?,
            )
        };
        let scene_dir = flexarm_external::scene_dir(scene_path);
        let mut live_sink = live.map(LiveServer::scene_sink);
        let report = {
            let mut sinks: Vec<&mut dyn LogSink> = Vec::new();
            if let Some(l) = mcap_log.as_mut() {
                sinks.push(l);
            }
            if let Some(l) = live_sink.as_mut() {
                sinks.push(l);
            }
            let streamed = !sinks.is_empty();
            let mut tee = Tee(sinks);
            let observer = std::sync::Mutex::new(LogObserver::new(&mut tee));
            let options = RunOptions {
                backend: args.backend,
                threads: cores(),
                stop: Some(stop),
                progress: Some(&tick),
                phase: Some(&phase),
                log: streamed.then_some(&observer as &std::sync::Mutex<dyn Observer>),
                external_dir: args.allow_external.then_some(scene_dir.as_path()),
                designs: &loaded.designs,
            };
            pipeline::run_scene(plan, &options)
                .with_context(|| format!("{}: run failed", scene_path.display()))?
        };
        bar.message("log");
        // The live sink gets the expectations too; dropping it unadvertises the scene's
        // channels.
        if let Some(mut l) = live_sink {
            let (next, end_ns) = (l.next_channel(), l.last_time_ns());
            let interrupted = report.interrupted || stop.load(Ordering::SeqCst);
            logging::write_records(&mut l, next, end_ns, loaded, &report, interrupted)
                .with_context(|| format!("{}: live stream", scene_path.display()))?;
        }
        let log = match mcap_log {
            Some(log) => logging::finish(log, mcap, loaded, &report, Some(stop))
                .with_context(|| format!("{}: cannot write the log", scene_path.display()))?,
            None => flexarm_log::FinishedLog {
                path: PathBuf::from("(no log)"),
                size_bytes: 0,
                message_count: 0,
                channel_count: 0,
            },
        };
        bar.finish();
        if args.json {
            // JSON Lines: one compact object per scene, printed as soon as it is done.
            crate::outln!(
                "{}",
                serde_json::to_string(&to_json(scene_path, &report, &log.path))?
            );
        } else {
            print_tables(loaded, &report);
            crate::outln!(
                "MCAP: {} ({:.1} MB, {} messages, {} channels)",
                log.path.display(),
                log.size_bytes as f64 / 1e6,
                log.message_count,
                log.channel_count
            );
            crate::outln!();
        }
        if report.interrupted || stop.load(Ordering::SeqCst) {
            bail!(
                "interrupted: the runs were cut short; the partial log is {} ({} untouched)",
                log.path.display(),
                mcap.display()
            );
        }
        if !report.all_ok() {
            code = EXIT_EXPECTATION_FAILED;
        }
    }
    Ok(code)
}

/// The JSON object of one scene's run.
#[must_use]
pub fn to_json(scene_path: &Path, report: &SceneRun, mcap: &Path) -> Value {
    json!({
        "scene": scene_path.display().to_string(),
        "backend": report.backend.as_str(),
        "identification": pipeline::identification_json(&report.ident),
        "designs": report.designs.iter().map(pipeline::design_json).collect::<Vec<_>>(),
        "runs": report.runs.iter().map(pipeline::run_json).collect::<Vec<_>>(),
        "expectations": report.expectations.iter().map(pipeline::expectation_json).collect::<Vec<_>>(),
        "interrupted": report.interrupted,
        "mcap": mcap.display().to_string(),
    })
}

/// The nominal modes above Nyquist that the analysed loops left out (once), with each
/// design's small-gain certificate.
fn print_analysis_notes(r: &SceneRun) {
    let omitted: Vec<(&str, &flexarm_scenario::design::AboveNyquist)> = r
        .designs
        .iter()
        .filter_map(|d| {
            let o = d.analysis.as_ref()?.omitted_above_nyquist.as_ref()?;
            Some((d.name.as_str(), o))
        })
        .collect();
    let Some((_, first)) = omitted.first() else {
        return;
    };
    crate::outln!("  note: {}", first.band);
    let certificates: Vec<String> = omitted
        .iter()
        .map(|(name, o)| format!("`{name}` max |T|·|F − 1| = {:.3e}", o.certificate))
        .collect();
    crate::outln!(
        "  note: the stability verdicts hold for the full plant by small gain: {}",
        certificates.join(", ")
    );
}

/// A table value with `prec` decimals; from 1e6 on in scientific form (the columns hold
/// nine characters: a 1e300 step's IAE printed 300 digits).
fn fmt(x: Option<f64>, prec: usize) -> String {
    match x {
        Some(v) if v.is_finite() && v.abs() >= 1e6 => format!("{v:.3e}"),
        Some(v) if v.is_finite() => format!("{v:.prec$}"),
        _ => "—".into(),
    }
}

fn print_tables(loaded: &LoadedScene, r: &SceneRun) {
    let plan = &loaded.plan;
    crate::outln!("Scene {}", loaded.path.display());
    if let Some(d) = &plan.description {
        crate::outln!("  {d}");
    }
    crate::outln!(
        "  backend {}, dt {} s, {} substeps, seed {}",
        r.backend.as_str(),
        plan.sim.dt_s,
        plan.sim.substeps,
        plan.sim.seed
    );
    crate::outln!();
    match &r.ident.comparison {
        Some(_) => {
            crate::outln!("Identified vs nominal and the simulated plant");
            super::identify::print_identification(&r.ident);
        }
        None => {
            let m = &r.ident.nominal;
            crate::outln!("Model: the plant's nominal model (no identification experiment)");
            crate::outln!(
                "  K = {:.6}, Td = {:.6} s, motor ω0 = {:.4} rad/s ζ0 = {:.4}",
                m.gain,
                m.delay_s,
                m.motor.freq_rad_s,
                m.motor.damping
            );
            for (i, f) in m.modes.iter().enumerate() {
                crate::outln!(
                    "  mode {}: ω̃ = {:.4} rad/s ζ̃ = {:.4}, ω = {:.4} rad/s ζ = {:.4}",
                    i + 1,
                    f.antiresonance_rad_s,
                    f.antiresonance_damping,
                    f.resonance_rad_s,
                    f.resonance_damping
                );
            }
        }
    }
    crate::outln!();
    crate::outln!("Controllers (margins on the nominal plant model, exact delay)");
    crate::outln!(
        "  {:<18} {:<9} {:>8} {:>8} {:>8} {:>10} {:>7} {:>8} {:>8} {:>7}  verdict",
        "name",
        "kind",
        "K̂",
        "T̂d (s)",
        "b",
        "c / Tr",
        "d",
        "GM",
        "PM (°)",
        "VM"
    );
    for d in &r.designs {
        let (kind, b, c, dd, extra) = match &d.kind {
            DesignKind::Proposed(s) => (
                "proposed",
                fmt(Some(s.b()), 4),
                fmt(Some(s.c()), 4),
                fmt(Some(s.d()), 4),
                format!("prefilter τ = {} s", fmt(s.prefilter_tau_s(), 4)),
            ),
            DesignKind::Baseline(t) => (
                "baseline",
                "—".into(),
                fmt(Some(t.tr_s), 3),
                "—".into(),
                format!("K0 = {:.4}, Td = {:.4} s, N = {}", t.k0, t.td_s, t.n),
            ),
            DesignKind::Pid(p) => (
                "pid",
                "—".into(),
                "—".into(),
                "—".into(),
                format!(
                    "kp = {}, ki = {}, kd = {}, tf = {} s, b = {}, c = {}",
                    p.kp, p.ki, p.kd, p.tf_s, p.b, p.c
                ),
            ),
            DesignKind::ContinuousLti(l) => (
                "lti",
                "—".into(),
                "—".into(),
                "—".into(),
                format!("continuous, delay {} s, {:?}", l.delay_s, l.method),
            ),
            DesignKind::DiscreteLti(l) => (
                "lti",
                "—".into(),
                "—".into(),
                "—".into(),
                format!(
                    "discrete, delay {} samples; largest closed-loop |z| {}; margins of the sampled loop",
                    l.delay_samples,
                    d.analysis
                        .as_ref()
                        .and_then(|a| a.spectral_radius_text())
                        .unwrap_or_else(|| "—".into())
                ),
            ),
            DesignKind::External(x) => (
                "external",
                "—".into(),
                "—".into(),
                "—".into(),
                format!("`{}`: no model, no margins", x.command_line()),
            ),
        };
        let a = d.analysis.as_ref();
        let m = a.map(|a| &a.margins);
        // Margins of an unstable loop read "—", the verdict says why (crate `verdict`).
        let v = a.map_or(LoopVerdict::continuous(None), LoopVerdict::of_analysis);
        crate::outln!(
            "  {:<18} {:<9} {:>8.4} {:>8.4} {:>8} {:>10} {:>7} {:>8} {:>8} {:>7}  {} (DM {} s; {}{})",
            d.name,
            kind,
            d.model.gain,
            d.model.delay_s,
            b,
            c,
            dd,
            v.margin(m.and_then(|m| m.gm()), |x| fmt(Some(x), 3)),
            v.margin(m.and_then(|m| m.pm_deg()), |x| fmt(Some(x), 2)),
            v.margin(m.map(|m| m.vector_margin), |x| fmt(Some(x), 4)),
            v.verdict_text(),
            v.margin(m.and_then(|m| m.dm_s()), |x| fmt(Some(x), 4)),
            extra,
            if d.ignores_flexible_modes {
                "; flexible modes ignored"
            } else {
                ""
            }
        );
    }
    print_analysis_notes(r);
    crate::outln!();
    crate::outln!("Runs");
    crate::outln!(
        "  {:<18} {:<22} {:<9} {:>10} {:>9} {:>8} {:>9} {:>9} {:>10} {:>11}",
        "controller",
        "case",
        "stable",
        "settle (s)",
        "overshoot",
        "rise (s)",
        "IAE",
        "peak",
        "recover(s)",
        "residual"
    );
    for run in &r.runs {
        let m = &run.metrics;
        let status = if run.stable {
            "yes".to_string()
        } else if let Some((t, _)) = run.diverged() {
            format!("DIVERGED@{t:.1}s")
        } else if run.growing {
            "NO (grows)".into()
        } else {
            "NO".into()
        };
        let is_step = run.kind == CaseKind::Step;
        crate::outln!(
            "  {:<18} {:<22} {:<9} {:>10} {:>9} {:>8} {:>9} {:>9} {:>10} {:>11}{}",
            run.controller,
            run.case,
            status,
            fmt(m.settling_time_s, 3),
            if is_step {
                format!("{} %", fmt(m.overshoot_pct, 2))
            } else {
                "".into()
            },
            fmt(m.rise_time_s, 3),
            fmt(m.iae, 4),
            fmt(m.disturbance_peak, 4),
            fmt(m.recovery_time_s, 2),
            m.residual
                .map_or_else(|| "—".into(), |v| format!("{v:.3e}")),
            if run.interrupted {
                " (interrupted)"
            } else {
                ""
            }
        );
    }
    let sensor = &plan.plant.sensor;
    if !sensor.is_exact() {
        // The table above is of the true hub rate; the noisy measurement's own metrics.
        crate::outln!(
            "  (metrics of the true hub rate; on the measured output, sensor noise σ = {} \
             rad/s, quantum {} rad/s:)",
            sensor.noise_std_rad_s,
            sensor.quantum_rad_s
        );
        for run in &r.runs {
            let m = &run.measured;
            crate::outln!(
                "  {:<18} {:<22} {:<9} {:>10} {:>9} {:>8} {:>9} {:>9} {:>10} {:>11}",
                run.controller,
                run.case,
                "measured",
                fmt(m.settling_time_s, 3),
                if run.kind == CaseKind::Step {
                    format!("{} %", fmt(m.overshoot_pct, 2))
                } else {
                    "".into()
                },
                fmt(m.rise_time_s, 3),
                fmt(m.iae, 4),
                fmt(m.disturbance_peak, 4),
                fmt(m.recovery_time_s, 2),
                m.residual
                    .map_or_else(|| "—".into(), |v| format!("{v:.3e}"))
            );
        }
    }
    crate::outln!();
    if r.expectations.is_empty() {
        crate::outln!("Expectations: none");
    } else {
        crate::outln!("Expectations");
        for e in &r.expectations {
            crate::outln!(
                "  {:<4} {}  (value {}, limit {})",
                if e.ok { "ok" } else { "FAIL" },
                e.name,
                e.value_text(),
                e.limit_text()
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fmt;

    #[test]
    fn table_values_switch_to_scientific_from_1e6() {
        assert_eq!(fmt(Some(1.23456), 2), "1.23");
        assert_eq!(fmt(Some(999_999.0), 1), "999999.0");
        assert_eq!(fmt(Some(2.6466e300), 4), "2.647e300");
        assert_eq!(fmt(Some(-1e6), 4), "-1.000e6");
        assert_eq!(fmt(Some(f64::NAN), 4), "—");
        assert_eq!(fmt(None, 4), "—");
    }
}
