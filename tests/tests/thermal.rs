//! The thermal fit end to end: a truth whose biases, scales, non-orthogonality and
//! misalignment drift quadratically over 0…150 °C (`fixtures/thermal-truth.toml`),
//! the standard 24 positions tumbled at 0, 50, 100 and 150 °C, the thermal fit, and
//! surveys at 320 new orientations at temperatures between and beside the plateaus.
//!
//! The yardstick is the truth itself: the same noisy readings corrected with the
//! true model at their temperature give the noise floor. Two evaluations of the same
//! orientations: single readings (0.1 mg, 20 nT), where the thermal fit must come
//! within 1.5× of the floor; and 10-sample means, where one plain fit over all
//! plateaus must be at least 5× worse than the thermal fit. (Each criterion is
//! asserted where it is meaningful: with single readings the floor is large enough
//! that the plain fit is only 3–5× worse in AZ; with means, the stand's own 0.02°
//! dial noise leaves the thermal fit about 1.6× the floor in INC.)
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::fixtures;
use mwd_calib::fit::{fit, fit_thermal, FitOptions, ThermalOptions};
use mwd_calib::read::stand::{self, FieldOverrides};
use mwd_calib::sim::stand_run::{named_design, Noise};
use mwd_calib::sim::thermal_truth::{simulate_plateaus, to_thermal_stand_csv, ThermalTruth};
use mwd_core::{
    angle_difference, ideal_vectors, EarthField, Orientation, ProbeCorrection, ProbeModel, Survey,
    Vec3,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// Samples averaged per survey in the second evaluation (as `table1.rs` does).
const AVERAGED: usize = 10;

const PLATEAUS: [f64; 4] = [0.0, 50.0, 100.0, 150.0];

/// Evaluation temperatures: between the plateaus and just inside the range's ends,
/// none within 5 °C of a plateau.
const EVAL_TEMPS: [f64; 16] = [
    6.0, 12.0, 20.0, 25.0, 33.0, 44.0, 56.0, 63.0, 75.0, 87.0, 94.0, 106.0, 118.0, 125.0, 137.0,
    144.0,
];

struct Reading {
    actual: Orientation<f64>,
    temp: f64,
    g: Vec3<f64>,
    b: Vec3<f64>,
}

/// The mean of `samples` noisy samples (0.1 mg, 20 nT) at each of `n` random orientations, each at one
/// of the evaluation temperatures, sensed through the truth at that temperature.
fn readings(truth: &ThermalTruth, n: usize, samples: usize, seed: u64) -> Vec<Reading> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let field = EarthField {
        gravity: truth.field.gravity,
        b_total: truth.field.b_total_nt,
        dip: truth.field.dip_deg,
    };
    let gauss = |rng: &mut ChaCha8Rng, s: f64| {
        // Box–Muller: the test needs no distribution crate.
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        s * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    (0..n)
        .map(|k| {
            // Inclinations 10…170° uniform over the sphere, any azimuth and high side.
            let (c_lo, c_hi) = (10f64.to_radians().cos(), 170f64.to_radians().cos());
            let inc = (c_hi + (c_lo - c_hi) * rng.random::<f64>())
                .acos()
                .to_degrees();
            let actual = Orientation {
                inclination: inc,
                azimuth: 360.0 * rng.random::<f64>(),
                toolface: 360.0 * rng.random::<f64>(),
            };
            let temp = EVAL_TEMPS[k % EVAL_TEMPS.len()];
            let (g0, b0) = ideal_vectors(actual, field);
            let sense = ProbeCorrection::new(&truth.model.at(temp).0);
            let (mut g, mut b) = (Vec3::default(), Vec3::default());
            for _ in 0..samples {
                let gn = g0
                    + Vec3::new(
                        gauss(&mut rng, 1e-4),
                        gauss(&mut rng, 1e-4),
                        gauss(&mut rng, 1e-4),
                    );
                let bn = b0
                    + Vec3::new(
                        gauss(&mut rng, 20.0),
                        gauss(&mut rng, 20.0),
                        gauss(&mut rng, 20.0),
                    );
                let (gr, br) = sense.sense(gn, bn).unwrap();
                g = g + gr * (1.0 / samples as f64);
                b = b + br * (1.0 / samples as f64);
            }
            Reading { actual, temp, g, b }
        })
        .collect()
}

/// A simulated stand run through its stand CSV, as a real run would come.
fn stand_data(
    truth: &ThermalTruth,
    sim: &[mwd_calib::sim::thermal_truth::ThermalSimulatedPosition],
) -> mwd_calib::read::stand::StandData {
    let csv = to_thermal_stand_csv(truth, sim, &[]);
    let table = mwd_calib::read::csv::Table::parse(
        Path::new("thermal.csv"),
        csv.as_bytes(),
        &stand::STAND_COLUMNS,
    )
    .unwrap();
    stand::parse(&table, FieldOverrides::default()).unwrap()
}

/// Max |ΔINC| and |ΔAZ| over the readings, each corrected by `model(temp)`.
fn worst(readings: &[Reading], model: impl Fn(f64) -> ProbeModel<f64>) -> (f64, f64) {
    readings.iter().fold((0.0_f64, 0.0_f64), |(wi, wa), r| {
        let (g, b) = ProbeCorrection::new(&model(r.temp)).correct(r.g, r.b);
        let s = Survey::from_vectors(g, b).unwrap();
        let di = (s.inclination - r.actual.inclination).abs();
        let da = angle_difference(s.azimuth.unwrap(), r.actual.azimuth).abs();
        (wi.max(di), wa.max(da))
    })
}

#[test]
fn the_thermal_fit_reaches_the_noise_floor_between_plateaus() {
    let truth = ThermalTruth::read(&fixtures().join("thermal-truth.toml")).unwrap();
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.02,
    };
    let design = named_design("standard-24").unwrap();
    let sim = simulate_plateaus(&truth, &design, noise, 10, &PLATEAUS, 0.2, 5).unwrap();
    // Through the stand CSV, as a real run would come.
    let data = stand_data(&truth, &sim);
    assert_eq!(data.positions.len(), 96);

    let thermal = fit_thermal(&data.positions, &data.field, &ThermalOptions::default()).unwrap();
    assert_eq!(thermal.plateaus.len(), 4);
    for w in &thermal.warnings {
        eprintln!("warning: {w}");
    }
    let plain = fit(&data.positions, &data.field, &FitOptions::default())
        .unwrap()
        .model();

    let eval = readings(&truth, 320, 1, 77);
    let averaged = readings(&truth, 320, AVERAGED, 77);
    let thermal_at = |t: f64| {
        let (m, inside) = thermal.model.at(t);
        assert!(inside.is_inside(), "{t} °C");
        m
    };
    let mut figures = Vec::new();
    for (what, readings) in [("single readings", &eval), ("10-sample means", &averaged)] {
        let floor = worst(readings, |t| truth.model.at(t).0);
        let fitted = worst(readings, thermal_at);
        let one = worst(readings, |_| plain);
        eprintln!(
            "320 orientations, {what}, at {EVAL_TEMPS:?} °C:\n  true model (noise floor): max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°\n  thermal fit (degree 2):   max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°\n  one plain fit, all data:  max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°",
            floor.0, floor.1, fitted.0, fitted.1, one.0, one.1
        );
        figures.push((floor, fitted, one));
    }
    // The probe runs f32: τ keeps every drift term well scaled, so the f32 model
    // surveys as the f64 one does (to well below the noise).
    let t32 = thermal.model.cast::<f32>().unwrap();
    let mut parity = 0.0_f64;
    for r in &averaged {
        let (m64, _) = thermal.model.at(r.temp);
        let (m32, _) = t32.at(r.temp as f32);
        let (g, b) = ProbeCorrection::new(&m64).correct(r.g, r.b);
        let s64 = Survey::from_vectors(g, b).unwrap();
        let c32 = ProbeCorrection::new(&m32);
        let to32 = |v: Vec3<f64>| Vec3::new(v.x as f32, v.y as f32, v.z as f32);
        let (g, b) = c32.correct(to32(r.g), to32(r.b));
        let s32 = Survey::from_vectors(g, b).unwrap();
        parity = parity
            .max((f64::from(s32.inclination) - s64.inclination).abs())
            .max(angle_difference(f64::from(s32.azimuth.unwrap()), s64.azimuth.unwrap()).abs());
    }
    eprintln!("f32 thermal model vs f64: max angle difference {parity:.1e}°");
    assert!(parity < 1e-4, "{parity}");
    // Single readings: the reading noise dominates, and the thermal fit must not add
    // to it visibly.
    let (floor, fitted, _) = figures[0];
    assert!(
        fitted.0 <= 1.5 * floor.0,
        "INC {fitted:?} vs floor {floor:?}"
    );
    assert!(
        fitted.1 <= 1.5 * floor.1,
        "AZ {fitted:?} vs floor {floor:?}"
    );
    // 10-sample means: the model errors dominate, and ignoring temperature must
    // show.
    let (_, fitted, one) = figures[1];
    assert!(one.0 >= 5.0 * fitted.0, "INC {one:?} vs thermal {fitted:?}");
    assert!(one.1 >= 5.0 * fitted.1, "AZ {one:?} vs thermal {fitted:?}");
}

