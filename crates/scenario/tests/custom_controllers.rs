//! The user's controller kinds on the shipped scenes: a PID on the paper's arm, the
//! built-in baseline written as a discrete transfer function (same metrics to 1e-6), the
//! PID's feedback written as a transfer function (same margins to 1e-9), and the external
//! Python PI against the same PI written as `pid` (same torques to 1e-9) — on both
//! backends, with the scenes' expectations; misbehaving external programs end the run with
//! a clear error within 5 s and leave no process behind.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use flexarm_control::analysis::{FreqGrid, OpenLoop};
use flexarm_control::realtime::PidSpec;
use flexarm_plant::Backend;
use flexarm_scenario::pipeline::{RunOptions, SceneRun, run_json, run_scene};
use flexarm_scenario::scene::Scene;
use flexarm_scenario::{Error, LoadedScene, ScenePlan};

fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
}

fn run(path: &Path, backend: Backend, allow: bool) -> Result<SceneRun, Error> {
    let loaded = LoadedScene::load(path).expect("valid scene");
    let dir = flexarm_external::scene_dir(path);
    run_scene(
        &loaded.plan,
        &RunOptions {
            backend: Some(backend),
            threads: 2,
            external_dir: allow.then_some(dir.as_path()),
            ..RunOptions::default()
        },
    )
}

fn assert_all_ok(r: &SceneRun, what: &str) {
    let failed: Vec<String> = r
        .expectations
        .iter()
        .filter(|e| !e.ok)
        .map(|e| {
            format!(
                "{} (value {}, limit {})",
                e.name,
                e.value_text(),
                e.limit_text()
            )
        })
        .collect();
    assert!(failed.is_empty() && r.all_ok(), "{what}: {failed:#?}");
}

fn python() -> bool {
    let ok = std::process::Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        println!("skipped: no python3 on PATH (the external controllers are Python programs)");
    }
    ok
}

/// Two numbers to `tol` (relative to max(1, |value|)); anything else exactly.
fn same_value(x: &serde_json::Value, y: &serde_json::Value, tol: f64, what: &str) {
    match (x.as_f64(), y.as_f64()) {
        (Some(x), Some(y)) => assert!(
            (x - y).abs() <= tol * x.abs().max(1.0),
            "{what} = {x} vs {y}"
        ),
        _ => assert_eq!(x, y, "{what}"),
    }
}

/// Compares every metric of two runs (same case) to `tol` (relative to max(1, |value|)).
fn same_metrics(r: &SceneRun, a: &str, b: &str, tol: f64) {
    for ra in r.runs.iter().filter(|x| x.controller == a) {
        let rb = r
            .runs
            .iter()
            .find(|x| x.controller == b && x.case == ra.case)
            .expect("same case");
        let va = run_json(ra);
        let vb = run_json(rb);
        let (va, vb) = (va.as_object().expect("obj"), vb.as_object().expect("obj"));
        assert!(!va.is_empty());
        for (k, x) in va {
            if k == "controller" {
                continue;
            }
            let y = &vb[k];
            // The measured output's metrics (a noisy or quantised sensor) to the same tolerance.
            match (x.as_object(), y.as_object()) {
                (Some(mx), Some(my)) => {
                    assert_eq!(mx.len(), my.len(), "{a} vs {b}, case {}: {k}", ra.case);
                    for (mk, x) in mx {
                        same_value(
                            x,
                            &my[mk],
                            tol,
                            &format!("{a} vs {b}, case {}: {k}.{mk}", ra.case),
                        );
                    }
                }
                _ => same_value(x, y, tol, &format!("{a} vs {b}, case {}: {k}", ra.case)),
            }
        }
        assert_eq!(ra.stable, rb.stable);
    }
}

