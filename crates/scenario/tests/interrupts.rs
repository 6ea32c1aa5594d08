//! A raised stop flag ends a scene's own tuning (`tune = { … }`, looked at before every
//! evaluation) as it ends the other stages: `run_scene` returns an interrupted run soon
//! after, instead of finishing the search (300 designs and a 3-point trade-off curve in
//! `scenes/tuned_setpoint.toml`).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{Phase, RunOptions, run_scene};

#[test]
fn a_stop_during_a_scene_tuning_ends_the_run_as_interrupted() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/tuned_setpoint.toml");
    let loaded = LoadedScene::load(&path).expect("valid scene");
    let stop = AtomicBool::new(false);
    let designing = AtomicBool::new(false);
    let phase = |p: Phase<'_>| {
        if p == Phase::Design {
            designing.store(true, Ordering::SeqCst);
        }
    };
    let (run, after_stop) = std::thread::scope(|s| {
        let raised_at = s.spawn(|| {
            while !designing.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(5));
            }
            // Well inside the tuning of the first controller.
            std::thread::sleep(Duration::from_millis(200));
            stop.store(true, Ordering::SeqCst);
            Instant::now()
        });
        let run = run_scene(
            &loaded.plan,
            &RunOptions {
                backend: Some(Backend::Linear),
                threads: 2,
                stop: Some(&stop),
                phase: Some(&phase),
                ..RunOptions::default()
            },
        );
        let raised_at = raised_at.join().expect("the stopping thread");
        (run, raised_at.elapsed())
    });
    let run = run.expect("an interrupted run is a result");
    assert!(run.interrupted);
    assert!(run.runs.is_empty(), "no closed loop after the stop");
    assert!(
        after_stop < Duration::from_secs(3),
        "{after_stop:?} after the stop"
    );
}
