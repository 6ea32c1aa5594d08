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
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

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
            // A double root is only determined to about sqrt(ε) relative.
            prop_assert!(roots.iter().any(|r| (r - x).norm() < 1e-6 * (1.0 + x.norm())),
                "{} not among {:?}", x, roots);
        }
    }
}
