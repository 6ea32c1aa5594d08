//! With all damping zero, a free oscillation of the rapier arm keeps its amplitude within
//! 2 % over 100 cycles: the implicit spring's numerical damping (k·h) is compensated.

use flexarm_plant::arm::RapierArm;
use flexarm_plant::{ArmParams, BeamTargets, LinearModel, PlantParams, SimParams};

fn peak_ratio(mut arm: ArmParams, label: &str) {
    for s in &mut arm.segments {
        s.joint_damping_nms_per_rad = 0.0;
    }
    let sim = SimParams::default();
    let params = PlantParams {
        arm: arm.clone(),
        ..PlantParams::default()
    };
    let w1 = LinearModel::new(&params)
        .expect("valid")
        .nominal_modes()
        .expect("modes")
        .resonances[0]
        .freq_rad_s;
    let mut rapier = RapierArm::new(&arm, &sim).expect("valid");
    // Excite with a short torque pulse, then let it ring.
    for _ in 0..5 {
        rapier.step(0.5);
    }
    let period_steps = (2.0 * std::f64::consts::PI / w1 / sim.dt_s).ceil() as usize;
    let amplitude = |arm: &mut RapierArm, cycles: usize| {
        let mut peak = 0.0f64;
        for _ in 0..cycles * period_steps {
            arm.step(0.0);
            peak = peak.max(arm.angles_rad()[1].abs());
        }
        peak
    };
    let first = amplitude(&mut rapier, 3);
    for _ in 0..94 * period_steps {
        rapier.step(0.0);
    }
    let last = amplitude(&mut rapier, 3);
    println!(
        "{label}: ω1 = {w1:.2} rad/s, first-joint amplitude {first:.4e} → {last:.4e} ({:+.3} %)",
        100.0 * (last / first - 1.0)
    );
    assert!(
        (last / first - 1.0).abs() < 0.02,
        "{label}: {first} → {last}"
    );
}

#[test]
fn free_oscillation_keeps_amplitude_over_100_cycles() {
    peak_ratio(ArmParams::default(), "n=1");
    peak_ratio(
        ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid"),
        "n=4",
    );
}
