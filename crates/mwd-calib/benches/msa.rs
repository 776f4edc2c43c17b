//! MSA fit time for a 200-station simulated well (target < 50 ms):
//! `cargo bench -p mwd-calib --bench msa`.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use mwd_calib::msa::{fit, MsaOptions};
use mwd_calib::sim::well::{simulate, WellSpec};

fn bench(c: &mut Criterion) {
    let w = simulate(&WellSpec {
        stations: 200,
        ..WellSpec::default()
    })
    .unwrap();
    let readings = w.readings();
    let o = MsaOptions::default();
    c.bench_function("msa 200 stations", |b| {
        b.iter(|| fit(std::hint::black_box(&readings), &w.field, &o).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
