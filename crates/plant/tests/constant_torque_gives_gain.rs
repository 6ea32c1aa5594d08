//! A constant torque on the rapier arm accelerates the hub at K = 1/J_total: the measured
//! integrator gain (mean acceleration over a window long after the transients, with the
//! flexible mode averaged out over whole periods) is within 0.1 % of the nominal K.

use flexarm_plant::{
    ArmParams, BeamTargets, DelayParams, LinearModel, Plant, PlantParams, RapierPlant,
};

fn gain_of(params: &PlantParams) -> (f64, f64) {
    let nominal = LinearModel::new(params).expect("valid").gain();
    let mut plant = RapierPlant::new(params).expect("valid");
    let torque = 0.05;
    let dt = params.sim.dt_s;
    // 1 s settles motor and modes (ζω ≥ 7/s); then a 1 s window.
    let mut y0 = 0.0;
    for k in 0..2000 {
        let y = plant.step(torque);
        if k == 999 {
            y0 = y;
        }
        if k == 1999 {
            let measured = (y - y0) / (1000.0 * dt) / torque;
            return (measured, nominal);
        }
    }
    (f64::NAN, nominal)
}

#[test]
fn constant_torque_gives_k_within_0_1_percent() {
    for arm in [
        ArmParams::default(),
        ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid"),
    ] {
        let params = PlantParams {
            arm,
            delay: DelayParams::none(),
            ..PlantParams::default()
        };
        let (k, nominal) = gain_of(&params);
        println!("K measured {k:.6}, nominal {nominal:.6}");
        assert!((k / nominal - 1.0).abs() < 1e-3, "K {k} vs {nominal}");
    }
    // The paper arm's K is 20.
    let (k, _) = gain_of(&PlantParams {
        delay: DelayParams::none(),
        ..PlantParams::default()
    });
    assert!((k / 20.0 - 1.0).abs() < 1e-3, "K {k}");
}
