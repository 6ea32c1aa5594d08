//! Property tests over random valid designs: the interpolation conditions (3)–(4) hold and
//! C0 stabilises the integrator with the prescribed closed-loop polynomial
//! `s·D0 + N0 = (s² + es + f)(s + a)²`.

use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use num_complex::Complex64;
use proptest::prelude::*;

fn params(a: f64, e: f64, f: f64, t: f64, w: f64) -> DesignParams {
    DesignParams {
        a,
        e,
        f,
        disturbance_freq_rad_s: w,
        gain_hat: 20.0,
        delay_hat_s: t,
        r0_hat: None,
        epsilon_s: 0.0,
        prefilter: Prefilter::None,
    }
}

proptest! {
    // A fixed seed: CI runs the same 64 cases every time (for a wider search raise `cases` and
    // use `RngSeed::Random` locally; 5 × 20,000 random cases pass; a failure goes below).
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_f1e8),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn interpolation_conditions_hold(
        a in 0.2f64..5.0, e in 0.2f64..5.0, f in 0.2f64..5.0,
        t in 0.02f64..1.0, w in 0.1f64..5.0,
    ) {
        // Keep ωT̂d away from 2π, where (4) itself is singular.
        prop_assume!((w * t) < 6.0);
        let d = SmithDesign::new(&params(a, e, f, t, w)).expect("valid design");
        let c0 = d.c0();
        // (3): C0(0) = −1/T̂d.
        let c00 = c0.dc_gain();
        prop_assert!((c00 + 1.0 / t).abs() <= 1e-9 * (1.0 / t), "C0(0) = {}", c00);
        // (4): C0(jωd) = −jωd/(1 − e^{−jωdT̂d}).
        let jw = Complex64::new(0.0, w);
        let want = -jw / (1.0 - (-jw * t).exp());
        let got = c0.eval(jw);
        prop_assert!((got - want).norm() <= 1e-9 * want.norm(), "{} vs {}", got, want);
    }

    #[test]
    fn c0_places_the_closed_loop_poles_of_the_integrator(
        a in 0.2f64..5.0, e in 0.2f64..5.0, f in 0.2f64..5.0,
        t in 0.02f64..1.0, w in 0.1f64..5.0,
    ) {
        prop_assume!((w * t) < 6.0);
        let d = SmithDesign::new(&params(a, e, f, t, w)).expect("valid design");
        let c0 = d.c0();
        let chi = &(&flexarm_control::Poly::s() * &c0.den) + &c0.num;
        let want = d.closed_loop_poly();
        prop_assert_eq!(chi.degree(), 4);
        let scale = want.coeffs().iter().fold(1.0f64, |m, c| m.max(c.abs()));
        for (x, y) in chi.coeffs().iter().zip(want.coeffs()) {
            prop_assert!((x - y).abs() <= 1e-9 * scale, "{:?} vs {:?}", chi, want);
        }
        // And the roots: −a (double) and the roots of s² + es + f, all stable.
        let roots = chi.roots().expect("roots");
        prop_assert!(roots.iter().all(|r| r.re < 0.0));
        let quad = flexarm_control::Poly::new(vec![f, e, 1.0]).roots().expect("roots");
        let expected = [quad[0], quad[1], Complex64::new(-a, 0.0), Complex64::new(-a, 0.0)];
        for x in expected {
            // A root of multiplicity m is only determined to about ε^(1/m) relative; −a is
            // double, and a root of s² + es + f near −a makes a cluster of three or four
            // (a = 3.0986, e = 4.1551, f = 3.2659 put one 3.8e-3 away: the computed roots
            // of that triple split by 4.3e-6).
            let m = expected.iter().filter(|y| (*y - x).norm() < 1e-2 * (1.0 + x.norm())).count();
            let tol = (10.0 * f64::EPSILON.powf(1.0 / m as f64)).max(1e-6) * (1.0 + x.norm());
            prop_assert!(roots.iter().any(|r| (r - x).norm() < tol),
                "{} not among {:?} (cluster of {}, tolerance {:e})", x, roots, m, tol);
            // The residual is well conditioned whatever the multiplicity (χ matches to 1e-9).
            let size: f64 = chi.coeffs().iter().enumerate()
                .map(|(i, c)| c.abs() * x.norm().powi(i as i32)).sum();
            prop_assert!(chi.eval(x).norm() <= 1e-9 * size, "χ({}) = {}", x, chi.eval(x));
        }
    }
}

/// The case proptest found on CI: a root of s² + es + f 3.8e-3 from the double root −a.
#[test]
fn near_triple_root_is_checked_with_the_triple_root_tolerance() {
    let (a, e, f) = (3.098598695833097, 4.155097044187872, 3.2658932153629316);
    let d = SmithDesign::new(&params(a, e, f, 0.02, 2.182376627709483)).expect("valid design");
    let c0 = d.c0();
    let chi = &(&flexarm_control::Poly::s() * &c0.den) + &c0.num;
    let roots = chi.roots().expect("roots");
    let near = roots.iter().filter(|r| (*r + a).norm() < 1e-2).count();
    assert_eq!(near, 3, "{roots:?}");
    // Each within the triple-root tolerance of −a, which 1e-6 was not.
    let tol = 10.0 * f64::EPSILON.powf(1.0 / 3.0) * (1.0 + a);
    let double = roots.iter().filter(|r| (*r + a).norm() < tol).count();
    assert!(double >= 2, "{roots:?} (tolerance {tol:e})");
}
