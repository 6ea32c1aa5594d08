//! Per-sample cost of an external controller over the pipe (protocol version 1), beside the
//! in-process PI (`kind = "pid"`) as the baseline of the same run.
//!
//! ```text
//! cargo build --release -p flexarm --example external_pi   # the Rust program (optional)
//! cargo bench -p flexarm --bench external -- --warm-up-time 1 --measurement-time 3
//! ```
//! The pipe's overhead is the Rust program's time per sample (its own PI costs nanoseconds);
//! the Python program adds the interpreter's line handling. Measured (2-core machine, load ≈ 7):
//! Rust 7.2 µs, Python 13.3 µs, in-process PI 26 ns; with the earlier reader thread (idle
//! machine) 72.6 and 90.2 µs.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::realtime::{DiscretePid, PidSpec, RealTimeController};
use flexarm_external::{ExternalController, ExternalSpec};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn rust_program() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    // target/<profile>/deps/external-… → target/<profile>/examples/external_pi
    let p = exe.parent()?.parent()?.join("examples/external_pi");
    p.exists().then_some(p)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    let mut pid = DiscretePid::new(&PidSpec::new(0.1, 0.05, 0.0, 0.0), 1e-3).expect("pid");
    let mut k = 0u64;
    g.bench_function("in_process_pid", |b| {
        b.iter(|| {
            k += 1;
            black_box(pid.step(black_box(1.0), black_box((k % 7) as f64 * 0.1)))
        });
    });
    let mut programs = vec![(
        "pipe_python_pi",
        vec![
            "python3".to_owned(),
            repo()
                .join("examples/controllers/pi.py")
                .to_string_lossy()
                .into_owned(),
        ],
    )];
    match rust_program() {
        Some(p) => programs.push(("pipe_rust_pi", vec![p.to_string_lossy().into_owned()])),
        None => println!(
            "pipe_rust_pi skipped: build it first (cargo build --release -p flexarm --example external_pi)"
        ),
    }
    for (name, command) in programs {
        let spec = ExternalSpec {
            command,
            timeout_s: 4.0,
            dir: repo(),
        };
        let Ok(mut ext) = ExternalController::start(name, &spec, 1e-3, None) else {
            println!("{name} skipped: the program does not start");
            continue;
        };
        let mut k = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                black_box(ext.step(black_box(1.0), black_box((k % 7) as f64 * 0.1)))
            });
        });
        assert!(ext.failure().is_none(), "{:?}", ext.failure());
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
