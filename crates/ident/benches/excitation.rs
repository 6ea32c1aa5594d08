//! The cost of the excitation, old (direct sums of sines) against new (FFT, shared design),
//! in one run:
//! - `multisine_crest_passes`: the 40 crest-factor passes alone;
//! - `multisine_build`: the whole design, and a hit of the process-wide cache;
//! - `sweep_point_linear_twin`: what one point of a linear sweep that varies only the plant
//!   does for its identification (nominal model, excitation, experiment on the linear twin of
//!   the paper-sized arm, FRF estimate, fit), with each way of getting the excitation.
//!
//! The spec is the runner's default identification excitation: 10 s periods at 1 kHz,
//! 120 lines over 1–400 rad/s (30 of them around the motor pair, 30 around the first mode),
//! one transient and four measured periods.

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::PlantModel;
use flexarm_ident::{
    DenseBand, FitOptions, FrfOptions, Multisine, MultisineSpec, estimate, excitation::CrestPasses,
    fit, run,
};
use flexarm_plant::{LinearModel, LinearTwin, PlantParams};
use std::hint::black_box;

/// The runner's default excitation for a nominal model (mirrors its `excitation()`).
fn runner_spec(nominal: &PlantModel, dt_s: f64) -> MultisineSpec {
    let lines = 120;
    let mut dense = vec![DenseBand {
        center_rad_s: nominal.motor.freq_rad_s,
        half_width_rel: 0.25,
        n_lines: lines / 4,
    }];
    if let Some(m) = nominal.modes.first() {
        dense.push(DenseBand {
            center_rad_s: 0.5 * (m.antiresonance_rad_s + m.resonance_rad_s),
            half_width_rel: 0.15,
            n_lines: lines / 4,
        });
    }
    MultisineSpec {
        dt_s,
        period_s: (1.001 * 2.0 * std::f64::consts::PI).max(10.0),
        band_lo_rad_s: 1.0,
        band_hi_rad_s: 400.0,
        n_lines: lines - dense.iter().map(|d| d.n_lines).sum::<usize>(),
        dense,
        periods: 4,
        transient_periods: 1,
        ..MultisineSpec::default()
    }
}

fn nominal(params: &PlantParams) -> PlantModel {
    LinearModel::new(params)
        .and_then(|m| m.nominal_model())
        .expect("nominal model")
}

/// One sweep point's identification with `excitation` as the way to get the multisine.
fn sweep_point<M: std::ops::Deref<Target = Multisine>>(
    params: &PlantParams,
    excitation: impl Fn(MultisineSpec) -> M,
) -> f64 {
    let nominal = nominal(params);
    let ms = excitation(runner_spec(&nominal, params.sim.dt_s));
    let mut twin = LinearTwin::new(params).expect("twin");
    let record = run(&mut twin, &ms).expect("experiment");
    let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
    fit(&frf, &FitOptions::default())
        .expect("fit")
        .model
        .delay_s
}

fn bench(c: &mut Criterion) {
    let params = PlantParams::default();
    let spec = runner_spec(&nominal(&params), params.sim.dt_s);

    let mut g = c.benchmark_group("multisine_crest_passes");
    g.sample_size(10);
    let passes = CrestPasses::new(&spec).expect("spec");
    g.bench_function("direct_sum", |b| {
        b.iter(|| black_box(&passes).run_direct_sum())
    });
    g.bench_function("fft", |b| b.iter(|| black_box(&passes).run_fft()));
    g.finish();

    let mut g = c.benchmark_group("multisine_build");
    g.sample_size(10);
    g.bench_function("direct_sum", |b| {
        b.iter(|| Multisine::new_direct_sum(black_box(spec.clone())).expect("design"))
    });
    g.bench_function("fft", |b| {
        b.iter(|| Multisine::new(black_box(spec.clone())).expect("design"))
    });
    g.bench_function("shared_hit", |b| {
        b.iter(|| Multisine::shared(black_box(spec.clone())).expect("design"))
    });
    g.finish();

    let mut g = c.benchmark_group("sweep_point_linear_twin");
    g.sample_size(10);
    g.bench_function("direct_sum_each_point", |b| {
        b.iter(|| {
            sweep_point(black_box(&params), |s| {
                Box::new(Multisine::new_direct_sum(s).expect("design"))
            })
        })
    });
    g.bench_function("fft_each_point", |b| {
        b.iter(|| {
            sweep_point(black_box(&params), |s| {
                Box::new(Multisine::new(s).expect("design"))
            })
        })
    });
    g.bench_function("shared", |b| {
        b.iter(|| {
            sweep_point(black_box(&params), |s| {
                Multisine::shared(s).expect("design")
            })
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
