//! Every numerical loop of the analysis terminates: the reproducers of the hang and memory
//! reports (dynamics at 1e9 rad/s, T̂d = 4.29e9 s, a plant delay of 1e6 s) return quickly
//! with a typed error (or a correct answer), by construction: the caps are counts, so these
//! tests assert the error kind and its cap, never a wall-clock time.

use flexarm_control::analysis::{
    FreqGrid, MAX_ADAPTIVE_EVALUATIONS, MAX_GRID_POINTS, MAX_VERDICT_EVALUATIONS, OpenLoop,
    check_admissible,
};
use flexarm_control::design::{DesignParams, SmithDesign};
use flexarm_control::poly::SCHUR_MAX_ITERATIONS;
use flexarm_control::{Error, FlexMode, PlantModel};

/// Runs the whole analysis of `flexarm design` on a loop: every call must return; a result
/// must respect its cap, an error must be a typed one.
fn analyse(params: &DesignParams, plant: &PlantModel) -> Vec<Result<usize, Error>> {
    let design = match SmithDesign::new(params) {
        Ok(d) => d,
        Err(e) => return vec![Err(e)],
    };
    let ol = match OpenLoop::from_plant(plant, &design.c1()) {
        Ok(ol) => ol,
        Err(e) => return vec![Err(e)],
    };
    vec![
        ol.margins(&FreqGrid::default())
            .map(|m| m.gain_crossings.len()),
        ol.margins_adaptive(&FreqGrid::adaptive()).map(|(_, n)| {
            assert!(n <= MAX_ADAPTIVE_EVALUATIONS + 2000);
            n
        }),
        ol.stability().map(|v| {
            assert!(v.evaluations <= MAX_VERDICT_EVALUATIONS + 2);
            v.evaluations
        }),
    ]
}

fn assert_typed(results: &[Result<usize, Error>]) -> usize {
    let mut capped = 0;
    for r in results {
        match r {
            Ok(_) => {}
            Err(Error::NotConverged { limit, .. }) => {
                assert!(
                    [
                        MAX_ADAPTIVE_EVALUATIONS,
                        MAX_GRID_POINTS,
                        MAX_VERDICT_EVALUATIONS,
                        SCHUR_MAX_ITERATIONS,
                        400,
                    ]
                    .contains(limit),
                    "{r:?}"
                );
                capped += 1;
            }
            Err(
                Error::Numerical { .. }
                | Error::InvalidParameter { .. }
                | Error::Singular { .. }
                | Error::Infeasible { .. },
            ) => {}
            Err(e) => panic!("unexpected error {e:?}"),
        }
    }
    capped
}

#[test]
fn controller_dynamics_at_1e9_rad_s_terminate() {
    let mut p = DesignParams::paper();
    p.e = 1e9;
    let r = analyse(&p, &PlantModel::paper());
    assert_typed(&r);
    assert!(check_admissible(&p, &PlantModel::paper()).is_err());

    let mut p = DesignParams::paper();
    p.e = 1e9;
    p.f = 2f64.powi(31);
    p.a = 1.8e19;
    let mut plant = PlantModel::paper();
    plant.modes = vec![FlexMode {
        antiresonance_rad_s: 4.0e9,
        antiresonance_damping: 0.1,
        resonance_rad_s: 4.29e9,
        resonance_damping: 0.05,
    }];
    p.r0_hat = Some(flexarm_control::R0Hat::from_model(&plant));
    let r = analyse(&p, &plant);
    assert_typed(&r);
    let msg = check_admissible(&p, &plant)
        .expect_err("outside")
        .to_string();
    assert!(msg.contains("`a`"), "{msg}");
}

#[test]
fn a_model_delay_of_4e9_s_is_refused_before_allocating() {
    let mut p = DesignParams::paper();
    p.delay_hat_s = 4.29e9;
    let r = analyse(&p, &PlantModel::paper());
    // The dense grid would need 5e13 points, the adaptive one 1e13 evaluations: both are
    // refused up front with their caps.
    assert_eq!(assert_typed(&r[..2]), 2, "{r:?}");
    assert_typed(&r);
    let msg = check_admissible(&p, &PlantModel::paper())
        .expect_err("outside")
        .to_string();
    assert!(msg.contains("delay_hat_s"), "{msg}");
}

#[test]
fn a_plant_delay_of_1e6_s_terminates() {
    let plant = PlantModel {
        delay_s: 2e6,
        ..PlantModel::paper()
    };
    let r = analyse(&DesignParams::paper(), &plant);
    assert_typed(&r);
    let msg = check_admissible(&DesignParams::paper(), &plant)
        .expect_err("outside")
        .to_string();
    assert!(msg.contains("plant.delay_s"), "{msg}");
}

#[test]
fn admissible_inputs_finish_inside_the_caps() {
    // The corners of the admissible box finish without hitting a cap.
    let mut p = DesignParams::paper();
    p.delay_hat_s = 20.0;
    let plant = PlantModel {
        delay_s: 20.0,
        ..PlantModel::paper()
    };
    check_admissible(&p, &plant).expect("admissible");
    let r = analyse(&p, &plant);
    assert_eq!(assert_typed(&r), 0, "{r:?}");
    let mut p = DesignParams::paper();
    p.epsilon_s = 1e-4;
    check_admissible(&p, &PlantModel::paper()).expect("admissible");
    let r = analyse(&p, &PlantModel::paper());
    assert_eq!(assert_typed(&r), 0, "{r:?}");
    assert!(r.iter().all(Result::is_ok), "{r:?}");
}
