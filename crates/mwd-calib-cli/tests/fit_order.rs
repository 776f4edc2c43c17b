//! `mwd-calib fit` chooses the linearization order from the stand's residuals:
//! against a truth with quadratic and cubic terms (the Table 1 truth,
//! `fixtures/table1-truth.toml`) it finds them (order 3), against the same truth
//! with those terms removed it keeps order 1, and an order given is used as
//! given. The truths are known, so the choice is checked against them.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;
use common::*;

/// Simulates a 24-position stand run of `truth` (0.01 mg, 2 nT a sample, 40
/// samples, dials 0.005°: a good stand), fits it told those noise levels (a
/// position mean's: 0.01 mg / √40, 2 nT / √40), with `extra` flags, and returns
/// the fit's standard error. The F-test compares weighted residuals, so it
/// holds when the weights are the stand's noise.
fn fit_stderr(dir: &std::path::Path, truth: &std::path::Path, extra: &[&str]) -> String {
    let stand = dir.join("stand.csv");
    let out = tool()
        .args(["simulate", "--truth"])
        .arg(truth)
        .args([
            "--design",
            "standard-24",
            "--samples",
            "40",
            "--accel-noise",
            "1e-5",
            "--mag-noise",
            "2",
            "--dial-noise",
            "0.005",
            "--seed",
            "3",
            "-o",
        ])
        .arg(&stand)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = tool()
        .arg("fit")
        .arg(&stand)
        .args(["-o"])
        .arg(dir.join("probe.cal"))
        .args([
            "--accel-sigma",
            "1.58e-6",
            "--mag-sigma",
            "0.316",
            "--dial-sigma",
            "0.005",
        ])
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{err}");
    err
}

#[test]
fn the_order_is_the_lowest_the_residuals_allow() {
    let tmp = tempfile::tempdir().unwrap();
    let table1 = fixture("table1-truth.toml");
    let err = fit_stderr(tmp.path(), &table1, &[]);
    assert!(
        err.contains("linearization order 3 chosen by F-test"),
        "{err}"
    );
    // The same truth, its quadratic and cubic coefficients zeroed.
    let text = std::fs::read_to_string(&table1).unwrap();
    let linear: String = text
        .lines()
        .map(|l| match l.find("coefficients = [") {
            Some(i) => {
                let start = i + "coefficients = [".len();
                let end = l[start..].find(']').unwrap() + start;
                let c: Vec<&str> = l[start..end].split(',').map(str::trim).collect();
                format!("{}{}, {}, 0.0, 0.0{}", &l[..start], c[0], c[1], &l[end..])
            }
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let lin = tmp.path().join("linear-truth.toml");
    std::fs::write(&lin, linear).unwrap();
    let err = fit_stderr(tmp.path(), &lin, &[]);
    assert!(
        err.contains("linearization order 1 chosen by F-test"),
        "{err}"
    );
    // Given, it is not chosen.
    let err = fit_stderr(tmp.path(), &table1, &["--order", "2"]);
    assert!(!err.contains("linearization"), "{err}");
}
