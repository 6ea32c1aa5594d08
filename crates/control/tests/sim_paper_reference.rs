//! The paper's time-domain figures on the linear simulator at dt = 1 ms, against the
//! recomputed values of `docs/paper-reference.md`.
//!
//! Proposed controller: the paper's design (`DesignParams::paper()`: a = 1, e = f = 2,
//! ωd = 1.5 rad/s, K̂ = 20, T̂d = 0.2 s) with
//! `ε = 1 ms` so that `R̂ε⁻¹` is proper; with `ε = 0.1 ms` the settling times move by less
//! than 3 ms. Baseline: the reconstructed Mataušek–Micić controller, default tuning.
//! A mismatch here means the discretisation, the sample timing of the loop or the
//! controller structure changed: the tolerances are those of the reference notes.

use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::metrics::{
    overshoot_pct, peak_deviation, residual_half_peak_to_peak, residual_max_abs, settling_time_s,
};
use flexarm_control::realtime::{DiscreteBaseline, DiscreteSmith};
use flexarm_control::sim::{LinearLoop, Scenario, SimResult};
use flexarm_control::{BaselineTuning, PlantModel};

const DT_S: f64 = 1e-3;
const EPSILON_S: f64 = 1e-3;

fn proposed(prefilter: Prefilter) -> DiscreteSmith {
    let params = DesignParams {
        epsilon_s: EPSILON_S,
        prefilter,
        ..DesignParams::paper()
    };
    let design = SmithDesign::new(&params).expect("paper design");
    DiscreteSmith::from_design(&design, DT_S, None).expect("realisable")
}

fn paper_prefilter() -> Prefilter {
    Prefilter::TimeConstant { tau_s: 1.0 / 0.355 }
}

fn baseline() -> DiscreteBaseline {
    let tuning = BaselineTuning::default_for(20.0, 0.2).expect("tuning");
    DiscreteBaseline::new(&tuning, DT_S, None).expect("baseline")
}

fn run(
    plant: &PlantModel,
    c: &mut dyn flexarm_control::realtime::RealTimeController,
    s: &Scenario,
) -> SimResult {
    let mut lp = LinearLoop::new(plant, DT_S).expect("whole-sample delay");
    let r = lp.run(c, s).expect("valid scenario");
    assert!(!r.diverged(), "{:?}", r.outcome);
    r
}

fn settling(r: &SimResult) -> f64 {
    settling_time_s(&r.t_s, &r.y, 1.0, 0.02)
        .expect("valid")
        .expect("settles")
}

#[test]
fn proposed_setpoint_with_prefilter_settles_in_7_19_s_without_overshoot() {
    let r = run(
        &PlantModel::paper(),
        &mut proposed(paper_prefilter()),
        &Scenario::setpoint_step(30.0),
    );
    let ts = settling(&r);
    assert!((ts - 7.19).abs() <= 0.15, "settling {ts} s");
    let os = overshoot_pct(&r.y, 0.0, 1.0).expect("valid");
    assert!(os < 0.1, "overshoot {os} %");
}

#[test]
fn proposed_setpoint_without_prefilter_settles_in_7_61_s_with_18_6_pct_overshoot() {
    let r = run(
        &PlantModel::paper(),
        &mut proposed(Prefilter::None),
        &Scenario::setpoint_step(30.0),
    );
    let ts = settling(&r);
    assert!((ts - 7.61).abs() <= 0.15, "settling {ts} s");
    let os = overshoot_pct(&r.y, 0.0, 1.0).expect("valid");
    assert!((os - 18.6).abs() <= 0.5, "overshoot {os} %");
}

#[test]
fn baseline_setpoint_settles_in_13_1_s() {
    let r = run(
        &PlantModel::paper(),
        &mut baseline(),
        &Scenario::setpoint_step(30.0),
    );
    let ts = settling(&r);
    assert!((ts - 13.1).abs() <= 0.15, "settling {ts} s");
}

