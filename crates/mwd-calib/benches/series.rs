//! Reading the 10 Hz rotation-table fixture (4260 log rows, 24 windows) through its
//! schedule, from CSV and from the two-sheet .xlsx:
//! `cargo bench -p mwd-calib --bench series`.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use mwd_calib::read::profile::Profile;
use mwd_calib::read::schedule::{parse_series, SeriesInput};
use mwd_calib::read::stand::FieldOverrides;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(name)
}

fn bench(c: &mut Criterion) {
    let profile = Profile::read(&fixture("profiles/rotation-table-series.toml")).unwrap();
    for (name, log, schedule) in [
        ("csv", "series-log.csv", "series-schedule.csv"),
        ("xlsx", "series-log.xlsx", "series-log.xlsx"),
    ] {
        let (log, schedule) = (fixture(log), fixture(schedule));
        let (lb, sb) = (
            std::fs::read(&log).unwrap(),
            std::fs::read(&schedule).unwrap(),
        );
        let input = SeriesInput {
            log: &log,
            log_bytes: &lb,
            log_sheet: None,
            schedule: &schedule,
            schedule_bytes: &sb,
            schedule_sheet: None,
        };
        c.bench_function(&format!("series log + schedule, {name}"), |b| {
            b.iter(|| {
                parse_series(
                    std::hint::black_box(input),
                    FieldOverrides::default(),
                    &profile,
                    None,
                )
                .unwrap()
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