/// Without noise the thermal fit gives back the truth: readings the truth senses at
/// any orientation and temperature in the range are corrected to the true vectors
/// (the parameters are compared through what they do, since the fit normalizes raw
/// readings by its own full scale).
#[test]
fn without_noise_the_thermal_fit_is_the_truth() {
    let truth = ThermalTruth::read(&fixtures().join("thermal-truth.toml")).unwrap();
    let noiseless = Noise {
        accel_g: 0.0,
        mag_nt: 0.0,
        dial_deg: 0.0,
    };
    let design = named_design("standard-24").unwrap();
    let sim = simulate_plateaus(&truth, &design, noiseless, 2, &PLATEAUS, 0.2, 3).unwrap();
    let data = stand_data(&truth, &sim);
    let thermal = fit_thermal(&data.positions, &data.field, &ThermalOptions::default()).unwrap();
    let field = EarthField {
        gravity: 1.0,
        b_total: 53_650.0,
        dip: 57.16,
    };
    let (mut dg, mut db, mut da) = (0.0_f64, 0.0_f64, 0.0_f64);
    for temp in [1.0, 37.0, 75.0, 112.0, 149.0] {
        let t = ProbeCorrection::new(&truth.model.at(temp).0);
        let f = ProbeCorrection::new(&thermal.model.at(temp).0);
        for k in 0..36 {
            let u = f64::from(k);
            let o = Orientation {
                inclination: 5.0 + 170.0 * (0.5 + 0.5 * (1.7 * u).sin()),
                azimuth: 10.0 * u,
                toolface: 77.0 * u,
            };
            let (g0, b0) = ideal_vectors(o, field);
            let (gr, br) = t.sense(g0, b0).unwrap();
            let (g, b) = f.correct(gr, br);
            dg = dg.max((g - g0).norm());
            db = db.max((b - b0).norm());
            let s = Survey::from_vectors(g, b).unwrap();
            da = da
                .max((s.inclination - o.inclination).abs())
                .max(angle_difference(s.azimuth.unwrap(), o.azimuth).abs());
        }
    }
    eprintln!(
        "noiseless: worst corrected-vector error {dg:.1e} g, {db:.1e} nT, angle {da:.1e}°; local dip {:.6}°",
        thermal.fitted_dip_deg
    );
    // Not exact: a position averages samples at slightly different temperatures.
    assert!(dg < 1e-7 && db < 1e-2 && da < 1e-4, "{dg} {db} {da}");
    assert!((thermal.fitted_dip_deg - 57.16).abs() < 1e-5);
}

