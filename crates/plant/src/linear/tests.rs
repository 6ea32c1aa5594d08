//! Tests of the chain matrices, the nominal modes and the linear model against the chain.
use super::*;
use crate::params::SegmentParams;
use crate::sizing::{BeamTargets, OneSegmentTargets};

fn paper() -> PlantParams {
    PlantParams::default()
}

#[test]
fn one_segment_targets_come_out_exactly() {
    let lm = LinearModel::new(&paper()).expect("valid");
    let pm = lm.nominal_model().expect("representable");
    assert!((pm.gain - 20.0).abs() < 1e-10);
    assert!((pm.delay_s - 0.2).abs() < 1e-12);
    let m = pm.modes[0];
    assert!((m.antiresonance_rad_s - 115.0).abs() < 1e-8, "{m:?}");
    assert!((m.resonance_rad_s - 125.0).abs() < 1e-8, "{m:?}");
    assert!((m.resonance_damping - 0.06).abs() < 1e-10, "{m:?}");
    let zt = OneSegmentTargets::paper().antiresonance_damping();
    assert!((m.antiresonance_damping - zt).abs() < 1e-10, "{m:?}");
    assert!((zt - 0.06 * 115.0 / 125.0).abs() < 1e-15);
}

#[test]
fn transfer_function_and_modal_form_and_complex_solve_agree() {
    for arm in [
        ArmParams::default(),
        ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid"),
    ] {
        let p = PlantParams { arm, ..paper() };
        let lm = LinearModel::new(&p).expect("valid");
        let tf = lm.transfer_function().expect("tf");
        let pm = lm.nominal_model().expect("pm");
        for w in [0.5, 3.0, 50.0, 95.0, 115.0, 125.0, 300.0, 1000.0, 3000.0] {
            let exact = lm.delay_free_freq_response(w);
            let a = tf.freq_response(w);
            let b = pm.freq_response(w) * Complex64::from_polar(1.0, w * pm.delay_s);
            assert!(
                (a - exact).norm() < 1e-7 * exact.norm(),
                "tf ω={w}: {a} vs {exact}"
            );
            assert!(
                (b - exact).norm() < 1e-7 * exact.norm(),
                "pm ω={w}: {b} vs {exact}"
            );
        }
    }
}

#[test]
fn beam_targets_set_first_resonance_and_damping() {
    let arm = ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid");
    assert!((arm.total_inertia_kg_m2() - 0.05).abs() < 1e-12);
    let p = PlantParams { arm, ..paper() };
    let modes = LinearModel::new(&p)
        .expect("valid")
        .nominal_modes()
        .expect("modes");
    assert_eq!(modes.resonances.len(), 4);
    assert!(
        (modes.resonances[0].freq_rad_s - 125.0).abs() < 1e-6,
        "{modes:?}"
    );
    assert!((modes.resonances[0].damping - 0.06).abs() < 1e-8);
    // Stiffness-proportional damping: ζ ∝ ω, interlacing ω̃k < ωk < ω̃k+1.
    let undamped = free_undamped_frequencies(&p.arm).expect("undamped");
    for ((a, r), w) in modes
        .antiresonances
        .iter()
        .zip(&modes.resonances)
        .zip(&undamped)
    {
        assert!(a.freq_rad_s < r.freq_rad_s, "{modes:?}");
        assert!((r.freq_rad_s / w - 1.0).abs() < 1e-6, "{r:?} vs {w}");
        assert!(
            (r.damping / r.freq_rad_s / (0.06 / 125.0) - 1.0).abs() < 1e-6,
            "{r:?}"
        );
    }
}

/// The nominal model of a chain keeps every mode, over-damped ones as real pole/zero
/// pairs (damping ≥ 1), and is a valid model (interlaced).
#[test]
fn four_segment_nominal_keeps_overdamped_modes() {
    let arm = ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid");
    let p = PlantParams { arm, ..paper() };
    let pm = LinearModel::new(&p)
        .expect("valid")
        .nominal_model()
        .expect("nominal");
    assert_eq!(pm.modes.len(), 4, "{pm:?}");
    pm.validate().expect("interlaced");
    assert!(
        pm.modes[2].is_overdamped() && pm.modes[3].is_overdamped(),
        "{pm:?}"
    );
    let (slow, fast) = pm.modes[3].resonance().real_roots().expect("real");
    assert!(slow < 0.0 && fast < slow, "{slow} {fast}");
}

