//! Temperature compensation end to end, the technician's way, through a real
//! pseudo-terminal: a probe whose sensors drift with temperature
//! (`fixtures/thermal-truth.toml` in `mwd-probe-sim`) is captured on the stand at
//! three oven temperatures (`probe oven`, `probe capture`), the three files are
//! fitted into one temperature model (`fit a.csv b.csv c.csv`), the blob is
//! uploaded (checked against the probe's serial, sent in chunks) and the probe
//! streams surveys at a fourth temperature between the plateaus: within spec. The
//! room-temperature calibration of the same probe, streamed at the same place, is
//! several times worse (the test bites), and beyond the calibrated range the
//! probe's surveys say `temp-range`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, fixtures, Emulator};
use mwd_core::angle_difference;
use std::path::Path;
use std::process::Command;

fn calib(args: &[&str]) -> String {
    let out = Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "mwd-calib {args:?} failed:\n{stderr}");
    String::from_utf8(out.stdout).unwrap()
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// New orientations (none is a stand position).
const CHECKS: [(f64, f64, f64); 5] = [
    (37.0, 211.0, 95.0),
    (12.0, 300.0, 10.0),
    (88.0, 45.0, 200.0),
    (63.0, 141.0, 222.0),
    (143.0, 160.0, 300.0),
];

/// A stream row's `temp`, `qc` and `qc_checked` cells.
type Cells = (String, String, String);

/// One stream's rows at each of [`CHECKS`]: (max |ΔINC|, max |ΔAZ|), and every
/// row's cells.
fn stream_at_checks(port: &str) -> ((f64, f64), Vec<Cells>) {
    let mut worst = (0.0_f64, 0.0_f64);
    let mut cells = Vec::new();
    for (inc, azi, hs) in CHECKS {
        calib(&[
            "probe",
            "--port",
            port,
            "orient",
            "--inc",
            &inc.to_string(),
            "--azi",
            &azi.to_string(),
            "--hs",
            &hs.to_string(),
        ]);
        let csv = calib(&[
            "probe",
            "--port",
            port,
            "stream",
            "--csv",
            "--settled",
            "--field-total",
            "53650",
            "--dip",
            "57.16",
            "--count",
            "5",
        ]);
        let mut lines = csv.lines();
        assert_eq!(
            lines.next(),
            Some("seq,inc,azi,gtf,mtf,g_total,b_total,dip,temp,settled,calibrated,qc,qc_checked,cal_digest")
        );
        for l in lines {
            let r: Vec<&str> = l.split(',').collect();
            let (i, a): (f64, f64) = (r[1].parse().unwrap(), r[2].parse().unwrap());
            worst.0 = worst.0.max((i - inc).abs());
            worst.1 = worst.1.max(angle_difference(a, azi).abs());
            cells.push((r[8].to_string(), r[11].to_string(), r[12].to_string()));
        }
    }
    assert_eq!(cells.len(), 5 * CHECKS.len());
    (worst, cells)
}

