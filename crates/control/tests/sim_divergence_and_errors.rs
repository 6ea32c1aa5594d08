//! The linear loop refuses what it cannot simulate exactly and stops a diverging run
//! before the offending sample (every kept sample is finite).

use flexarm_control::PlantModel;
use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::realtime::{DiscreteSmith, RealTimeController};
use flexarm_control::sim::{LinearLoop, Outcome, Scenario};

fn smith(dt_s: f64) -> DiscreteSmith {
    let params = DesignParams {
        epsilon_s: 1e-3,
        prefilter: Prefilter::None,
        ..DesignParams::paper()
    };
    let design = SmithDesign::new(&params).expect("design");
    DiscreteSmith::from_design(&design, dt_s, None).expect("realisable")
}

#[test]
fn an_unstable_loop_is_stopped_and_reported() {
    // K/K̂ = 5 is beyond the gain margin (≈ 3).
    let plant = PlantModel {
        gain: 100.0,
        ..PlantModel::paper()
    };
    let mut lp = LinearLoop::new(&plant, 1e-3).expect("loop");
    let mut c = smith(1e-3);
    let scenario = Scenario {
        divergence_bound: 1e3,
        ..Scenario::setpoint_step(120.0)
    };
    let r = lp.run(&mut c, &scenario).expect("run");
    let Outcome::Diverged { time_s, value, .. } = r.outcome else {
        panic!("expected divergence, got {:?}", r.outcome);
    };
    assert!(value.abs() > 1e3 && value.is_finite());
    assert!(time_s < 120.0);
    assert_eq!(r.t_s.len(), r.y.len());
    assert_eq!(r.t_s.len(), r.signals[0].len());
    // The offending sample is not kept: every kept sample is finite and within the bound.
    assert!((r.t_s[r.t_s.len() - 1] - (time_s - 1e-3)).abs() < 1e-12);
    assert!(
        r.y.iter()
            .chain(&r.u)
            .all(|v| v.is_finite() && v.abs() <= 1e3)
    );
    assert!(r.signals.iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn a_stable_loop_completes_with_every_sample() {
    let mut lp = LinearLoop::new(&PlantModel::paper(), 1e-3).expect("loop");
    let mut c = smith(1e-3);
    let r = lp.run(&mut c, &Scenario::setpoint_step(2.0)).expect("run");
    assert_eq!(r.outcome, Outcome::Completed);
    assert_eq!(r.t_s.len(), 2001);
    // The plant delay: nothing reaches the output before Td = 0.2 s.
    assert!(r.y[..=200].iter().all(|&y| y == 0.0));
    assert!(r.y[201] != 0.0);
    assert_eq!(r.signal_names, c.signal_names());
}

#[test]
fn mismatched_sample_times_and_fractional_delays_are_errors() {
    let mut lp = LinearLoop::new(&PlantModel::paper(), 1e-3).expect("loop");
    let err = lp
        .run(&mut smith(2e-3), &Scenario::setpoint_step(1.0))
        .expect_err("dt mismatch");
    assert!(err.to_string().contains("dt_s"), "{err}");
    let plant = PlantModel {
        delay_s: 0.2003,
        ..PlantModel::paper()
    };
    let err = LinearLoop::new(&plant, 1e-3).expect_err("fractional delay");
    assert!(err.to_string().contains("delay_s"), "{err}");
    let bad = Scenario {
        duration_s: -1.0,
        ..Scenario::setpoint_step(1.0)
    };
    assert!(lp.run(&mut smith(1e-3), &bad).is_err());
}
