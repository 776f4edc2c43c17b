//! `mwd-calib fit` and `simulate` as a technician runs them: a good stand file gives
//! a blob and a report; every kind of bad stand file exits non-zero with a clear
//! message and writes no blob.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;
use common::*;

use predicates::prelude::*;

fn stand_text() -> String {
    std::fs::read_to_string(fixture("stand.csv")).unwrap()
}

/// The header and metadata lines, and the data rows, of the fixture.
fn split(text: &str) -> (Vec<String>, Vec<String>) {
    let (head, rows): (Vec<&str>, Vec<&str>) = text
        .lines()
        .partition(|l| l.starts_with('#') || l.starts_with("pos,"));
    (
        head.into_iter().map(String::from).collect(),
        rows.into_iter().map(String::from).collect(),
    )
}

fn join(head: &[String], rows: &[String]) -> String {
    let mut s = head.join("\n");
    s.push('\n');
    s.push_str(&rows.join("\n"));
    s.push('\n');
    s
}

/// How far a fit of `fixtures/stand.csv` may be from the truth it was simulated
/// from (`fixtures/table1-truth.toml`; noise 0.1 mg, 20 nT, dials 0.02°). The
/// fixture's fits come within a fifth to a half of each (worst: magnetometer
/// misalignment 0.008°, accelerometer bias 0.1 mg, scale 3e-4); a stand whose
/// high-side dial reads 0.1° off misses the angle bound while the spec still PASSes.
const ACC_BIAS_G: f64 = 5e-4;
const MAG_BIAS_NT: f64 = 40.0;
const SCALE_REL: f64 = 1e-3;
const NON_ORTHOGONALITY: f64 = 1e-3;
const ANGLE_DEG: f64 = 0.02;

fn truth() -> toml::Table {
    toml::from_str(&std::fs::read_to_string(fixture("table1-truth.toml")).unwrap()).unwrap()
}

fn num(v: &toml::Value) -> f64 {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap()
}

/// Every fitted parameter of `blob` (read back by `mwd-calib inspect --json`) that
/// is further from the truth than its bound, as text; empty when all are within.
/// Biases are `c0`, scales `c1 / full_scale` (the fit may pick another full scale).
fn misses_of_the_truth(blob: &std::path::Path) -> Vec<String> {
    let out = tool()
        .args(["inspect", "--json"])
        .arg(blob)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let fit: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let truth = truth();
    let mut misses = Vec::new();
    let mut check = |what: String, got: f64, want: f64, bound: f64| {
        if (got - want).abs() > bound || got.is_nan() {
            misses.push(format!("{what}: fitted {got}, truth {want}, bound {bound}"));
        }
    };
    for (sensor, bias_bound) in [("accelerometer", ACC_BIAS_G), ("magnetometer", MAG_BIAS_NT)] {
        let (f, t) = (&fit[sensor], &truth[sensor]);
        for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
            let (fa, ta) = (&f["axes"][i], &t["axes"][i]);
            let fc = |k: usize| fa["coefficients"][k].as_f64().unwrap();
            let tc = |k: usize| num(&ta["coefficients"][k]);
            let f_scale = fc(1) / fa["full_scale"].as_f64().unwrap();
            let t_scale = tc(1) / num(&ta["full_scale"]);
            check(format!("{sensor} {axis} bias"), fc(0), tc(0), bias_bound);
            check(
                format!("{sensor} {axis} relative scale"),
                f_scale / t_scale,
                1.0,
                SCALE_REL,
            );
        }
        for w in ["w_xy", "w_xz", "w_yz"] {
            check(
                format!("{sensor} {w}"),
                f["non_orthogonality"][w].as_f64().unwrap(),
                num(&t["non_orthogonality"][w]),
                NON_ORTHOGONALITY,
            );
        }
        for a in ["alpha_deg", "beta_deg", "gamma_deg"] {
            check(
                format!("{sensor} {a}"),
                f["misalignment"][a].as_f64().unwrap(),
                num(&t["misalignment"][a]),
                ANGLE_DEG,
            );
        }
    }
    misses
}

