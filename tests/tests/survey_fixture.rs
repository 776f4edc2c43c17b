//! The survey path end to end against numbers from an independent implementation:
//! `fixtures/make_survey_fixture.py` (pure Python) made raw readings of a probe
//! with a known error model at known orientations; the Rust correction from the
//! packed blob and the Rust survey must recover those orientations.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::fixtures;
use mwd_calib_cli::calfile::{CalibrationDoc, LoadedBlob};
use mwd_calib_cli::survey::{self, SurveySettings};
use mwd_core::{angle_difference, ProbeCorrection, Survey, Vec3};
use std::collections::HashMap;

#[derive(Debug, serde::Deserialize)]
struct Expected {
    id: String,
    inc: f64,
    azi: Option<f64>,
    gtf: Option<f64>,
    mtf: f64,
    g_total: f64,
    b_total: f64,
    dip: f64,
}

fn expected() -> HashMap<String, Expected> {
    csv::Reader::from_path(fixtures().join("survey-expected.csv"))
        .unwrap()
        .deserialize::<Expected>()
        .map(|r| {
            let r = r.unwrap();
            (r.id.clone(), r)
        })
        .collect()
}

fn diff(a: Option<f64>, b: Option<f64>) -> f64 {
    match (a, b) {
        (Some(a), Some(b)) => angle_difference(a, b).abs(),
        (None, None) => 0.0,
        _ => f64::INFINITY,
    }
}

#[test]
fn corrected_surveys_match_the_independent_truth_in_f64() {
    let blob = LoadedBlob::read(&fixtures().join("probe.cal")).unwrap();
    let settings = SurveySettings {
        correction: mwd_core::ProbeCorrection::new(blob.calibration.model.constant().unwrap()),
        ..SurveySettings::default()
    };
    let (_, rows) = survey::run(&fixtures().join("survey-raw.csv"), &settings).unwrap();
    let want = expected();
    assert_eq!(rows.len(), want.len());
    let mut worst = 0.0_f64;
    for r in &rows {
        let e = &want[r.id.as_deref().unwrap()];
        let errs = [
            (r.inc - e.inc).abs(),
            diff(r.azi, e.azi),
            diff(r.gtf, e.gtf),
            diff(r.mtf, Some(e.mtf)),
            (r.dip.unwrap() - e.dip).abs(),
        ];
        worst = errs.iter().fold(worst, |w, &x| w.max(x));
        assert!(errs.iter().all(|&x| x <= 1e-9), "{}: errors {errs:?}", e.id);
        assert!((r.g_total - e.g_total).abs() <= 1e-12, "{}", e.id);
        assert!((r.b_total.unwrap() - e.b_total).abs() <= 1e-8, "{}", e.id);
    }
    eprintln!("worst f64 angle error {worst:.2e}°");
}

/// The firmware computes in f32 from the same counts and blob; it must agree with
/// the truth to single-precision rounding (≤ 2e-3° here).
#[test]
fn corrected_surveys_match_in_f32_as_the_firmware_computes() {
    let blob = LoadedBlob::read(&fixtures().join("probe.cal")).unwrap();
    let probe = ProbeCorrection::<f32>::new(&blob.calibration.model.constant().unwrap().cast());
    let want = expected();
    let table =
        mwd_calib::read::csv::Table::read(&fixtures().join("survey-raw.csv"), &survey::RAW_COLUMNS)
            .unwrap();
    let mut worst = 0.0_f64;
    for row in table.rows() {
        let v = |a: &str, b: &str, c: &str| {
            Vec3::new(
                row.number(a).unwrap(),
                row.number(b).unwrap(),
                row.number(c).unwrap(),
            )
            .cast::<f32>()
        };
        let (g, b) = probe.correct(v("gx", "gy", "gz"), v("bx", "by", "bz"));
        let s = Survey::from_vectors(g, b).unwrap();
        let e = &want[row.text("id").unwrap()];
        let widen = |x: Option<f32>| x.map(f64::from);
        let mut errs = vec![
            (f64::from(s.inclination) - e.inc).abs(),
            (f64::from(s.dip) - e.dip).abs(),
        ];
        if e.inc >= 1.0 {
            errs.push(diff(widen(s.azimuth), e.azi));
            errs.push(diff(widen(s.gravity_toolface), e.gtf));
        }
        errs.push(diff(widen(s.magnetic_toolface), Some(e.mtf)));
        worst = errs.iter().fold(worst, |w, &x| w.max(x));
        assert!(errs.iter().all(|&x| x <= 2e-3), "{}: errors {errs:?}", e.id);
    }
    eprintln!("worst f32 angle error {worst:.2e}°");
}

#[test]
fn committed_blob_is_the_packed_json_and_the_python_encoding() {
    let path = fixtures().join("probe-model.json");
    let doc = CalibrationDoc::read(&path).unwrap();
    let packed = doc.to_calibration(&path).unwrap().to_bytes().unwrap();
    let committed = std::fs::read(fixtures().join("probe.cal")).unwrap();
    assert_eq!(
        packed.as_slice(),
        committed.as_slice(),
        "re-run the pack command in make_survey_fixture.py"
    );
    // And both are what an independent encoder of DESIGN.md's layout wrote
    // (fixtures/encode_blob.py: Python's struct and zlib).
    let python = std::fs::read(fixtures().join("probe-python.cal")).unwrap();
    assert_eq!(packed.as_slice(), python.as_slice());
}

/// `survey` runs the probe's pipeline (filters off); before it, `survey` corrected
/// and surveyed each row directly. The two give the same surveys to the last bit.
#[test]
fn the_pipeline_gives_the_direct_surveys_bit_for_bit() {
    let blob = LoadedBlob::read(&fixtures().join("probe.cal")).unwrap();
    let correction = mwd_core::ProbeCorrection::new(blob.calibration.model.constant().unwrap());
    let settings = SurveySettings {
        correction,
        ..SurveySettings::default()
    };
    let (_, rows) = survey::run(&fixtures().join("survey-raw.csv"), &settings).unwrap();
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(fixtures().join("survey-raw.csv"))
        .unwrap();
    let raw: Vec<[f64; 6]> = reader
        .deserialize::<HashMap<String, String>>()
        .map(|r| {
            let r = r.unwrap();
            ["gx", "gy", "gz", "bx", "by", "bz"].map(|c| r[c].parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), raw.len());
    for (row, [gx, gy, gz, bx, by, bz]) in rows.iter().zip(raw) {
        let (g, b) = correction.correct(Vec3::new(gx, gy, gz), Vec3::new(bx, by, bz));
        let s = Survey::from_vectors(g, b).unwrap();
        let q = mwd_core::Qc::check(&s, &settings.reference, &settings.limits);
        let bits = |v: f64| v.to_bits();
        assert_eq!(bits(row.inc), bits(s.inclination), "line {}", row.line);
        assert_eq!(row.azi.map(bits), s.azimuth.map(bits), "line {}", row.line);
        assert_eq!(row.gtf.map(bits), s.gravity_toolface.map(bits));
        assert_eq!(row.mtf.map(bits), s.magnetic_toolface.map(bits));
        assert_eq!(bits(row.g_total), bits(s.g_total));
        assert_eq!(bits(row.b_total.unwrap()), bits(s.b_total));
        assert_eq!(bits(row.dip.unwrap()), bits(s.dip));
        assert_eq!(bits(row.qc.g_total.deviation), bits(q.g_total.deviation));
        assert_eq!(row.qc.pass, q.pass());
    }
}