/// Runs the `mwd-calib` binary; panics with its stderr when it fails.
fn mwd_calib(args: &[&std::ffi::OsStr]) -> String {
    let out = std::process::Command::new(mwd_acceptance::binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "mwd-calib {args:?}: {err}");
    err
}

/// Writes `readings` as a raw survey CSV (`id,gx,gy,gz,bx,by,bz,temp`).
fn raw_csv(path: &Path, readings: &[Reading], extra: &[(f64, &Reading)]) {
    let mut s = String::from("id,gx,gy,gz,bx,by,bz,temp\n");
    let row = |s: &mut String, id: String, r: &Reading, temp: f64| {
        s.push_str(&format!(
            "{id},{:e},{:e},{:e},{:e},{:e},{:e},{temp}\n",
            r.g.x, r.g.y, r.g.z, r.b.x, r.b.y, r.b.z
        ));
    };
    for (i, r) in readings.iter().enumerate() {
        row(&mut s, format!("R{i}"), r, r.temp);
    }
    for (i, (temp, r)) in extra.iter().enumerate() {
        row(&mut s, format!("X{i}"), r, *temp);
    }
    std::fs::write(path, s).unwrap();
}

/// `mwd-calib survey --json`'s rows: (inc, azi, qc.temp_range, qc.pass).
fn surveyed(path: &Path, cal: &Path) -> Vec<(f64, f64, String, bool)> {
    let out = path.with_extension("json");
    mwd_calib(&[
        "survey".as_ref(),
        path.as_os_str(),
        "--cal".as_ref(),
        cal.as_os_str(),
        "--json".as_ref(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(out).unwrap()).unwrap();
    rows.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["inc"].as_f64().unwrap(),
                r["azi"].as_f64().unwrap(),
                r["qc"]["temp_range"].as_str().unwrap_or("").to_string(),
                r["qc"]["pass"].as_bool().unwrap(),
            )
        })
        .collect()
}

