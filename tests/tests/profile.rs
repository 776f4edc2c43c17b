//! Stand profiles end to end against an independent data set:
//! `fixtures/make_profile_fixture.py` (pure Python, DESIGN.md's forward model and a
//! bias / scale / misalignment truth) wrote a rotation-table run in the stand's own
//! layout (counts around an offset, permuted and negated axes, µT, elevation, its own
//! toolface and azimuth zero, °F), the same readings converted to today's format,
//! held-out positions in both layouts and their true angles. With the profile the
//! fit must pass the spec and survey the held-out positions within 1.2× of the fit
//! on the converted data; without it, the errors must point at the fix.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, fixtures};
use mwd_core::angle_difference;
use std::path::Path;
use std::process::{Command, Output};

const PROFILE: &str = "profiles/rotation-table.toml";
const FIT_TIME: &str = "2026-12-14T00:00:00Z";

fn mwd(args: &[&str]) -> Output {
    Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap()
}

fn f(name: &str) -> String {
    fixtures().join(name).display().to_string()
}

/// Fits `stand` (with `extra` flags) into `blob`; the JSON report.
fn fit(stand: &str, blob: &Path, extra: &[&str]) -> serde_json::Value {
    let blob = blob.display().to_string();
    let mut args = vec!["fit", stand, "-o", &blob, "--json", "--fit-time", FIT_TIME];
    args.extend_from_slice(extra);
    let out = mwd(&args);
    assert!(
        out.status.success(),
        "fit {stand}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[derive(Debug, serde::Deserialize)]
struct Truth {
    id: String,
    inc: f64,
    azi: f64,
    gtf: f64,
}

/// Max |ΔINC|, |ΔAZ|, |ΔGTF| of the held-out survey `input` (through `blob`)
/// against the script's true angles.
fn holdout_errors(input: &str, blob: &Path, extra: &[&str]) -> [f64; 3] {
    let blob = blob.display().to_string();
    let mut args = vec!["survey", input, "--cal", &blob, "--json"];
    args.extend_from_slice(extra);
    let out = mwd(&args);
    assert!(
        out.status.success(),
        "survey {input}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    let truth: Vec<Truth> = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(fixtures().join("profile-holdout-truth.csv"))
        .unwrap()
        .deserialize()
        .map(Result::unwrap)
        .collect();
    assert_eq!(rows.len(), truth.len());
    let mut worst = [0.0_f64; 3];
    for (r, t) in rows.iter().zip(&truth) {
        let e = [
            (r["inc"].as_f64().unwrap() - t.inc).abs(),
            angle_difference(r["azi"].as_f64().unwrap(), t.azi).abs(),
            angle_difference(r["gtf"].as_f64().unwrap(), t.gtf).abs(),
        ];
        for (w, e) in worst.iter_mut().zip(e) {
            *w = w.max(e);
        }
        assert!(e.iter().all(|x| x.is_finite()), "{}: {e:?}", t.id);
    }
    worst
}

#[test]
fn with_the_profile_the_fit_passes_and_surveys_as_well_as_the_converted_data() {
    let dir = tempfile::tempdir().unwrap();
    let (p_cal, c_cal) = (dir.path().join("p.cal"), dir.path().join("c.cal"));
    let p = fit(&f("profile-stand.csv"), &p_cal, &["--profile", &f(PROFILE)]);
    let c = fit(&f("profile-stand-converted.csv"), &c_cal, &[]);
    for r in [&p, &c] {
        let s = &r["summary"];
        assert_eq!(s["pass"], true, "{s}");
        assert!(s["inc_after"]["max_abs"].as_f64().unwrap() <= 0.1);
        assert!(s["azi_after"]["max_abs"].as_f64().unwrap() <= 1.0);
        // ΔGTF over the 24 positions (all between INC 10° and 170°).
        let gtf = &s["gtf_after"];
        assert!(gtf["max_abs"].as_f64().unwrap() <= 0.1, "{gtf}");
        assert!(gtf["rms"].as_f64().unwrap() <= gtf["max_abs"].as_f64().unwrap());
        assert_eq!(r["positions"].as_array().unwrap().len(), 24);
    }
    // The profile converted the reference angles to the script's: the first
    // position is INC 10°, AZ 11°, HS 0° (elevation 80, stand azimuth 356, roll 90).
    let p0 = &p["positions"][0];
    assert!(
        (p0["inc_ref"].as_f64().unwrap() - 10.0).abs() < 1e-12,
        "{p0}"
    );
    assert!(angle_difference(p0["azi_ref"].as_f64().unwrap(), 11.0).abs() < 1e-12);
    assert!(angle_difference(p0["hs_ref"].as_f64().unwrap(), 0.0).abs() < 1e-12);
    let with_profile = holdout_errors(
        &f("profile-holdout.csv"),
        &p_cal,
        &["--profile", &f(PROFILE)],
    );
    let converted = holdout_errors(&f("profile-holdout-converted.csv"), &c_cal, &[]);
    eprintln!(
        "held-out max |ΔINC| |ΔAZ| |ΔGTF|: profile {with_profile:.4?}°, converted {converted:.4?}°"
    );
    for (name, (a, b)) in ["INC", "AZ", "GTF"]
        .iter()
        .zip(with_profile.iter().zip(&converted))
    {
        assert!(
            *a <= 1.2 * b + 1e-9,
            "Δ{name}: profile {a}° vs converted {b}°"
        );
    }
    assert!(
        with_profile[0] <= 0.1 && with_profile[1] <= 1.0,
        "{with_profile:?}"
    );
}

#[test]
fn without_the_profile_the_errors_point_at_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let blob = dir.path().join("x.cal").display().to_string();
    let out = mwd(&["fit", &f("profile-stand.csv"), "-o", &blob]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("missing columns pos"), "{err}");
    assert!(err.contains("pass --profile"), "{err}");
    // Today's column names and units, but the sensor's own axes: the fit absorbs the
    // mounting as a huge misalignment and names the script's mapping.
    let out = mwd(&["fit", &f("profile-stand-unmapped.csv"), "-o", &blob]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mounting or axis-mapping problem"), "{err}");
    assert!(
        err.contains(r#"[accelerometer] tool_x = "-Y", tool_y = "Z", tool_z = "-X""#),
        "{err}"
    );
    assert!(err.contains("tool z looks like sensor -X"), "{err}");
    assert!(
        err.contains(r#"[magnetometer] tool_x = "Z", tool_y = "-X", tool_z = "-Y""#),
        "{err}"
    );
    assert!(!dir.path().join("x.cal").exists());
}

/// `simulate --profile` writes the stand's layout: the profile's columns, with the
/// readings the same truth gives; fitting it through the profile gives the fit of
/// the plain simulation (to formatting round-off), which passes the spec.
#[test]
fn simulate_writes_the_profile_layout() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).display().to_string();
    let truth = f("table1-truth.toml");
    for (out, extra) in [("s.csv", vec![]), ("p.csv", vec!["--profile", PROFILE])] {
        let profile = extra.get(1).map(|p| f(p));
        let mut args = vec!["simulate", "--truth", &truth, "-o"];
        let o = d(out);
        args.push(&o);
        if let Some(p) = &profile {
            args.extend(["--profile", p.as_str()]);
        }
        let r = mwd(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let text = std::fs::read_to_string(dir.path().join("p.csv")).unwrap();
    assert!(text.contains("\nstation,elev,azim,roll,accx,accy,accz,magx,magy,magz\n"));
    let plain = fit(&d("s.csv"), &dir.path().join("s.cal"), &[]);
    let prof = fit(
        &d("p.csv"),
        &dir.path().join("p.cal"),
        &["--profile", &f(PROFILE)],
    );
    assert_eq!(prof["summary"]["pass"], true);
    for k in ["inc_after", "azi_after", "gtf_after"] {
        let (a, b) = (
            prof["summary"][k]["max_abs"].as_f64().unwrap(),
            plain["summary"][k]["max_abs"].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-6, "{k}: {a} vs {b}");
    }
}
