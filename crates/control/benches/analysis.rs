//! Benchmarks of the design and the exact-delay analysis: one full design + margins on the
//! default dense grid (20 000 log points, 1e-3…3e3 rad/s, refined for the delays) with the
//! stability verdict, and the paper's 200 × 200 VM map with 2000 frequencies.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::PlantModel;
use flexarm_control::analysis::{FreqGrid, OpenLoop, VmMapSpec, vm_map};
use flexarm_control::design::{DesignParams, SmithDesign};

fn design_and_margins(c: &mut Criterion) {
    let plant = PlantModel::paper();
    let params = DesignParams::paper();
    let grid = FreqGrid::default();
    c.bench_function("design + margins + stability (paper, 20k grid)", |b| {
        b.iter(|| {
            let d = SmithDesign::new(black_box(&params)).expect("design");
            let ol = OpenLoop::from_plant(&plant, &d.c1()).expect("loop");
            let m = ol.margins(&grid).expect("margins");
            let v = ol.stability().expect("verdict");
            black_box((m.vector_margin, v.unstable_poles))
        });
    });
}

fn vm_map_paper(c: &mut Criterion) {
    let plant = PlantModel::paper();
    let c1 = SmithDesign::paper().expect("design").c1();
    let spec = VmMapSpec::paper();
    let mut group = c.benchmark_group("vm map");
    group.sample_size(10);
    group.bench_function("200 x 200 x 2000 (Fig. 7)", |b| {
        b.iter(|| black_box(vm_map(&plant, &c1, black_box(&spec)).expect("map")));
    });
    group.finish();
}

criterion_group!(benches, design_and_margins, vm_map_paper);
criterion_main!(benches);
