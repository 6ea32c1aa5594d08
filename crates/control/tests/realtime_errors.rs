//! Invalid specifications are typed errors that name the offending input; nothing panics.

use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::poly::Poly;
use flexarm_control::realtime::{DiscreteBaseline, DiscreteSmith, RealTimeController, SmithSpec};
use flexarm_control::{BaselineTuning, Error, Tf};

fn design(epsilon_s: f64) -> SmithDesign {
    let params = DesignParams {
        epsilon_s,
        prefilter: Prefilter::None,
        ..DesignParams::paper()
    };
    SmithDesign::new(&params).expect("design")
}

#[test]
fn exact_inverse_of_the_flexible_modes_is_refused() {
    // ε = 0 with a model R̂0: R̂0⁻¹ is improper (degree 4 over 2).
    let err = DiscreteSmith::from_design(&design(0.0), 1e-3, None).expect_err("improper");
    assert!(matches!(err, Error::Improper { .. }), "{err}");
    assert!(err.to_string().contains('ε'), "{err}");
}

#[test]
fn out_of_range_parameters_name_the_field() {
    let d = design(1e-3);
    let base = SmithSpec::from_design(&d);
    let cases: [(SmithSpec, f64, &str); 4] = [
        (
            SmithSpec {
                k_hat: 0.0,
                ..base.clone()
            },
            1e-3,
            "k_hat",
        ),
        (
            SmithSpec {
                td_hat_s: -0.2,
                ..base.clone()
            },
            1e-3,
            "td_hat_s",
        ),
        (
            base.clone().with_torque_limit(Some(-1.0)),
            1e-3,
            "torque_limit_nm",
        ),
        (base.clone(), 0.0, "dt_s"),
    ];
    for (spec, dt, name) in cases {
        let err = DiscreteSmith::new(&spec, dt).expect_err(name);
        assert!(err.to_string().contains(name), "{err}");
    }
    assert!(base.clone().with_prefilter_tau(0.0).is_err());
    let tuning = BaselineTuning::default_for(20.0, 0.2).expect("tuning");
    assert!(DiscreteBaseline::new(&tuning, 1e-3, Some(f64::NAN)).is_err());
    let bad = BaselineTuning { n: 0.0, ..tuning };
    let err = DiscreteBaseline::new(&bad, 1e-3, None).expect_err("n");
    assert!(err.to_string().contains('n'), "{err}");
}

#[test]
fn unstable_prefilter_or_inverse_is_infeasible() {
    let d = design(1e-3);
    let mut spec = SmithSpec::from_design(&d);
    spec.prefilter = Some(Tf {
        num: Poly::one(),
        den: Poly::new(vec![-1.0, 1.0]),
    });
    let err = DiscreteSmith::new(&spec, 1e-3).expect_err("unstable H");
    assert!(matches!(err, Error::Infeasible { .. }), "{err}");
}

#[test]
fn fractional_model_delay_uses_a_fractional_last_tap() {
    let d = design(1e-3);
    let spec = SmithSpec {
        td_hat_s: 0.2005,
        ..SmithSpec::from_design(&d)
    };
    let mut c = DiscreteSmith::new(&spec, 1e-3).expect("fractional window");
    assert_eq!(c.window().full_taps(), 200);
    assert!((c.window().fraction() - 0.5).abs() < 1e-9);
    assert!((c.window().window_s() - 0.2005).abs() < 1e-12);
    assert!(c.step(1.0, 0.0).is_finite());
}