fn worst_of(rows: &[(f64, f64, String, bool)], readings: &[Reading]) -> (f64, f64) {
    rows.iter()
        .zip(readings)
        .fold((0.0_f64, 0.0_f64), |(wi, wa), (s, r)| {
            (
                wi.max((s.0 - r.actual.inclination).abs()),
                wa.max(angle_difference(s.1, r.actual.azimuth).abs()),
            )
        })
}

/// The product path: `simulate --temps` → `fit` (a format-2 blob with the
/// temperature model) → `survey --cal` at each row's temperature, against the
/// truth's orientations. A blob fitted at one plateau (50 °C), the best a
/// single-temperature calibration can do, is the control. Rows beyond the
/// calibrated range are clamped and flagged `temp-range`.
#[test]
fn the_thermal_blob_surveys_between_plateaus_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let truth_path = fixtures().join("thermal-truth.toml");
    let truth = ThermalTruth::read(&truth_path).unwrap();
    let os = |s: &str| std::ffi::OsString::from(s);
    let stand = d.join("oven.csv");
    let one = d.join("at50.csv");
    for (out, temps, seed) in [(&stand, "0,50,100,150", "5"), (&one, "50", "6")] {
        mwd_calib(&[
            &os("simulate"),
            &os("--truth"),
            truth_path.as_os_str(),
            &os("--temps"),
            &os(temps),
            &os("--seed"),
            &os(seed),
            &os("-o"),
            out.as_os_str(),
        ]);
    }
    let (thermal_cal, plain_cal) = (d.join("oven.cal"), d.join("at50.cal"));
    let said = mwd_calib(&[
        &os("fit"),
        stand.as_os_str(),
        &os("-o"),
        thermal_cal.as_os_str(),
    ]);
    assert!(
        said.contains("format version 2, temperature model"),
        "{said}"
    );
    mwd_calib(&[
        &os("fit"),
        one.as_os_str(),
        &os("-o"),
        plain_cal.as_os_str(),
    ]);
    assert_eq!(std::fs::read(&thermal_cal).unwrap()[4], 2);

    let single = readings(&truth, 320, 1, 91);
    let means = readings(&truth, 320, AVERAGED, 91);
    let mut figures = Vec::new();
    for (what, rs) in [("single readings", &single), ("10-sample means", &means)] {
        let path = d.join(format!("{}.csv", what.replace(' ', "-")));
        // Two rows beyond the range: the first reading, read at −20 and 170 °C.
        raw_csv(&path, rs, &[(-20.0, &rs[0]), (170.0, &rs[0])]);
        let th = surveyed(&path, &thermal_cal);
        let pl = surveyed(&path, &plain_cal);
        assert_eq!(th.len(), rs.len() + 2);
        for (i, r) in th.iter().enumerate() {
            let want = match i.checked_sub(rs.len()) {
                None => "pass",
                Some(0) => "below",
                Some(_) => "above",
            };
            assert_eq!(r.2, want, "row {i}");
            if want != "pass" {
                assert!(!r.3, "a clamped row must fail QC");
            }
        }
        assert!(
            pl.iter().all(|r| r.2.is_empty()),
            "a constant blob has no temp flag"
        );
        let floor = worst(rs, |t| truth.model.at(t).0);
        let fitted = worst_of(&th, rs);
        let plain = worst_of(&pl, rs);
        eprintln!(
            "CLI, 320 orientations, {what}:\n  true model (noise floor):        max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°\n  thermal blob (survey --cal):     max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°\n  single-temperature blob (50 °C): max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°",
            floor.0, floor.1, fitted.0, fitted.1, plain.0, plain.1
        );
        figures.push((floor, fitted, plain));
    }
    let (floor, fitted, _) = figures[0];
    assert!(
        fitted.0 <= 1.5 * floor.0,
        "INC {fitted:?} vs floor {floor:?}"
    );
    assert!(
        fitted.1 <= 1.5 * floor.1,
        "AZ {fitted:?} vs floor {floor:?}"
    );
    let (_, fitted, plain) = figures[1];
    assert!(
        plain.0 >= 5.0 * fitted.0,
        "INC {plain:?} vs thermal {fitted:?}"
    );
    assert!(
        plain.1 >= 5.0 * fitted.1,
        "AZ {plain:?} vs thermal {fitted:?}"
    );
}

