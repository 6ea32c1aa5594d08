//! `flexarm export`: the JSON round-trips into the same controller, and the C99 code
//! (compiled with the system `cc`) gives the Rust controller's torques to 1e-9 over 60 s at
//! 1 kHz, for a PID, a continuous transfer function (a state-space block), a discrete
//! transfer function with a prefilter (the baseline's, 400 coefficients), the proposed
//! design and the baseline (the paper's, and with a torque limit that is reached and a
//! fractional-sample window); a controller designed on the identified model is exported as
//! `run` designs it (the experiment run first).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use flexarm_control::SplitMix64;
use flexarm_control::realtime::RealTimeController;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::design::design_controller;

use crate::common;

use common::flexarm;

fn scene(name: &str) -> PathBuf {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name);
    if shipped.exists() {
        return shipped;
    }
    static LIMITED: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    assert_eq!(name, "limited.toml", "no scene {name}");
    LIMITED
        .get_or_init(|| {
            let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_export_limited.toml");
            std::fs::write(&p, limited_scene()).expect("scene written");
            p
        })
        .clone()
}

/// Fig. 3's scene with torque limits the inputs reach and a model delay of 200.5 samples
/// (the window's fractional tap).
fn limited_scene() -> String {
    let text = std::fs::read_to_string(scene("fig3_setpoint.toml")).expect("fig3");
    text.replace(
        "name = \"proposed\"\n",
        "name = \"proposed\"\ntorque_limit_nm = 0.4\ndelay_hat_s = 0.2005\n",
    )
    .replace(
        "name = \"baseline\"\n",
        "name = \"baseline\"\ntorque_limit_nm = 0.3\ndelay_hat_s = 0.2005\n",
    )
}

/// 60 s at 1 kHz of reference and measurement: steps, sines and seeded noise.
fn inputs() -> Vec<(f64, f64)> {
    let mut rng = SplitMix64::new(42);
    (0..60_000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let r = if t >= 1.0 { 1.0 } else { 0.0 } + 0.3 * (0.7 * t).sin();
            let noise = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let y = 0.8 * (1.0 - (-t / 3.0).exp()) + 0.05 * (13.0 * t).cos() + 0.01 * noise;
            (r, y)
        })
        .collect()
}

fn drive(c: &mut dyn RealTimeController, inputs: &[(f64, f64)]) -> Vec<f64> {
    c.reset();
    inputs.iter().map(|&(r, y)| c.step(r, y)).collect()
}

fn reference(scene_file: &str, name: &str) -> Box<dyn RealTimeController + Send> {
    let loaded = LoadedScene::load(&scene(scene_file)).expect("scene");
    let c = loaded
        .plan
        .controllers
        .iter()
        .find(|c| c.name == name)
        .expect("controller");
    design_controller(c, &loaded.plan.nominal, None, loaded.plan.sim.dt_s)
        .expect("design")
        .controller(loaded.plan.sim.dt_s)
        .expect("controller")
}