fn assert_near_the_truth(blob: &std::path::Path) {
    let misses = misses_of_the_truth(blob);
    assert!(
        misses.is_empty(),
        "fit far from the truth:\n{}",
        misses.join("\n")
    );
}

#[test]
fn fits_the_fixture_writes_the_blob_and_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("stand.csv");
    std::fs::copy(fixture("stand.csv"), &input).unwrap();
    let plot = dir.path().join("errors.svg");
    tool()
        .arg("fit")
        .arg(&input)
        .args(["--fit-time", "2026-12-13T10:00:00Z", "--plot"])
        .arg(&plot)
        .assert()
        .success()
        .stdout(predicate::str::contains("24 positions"))
        .stdout(predicate::str::contains("spec ±0.1° INC, ±1° AZ: PASS"))
        .stdout(predicate::str::contains("alpha_deg"))
        .stderr(predicate::str::contains("wrote"));
    // Default output: next to the input.
    let blob = dir.path().join("stand.cal");
    tool()
        .arg("inspect")
        .arg(&blob)
        .assert()
        .success()
        .stdout(predicate::str::contains("probe id   TABLE1-TRUTH"))
        .stdout(predicate::str::contains("2026-12-13T10:00:00Z"));
    assert_near_the_truth(&blob);
    assert!(std::fs::read_to_string(&plot)
        .unwrap()
        .contains("azimuth error"));
    // The blob corrects the stand's own readings: surveying them through it gives
    // angles near the references (the stand CSV has the raw columns).
    let out = tool()
        .args(["survey", "--json", "--cal"])
        .arg(&blob)
        .arg(&input)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let rows: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 240);
    assert!(rows
        .as_array()
        .unwrap()
        .iter()
        .all(|r| r["qc"]["pass"] == true));
}

#[test]
fn json_report_has_the_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.cal");
    let assert = tool()
        .arg("fit")
        .arg(fixture("stand.csv"))
        .args(["--json", "--order", "2", "-o"])
        .arg(&out)
        .assert()
        .success();
    let j: serde_json::Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    assert_eq!(j["positions"].as_array().unwrap().len(), 24);
    assert_eq!(j["order"], 2);
    assert!(j["summary"]["inc_after"]["max_abs"].as_f64().unwrap() < 0.1);
    assert!(j["summary"]["inc_before"]["max_abs"].as_f64().unwrap() > 1.0);
    let params = j["fit"]["accelerometer"]["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 3 * 3 + 6);
    assert!(params
        .iter()
        .all(|p| p["sigma"].as_f64().is_some_and(|s| s > 0.0)));
    // The report's biases, non-orthogonality and misalignment, each within 5 of its
    // own σ of the truth (the fixture's worst is 2.8σ).
    let truth = truth();
    for sensor in ["accelerometer", "magnetometer"] {
        let t = &truth[sensor];
        let mut checked = 0;
        for p in j["fit"][sensor]["parameters"].as_array().unwrap() {
            let name = p["name"].as_str().unwrap();
            let want = match name.split_once('.') {
                Some((axis, "c0")) => {
                    num(&t["axes"][usize::from(axis.as_bytes()[0] - b'x')]["coefficients"][0])
                }
                None if name.starts_with("w_") => num(&t["non_orthogonality"][name]),
                None if name.ends_with("_deg") => num(&t["misalignment"][name]),
                _ => continue,
            };
            let (got, sigma) = (p["value"].as_f64().unwrap(), p["sigma"].as_f64().unwrap());
            assert!(
                (got - want).abs() <= 5.0 * sigma,
                "{sensor} {name}: {got} ± {sigma}, truth {want}"
            );
            checked += 1;
        }
        assert_eq!(checked, 9, "{sensor}: c0 ×3, w ×3, angles ×3");
    }
    assert_near_the_truth(&out);
}

