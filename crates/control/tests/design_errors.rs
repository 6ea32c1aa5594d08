//! Invalid design inputs are typed errors naming the field and its range, never panics.

use flexarm_control::Error;
use flexarm_control::design::{DesignParams, Prefilter, PrefilterRule, SmithDesign};

fn field_of(err: &Error) -> String {
    match err {
        Error::InvalidParameter { name, .. } => name.clone(),
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn non_positive_parameters_are_rejected_by_name() {
    type Setter = fn(&mut DesignParams, f64);
    let cases: [(&str, Setter); 6] = [
        ("a", |p, v| p.a = v),
        ("e", |p, v| p.e = v),
        ("f", |p, v| p.f = v),
        ("disturbance_freq_rad_s", |p, v| {
            p.disturbance_freq_rad_s = v
        }),
        ("gain_hat", |p, v| p.gain_hat = v),
        ("delay_hat_s", |p, v| p.delay_hat_s = v),
    ];
    for (name, set) in cases {
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut p = DesignParams::paper();
            set(&mut p, bad);
            let err = SmithDesign::new(&p).expect_err("invalid");
            assert_eq!(field_of(&err), name, "{err}");
            assert!(err.to_string().contains("> 0"), "{err}");
        }
    }
}

#[test]
fn epsilon_must_be_non_negative_and_below_one_over_the_highest_mode() {
    let mut p = DesignParams::paper();
    p.epsilon_s = -1e-3;
    assert_eq!(
        field_of(&SmithDesign::new(&p).expect_err("ε < 0")),
        "epsilon_s"
    );
    p.epsilon_s = 1.0 / 125.0;
    let err = SmithDesign::new(&p).expect_err("ε = 1/ω_max");
    assert_eq!(field_of(&err), "epsilon_s");
    assert!(err.to_string().contains("0.008"), "{err}");
    p.epsilon_s = 0.9 / 125.0;
    assert!(SmithDesign::new(&p).is_ok());
    // Without R̂0 there is no inverse to roll off: any ε ≥ 0 is accepted and unused.
    p.r0_hat = None;
    p.epsilon_s = 1.0;
    assert!(SmithDesign::new(&p).is_ok());
}

#[test]
fn invalid_r0_hat_follows_the_plant_model_rules() {
    let mut p = DesignParams::paper();
    if let Some(r0) = p.r0_hat.as_mut() {
        r0.modes[0].antiresonance_rad_s = 130.0; // above its resonance (125)
    }
    let err = SmithDesign::new(&p).expect_err("ω̃ > ω");
    assert_eq!(field_of(&err), "r0_hat.modes[0].resonance_rad_s");
    let mut p = DesignParams::paper();
    if let Some(r0) = p.r0_hat.as_mut() {
        r0.motor.damping = 0.0;
    }
    assert_eq!(
        field_of(&SmithDesign::new(&p).expect_err("ζ0 = 0")),
        "r0_hat.motor.damping"
    );
    // An over-damped drive pair (two real poles) is a valid model.
    let mut p = DesignParams::paper();
    if let Some(r0) = p.r0_hat.as_mut() {
        r0.motor.damping = 1.5;
    }
    SmithDesign::new(&p).expect("over-damped drive pair");
}

#[test]
fn prefilter_errors() {
    let mut p = DesignParams::paper();
    p.prefilter = Prefilter::TimeConstant { tau_s: 0.0 };
    assert_eq!(
        field_of(&SmithDesign::new(&p).expect_err("τ = 0")),
        "prefilter.tau_s"
    );
}

#[test]
fn auto_prefilter_without_a_negative_real_zero_falls_back_to_unity() {
    // a = e = f = 1, ωd = 4 rad/s, T̂d = 0.8 s: the real zero of the cubic N_T is positive.
    let mut p = DesignParams::paper();
    (p.a, p.e, p.f, p.disturbance_freq_rad_s, p.delay_hat_s) = (1.0, 1.0, 1.0, 4.0, 0.8);
    p.r0_hat = None;
    p.prefilter = Prefilter::None;
    let d = SmithDesign::new(&p).expect("valid without a prefilter");
    assert_eq!(d.prefilter_rule(), PrefilterRule::Unity);
    let roots = d.n_t().roots().expect("roots");
    assert!(
        !roots
            .iter()
            .any(|z| z.re < 0.0 && z.im.abs() <= 1e-9 * z.norm()),
        "{roots:?}"
    );
    assert!(roots.iter().any(|z| z.re > 0.0 && z.im == 0.0), "{roots:?}");
    // Asked directly for the zero to cancel: a typed error that says which condition fails.
    let err = d
        .fastest_negative_real_zero()
        .expect_err("no negative real zero");
    assert!(matches!(err, Error::Infeasible { .. }), "{err}");
    assert!(err.to_string().contains("no negative real zero"), "{err}");
    // The automatic prefilter still yields the design, with H = 1 and the reason.
    p.prefilter = Prefilter::Auto;
    let auto = SmithDesign::new(&p).expect("auto prefilter always yields a design");
    assert_eq!(
        auto.prefilter_rule(),
        PrefilterRule::UnityNoNegativeRealZero
    );
    assert_eq!(
        auto.prefilter_rule().as_str(),
        "unity_no_negative_real_zero"
    );
    assert!(
        auto.prefilter_rule()
            .reason()
            .contains("no negative real zero")
    );
    assert_eq!(auto.prefilter_tau_s(), None);
    assert_eq!(auto.prefilter(), flexarm_control::Tf::constant(1.0));
    assert_eq!((auto.b(), auto.c(), auto.d()), (d.b(), d.c(), d.d()));
}

#[test]
fn prefilter_rules_of_the_paper_and_of_a_given_time_constant() {
    let paper = SmithDesign::paper().expect("paper");
    assert_eq!(
        paper.prefilter_rule(),
        PrefilterRule::CancelFastestNegativeRealZero
    );
    let tau = paper.prefilter_tau_s().expect("τ");
    // The paper rounds the zero to 0.355 (it is 0.3572).
    assert!((tau - 1.0 / 0.355).abs() < 0.03, "τ = {tau}");
    let mut p = DesignParams::paper();
    p.prefilter = Prefilter::TimeConstant { tau_s: 0.5 };
    let given = SmithDesign::new(&p).expect("given τ");
    assert_eq!(given.prefilter_rule(), PrefilterRule::GivenTimeConstant);
    assert_eq!(given.prefilter_tau_s(), Some(0.5));
    let names: Vec<&str> = PrefilterRule::ALL.iter().map(|r| r.as_str()).collect();
    assert_eq!(
        names,
        [
            "unity",
            "given_time_constant",
            "cancel_fastest_negative_real_zero",
            "unity_no_negative_real_zero"
        ]
    );
}
