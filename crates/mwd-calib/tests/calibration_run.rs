//! A calibration run from the library alone, without the command line: read a
//! stand file, fit it, sign the blob, build the certificate and record it; each
//! result checked against something the run did not compute itself: the probe's
//! blob decoder and surveying code against where the simulated probe really was,
//! SHA-256 of the bytes on disk, the probe's signature verifier, and the records
//! file read back.
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use ed25519_dalek::SigningKey;
use mwd_calib::certificate::Certificate;
use mwd_calib::fit::FitOptions;
use mwd_calib::read::stand::FieldOverrides;
use mwd_calib::records::Records;
use mwd_calib::report::Spec;
use mwd_calib::run::{
    self, CertificateRequest, ProfileRead, Report, RunContext, StandRead, StandSource, Verdict,
};
use mwd_calib::sim::stand_run::{named_design, simulate, to_stand_csv, Noise, SimulatedPosition};
use mwd_calib::sim::truth::Truth;
use mwd_core::blob::signature::{verify, PublicKey};
use mwd_core::blob::{split_signature, Calibration, CalibrationModel};
use mwd_core::{angle_difference, ProbeCorrection, Survey, Vec3};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

const FIT_TIME: u64 = 1_767_225_600; // 2026-01-01T00:00:00Z

fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A scratch directory of this test's own, emptied first.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The paper's Table 1 probe tumbled through the 24-position design, written as a
/// stand CSV; with where the probe really was at each position.
fn stand_file(dir: &Path) -> (PathBuf, Vec<SimulatedPosition>) {
    let truth = Truth::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/table1-truth.toml"),
    )
    .unwrap();
    let design = named_design("standard-24").unwrap();
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.02,
    };
    let sim = simulate(&truth, &design, noise, 10, 7).unwrap();
    let path = dir.join("stand.csv");
    std::fs::write(&path, to_stand_csv(&truth, &sim, &[])).unwrap();
    (path, sim)
}

fn mean(v: &[Vec3<f64>]) -> Vec3<f64> {
    let n = v.len() as f64;
    let sum = v.iter().fold(
        Vec3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        |s, x| s + *x,
    );
    sum * (1.0 / n)
}

/// The stand file in DESIGN.md's format, hashed as it is read.
fn read(input: &Path) -> StandRead {
    let profile = ProfileRead::default();
    StandSource {
        input,
        sheet: None,
        schedule: None,
        profile: &profile,
        overrides: FieldOverrides::default(),
        digests: true,
    }
    .read()
    .unwrap()
}

