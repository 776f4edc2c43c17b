//! The `mwd-calib` binary as a user runs it: good input works, bad input exits
//! non-zero with a located message and writes nothing.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;
use common::*;

use predicates::prelude::*;
use std::path::Path;

/// Files in `dir`, to show nothing (not even a temporary) was left behind.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn surveys_the_published_vector() {
    let out = tool()
        .args(["survey", "--gravity", "9.81", "--json"])
        .arg(fixture("published-vector.csv"))
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let rows: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let r = &rows[0];
    let near = |k: &str, v: f64| (r[k].as_f64().unwrap() - v).abs() < 1e-5;
    assert!(
        near("inc", 10.0) && near("azi", 30.0) && near("gtf", 135.0) && near("dip", 70.0),
        "{r}"
    );
    assert_eq!(r["line"], 3, "the comment line is counted");
    assert_eq!(r["id"], "CHECK");
    assert_eq!(r["qc"]["pass"], true);
}

#[test]
fn surveys_the_fixture_through_its_blob_to_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    tool()
        .args([
            "survey",
            "--field-total",
            "53650",
            "--dip",
            "57.16",
            "--declination",
            "-6.46",
            "--cal",
        ])
        .arg(fixture("probe.cal"))
        .arg(fixture("survey-raw.csv"))
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "id,t,inc,azi,azi_true,gtf,mtf,toolface,toolface_kind,g_total,b_total,dip,range,qc_g_total,qc_b_total,qc_dip,qc,cal_digest"
    );
    assert!(text.lines().skip(1).all(|l| l.contains(",ok,")), "{text}");
    // Vertical: azimuth and GTF empty, MTF reported.
    assert_eq!(
        lines.next().unwrap(),
        "S00,0.00,0.000000,,,,52.500000,52.500000,mtf,1.0000000,53650.000,57.160000,ok,pass,pass,pass,pass,f4e80dec0da69d99"
    );
    let s06 = text.lines().find(|l| l.starts_with("S06,")).unwrap();
    assert!(
        s06.starts_with("S06,0.30,7.500000,12.500000,6.040000,40.000000,"),
        "{s06}"
    );
    assert!(s06.contains(",40.000000,gtf,"), "{s06}");
    assert_eq!(listing(dir.path()), vec!["out.csv"]);
}

/// A stand file's `pos` comes through in JSON as in CSV (not only the `line`: a
/// user matches rows to stand positions by name).
#[test]
fn survey_json_carries_the_position_as_the_csv_does() {
    let run = |json: bool| {
        let mut c = tool();
        c.arg("survey").arg(fixture("stand.csv"));
        if json {
            c.arg("--json");
        }
        c.assert().success().get_output().stdout.clone()
    };
    let csv = String::from_utf8(run(false)).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let at = header.iter().position(|h| *h == "pos").unwrap();
    let from_csv: Vec<String> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(at).unwrap().to_string())
        .collect();
    let rows: serde_json::Value = serde_json::from_slice(&run(true)).unwrap();
    let from_json: Vec<String> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["pos"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(from_json, from_csv);
    assert_eq!(from_json.first().map(String::as_str), Some("P01"));
}

#[test]
fn uncorrected_counts_fail_qc() {
    // Counts taken as g: Gtotal is millions, every row fails QC but still surveys.
    let out = tool()
        .arg("survey")
        .arg(fixture("survey-raw.csv"))
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(rows.len() >= 10, "{text}");
    for r in rows {
        // Every row, not just one: Gtotal is millions of "g".
        assert!(r.ends_with(",fail,,,fail"), "{r}");
    }
}