#[test]
fn the_baseline_as_a_transfer_function_reproduces_the_builtin_baseline() {
    for backend in [Backend::Linear, Backend::Rapier] {
        let r = run(&scene("baseline_tf.toml"), backend, false).expect("runs");
        assert_all_ok(&r, &format!("baseline_tf.toml on {backend:?}"));
        same_metrics(&r, "baseline", "baseline_tf", 1e-6);
        // The torques too, sample by sample.
        for ra in r.runs.iter().filter(|x| x.controller == "baseline") {
            let rb = r
                .runs
                .iter()
                .find(|x| x.controller == "baseline_tf" && x.case == ra.case)
                .expect("case");
            let worst = ra
                .sim
                .u
                .iter()
                .zip(&rb.sim.u)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-9, "{}: |Δu| = {worst:e}", ra.case);
        }
    }
}

#[test]
fn pid_is_stable_on_the_paper_arm_and_its_tf_has_the_same_margins() {
    for backend in [Backend::Linear, Backend::Rapier] {
        let r = run(&scene("pid.toml"), backend, false).expect("runs");
        assert_all_ok(&r, &format!("pid.toml on {backend:?}"));
        if backend == Backend::Linear {
            let a = |n: &str| {
                r.designs
                    .iter()
                    .find(|d| d.name == n)
                    .and_then(|d| d.analysis.clone())
                    .expect("analysed")
            };
            let (p, t) = (a("pid"), a("pid_as_tf"));
            assert!(p.stability.is_stable() && t.stability.is_stable());
            let close = |x: Option<f64>, y: Option<f64>, what: &str| {
                let (x, y) = (x.expect(what), y.expect(what));
                assert!(
                    (x - y).abs() <= 1e-9 * x.abs().max(1.0),
                    "{what}: {x} vs {y}"
                );
            };
            close(p.margins.gm(), t.margins.gm(), "GM");
            close(p.margins.pm_deg(), t.margins.pm_deg(), "PM");
            close(p.margins.dm_s(), t.margins.dm_s(), "DM");
            close(
                Some(p.margins.vector_margin),
                Some(t.margins.vector_margin),
                "VM",
            );
            // And both equal the loop built by hand from the PID's parameters.
            let spec = PidSpec {
                torque_limit_nm: Some(2.0),
                tt_s: Some(1.0),
                ..PidSpec::new(0.1, 0.05, 0.02, 0.05)
            };
            let ol = OpenLoop::from_plant(&r.ident.nominal, &spec.feedback().expect("tf"))
                .expect("loop");
            let (m, _) = ol.margins_adaptive(&FreqGrid::adaptive()).expect("margins");
            close(m.gm(), p.margins.gm(), "GM by hand");
            close(m.pm_deg(), p.margins.pm_deg(), "PM by hand");
        }
    }
}

#[test]
fn the_discrete_transfer_function_gets_a_sampled_loop_verdict_and_margins() {
    let loaded = LoadedScene::load(&scene("baseline_tf.toml")).expect("valid");
    let r = run(&scene("baseline_tf.toml"), Backend::Linear, false).expect("runs");
    let d = r
        .designs
        .iter()
        .find(|d| d.name == "baseline_tf")
        .expect("design");
    let a = d.analysis.as_ref().expect("analysed");
    assert!(a.sampled && a.stability.is_stable());
    let b = r.designs[0].analysis.as_ref().expect("analysed");
    // The sampled loop of the same controller: close to the continuous analysis of the
    // built-in (the hold and the discretisation cost a little phase).
    let (gs, gc) = (a.margins.gm().expect("gm"), b.margins.gm().expect("gm"));
    assert!((gs - gc).abs() < 0.05 * gc, "GM {gs} vs {gc}");
    assert!((a.margins.vector_margin - b.margins.vector_margin).abs() < 0.02);
    assert_eq!(loaded.plan.controllers.len(), 2);
}

