//! `flexarm export`: the JSON round-trips into the same controller, and the C99 code
//! (compiled with the system `cc`) gives the Rust controller's torques to 1e-9 over 60 s at
//! 1 kHz, for a PID, a continuous transfer function (a state-space block) and a discrete
//! transfer function with a prefilter (the baseline's, 400 coefficients).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use flexarm_control::SplitMix64;
use flexarm_control::realtime::RealTimeController;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::design::design_controller;

mod common;

use common::flexarm;

fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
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
    design_controller(c, &loaded.plan.nominal, None)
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

const CASES: [(&str, &str); 3] = [
    ("pid.toml", "pid"),
    ("pid.toml", "pid_as_tf"),
    ("baseline_tf.toml", "baseline_tf"),
];

#[test]
fn the_json_round_trips_into_the_same_controller() {
    let dir = tempfile::tempdir().expect("tempdir");
    let u_in = inputs();
    for (file, name) in CASES {
        export(file, name, "json", dir.path());
        let text = std::fs::read_to_string(dir.path().join(format!("{name}.json"))).expect("json");
        let doc: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
        assert_eq!(doc["format"], flexarm_scenario::export::FORMAT);
        assert_eq!(doc["dt_s"], 0.001);
        assert!(doc["model"]["gain"].is_number(), "{name}: the model");
        let mut back = flexarm_scenario::export::controller_from_json(&doc).expect("reads back");
        let want = drive(reference(file, name).as_mut(), &u_in);
        let got = drive(back.as_mut(), &u_in);
        // serde_json's default float parser may round the last bit differently, so the
        // read-back coefficients agree to an ulp, not always bit for bit.
        let worst = want
            .iter()
            .zip(&got)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert_eq!(want.len(), got.len());
        assert!(
            worst <= 1e-12,
            "{name}: the JSON controller differs by {worst:e}"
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

#[test]
fn the_c_code_matches_the_rust_step_to_1e9_over_60_s() {
    if !have_cc() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let u_in = inputs();
    let mut text = String::with_capacity(u_in.len() * 48);
    for (r, y) in &u_in {
        text.push_str(&format!("{r:e} {y:e}\n"));
    }
    for (file, name) in CASES {
        export(file, name, "c", dir.path());
        let driver = dir.path().join(format!("drive_{name}.c"));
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
        let exe = dir.path().join(format!("drive_{name}"));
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
            .arg(dir.path().join(format!("{name}.c")))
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
        let feed = text.clone();
        let writer = std::thread::spawn(move || stdin.write_all(feed.as_bytes()));
        let out = child.wait_with_output().expect("driver output");
        writer.join().expect("writer").expect("written");
        let got: Vec<f64> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| l.parse().expect("a number"))
            .collect();
        let want = drive(reference(file, name).as_mut(), &u_in);
        assert_eq!(got.len(), want.len(), "{name}");
        let worst = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-9, "{name}: max |u_C − u_Rust| = {worst:e}");
        assert!(
            want.iter().any(|u| u.abs() > 1e-3),
            "{name}: the inputs excite it"
        );
    }
}

#[test]
fn a_builtin_design_is_refused_with_a_message() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = flexarm(&[
        "export",
        scene("baseline_tf.toml").to_str().expect("utf-8"),
        "--controller",
        "baseline",
        "--format",
        "json",
        "--out",
        dir.path().to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("kind \"baseline\""), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
}
