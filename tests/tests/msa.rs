//! Multi-station analysis against a simulated well's truth: MSA-corrected
//! azimuths come within 1.5× of what the true magnetometer model gives on the
//! same readings, beat short collar, and recover the truth within 3σ; stations at
//! one toolface are refused with the reason. `--nocapture` prints the figures.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_calib::msa::{self, Correction, MsaError, MsaOptions, Station};
use mwd_calib::sim::well::{simulate, Well, WellSpec};
use mwd_core::{angle_difference, Survey, Vec3};

/// Below this inclination azimuth is undefined to within the noise; such
/// stations are left out of the azimuth scores (for every method alike).
const MIN_INC: f64 = 5.0;

fn well() -> Well {
    simulate(&WellSpec::default()).unwrap()
}

/// Largest |ΔAZ| against the truth of the readings corrected by `field(station)`.
fn max_daz(w: &Well, corrected: impl Fn(usize, Vec3<f64>) -> Vec3<f64>) -> f64 {
    w.stations
        .iter()
        .enumerate()
        .filter(|(_, s)| s.inclination >= MIN_INC)
        .map(|(i, s)| {
            let sv = Survey::from_vectors(s.g, corrected(i, s.b)).unwrap();
            angle_difference(sv.azimuth.unwrap(), s.azimuth).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn msa_recovers_the_truth_and_beats_short_collar() {
    let w = well();
    let readings = w.readings();
    let o = MsaOptions::default();
    let fit = msa::fit(&readings, &w.field, &o).unwrap();
    let truth = w.truth;
    let truth_vals = [
        truth.bias.x,
        truth.bias.y,
        truth.bias.z,
        truth.scale.x,
        truth.scale.y,
        truth.scale.z,
    ];
    println!(
        "MSA: {} stations, axial interference {:.0} nT, condition {:.1}, rms {:.2} → {:.2}, toolface spread {:.0}°",
        readings.len(),
        w.axial_interference_nt,
        fit.condition,
        fit.rms_before,
        fit.rms_after,
        fit.toolface_spread_deg
    );
    for (e, t) in fit.estimates.iter().zip(truth_vals) {
        let z = (e.value - t) / e.sigma;
        println!(
            "  {}: {:.6} ± {:.6} (truth {:.6}, {:+.2}σ)",
            e.name, e.value, e.sigma, t, z
        );
        assert!(z.abs() <= 3.0, "{} off by {z:.2}σ", e.name);
    }
    let raw = max_daz(&w, |_, b| b);
    let true_model = max_daz(&w, |_, b| truth.apply(b));
    let msa_az = max_daz(&w, |_, b| fit.correction.apply(b));
    let sc: Vec<_> = readings
        .iter()
        .map(|s| msa::short_collar(s, &w.field, &o, 0.5).unwrap())
        .collect();
    let flagged = sc.iter().filter(|s| s.ill_conditioned).count();
    let short = max_daz(&w, |i, b| Vec3::new(b.x, b.y, sc[i].bz));
    println!(
        "max |ΔAZ| (INC ≥ {MIN_INC}°): uncorrected {raw:.3}°, true model {true_model:.3}°, MSA {msa_az:.3}°, short collar {short:.3}° ({flagged} stations flagged ill-conditioned)"
    );
    assert!(
        msa_az <= 1.5 * true_model,
        "MSA {msa_az:.3}° vs true model {true_model:.3}°"
    );
    assert!(
        msa_az < short,
        "MSA {msa_az:.3}° vs short collar {short:.3}°"
    );
    assert!(flagged > 0, "no east–west high-inclination station flagged");
}

#[test]
fn one_toolface_is_refused_with_the_reason() {
    let w = simulate(&WellSpec::default()).unwrap();
    // Re-make every station at toolface 135° ± 5° from the same truth.
    let spec = WellSpec::default();
    let stations: Vec<Station> = w
        .stations
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let o = mwd_core::Orientation {
                inclination: s.inclination.max(10.0),
                azimuth: s.azimuth,
                toolface: 130.0 + (k % 11) as f64,
            };
            let (g, b) = mwd_core::ideal_vectors(o, spec.field);
            let t: Correction = w.truth;
            let m = Vec3::new(
                b.x * (1.0 + t.scale.x) + t.bias.x,
                b.y * (1.0 + t.scale.y) + t.bias.y,
                b.z * (1.0 + t.scale.z) + t.bias.z,
            );
            Station { g, b: m }
        })
        .collect();
    let e = msa::fit(&stations, &w.field, &MsaOptions::default()).unwrap_err();
    println!("refused: {e}");
    assert!(matches!(e, MsaError::ToolfaceSpread { .. }), "{e:?}");
    let text = e.to_string();
    assert!(text.contains("toolface 135"), "{text}");
    assert!(text.contains("--params axial"), "{text}");
    // The axial fit on the same stations answers, but says its estimate is
    // exposed to the cross-axial biases it cannot see.
    let axial = MsaOptions {
        params: msa::MsaParams::Axial,
        ..MsaOptions::default()
    };
    let f = msa::fit(&stations, &w.field, &axial).unwrap();
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("cross-axial biases, if present")),
        "{:?}",
        f.warnings
    );
}

