//! End-to-end identification of a 3-segment arm with 3 modes over [0.5, 1000] rad/s
//! (`random_arm(2002, 3, Drive::Above)` of the tests, the wide-band experiment of 400 lines,
//! one transient + three measured 12.567 s periods at 1 kHz): experiment + FRF + fit, on the
//! linear twin and on the rapier arm, each beside the bare simulation of the same experiment
//! (the baseline of the same run).

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_ident::{FitOptions, FrfOptions, estimate, fit, run};
use flexarm_plant::{LinearTwin, Plant, RapierPlant};
use std::hint::black_box;

#[path = "../tests/common/mod.rs"]
mod common;

use common::arms::{Drive, random_arm, wide_band};

fn simulate<P: Plant>(plant: &mut P, u: &[f64]) -> f64 {
    plant.reset();
    u.iter().map(|&v| plant.step(v)).sum()
}

fn bench(c: &mut Criterion) {
    let (params, nominal) = random_arm(2002, 3, Drive::Above);
    let ms = wide_band(3, 1);
    let u = ms.signal();
    let opts = FitOptions {
        n_modes: nominal.modes.len(),
        drive_hint_rad_s: Some(params.motor.freq_rad_s),
        ..FitOptions::default()
    };
    let mut g = c.benchmark_group("identify_3_segments_0.5_1000");
    g.sample_size(10);
    let mut twin = LinearTwin::new(&params).expect("twin");
    g.bench_function("twin_simulation_only", |b| {
        b.iter(|| simulate(&mut twin, black_box(&u)))
    });
    g.bench_function("twin_experiment_frf_fit", |b| {
        b.iter(|| {
            let rec = run(&mut twin, black_box(&ms)).expect("experiment");
            let frf = estimate(&rec, &FrfOptions::default()).expect("frf");
            fit(&frf, &opts).expect("fit")
        })
    });
    let mut arm = RapierPlant::new(&params).expect("rapier");
    g.bench_function("rapier_simulation_only", |b| {
        b.iter(|| simulate(&mut arm, black_box(&u)))
    });
    g.bench_function("rapier_experiment_frf_fit", |b| {
        b.iter(|| {
            let rec = run(&mut arm, black_box(&ms)).expect("experiment");
            let frf = estimate(&rec, &FrfOptions::default()).expect("frf");
            fit(&frf, &opts).expect("fit")
        })
    });
    // The analysis alone, from a recorded experiment.
    let rec = run(&mut twin, &ms).expect("experiment");
    g.bench_function("twin_frf_only", |b| {
        b.iter(|| estimate(black_box(&rec), &FrfOptions::default()).expect("frf"))
    });
    let frf = estimate(&rec, &FrfOptions::default()).expect("frf");
    g.bench_function("twin_fit_only", |b| {
        b.iter(|| fit(black_box(&frf), &opts).expect("fit"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