/// The hub-rate response of the nominal model against the chain's own complex solve
/// (motor · arm, delay excluded), relative, at frequencies across and between the modes.
fn model_vs_chain_error(lm: &LinearModel, pm: &PlantModel) -> f64 {
    let mut freqs: Vec<f64> = vec![0.5, 3.0, 50.0, 95.0, 300.0, 1000.0, 3000.0, 1e4];
    for m in &pm.modes {
        freqs.extend([m.antiresonance_rad_s, m.resonance_rad_s]);
    }
    freqs
        .iter()
        .map(|&w| {
            let exact = lm.delay_free_freq_response(w);
            let model = pm.freq_response(w) * Complex64::from_polar(1.0, w * pm.delay_s);
            (model - exact).norm() / exact.norm()
        })
        .fold(0.0, f64::max)
}

/// An undamped arm (ζ = 0, every joint damper 0) has dampings of exactly +0 in its
/// nominal model, not the −0 or −1e-12 of round-off.
#[test]
fn undamped_arms_have_exactly_zero_damping() {
    let one = ArmParams::from_one_segment_targets(&OneSegmentTargets {
        resonance_damping: 0.0,
        ..OneSegmentTargets::paper()
    })
    .expect("valid");
    let mut three = ArmParams {
        hub_inertia_kg_m2: 0.0047,
        hub_radius_m: 0.0,
        hub_friction_nms_per_rad: 0.0,
        segments: vec![
            SegmentParams::uniform_rod(0.076, 0.11, 88.1, 0.0),
            SegmentParams::uniform_rod(0.338, 0.34, 8.5, 0.0),
            SegmentParams::uniform_rod(0.199, 0.25, 28.7, 0.0),
        ],
    };
    for (s, inertia) in three.segments.iter_mut().zip([7.7e-5, 3.256e-3, 1.036e-3]) {
        s.inertia_kg_m2 = inertia;
    }
    let beam = ArmParams::from_beam_targets(&BeamTargets {
        first_resonance_damping: 0.0,
        ..BeamTargets::paper_sized(6)
    })
    .expect("valid");
    for arm in [one, three, beam] {
        let p = PlantParams { arm, ..paper() };
        let pm = LinearModel::new(&p)
            .expect("valid")
            .nominal_model()
            .expect("nominal");
        assert!(!pm.modes.is_empty());
        for m in &pm.modes {
            for z in [m.antiresonance_damping, m.resonance_damping] {
                assert!(z == 0.0 && z.is_sign_positive(), "{pm:?}");
            }
        }
    }
}

/// The paper arm in 20, 24, 32, 40 and 64 equal segments: high modes in which the hub does
/// not move have an anti-resonance and a resonance equal to round-off (in either order);
/// they are left out, the model is valid and its response is the chain's.
#[test]
fn many_segment_targets_give_a_valid_model_of_the_chain() {
    for n in [16, 20, 24, 32, 40, 64] {
        let arm = ArmParams::from_beam_targets(&BeamTargets::paper_sized(n)).expect("valid");
        let p = PlantParams { arm, ..paper() };
        let lm = LinearModel::new(&p).expect("valid");
        let all = lm.nominal_modes().expect("modes");
        let pm = lm.nominal_model().expect("nominal");
        pm.validate()
            .unwrap_or_else(|e| panic!("{n} segments: {e}"));
        let err = model_vs_chain_error(&lm, &pm);
        eprintln!(
            "{n} segments: {} of {} modes kept, model vs chain {err:.1e}",
            pm.modes.len(),
            all.resonances.len()
        );
        assert!(err < 1e-6, "{n} segments: {err}");
    }
}