/// `mwd-calib msa` on the simulated well: with the true dip it passes and writes
/// the surveys; with the dip 1°, 3° or 10° wrong the residual test fails (χ²
/// beyond its 99.9 % point at the weights), nothing is written, and the message
/// says the dip is probably wrong and by about how much (within 0.2° of the
/// truth's offset).
#[test]
fn a_wrong_reference_dip_is_refused_and_the_right_one_passes() {
    use mwd_acceptance::binary;
    let w = well();
    let d = tempfile::tempdir().unwrap();
    let csv = d.path().join("well.csv");
    std::fs::write(&csv, w.to_csv()).unwrap();
    let total = format!("{}", w.field.b_total);
    // −dip: a reference dip of 0°, far from the stations; the advice must still
    // give the stations' own dip, not the wrong reference's local minimum.
    for off in [0.0, 1.0, 3.0, 10.0, -1.0, -w.field.dip] {
        let out_path = d.path().join(format!("out{off}.csv"));
        let dip = format!("{}", w.field.dip + off);
        let out = std::process::Command::new(binary("mwd-calib"))
            .args(["msa".as_ref(), csv.as_os_str()])
            .args(["--field-total", &total, "--dip", &dip, "-o"])
            .arg(&out_path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        println!("dip {off:+}°: {}", err.lines().last().unwrap_or(""));
        if off == 0.0 {
            assert!(out.status.success(), "{err}");
            assert!(out_path.exists());
            continue;
        }
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(!out_path.exists(), "written despite the wrong dip");
        assert!(err.contains("inconsistent with the stations"), "{err}");
        let side = if off > 0.0 { "too high" } else { "too low" };
        let said: f64 = err
            .split("probably wrong, about ")
            .nth(1)
            .and_then(|s| s.split('°').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no size in {err}"));
        assert!(
            (said - off.abs()).abs() < 0.2,
            "said {said}° for {off}°: {err}"
        );
        assert!(err.contains(side), "{err}");
    }
}

/// A wrong reference total is absorbed by the scale factors (the residual test
/// cannot see it), so the stations' raw |B| is held against it: 20 000 nT and
/// 1 000 nT against the well's 53 650 nT are refused with the raw mean named, and
/// a total 1 % off (inside drill-string interference) still runs.
#[test]
fn a_wrong_reference_total_is_refused() {
    use mwd_acceptance::binary;
    let w = well();
    let d = tempfile::tempdir().unwrap();
    let csv = d.path().join("well.csv");
    std::fs::write(&csv, w.to_csv()).unwrap();
    let dip = format!("{}", w.field.dip);
    for (total, refused) in [(20_000.0, true), (1_000.0, true), (1e-300, true)] {
        let out_path = d.path().join("out.csv");
        let out = std::process::Command::new(binary("mwd-calib"))
            .args(["msa".as_ref(), csv.as_os_str()])
            .args([
                "--field-total",
                &format!("{total}"),
                "--dip",
                &dip,
                "--params",
                "all",
                "-o",
            ])
            .arg(&out_path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{total}: {err}");
        assert_eq!(refused, !out_path.exists());
        assert!(
            err.contains("reference total field") && err.contains("probably wrong"),
            "{total}: {err}"
        );
        let why = err
            .lines()
            .find(|l| l.contains("probably wrong"))
            .unwrap_or("");
        assert!(why.len() < 400, "a long number in: {why}");
    }
    let out_path = d.path().join("near.csv");
    let near = format!("{}", w.field.b_total * 1.01);
    let out = std::process::Command::new(binary("mwd-calib"))
        .args(["msa".as_ref(), csv.as_os_str()])
        .args([
            "--field-total",
            &near,
            "--dip",
            &dip,
            "--params",
            "all",
            "-o",
        ])
        .arg(&out_path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("reference total field"), "{err}");
}

/// `msa` takes the field from the file's `# field_total_nt` / `# dip_deg` (and
/// says so), a flag overrides it, and the output keeps every input column (`md`
/// and an extra one) in the input's order, with the cells as given.
#[test]
fn the_field_comes_from_the_metadata_and_the_input_columns_stay() {
    use mwd_acceptance::binary;
    let w = well();
    let d = tempfile::tempdir().unwrap();
    let csv = d.path().join("well.csv");
    let mut text = format!(
        "# field_total_nt = {}\n# dip_deg = {}\n",
        w.field.b_total, w.field.dip
    );
    for (i, line) in w.to_csv().lines().enumerate() {
        text += line;
        text += if i == 0 { ",crew\n" } else { ",day\n" };
    }
    std::fs::write(&csv, &text).unwrap();
    let out_path = d.path().join("out.csv");
    let out = std::process::Command::new(binary("mwd-calib"))
        .args([
            "msa".as_ref(),
            csv.as_os_str(),
            "-o".as_ref(),
            out_path.as_os_str(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(&format!(
            "reference Btotal {} nT (file), dip {}° (file)",
            w.field.b_total, w.field.dip
        )),
        "{err}"
    );
    let written = std::fs::read_to_string(&out_path).unwrap();
    let input_rows: Vec<&str> = text.lines().skip(2).collect();
    for (o, i) in written.lines().zip(&input_rows) {
        assert!(
            o.starts_with(&format!("{i},")),
            "{o} does not start with {i}"
        );
    }
    assert_eq!(written.lines().count(), input_rows.len());
    assert!(written.starts_with("id,md,gx,gy,gz,bx,by,bz,crew,inc,"));
    // A flag overrides the file, and says so.
    let out = std::process::Command::new(binary("mwd-calib"))
        .args([
            "msa".as_ref(),
            csv.as_os_str(),
            "--dip".as_ref(),
            format!("{}", w.field.dip).as_ref(),
            "-o".as_ref(),
            out_path.as_os_str(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && err.contains("(file), dip") && err.contains("(flag)"),
        "{err}"
    );
}
