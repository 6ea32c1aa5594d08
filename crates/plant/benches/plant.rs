//! One `Plant::step` (delay line + motor + arm + sensor) at dt = 1 ms, 4 substeps:
//! the rapier arm with 1, 4 and 8 segments and the linear twin with 1 and 8 segments.
//! Real-time factor = 1 ms / (time per step).
//!
//! `rapier_cost_n{8,32}_s{4,40}` steps the rapier plant with 8 and 32 segments at 4 and 40
//! substeps: time per step ÷ (segments × substeps) is the per-segment-substep cost the
//! scenario layer's CPU budget multiplies (`flexarm_scenario::plan::budget`).
//!
//! `rapier_arm_only_n1` steps the bare [`RapierArm`] (one `PhysicsWorld::step` plus setting the
//! hub torque, no motor, delay line or sensor): the difference to `rapier_step_n1` is the cost
//! of flexarm's own code around rapier.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_plant::arm::RapierArm;
use flexarm_plant::{ArmParams, BeamTargets, LinearTwin, Plant, PlantParams, RapierPlant};

fn params(segments: usize) -> PlantParams {
    let arm = if segments == 1 {
        ArmParams::default()
    } else {
        match ArmParams::from_beam_targets(&BeamTargets::paper_sized(segments)) {
            Ok(a) => a,
            Err(e) => panic!("beam targets: {e}"),
        }
    };
    PlantParams {
        arm,
        ..PlantParams::default()
    }
}

/// A bounded, zero-mean square-wave torque (N·m) at step `k`, so that long runs stay near the
/// linear regime.
fn command_nm(k: u64) -> f64 {
    if (k / 500).is_multiple_of(2) {
        0.05
    } else {
        -0.05
    }
}

fn bench_step(c: &mut Criterion, name: &str, plant: &mut dyn Plant) {
    let mut k = 0u64;
    c.bench_function(name, |b| {
        b.iter(|| {
            k += 1;
            black_box(plant.step(black_box(command_nm(k))))
        })
    });
}

fn benches(c: &mut Criterion) {
    for n in [1usize, 4, 8] {
        match RapierPlant::new(&params(n)) {
            Ok(mut p) => bench_step(c, &format!("rapier_step_n{n}"), &mut p),
            Err(e) => panic!("rapier n={n}: {e}"),
        }
    }
    for (n, substeps) in [(8usize, 4usize), (8, 40), (32, 4), (32, 40)] {
        let mut p = params(n);
        p.sim.substeps = substeps;
        match RapierPlant::new(&p) {
            Ok(mut plant) => bench_step(c, &format!("rapier_cost_n{n}_s{substeps}"), &mut plant),
            Err(e) => panic!("rapier n={n}: {e}"),
        }
    }
    let p = params(1);
    match RapierArm::new(&p.arm, &p.sim) {
        Ok(mut arm) => {
            let mut k = 0u64;
            c.bench_function("rapier_arm_only_n1", |b| {
                b.iter(|| {
                    k += 1;
                    arm.step(black_box(command_nm(k)));
                    black_box(arm.hub_rate_rad_s())
                })
            });
        }
        Err(e) => panic!("rapier arm n=1: {e}"),
    }
    for n in [1usize, 8] {
        match LinearTwin::new(&params(n)) {
            Ok(mut p) => bench_step(c, &format!("twin_step_n{n}"), &mut p),
            Err(e) => panic!("twin n={n}: {e}"),
        }
    }
}

criterion_group!(plant_benches, benches);
criterion_main!(plant_benches);