#[test]
fn oven_capture_thermal_fit_upload_and_stream_between_the_plateaus() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let truth = fixtures().join("thermal-truth.toml");
    let emu = Emulator::start(&[
        "--truth",
        truth.to_str().unwrap(),
        "--serial",
        "TH-E2E",
        "--speed",
        "20",
        "--seed",
        "17",
        "--max-seconds",
        "600",
    ]);
    let port = emu.port.as_str();

    // The stand at three oven temperatures.
    let plateaus = [20.0, 75.0, 130.0];
    let mut stands = Vec::new();
    for t in plateaus {
        let out = calib(&["probe", "--port", port, "oven", "--temp", &t.to_string()]);
        assert!(
            out.contains(&format!("set the simulated oven to {t} °C")),
            "{out}"
        );
        let stand = dir.join(format!("stand-{t}C.csv"));
        calib(&[
            "probe",
            "--port",
            port,
            "capture",
            "--design",
            "standard-24",
            "--samples",
            "10",
            "--auto-stand",
            "--field-total",
            "53650",
            "--dip",
            "57.16",
            "-o",
            &s(&stand),
        ]);
        let text = std::fs::read_to_string(&stand).unwrap();
        assert!(
            text.contains("# probe = TH-E2E"),
            "capture records the serial"
        );
        assert!(
            text.lines()
                .filter(|l| l.starts_with('P'))
                .all(|l| l.ends_with(&format!(",{t:.2}"))),
            "every row has the oven's temperature"
        );
        stands.push(stand);
    }
    // One temperature model over the three files; and the room-temperature
    // calibration alone, as a probe calibrated only at 20 °C would have.
    let thermal = dir.join("thermal.cal");
    let report = calib(&[
        "fit",
        &s(&stands[0]),
        &s(&stands[1]),
        &s(&stands[2]),
        "-o",
        &s(&thermal),
        "--fit-time",
        "2026-12-18T12:00:00Z",
    ]);
    assert!(
        report.contains("3 plateaus, calibrated range 19.00…131.00 °C") && thermal.exists(),
        "{report}"
    );
    let single = dir.join("room.cal");
    calib(&[
        "fit",
        &s(&stands[0]),
        "-o",
        &s(&single),
        "--fit-time",
        "2026-12-18T12:00:00Z",
    ]);
    let inspect = calib(&["inspect", &s(&thermal)]);
    assert!(
        inspect.contains("probe id   TH-E2E")
            && inspect.contains("temperature-compensated over 19.000…131.000 °C"),
        "{inspect}"
    );

    // A fourth temperature, between the plateaus.
    let up = calib(&["probe", "--port", port, "upload", &s(&thermal)]);
    assert!(
        up.contains("verified the read-back") && up.contains("temperature model 19.00…131.00 °C"),
        "{up}"
    );
    let info = calib(&["probe", "--port", port, "info"]);
    assert!(
        info.contains("serial        TH-E2E")
            && info.contains("model         temperature model, calibrated 19…131 °C")
            && info.contains("commissioned  no"),
        "{info}"
    );
    calib(&["probe", "--port", port, "oven", "--temp", "100"]);
    let (with_model, cells) = stream_at_checks(port);
    assert!(
        cells.iter().all(|(t, qc, checked)| t == "100.00"
            && qc == "pass"
            && checked == "Gtotal Btotal dip temp"),
        "{cells:?}"
    );
    // The same probe, same place, with its room-temperature calibration.
    calib(&["probe", "--port", port, "upload", &s(&single)]);
    let (room, cells) = stream_at_checks(port);
    assert!(cells
        .iter()
        .all(|(t, _, checked)| t == "100.00" && checked == "Gtotal Btotal dip"));
    eprintln!(
        "at 100 °C, between plateaus 20, 75, 130 °C: temperature model max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°; room-temperature (20 °C) calibration {:.4}°, {:.4}°",
        with_model.0, with_model.1, room.0, room.1
    );
    // Within the project's spec (DESIGN.md "Targets": 0.02° INC, 0.10° AZ)…
    assert!(
        with_model.0 <= 0.02 && with_model.1 <= 0.10,
        "{with_model:?}"
    );
    // …and the single-temperature calibration is clearly worse there.
    assert!(
        room.0 >= 3.0 * with_model.0 && room.1 >= 3.0 * with_model.1,
        "room {room:?} vs model {with_model:?}"
    );

    // Beyond the calibrated range: clamped, and every survey says so.
    calib(&["probe", "--port", port, "upload", &s(&thermal)]);
    calib(&["probe", "--port", port, "oven", "--temp", "150"]);
    let csv = calib(&[
        "probe",
        "--port",
        port,
        "stream",
        "--csv",
        "--settled",
        "--count",
        "3",
    ]);
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 3, "{csv}");
    for r in rows {
        assert_eq!(
            (r[8], r[11], r[12]),
            ("150.00", "fail temp-range", "Gtotal Btotal dip temp"),
            "{csv}"
        );
    }
}
