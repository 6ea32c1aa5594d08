//! `reset()` returns a controller to its initial state (identical reruns), and the logged
//! internal signals are consistent with the output.

use flexarm_control::BaselineTuning;
use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::realtime::{DiscreteBaseline, DiscreteSmith, RealTimeController};

fn smith() -> DiscreteSmith {
    let params = DesignParams {
        epsilon_s: 1e-3,
        prefilter: Prefilter::Auto,
        ..DesignParams::paper()
    };
    let design = SmithDesign::new(&params).expect("design");
    DiscreteSmith::from_design(&design, 1e-3, Some(3.0)).expect("realisable")
}

fn baseline() -> DiscreteBaseline {
    let tuning = BaselineTuning::default_for(20.0, 0.2).expect("tuning");
    DiscreteBaseline::new(&tuning, 1e-3, Some(3.0)).expect("baseline")
}

/// Drives the controller open loop with a fixed, deterministic input sequence.
fn trace(c: &mut dyn RealTimeController) -> Vec<f64> {
    (0..5000)
        .map(|k| {
            let t = f64::from(k) * 1e-3;
            c.step(1.0, 0.8 * (1.3 * t).sin() + 0.1 * t)
        })
        .collect()
}

#[test]
fn reset_gives_identical_reruns() {
    for c in [
        &mut smith() as &mut dyn RealTimeController,
        &mut baseline() as &mut dyn RealTimeController,
    ] {
        let first = trace(c);
        c.reset();
        let second = trace(c);
        assert_eq!(first, second);
        assert!(first.iter().any(|u| u.abs() > 1e-3));
    }
    let fresh = trace(&mut smith());
    let mut used = smith();
    trace(&mut used);
    used.reset();
    assert_eq!(trace(&mut used), fresh);
}

#[test]
fn smith_signals_are_consistent() {
    let mut c = smith();
    assert_eq!(c.signal_names().len(), 7);
    let mut s = [0.0; 7];
    for k in 0..300 {
        let y = 0.001 * f64::from(k);
        let u = c.step(1.0, y);
        c.signals(&mut s);
        let idx = |n: &str| c.signal_names().iter().position(|x| *x == n).expect(n);
        assert_eq!(s[idx("u")], u);
        assert!((s[idx("error")] - (s[idx("r_filtered")] - y)).abs() < 1e-15);
        // H = 1/(1 + τs) under a unit step: 0 ≤ H r < 1.
        assert!((0.0..1.0).contains(&s[idx("r_filtered")]));
    }
    // Writing into a short buffer is allowed.
    let mut short = [0.0; 2];
    c.signals(&mut short);
}

#[test]
fn baseline_signals_are_consistent() {
    let mut c = baseline();
    let mut s = [0.0; 7];
    let idx = |n: &str| c.signal_names().iter().position(|x| *x == n).expect(n);
    let (i_u, i_ur, i_m, i_e, i_d) = (
        idx("u"),
        idx("ur"),
        idx("m_output"),
        idx("model_error"),
        idx("ym0_delayed"),
    );
    for k in 0..500 {
        let y = 0.002 * f64::from(k);
        let u = c.step(1.0, y);
        c.signals(&mut s);
        assert_eq!(s[i_u], u);
        assert!((s[i_ur] - s[i_m] - u).abs() < 1e-12);
        assert!((s[i_e] - (y - s[i_d])).abs() < 1e-12);
    }
}