fn export(scene_file: &str, name: &str, format: &str, out: &Path) {
    let o = flexarm(&[
        "export",
        scene(scene_file).to_str().expect("utf-8"),
        "--controller",
        name,
        "--format",
        format,
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

const CASES: [(&str, &str); 7] = [
    ("pid.toml", "pid"),
    ("pid.toml", "pid_as_tf"),
    ("baseline_tf.toml", "baseline_tf"),
    ("fig3_setpoint.toml", "proposed"),
    ("fig3_setpoint.toml", "baseline"),
    ("limited.toml", "proposed"),
    ("limited.toml", "baseline"),
];

#[test]
fn the_json_round_trips_into_the_same_controller() {
    let dir = tempfile::tempdir().expect("tempdir");
    let u_in = inputs();
    for (file, name) in CASES {
        export(file, name, "json", dir.path());
        let text = std::fs::read_to_string(dir.path().join(format!("{name}.json"))).expect("json");
        let doc: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
        assert_eq!(doc["format"], flexarm_export::FORMAT);
        assert_eq!(doc["dt_s"], 0.001);
        assert!(doc["model"]["gain"].is_number(), "{name}: the model");
        let mut back = flexarm_export::controller_from_json(&doc).expect("reads back");
        let want = drive(reference(file, name).as_mut(), &u_in);
        let got = drive(back.as_mut(), &u_in);
        // The workspace parses floats with serde_json's `float_roundtrip`: the coefficients
        // read back exactly, so the controller steps bit for bit.
        let bits = |u: &[f64]| u.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert!(
            bits(&want) == bits(&got),
            "{name}: the JSON controller differs by up to {:e}",
            worst(&want, &got)
        );
    }
}

fn have_cc() -> bool {
    let ok = Command::new("cc")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        println!("skipped: no C compiler `cc` on PATH");
    }
    ok
}

/// Compiles the exported `DIR/NAME.c` with a driver and returns its torques for `inputs`.
fn c_torques(dir: &Path, name: &str, inputs: &[(f64, f64)]) -> Vec<f64> {
    let mut text = String::with_capacity(inputs.len() * 48);
    for (r, y) in inputs {
        text.push_str(&format!("{r:e} {y:e}\n"));
    }
    let driver = dir.join(format!("drive_{name}.c"));
    std::fs::write(
        &driver,
        format!(
            "#include <stdio.h>\n#include \"{name}.h\"\nint main(void)\n{{\n    \
             {name}_state s;\n    double r, y;\n    {name}_init(&s);\n    \
             while (scanf(\"%lf %lf\", &r, &y) == 2) {{\n        \
             printf(\"%.17g\\n\", {name}_step(&s, r, y));\n    }}\n    return 0;\n}}\n"
        ),
    )
    .expect("driver");
    let exe = dir.join(format!("drive_{name}"));
    let cc = Command::new("cc")
        .args([
            "-std=c99",
            "-pedantic",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-O2",
            "-o",
        ])
        .arg(&exe)
        .arg(&driver)
        .arg(dir.join(format!("{name}.c")))
        .arg("-lm")
        .output()
        .expect("cc runs");
    assert!(
        cc.status.success(),
        "{name}: cc failed: {}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let mut child = Command::new(&exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("driver runs");
    let mut stdin = child.stdin.take().expect("stdin");
    let writer = std::thread::spawn(move || stdin.write_all(text.as_bytes()));
    let out = child.wait_with_output().expect("driver output");
    writer.join().expect("writer").expect("written");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.parse().expect("a number"))
        .collect()
}

fn worst(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_c_code_matches_the_rust_step_to_1e9_over_60_s() {
    if !have_cc() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let u_in = inputs();
    for (file, name) in CASES {
        let sub = dir.path().join(file.trim_end_matches(".toml"));
        std::fs::create_dir_all(&sub).expect("dir");
        export(file, name, "c", &sub);
        let got = c_torques(&sub, name, &u_in);
        let want = drive(reference(file, name).as_mut(), &u_in);
        let w = worst(&got, &want);
        println!("{file} {name}: max |u_C − u_Rust| = {w:e}");
        assert!(w <= 1e-9, "{name}: max |u_C − u_Rust| = {w:e}");
        assert!(
            want.iter().any(|u| u.abs() > 1e-3),
            "{name}: the inputs excite it"
        );
    }
}

#[test]
fn the_c_code_matches_in_the_closed_loop_on_the_linear_paper_plant() {
    use flexarm_control::sim::{LinearLoop, Scenario, Signal};
    if !have_cc() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    // A set-point step at 1 s and an input-disturbance step at 30 s, 60 s.
    let scenario = Scenario {
        duration_s: 60.0,
        reference: Signal::Step {
            start_s: 1.0,
            amplitude: 1.0,
        },
        disturbance: Signal::Step {
            start_s: 30.0,
            amplitude: 0.5,
        },
        divergence_bound: Scenario::DEFAULT_BOUND,
    };
    for name in ["proposed", "baseline"] {
        let mut c = reference("fig3_setpoint.toml", name);
        let mut lp = LinearLoop::new(&flexarm_control::PlantModel::paper(), 1e-3).expect("loop");
        let run = lp.run(c.as_mut(), &scenario).expect("runs");
        assert!(!run.diverged(), "{name}");
        let io: Vec<(f64, f64)> = run.r.iter().copied().zip(run.y.iter().copied()).collect();
        assert!(io.len() >= 60_000);
        export("fig3_setpoint.toml", name, "c", dir.path());
        let got = c_torques(dir.path(), name, &io);
        let w = worst(&got, &run.u);
        println!("closed loop {name}: max |u_C − u_Rust| = {w:e}");
        assert!(w <= 1e-9, "{name}: max |u_C − u_Rust| = {w:e}");
    }
}

#[test]
fn the_limited_cases_reach_their_limits() {
    let u_in = inputs();
    for (name, limit) in [("proposed", 0.4), ("baseline", 0.3)] {
        let u = drive(reference("limited.toml", name).as_mut(), &u_in);
        let peak = u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert_eq!(peak, limit, "{name}");
        assert!(
            u.iter().filter(|v| v.abs() == limit).count() > 100,
            "{name}"
        );
    }
}

#[test]
fn an_identified_design_is_exported_as_the_run_designs_it() {
    use flexarm_scenario::pipeline;
    let dir = tempfile::tempdir().expect("tempdir");
    let file = scene("paper.toml");
    let o = flexarm(&[
        "export",
        file.to_str().expect("utf-8"),
        "--controller",
        "proposed",
        "--format",
        "json",
        "--backend",
        "linear",
        "--out",
        dir.path().to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("identification experiment on the linear backend"),
        "{err}"
    );
    assert!(err.contains("identified in"), "{err}");
    let text = std::fs::read_to_string(dir.path().join("proposed.json")).expect("json");
    let doc: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    assert_eq!(doc["model_source"]["kind"], "identified");
    assert_eq!(doc["model_source"]["backend"], "linear");
    assert_eq!(doc["model_source"]["seed"], 7);
    // The run's design: the same experiment, the same fit.
    let loaded = LoadedScene::load(&file).expect("scene");
    let plan = &loaded.plan;
    let ident = pipeline::identify(plan, flexarm_plant::Backend::Linear, None)
        .expect("identifies")
        .expect("not stopped");
    let index = plan
        .controllers
        .iter()
        .position(|c| c.name == "proposed")
        .expect("there");
    let design = pipeline::design_one(plan, &ident, &loaded.designs, index).expect("design");
    let identified = &ident.identified.as_ref().expect("an experiment").model;
    assert_eq!(&design.model, identified);
    assert_eq!(doc["model"]["gain"].as_f64(), Some(identified.gain));
    assert_ne!(
        identified.gain, plan.nominal.gain,
        "the fit is not the nominal model"
    );
    let u_in = inputs();
    let want = drive(
        design
            .controller(plan.sim.dt_s)
            .expect("controller")
            .as_mut(),
        &u_in,
    );
    let mut back = flexarm_export::controller_from_json(&doc).expect("reads back");
    assert_eq!(want, drive(back.as_mut(), &u_in));
}

fn export_fails(file: &str, name: &str) -> String {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = flexarm(&[
        "export",
        scene(file).to_str().expect("utf-8"),
        "--controller",
        name,
        "--format",
        "c",
        "--out",
        dir.path().to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn an_unknown_or_external_controller_is_refused_with_a_message() {
    let err = export_fails("fig3_setpoint.toml", "nope");
    assert!(
        err.contains("no controller `nope` (the scene has: proposed, baseline)"),
        "{err}"
    );
    let err = export_fails("external_pi.toml", "external_pi");
    assert!(err.contains("kind \"external\""), "{err}");
    assert!(err.contains("no discrete controller to export"), "{err}");
}
