//! The built-in controllers' discrete parts (`to_discrete`, what `flexarm export` writes)
//! rebuild the same controller bit for bit (`from_discrete`), with and without a torque
//! limit that is reached, with and without a prefilter and a fractional window; invalid
//! parts are refused with the field named.

use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::realtime::{
    BaselineDiscrete, DiscreteBaseline, DiscreteBlock, DiscreteSmith, RealTimeController,
    SmithDiscrete, WindowTaps,
};
use flexarm_control::{BaselineTuning, Error, SplitMix64};

/// 60 s at 1 kHz of reference and measurement: steps, sines and seeded noise.
fn inputs() -> Vec<(f64, f64)> {
    let mut rng = SplitMix64::new(3);
    (0..60_000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let r = if t >= 1.0 { 1.0 } else { 0.0 } + 0.3 * (0.7 * t).sin();
            let noise = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            (
                r,
                0.8 * (1.0 - (-t / 3.0).exp()) + 0.05 * (13.0 * t).cos() + 0.01 * noise,
            )
        })
        .collect()
}

fn drive(c: &mut dyn RealTimeController) -> Vec<u64> {
    inputs()
        .iter()
        .map(|&(r, y)| c.step(r, y).to_bits())
        .collect()
}

/// `back` (rebuilt from `c`'s parts) steps as `c` does, bit for bit, and a `limit`, if any,
/// is reached.
fn steps_alike(
    c: &mut dyn RealTimeController,
    back: &mut dyn RealTimeController,
    limit: Option<f64>,
    what: &str,
) {
    let want = drive(c);
    assert_eq!(want, drive(back), "{what}");
    if let Some(l) = limit {
        assert!(
            want.iter().any(|u| f64::from_bits(*u).abs() == l),
            "the limit is reached ({what})"
        );
    }
}

/// The name of the parameter an error is about (the test fails for another error).
fn invalid_name(e: Error) -> String {
    match e {
        Error::InvalidParameter { name, .. } => name,
        other => panic!("not an invalid parameter: {other}"),
    }
}

fn smith(limit: Option<f64>, prefilter: Prefilter, delay_s: f64) -> DiscreteSmith {
    let params = DesignParams {
        epsilon_s: 1e-3,
        prefilter,
        delay_hat_s: delay_s,
        ..DesignParams::paper()
    };
    let design = SmithDesign::new(&params).expect("design");
    DiscreteSmith::from_design(&design, 1e-3, limit).expect("realisable")
}

#[test]
fn the_proposed_controller_rebuilds_bit_for_bit() {
    for (limit, prefilter, delay_s) in [
        (None, Prefilter::None, 0.2),
        (Some(0.4), Prefilter::Auto, 0.2),
        (Some(0.4), Prefilter::Auto, 0.2004),
    ] {
        let mut c = smith(limit, prefilter, delay_s);
        let parts = c.to_discrete();
        assert_eq!(parts.prefilter.is_some(), prefilter == Prefilter::Auto);
        assert_eq!(parts.window.fraction > 0.0, delay_s != 0.2);
        let mut back = DiscreteSmith::from_discrete(&parts).expect("valid parts");
        assert_eq!(back.to_discrete(), parts);
        steps_alike(
            &mut c,
            &mut back,
            limit,
            &format!("{limit:?} {prefilter:?} {delay_s}"),
        );
    }
}

#[test]
fn the_baseline_rebuilds_bit_for_bit() {
    let tuning = BaselineTuning::default_for(20.0, 0.2005).expect("tuning");
    for limit in [None, Some(0.3)] {
        let mut c = DiscreteBaseline::new(&tuning, 1e-3, limit).expect("baseline");
        let parts = c.to_discrete();
        let mut back = DiscreteBaseline::from_discrete(&parts).expect("valid parts");
        assert_eq!(back.to_discrete(), parts);
        steps_alike(&mut c, &mut back, limit, &format!("{limit:?}"));
    }
}

