//! An accelerometer-only probe, end to end against
//! independent data: `fixtures/make_accel_only_fixture.py` (pure Python, the
//! profile fixtures' forward model and axis mapping) wrote a 10 Hz rotation-table
//! log of an inclinometer (ADC counts around a zero per channel, 2050 per g,
//! permuted and negated axes, elevation, its own toolface zero, °F), its schedule,
//! the log as a workbook, the windows converted to today's stand CSV, held-out
//! readings with their true angles, and the sensor truth.
//!
//! With its profile `fit` recovers the truth; `survey` of the held-out readings is
//! within 1.2× the accuracy of a fit on the already-converted data; without the
//! profile the errors point at the fix.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, fixtures};
use mwd_core::blob::Calibration;
use mwd_core::{angle_difference, TriadCorrection, Vec3};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

const PROFILE: &str = "profiles/rotation-table-accel.toml";
const FIT_TIME: &str = "2026-12-17T00:00:00Z";

fn mwd(args: &[&str]) -> Output {
    Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap()
}

fn f(name: &str) -> String {
    fixtures().join(name).display().to_string()
}

fn fit(args: &[&str], blob: &Path) -> Value {
    let blob = blob.display().to_string();
    let mut all = vec!["fit", "-o", &blob, "--json", "--fit-time", FIT_TIME];
    all.extend_from_slice(args);
    let out = mwd(&all);
    assert!(
        out.status.success(),
        "fit {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[derive(Debug, serde::Deserialize)]
struct Truth {
    id: String,
    inc: f64,
    gtf: f64,
}

/// Max |ΔINC| and |ΔGTF| of the held-out `input` surveyed through `blob`, against
/// the script's true angles; and the CSV output's cells, to check the empty ones.
fn holdout_errors(input: &str, blob: &Path, extra: &[&str]) -> [f64; 2] {
    let blob = blob.display().to_string();
    let mut args = vec!["survey", input, "--cal", &blob, "--json"];
    args.extend_from_slice(extra);
    let out = mwd(&args);
    assert!(
        out.status.success(),
        "survey {input}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<Value> = serde_json::from_slice(&out.stdout).unwrap();
    let truth: Vec<Truth> = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(fixtures().join("accel-holdout-truth.csv"))
        .unwrap()
        .deserialize()
        .map(Result::unwrap)
        .collect();
    assert_eq!(rows.len(), truth.len());
    let mut worst = [0.0_f64; 2];
    for (r, t) in rows.iter().zip(&truth) {
        // Not measured: null, never a number.
        for k in ["azi", "mtf", "b_total", "dip"] {
            assert!(r[k].is_null(), "{}: {k} = {}", t.id, r[k]);
        }
        assert_eq!(r["qc"]["pass"], Value::Bool(true), "{}", t.id);
        let e = [
            (r["inc"].as_f64().unwrap() - t.inc).abs(),
            angle_difference(r["gtf"].as_f64().unwrap(), t.gtf).abs(),
        ];
        for (w, e) in worst.iter_mut().zip(e) {
            *w = w.max(e);
        }
    }
    worst
}

/// The script's sensor truth: tool-frame reading (g) of the true gravity `v`,
/// `bias + scale · (Rz(α) Ry(β) Rx(γ) · v)`, written out here from the script's
/// description, not through the crate's sensor model.
fn sensed(truth: &Value, v: [f64; 3]) -> Vec3<f64> {
    let a: Vec<f64> = truth["angles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap().to_radians())
        .collect();
    let (sa, ca) = a[0].sin_cos();
    let (sb, cb) = a[1].sin_cos();
    let (sg, cg) = a[2].sin_cos();
    let r = [
        [ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
        [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg],
        [-sb, cb * sg, cb * cg],
    ];
    let bias = truth["bias"].as_array().unwrap();
    let scale = truth["scale"].as_array().unwrap();
    let out: Vec<f64> = (0..3)
        .map(|i| {
            let rv: f64 = (0..3).map(|k| r[i][k] * v[k]).sum();
            bias[i].as_f64().unwrap() + scale[i].as_f64().unwrap() * rv
        })
        .collect();
    Vec3::new(out[0], out[1], out[2])
}

#[test]
fn with_its_profile_fit_recovers_the_truth_and_survey_matches_the_converted_fit() {
    let dir = tempfile::tempdir().unwrap();
    let (s_cal, c_cal, x_cal) = (
        dir.path().join("s.cal"),
        dir.path().join("c.cal"),
        dir.path().join("x.cal"),
    );
    let s = fit(
        &[
            &f("accel-series-log.csv"),
            "--schedule",
            &f("accel-series-schedule.csv"),
            "--profile",
            &f(PROFILE),
        ],
        &s_cal,
    );
    let c = fit(&[&f("accel-series-stand-converted.csv")], &c_cal);
    for r in [&s, &c] {
        assert_eq!(r["sensors"], "accelerometer");
        assert_eq!(r["positions"].as_array().unwrap().len(), 24);
        // ΔINC and ΔGTF are reported, and no azimuth statistic at all.
        let m = &r["summary"];
        assert!(m["inc_after"]["max_abs"].as_f64().unwrap() < 0.02, "{m}");
        assert!(m["gtf_after"]["rms"].as_f64().unwrap() < 0.05, "{m}");
        assert!(m.get("azi_after").is_none() && m.get("azi_before").is_none());
        assert_eq!(m["pass"], Value::Bool(true));
    }
    // The workbook holds the same log and schedule: the same blob, byte for byte.
    fit(
        &[
            &f("accel-series-log.xlsx"),
            "--schedule",
            &f("accel-series-log.xlsx"),
            "--profile",
            &f(PROFILE),
        ],
        &x_cal,
    );
    let blob = std::fs::read(&s_cal).unwrap();
    assert_eq!(std::fs::read(&x_cal).unwrap(), blob);
    // The blob is accelerometer-only.
    let cal = Calibration::decode(&blob).unwrap();
    assert_eq!(cal.model.sensors(), mwd_core::SensorSet::Accelerometer);
    let triads = cal.model.constant_triads().unwrap();
    let model = triads.accelerometer().unwrap();
    assert!(triads.magnetometer().is_none());
    // The truth recovered: the fitted correction undoes the script's sensor truth
    // to within the noise, over the sphere.
    let truth: Value = serde_json::from_str(
        &std::fs::read_to_string(fixtures().join("accel-truth.json")).unwrap(),
    )
    .unwrap();
    let correction = TriadCorrection::new(model);
    let mut worst = 0.0_f64;
    for k in 0..200 {
        let u = (f64::from(k) + 0.5) / 200.0;
        let (z, phi) = (1.0 - 2.0 * u, f64::from(k) * 2.399_963_229_728_653);
        let rho = (1.0 - z * z).sqrt();
        let v = [rho * phi.cos(), rho * phi.sin(), z];
        let back = correction.correct(sensed(&truth, v));
        let d = (back - Vec3::new(v[0], v[1], v[2])).norm();
        worst = worst.max(d);
    }
    println!("fitted correction ∘ truth: max |error| {worst:.2e} g over 200 directions");
    assert!(worst < 5e-4, "{worst}");
    // Held-out positions: through the profile as good as the converted fit.
    let with_profile = holdout_errors(&f("accel-holdout.csv"), &s_cal, &["--profile", &f(PROFILE)]);
    let converted = holdout_errors(&f("accel-holdout-converted.csv"), &c_cal, &[]);
    println!(
        "held-out max |ΔINC| {:.4}° (profile) vs {:.4}° (converted); max |ΔGTF| {:.4}° vs {:.4}°",
        with_profile[0], converted[0], with_profile[1], converted[1]
    );
    for (p, c) in with_profile.iter().zip(&converted) {
        assert!(*p <= 1.2 * c + 1e-9, "{with_profile:?} vs {converted:?}");
    }
    assert!(
        with_profile[0] < 0.05 && with_profile[1] < 0.1,
        "{with_profile:?}"
    );
}

#[test]
fn the_survey_csv_leaves_the_unmeasured_cells_empty_under_the_usual_header() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("c.cal");
    fit(&[&f("accel-series-stand-converted.csv")], &cal);
    let out = mwd(&[
        "survey",
        &f("accel-holdout-converted.csv"),
        "--cal",
        &cal.display().to_string(),
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header,
        [
            "id",
            "inc",
            "azi",
            "gtf",
            "mtf",
            "toolface",
            "toolface_kind",
            "g_total",
            "b_total",
            "dip",
            "range",
            "qc_g_total",
            "qc_b_total",
            "qc_dip",
            "qc",
            "cal_digest"
        ]
    );
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        let cell = |name: &str| cells[header.iter().position(|h| *h == name).unwrap()];
        for empty in ["azi", "mtf", "b_total", "dip", "qc_b_total", "qc_dip"] {
            assert_eq!(cell(empty), "", "{empty}: {l}");
        }
        for full in ["inc", "gtf", "g_total"] {
            assert!(
                cell(full).parse::<f64>().unwrap().is_finite(),
                "{full}: {l}"
            );
        }
        assert_eq!(cell("toolface_kind"), "gtf");
        assert_eq!(cell("qc_g_total"), "pass");
    }
}

#[test]
fn without_the_profile_the_errors_point_at_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("x.cal");
    let cal_s = cal.display().to_string();
    // The log alone: no position columns; the message names profiles.
    let out = mwd(&["fit", &f("accel-series-log.csv"), "-o", &cal_s]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("accel-series-log.csv") && err.contains("--profile"),
        "{err}"
    );
    // With the schedule but no profile: the schedule's columns are the rig's.
    let out = mwd(&[
        "fit",
        &f("accel-series-log.csv"),
        "--schedule",
        &f("accel-series-schedule.csv"),
        "-o",
        &cal_s,
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("--profile"), "{err}");
    // The profile without its axis mapping: the fit absorbs the mounting into a
    // huge misalignment, and the diagnostic names the mapping that removes it.
    let text = std::fs::read_to_string(fixtures().join(PROFILE)).unwrap();
    let unmapped: String = text
        .lines()
        .filter(|l| !l.starts_with("tool_"))
        .map(|l| format!("{l}\n"))
        .collect();
    let p = dir.path().join("unmapped.toml");
    std::fs::write(&p, unmapped).unwrap();
    let out = mwd(&[
        "fit",
        &f("accel-series-log.csv"),
        "--schedule",
        &f("accel-series-schedule.csv"),
        "--profile",
        &p.display().to_string(),
        "-o",
        &cal_s,
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    let all = format!("{}{err}", String::from_utf8_lossy(&out.stdout));
    assert!(
        all.contains("mounting or axis-mapping problem")
            && all.contains(r#"tool_x = "-Y", tool_y = "Z", tool_z = "-X""#),
        "{all}"
    );
    assert!(!cal.exists(), "no blob from an unmapped fit");
}

/// The Table 1 stand run (`fixtures/stand.csv`) read without its magnetometer
/// columns, or without its accelerometer columns: each triad fitted alone
/// undoes the Table 1 truth's sensor errors over the sphere, and the
/// accelerometer alone fits exactly as it does beside a magnetometer (its stages
/// never look at the field).
#[test]
fn each_triad_fitted_alone_recovers_the_table1_truth() {
    use mwd_calib::fit::{fit, fit_one, FitOptions};
    use mwd_calib::read::stand::{self, FieldOverrides};
    use mwd_core::Sensor;
    let text = std::fs::read_to_string(fixtures().join("stand.csv")).unwrap();
    let keep = |cols: &[usize]| -> Vec<u8> {
        text.lines()
            .map(|l| {
                if l.starts_with('#') {
                    return format!("{l}\n");
                }
                let c: Vec<&str> = l.split(',').collect();
                let kept: Vec<&str> = cols.iter().map(|&i| c[i]).collect();
                format!("{}\n", kept.join(","))
            })
            .collect::<String>()
            .into_bytes()
    };
    let read = |bytes: Vec<u8>| {
        stand::parse_bytes(
            Path::new("stand.csv"),
            &bytes,
            FieldOverrides::default(),
            &mwd_calib::read::profile::Profile::default(),
        )
        .unwrap()
    };
    let accel = read(keep(&[0, 1, 2, 3, 4, 5, 6]));
    let mag = read(keep(&[0, 1, 2, 3, 7, 8, 9]));
    assert_eq!(accel.sensors, mwd_core::SensorSet::Accelerometer);
    assert_eq!(mag.sensors, mwd_core::SensorSet::Magnetometer);
    let opts = FitOptions::default();
    let both = fit(
        &stand::read(&fixtures().join("stand.csv"), FieldOverrides::default())
            .unwrap()
            .positions,
        &accel.field,
        &opts,
    )
    .unwrap();
    let a = fit_one(&accel.positions, &accel.field, Sensor::Accelerometer, &opts).unwrap();
    let m = fit_one(&mag.positions, &mag.field, Sensor::Magnetometer, &opts).unwrap();
    assert_eq!(a.fit.model, both.accelerometer.model);
    assert!(m.fitted_dip_deg.is_some_and(|d| (d - 57.16).abs() < 0.1));
    let truth = mwd_calib::sim::truth::Truth::read(&fixtures().join("table1-truth.toml")).unwrap();
    let t = truth.model();
    for (sensor, fitted, true_model, magnitude, tol) in [
        (
            Sensor::Accelerometer,
            &a.fit.model,
            &t.accelerometer,
            1.0,
            5e-4,
        ),
        (
            Sensor::Magnetometer,
            &m.fit.model,
            &t.magnetometer,
            53_650.0,
            60.0,
        ),
    ] {
        let sense = TriadCorrection::new(true_model);
        let correct = TriadCorrection::new(fitted);
        let mut worst = 0.0_f64;
        for k in 0..200 {
            let u = (f64::from(k) + 0.5) / 200.0;
            let (z, phi) = (1.0 - 2.0 * u, f64::from(k) * 2.399_963_229_728_653);
            let rho = (1.0 - z * z).sqrt();
            let v = Vec3::new(rho * phi.cos(), rho * phi.sin(), z) * magnitude;
            let back = correct.correct(sense.sense(v).unwrap());
            worst = worst.max((back - v).norm());
        }
        println!("{sensor} fitted alone, correction ∘ truth: max |error| {worst:.3e}");
        assert!(worst < tol, "{sensor}: {worst}");
    }
}
