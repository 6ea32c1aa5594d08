//! The paper's nominal design (§III) against `docs/paper-reference.md`: Q's coefficients, C0's
//! zeros and poles, the interpolation conditions (3)–(4), T0 of eq. (19) and the prefilter.
//! A mismatch means the interpolation (10)–(11) or eq. (13) is wrong.

use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use num_complex::Complex64;

fn paper() -> SmithDesign {
    SmithDesign::paper().expect("the paper's design is valid")
}

fn assert_roots(got: &[Complex64], want: &[Complex64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{got:?}");
    for w in want {
        assert!(
            got.iter().any(|g| (g - w).norm() < tol),
            "{w} not among {got:?}"
        );
    }
}

#[test]
fn q_coefficients_match_reference() {
    let d = paper();
    for (got, want) in [(d.b(), 3.87892), (d.c(), 0.98651), (d.d(), 2.4)] {
        assert!((got - want).abs() <= 1e-4 * want, "{got} vs {want}");
    }
}

#[test]
fn c0_zeros_and_poles_match_reference() {
    let z = paper().c0().zpk().expect("zpk");
    assert_roots(
        &z.zeros,
        &[
            Complex64::new(-0.35724, 0.0),
            Complex64::new(-0.22993, 1.04624),
            Complex64::new(-0.22993, -1.04624),
        ],
        1e-4,
    );
    assert_roots(
        &z.poles,
        &[
            Complex64::new(0.13738, 0.0),
            Complex64::new(0.37077, 1.66558),
            Complex64::new(0.37077, -1.66558),
        ],
        1e-4,
    );
    // Paper: C0 = 4.88(s + 0.355)(s² + 0.44s + 1.16) / ((s − 0.14)(s² − 0.74s + 2.90)).
    assert!((z.gain - 4.88).abs() < 5e-3);
}

#[test]
fn c0_at_zero_is_minus_one_over_delay() {
    let d = paper();
    assert!((d.c0().dc_gain() + 1.0 / d.delay_hat_s()).abs() < 1e-9);
}

#[test]
fn condition_4_holds_at_the_disturbance_frequency() {
    let d = paper();
    let (w, t) = (d.disturbance_freq_rad_s(), d.delay_hat_s());
    let jw = Complex64::new(0.0, w);
    let want = -jw / (1.0 - (-jw * t).exp());
    let got = d.c0().eval(jw);
    assert!((got - want).norm() <= 1e-9 * want.norm(), "{got} vs {want}");
    // Equivalently C1 has poles at ±jωd: the predictor loop's denominator vanishes there.
    let c1 = d.c1();
    assert!(c1.den.freq_response(w).norm() <= 1e-9 * c1.num.freq_response(w).norm());
}

#[test]
fn t0_matches_eq_19_and_has_unit_dc_gain() {
    let d = paper();
    let t0 = d.t0_delay_free();
    assert!((t0.dc_gain() - 1.0).abs() < 1e-12);
    let z = t0.zpk().expect("zpk");
    assert!((z.gain - 4.88).abs() < 5e-3);
    assert_roots(
        &z.poles,
        &[
            Complex64::new(-1.0, 1.0),
            Complex64::new(-1.0, -1.0),
            Complex64::new(-1.0, 0.0),
            Complex64::new(-1.0, 0.0),
        ],
        1e-6,
    );
    // With the delay: |T0(jω)| is the delay-free magnitude, phase shifted by −ωT̂d exactly.
    let w = 2.3;
    let with = d.t0().freq_response(w);
    let without = t0.freq_response(w);
    assert!((with.norm() - without.norm()).abs() < 1e-12);
    assert!(((with / without).arg() + w * d.delay_hat_s()).abs() < 1e-12);
}

#[test]
fn nominal_loop_reduces_to_t0() {
    // With P = P0 and R̂ = R0 (ε = 0): P0·C1/(1 + P0·C1) = T0 of eq. (14).
    let d = paper();
    let p = flexarm_control::analysis::plant_tf(&flexarm_control::PlantModel::paper())
        .expect("valid plant");
    let g = &p * &d.c1();
    for w in [0.05, 0.8, 3.0, 12.0, 110.0] {
        let gw = g.freq_response(w);
        let t = gw / (1.0 + gw);
        let want = d.t0().freq_response(w);
        assert!((t - want).norm() < 1e-8 * want.norm().max(1e-3), "ω = {w}");
    }
}

#[test]
fn automatic_prefilter_cancels_the_fastest_real_zero() {
    let d = paper();
    let tau = d.prefilter_tau_s().expect("auto prefilter");
    assert!((tau - 1.0 / 0.35724).abs() < 1e-3, "τ = {tau}");
    let h = d.prefilter();
    assert!((h.dc_gain() - 1.0).abs() < 1e-15);
    assert!(h.poles().expect("poles")[0].re + 0.35724 < 1e-4);
    // T0·H has a settled DC gain of 1 and the zero −0.357 cancelled by H's pole.
    let mut p = DesignParams::paper();
    p.prefilter = Prefilter::None;
    assert_eq!(SmithDesign::new(&p).expect("valid").prefilter_tau_s(), None);
    p.prefilter = Prefilter::TimeConstant { tau_s: 1.5 };
    assert_eq!(
        SmithDesign::new(&p).expect("valid").prefilter_tau_s(),
        Some(1.5)
    );
}

#[test]
fn r_eps_inv_is_the_inverse_of_r0_rolled_off() {
    let model = flexarm_control::PlantModel::paper();
    let mut p = DesignParams::paper();
    let exact = SmithDesign::new(&p).expect("valid");
    assert!(!exact.is_realisable(), "ε = 0 with R̂0 is improper");
    p.epsilon_s = 1e-3;
    let rolled = SmithDesign::new(&p).expect("valid");
    assert!(rolled.is_realisable());
    for w in [1.0, 50.0, 120.0, 400.0] {
        let s = Complex64::new(0.0, w);
        let prod = exact.r_eps_inv().eval(s) * model.r0_response(w);
        assert!((prod - 1.0).norm() < 1e-10, "ω = {w}");
        let want = 1.0 / (model.r0_response(w) * (1.0 + s * 1e-3).powi(2));
        assert!((rolled.r_eps_inv().eval(s) - want).norm() < 1e-10 * want.norm());
    }
    p.r0_hat = None;
    let rigid = SmithDesign::new(&p).expect("valid");
    assert_eq!(rigid.r_eps_inv(), flexarm_control::Tf::constant(1.0));
}

#[test]
fn design_from_a_plant_model_takes_its_gain_delay_and_modes() {
    let mut model = flexarm_control::PlantModel::paper();
    model.gain = 12.0;
    model.delay_s = 0.35;
    let p = DesignParams::for_plant(&model);
    assert_eq!(p.gain_hat, 12.0);
    assert_eq!(p.delay_hat_s, 0.35);
    let d = SmithDesign::new(&p).expect("valid");
    assert!((d.c0().dc_gain() + 1.0 / 0.35).abs() < 1e-9);
}
