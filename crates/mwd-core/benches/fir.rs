//! FIR and pipeline throughput: `cargo bench -p mwd-core --bench fir`.
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing
)]

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use mwd_core::filter::{FirCoefficients, FirSpec, FirState, LimitConfig};
use mwd_core::pipeline::{PipelineState, ProbePipeline};
use mwd_core::{ProbeCorrection, ProbeModel, Vec3};

fn paper_taps<T: mwd_core::Real>() -> [T; 111] {
    let plan = FirSpec::paper_example(20.0).plan().unwrap();
    let mut taps = [T::zero(); 111];
    plan.taps_into(&mut taps).unwrap();
    taps
}

fn signal<T: mwd_core::Real>(n: usize) -> Vec<T> {
    (0..n)
        .map(|k| T::of((k as f64 * 0.37).sin() + 0.1 * (k as f64 * 2.1).cos()))
        .collect()
}

fn bench(c: &mut Criterion) {
    let x32 = signal::<f32>(4096);
    let x64 = signal::<f64>(4096);
    let c32 = FirCoefficients::<f32, 111>::new(&paper_taps::<f32>()).unwrap();
    let c64 = FirCoefficients::<f64, 111>::new(&paper_taps::<f64>()).unwrap();

    let mut g = c.benchmark_group("fir111");
    g.throughput(Throughput::Elements(x32.len() as u64));
    g.bench_function("f32 per-sample", |b| {
        let mut s = FirState::<f32, 111>::new();
        b.iter(|| {
            let mut acc = 0.0;
            for x in &x32 {
                acc += s.process(&c32, black_box(*x));
            }
            acc
        })
    });
    g.bench_function("f32 block", |b| {
        let mut s = FirState::<f32, 111>::new();
        let mut y = vec![0.0_f32; x32.len()];
        b.iter(|| s.process_block(&c32, black_box(&x32), &mut y))
    });
    g.bench_function("f64 block", |b| {
        let mut s = FirState::<f64, 111>::new();
        let mut y = vec![0.0_f64; x64.len()];
        b.iter(|| s.process_block(&c64, black_box(&x64), &mut y))
    });
    g.finish();

    let mut g = c.benchmark_group("pipeline");
    g.throughput(Throughput::Elements(256));
    let correction = ProbeCorrection::new(&ProbeModel::<f32>::identity());
    let limit_g = LimitConfig::new(0.05_f32, 5).unwrap();
    let limit_b = LimitConfig::new(500.0_f32, 5).unwrap();
    g.bench_function("six channels, 111 taps, f32, per sample", |b| {
        let mut state = Box::new(PipelineState::<f32, 111>::new());
        b.iter(|| {
            let mut p = ProbePipeline::new(&mut state, correction, c32, limit_g, limit_b);
            {
                let mut last = None;
                for k in 0..256 {
                    let s = (k as f32 * 0.01).sin() * 0.001;
                    last = p.push(
                        black_box(Vec3::new(0.3 + s, 0.2, 0.93)),
                        black_box(Vec3::new(20_000.0, 5_000.0 + s, 45_000.0)),
                    );
                }
                last
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
