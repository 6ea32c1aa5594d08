//! The adaptive margin grid finds exactly the crossings of the dense reference grid, with the
//! same values to 1e-6 relative: on the shipped scenes' loops (paper design, detuned K̂ = 28.5,
//! Fig. 11 mismatch, baseline) and on 1,000 random designs and plants.

use flexarm_control::analysis::{FreqGrid, Margins, OpenLoop, rigid_plant_tf};
use flexarm_control::design::{DesignParams, Prefilter, R0Hat, SmithDesign};
use flexarm_control::{BaselineTuning, FlexMode, PlantModel, PolePair, SplitMix64};

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1e-300)
}

/// Asserts that the adaptive margins have every crossing of the dense ones with the same
/// values (1e-6 relative) and a VM no larger; anything the adaptive grid finds beyond the
/// dense one (a feature narrower than the dense grid) must be genuine. Returns the adaptive
/// evaluations and whether the dense grid missed something.
fn assert_same(ol: &OpenLoop, what: &str) -> (usize, bool) {
    let dense = ol.margins(&FreqGrid::default()).expect("dense margins");
    let (fast, evals) = ol
        .margins_adaptive(&FreqGrid::adaptive())
        .expect("adaptive margins");
    (evals, compare(ol, &dense, &fast, what))
}

const TOL: f64 = 1e-6;

fn compare(ol: &OpenLoop, dense: &Margins, fast: &Margins, what: &str) -> bool {
    let mut dense_missed = false;
    for d in &dense.gain_crossings {
        let f = fast
            .gain_crossings
            .iter()
            .find(|f| rel_close(d.freq_rad_s, f.freq_rad_s, TOL))
            .unwrap_or_else(|| panic!("{what}: adaptive missed {d:?}: {:?}", fast.gain_crossings));
        assert!(
            (d.phase_margin_deg - f.phase_margin_deg).abs() <= TOL * 180.0,
            "{what}: {d:?} vs {f:?}"
        );
        assert!(
            rel_close(d.delay_margin_s, f.delay_margin_s, TOL),
            "{what}: {d:?} vs {f:?}"
        );
    }
    if fast.gain_crossings.len() != dense.gain_crossings.len() {
        dense_missed = true;
        for f in &fast.gain_crossings {
            let g = ol.freq_response(f.freq_rad_s).norm();
            assert!((g - 1.0).abs() < 1e-9, "{what}: not a gain crossing {f:?}");
        }
    }
    for d in &dense.phase_crossings {
        let f = fast
            .phase_crossings
            .iter()
            .find(|f| rel_close(d.freq_rad_s, f.freq_rad_s, TOL))
            .unwrap_or_else(|| panic!("{what}: adaptive missed {d:?}"));
        assert!(
            rel_close(d.gain_margin, f.gain_margin, TOL),
            "{what}: {d:?} vs {f:?}"
        );
    }
    if fast.phase_crossings.len() != dense.phase_crossings.len() {
        dense_missed = true;
        for f in &fast.phase_crossings {
            let g = ol.freq_response(f.freq_rad_s);
            assert!(g.re < 0.0 && g.im.abs() <= 1e-6 * g.norm(), "{what}: {f:?}");
        }
    }
    let (vd, vf) = (dense.vector_margin, fast.vector_margin);
    if !rel_close(vd, vf, TOL) {
        assert!(vf < vd, "{what}: adaptive VM {vf} above the dense {vd}");
        let at = (1.0 + ol.freq_response(fast.vector_margin_freq_rad_s)).norm();
        assert!(
            rel_close(at, vf, 1e-12),
            "{what}: VM {vf} is not |1 + G| = {at}"
        );
        dense_missed = true;
    }
    dense_missed
}

fn proposed(params: &DesignParams, plant: &PlantModel) -> OpenLoop {
    let d = SmithDesign::new(params).expect("design");
    OpenLoop::from_plant(plant, &d.c1()).expect("loop")
}

