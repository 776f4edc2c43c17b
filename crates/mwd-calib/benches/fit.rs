//! Fit time for 24, 100 and 1000 stand positions: `cargo bench -p mwd-calib --bench fit`.
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing
)]

use criterion::{criterion_group, criterion_main, Criterion};
use mwd_calib::fit::{fit, FitOptions};
use mwd_calib::read::stand::{self, FieldOverrides, StandData};
use mwd_calib::sim::stand_run::{named_design, simulate, to_stand_csv, DesignedPosition, Noise};
use mwd_calib::sim::truth::Truth;
use std::path::Path;

fn stand(n: usize) -> StandData {
    let truth = Truth::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/table1-truth.toml"),
    )
    .unwrap();
    let design: Vec<DesignedPosition> = if n == 24 {
        named_design("standard-24").unwrap()
    } else {
        // A golden-angle spiral over inclination, toolface and azimuth.
        (0..n)
            .map(|k| {
                let u = (k as f64 + 0.5) / n as f64;
                DesignedPosition {
                    id: format!("P{k}"),
                    inc: (1.0 - 2.0 * u).acos().to_degrees(),
                    azi: (k as f64 * 137.507_764) % 360.0,
                    hs: (k as f64 * 222.492_236) % 360.0,
                }
            })
            .collect()
    };
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.02,
    };
    let sim = simulate(&truth, &design, noise, 10, 1).unwrap();
    let csv = to_stand_csv(&truth, &sim, &[]);
    let table = mwd_calib::read::csv::Table::parse(
        Path::new("bench.csv"),
        csv.as_bytes(),
        &stand::STAND_COLUMNS,
    )
    .unwrap();
    stand::parse(&table, FieldOverrides::default()).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    for n in [24, 100, 1000] {
        let data = stand(n);
        for (name, opts) in [
            ("refined order 1", FitOptions::default()),
            (
                "paper order 1",
                FitOptions {
                    paper_only: true,
                    ..FitOptions::default()
                },
            ),
            (
                "refined order 3",
                FitOptions {
                    order: 3,
                    ..FitOptions::default()
                },
            ),
        ] {
            g.bench_function(format!("{n} positions, {name}"), |b| {
                b.iter(|| fit(&data.positions, &data.field, &opts).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