/// A change to valid parts that makes them invalid.
type Change = Box<dyn Fn(&mut SmithDiscrete)>;

#[test]
fn invalid_parts_are_refused_naming_the_field() {
    let good = smith(None, Prefilter::Auto, 0.2).to_discrete();
    let cases: Vec<(&str, Change)> = vec![
        ("k_hat", Box::new(|p| p.k_hat = 0.0)),
        ("dt_s", Box::new(|p| p.dt_s = -1.0)),
        (
            "fraction",
            Box::new(|p| {
                p.window = WindowTaps {
                    full_taps: 3,
                    fraction: 1.5,
                }
            }),
        ),
        (
            "c0",
            Box::new(|p| {
                p.c0 = DiscreteBlock::TransferFunction {
                    num: vec![1.0],
                    den: vec![1.0],
                };
            }),
        ),
        (
            "a",
            Box::new(|p| {
                if let DiscreteBlock::StateSpace { a, .. } = &mut p.r_eps_inv {
                    a.pop();
                }
            }),
        ),
    ];
    for (field, change) in cases {
        let mut p = good.clone();
        change(&mut p);
        let e = DiscreteSmith::from_discrete(&p).expect_err(field);
        assert_eq!(invalid_name(e), field);
    }
    let tuning = BaselineTuning::default_for(20.0, 0.2).expect("tuning");
    let mut p = DiscreteBaseline::new(&tuning, 1e-3, None)
        .expect("baseline")
        .to_discrete();
    p.kr = f64::NAN;
    let e = DiscreteBaseline::from_discrete(&p).expect_err("kr");
    assert_eq!(invalid_name(e), "kr");
}

/// The baseline's `kr`, `m` and window come from its tuning: parts that disagree with it
/// are refused naming the part; another realisation of the same `M_d(z)` is accepted.
#[test]
fn baseline_parts_that_disagree_with_the_tuning_are_refused() {
    let tuning = BaselineTuning::default_for(20.0, 0.2005).expect("tuning");
    let good = DiscreteBaseline::new(&tuning, 1e-3, None)
        .expect("baseline")
        .to_discrete();
    type BaseChange = Box<dyn Fn(&mut BaselineDiscrete)>;
    let cases: Vec<(&str, BaseChange)> = vec![
        ("kr", Box::new(|p| p.kr *= 1.01)),
        ("kr", Box::new(|p| p.tuning.tr_s *= 2.0)),
        ("window.full_taps", Box::new(|p| p.window.full_taps += 1)),
        ("window.fraction", Box::new(|p| p.window.fraction = 0.25)),
        (
            "m",
            Box::new(|p| {
                if let DiscreteBlock::StateSpace { d, .. } = &mut p.m {
                    *d *= 1.001;
                }
            }),
        ),
        ("m", Box::new(|p| p.tuning.k0 *= 1.5)),
    ];
    for (field, change) in cases {
        let mut p = good.clone();
        change(&mut p);
        let e = DiscreteBaseline::from_discrete(&p).expect_err(field);
        let text = e.to_string();
        assert_eq!(invalid_name(e), field, "{text}");
    }
    // The first-order M_d with its state scaled by 4: the same M_d(z), another realisation.
    let mut scaled = good.clone();
    if let DiscreteBlock::StateSpace { b, c, .. } = &mut scaled.m {
        b.iter_mut().for_each(|v| *v *= 4.0);
        c.iter_mut().for_each(|v| *v /= 4.0);
    } else {
        panic!("the baseline's m is a state space");
    }
    let mut a = DiscreteBaseline::from_discrete(&scaled).expect("same M_d(z)");
    let mut b = DiscreteBaseline::from_discrete(&good).expect("valid parts");
    for (r, y) in inputs() {
        let (ua, ub) = (a.step(r, y), b.step(r, y));
        assert!((ua - ub).abs() <= 1e-12 * (1.0 + ub.abs()), "{ua} vs {ub}");
    }
}