#[test]
fn scene_loops_match_the_dense_grid() {
    let paper = PlantModel::paper();
    let (evals, missed) = assert_same(&proposed(&DesignParams::paper(), &paper), "paper");
    assert!(evals < 20_000 && !missed, "{evals} evaluations");
    let mut detuned = DesignParams::paper();
    detuned.gain_hat = 28.5;
    assert_same(&proposed(&detuned, &paper), "detuned");
    let mut eps = DesignParams::paper();
    eps.epsilon_s = 1e-3;
    assert_same(&proposed(&eps, &paper), "epsilon 1e-3");
    let mut rigid = DesignParams::paper();
    rigid.r0_hat = None;
    let mismatch = PlantModel {
        gain: 25.0,
        delay_s: 0.25,
        ..paper.clone()
    };
    assert_same(&proposed(&rigid, &mismatch), "fig 11 proposed");
    let baseline = BaselineTuning::default_for(20.0, 0.2)
        .expect("valid")
        .feedback_controller()
        .expect("valid");
    for plant in [&paper, &mismatch] {
        let ol = OpenLoop::from_plant(plant, &baseline).expect("loop");
        assert_same(&ol, "baseline");
    }
    let ol = OpenLoop::series(&rigid_plant_tf(20.0, 0.2).expect("plant"), &baseline).expect("l");
    assert_same(&ol, "baseline nominal");
}

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_f64()
}

fn log_uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    uniform(rng, lo.ln(), hi.ln()).exp()
}

fn random_plant(rng: &mut SplitMix64) -> PlantModel {
    let motor = log_uniform(rng, 20.0, 200.0);
    let anti = motor * uniform(rng, 1.05, 1.6);
    let res = anti * uniform(rng, 1.03, 1.5);
    PlantModel {
        gain: log_uniform(rng, 2.0, 60.0),
        delay_s: uniform(rng, 0.0, 0.6),
        motor: PolePair {
            freq_rad_s: motor,
            damping: uniform(rng, 0.05, 0.7),
        },
        modes: vec![FlexMode {
            antiresonance_rad_s: anti,
            antiresonance_damping: uniform(rng, 0.02, 0.4),
            resonance_rad_s: res,
            resonance_damping: uniform(rng, 0.02, 0.4),
        }],
    }
}

#[test]
fn a_thousand_random_designs_match_the_dense_grid() {
    let mut rng = SplitMix64::new(0x5eed_2026);
    let mut checked = 0;
    let mut total_evals = 0;
    let mut dense_missed = 0;
    while checked < 1000 {
        let plant = random_plant(&mut rng);
        let model = if rng.next_f64() < 0.5 {
            plant.clone()
        } else {
            random_plant(&mut rng)
        };
        let params = DesignParams {
            a: log_uniform(&mut rng, 0.3, 5.0),
            e: log_uniform(&mut rng, 0.5, 6.0),
            f: log_uniform(&mut rng, 0.3, 8.0),
            disturbance_freq_rad_s: log_uniform(&mut rng, 0.2, 5.0),
            gain_hat: model.gain,
            delay_hat_s: model.delay_s.max(0.01),
            r0_hat: (rng.next_f64() < 0.7).then(|| R0Hat::from_model(&model)),
            epsilon_s: if rng.next_f64() < 0.5 { 0.0 } else { 1e-3 },
            prefilter: Prefilter::None,
        };
        let Ok(d) = SmithDesign::new(&params) else {
            continue;
        };
        let Ok(ol) = OpenLoop::from_plant(&plant, &d.c1()) else {
            continue;
        };
        let (evals, missed) = assert_same(
            &ol,
            &format!("random design {checked}: {params:?} {plant:?}"),
        );
        total_evals += evals;
        dense_missed += usize::from(missed);
        checked += 1;
    }
    // The adaptive grid resolves more than the dense one, never less; the dense one misses a
    // narrow feature (a VM dip next to −1, a hidden crossing pair) on a few loops only.
    assert!(
        dense_missed < 50,
        "dense grid missed features on {dense_missed} loops"
    );
    assert!(total_evals < 1000 * 20_000, "{total_evals} evaluations");
    eprintln!(
        "{dense_missed} of 1000 loops had features the dense grid missed; {total_evals} evaluations"
    );
}
