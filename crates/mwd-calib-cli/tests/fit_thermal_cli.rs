//! `mwd-calib simulate --temps` and `mwd-calib fit` over temperature: a
//! multi-plateau file, several files, and the refusals.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;
use common::*;

use predicates::prelude::*;

fn simulate(dir: &std::path::Path, name: &str, temps: &str, seed: &str) -> std::path::PathBuf {
    let out = dir.join(name);
    tool()
        .args(["simulate", "--truth"])
        .arg(fixture("thermal-truth.toml"))
        .args(["--temps", temps, "--samples", "3", "--seed", seed, "-o"])
        .arg(&out)
        .assert()
        .success();
    out
}

#[test]
fn a_multi_plateau_file_gets_the_thermal_fit_and_a_version_2_blob() {
    let dir = tempfile::tempdir().unwrap();
    let csv = simulate(dir.path(), "run.csv", "0,50,100,150", "2");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.contains("pos,inc,azi,hs,gx,gy,gz,bx,by,bz,temp\n"));
    assert!(text.contains("\nP01@100C,"));
    tool()
        .arg("fit")
        .arg(&csv)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("4 plateaus")
                .and(predicate::str::contains("accelerometer x.c0·τ^2"))
                .and(predicate::str::contains("magnetometer dip_deg·τ^0")),
        )
        .stderr(predicate::str::contains(
            "format version 2, temperature model over",
        ));
    let blob = std::fs::read(dir.path().join("run.cal")).unwrap();
    assert_eq!(&blob[..6], b"MWDC\x02\x00");
    // A spec the model cannot meet: nothing written, the old blob kept.
    tool()
        .arg("fit")
        .arg(&csv)
        .args(["--spec-azi", "0.0001"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("misses the spec"));
    assert_eq!(std::fs::read(dir.path().join("run.cal")).unwrap(), blob);
}

#[test]
fn several_files_are_plateaus_and_degrees_are_checked_against_them() {
    let dir = tempfile::tempdir().unwrap();
    let cold = simulate(dir.path(), "cold.csv", "10", "3");
    let hot = simulate(dir.path(), "hot.csv", "140", "4");
    tool()
        .arg("fit")
        .arg(&cold)
        .arg(&hot)
        .assert()
        .success()
        .stdout(predicate::str::contains("2 plateaus").and(predicate::str::contains("offsets 1")))
        .stdout(predicate::str::contains("exactly"));
    tool()
        .arg("fit")
        .arg(&cold)
        .arg(&hot)
        .args(["--temp-degree", "1", "--temp-degree-misalignment", "2"])
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "a degree-2 drift of the misalignment needs at least 3 temperature plateaus, the stand run has 2",
        ));
    tool()
        .args(["simulate", "--truth"])
        .arg(fixture("thermal-truth.toml"))
        .args(["--temps", "200"])
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "outside the truth's drift range 0…150 °C",
        ));
}

#[test]
fn one_plateau_with_temperatures_is_an_ordinary_fit() {
    let dir = tempfile::tempdir().unwrap();
    let csv = simulate(dir.path(), "warm.csv", "60", "5");
    tool()
        .arg("fit")
        .arg(&csv)
        .assert()
        .success()
        .stderr(predicate::str::contains("wrote"));
    assert!(dir.path().join("warm.cal").exists());
}

/// A position is its name and its plateau: a file that reuses the names at every
/// plateau fits as the one whose names carry the plateau.
#[test]
fn the_same_names_at_every_plateau_are_positions_of_their_plateaus() {
    let dir = tempfile::tempdir().unwrap();
    let csv = simulate(dir.path(), "run.csv", "0,75,150", "8");
    let text = std::fs::read_to_string(&csv).unwrap();
    let plain: String = text
        .lines()
        .map(|l| match l.split_once('@') {
            Some((name, rest)) => format!("{name}{}", &rest[rest.find(',').unwrap()..]),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(plain.contains("\nP01,") && !plain.contains('@'));
    let renamed = dir.path().join("renamed.csv");
    std::fs::write(&renamed, plain + "\n").unwrap();
    let report = |p: &std::path::Path| {
        let out = tool()
            .arg("fit")
            .arg(p)
            .args(["--json", "--no-cross-validation", "-o"])
            .arg(dir.path().join("x.cal"))
            .assert()
            .success();
        let v: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
        v["parameters"].clone()
    };
    assert_eq!(report(&renamed), report(&csv));
}