#[test]
fn the_external_python_pi_reproduces_the_pid() {
    if !python() {
        return;
    }
    let path = scene("external_pi.toml");
    // Refused without the user's permission, before any work.
    match run(&path, Backend::Linear, false) {
        Err(Error::ExternalNotAllowed { controller, .. }) => assert_eq!(controller, "external_pi"),
        other => panic!("expected ExternalNotAllowed, got {:?}", other.map(|_| ())),
    }
    for backend in [Backend::Linear, Backend::Rapier] {
        let r = run(&path, backend, true).expect("runs");
        assert_all_ok(&r, &format!("external_pi.toml on {backend:?}"));
        same_metrics(&r, "external_pi", "pi", 1e-9);
        for ra in r.runs.iter().filter(|x| x.controller == "pi") {
            let rb = r
                .runs
                .iter()
                .find(|x| x.controller == "external_pi" && x.case == ra.case)
                .expect("case");
            assert_eq!(ra.sim.u.len(), rb.sim.u.len());
            let worst = ra
                .sim
                .u
                .iter()
                .zip(&rb.sim.u)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 1e-9, "{}: |Δu| = {worst:e}", ra.case);
        }
    }
    assert_eq!(zombies(), Vec::<u32>::new());
}

/// Children of this process that are zombies (exited but not waited for).
fn zombies() -> Vec<u32> {
    let me = std::process::id();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    dir.filter_map(Result::ok)
        .filter_map(|e| {
            let stat = std::fs::read_to_string(e.path().join("stat")).ok()?;
            // pid (comm) state ppid …
            let rest = &stat[stat.rfind(')')? + 2..];
            let mut f = rest.split_whitespace();
            let state = f.next()?;
            let ppid: u32 = f.next()?.parse().ok()?;
            (ppid == me && state == "Z").then(|| e.file_name().to_string_lossy().parse().ok())?
        })
        .collect()
}

fn bad_scene(mode: &str) -> ScenePlan {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad_controller.py");
    let text = std::fs::read_to_string(scene("external_pi.toml"))
        .expect("read")
        .replace(
            r#"command = ["python3", "../examples/controllers/pi.py", "--kp", "0.1", "--ki", "0.05"]"#,
            &format!(r#"command = ["python3", "{}", "{mode}"]"#, fixture.display()),
        )
        .replace("duration_s = 30.0", "duration_s = 2.0");
    assert!(text.contains(mode));
    let s = Scene::parse(&text, "bad.toml").expect("parses");
    ScenePlan::new(&s).unwrap_or_else(|e| panic!("plans: {e:?}"))
}

#[test]
fn misbehaving_external_programs_end_the_run_within_five_seconds() {
    if !python() {
        return;
    }
    let dir = std::env::temp_dir();
    for (mode, says) in [
        ("sleep", "did not answer within 1 s"),
        ("exit", "exited"),
        ("garbage", "expected one number"),
        ("nan", "must be finite"),
        ("silent", "at the hello"),
        ("version", "flexarm-controller 1"),
        ("twice", "more than one line for an earlier one"),
        ("twice_apart", "more than one line for an earlier one"),
    ] {
        let plan = bad_scene(mode);
        let start = Instant::now();
        let r = run_scene(
            &plan,
            &RunOptions {
                backend: Some(Backend::Linear),
                threads: 1,
                external_dir: Some(&dir),
                ..RunOptions::default()
            },
        );
        let took = start.elapsed();
        let message = match r {
            Err(e @ Error::External { .. }) => e.to_string(),
            other => panic!(
                "{mode}: expected an external-controller error, got {:?}",
                other.map(|_| ())
            ),
        };
        assert!(took < Duration::from_secs(5), "{mode}: took {took:?}");
        assert!(message.contains("external_pi"), "{mode}: {message}");
        assert!(message.contains(says), "{mode}: {message}");
        if mode == "twice" {
            // Both lines came in one read: seen before the very next request.
            assert!(message.contains("at sample 4 "), "{mode}: {message}");
        } else if mode == "twice_apart" {
            // Seen at a later request (a look at the pipe every 64 samples, or a read that
            // got two lines at once), never before the fault.
            let sample: u64 = message
                .split("at sample ")
                .nth(1)
                .and_then(|r| r.split(' ').next())
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("{mode}: no sample in {message}"));
            assert!(sample >= 4, "{mode}: {message}");
        } else if mode != "silent" && mode != "version" {
            assert!(message.contains("at sample 3"), "{mode}: {message}");
        }
        if mode == "exit" {
            assert!(message.contains("giving up"), "stderr tail: {message}");
        }
        assert_eq!(zombies(), Vec::<u32>::new(), "{mode}");
    }
}
