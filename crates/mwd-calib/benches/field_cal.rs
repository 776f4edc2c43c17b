//! Field calibration time for 24 shots (8 pointing directions, two 8-shot roll
//! runs; target < 50 ms): `cargo bench -p mwd-calib --bench field_cal`.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use mwd_calib::field_cal::simulate::{simulate, ShotDesign};
use mwd_calib::field_cal::{fit, FieldCalOptions, Reference};
use mwd_calib::sim::truth::Truth;

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/field-cal-truth.toml");
    let truth = Truth::read(&path).unwrap();
    let o = FieldCalOptions::default();
    for (name, design, reference) in [
        ("field-cal 24 shots", ShotDesign::default(), true),
        (
            "field-cal 24 shots, no reference field",
            ShotDesign::default(),
            false,
        ),
        (
            "field-cal 56 shots (24 directions, 4 runs of 8)",
            ShotDesign {
                directions: 24,
                roll_runs: 4,
                ..ShotDesign::default()
            },
            true,
        ),
    ] {
        let shots: Vec<_> = simulate(&truth, &design)
            .unwrap()
            .into_iter()
            .map(|s| s.shot)
            .collect();
        let r = if reference {
            Reference {
                b_total: Some(truth.field.b_total_nt),
                dip: Some(truth.field.dip_deg),
            }
        } else {
            Reference::default()
        };
        c.bench_function(name, |b| {
            b.iter(|| fit(std::hint::black_box(&shots), &r, &o).unwrap())
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
