//! Time-series logs, schedules and workbooks end to end against independent data:
//! `fixtures/make_series_fixture.py` (pure Python, make_profile_fixture.py's forward
//! model and sensor truth) wrote a 10 Hz rotation-table log (counts with a zero per
//! ADC channel, permuted and negated axes, µT, elevation, its own toolface and
//! azimuth zero, °F; noise; the table turning between positions), its schedule,
//! the samples of each window converted to today's stand CSV, held-out readings and
//! their true angles, and workbooks (openpyxl, odfpy) of the same data as CSV
//! fixtures. Fitting the log through its schedule must match fitting the converted
//! windows (held-out errors within 1.2×); a workbook must fit exactly as its CSV.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, fixtures};
use mwd_core::angle_difference;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

const SERIES_PROFILE: &str = "profiles/rotation-table-series.toml";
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

/// Fits with `args` into `blob`: the JSON report and standard error.
fn fit(args: &[&str], blob: &Path) -> (Value, String) {
    let blob = blob.display().to_string();
    let mut all = vec!["fit", "-o", &blob, "--json", "--fit-time", FIT_TIME];
    all.extend_from_slice(args);
    let out = mwd(&all);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "fit {args:?}: {err}");
    (serde_json::from_slice(&out.stdout).unwrap(), err)
}

#[derive(Debug, serde::Deserialize)]
struct Truth {
    id: String,
    inc: f64,
    azi: f64,
    gtf: f64,
}

/// Max |ΔINC|, |ΔAZ|, |ΔGTF| of the held-out `input` surveyed through `blob`,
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
    let rows: Vec<Value> = serde_json::from_slice(&out.stdout).unwrap();
    let truth: Vec<Truth> = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(fixtures().join("series-holdout-truth.csv"))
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
        assert!(e.iter().all(|x| x.is_finite()), "{}: {e:?}", t.id);
        for (w, e) in worst.iter_mut().zip(e) {
            *w = w.max(e);
        }
    }
    worst
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn a_time_series_log_through_its_schedule_fits_as_the_converted_windows() {
    let dir = tempfile::tempdir().unwrap();
    let (s_cal, c_cal) = (dir.path().join("s.cal"), dir.path().join("c.cal"));
    let (s, err) = fit(
        &[
            &f("series-log.csv"),
            "--schedule",
            &f("series-schedule.csv"),
            "--profile",
            &f(SERIES_PROFILE),
        ],
        &s_cal,
    );
    let (c, _) = fit(&[&f("series-stand-converted.csv")], &c_cal);
    // The script's timeline: 24 holds of 12 s, 8 s windows of a 10 Hz log.
    assert!(
        err.contains("24 positions, 80…80 samples each, from 4260 log rows"),
        "{err}"
    );
    let (sp, cp) = (
        s["positions"].as_array().unwrap(),
        c["positions"].as_array().unwrap(),
    );
    assert_eq!(sp.len(), 24);
    for (a, b) in sp.iter().zip(cp) {
        assert_eq!(a["pos"], b["pos"]);
        assert_eq!(a["samples"], 80);
        assert_eq!(b["samples"], 80);
        // Reference angles through the rig's conventions equal the script's.
        for k in ["inc_ref", "azi_ref", "hs_ref"] {
            assert!(
                angle_difference(num(&a[k]), num(&b[k])).abs() < 1e-9,
                "{k}: {a} {b}"
            );
        }
        // The window's spread (g, nT after the profile) is the script's noise:
        // 1e-4 g (plus 1/8100 g counts) and 15 nT (plus 1 nT rounding).
        let (g, m) = (num(&a["g_scatter"]), num(&a["b_scatter"]));
        assert!((0.8e-4..2.5e-4).contains(&g), "{}: g spread {g}", a["pos"]);
        assert!((10.0..25.0).contains(&m), "{}: B spread {m}", a["pos"]);
    }
    for r in [&s, &c] {
        assert_eq!(r["summary"]["pass"], true, "{}", r["summary"]);
    }
    // The same samples, averaged once by the schedule and once by the stand reader
    // from the script's conversion: the same fit to round-off.
    for k in ["inc_after", "azi_after", "gtf_after"] {
        let (a, b) = (
            num(&s["summary"][k]["max_abs"]),
            num(&c["summary"][k]["max_abs"]),
        );
        assert!((a - b).abs() <= 1e-6, "{k}: {a} vs {b}");
    }
    let series = holdout_errors(
        &f("series-holdout.csv"),
        &s_cal,
        &["--profile", &f(SERIES_PROFILE)],
    );
    let converted = holdout_errors(&f("series-holdout-converted.csv"), &c_cal, &[]);
    eprintln!(
        "held-out max |ΔINC| |ΔAZ| |ΔGTF|: log + schedule {series:.5?}°, converted windows {converted:.5?}°; ratios {:.4?}",
        [0, 1, 2].map(|i| series[i] / converted[i])
    );
    for (name, (a, b)) in ["INC", "AZ", "GTF"]
        .iter()
        .zip(series.iter().zip(&converted))
    {
        assert!(
            *a <= 1.2 * b + 1e-9,
            "Δ{name}: series {a}° vs converted {b}°"
        );
    }
    assert!(series[0] <= 0.1 && series[1] <= 1.0, "{series:?}");
    // --window narrows every window: 4 s of 10 Hz, 40 samples.
    let (w, err) = fit(
        &[
            &f("series-log.csv"),
            "--schedule",
            &f("series-schedule.csv"),
            "--profile",
            &f(SERIES_PROFILE),
            "--window",
            "4",
        ],
        &dir.path().join("w.cal"),
    );
    assert!(err.contains("24 positions, 40…40 samples each"), "{err}");
    assert_eq!(w["positions"][0]["samples"], 40);
}