#[test]
fn the_papers_method_alone_also_passes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.cal");
    tool()
        .arg("fit")
        .arg(fixture("stand.csv"))
        .args(["--method", "paper", "-o"])
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("method paper"))
        .stdout(predicate::str::contains("Q2 (Nelder–Mead)"))
        .stdout(predicate::str::contains("refinement").not());
    assert!(out.exists());
    assert_near_the_truth(&out);
}

/// The truth bounds catch what the spec cannot: the same stand with its high-side
/// dial reading 0.1° off fits to a PASS, but its misalignment is 0.1° from the
/// truth.
#[test]
fn a_fit_off_the_truth_misses_the_bounds_though_it_passes_the_spec() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("hs-offset.csv");
    let (head, rows) = split(&stand_text());
    let shifted: Vec<String> = rows
        .iter()
        .map(|r| {
            let mut f: Vec<String> = r.split(',').map(String::from).collect();
            f[3] = (f[3].parse::<f64>().unwrap() + 0.1).to_string();
            f.join(",")
        })
        .collect();
    std::fs::write(&input, join(&head, &shifted)).unwrap();
    let out = dir.path().join("p.cal");
    tool()
        .arg("fit")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("PASS"));
    let misses = misses_of_the_truth(&out);
    assert!(misses.iter().any(|m| m.contains("alpha_deg")), "{misses:?}");
}

#[test]
fn bad_stand_files_are_refused_and_write_no_blob() {
    let (head, rows) = split(&stand_text());
    let header_only: Vec<String> = head
        .iter()
        .filter(|l| l.starts_with('#'))
        .cloned()
        .collect();
    let first_pos: Vec<String> = rows
        .iter()
        .filter(|r| r.starts_with("P01,"))
        .cloned()
        .collect();
    let replace_cell = |row: &str, col: usize, v: &str| {
        let mut f: Vec<&str> = row.split(',').collect();
        f[col] = v;
        f.join(",")
    };
    let mut cases: Vec<(&str, String, &str)> = Vec::new();
    // Missing column: drop bz everywhere.
    let no_bz: Vec<String> = text_without_last_column(&head, &rows);
    cases.push(("missing-column", no_bz.join("\n"), ":6: missing column bz"));
    let mut r = rows.clone();
    r[5] = replace_cell(&r[5], 6, "1.0x");
    cases.push((
        "non-numeric",
        join(&head, &r),
        ":12: column 'gz': '1.0x' is not a number",
    ));
    let mut r = rows.clone();
    r[7] = replace_cell(&r[7], 8, "NaN");
    cases.push((
        "nan",
        join(&head, &r),
        ":14: column 'by': 'NaN' is not a finite number",
    ));
    cases.push((
        "few-positions",
        join(&head, &rows[..40]),
        "4 stand positions cannot determine the 12 accelerometer parameters",
    ));
    cases.push((
        "one-position",
        join(&head, &first_pos),
        "1 stand positions cannot determine",
    ));
    // Every position at high side 0 (rewrite the references; readings unchanged).
    let one_tf: Vec<String> = rows.iter().map(|r| replace_cell(r, 3, "0")).collect();
    cases.push((
        "one-toolface",
        join(&head, &one_tf),
        "all positions are at one toolface",
    ));
    let one_inc: Vec<String> = rows.iter().map(|r| replace_cell(r, 1, "45")).collect();
    cases.push((
        "one-inclination",
        join(&head, &one_inc),
        "all positions are at one inclination",
    ));
    let mut r = rows.clone();
    r[3] = replace_cell(&r[3], 2, "21.5");
    cases.push((
        "inconsistent",
        join(&head, &r),
        ":10: column 'azi': position 'P01' has azi 21.5 here but 20 on line 7",
    ));
    cases.push((
        "no-field",
        join(&[head[5].clone()], &rows),
        "no reference field total",
    ));
    cases.push((
        "out-of-range",
        join(&head, &[replace_cell(&rows[0], 1, "181")]),
        ":7: column 'inc': inclination 181 is outside",
    ));
    cases.push(("empty", String::new(), "empty: expected a header row"));
    cases.push((
        "header-only",
        join(&head, &[]).trim_end().to_string() + "\n",
        "no data rows",
    ));
    let _ = header_only;
    for (name, body, message) in cases {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join(format!("{name}.csv"));
        std::fs::write(&input, body).unwrap();
        let assert = tool().arg("fit").arg(&input).assert().failure().code(1);
        let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
        assert!(
            stderr.contains(&format!("{name}.csv")) && stderr.contains(message),
            "{name}: {stderr}"
        );
        let files: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            files.len(),
            1,
            "{name}: only the input may be there, found {files:?}"
        );
    }
}

