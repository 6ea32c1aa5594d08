//! A link from material data: the bar chain's modes converge to the Euler–Bernoulli beam's.
//!
//! - Without and with a tip mass and a tip inertia: the chain's anti-resonances (hub clamped)
//!   and resonances (hub free) against the Euler–Bernoulli continuum, whose frequency equation
//!   is written here in its own (Krylov–Duncan) form and solved by bracketing, at n = 8, 16,
//!   32, 64, with the observed order of convergence printed and asserted (second order).
//! - With a tip mass, a tip inertia, a hub inertia and a hub radius: the chain (n = 16) and the
//!   frequency-equation roots against an independent cubic-Hermite finite-element model of
//!   the beam on its hub (160 elements, consistent mass matrix).

use flexarm_plant::{BeamParams, LinearModel, PlantParams};
use nalgebra::DMatrix;

fn uniform(segments: usize) -> BeamParams {
    BeamParams {
        length_m: 0.6,
        flexural_rigidity_nm2: 1.38,
        mass_per_length_kg_m: 0.162,
        segments,
        tip_mass_kg: 0.0,
        tip_inertia_kg_m2: 0.0,
        hub_inertia_kg_m2: 0.01,
        hub_radius_m: 0.0,
        damping_ratio: 0.0,
    }
}

/// (anti-resonances, resonances) of the chain's linear model, rad/s.
fn chain_modes(beam: &BeamParams) -> (Vec<f64>, Vec<f64>) {
    let params = PlantParams {
        arm: beam.bar_chain().expect("chain"),
        ..PlantParams::default()
    };
    let modes = LinearModel::new(&params)
        .expect("model")
        .nominal_modes()
        .expect("modes");
    (
        modes.antiresonances.iter().map(|p| p.freq_rad_s).collect(),
        modes.resonances.iter().map(|p| p.freq_rad_s).collect(),
    )
}

/// The Krylov–Duncan functions `S, T, U, V` of `z = βx` (`S' = V, T' = S, U' = T, V' = U`).
fn krylov(z: f64) -> [f64; 4] {
    let (s, c) = z.sin_cos();
    let (sh, ch) = (z.sinh(), z.cosh());
    [
        0.5 * (ch + c),
        0.5 * (sh + s),
        0.5 * (ch - c),
        0.5 * (sh - s),
    ]
}

/// The beam's frequency equation in the test's own form (not the crate's): with
/// `W(x) = W0 S + W0'/β T + W0''/β² U + W0'''/β³ V`, the tip conditions
/// `EI W''(L) = J_t ω² W'(L)` and `EI W'''(L) = −M_t ω² W(L)` (Hamilton's principle with the
/// payload's kinetic energy `½ M_t ẇ(L)² + ½ J_t ẇ'(L)²`), and at the root either the clamp
/// (`W0 = W0' = 0`: a 2 × 2 determinant in `W0'', W0'''`) or the free hub (`W0 = r θ`,
/// `W0' = θ`, `J_h ω² θ + EI W0'' − r EI W0''' = 0`: 3 × 3 in `θ, W0'', W0'''`), as a
/// function of `λ = βL`.
fn frequency_equation(beam: &BeamParams, lambda: f64, hub: bool) -> f64 {
    let (l, ei, ra) = (
        beam.length_m,
        beam.flexural_rigidity_nm2,
        beam.mass_per_length_kg_m,
    );
    let (mt, jt) = (beam.tip_mass_kg, beam.tip_inertia_kg_m2);
    let b = lambda / l;
    let w2 = b.powi(4) * ei / ra;
    let [s, t, u, v] = krylov(lambda);
    // W, W', W'', W''' at the tip; columns for W0, W0', W0'', W0''' (the β powers inside).
    let w = [s, t / b, u / (b * b), v / b.powi(3)];
    let w1 = [b * v, s, t / b, u / (b * b)];
    let w2x = [b * b * u, b * v, s, t / b];
    let w3 = [b.powi(3) * t, b * b * u, b * v, s];
    let moment: [f64; 4] = std::array::from_fn(|i| ei * w2x[i] - jt * w2 * w1[i]);
    let shear: [f64; 4] = std::array::from_fn(|i| ei * w3[i] + mt * w2 * w[i]);
    if !hub {
        // Unknowns W0'', W0'''.
        return moment[2] * shear[3] - moment[3] * shear[2];
    }
    let r = beam.hub_radius_m;
    // Unknowns θ (W0 = r θ, W0' = θ), W0'', W0'''.
    let m = nalgebra::Matrix3::new(
        beam.hub_inertia_kg_m2 * w2,
        ei,
        -r * ei,
        r * moment[0] + moment[1],
        moment[2],
        moment[3],
        r * shear[0] + shear[1],
        shear[2],
        shear[3],
    );
    m.determinant()
}

