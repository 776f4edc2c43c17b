//! Thermal fit time for 4 plateaus × 24 stand positions (target ≤ 100 ms for the
//! fit; the default also cross-validates, one reduced fit per plateau and
//! candidate degree): `cargo bench -p mwd-calib --bench thermal`.
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing
)]

use criterion::{criterion_group, criterion_main, Criterion};
use mwd_calib::fit::{fit_thermal, Degrees, FitOptions, ThermalOptions};
use mwd_calib::read::stand::{self, FieldOverrides};
use mwd_calib::sim::stand_run::{named_design, Noise};
use mwd_calib::sim::thermal_truth::{simulate_plateaus, to_thermal_stand_csv, ThermalTruth};
use std::path::Path;

fn bench(c: &mut Criterion) {
    let truth = ThermalTruth::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/thermal-truth.toml"),
    )
    .unwrap();
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.02,
    };
    let design = named_design("standard-24").unwrap();
    let sim = simulate_plateaus(
        &truth,
        &design,
        noise,
        10,
        &[0.0, 50.0, 100.0, 150.0],
        0.2,
        1,
    )
    .unwrap();
    let csv = to_thermal_stand_csv(&truth, &sim, &[]);
    let table = mwd_calib::read::csv::Table::parse(
        Path::new("bench.csv"),
        csv.as_bytes(),
        &stand::STAND_COLUMNS,
    )
    .unwrap();
    let data = stand::parse(&table, FieldOverrides::default()).unwrap();
    let mut g = c.benchmark_group("thermal");
    g.sample_size(10);
    for (name, opts) in [
        (
            "degree 2, order 1",
            ThermalOptions {
                degrees: Some(Degrees::all(2)),
                cross_validate: false,
                ..ThermalOptions::default()
            },
        ),
        (
            "default: cross-validated degree, order 1",
            ThermalOptions::default(),
        ),
        (
            "degree 3, order 3",
            ThermalOptions {
                fit: FitOptions {
                    order: 3,
                    ..FitOptions::default()
                },
                degrees: Some(Degrees::all(3)),
                cross_validate: false,
                ..ThermalOptions::default()
            },
        ),
    ] {
        g.bench_function(format!("4 plateaus × 24 positions, {name}"), |b| {
            b.iter(|| fit_thermal(&data.positions, &data.field, &opts).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
