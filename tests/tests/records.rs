//! Calibration records: five calibrations of one simulated probe, the
//! accelerometer's x bias knocked by 2 mg between the third and the fourth (a shock
//! downhole: the truth file changes, the stand noise is fresh every run). The trend
//! must flag exactly that jump; re-adding is a no-op; a different certificate for a
//! recorded blob, a locked file and a failure inside the write all leave the file
//! as it was.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use mwd_acceptance::{binary, fixtures};
use mwd_calib::records::Records;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn calib(args: &[&str]) -> Output {
    Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The Table 1 truth with the accelerometer's x bias moved by `shift` g.
fn truth(d: &Path, shift: f64) -> PathBuf {
    let text = std::fs::read_to_string(fixtures().join("table1-truth.toml")).unwrap();
    let c0 = 0.023_256_925_555_730_69_f64;
    assert!(text.contains("0.02325692555573069"));
    let t = text.replace("0.02325692555573069", &format!("{}", c0 + shift));
    let p = d.join(format!("truth-{shift}.toml"));
    std::fs::write(&p, t).unwrap();
    p
}

/// Simulates, fits and certifies calibration `k` (1-based); returns (cert, blob).
fn calibrate(d: &Path, k: u32, truth: &Path) -> (PathBuf, PathBuf) {
    let stand = d.join(format!("stand{k}.csv"));
    ok(&calib(&[
        "simulate",
        "--truth",
        s(truth),
        "--seed",
        &(100 + k).to_string(),
        "-o",
        s(&stand),
    ]));
    let (cert, blob) = (d.join(format!("cert{k}.json")), d.join(format!("p{k}.cal")));
    ok(&calib(&[
        "fit",
        s(&stand),
        "--fit-time",
        &format!("2024-0{k}-01T10:00:00Z"),
        "--stand-id",
        "STAND-7",
        "-o",
        s(&blob),
        "--certificate-json",
        s(&cert),
    ]));
    (cert, blob)
}

struct Fleet {
    _dir: tempfile::TempDir,
    d: PathBuf,
    db: PathBuf,
    certs: Vec<(PathBuf, PathBuf)>,
}

fn fleet() -> Fleet {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_path_buf();
    let (healthy, hurt) = (truth(&d, 0.0), truth(&d, 0.002));
    let certs: Vec<_> = (1..=5)
        .map(|k| calibrate(&d, k, if k <= 3 { &healthy } else { &hurt }))
        .collect();
    let db = d.join("fleet.sqlite");
    // Added newest first: the records sort by fit time, not by arrival.
    for (cert, blob) in certs.iter().rev() {
        let o = calib(&["records", "--db", s(&db), "add", s(cert), "--blob", s(blob)]);
        ok(&o);
        assert!(String::from_utf8_lossy(&o.stderr).contains("recorded #"));
    }
    Fleet {
        _dir: dir,
        d,
        db,
        certs,
    }
}

#[test]
fn the_trend_of_five_calibrations_flags_exactly_the_knocked_bias() {
    let f = fleet();
    let list: Value = serde_json::from_str(&ok(&calib(&[
        "records",
        "--db",
        s(&f.db),
        "list",
        "--probe",
        "TABLE1-TRUTH",
        "--json",
    ])))
    .unwrap();
    let times: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["fit_time"].as_str().unwrap())
        .collect();
    assert_eq!(
        times,
        [1, 2, 3, 4, 5].map(|k| format!("2024-0{k}-01T10:00:00Z"))
    );
    assert!(list
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["blob_kept"] == true));

    // The same certificate again: recorded once.
    let again = calib(&["records", "--db", s(&f.db), "add", s(&f.certs[0].0)]);
    ok(&again);
    assert!(String::from_utf8_lossy(&again.stderr).contains("already recorded as #5"));

    let svg = f.d.join("trend.svg");
    let o = calib(&[
        "records",
        "--db",
        s(&f.db),
        "trend",
        "--probe",
        "TABLE1-TRUTH",
        "-o",
        s(&svg),
        "--json",
    ]);
    // Jumps found: exit status 3 (documented), the picture and JSON written.
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("1 jump(s) beyond 4σ found (exit status 3)")
    );
    let t: Value = serde_json::from_slice(&o.stdout).unwrap();
    let jumps: Vec<(String, u64, u64)> = t["jumps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| {
            (
                j["parameter"].as_str().unwrap().to_string(),
                j["from"].as_u64().unwrap(),
                j["to"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        jumps,
        [("accelerometer x.c0".to_string(), 2, 3)],
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j = &t["jumps"][0];
    // 2 mg, as simulated, to within a few σ of the two fits.
    assert!((j["change"].as_f64().unwrap() - 0.002).abs() < 2e-4, "{j}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("JUMP accelerometer x.c0"));
    // One panel per coefficient and term, every calibration a point.
    let n_series = t["series"].as_array().unwrap().len();
    assert_eq!(
        n_series,
        24 + 10,
        "12 coefficients per triad (order 1), 10 ISCWSA terms"
    );
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.starts_with("<svg"));
    assert!(picture.matches("<circle").count() >= 5 * n_series);
    assert!(picture.contains("accelerometer x.c0"));

    let html = f.d.join("trend.html");
    let o = calib(&[
        "records",
        "--db",
        s(&f.db),
        "trend",
        "--probe",
        "TABLE1-TRUTH",
        "-o",
        s(&html),
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("<section id=\"jumps\">") && page.contains("accelerometer x.c0"));
    assert_eq!(page.matches("<tr class=\"jump\">").count(), 1);

    // The stored certificate is the one added.
    let shown = ok(&calib(&["records", "--db", s(&f.db), "show", "5"]));
    assert_eq!(shown, std::fs::read_to_string(&f.certs[0].0).unwrap());
}

#[test]
fn nothing_is_overwritten_and_a_failed_write_leaves_the_file_as_it_was() {
    let f = fleet();
    let before = std::fs::read(&f.db).unwrap();

    // Another certificate for a recorded blob (a changed operator: still
    // self-consistent) is refused.
    let mut c: Value = serde_json::from_slice(&std::fs::read(&f.certs[1].0).unwrap()).unwrap();
    c["identity"]["operator"] = Value::String("someone else".into());
    let other = f.d.join("other.json");
    std::fs::write(&other, serde_json::to_string_pretty(&c).unwrap()).unwrap();
    let o = calib(&["records", "--db", s(&f.db), "add", s(&other)]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("already recorded as #4") && e.contains("never overwritten"),
        "{e}"
    );
    assert_eq!(std::fs::read(&f.db).unwrap(), before);

    // A writer holding the lock: a clear error after the timeout, nothing lost.
    let fresh = calibrate(&f.d, 6, &fixtures().join("table1-truth.toml"));
    {
        let lock = rusqlite::Connection::open(&f.db).unwrap();
        lock.execute_batch("BEGIN EXCLUSIVE").unwrap();
        let o = calib(&["records", "--db", s(&f.db), "add", s(&fresh.0)]);
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("fleet.sqlite") && e.contains("locked"), "{e}");
        lock.execute_batch("ROLLBACK").unwrap();
    }
    assert_eq!(std::fs::read(&f.db).unwrap(), before);

    // A failure after the calibration row and some parameters are written (a
    // trigger refuses one parameter): the transaction takes all of it back.
    {
        let c = rusqlite::Connection::open(&f.db).unwrap();
        c.execute_batch(
            "CREATE TRIGGER refuse BEFORE INSERT ON parameter WHEN NEW.name = 'z.c1' \
             AND NEW.triad = 'magnetometer' BEGIN SELECT RAISE(ABORT, 'injected failure'); END",
        )
        .unwrap();
    }
    let with_trigger = std::fs::read(&f.db).unwrap();
    let text = std::fs::read_to_string(&fresh.0).unwrap();
    let cert: mwd_calib::certificate::Certificate = serde_json::from_str(&text).unwrap();
    let mut r = Records::open(&f.db).unwrap();
    let err = r.add(&cert, &text, None).unwrap_err().to_string();
    assert!(err.contains("injected failure"), "{err}");
    assert_eq!(r.list(None).unwrap().len(), 5);
    drop(r);
    assert_eq!(std::fs::read(&f.db).unwrap(), with_trigger);
    let c = rusqlite::Connection::open(&f.db).unwrap();
    let params: i64 = c
        .query_row("SELECT count(*) FROM parameter", [], |r| r.get(0))
        .unwrap();
    assert_eq!(params, 5 * 34);
}

#[test]
fn fit_record_adds_the_calibration_with_its_blob() {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("r.sqlite");
    let blob = d.path().join("p.cal");
    for _ in 0..2 {
        ok(&calib(&[
            "fit",
            s(&fixtures().join("stand.csv")),
            "--fit-time",
            "2024-05-01T10:00:00Z",
            "-o",
            s(&blob),
            "--record",
            s(&db),
        ]));
    }
    let list: Value =
        serde_json::from_str(&ok(&calib(&["records", "--db", s(&db), "list", "--json"]))).unwrap();
    // The same fit twice is one record, with the blob that was written.
    assert_eq!(list.as_array().unwrap().len(), 1);
    assert_eq!(list[0]["blob_kept"], true);
    // The digest as coreutils' sha256sum gives it, not the code under test.
    let sum = Command::new("sha256sum").arg(&blob).output().unwrap();
    assert!(sum.status.success());
    let digest = String::from_utf8_lossy(&sum.stdout)
        .split_whitespace()
        .next()
        .unwrap()
        .to_string();
    assert_eq!(digest.len(), 64);
    assert_eq!(list[0]["blob_sha256"], digest);
}