fn text_without_last_column(head: &[String], rows: &[String]) -> Vec<String> {
    let cut = |l: &String| l.rsplit_once(',').map_or(l.clone(), |(a, _)| a.to_string());
    head.iter()
        .map(|l| {
            if l.starts_with('#') {
                l.clone()
            } else {
                cut(l)
            }
        })
        .chain(rows.iter().map(cut))
        .collect()
}

#[test]
fn a_fit_that_misses_the_spec_writes_no_blob_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.cal");
    tool()
        .arg("fit")
        .arg(fixture("stand.csv"))
        .args(["--spec-inc", "0.001", "-o"])
        .arg(&out)
        .assert()
        .failure()
        .stdout(predicate::str::contains("FAIL"))
        .stderr(predicate::str::contains("misses the spec"));
    assert!(!out.exists());
    tool()
        .arg("fit")
        .arg(fixture("stand.csv"))
        .args(["--spec-inc", "0.001", "--force", "-o"])
        .arg(&out)
        .assert()
        .success();
    assert!(out.exists());
}

#[test]
fn simulate_is_reproducible_and_checks_its_inputs() {
    let run = |seed: &str| {
        tool()
            .args(["simulate", "--truth"])
            .arg(fixture("table1-truth.toml"))
            .args(["--design", "table1", "--samples", "3", "--seed", seed])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone()
    };
    let a = run("7");
    assert_eq!(a, run("7"));
    assert_ne!(a, run("8"));
    let text = String::from_utf8(a).unwrap();
    assert!(text.contains("# field_total_nt = 53650") && text.contains("# dip_deg = 57.16"));
    assert_eq!(text.lines().filter(|l| l.starts_with('T')).count(), 24);
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[field]\nb_total_nt = 50000\ndip_deg = 60\n[accelerometer]\n",
    )
    .unwrap();
    tool()
        .args(["simulate", "--truth"])
        .arg(&bad)
        .assert()
        .failure()
        .stderr(predicate::str::contains("bad.toml"));
    tool()
        .args(["simulate", "--truth"])
        .arg(fixture("table1-truth.toml"))
        .args(["--design", "nonsense"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("unknown stand design 'nonsense'"));
    tool()
        .args(["simulate", "--truth"])
        .arg(fixture("table1-truth.toml"))
        .arg("--mag-noise=-1")
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "magnetometer noise must be a finite number ≥ 0",
        ));
}

/// The report names its costs with their units and says where the plot went; the
/// plot's x axis carries the position names and its spec lines are labelled.
#[test]
fn the_report_explains_its_numbers_and_the_plot_is_labelled() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("errors.svg");
    tool()
        .arg("fit")
        .arg(fixture("stand.csv"))
        .arg("-o")
        .arg(dir.path().join("p.cal"))
        .arg("--plot")
        .arg(&plot)
        .assert()
        .success()
        .stdout(predicate::str::contains("Q1 magnitude spread"))
        .stdout(predicate::str::contains("nT²"))
        .stdout(predicate::str::contains("relative Q1"))
        .stdout(predicate::str::contains("refinement cost: Σ (residual/σ)²"))
        .stdout(predicate::str::contains("degrees of freedom"))
        .stdout(predicate::str::contains("dimensionless non-orthogonality"))
        .stderr(predicate::str::contains(format!(
            "wrote plot {}",
            plot.display()
        )));
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.contains("\nP01\n") && svg.contains("\nP24\n"),
        "position names"
    );
    assert!(svg.contains("spec +0.1°") && svg.contains("spec ±1°"));
}
