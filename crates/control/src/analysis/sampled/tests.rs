//! Unit tests of the sampled-loop verdict.

use super::*;

/// χ of a scalar loop x⁺ = a x + b e, y = x, e = −y[k − d]: z^d (z − a) + b.
fn scalar(a: f64, b: f64, delay: usize) -> Result<Stability> {
    let f = Factored::new(
        &DMatrix::from_element(1, 1, a),
        &DVector::from_element(1, b),
        &DVector::from_element(1, 1.0),
        0.0,
        delay,
    )?;
    let mut x = initial_guesses(&f);
    let (evaluations, _) = aberth(&f, &mut x, MAX_ROOT_SWEEPS);
    match certify(&f, &x, 1.0)? {
        Certified::Decided {
            unstable,
            spectral_radius,
        } => Ok(Stability {
            unstable_poles: unstable,
            degree: x.len(),
            swept_to_rad_s: 0.0,
            evaluations,
            spectral_radius: Some(spectral_radius),
        }),
        Certified::OnCircle { modulus, .. } => Err(Error::Numerical {
            what: format!("on the circle: {modulus}"),
        }),
    }
}

#[test]
fn scalar_loops_by_hand() {
    // d = 0: the closed-loop pole a − b.
    let s = scalar(0.5, 0.2, 0).expect("decided");
    assert_eq!(s.unstable_poles, 0);
    assert!((s.spectral_radius.expect("radius") - 0.3).abs() < 1e-14);
    let s = scalar(1.0, -0.5, 0).expect("decided");
    assert_eq!(s.unstable_poles, 1);
    assert!((s.spectral_radius.expect("radius") - 1.5).abs() < 1e-14);
    // d = 1: z² − z + b (integrator with one sample of delay): stable for 0 < b < 1,
    // roots of modulus √b.
    for (b, unstable) in [(0.25, 0), (0.81, 0), (1.44, 2)] {
        let s = scalar(1.0, b, 1).expect("decided");
        assert_eq!(s.unstable_poles, unstable, "b = {b}");
        let rho = s.spectral_radius.expect("radius");
        let expected: f64 = if b > 0.25 { b.sqrt() } else { 0.5 };
        assert!((rho - expected).abs() < 1e-7, "b = {b}: {rho}");
    }
    // A pole exactly on the circle (z² − z + 1) is refused, not guessed.
    assert!(scalar(1.0, 1.0, 1).is_err());
}

#[test]
fn long_delay_integrator_matches_its_crossover_rule() {
    // z^d (z − 1) + b: the integrator loop with gain b and d samples of delay is
    // stable iff b < 2 sin(π/(2(2d + 1))) (the exact discrete rule).
    for d in [10usize, 100, 400] {
        let critical = 2.0 * (std::f64::consts::PI / (2.0 * (2 * d + 1) as f64)).sin();
        for (factor, stable) in [(0.98, true), (1.02, false)] {
            let s = scalar(1.0, factor * critical, d).expect("decided");
            assert_eq!(s.is_stable(), stable, "d = {d}, factor {factor}: {s:?}");
            assert_eq!(s.degree, d + 1);
        }
    }
}

#[test]
fn observer_form_realises_the_q_transfer_function() {
    // C(q) = (0.5 + 0.2 q + 0.1 q²)/(1 − 0.3 q): at z = e^{jθ}, q = 1/z.
    let c = DiscreteController::from_q_tf(&[0.5, 0.2, 0.1], &[1.0, -0.3], 0).expect("tf");
    for theta in [0.1_f64, 1.0, 2.5] {
        let z = Complex64::from_polar(1.0, theta);
        let q = z.inv();
        let want = (0.5 + 0.2 * q + 0.1 * q * q) / (1.0 - 0.3 * q);
        let n = c.a.nrows();
        let m = DMatrix::<Complex64>::identity(n, n) * z - c.a.map(Complex64::from);
        let x = m.try_inverse().expect("regular") * c.b.map(Complex64::from);
        let got = c.c.map(Complex64::from).dot(&x) + c.d;
        assert!((got - want).norm() < 1e-13, "θ = {theta}: {got} vs {want}");
    }
    assert!(DiscreteController::from_q_tf(&[1.0], &[0.0, 1.0], 0).is_err());
}
