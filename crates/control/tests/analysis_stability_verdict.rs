//! The closed-loop stability verdict (argument principle on χ = D + N) on cases with known
//! answers. It must count unstable poles, not infer stability from margins.

use flexarm_control::analysis::{OpenLoop, rhp_zeros, rigid_plant_tf};
use flexarm_control::quasi::{DelayTf, QuasiPoly};
use flexarm_control::{Error, Poly, Tf};
use proptest::prelude::*;

fn integrator_with_delay(k: f64, t: f64) -> OpenLoop {
    OpenLoop::new(
        &DelayTf::from_tf(&Tf::integrator().scale(k)) * &DelayTf::delay(t).expect("delay"),
    )
    .expect("loop")
}

#[test]
fn integrator_with_delay_is_stable_iff_kt_below_half_pi() {
    let t = 0.4;
    for kt in [0.1, 0.5, 1.0, 1.5, 1.56] {
        let v = integrator_with_delay(kt / t, t)
            .stability()
            .expect("verdict");
        assert_eq!(v.unstable_poles, 0, "kT = {kt}");
    }
    for kt in [1.58, 2.0, 4.0] {
        let v = integrator_with_delay(kt / t, t)
            .stability()
            .expect("verdict");
        assert_eq!(v.unstable_poles, 2, "kT = {kt}");
    }
    // Past 2π + π/2 a second pair crosses: s + k e^{-sT} has roots crossing at ω = k with
    // kT = π/2 + 2πm.
    let v = integrator_with_delay(8.5 / t, t)
        .stability()
        .expect("verdict");
    assert_eq!(v.unstable_poles, 4);
}

#[test]
fn boundary_is_reported_not_guessed() {
    // kT = π/2 exactly: poles at ±jk.
    let t = 0.5;
    let r = integrator_with_delay(std::f64::consts::FRAC_PI_2 / t, t).stability();
    assert!(matches!(r, Err(Error::Numerical { .. })), "{r:?}");
}

#[test]
fn neutral_loops_are_errors() {
    // G = e^{-s}·(s + 1)/(s + 2): χ = (s + 2) + (s + 1)e^{-s} is neutral.
    let g = &DelayTf::from_tf(
        &Tf::new(Poly::new(vec![1.0, 1.0]), Poly::new(vec![2.0, 1.0])).expect("tf"),
    ) * &DelayTf::delay(1.0).expect("delay");
    let r = OpenLoop::new(g).expect("loop").stability();
    assert!(matches!(r, Err(Error::Infeasible { .. })), "{r:?}");
}

#[test]
fn unstable_open_loop_stabilised_by_feedback() {
    // G = 3/(s − 1): closed loop s + 2, stable though G has an RHP pole (margins alone
    // would not tell); G = 0.5/(s − 1): closed loop s − 0.5, one unstable pole.
    for (k, want) in [(3.0, 0), (0.5, 1)] {
        let g = Tf::new(Poly::constant(k), Poly::new(vec![-1.0, 1.0])).expect("tf");
        let v = OpenLoop::new(DelayTf::from_tf(&g))
            .expect("loop")
            .stability()
            .expect("verdict");
        assert_eq!(v.unstable_poles, want, "k = {k}");
    }
}

#[test]
fn smith_loop_on_rigid_plant_matches_the_delay_free_design() {
    // Nominal K = K̂, Td = T̂d on K/s e^{-sT}: the closed loop has the design's poles
    // (plus the predictor's stable hidden modes): stable. A much larger delay destabilises.
    let d = flexarm_control::design::SmithDesign::new(&flexarm_control::design::DesignParams {
        r0_hat: None,
        ..flexarm_control::design::DesignParams::paper()
    })
    .expect("design");
    let ok = OpenLoop::series(&rigid_plant_tf(20.0, 0.2).expect("p"), &d.c1()).expect("loop");
    assert!(ok.stability().expect("verdict").is_stable());
    let bad = OpenLoop::series(&rigid_plant_tf(60.0, 0.55).expect("p"), &d.c1()).expect("loop");
    assert!(bad.stability().expect("verdict").unstable_poles >= 1);
}

fn poly_from(coeffs: &[f64]) -> Poly {
    Poly::new(coeffs.to_vec())
}

proptest! {
    // A fixed seed: CI runs the same 64 cases every time.
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_f1e8),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Delay-free loops: the count equals the number of RHP roots of D + N.
    #[test]
    fn delay_free_count_matches_polynomial_roots(
        num in proptest::collection::vec(-3.0f64..3.0, 1..4),
        den in proptest::collection::vec(-3.0f64..3.0, 4..6),
    ) {
        let mut den = den;
        if let Some(l) = den.last_mut() { *l = 1.0; }
        let n = poly_from(&num);
        let d = poly_from(&den);
        let chi = &n + &d;
        let roots = chi.roots().expect("roots");
        // Skip near-boundary cases, where the count is ill-conditioned.
        prop_assume!(roots.iter().all(|r| r.re.abs() > 1e-3));
        let want = roots.iter().filter(|r| r.re > 0.0).count();
        let v = rhp_zeros(&QuasiPoly::from_poly(chi)).expect("verdict");
        prop_assert_eq!(v.unstable_poles, want, "roots {:?}", roots);
    }
}