/// The report without what names the input (its name, each position's line).
fn fitted(r: &Value) -> Value {
    let mut positions = r["positions"].clone();
    for p in positions.as_array_mut().unwrap() {
        p.as_object_mut().unwrap().remove("line");
    }
    serde_json::json!([r["summary"], positions, r["fit"]])
}

/// Asserts two reports fit the same, without printing them whole.
fn same_fit(a: &Value, b: &Value, what: &str) {
    let (a, b) = (fitted(a), fitted(b));
    if a != b {
        let (a, b) = (a.to_string(), b.to_string());
        let at = a
            .bytes()
            .zip(b.bytes())
            .position(|(x, y)| x != y)
            .unwrap_or(0);
        let from = at.saturating_sub(80);
        panic!(
            "{what}: the fits differ at byte {at}: …{}… vs …{}…",
            a.get(from..at + 80).unwrap_or(""),
            b.get(from..at + 80).unwrap_or("")
        );
    }
}

#[test]
fn a_workbook_fits_exactly_as_its_csv() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let profile = f(PROFILE);
    let (csv, _) = fit(
        &[&f("profile-stand.csv"), "--profile", &profile],
        &d("c.cal"),
    );
    // The workbooks hold the CSV's numbers as numbers (Elev as formulas with their
    // cached values, TempF as numeric text): the same bits, the same fit.
    for (book, sheet) in [
        ("profile-stand.xlsx", None),
        ("profile-stand.ods", Some("Stand")),
    ] {
        let blob = d(&format!("{book}.cal"));
        let mut args = vec![f(book), "--profile".into(), profile.clone()];
        if let Some(s) = sheet {
            args.extend(["--sheet".into(), s.into()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (w, _) = fit(&args, &blob);
        same_fit(&w, &csv, book);
        assert_eq!(
            std::fs::read(&blob).unwrap(),
            std::fs::read(d("c.cal")).unwrap(),
            "{book}"
        );
    }
    // The time-series log and its schedule as two sheets of one .xlsx (the
    // profile names them) fit as the CSV pair.
    let p = f(SERIES_PROFILE);
    let (a, _) = fit(
        &[
            &f("series-log.csv"),
            "--schedule",
            &f("series-schedule.csv"),
            "--profile",
            &p,
        ],
        &d("a.cal"),
    );
    let book = f("series-log.xlsx");
    let (b, _) = fit(&[&book, "--schedule", &book, "--profile", &p], &d("b.cal"));
    same_fit(&a, &b, "series-log.xlsx");
    // The sheet's rows are the positions' lines: the schedule sheet's 2…25.
    assert_eq!(b["positions"][0]["line"], 2);
}

/// `sha256sum FILE`'s digest.
fn sha256sum(p: &str) -> String {
    let out = Command::new("sha256sum").arg(p).output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()[..64].to_string()
}

#[test]
fn the_certificate_names_the_profile_and_schedule_by_digest() {
    let dir = tempfile::tempdir().unwrap();
    let cert = dir.path().join("cert.json").display().to_string();
    let (log, sched, profile) = (
        f("series-log.csv"),
        f("series-schedule.csv"),
        f(SERIES_PROFILE),
    );
    fit(
        &[
            &log,
            "--schedule",
            &sched,
            "--profile",
            &profile,
            "--certificate-json",
            &cert,
        ],
        &dir.path().join("s.cal"),
    );
    let c: Value = serde_json::from_slice(&std::fs::read(&cert).unwrap()).unwrap();
    let id = &c["identity"];
    assert_eq!(id["inputs"][0]["sha256"], sha256sum(&log));
    assert_eq!(id["schedule"]["sha256"], sha256sum(&sched));
    assert_eq!(id["profile"]["sha256"], sha256sum(&profile));
    assert_eq!(
        id["profile"]["bytes"],
        std::fs::metadata(&profile).unwrap().len()
    );
    let schema_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/certificate.schema.json");
    let schema: Value = serde_json::from_slice(&std::fs::read(schema_path).unwrap()).unwrap();
    let v = jsonschema::draft202012::new(&schema).unwrap();
    let errors: Vec<String> = v.iter_errors(&c).map(|e| e.to_string()).collect();
    assert!(errors.is_empty(), "{errors:#?}");
    // A digest that is not one is refused: the new fields are checked, not open.
    let mut bad = c.clone();
    bad["identity"]["schedule"]["sha256"] = Value::String("xyz".into());
    assert!(!v.is_valid(&bad));
    // The saved certificate renders, showing both digests.
    let html = dir.path().join("cert.html");
    let out = mwd(&["certificate", &cert, "-o", &html.display().to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let h = std::fs::read_to_string(html).unwrap();
    assert!(h.contains(&sha256sum(&sched)) && h.contains(&sha256sum(&profile)));
}
