//! The protocol over a real pipe, with small `sh` programs.

use std::path::PathBuf;

use flexarm_control::realtime::RealTimeController;
use flexarm_external::{Error, ExternalController, ExternalSpec, scene_dir};

fn spec(script: &str) -> ExternalSpec {
    ExternalSpec {
        command: vec!["sh".into(), "-c".into(), script.into()],
        timeout_s: 1.0,
        dir: PathBuf::from("."),
    }
}

/// Answers the hello, then `u = 0.5` to every sample and `ok` to `reset`.
const CONSTANT: &str = r#"read hello; echo "flexarm-controller 1"
while read t r y; do
  case "$t" in end) exit 0 ;; reset) echo ok ;; *) echo 0.5 ;; esac
done"#;

#[test]
fn a_program_that_speaks_the_protocol_steps_resets_and_is_reaped() {
    let mut c = ExternalController::start("pi", &spec(CONSTANT), 1e-3, None).expect("starts");
    assert!(c.pid().is_some());
    for _ in 0..3 {
        assert_eq!(c.step(1.0, 0.25).to_bits(), 0.5f64.to_bits());
    }
    c.reset();
    assert_eq!(c.failure(), None);
    assert_eq!(c.step(1.0, 0.25).to_bits(), 0.5f64.to_bits());
    assert_eq!(c.dt_s().to_bits(), 1e-3f64.to_bits());
    drop(c);
}

#[test]
fn a_wrong_hello_is_a_start_error_naming_the_controller_and_the_answer() {
    let e = ExternalController::start("mine", &spec("read hello; echo hi"), 1e-3, None)
        .expect_err("wrong hello");
    assert!(matches!(e, Error::Start { .. }), "{e:?}");
    let message = e.to_string();
    assert!(message.contains("external controller `mine`"), "{message}");
    assert!(message.contains("answered \"hi\""), "{message}");
}

#[test]
fn a_missing_program_and_an_empty_command_are_start_errors() {
    let mut s = spec("");
    s.command = vec!["./no-such-program-flexarm".into()];
    let e = ExternalController::start("gone", &s, 1e-3, None).expect_err("missing");
    assert!(e.to_string().contains("cannot start"), "{e}");
    s.command.clear();
    let e = ExternalController::start("none", &s, 1e-3, None).expect_err("empty");
    assert!(e.to_string().contains("empty command"), "{e}");
}

#[test]
fn a_non_number_answer_fails_the_sample_with_nan() {
    let script = r#"read hello; echo "flexarm-controller 1"; while read l; do echo torque; done"#;
    let mut c = ExternalController::start("bad", &spec(script), 1e-3, None).expect("starts");
    assert!(c.step(1.0, 0.0).is_nan());
    let failure = c.failure().expect("a failure");
    assert!(failure.contains("at sample 0"), "{failure}");
    assert!(failure.contains("expected one number"), "{failure}");
    assert!(c.step(1.0, 0.0).is_nan(), "stays failed");
}

#[test]
fn a_scene_in_the_current_folder_runs_its_commands_there() {
    assert_eq!(
        scene_dir(std::path::Path::new("x.toml")),
        PathBuf::from(".")
    );
    assert_eq!(
        scene_dir(std::path::Path::new("scenes/x.toml")),
        PathBuf::from("scenes")
    );
}