/// Each malformed file: exit status, message naming file, line and column, and no
/// output file written (an existing one is left as it was).
#[test]
fn malformed_csv_is_refused_with_a_located_error_and_no_output() {
    let header = "gx,gy,gz,bx,by,bz\n";
    let good = "0.1,0.2,0.97,20000,3000,45000\n";
    let cases: [(&str, String, &str); 7] = [
        (
            "missing-column",
            "gx,gy,gz,bx,by\n0,0,1,1,2\n".into(),
            ":1: missing column bz",
        ),
        (
            "non-numeric",
            format!("{header}{good}0.1,abc,0.97,2,3,4\n"),
            ":3: column 'gy': 'abc' is not a number",
        ),
        (
            "nan",
            format!("{header}{good}{good}0.1,0.2,NaN,2,3,4\n"),
            ":4: column 'gz': 'NaN' is not a finite number",
        ),
        ("empty", String::new(), ": empty: expected a header row"),
        (
            "extra-field",
            format!("{header}{good}1,2,3,4,5,6,7\n"),
            ":3: row has 7 fields but the header has 6",
        ),
        (
            "empty-cell",
            format!("{header}0.1,0.2,0.97,,3000,45000\n"),
            ":2: column 'bx': empty cell",
        ),
        (
            "zero-gravity",
            format!("{header}0,0,0,1,2,3\n"),
            ":2: cannot survey this row: gravity vector is zero",
        ),
    ];
    for (name, body, message) in cases {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join(format!("{name}.csv"));
        std::fs::write(&input, body).unwrap();
        let out = dir.path().join("out.csv");
        std::fs::write(&out, "previous contents\n").unwrap();
        tool()
            .arg("survey")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .assert()
            .failure()
            .code(1)
            .stderr(predicate::str::contains(format!("{name}.csv{message}")));
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "previous contents\n",
            "{name}"
        );
        let mut want = vec!["out.csv".to_string(), format!("{name}.csv")];
        want.sort();
        assert_eq!(listing(dir.path()), want, "{name}");
    }
}

#[test]
fn a_missing_input_file_is_named() {
    tool()
        .args(["survey", "no/such/file.csv"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("no/such/file.csv: cannot read"));
}

#[test]
fn a_corrupt_blob_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(fixture("probe.cal")).unwrap();
    bytes[20] ^= 0x04;
    let cal = dir.path().join("bad.cal");
    std::fs::write(&cal, &bytes).unwrap();
    let out = dir.path().join("out.csv");
    tool()
        .arg("survey")
        .arg("--cal")
        .arg(&cal)
        .arg(fixture("survey-raw.csv"))
        .arg("-o")
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("bad.cal: blob CRC mismatch"));
    assert!(!out.exists());
    tool()
        .arg("inspect")
        .arg(&cal)
        .assert()
        .failure()
        .stderr(predicate::str::contains("CRC mismatch"));
    std::fs::write(&cal, b"PK\x03\x04 not a blob at all").unwrap();
    tool()
        .arg("inspect")
        .arg(&cal)
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "not a calibration blob (magic bytes",
        ));
}

/// `fixtures/probe-python.cal` was written by `fixtures/encode_blob.py`, an encoder
/// of DESIGN.md's blob layout in Python (`struct`, `zlib`), from
/// `fixtures/probe-model.json`: `pack` and the committed `probe.cal` are byte for
/// byte what it wrote.
#[test]
fn pack_writes_what_the_python_encoder_writes() {
    let python = std::fs::read(fixture("probe-python.cal")).unwrap();
    assert_eq!(&python[..4], b"MWDC");
    assert_eq!(
        python,
        std::fs::read(fixture("probe.cal")).unwrap(),
        "fixtures/probe.cal differs from python3 fixtures/encode_blob.py's output"
    );
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("packed.cal");
    tool()
        .arg("pack")
        .arg(fixture("probe-model.json"))
        .arg("-o")
        .arg(&cal)
        .assert()
        .success();
    assert_eq!(std::fs::read(&cal).unwrap(), python);
}

/// `inspect --json` of the fixture blob `name`, packed back: the JSON document, after
/// checking that `pack` gives the fixture's bytes again.
fn packs_back_to_itself(name: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let json = tool()
        .arg("inspect")
        .arg("--json")
        .arg(fixture(name))
        .assert()
        .success();
    let doc: serde_json::Value = serde_json::from_slice(&json.get_output().stdout).unwrap();
    let path = dir.path().join("doc.json");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let cal = dir.path().join("again.cal");
    tool()
        .arg("pack")
        .arg(&path)
        .arg("-o")
        .arg(&cal)
        .assert()
        .success();
    assert_eq!(
        std::fs::read(&cal).unwrap(),
        std::fs::read(fixture(name)).unwrap(),
        "{name}"
    );
    doc
}

#[test]
fn inspect_json_packs_back_to_the_same_bytes() {
    let doc = packs_back_to_itself("probe.cal");
    assert_eq!(doc["probe_id"], "FIXTURE-001");
    assert_eq!(doc["fit_time"], "2026-12-01T08:30:00Z");
    assert_eq!(doc["accelerometer"]["misalignment"]["alpha_deg"], 0.35);
    assert_eq!(doc["blob"]["format_version"], 2);
    tool()
        .arg("inspect")
        .arg(fixture("probe.cal"))
        .assert()
        .success()
        .stdout(predicate::str::contains("probe id   FIXTURE-001"))
        .stdout(predicate::str::contains("alpha +0.35000°"));
}