/// The first `count` roots (rad/s) of [`frequency_equation`], bracketed on a scan of `λ` in
/// steps of 1e-3 and bisected to round-off.
fn reference_roots(beam: &BeamParams, count: usize, hub: bool) -> Vec<f64> {
    let f = |x: f64| frequency_equation(beam, x, hub);
    let to_w = |x: f64| {
        (x / beam.length_m).powi(2)
            * (beam.flexural_rigidity_nm2 / beam.mass_per_length_kg_m).sqrt()
    };
    let mut out = Vec::new();
    let mut lo = 1e-2;
    while out.len() < count && lo < 40.0 {
        let hi = lo + 1e-3;
        if f(lo).signum() != f(hi).signum() {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..60 {
                let mid = 0.5 * (a + b);
                if f(mid).signum() == f(a).signum() {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            out.push(to_w(0.5 * (a + b)));
        }
        lo = hi;
    }
    assert_eq!(out.len(), count, "roots of the frequency equation");
    out
}

#[test]
fn the_reference_frequency_equation_has_the_textbook_roots() {
    // Clamped-free: 1 + cos λ cosh λ = 0, λ = 1.875104, 4.694091, 7.854757.
    let beam = uniform(1);
    let scale = beam.frequency_scale_rad_s();
    for (w, bl) in
        reference_roots(&beam, 3, false)
            .iter()
            .zip([1.875_104_07, 4.694_091_13, 7.854_757_44])
    {
        assert!((w / (bl * bl * scale) - 1.0).abs() < 1e-8, "{w}");
    }
    // A tip mass equal to the link's mass: λ1 = 1.24792.
    let tip = BeamParams {
        tip_mass_kg: 0.6 * 0.162,
        ..uniform(1)
    };
    let bl = (reference_roots(&tip, 1, false)[0] / scale).sqrt();
    assert!((bl - 1.247_92).abs() < 2e-5, "{bl}");
    // The crate's own frequency equation (its 4 × 4 and 5 × 5 determinants) agrees, with a
    // tip mass, a tip inertia, a hub inertia and a hub radius.
    for beam in payloads(16) {
        let cont = beam.continuum_modes(3).expect("roots");
        let anti = reference_roots(&beam, 3, false);
        let res = reference_roots(&beam, 3, true);
        for k in 0..3 {
            assert!(
                (cont.antiresonances_rad_s[k] / anti[k] - 1.0).abs() < 1e-8,
                "{beam:?} anti-resonance {k}"
            );
            assert!(
                (cont.resonances_rad_s[k] / res[k] - 1.0).abs() < 1e-8,
                "{beam:?} resonance {k}"
            );
        }
    }
}

/// The beams of the convergence test: no payload; a tip mass; a tip mass with a small and
/// with a large tip inertia (with a hub radius; the last one on a heavier hub).
fn payloads(segments: usize) -> [BeamParams; 4] {
    let base = uniform(segments);
    [
        base,
        BeamParams {
            tip_mass_kg: 0.02,
            hub_radius_m: 0.02,
            ..base
        },
        BeamParams {
            tip_mass_kg: 0.02,
            tip_inertia_kg_m2: 2e-5,
            hub_radius_m: 0.02,
            ..base
        },
        BeamParams {
            tip_mass_kg: 0.1,
            tip_inertia_kg_m2: 1e-3,
            hub_inertia_kg_m2: 0.05,
            hub_radius_m: 0.02,
            ..base
        },
    ]
}

#[test]
fn the_chain_converges_at_second_order_with_and_without_a_tip_payload() {
    let ns = [8usize, 16, 32, 64];
    let names = [
        "no tip mass",
        "tip mass 0.02 kg",
        "tip mass 0.02 kg, tip inertia 2e-5 kg·m²",
        "tip mass 0.1 kg, tip inertia 1e-3 kg·m²",
    ];
    for (case, name) in names.iter().enumerate() {
        let beam = payloads(1)[case];
        let exact_anti = reference_roots(&beam, 3, false);
        let exact_res = reference_roots(&beam, 3, true);
        // errors[level]: ω̃1..3 then ω1..3, relative.
        let mut errors: Vec<[f64; 6]> = Vec::new();
        for n in ns {
            let (anti, res) = chain_modes(&payloads(n)[case]);
            let e: [f64; 6] = std::array::from_fn(|i| {
                if i < 3 {
                    anti[i] / exact_anti[i] - 1.0
                } else {
                    res[i - 3] / exact_res[i - 3] - 1.0
                }
            });
            let shown: Vec<String> = e.iter().map(|x| format!("{x:+.3e}")).collect();
            println!(
                "{name}, n = {n:2}: ω̃1..3 {}; ω1..3 {}",
                shown[..3].join(" "),
                shown[3..].join(" ")
            );
            errors.push(e);
        }
        for (k, e16) in errors[1].iter().enumerate() {
            assert!(e16.abs() < 0.01, "{name}: mode {k}: {e16:e} at n = 16");
        }
        for (i, pair) in errors.windows(2).enumerate() {
            let order: [f64; 6] = std::array::from_fn(|k| (pair[0][k] / pair[1][k]).abs().log2());
            println!(
                "{name}, order n = {} → {}: ω̃1..3 {:.2?}; ω1..3 {:.2?}",
                ns[i],
                ns[i + 1],
                &order[..3],
                &order[3..]
            );
            // Second order: the finest refinement at ≥ 1.8 for every mode, the coarser ones
            // at ≥ 1.6 (the third mode is not yet asymptotic at 8 bars).
            let floor = if i + 2 == ns.len() { 1.8 } else { 1.6 };
            for (k, o) in order.iter().enumerate() {
                assert!(
                    *o >= floor,
                    "{name}: mode {k}, n = {} → {}: order {o:.3}",
                    ns[i],
                    ns[i + 1]
                );
            }
        }
    }
}

/// Cubic-Hermite beam elements on the hub: (anti-resonances, resonances), rad/s.
fn finite_elements(beam: &BeamParams, elements: usize) -> (Vec<f64>, Vec<f64>) {
    let l = beam.length_m / elements as f64;
    let ei = beam.flexural_rigidity_nm2;
    let ra = beam.mass_per_length_kg_m;
    let nodes = elements + 1;
    let full = 2 * nodes;
    let mut k = DMatrix::<f64>::zeros(full, full);
    let mut m = DMatrix::<f64>::zeros(full, full);
    let ke = [
        [12.0, 6.0 * l, -12.0, 6.0 * l],
        [6.0 * l, 4.0 * l * l, -6.0 * l, 2.0 * l * l],
        [-12.0, -6.0 * l, 12.0, -6.0 * l],
        [6.0 * l, 2.0 * l * l, -6.0 * l, 4.0 * l * l],
    ];
    let me = [
        [156.0, 22.0 * l, 54.0, -13.0 * l],
        [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
        [54.0, 13.0 * l, 156.0, -22.0 * l],
        [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l],
    ];
    for e in 0..elements {
        for i in 0..4 {
            for j in 0..4 {
                k[(2 * e + i, 2 * e + j)] += ei / l.powi(3) * ke[i][j];
                m[(2 * e + i, 2 * e + j)] += ra * l / 420.0 * me[i][j];
            }
        }
    }
    let tip = 2 * elements;
    m[(tip, tip)] += beam.tip_mass_kg;
    m[(tip + 1, tip + 1)] += beam.tip_inertia_kg_m2;
    // Root node rigidly on the hub: w0 = r θ, w0' = θ. q = [θ, w1, w1', …].
    let reduced = full - 1;
    let t = DMatrix::<f64>::from_fn(full, reduced, |row, col| match (row, col) {
        (0, 0) => beam.hub_radius_m,
        (1, 0) => 1.0,
        (r, c) if r >= 2 && c == r - 1 => 1.0,
        _ => 0.0,
    });
    let mut mr = t.transpose() * &m * &t;
    let kr = t.transpose() * &k * &t;
    mr[(0, 0)] += beam.hub_inertia_kg_m2;
    let free = frequencies(&mr, &kr);
    let n = reduced - 1;
    let clamped = frequencies(
        &mr.view((1, 1), (n, n)).into_owned(),
        &kr.view((1, 1), (n, n)).into_owned(),
    );
    // The free system's lowest root is the rigid-body mode.
    (clamped, free.into_iter().skip(1).collect())
}

fn frequencies(m: &DMatrix<f64>, k: &DMatrix<f64>) -> Vec<f64> {
    let l = m.clone().cholesky().expect("positive mass").l();
    let li = l.try_inverse().expect("invertible");
    let s = &li * k * li.transpose();
    let s = (&s + s.transpose()) * 0.5;
    let mut w: Vec<f64> = s
        .symmetric_eigenvalues()
        .iter()
        .map(|x| x.max(0.0).sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    w
}

#[test]
fn tip_mass_and_hub_agree_with_a_finite_element_beam() {
    let beam = BeamParams {
        tip_mass_kg: 0.02,
        tip_inertia_kg_m2: 2e-5,
        hub_inertia_kg_m2: 0.01,
        hub_radius_m: 0.02,
        ..uniform(16)
    };
    let (fe_anti, fe_res) = finite_elements(&beam, 160);
    let cont = beam.continuum_modes(3).expect("roots");
    let (ch_anti, ch_res) = chain_modes(&beam);
    for k in 0..3 {
        let rows = [
            (
                "anti-resonance",
                fe_anti[k],
                cont.antiresonances_rad_s[k],
                ch_anti[k],
            ),
            ("resonance", fe_res[k], cont.resonances_rad_s[k], ch_res[k]),
        ];
        for (what, fe, eq, chain) in rows {
            println!(
                "{what} {}: FE {fe:.4}, frequency equation {eq:.4} ({:+.2e}), chain n = 16 {chain:.4} ({:+.2e})",
                k + 1,
                eq / fe - 1.0,
                chain / fe - 1.0
            );
            assert!(
                (eq / fe - 1.0).abs() < 1e-5,
                "{what} {}: {eq} vs FE {fe}",
                k + 1
            );
            assert!(
                (chain / fe - 1.0).abs() < 0.01,
                "{what} {}: chain {chain} vs FE {fe}",
                k + 1
            );
        }
    }
}

#[test]
fn material_damping_grows_with_frequency() {
    let beam = BeamParams {
        damping_ratio: 0.02,
        ..uniform(16)
    };
    let cont = beam.continuum_modes(3).expect("roots");
    let params = PlantParams {
        arm: beam.bar_chain().expect("chain"),
        ..PlantParams::default()
    };
    let modes = LinearModel::new(&params)
        .expect("model")
        .nominal_modes()
        .expect("modes");
    for (k, p) in modes.resonances.iter().take(3).enumerate() {
        let expected = cont.damping_at(p.freq_rad_s);
        println!(
            "resonance {}: ω = {:.3}, ζ = {:.5} (β ω/2 = {expected:.5})",
            k + 1,
            p.freq_rad_s,
            p.damping
        );
        assert!((p.damping / expected - 1.0).abs() < 1e-6, "mode {}", k + 1);
    }
    let first = modes.resonances[0].damping;
    assert!((first - 0.02).abs() < 0.02 * 0.01, "ζ1 = {first}");
    assert!(modes.resonances[2].damping > 5.0 * first);
}
