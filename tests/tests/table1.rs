//! The paper's Table 1 case end to end: a sensor-error truth that reproduces the
//! paper's "before" columns, a 24-position stand run simulated from it
//! (`fixtures/stand.csv`), the fit, and the corrected angles at the eight Table 1
//! positions from fresh noisy readings.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::fixtures;
use mwd_calib::fit::{fit, FitOptions};
use mwd_calib::read::stand::{self, FieldOverrides};
use mwd_calib::sim::stand_run::{named_design, simulate, Noise};
use mwd_calib::sim::truth::Truth;
use mwd_core::{angle_difference, ProbeCorrection, ProbeModel, Survey, Vec3};

#[derive(Debug, serde::Deserialize)]
struct Row {
    hs: f64,
    azi_ref: f64,
    azi_before: f64,
    azi_after: f64,
    inc_ref: f64,
    inc_before: f64,
    inc_after: f64,
}

fn table1() -> Vec<Row> {
    csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(fixtures().join("table1.csv"))
        .unwrap()
        .deserialize()
        .map(Result::unwrap)
        .collect()
}

fn truth() -> Truth {
    Truth::read(&fixtures().join("table1-truth.toml")).unwrap()
}

/// Surveys the mean of `samples` with `model`; errors against the row's reference.
fn errors(model: &ProbeModel<f64>, samples: &[(Vec3<f64>, Vec3<f64>)], row: &Row) -> (f64, f64) {
    let n = samples.len() as f64;
    let (g, b) = samples
        .iter()
        .fold((Vec3::default(), Vec3::default()), |(g, b), (sg, sb)| {
            (g + *sg, b + *sb)
        });
    let (g, b) = ProbeCorrection::new(model).correct(g * (1.0 / n), b * (1.0 / n));
    let s = Survey::from_vectors(g, b).unwrap();
    (
        s.inclination - row.inc_ref,
        angle_difference(s.azimuth.unwrap(), row.azi_ref),
    )
}

#[test]
fn the_truth_reproduces_the_papers_before_columns() {
    let truth = truth();
    let noiseless = Noise {
        accel_g: 0.0,
        mag_nt: 0.0,
        dial_deg: 0.0,
    };
    let sim = simulate(&truth, &named_design("table1").unwrap(), noiseless, 1, 0).unwrap();
    let rows = table1();
    let mut worst = 0.0_f64;
    for (row, pos) in rows.iter().zip(&sim) {
        assert_eq!(
            (pos.position.hs, pos.position.azi, pos.position.inc),
            (row.hs, row.azi_ref, row.inc_ref)
        );
        let (d_inc, d_azi) = errors(&ProbeModel::identity(), &pos.samples, row);
        let inc_err = (row.inc_ref + d_inc - row.inc_before).abs();
        let azi_err = angle_difference(row.azi_ref + d_azi, row.azi_before).abs();
        worst = worst.max(inc_err).max(azi_err);
        assert!(
            inc_err <= 0.05 && azi_err <= 0.05,
            "{row:?}: uncorrected INC {} AZ {}",
            row.inc_ref + d_inc,
            row.azi_ref + d_azi
        );
    }
    eprintln!("truth vs Table 1 'before': worst {worst:.1e}°");
}

fn fit_fixture(order: usize, paper_only: bool) -> ProbeModel<f64> {
    let stand = stand::read(&fixtures().join("stand.csv"), FieldOverrides::default()).unwrap();
    assert_eq!(stand.positions.len(), 24);
    let opts = FitOptions {
        order,
        paper_only,
        ..FitOptions::default()
    };
    fit(&stand.positions, &stand.field, &opts).unwrap().model()
}

/// Fresh readings at the eight Table 1 positions: 10 samples each with the stand's
/// sensor noise, the probe exactly at the Table 1 angles.
fn fresh_readings(seed: u64) -> Vec<mwd_calib::sim::stand_run::SimulatedPosition> {
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.0,
    };
    simulate(&truth(), &named_design("table1").unwrap(), noise, 10, seed).unwrap()
}

fn worst_after(model: &ProbeModel<f64>, seed: u64) -> (f64, f64) {
    let rows = table1();
    fresh_readings(seed)
        .iter()
        .zip(&rows)
        .fold((0.0_f64, 0.0_f64), |(wi, wa), (p, row)| {
            let (di, da) = errors(model, &p.samples, row);
            (wi.max(di.abs()), wa.max(da.abs()))
        })
}

#[test]
fn the_fit_beats_the_paper_on_table1() {
    let paper_after = table1().iter().fold((0.0_f64, 0.0_f64), |(i, a), r| {
        (
            i.max((r.inc_after - r.inc_ref).abs()),
            a.max(angle_difference(r.azi_after, r.azi_ref).abs()),
        )
    });
    assert!((paper_after.0 - 0.08).abs() < 1e-9 && (paper_after.1 - 0.64).abs() < 1e-9);
    for (order, paper_only, goal) in [(1, false, true), (3, false, true), (1, true, false)] {
        let model = fit_fixture(order, paper_only);
        for seed in [11, 12, 13] {
            let (inc, azi) = worst_after(&model, seed);
            eprintln!(
                "order {order} {}: Table 1 positions, seed {seed}: max |ΔINC| {inc:.4}°, max |ΔAZ| {azi:.4}°",
                if paper_only { "paper (Q1+Q2)" } else { "refined" }
            );
            // The paper's spec, and no worse than the paper's own "after" column.
            assert!(inc <= 0.1 && azi <= 1.0);
            assert!(inc <= paper_after.0 && azi <= paper_after.1);
            if goal {
                // DESIGN.md's target: four to six times better than the paper.
                assert!(inc <= 0.02, "max |ΔINC| {inc}");
                assert!(azi <= 0.10, "max |ΔAZ| {azi}");
            }
        }
    }
}