/// The default degree comes from leave-one-plateau-out cross-validation: a truth
/// that does not drift gets degree 0, one that drifts linearly degree 1, the
/// quadratic fixture degree 2, each the degree the truth has (an independent
/// answer: the truth file's own terms). With three plateaus the default stays 2 and
/// says it is untested.
#[test]
fn cross_validation_finds_the_truths_degree() {
    let text = std::fs::read_to_string(fixtures().join("thermal-truth.toml")).unwrap();
    let constant = text[..text.find("[drift]").unwrap()].to_string();
    // Keep each [a1, a2] list of the drift tables' first (τ) term only.
    let (head, drift) = text.split_at(text.find("[drift]").unwrap());
    let linear: String = drift
        .lines()
        .map(|l| {
            if l.contains("[drift") || !l.contains('[') || l.starts_with('#') {
                return l.to_string();
            }
            let re_pair = |s: &str| -> String {
                // "[x, y]" → "[x]", for every innermost pair on the line.
                let mut out = String::new();
                let mut rest = s;
                while let Some(i) = rest.find('[') {
                    let (head, tail) = rest.split_at(i);
                    out.push_str(head);
                    let j = tail.find(']').unwrap();
                    let inner = &tail[1..j];
                    if inner.contains('[') {
                        out.push('[');
                        rest = &tail[1..];
                        continue;
                    }
                    out.push('[');
                    out.push_str(inner.split(',').next().unwrap());
                    out.push(']');
                    rest = &tail[j + 1..];
                }
                out.push_str(rest);
                out
            };
            re_pair(l)
        })
        .collect::<Vec<_>>()
        .join("\n");
    let linear = format!("{head}{linear}\n");
    assert!(linear.contains("alpha_deg = [0.05]"), "{linear}");
    let dir = tempfile::tempdir().unwrap();
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.02,
    };
    let design = named_design("standard-24").unwrap();
    for (name, toml, plateaus, want) in [
        ("constant", &constant, &PLATEAUS[..], 0),
        ("linear", &linear, &PLATEAUS[..], 1),
        ("quadratic", &text, &PLATEAUS[..], 2),
        ("quadratic, 3 plateaus", &text, &[0.0, 75.0, 150.0][..], 2),
    ] {
        let path = dir
            .path()
            .join(format!("{}.toml", name.replace([' ', ','], "_")));
        std::fs::write(&path, toml).unwrap();
        let truth = ThermalTruth::read(&path).unwrap();
        let sim = simulate_plateaus(&truth, &design, noise, 10, plateaus, 0.2, 9).unwrap();
        let data = stand_data(&truth, &sim);
        let fitted = fit_thermal(&data.positions, &data.field, &ThermalOptions::default()).unwrap();
        let choice = fitted.degree_choice.as_ref().unwrap();
        let scores: Vec<String> = choice
            .checks
            .iter()
            .map(|c| {
                format!(
                    "degree {}: {:.4}°",
                    c.degree,
                    c.score_deg.unwrap_or(f64::NAN)
                )
            })
            .collect();
        eprintln!("{name}: {} [{}]", choice.how, scores.join(", "));
        assert_eq!(fitted.degrees, mwd_calib::fit::Degrees::all(want), "{name}");
        if plateaus.len() == 3 {
            assert!(choice.how.contains("untested"), "{}", choice.how);
            assert!(fitted.warnings.iter().any(|w| w.contains("untested")));
        }
    }
}