#[test]
fn both_reject_a_constant_input_disturbance() {
    let s = Scenario::input_step(60.0, 1.0);
    let p = run(&PlantModel::paper(), &mut proposed(Prefilter::None), &s);
    let peak = peak_deviation(&p.t_s, &p.y, 0.0).expect("valid").value;
    assert!((peak - 10.29).abs() <= 0.01 * 10.29, "proposed peak {peak}");
    let res = residual_max_abs(&p.t_s, &p.y, 0.0, 10.0).expect("valid");
    assert!(res < 1e-9, "proposed residual {res}");

    let b = run(&PlantModel::paper(), &mut baseline(), &s);
    let peak = peak_deviation(&b.t_s, &b.y, 0.0).expect("valid").value;
    assert!((peak - 6.76).abs() <= 0.01 * 6.76, "baseline peak {peak}");
    let res = residual_max_abs(&b.t_s, &b.y, 0.0, 10.0).expect("valid");
    assert!(res < 1e-4, "baseline residual {res}");
}

#[test]
fn only_the_proposed_controller_rejects_the_sinusoidal_disturbance() {
    let s = Scenario::input_sine(60.0, 1.0, 1.5);
    let p = run(&PlantModel::paper(), &mut proposed(Prefilter::None), &s);
    let peak = peak_deviation(&p.t_s, &p.y, 0.0).expect("valid").value;
    assert!((peak - 6.36).abs() <= 0.01 * 6.36, "proposed peak {peak}");
    // Reference 0.0089 over the last 10 s of 60 s, decaying. The discrete controller keeps
    // its poles exactly at e^{±jωd dt} (internal-model correction of the window), so the
    // sinusoid is rejected down to rounding: without the correction the residual would stay
    // at ≈ 8.9e-3 for ever.
    let res = residual_half_peak_to_peak(&p.t_s, &p.y, 10.0).expect("valid");
    assert!(res < 1e-6, "proposed residual {res}");

    let b = run(&PlantModel::paper(), &mut baseline(), &s);
    let peak = peak_deviation(&b.t_s, &b.y, 0.0).expect("valid").value;
    assert!((peak - 8.33).abs() <= 0.01 * 8.33, "baseline peak {peak}");
    let res = residual_half_peak_to_peak(&b.t_s, &b.y, 10.0).expect("valid");
    assert!((res - 7.66).abs() <= 0.05 * 7.66, "baseline residual {res}");
}

/// Fig. 11: the controller ignores the flexible modes (`R̂ = 1`) and uses K̂ = 20,
/// T̂d = 0.2 s; the plant has R0, K = 25 and Td = 0.25 s.
fn mismatched_plant() -> PlantModel {
    PlantModel {
        gain: 25.0,
        delay_s: 0.25,
        ..PlantModel::paper()
    }
}

#[test]
fn fig11_proposed_settles_despite_the_mismatch() {
    let params = DesignParams {
        r0_hat: None,
        prefilter: paper_prefilter(),
        ..DesignParams::paper()
    };
    let design = SmithDesign::new(&params).expect("design");
    let mut c = DiscreteSmith::from_design(&design, DT_S, None).expect("realisable");
    let r = run(&mismatched_plant(), &mut c, &Scenario::setpoint_step(60.0));
    let ts = settling(&r);
    assert!((ts - 8.5).abs() <= 0.2, "settling {ts} s");
    let tail = residual_max_abs(&r.t_s, &r.y, 1.0, 10.0).expect("valid");
    assert!(tail < 1e-4, "{tail}");
}

#[test]
fn fig11_baseline_diverges_with_a_growing_oscillation() {
    let r = run(
        &mismatched_plant(),
        &mut baseline(),
        &Scenario::setpoint_step(120.0),
    );
    // max |y − 1| over the 2 s before t.
    let dev = |t: f64| {
        let end = (t / DT_S).round() as usize;
        r.y[end - 2000..=end]
            .iter()
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let (d20, d60, d90, d120) = (dev(20.0), dev(60.0), dev(90.0), dev(120.0));
    assert!(d20 < 0.02, "{d20}");
    assert!(d60 < d90 && d90 < d120, "{d60} {d90} {d120}");
    assert!(d120 > 20.0 * d20, "{d20} → {d120}");
}
