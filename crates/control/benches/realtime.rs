//! Real-time cost: one `step` of each controller (target well under 1 µs) and a 60 s
//! closed-loop linear simulation at dt = 1 ms (60 001 samples).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::realtime::{DiscreteBaseline, DiscreteSmith, RealTimeController};
use flexarm_control::sim::{LinearLoop, Scenario};
use flexarm_control::{BaselineTuning, PlantModel};

fn smith() -> DiscreteSmith {
    let params = DesignParams {
        epsilon_s: 1e-3,
        prefilter: Prefilter::TimeConstant { tau_s: 1.0 / 0.355 },
        ..DesignParams::paper()
    };
    let design = SmithDesign::new(&params).expect("paper design");
    DiscreteSmith::from_design(&design, 1e-3, Some(50.0)).expect("realisable")
}

fn baseline() -> DiscreteBaseline {
    let tuning = BaselineTuning::default_for(20.0, 0.2).expect("tuning");
    DiscreteBaseline::new(&tuning, 1e-3, Some(50.0)).expect("baseline")
}

fn steps(c: &mut Criterion) {
    let mut s = smith();
    let mut y = 0.0;
    c.bench_function("DiscreteSmith::step", |b| {
        b.iter(|| {
            let u = s.step(black_box(1.0), black_box(y));
            y = 0.999 * y + 1e-3 * u;
            u
        })
    });
    let mut bl = baseline();
    let mut y = 0.0;
    c.bench_function("DiscreteBaseline::step", |b| {
        b.iter(|| {
            let u = bl.step(black_box(1.0), black_box(y));
            y = 0.999 * y + 1e-3 * u;
            u
        })
    });
}

fn simulation(c: &mut Criterion) {
    let mut lp = LinearLoop::new(&PlantModel::paper(), 1e-3).expect("loop");
    let scenario = Scenario::setpoint_step(60.0);
    let mut s = smith();
    c.bench_function("LinearLoop 60 s, DiscreteSmith", |b| {
        b.iter(|| lp.run(&mut s, black_box(&scenario)).expect("run"))
    });
    let mut bl = baseline();
    c.bench_function("LinearLoop 60 s, DiscreteBaseline", |b| {
        b.iter(|| lp.run(&mut bl, black_box(&scenario)).expect("run"))
    });
}

criterion_group!(benches, steps, simulation);
criterion_main!(benches);
