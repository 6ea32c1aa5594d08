//! Benchmarks of the sampled loop of a discrete controller (`analysis::discrete_loop`: the
//! margins' open loop and the exact stability verdict of the sampled closed loop) on the
//! paper's plant (K = 20, Td = 0.2 s, one flexible mode, dt = 1 ms, a discrete PI), with its
//! delay of 200 samples and with 500 and 5000 samples; and, as the bare reference of the
//! verdict, the dense eigenvalues of the assembled closed-loop matrix (size
//! delay + plant + controller order) of the same loops.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::PlantModel;
use flexarm_control::analysis::{QTf, discrete_loop};
use nalgebra::DMatrix;

fn pi() -> QTf {
    QTf {
        num: vec![0.0500125, -0.05],
        den: vec![1.0, -1.0],
        delay_samples: 0,
    }
}

fn plant(delay_samples: usize) -> PlantModel {
    let mut p = PlantModel::paper();
    p.delay_s = delay_samples as f64 * 1e-3;
    p
}

/// The closed loop's state matrix assembled densely: the plant's ZOH (x⁺ = Ad x + Bd u,
/// y = Cd x), a shift register of `delay` samples on y, the PI (w⁺ = w + e, u = kp e + ki w).
fn dense_closed_loop(delay: usize) -> DMatrix<f64> {
    let p = plant(delay);
    let r0 = p.r0();
    let rational = flexarm_control::tf::Tf {
        num: r0.num.scale(p.gain),
        den: &flexarm_control::poly::Poly::s() * &r0.den,
    };
    let d = flexarm_control::realtime::sections::realise_series(&rational)
        .expect("realise")
        .zoh(1e-3)
        .expect("zoh");
    let (ad, bd, cd) = (d.ad(), d.bd().to_vec(), d.cd().to_vec());
    let np = ad.nrows();
    // C(q) = (0.0500125 − 0.05 q)/(1 − q): u = 0.0500125 e + 0.0000125 w, w⁺ = w + e… with
    // w the running sum of past e: u_k = 0.0500125 e_k + 0.0000125 Σ_{i<k} e_i.
    let (kp, ki) = (0.0500125, 0.0500125 - 0.05);
    let n = np + delay + 1;
    let mut a = DMatrix::zeros(n, n);
    a.view_mut((0, 0), (np, np)).copy_from(&ad);
    // e = −(last register) (or −y when there is no delay).
    let e_of = |a: &mut DMatrix<f64>, row: usize, gain: f64| {
        if delay == 0 {
            for j in 0..np {
                a[(row, j)] -= gain * cd[j];
            }
        } else {
            a[(row, np + delay - 1)] -= gain;
        }
    };
    for i in 0..np {
        a[(i, n - 1)] += bd[i] * ki;
        e_of(&mut a, i, bd[i] * kp);
    }
    if delay > 0 {
        for j in 0..np {
            a[(np, j)] = cd[j];
        }
        for k in 1..delay {
            a[(np + k, np + k - 1)] = 1.0;
        }
    }
    a[(n - 1, n - 1)] = 1.0;
    e_of(&mut a, n - 1, 1.0);
    a
}

fn sampled(c: &mut Criterion) {
    let mut group = c.benchmark_group("sampled loop");
    group.sample_size(10);
    for delay in [200usize, 500, 5000] {
        let p = plant(delay);
        group.bench_function(format!("discrete_loop (paper, PI, delay {delay})"), |b| {
            b.iter(|| {
                // Ok(unstable poles) or the verdict's error (the old code's cap).
                let r = discrete_loop(black_box(&p), &pi(), 1e-3).map(|(_, _, s)| s.unstable_poles);
                black_box(r.is_ok())
            });
        });
        if delay <= 500 {
            let a = dense_closed_loop(delay);
            group.bench_function(
                format!("dense eigenvalues (paper, PI, delay {delay})"),
                |b| {
                    b.iter(|| {
                        let e = black_box(&a).clone().complex_eigenvalues();
                        black_box(e.iter().map(|z| z.norm()).fold(0.0, f64::max))
                    });
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, sampled);
criterion_main!(benches);
