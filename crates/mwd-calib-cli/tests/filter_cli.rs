//! `mwd-calib filter design` and `filter apply` as a user runs them.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;
use common::*;

use predicates::prelude::*;

#[test]
fn designs_the_papers_example() {
    tool()
        .args([
            "filter", "design", "--f0", "0.5", "--n", "0.5", "--ct", "0.8", "--window", "hamming",
        ])
        .assert()
        .success()
        .stdout(predicate::str::contains("taps N          111"))
        .stdout(predicate::str::contains(
            "delay           55 samples (2.750 s)",
        ))
        .stdout(predicate::str::contains("stop edge fstop 1.3500 Hz"));
}

#[test]
fn json_taps_csv_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, svg) = (dir.path().join("taps.csv"), dir.path().join("response.svg"));
    let out = tool()
        .args(["filter", "design", "--f0", "0.5", "--json", "--taps-csv"])
        .arg(&csv)
        .arg("--plot")
        .arg(&svg)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let j: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let taps: Vec<f64> = j["taps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(taps.len(), 111);
    assert_eq!(j["num_taps"], 111);
    assert_eq!(j["delay_samples"], 55);
    assert!(
        (taps.iter().sum::<f64>() - 1.0).abs() < 1e-12,
        "unit DC gain"
    );
    assert!(j["measured_attenuation_db"].as_f64().unwrap() >= 50.0);
    // Symmetric (type I linear phase).
    assert!(taps
        .iter()
        .zip(taps.iter().rev())
        .all(|(a, b)| (a - b).abs() < 1e-15));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 112);
    let back: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(back, taps, "CSV taps round-trip exactly");
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(
        plot.starts_with("<svg")
            && plot.contains("stop edge fstop 1.350 Hz")
            && plot.contains("pass edge fpass 0.750 Hz")
    );
}

#[test]
fn bad_design_parameters_exit_with_a_message() {
    let cases: [(&[&str], &str); 7] = [
        (
            &["--taps", "111", "--cutoff", "10"],
            "must lie strictly between 0 and the Nyquist frequency 10 Hz",
        ),
        (&["--f0", "0.5", "--ct", "0"], "Ct must be greater than 0"),
        (
            &["--f0", "0.5", "--ct", "-0.3"],
            "Ct must be greater than 0",
        ),
        (
            &["--taps", "4001", "--cutoff", "1"],
            "more than the maximum 2047",
        ),
        (
            &["--f0", "0.5", "--attenuation", "60"],
            "hamming window reaches at most 53 dB",
        ),
        (&["--f0", "4"], "at or above the Nyquist"),
        (&["--taps", "110", "--cutoff", "1"], "use an odd number"),
    ];
    for (args, message) in cases {
        tool()
            .args(["filter", "design"])
            .args(args)
            .assert()
            .failure()
            .code(1)
            .stderr(predicate::str::contains(message));
    }
    tool()
        .args(["filter", "design", "--f0", "0.5", "--window", "gauss"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("unknown window 'gauss'"));
}

#[test]
fn apply_filters_the_listed_columns_and_holds_spikes() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.csv");
    let mut text = String::from("t,gx,note\n");
    for n in 0..400 {
        let t = f64::from(n) / 20.0;
        // 1 g DC, a 4 Hz ripple, and a spike at sample 200.
        let gx = 1.0
            + 0.01 * (2.0 * std::f64::consts::PI * 4.0 * t).sin()
            + if n == 200 { 0.5 } else { 0.0 };
        text.push_str(&format!("{t:.2},{gx},keep\n"));
    }
    std::fs::write(&input, text).unwrap();
    let output = dir.path().join("out.csv");
    tool()
        .args([
            "filter",
            "apply",
            "--columns",
            "gx",
            "--f0",
            "0.5",
            "--max-step",
            "0.05",
        ])
        .arg(&input)
        .arg("-o")
        .arg(&output)
        .assert()
        .success()
        .stderr(predicate::str::contains(
            "samples held by the limit filter: gx 1",
        ));
    let out = std::fs::read_to_string(&output).unwrap();
    let rows: Vec<&str> = out.lines().collect();
    assert_eq!(rows[0], "t,gx,note");
    assert_eq!(rows.len(), 401);
    for (n, r) in rows.iter().enumerate().skip(150) {
        let f: Vec<&str> = r.split(',').collect();
        assert_eq!(f[2], "keep");
        let gx: f64 = f[1].parse().unwrap();
        // Row n holds sample n − 1. Away from the spike the 4 Hz ripple is > 50 dB
        // down; while the held sample is in the FIR window the output may be off by
        // the ripple's one-sample change times the largest tap (< 1.3e-3), where the
        // 0.5 g spike itself would have left 0.05 g.
        let bound = if (200..=311).contains(&(n - 1)) {
            1.3e-3
        } else {
            1e-4
        };
        assert!((gx - 1.0).abs() < bound, "{r}");
    }
}

#[test]
fn apply_refuses_a_missing_column_and_a_wrong_rate_is_warned() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.csv");
    std::fs::write(&input, "t,gx\n0,1\n0.1,1\n0.2,1\n").unwrap();
    let output = dir.path().join("out.csv");
    tool()
        .args(["filter", "apply", "--f0", "0.5"])
        .arg(&input)
        .arg("-o")
        .arg(&output)
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "in.csv:1: missing columns gy, gz, bx, by, bz",
        ));
    assert!(!output.exists());
    tool()
        .args(["filter", "apply", "--f0", "0.5", "--columns", "gx"])
        .arg(&input)
        .assert()
        .success()
        .stderr(predicate::str::contains(
            "steps by 0.1 s (median) but the filter is designed for 20 Hz",
        ));
}
