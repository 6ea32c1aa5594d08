//! A torque limit bounds `u`, changes nothing while it is not reached, and does not wind up
//! the controllers (their internal models follow the torque actually applied).

use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::metrics::{overshoot_pct, settling_time_s};
use flexarm_control::realtime::{DiscreteBaseline, DiscreteSmith, RealTimeController};
use flexarm_control::sim::{LinearLoop, Scenario, SimResult};
use flexarm_control::{BaselineTuning, PlantModel};

const DT_S: f64 = 1e-3;

fn smith(limit: Option<f64>, prefilter: Prefilter) -> DiscreteSmith {
    let params = DesignParams {
        epsilon_s: 1e-3,
        prefilter,
        ..DesignParams::paper()
    };
    let design = SmithDesign::new(&params).expect("design");
    DiscreteSmith::from_design(&design, DT_S, limit).expect("realisable")
}

fn baseline(limit: Option<f64>) -> DiscreteBaseline {
    let tuning = BaselineTuning::default_for(20.0, 0.2).expect("tuning");
    DiscreteBaseline::new(&tuning, DT_S, limit).expect("baseline")
}

fn run(c: &mut dyn RealTimeController, s: &Scenario) -> SimResult {
    let mut lp = LinearLoop::new(&PlantModel::paper(), DT_S).expect("loop");
    lp.run(c, s).expect("run")
}

fn peak_u(r: &SimResult) -> f64 {
    r.u.iter().fold(0.0, |m, v| m.max(v.abs()))
}

#[test]
fn an_unreached_limit_changes_nothing() {
    let s = Scenario::input_step(30.0, 1.0);
    let free = run(&mut smith(None, Prefilter::None), &s);
    let limited = run(&mut smith(Some(2.0 * peak_u(&free)), Prefilter::None), &s);
    assert_eq!(free.y, limited.y);
    let free = run(&mut baseline(None), &s);
    let limited = run(&mut baseline(Some(2.0 * peak_u(&free))), &s);
    assert_eq!(free.y, limited.y);
}

#[test]
fn proposed_with_a_tight_limit_stays_bounded_and_still_settles() {
    // The unit input disturbance needs |u| = 1 in steady state (peak ≈ 1.19 unlimited).
    let s = Scenario::input_step(60.0, 1.0);
    let free = run(&mut smith(None, Prefilter::None), &s);
    assert!(peak_u(&free) > 1.15, "{}", peak_u(&free));
    let mut c = smith(Some(1.05), Prefilter::None);
    let r = run(&mut c, &s);
    assert!(peak_u(&r) <= 1.05 + 1e-12);
    let rec = flexarm_control::metrics::recovery_time_s(&r.t_s, &r.y, 0.0, 0.05)
        .expect("valid")
        .expect("recovers");
    assert!(rec < 40.0, "recovery {rec} s");
    // The controller reports the clipped and the unclipped torque.
    let pre = r.signal("u_unlimited").expect("logged");
    assert!(pre.iter().zip(&r.u).any(|(p, u)| (p - u).abs() > 1e-6));
}

#[test]
fn proposed_setpoint_under_saturation_does_not_wind_up() {
    // Without H the step asks for ≈ 10 N·m; limit it to 0.05 N·m.
    let s = Scenario::setpoint_step(60.0);
    let mut c = smith(Some(0.05), Prefilter::None);
    let r = run(&mut c, &s);
    assert!(peak_u(&r) <= 0.05 + 1e-12);
    let ts = settling_time_s(&r.t_s, &r.y, 1.0, 0.02)
        .expect("valid")
        .expect("settles");
    let os = overshoot_pct(&r.y, 0.0, 1.0).expect("valid");
    assert!(ts < 20.0 && os < 40.0, "settling {ts} s, overshoot {os} %");
}

#[test]
fn baseline_under_saturation_does_not_wind_up() {
    let s = Scenario::input_step(60.0, 1.0);
    let mut c = baseline(Some(1.2));
    let r = run(&mut c, &s);
    assert!(peak_u(&r) <= 1.2 + 1e-12);
    let rec = flexarm_control::metrics::recovery_time_s(&r.t_s, &r.y, 0.0, 0.05)
        .expect("valid")
        .expect("recovers");
    assert!(rec < 40.0, "recovery {rec} s");
}