/// A temperature model survives inspect → JSON → pack byte for byte, and inspect
/// says what it is.
#[test]
fn a_thermal_blob_round_trips_through_its_json() {
    let doc = packs_back_to_itself("probe-thermal.cal");
    assert_eq!(doc["blob"]["format_version"], 2);
    assert!(doc["temperature_range"]["max_c"].as_f64().unwrap() > 100.0);
    assert!(doc["accelerometer"]["axes"][0]["coefficients"][0].is_array());
    tool()
        .arg("inspect")
        .arg(fixture("probe-thermal.cal"))
        .assert()
        .success()
        .stdout(predicate::str::contains("temperature-compensated over"))
        .stdout(predicate::str::contains("drift degrees c0 2"));
}

#[test]
fn pack_refuses_bad_json_with_its_position_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture("probe-model.json")).unwrap();
    let cases = [
        (
            "typo",
            text.replacen("\"w_yz\"", "\"w_zy\"", 1),
            "unknown field `w_zy`",
        ),
        ("syntax", text.replacen("2.5,", "2.5,,", 1), "typo"),
        (
            "time",
            text.replace("2026-12-01T08:30:00Z", "yesterday"),
            "not an RFC 3339 time",
        ),
        (
            "scale",
            text.replacen("8388608.0", "0.0", 1),
            "invalid accelerometer coefficient: axes.x.full_scale",
        ),
        (
            "monotonic",
            text.replacen("-0.006", "-5.0", 1),
            "axes.x (linearization not monotonic",
        ),
    ];
    for (name, body, message) in cases {
        let input = dir.path().join(format!("{name}.json"));
        std::fs::write(&input, body).unwrap();
        let out = dir.path().join(format!("{name}.cal"));
        let message = if name == "syntax" {
            "expected value"
        } else {
            message
        };
        let assert = tool()
            .arg("pack")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .assert()
            .failure();
        let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
        assert!(
            stderr.contains(&format!("{name}.json")) && stderr.contains(message),
            "{name}: {stderr}"
        );
        if name == "typo" || name == "syntax" {
            assert!(
                stderr
                    .split(&format!("{name}.json:"))
                    .nth(1)
                    .and_then(|rest| rest
                        .split(':')
                        .take(2)
                        .map(|n| n.parse::<u32>().ok())
                        .collect::<Option<Vec<_>>>())
                    .is_some_and(|v| v.len() == 2),
                "{name}: line and column expected in {stderr}"
            );
        }
        assert!(!out.exists(), "{name}");
    }
}

/// One-triad blobs (written by `fixtures/encode_blob.py` from documents without a
/// magnetometer, or without an accelerometer) survive inspect → JSON → pack byte
/// for byte; the JSON has no key for the absent triad, the text says the set, and
/// `pack` of the Python encoder's input document writes its bytes.
#[test]
fn one_triad_blobs_round_trip_through_their_json() {
    for (blob, model, present, absent, words) in [
        (
            "probe-accel-only.cal",
            "probe-accel-only-model.json",
            "accelerometer",
            "magnetometer",
            "sensors    accelerometer only",
        ),
        (
            "probe-mag-only.cal",
            "probe-mag-only-model.json",
            "magnetometer",
            "accelerometer",
            "sensors    magnetometer only",
        ),
        (
            "probe-thermal-accel-only.cal",
            "probe-thermal-accel-only-model.json",
            "accelerometer",
            "magnetometer",
            "sensors    accelerometer only",
        ),
    ] {
        let doc = packs_back_to_itself(blob);
        assert!(doc.get(present).is_some(), "{blob}");
        assert!(doc.get(absent).is_none(), "{blob}: {doc}");
        tool()
            .arg("inspect")
            .arg(fixture(blob))
            .assert()
            .success()
            .stdout(predicate::str::contains(words))
            .stdout(predicate::str::contains(absent).not());
        let dir = tempfile::tempdir().unwrap();
        let cal = dir.path().join("packed.cal");
        tool()
            .arg("pack")
            .arg(fixture(model))
            .arg("-o")
            .arg(&cal)
            .assert()
            .success();
        assert_eq!(
            std::fs::read(&cal).unwrap(),
            std::fs::read(fixture(blob)).unwrap(),
            "pack {model} differs from python3 fixtures/encode_blob.py's {blob}"
        );
    }
}