#[test]
fn a_fit_with_its_blob_certificate_and_record_from_the_library_alone() {
    let dir = scratch("calibration_run");
    let (input, sim) = stand_file(&dir);
    let key = SigningKey::from_bytes(&[7; 32]);

    // Read the stand, hashing what is read.
    let stand = read(&input);
    assert_eq!(stand.data.positions.len(), 24);
    assert_eq!(stand.inputs.len(), 1);
    let file_bytes = std::fs::read(&input).unwrap();
    assert_eq!(stand.inputs[0].sha256, sha256(&file_bytes));
    assert_eq!(stand.inputs[0].bytes, file_bytes.len() as u64);

    // Fit, sign, certify.
    let blob_path = dir.join("stand.cal");
    let ctx = RunContext::new(
        input.display().to_string(),
        "P-17",
        FIT_TIME,
        blob_path.display().to_string(),
    )
    .signed_by(&key)
    .with_certificate(CertificateRequest {
        stand_id: Some("STAND-2".into()),
        operator: Some("A. Technician".into()),
        ..CertificateRequest::of(&stand, FieldOverrides::default())
    });
    let outcome =
        run::fit_stand(&stand.data, &FitOptions::default(), Spec::default(), &ctx).unwrap();
    assert_eq!(outcome.verdict, Verdict::Pass);
    assert!(outcome.blob_written);
    let Report::Plain(report) = &outcome.report else {
        panic!("a two-triad stand at one temperature gives a plain report");
    };

    // The blob: signed by the key, as the probe's verifier checks it.
    let (unsigned, block) = split_signature(&outcome.blob).unwrap();
    let block = block.expect("the blob is signed");
    let public = PublicKey::from_bytes(&key.verifying_key().to_bytes()).unwrap();
    verify(unsigned, &block, &public).unwrap();

    // It decodes to the fitted model, for this probe and time.
    let decoded = Calibration::decode(&outcome.blob).unwrap();
    assert_eq!(decoded.probe_id.as_str(), "P-17");
    assert_eq!(decoded.fit_time, FIT_TIME);
    let CalibrationModel::Constant(model) = &decoded.model else {
        panic!(
            "a single-temperature blob, got {:?}",
            decoded.model.sensors()
        );
    };
    let fitted = report.fit.model();
    for ((_, a), (_, b)) in model.triads().into_iter().zip(fitted.triads()) {
        for (x, y) in a.axes.iter().zip(&b.axes) {
            for (c, d) in x.coefficients.iter().zip(&y.coefficients) {
                assert!((c - d).abs() <= 1e-6 * d.abs().max(1e-3), "{c} vs {d}");
            }
        }
    }

    // The decoded model, run through the probe's own correction and survey,
    // points where the simulated probe really was at every position (INC within
    // 0.1°, AZ within 1° off vertical: the paper's spec).
    let correction = ProbeCorrection::new(model);
    for s in &sim {
        let g = mean(&s.samples.iter().map(|x| x.0).collect::<Vec<_>>());
        let b = mean(&s.samples.iter().map(|x| x.1).collect::<Vec<_>>());
        let (g, b) = correction.correct(g, b);
        let survey = Survey::from_vectors(g, b).unwrap();
        let inc_err = survey.inclination - s.actual.inclination;
        assert!(inc_err.abs() < 0.1, "{}: ΔINC {inc_err}", s.position.id);
        if (5.0..=175.0).contains(&s.actual.inclination) {
            let azi_err = angle_difference(survey.azimuth.unwrap(), s.actual.azimuth);
            assert!(azi_err.abs() < 1.0, "{}: ΔAZ {azi_err}", s.position.id);
        }
    }

    // The certificate names the bytes: the blob's SHA-256 and the stand file's.
    let cert = outcome
        .certificate
        .as_ref()
        .expect("a certificate was asked for");
    assert_eq!(cert.identity.blob.sha256, sha256(&outcome.blob));
    assert_eq!(cert.identity.blob.bytes, outcome.blob.len() as u64);
    assert_eq!(cert.identity.blob.name, blob_path.display().to_string());
    assert_eq!(cert.identity.inputs[0].sha256, sha256(&file_bytes));
    assert_eq!(cert.identity.fit_time, "2026-01-01T00:00:00Z");
    assert_eq!(cert.identity.stand_id.as_deref(), Some("STAND-2"));
    assert!(cert.identity.blob_written);
    assert!(cert.verdict.pass);
    mwd_calib::certificate::check(cert).unwrap();
    mwd_calib::certificate::check_against_model(cert, model).unwrap();

    // The record reads back: the same certificate, the blob kept.
    let db = dir.join("records.sqlite");
    let added = outcome.record(&db).unwrap().unwrap();
    let records = Records::open_read_only(&db).unwrap();
    let rows = records.list(None).unwrap();
    assert_eq!(rows.len(), 1);
    let row = &rows[0];
    assert_eq!(mwd_calib::records::Added::New(row.id), added);
    assert_eq!(row.probe_id, "P-17");
    assert_eq!(row.stand_id.as_deref(), Some("STAND-2"));
    assert_eq!(row.blob_sha256, sha256(&outcome.blob));
    assert!(row.pass && row.blob_kept);
    assert_eq!(row.damaged, None);
    let stored: Certificate =
        serde_json::from_str(&records.certificate_json(row.id).unwrap().unwrap()).unwrap();
    assert_eq!(&stored, cert);
    drop(records);
    // Recording the same outcome again changes nothing.
    assert_eq!(
        outcome.record(&db).unwrap().unwrap(),
        mwd_calib::records::Added::AlreadyRecorded(row.id)
    );
}

#[test]
fn a_fit_that_misses_the_spec_keeps_its_blob_back_but_is_certified_and_recorded() {
    let dir = scratch("calibration_run_fail");
    let (input, _) = stand_file(&dir);
    let stand = read(&input);
    let ctx = RunContext::new(input.display().to_string(), "P-18", FIT_TIME, "P-18.cal")
        .with_certificate(CertificateRequest::of(&stand, FieldOverrides::default()));
    // No fit meets ±0.000001° inclination with 1e-4 g of noise.
    let spec = Spec {
        inc_deg: 1e-6,
        azi_deg: 1.0,
    };
    let outcome = run::fit_stand(&stand.data, &FitOptions::default(), spec, &ctx).unwrap();
    let Verdict::Fail(why) = &outcome.verdict else {
        panic!("the spec cannot be met");
    };
    assert!(why.starts_with("the fit misses the spec"), "{why}");
    assert!(!outcome.blob_written);
    // Unsigned: the blob is the container alone.
    assert_eq!(split_signature(&outcome.blob).unwrap().1, None);
    let cert = outcome.certificate.as_ref().unwrap();
    assert!(!cert.verdict.pass && !cert.identity.blob_written);
    assert_eq!(cert.identity.blob.sha256, sha256(&outcome.blob));

    let db = dir.join("records.sqlite");
    outcome.record(&db).unwrap().unwrap();
    let rows = Records::open_read_only(&db).unwrap().list(None).unwrap();
    assert_eq!(rows.len(), 1);
    assert!(!rows[0].pass && !rows[0].blob_kept);
}
