//! The identification of a 60 s record at 1 kHz (paper plant, one mode, 30 dB SNR):
//! non-parametric estimate, parametric fit, and both together.

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::PlantModel;
use flexarm_ident::{FitOptions, FrfOptions, estimate, fit, run};
use std::hint::black_box;

#[path = "../tests/common/mod.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let truth = PlantModel::paper();
    let ms = common::paper_excitation();
    let mut clean = common::SimPlant::new(&truth, ms.dt_s());
    let clean_rec = run(&mut clean, &ms).expect("experiment");
    let noise = common::rms(&clean_rec.rate_rad_s, ms.period_samples()) / 10f64.powf(1.5);
    let mut plant = common::SimPlant::new(&truth, ms.dt_s()).with_noise(noise, 5);
    let record = run(&mut plant, &ms).expect("experiment");
    let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
    let opts = FitOptions::default();

    let mut g = c.benchmark_group("ident_60s_1khz");
    g.sample_size(20);
    g.bench_function("estimate_frf", |b| {
        b.iter(|| estimate(black_box(&record), &FrfOptions::default()).expect("estimate"))
    });
    g.bench_function("fit", |b| {
        b.iter(|| fit(black_box(&frf), &opts).expect("fit"))
    });
    g.bench_function("estimate_and_fit", |b| {
        b.iter(|| {
            let frf = estimate(black_box(&record), &FrfOptions::default()).expect("estimate");
            fit(&frf, &opts).expect("fit")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
