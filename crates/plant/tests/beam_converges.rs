//! A link from material data: the bar chain's modes converge to the Euler–Bernoulli beam's.
//!
//! - No tip mass: the chain's anti-resonances (hub clamped) against the cantilever values
//!   `(βk L)² √(EI/(ρA L⁴))`, at n = 4, 8, 16, 32, with the observed order of convergence.
//! - With a tip mass, a tip inertia, a hub inertia and a hub radius: the chain (n = 16) and the
//!   frequency-equation roots against an independent cubic-Hermite finite-element model of
//!   the beam on its hub (160 elements, consistent mass matrix).

use flexarm_plant::beam::CANTILEVER_BETA_L;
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

#[test]
fn uniform_link_converges_to_the_cantilever_at_second_order() {
    let scale = uniform(1).frequency_scale_rad_s();
    let exact: Vec<f64> = CANTILEVER_BETA_L.iter().map(|b| b * b * scale).collect();
    let ns = [4usize, 8, 16, 32];
    let mut errors = Vec::new();
    for n in ns {
        let (anti, _) = chain_modes(&uniform(n));
        let e: Vec<f64> = (0..3)
            .map(|k| anti.get(k).map_or(f64::NAN, |w| w / exact[k] - 1.0))
            .collect();
        let shown: Vec<String> = e.iter().map(|x| format!("{x:+.3e}")).collect();
        println!("n = {n:2}: relative errors of ω̃1..3 = {}", shown.join(", "));
        errors.push(e);
    }
    for (k, &n16) in errors[2].iter().enumerate() {
        assert!(n16.abs() < 0.01, "mode {}: {n16:e} at n = 16", k + 1);
    }
    for (i, pair) in errors.windows(2).enumerate() {
        let order: Vec<f64> = (0..3)
            .map(|k| (pair[0][k] / pair[1][k]).abs().log2())
            .collect();
        println!("order n = {} → {}: {order:.2?}", ns[i], ns[i + 1]);
    }
    let order_first = (errors[2][0] / errors[3][0]).abs().log2();
    assert!(order_first >= 1.8, "order {order_first}");
    // The frequency equation gives the same cantilever values.
    let cont = uniform(16).continuum_modes(3).expect("roots");
    for (w, e) in cont.antiresonances_rad_s.iter().zip(&exact) {
        assert!((w / e - 1.0).abs() < 1e-9, "{w} vs {e}");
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