/// The 5-segment physical arm the fuzzer found refused (ω̃5 above ω5 by 1.1e-12
/// relative): the tie is left out and the model matches the chain.
#[test]
fn physical_round_off_tie_is_left_out() {
    let seg = |mass_kg, length_m, com_m, inertia_kg_m2, k: f64| SegmentParams {
        mass_kg,
        length_m,
        com_m,
        inertia_kg_m2,
        joint_stiffness_nm_per_rad: k,
        joint_damping_nms_per_rad: 1e-3 * k,
    };
    let arm = ArmParams {
        hub_inertia_kg_m2: 0.004_746_196_101_420_485,
        hub_radius_m: 0.002_201_195_777_590_076,
        hub_friction_nms_per_rad: 0.0,
        segments: vec![
            seg(
                0.331_918_670_800_397_5,
                0.304_258_708_657_628_05,
                0.304_258_708_657_628_05,
                0.003_549_816_755_331_472_6,
                14.441_829_946_986_422,
            ),
            seg(
                0.083_560_653_686_426_73,
                0.040_049_491_132_782_65,
                0.040_049_491_132_782_65,
                1.128_502_149_931_018_8e-5,
                7.207_895_964_199_385,
            ),
            seg(
                0.214_792_309_817_693_43,
                0.089_399_115_836_307_58,
                0.5 * 0.089_399_115_836_307_58,
                0.000_183_295_440_294_856_14,
                14.805_926_857_076_999,
            ),
            seg(
                0.200_814_816_880_918_3,
                0.127_053_155_271_744_04,
                0.5 * 0.127_053_155_271_744_04,
                0.000_255_451_435_798_877,
                96.679_518_873_416_6,
            ),
            seg(
                0.017_924_127_915_323_242,
                0.145_300_561_676_723_5,
                0.5 * 0.145_300_561_676_723_5,
                3.990_085_327_504_345e-5,
                211.120_494_325_708_25,
            ),
        ],
    };
    let p = PlantParams { arm, ..paper() };
    let lm = LinearModel::new(&p).expect("valid");
    let pm = lm.nominal_model().expect("nominal");
    pm.validate().expect("interlaced");
    assert_eq!(pm.modes.len(), 3, "{pm:?}");
    let err = model_vs_chain_error(&lm, &pm);
    eprintln!("5-segment repro: model vs chain {err:.1e}");
    assert!(err < 1e-6, "{err}");
}

/// The rule itself: a pair equal to 1e-12 is left out whichever is higher; a pair 1 %
/// apart in the wrong order (not round-off) is kept, and the model refuses it.
#[test]
fn only_round_off_ties_are_left_out() {
    let pair = |freq_rad_s, damping| PolePair {
        freq_rad_s,
        damping,
    };
    let low_z = pair(100.0, 0.01);
    let low_p = pair(110.0, 0.011);
    for tie in [1.0 + 1e-12, 1.0 - 1e-12] {
        let modes = NominalModes {
            antiresonances: vec![low_z, pair(1786.0 * tie, 0.2)],
            resonances: vec![low_p, pair(1786.0, 0.2)],
        };
        let kept = modes.model_modes().expect("equal counts");
        assert_eq!(kept.len(), 1, "{kept:?}");
        assert_eq!(kept[0].antiresonance_rad_s, 100.0);
        assert_eq!(kept[0].resonance_rad_s, 110.0);
    }
    let crossed = NominalModes {
        antiresonances: vec![low_z, pair(1786.0 * 1.01, 0.2)],
        resonances: vec![low_p, pair(1786.0, 0.2)],
    };
    let kept = crossed.model_modes().expect("equal counts");
    assert_eq!(kept.len(), 2);
    let pm = PlantModel {
        modes: kept,
        ..PlantModel::paper()
    };
    let e = pm.validate().expect_err("not interlaced");
    assert!(e.to_string().contains("modes[1].resonance_rad_s"), "{e}");
    // Equal frequencies, dampings 0.2 and 0.3: not a cancellation either.
    let damped = NominalModes {
        antiresonances: vec![pair(1786.0, 0.3)],
        resonances: vec![pair(1786.0, 0.2)],
    };
    assert_eq!(damped.model_modes().expect("equal counts").len(), 1);
}

#[test]
fn hub_friction_turns_the_integrator_into_a_pole() {
    let mut p = paper();
    p.arm.hub_friction_nms_per_rad = 0.01;
    let lm = LinearModel::new(&p).expect("valid");
    assert!(matches!(
        lm.nominal_model(),
        Err(Error::NotRepresentable { .. })
    ));
    let tf = lm.transfer_function().expect("tf");
    for w in [0.01, 1.0, 120.0, 500.0] {
        let exact = lm.delay_free_freq_response(w);
        assert!(
            (tf.freq_response(w) - exact).norm() < 1e-7 * exact.norm(),
            "ω={w}"
        );
    }
    // DC gain 1/c_hub.
    assert!((lm.arm_freq_response(1e-6).re - 100.0).abs() < 1e-3);
}

#[test]
fn zoh_of_state_space_matches_continuous_at_low_frequency() {
    let lm = LinearModel::new(&paper()).expect("valid");
    let d = lm.state_space().expect("ss").zoh(1e-3).expect("zoh");
    for w in [0.5, 5.0, 50.0] {
        let hz = discrete_freq_response(&d, w);
        // ZOH ≈ G(jω) e^{-jω dt/2}.
        let want = lm.delay_free_freq_response(w) * Complex64::from_polar(1.0, -w * 5e-4);
        assert!(
            (hz - want).norm() < 2e-3 * want.norm(),
            "ω={w}: {hz} vs {want}"
        );
    }
}
