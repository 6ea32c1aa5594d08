//! Benchmarks of the design and the exact-delay analysis: one full design + margins with the
//! stability verdict, on the dense reference grid (20 000 log points, 1e-3…3e3 rad/s,
//! refined for the delays) and on the adaptive grid (the same crossings); the verdict alone;
//! and the paper's 200 × 200 VM map with 2000 frequencies: the direct kernel (every cell ×
//! frequency, the baseline), the pruned kernel, and with the re-check of the
//! stability-boundary cells (ε = 0 and ε = 1e-4, as `flexarm analyze vm-map`).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::PlantModel;
use flexarm_control::analysis::{
    FreqGrid, OpenLoop, VmMapSpec, vm_map, vm_map_checked, vm_map_direct,
};
use flexarm_control::design::{DesignParams, SmithDesign};

fn design_and_margins(c: &mut Criterion) {
    let plant = PlantModel::paper();
    let params = DesignParams::paper();
    let dense = FreqGrid::default();
    let seeds = FreqGrid::adaptive();
    c.bench_function(
        "design + margins + stability (paper, dense 20k grid)",
        |b| {
            b.iter(|| {
                let d = SmithDesign::new(black_box(&params)).expect("design");
                let ol = OpenLoop::from_plant(&plant, &d.c1()).expect("loop");
                let m = ol.margins(&dense).expect("margins");
                let v = ol.stability().expect("verdict");
                black_box((m.vector_margin, v.unstable_poles))
            });
        },
    );
    c.bench_function("design + margins + stability (paper, adaptive grid)", |b| {
        b.iter(|| {
            let d = SmithDesign::new(black_box(&params)).expect("design");
            let ol = OpenLoop::from_plant(&plant, &d.c1()).expect("loop");
            let (m, _) = ol.margins_adaptive(&seeds).expect("margins");
            let v = ol.stability().expect("verdict");
            black_box((m.vector_margin, v.unstable_poles))
        });
    });
    let ol = OpenLoop::from_plant(&plant, &SmithDesign::new(&params).expect("d").c1()).expect("l");
    c.bench_function("stability verdict (paper loop)", |b| {
        b.iter(|| black_box(ol.stability().expect("verdict").unstable_poles));
    });
    let mut eps = params.clone();
    eps.epsilon_s = 1e-4;
    let ol = OpenLoop::from_plant(&plant, &SmithDesign::new(&eps).expect("d").c1()).expect("l");
    c.bench_function("stability verdict (paper loop, eps = 1e-4)", |b| {
        b.iter(|| black_box(ol.stability().expect("verdict").unstable_poles));
    });
}

fn vm_map_paper(c: &mut Criterion) {
    let plant = PlantModel::paper();
    let spec = VmMapSpec::paper();
    let mut group = c.benchmark_group("vm map");
    group.sample_size(10);
    for eps in [0.0, 1e-4] {
        let mut params = DesignParams::paper();
        params.epsilon_s = eps;
        let c1 = SmithDesign::new(&params).expect("design").c1();
        let mut spec = spec;
        // As `flexarm analyze vm-map`: the highest frequency doubled until χ's delay-free
        // term dominates there (6e3 rad/s for ε = 0, 4.8e4 rad/s for ε = 1e-4).
        while vm_map(
            &plant,
            &c1,
            &VmMapSpec {
                gain_points: 1,
                delay_points: 1,
                ..spec
            },
        )
        .is_err()
        {
            spec.freqs.max_rad_s *= 2.0;
        }
        group.bench_function(
            format!("200 x 200 x 2000 (Fig. 7), direct kernel, eps = {eps}"),
            |b| {
                b.iter(|| black_box(vm_map_direct(&plant, &c1, black_box(&spec)).expect("map")));
            },
        );
        group.bench_function(format!("200 x 200 x 2000 (Fig. 7), eps = {eps}"), |b| {
            b.iter(|| black_box(vm_map(&plant, &c1, black_box(&spec)).expect("map")));
        });
        group.bench_function(
            format!("200 x 200 x 2000 + boundary re-check, eps = {eps}"),
            |b| {
                b.iter(|| black_box(vm_map_checked(&plant, &c1, black_box(&spec)).expect("map")));
            },
        );
    }
    group.finish();
}

criterion_group!(benches, design_and_margins, vm_map_paper);
criterion_main!(benches);
