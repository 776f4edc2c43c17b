//! A rig's own files to an accelerometer-only temperature model, with no
//! conversion step: `fixtures/make_rig_thermal_fixture.py` (pure Python, its own
//! forward model, sensor truth and workbook writer) wrote one index-based workbook
//! log per plateau (−5, 28, 60 °C; ADC counts around a zero per channel, the
//! temperature in counts), one schedule shared by them (inclination from
//! horizontal), a control log at 28 °C with its schedule, and per control position
//! the error the true sensor model itself leaves (the window's mean reading
//! through the inverted truth and the closed-form inclination).
//!
//! `fit` reads the three logs with one profile into a one-triad thermal blob;
//! `survey` checks the control positions from their log and schedule; the worst
//! |ΔINC| is within 1.5× the true model's on the same windows.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, fixtures};
use mwd_core::blob::{Calibration, CalibrationModel};
use mwd_core::Sensor;
use std::collections::BTreeMap;
use std::process::{Command, Output};

const PROFILE: &str = "profiles/rig-index-counts.toml";

fn f(name: &str) -> String {
    fixtures().join(name).display().to_string()
}

fn mwd(args: &[&str]) -> Output {
    Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(out: Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Column `name` of a CSV text, by the row's `pos`.
fn column(text: &str, name: &str) -> BTreeMap<String, f64> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let h = r.headers().unwrap().clone();
    let at = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (pos, col) = (at("pos"), at(name));
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            (rec[pos].to_string(), rec[col].parse().unwrap())
        })
        .collect()
}

#[test]
fn the_rigs_files_give_a_temperature_model_as_good_as_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let blob = dir.path().join("rig.cal");
    let blob_s = blob.display().to_string();
    let report = ok(
        mwd(&[
            "fit",
            &f("rig-plateau-m5.xlsx"),
            &f("rig-plateau-28.xlsx"),
            &f("rig-plateau-60.xlsx"),
            "--schedule",
            &f("rig-schedule.csv"),
            "--profile",
            &f(PROFILE),
            "--probe-id",
            "RIG-1",
            "--fit-time",
            "2026-12-21T00:00:00Z",
            "-o",
            &blob_s,
        ]),
        "fit",
    );
    assert!(report.contains("3 plateaus"), "{report}");

    // An accelerometer-only temperature model over the three plateaus.
    let cal = Calibration::decode(&std::fs::read(&blob).unwrap()).unwrap();
    let CalibrationModel::ThermalTriad { sensor, range, .. } = cal.model else {
        panic!("not a one-triad temperature model: {:?}", cal.model);
    };
    assert_eq!(sensor, Sensor::Accelerometer);
    assert!(range.min() < -5.0 && range.max() > 60.0, "{range:?}");

    let surveyed = ok(
        mwd(&[
            "survey",
            &f("rig-control-28.xlsx"),
            "--schedule",
            &f("rig-control-schedule.csv"),
            "--profile",
            &f(PROFILE),
            "--cal",
            &blob_s,
        ]),
        "survey",
    );
    let d_inc = column(&surveyed, "d_inc");
    let inc_ref = column(&surveyed, "inc_ref");
    let truth = std::fs::read_to_string(fixtures().join("rig-control-truth.csv")).unwrap();
    let truth_d = column(&truth, "d_inc_true_model");
    let truth_inc = column(&truth, "inc");
    assert_eq!(d_inc.len(), 10, "{surveyed}");
    assert_eq!(
        d_inc.keys().collect::<Vec<_>>(),
        truth_d.keys().collect::<Vec<_>>()
    );
    // The schedule's angles are the rig's plus 90° (from horizontal).
    for (p, v) in &inc_ref {
        assert!(
            (v - truth_inc[p]).abs() < 1e-6,
            "{p}: {v} vs {}",
            truth_inc[p]
        );
    }
    let worst = |m: &BTreeMap<String, f64>| m.values().fold(0.0_f64, |a, v| a.max(v.abs()));
    let (ours, true_model) = (worst(&d_inc), worst(&truth_d));
    // The truth's own error is the dial's (0.01° σ) and the noise: not zero.
    assert!(true_model > 0.005, "{true_model}");
    assert!(
        ours <= 1.5 * true_model,
        "max |ΔINC| {ours:.4}° against the true model's {true_model:.4}°"
    );
    // Each position close to the truth's own error at it.
    for (p, d) in &d_inc {
        assert!((d - truth_d[p]).abs() < 0.01, "{p}: {d} vs {}", truth_d[p]);
    }
}

#[test]
fn the_generator_writes_the_committed_fixtures() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["make_rig_thermal_fixture.py", "make_profile_fixture.py"] {
        std::fs::copy(fixtures().join(name), dir.path().join(name)).unwrap();
    }
    let out = Command::new("python3")
        .arg(dir.path().join("make_rig_thermal_fixture.py"))
        .output()
        .expect("python3 runs the fixture generator");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for name in [
        "rig-plateau-m5.xlsx",
        "rig-plateau-28.xlsx",
        "rig-plateau-60.xlsx",
        "rig-schedule.csv",
        "rig-control-28.xlsx",
        "rig-control-schedule.csv",
        "rig-control-truth.csv",
        "rig-truth.json",
    ] {
        assert_eq!(
            std::fs::read(dir.path().join(name)).unwrap(),
            std::fs::read(fixtures().join(name)).unwrap(),
            "{name} differs from what the generator writes"
        );
    }
}
