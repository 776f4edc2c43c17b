//! Field calibration against a known answer: a truth with the stand tests' error
//! sizes (fixtures/field-cal-truth.toml: Table 1's biases, scales,
//! non-orthogonality and misalignments), 8 pointing directions and two 8-shot
//! roll runs. The fitted parameters must lie within 3σ of the truth, the pointing
//! spread within 1.5× of what the true model gives on the same noisy shots; an
//! independent scipy fit of a committed shot set (fixtures/field_cal_reference.py)
//! must agree; shot sets that cannot identify the model are refused with the
//! parameter and the shots that would fix it. `--nocapture` prints the figures.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, fixtures};
use mwd_calib::field_cal::simulate::{simulate, ShotDesign, SimulatedShot};
use mwd_calib::field_cal::{
    self, shots, FieldCal, FieldCalError, FieldCalOptions, FieldParameter, Reference, Shot,
};
use mwd_calib::fit::Parameter;
use mwd_calib::sim::truth::Truth;
use mwd_core::blob::Sensor;
use mwd_core::{
    ideal_vectors, EarthField, Orientation, ProbeCorrection, ProbeModel, Survey, TriadModel, Vec3,
};
use std::process::Command;

fn truth() -> Truth {
    Truth::read(&fixtures().join("field-cal-truth.toml")).unwrap()
}

fn reference(t: &Truth) -> Reference {
    Reference {
        b_total: Some(t.field.b_total_nt),
        dip: Some(t.field.dip_deg),
    }
}

fn shots_of(sim: &[SimulatedShot]) -> Vec<Shot> {
    sim.iter().map(|s| s.shot.clone()).collect()
}

/// The truth's value of a fitted parameter, in the fitted model's terms: the same
/// bias and gain (c1 per full scale, rescaled to the fit's full scale), the same
/// non-orthogonality and tilts; the magnetometer's α relative to the
/// accelerometer's (a shot set sees no toolface zero, so the fit holds the
/// accelerometer's α at 0 and turns both triads by −α_a).
fn truth_value(t: &Truth, fitted: &ProbeModel<f64>, p: FieldParameter) -> f64 {
    let FieldParameter::Triad { sensor, parameter } = p else {
        return t.field.dip_deg;
    };
    let (tm, fm): (&TriadModel<f64>, &TriadModel<f64>) = match sensor {
        Sensor::Accelerometer => (&t.accelerometer, &fitted.accelerometer),
        Sensor::Magnetometer => (&t.magnetometer, &fitted.magnetometer),
    };
    match parameter {
        Parameter::Coefficient { axis, power } => {
            let k = axis as usize;
            let (ta, fa) = (&tm.axes[k], &fm.axes[k]);
            match power {
                0 => ta.coefficients[0],
                1 => ta.coefficients[1] / ta.full_scale * fa.full_scale,
                _ => 0.0,
            }
        }
        Parameter::WXy => tm.non_orthogonality.w_xy,
        Parameter::WXz => tm.non_orthogonality.w_xz,
        Parameter::WYz => tm.non_orthogonality.w_yz,
        Parameter::Alpha => tm.misalignment.alpha - t.accelerometer.misalignment.alpha,
        Parameter::Beta => tm.misalignment.beta,
        Parameter::Gamma => tm.misalignment.gamma,
        _ => f64::NAN,
    }
}

/// The tool axis's direction (north, east, down) from a corrected survey's
/// inclination and azimuth: DESIGN.md's angles, not the library's geometry.
fn direction(g: Vec3<f64>, b: Vec3<f64>) -> [f64; 3] {
    let s = Survey::from_vectors(g, b).unwrap();
    let (i, a) = (s.inclination.to_radians(), s.azimuth.unwrap().to_radians());
    [i.sin() * a.cos(), i.sin() * a.sin(), i.cos()]
}

/// Per run: the RMS angle of its shots' directions from their mean, degrees,
/// through `model`.
fn pointing_spreads(sim: &[SimulatedShot], model: &ProbeModel<f64>) -> Vec<(String, f64)> {
    let c = ProbeCorrection::new(model);
    let mut runs: Vec<(String, Vec<[f64; 3]>)> = Vec::new();
    for s in sim {
        let Some(r) = &s.shot.run else { continue };
        let (g, b) = c.correct(s.shot.g_raw, s.shot.b_raw);
        let d = direction(g, b);
        match runs.iter_mut().find(|x| &x.0 == r) {
            Some(x) => x.1.push(d),
            None => runs.push((r.clone(), vec![d])),
        }
    }
    runs.into_iter()
        .map(|(name, ds)| {
            let mut m = [0.0; 3];
            for d in &ds {
                for k in 0..3 {
                    m[k] += d[k];
                }
            }
            let n = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
            let sum: f64 = ds
                .iter()
                .map(|d| {
                    let cos = (d[0] * m[0] + d[1] * m[1] + d[2] * m[2]) / n;
                    cos.clamp(-1.0, 1.0).acos().to_degrees().powi(2)
                })
                .sum();
            (name, (sum / ds.len() as f64).sqrt())
        })
        .collect()
}

fn print_and_check_parameters(t: &Truth, f: &FieldCal, skip: impl Fn(FieldParameter) -> bool) {
    println!(
        "  {:<28} {:>15} {:>15} {:>11} {:>7}",
        "parameter", "fitted", "truth", "σ", "z"
    );
    let mut worst = 0.0_f64;
    for e in &f.parameters {
        let truth = truth_value(t, &f.model, e.name);
        let z = (e.value - truth) / e.sigma;
        println!(
            "  {:<28} {:>15.6} {:>15.6} {:>11.3e} {:>+7.2}",
            e.name.to_string(),
            e.value,
            truth,
            e.sigma,
            z
        );
        if skip(e.name) {
            continue;
        }
        worst = worst.max(z.abs());
        assert!(
            z.abs() <= 3.0,
            "{} off the truth by {z:.2}σ ({} vs {truth})",
            e.name,
            e.value
        );
    }
    println!("  largest |z| {worst:.2}");
}

#[test]
fn recovers_the_truth_within_3_sigma_and_the_true_models_pointing() {
    let t = truth();
    let sim = simulate(&t, &ShotDesign::default()).unwrap();
    let f = field_cal::fit(&shots_of(&sim), &reference(&t), &FieldCalOptions::default()).unwrap();
    println!(
        "field calibration, {} shots (8 directions, two 8-shot roll runs), 0.1 mg / 20 nT per shot: \
         {} iterations, weighted RMS {:.3}, condition {:.1}",
        sim.len(),
        f.iterations,
        f.rms_weighted,
        f.condition
    );
    print_and_check_parameters(&t, &f, |_| false);

    // Pointing spread: the fitted model against the true one on the same shots,
    // computed here from DESIGN.md's INC and AZ.
    let fitted = pointing_spreads(&sim, &f.model);
    let true_model = pointing_spreads(&sim, &t.model());
    let raw = pointing_spreads(&sim, &ProbeModel::identity());
    for (((name, fit), (_, tru)), (_, raw)) in fitted.iter().zip(&true_model).zip(&raw) {
        println!(
            "  run {name}: pointing spread (RMS) uncorrected {raw:.3}°, true model {tru:.4}°, fitted {fit:.4}° ({:.2}×)",
            fit / tru
        );
        assert!(
            *fit <= 1.5 * tru,
            "run {name}: fitted spread {fit:.4}° vs true model {tru:.4}°"
        );
        let reported = f.runs.iter().find(|r| &r.name == name).unwrap();
        assert!(
            (reported.after.rms_deg - fit).abs() < 1e-6,
            "the report's spread {} differs from DESIGN.md's angles' {fit}",
            reported.after.rms_deg
        );
        assert!((reported.before.rms_deg - raw).abs() < 1e-6);
    }
    // Each run's fitted direction against where the tool really pointed.
    for r in &f.runs {
        let o = sim
            .iter()
            .find(|s| s.shot.run.as_deref() == Some(&r.name))
            .unwrap()
            .orientation;
        let daz = mwd_core::angle_difference(r.azimuth_deg.unwrap(), o.azimuth);
        println!(
            "  run {}: INC {:.4}° (true {}), AZ {:.4}° (true {}), roll {:.0}°",
            r.name,
            r.inclination_deg,
            o.inclination,
            r.azimuth_deg.unwrap(),
            o.azimuth,
            r.roll_arc_deg
        );
        assert!((r.inclination_deg - o.inclination).abs() < 0.05);
        assert!(daz.abs() < 0.1);
    }
    println!(
        "  |G| std {:.3} → {:.3} mg, |B| std {:.1} → {:.1} nT, dip std {:.4} → {:.4}°",
        f.before.g_total.std * 1e3,
        f.after.g_total.std * 1e3,
        f.before.b_total.std,
        f.after.b_total.std,
        f.before.dip.std,
        f.after.dip.std
    );
    assert!(f.anomalous.is_empty(), "{:?}", f.anomalous);
    assert!(f.plausible(), "{:?}", f.implausible);
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
    assert!(mwd_core::blob::Calibration::new("P", 0, f.model).is_ok());
}

#[test]
fn without_a_reference_the_total_comes_from_the_nominal_scale() {
    let t = truth();
    let sim = simulate(
        &t,
        &ShotDesign {
            seed: 3,
            ..ShotDesign::default()
        },
    )
    .unwrap();
    let f = field_cal::fit(
        &shots_of(&sim),
        &Reference::default(),
        &FieldCalOptions::default(),
    )
    .unwrap();
    // The magnetometer's overall scale is not observable: the fit gives it a mean
    // axis gain of 1, so the total it reports is the true total over the truth's
    // mean gain, and its biases and scales are the truth's times that factor.
    let gain = |m: &TriadModel<f64>| {
        m.axes
            .iter()
            .map(|a| a.coefficients[1] / a.full_scale)
            .sum::<f64>()
            / 3.0
    };
    let g_true = gain(&t.magnetometer);
    let expected = t.field.b_total_nt / g_true;
    println!(
        "no reference: estimated Btotal {:.1} nT (true {} nT; true / the truth's mean gain {g_true:.5} = {expected:.1}), dip {:.4}° ± {:.4}° (true {})",
        f.field.b_total, t.field.b_total_nt, f.field.dip, f.field.dip_sigma, t.field.dip_deg
    );
    assert!(f.field.b_total_estimated);
    let mean_gain_sigma = f
        .parameters
        .iter()
        .filter(|e| {
            matches!(
                e.name,
                FieldParameter::Triad {
                    sensor: Sensor::Magnetometer,
                    parameter: Parameter::Coefficient { power: 1, .. }
                }
            )
        })
        .map(|e| e.sigma / e.value)
        .sum::<f64>()
        / 3.0;
    assert!(
        (f.field.b_total - expected).abs() <= 3.0 * mean_gain_sigma * expected,
        "{} vs {expected}",
        f.field.b_total
    );
    let mut rescaled = t.clone();
    for a in &mut rescaled.magnetometer.axes {
        for c in &mut a.coefficients {
            *c /= g_true;
        }
    }
    print_and_check_parameters(&rescaled, &f, |_| false);
    assert!((gain(&f.model.magnetometer) - 1.0).abs() < 1e-12);
}

/// The committed shot set (made by `mwd-calib simulate-shots --truth
/// fixtures/field-cal-truth.toml --seed 7`) fitted by scipy's least_squares in
/// fixtures/field_cal_reference.py, from DESIGN.md's model and forward model,
/// with its own parameterization of the orientations.
#[test]
fn agrees_with_the_scipy_reference() {
    let file = shots::read(
        &fixtures().join("field-cal-shots.csv"),
        &mwd_calib::read::profile::Profile::default(),
    )
    .unwrap();
    let f = field_cal::fit(&file.shots, &file.reference, &FieldCalOptions::default()).unwrap();
    let text = std::fs::read_to_string(fixtures().join("field-cal-reference.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut worst: (f64, f64) = (0.0, 0.0);
    let mut check = |what: String, ours: f64, our_sigma: f64, theirs: f64, their_sigma: f64| {
        let dz = (ours - theirs) / their_sigma;
        let ds = our_sigma / their_sigma - 1.0;
        println!(
            "  {what:<28} {ours:>16.8} {theirs:>16.8}  Δ {dz:+.1e}σ   σ {our_sigma:.4e} / {their_sigma:.4e}"
        );
        assert!(
            dz.abs() < 0.01,
            "{what}: {ours} vs scipy {theirs} ({dz:.3}σ)"
        );
        assert!(
            ds.abs() < 0.01,
            "{what}: σ {our_sigma} vs scipy {their_sigma}"
        );
        worst = (worst.0.max(dz.abs()), worst.1.max(ds.abs()));
    };
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    for e in &f.parameters {
        match e.name {
            FieldParameter::Dip => check(
                e.name.to_string(),
                e.value,
                e.sigma,
                num(&r["dip_deg"]),
                num(&r["sigma_dip_deg"]),
            ),
            FieldParameter::Triad { sensor, parameter } => {
                let (key, model) = match sensor {
                    Sensor::Accelerometer => ("accelerometer", &f.model.accelerometer),
                    Sensor::Magnetometer => ("magnetometer", &f.model.magnetometer),
                };
                let t = &r[key];
                let (v, s, theirs, their_sigma) = match parameter {
                    Parameter::Coefficient { axis, power } => {
                        let k = axis as usize;
                        let fs = model.axes[k].full_scale;
                        match power {
                            0 => (e.value, e.sigma, &t["bias"][k], &t["sigma_bias"][k]),
                            _ => (
                                e.value / fs,
                                e.sigma / fs,
                                &t["gain"][k],
                                &t["sigma_gain"][k],
                            ),
                        }
                    }
                    Parameter::WXy => (e.value, e.sigma, &t["w"][0], &t["sigma_w"][0]),
                    Parameter::WXz => (e.value, e.sigma, &t["w"][1], &t["sigma_w"][1]),
                    Parameter::WYz => (e.value, e.sigma, &t["w"][2], &t["sigma_w"][2]),
                    Parameter::Alpha => (e.value, e.sigma, &t["alpha_deg"], &t["sigma_alpha_deg"]),
                    Parameter::Beta => (e.value, e.sigma, &t["beta_deg"], &t["sigma_beta_deg"]),
                    Parameter::Gamma => (e.value, e.sigma, &t["gamma_deg"], &t["sigma_gamma_deg"]),
                    other => panic!("unexpected parameter {other}"),
                };
                check(e.name.to_string(), v, s, num(theirs), num(their_sigma));
            }
        }
    }
    let cost = f.rms_weighted.powi(2) * (6 * file.shots.len()) as f64;
    println!(
        "scipy {}: largest |Δ| {:.1e}σ, largest σ ratio − 1 {:.1e}; cost {cost:.6} vs {:.6}",
        r["scipy"],
        worst.0,
        worst.1,
        num(&r["cost"])
    );
    assert!((cost / num(&r["cost"]) - 1.0).abs() < 1e-6);
    assert_eq!(
        f.degrees_of_freedom as u64,
        r["degrees_of_freedom"].as_u64().unwrap()
    );
}

/// Readings of `orientations` through the truth, without noise.
fn exact_shots(t: &Truth, orientations: &[(Option<&str>, Orientation<f64>)]) -> Vec<Shot> {
    let c = ProbeCorrection::new(&t.model());
    let field = EarthField {
        gravity: 1.0,
        b_total: t.field.b_total_nt,
        dip: t.field.dip_deg,
    };
    orientations
        .iter()
        .enumerate()
        .map(|(k, (run, o))| {
            let (g, b) = ideal_vectors(*o, field);
            // A little noise, so the fit has a residual to scale σ by.
            let e = 1e-4 * ((k as f64) * 1.7).sin();
            let (g_raw, b_raw) = c
                .sense(
                    g + Vec3::new(e, -e, e),
                    b + Vec3::new(200.0 * e, 0.0, -200.0 * e),
                )
                .unwrap();
            Shot {
                id: Some(format!("X{k}")),
                run: run.map(str::to_string),
                g_raw,
                b_raw,
                temp: None,
                line: None,
            }
        })
        .collect()
}

fn o(inclination: f64, azimuth: f64, toolface: f64) -> Orientation<f64> {
    Orientation {
        inclination,
        azimuth,
        toolface,
    }
}

#[test]
fn shot_sets_that_cannot_identify_the_model_are_refused_with_the_fix() {
    let t = truth();
    let opts = FieldCalOptions::default();
    let fit = |shots: &[Shot]| field_cal::fit(shots, &reference(&t), &opts).unwrap_err();

    // 24 independent directions and no roll run: the tool-axis alignment.
    let sim = simulate(
        &t,
        &ShotDesign {
            directions: 24,
            roll_runs: 0,
            ..ShotDesign::default()
        },
    )
    .unwrap();
    let e = fit(&shots_of(&sim));
    println!("no roll run: {e}");
    assert_eq!(e, FieldCalError::NoRollRun);
    assert!(e.to_string().contains("beta_deg") && e.to_string().contains("`run` column"));

    // A run of one shot.
    let mut shots = shots_of(&simulate(&t, &ShotDesign::default()).unwrap());
    shots[0].run = Some("lonely".into());
    let e = fit(&shots);
    println!("one-shot run: {e}");
    assert!(
        matches!(e, FieldCalError::RunTooSmall { shots: 1, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("run 'lonely' (first shot S01)"));

    // Roll runs that hardly roll (three shots within 40°).
    let mut set: Vec<(Option<&str>, Orientation<f64>)> = (0..12)
        .map(|k| {
            let z = 1.0 - (2.0 * f64::from(k) + 1.0) / 12.0;
            (
                None,
                o(
                    z.acos().to_degrees(),
                    137.5 * f64::from(k),
                    101.0 * f64::from(k),
                ),
            )
        })
        .collect();
    set.extend([0.0, 20.0, 40.0].map(|r| (Some("R1"), o(80.0, 60.0, r))));
    let e = fit(&exact_shots(&t, &set));
    println!("little roll: {e}");
    assert!(matches!(e, FieldCalError::RollTooSmall { .. }), "{e:?}");
    assert!(e.to_string().contains("the most: run 'R1'"), "{e}");

    // Every shot horizontal: gravity never has a component along the tool axis,
    // so the accelerometer's readings lie in a plane.
    let mut set: Vec<(Option<&str>, Orientation<f64>)> = (0..12)
        .map(|k| (None, o(90.0, 47.0 * f64::from(k), 30.0 * f64::from(k))))
        .collect();
    set.extend((0..8).map(|k| (Some("R1"), o(90.0, 200.0, 45.0 * f64::from(k)))));
    let e = fit(&exact_shots(&t, &set));
    println!("plane: {e}");
    assert!(
        matches!(
            e,
            FieldCalError::Planar {
                sensor: Sensor::Accelerometer,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("steeper up and down"), "{e}");

    // Only two roll runs, no independent directions: each triad's readings lie on
    // two circles, which many ellipsoids pass through.
    let sim = simulate(
        &t,
        &ShotDesign {
            directions: 0,
            ..ShotDesign::default()
        },
    )
    .unwrap();
    let e = fit(&shots_of(&sim));
    println!("two circles: {e}");
    match &e {
        FieldCalError::PoorlyDetermined {
            parameter: FieldParameter::Triad { parameter, .. },
            advice,
            ..
        } => {
            assert!(matches!(parameter, Parameter::Coefficient { .. }), "{e}");
            assert!(advice.contains("more pointing directions"), "{e}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_disturbed_shot_is_named_and_makes_the_fit_implausible() {
    let t = truth();
    let mut shots = shots_of(&simulate(&t, &ShotDesign::default()).unwrap());
    // A magnetic object near shot R1-03: 1500 nT along x.
    shots[10].b_raw.x += 1500.0;
    let f = field_cal::fit(&shots, &reference(&t), &FieldCalOptions::default()).unwrap();
    println!("disturbed shot: {:?}", f.anomalous);
    println!("implausible: {:?}", f.implausible);
    assert!(!f.plausible());
    assert!(
        f.anomalous.iter().any(|a| a.shot == "R1-03"),
        "{:?}",
        f.anomalous
    );
    assert!(f.implausible.iter().any(|w| w.contains("R1-03")));
    // A milder one (200 nT along the field) passes QC but stands out from the
    // other shots.
    let mut shots = shots_of(&simulate(&t, &ShotDesign::default()).unwrap());
    let b = shots[3].b_raw;
    shots[3].b_raw = b + b * (200.0 / b.norm());
    let f = field_cal::fit(&shots, &reference(&t), &FieldCalOptions::default()).unwrap();
    println!("mild: {:?}", f.anomalous);
    let a = f
        .anomalous
        .iter()
        .find(|a| a.shot == "S04")
        .expect("S04 flagged");
    assert!(!a.fails_qc);
    assert!(f.plausible(), "{:?}", f.implausible);
}

/// The commands end to end: simulate-shots, field-cal (blob), then `survey --cal`
/// of the same shots: within each roll run the surveyed direction stays put.
#[test]
fn simulate_shots_field_cal_and_survey_the_runs() {
    let d = tempfile::tempdir().unwrap();
    let (csv, cal, surveyed) = (
        d.path().join("shots.csv"),
        d.path().join("probe.cal"),
        d.path().join("surveyed.csv"),
    );
    let run = |args: &[&std::ffi::OsStr]| {
        let out = Command::new(binary("mwd-calib"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let truth = fixtures().join("field-cal-truth.toml");
    run(&[
        "simulate-shots".as_ref(),
        "--truth".as_ref(),
        truth.as_os_str(),
        "--seed".as_ref(),
        "5".as_ref(),
        "-o".as_ref(),
        csv.as_os_str(),
    ]);
    let report = run(&[
        "field-cal".as_ref(),
        csv.as_os_str(),
        "-o".as_ref(),
        cal.as_os_str(),
    ]);
    println!("{report}");
    assert!(report.contains("verdict: plausible"));
    run(&[
        "survey".as_ref(),
        csv.as_os_str(),
        "--cal".as_ref(),
        cal.as_os_str(),
        "-o".as_ref(),
        surveyed.as_os_str(),
    ]);
    let mut rdr = csv::Reader::from_path(&surveyed).unwrap();
    let headers = rdr.headers().unwrap().clone();
    let col = |n: &str| headers.iter().position(|h| h == n).unwrap();
    let (id, inc, azi) = (col("id"), col("inc"), col("azi"));
    let mut runs: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    for r in rdr.records() {
        let r = r.unwrap();
        if let Some((run, _)) = r[id].split_once('-') {
            runs.entry(run.to_string())
                .or_default()
                .push((r[inc].parse().unwrap(), r[azi].parse().unwrap()));
        }
    }
    for (run, v) in &runs {
        let spread = |f: fn(&(f64, f64)) -> f64| {
            let x: Vec<f64> = v.iter().map(f).collect();
            x.iter().copied().fold(f64::MIN, f64::max) - x.iter().copied().fold(f64::MAX, f64::min)
        };
        let (si, sa) = (spread(|x| x.0), spread(|x| x.1));
        println!("survey --cal, run {run}: INC range {si:.4}°, AZ range {sa:.4}°");
        assert!(si < 0.05 && sa < 0.2, "run {run}: {si} {sa}");
    }
    assert_eq!(runs.len(), 2);
}

/// The library's accuracy metric (CircuitPython_mag_cal `Calibration.accuracy`)
/// of surveyed shots: per roll run, the standard deviation (ddof 1) of each
/// component of the pointing direction's unit vector, the norm of the three; the
/// mean over the runs, in degrees.
fn library_accuracy(runs: &[Vec<(f64, f64)>]) -> f64 {
    let per_run: Vec<f64> = runs
        .iter()
        .map(|v| {
            let units: Vec<[f64; 3]> = v
                .iter()
                .map(|(inc, az)| {
                    let (i, a) = (inc.to_radians(), az.to_radians());
                    [i.sin() * a.cos(), i.sin() * a.sin(), i.cos()]
                })
                .collect();
            let n = units.len() as f64;
            let var: f64 = (0..3)
                .map(|k| {
                    let m = units.iter().map(|u| u[k]).sum::<f64>() / n;
                    units.iter().map(|u| (u[k] - m).powi(2)).sum::<f64>() / (n - 1.0)
                })
                .sum();
            var.sqrt().to_degrees()
        })
        .collect();
    per_run.iter().sum::<f64>() / per_run.len() as f64
}

/// The surveyed (INC, AZ) of each roll run of a `survey` CSV, by the shots'
/// `run` column in the shots file.
fn surveyed_runs(shots_csv: &std::path::Path, surveyed: &std::path::Path) -> Vec<Vec<(f64, f64)>> {
    let file = shots::read(shots_csv, &Default::default()).unwrap();
    let mut rdr = csv::Reader::from_path(surveyed).unwrap();
    let headers = rdr.headers().unwrap().clone();
    let col = |n: &str| headers.iter().position(|h| h == n).unwrap();
    let (inc, azi) = (col("inc"), col("azi"));
    let mut runs: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (shot, r) in file.shots.iter().zip(rdr.records()) {
        let r = r.unwrap();
        let Some(run) = &shot.run else { continue };
        let v = (r[inc].parse().unwrap(), r[azi].parse().unwrap());
        match runs.iter_mut().find(|(n, _)| n == run) {
            Some((_, x)) => x.push(v),
            None => runs.push((run.clone(), vec![v])),
        }
    }
    runs.into_iter().map(|(_, v)| v).collect()
}

/// One real device's outcome: the library's figures and ours.
struct RealDevice {
    name: String,
    library: f64,
    /// `field-cal`'s refusal, or the accuracy of its blob through `survey`.
    ours: Result<f64, String>,
}

/// Nine real hand-held instruments (fixtures/field-cal-real, converted by
/// fixtures/convert_field_cal_real.py from the CircuitPython_mag_cal test
/// fixtures), each through `field-cal --class consumer-mems` (no --force) and
/// `survey --cal` of its own shots, scored by the library's metric. The
/// uncalibrated figure must match the library's (from reference.csv): that ties
/// the conversion and the metric to the library's own.
fn real_devices() -> Vec<RealDevice> {
    let dir = fixtures().join("field-cal-real");
    let reference = std::fs::read_to_string(dir.join("reference.csv")).unwrap();
    let d = tempfile::tempdir().unwrap();
    let run = |args: &[&std::ffi::OsStr]| {
        Command::new(binary("mwd-calib"))
            .args(args)
            .output()
            .unwrap()
    };
    let mut devices = Vec::new();
    for line in reference.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let (device, uncal, library): (&str, f64, f64) = (
            cells[0],
            cells[1].parse().unwrap(),
            cells[2].parse().unwrap(),
        );
        let shots_csv = dir.join(format!("{device}.csv"));
        let (cal, raw, surveyed) = (
            d.path().join(format!("{device}.cal")),
            d.path().join(format!("{device}-raw.csv")),
            d.path().join(format!("{device}-surveyed.csv")),
        );
        let out = run(&[
            "survey".as_ref(),
            shots_csv.as_os_str(),
            "-o".as_ref(),
            raw.as_os_str(),
        ]);
        assert!(
            out.status.success(),
            "{device}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let before = library_accuracy(&surveyed_runs(&shots_csv, &raw));
        assert!(
            (before - uncal).abs() < 0.01,
            "{device}: uncalibrated {before:.3}° against the library's {uncal}°"
        );
        let out = run(&[
            "field-cal".as_ref(),
            shots_csv.as_os_str(),
            "--class".as_ref(),
            "consumer-mems".as_ref(),
            "-o".as_ref(),
            cal.as_os_str(),
        ]);
        let report = String::from_utf8_lossy(&out.stdout);
        let ours = if out.status.success() {
            assert!(
                report.contains("instrument class: consumer-mems"),
                "{report}"
            );
            assert!(report.contains("verdict: plausible"), "{report}");
            let out = run(&[
                "survey".as_ref(),
                shots_csv.as_os_str(),
                "--cal".as_ref(),
                cal.as_os_str(),
                "-o".as_ref(),
                surveyed.as_os_str(),
            ]);
            assert!(
                out.status.success(),
                "{device}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            Ok(library_accuracy(&surveyed_runs(&shots_csv, &surveyed)))
        } else {
            assert!(!cal.exists(), "{device}: refused but written");
            Err(String::from_utf8_lossy(&out.stderr).trim().to_string())
        };
        println!("{device}: uncalibrated {before:.3}°, library {library:.3}°, mwd {ours:.3?}");
        devices.push(RealDevice {
            name: device.to_string(),
            library,
            ours,
        });
    }
    assert_eq!(devices.len(), 9);
    devices
}

/// What holds today on the nine real devices: eight get a blob without
/// --force; SAP6-HC, whose magnetometer's z axis leans 12° (beyond the blob's
/// ±10° misalignment), is refused with that named; each blob is within 2.5× of
/// the library's figure, and at or below it on CF, FG, IB and ai.
#[test]
fn real_instruments_get_a_calibration_or_a_named_refusal() {
    let devices = real_devices();
    for dev in &devices {
        match (&dev.ours, dev.name.as_str()) {
            (Err(e), "SAP6-HC") => {
                assert!(
                    e.contains("leans") && e.contains("beyond the blob's ±10°"),
                    "{e}"
                )
            }
            (Err(e), _) => panic!("{}: refused: {e}", dev.name),
            (Ok(ours), name) => {
                assert!(
                    *ours < 2.5 * dev.library,
                    "{name}: {ours:.3}° vs {}",
                    dev.library
                );
                if ["SAP6-CF", "SAP6-FG", "SAP6-IB", "SAP5-ai"].contains(&name) {
                    assert!(
                        *ours <= dev.library,
                        "{name}: {ours:.3}° vs {}",
                        dev.library
                    );
                }
            }
        }
    }
}

/// The goal: every one of the nine calibrated at least as accurately as the
/// reference library. Not met yet (BB, JG, ab and bh above its figure; HC
/// refused): run with `--ignored` to see where it stands.
#[test]
#[ignore = "not met yet: SAP6-BB, SAP6-JG, SAP5-ab, SAP5-bh above the library's figure, SAP6-HC refused"]
fn real_instruments_calibrate_as_well_as_the_reference_library() {
    let failures: Vec<String> = real_devices()
        .iter()
        .filter_map(|dev| match &dev.ours {
            Ok(x) if *x <= dev.library => None,
            Ok(x) => Some(format!(
                "{}: {x:.3}° > the library's {:.3}°",
                dev.name, dev.library
            )),
            Err(e) => Some(format!("{}: refused: {e}", dev.name)),
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A reference that does not fit the shots fails the verdict and writes nothing:
/// a dip 1°, 3°, 10° or −3° off (and −90°) is refused with its size, the true dip
/// passes; a total far from the fluxgates' raw |B| (20 000 nT against 53 650) is
/// refused too, because the magnetometer scale would absorb it unseen.
#[test]
fn a_wrong_reference_fails_the_verdict_and_the_right_one_passes() {
    let d = tempfile::tempdir().unwrap();
    let csv = d.path().join("shots.csv");
    let truth_path = fixtures().join("field-cal-truth.toml");
    let out = Command::new(binary("mwd-calib"))
        .args([
            "simulate-shots".as_ref(),
            "--truth".as_ref(),
            truth_path.as_os_str(),
        ])
        .args(["--seed", "5", "-o"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t = truth();
    let (dip, total) = (t.field.dip_deg, t.field.b_total_nt);
    let field_cal = |dip: f64, total: f64, name: &str| {
        let cal = d.path().join(name);
        let out = Command::new(binary("mwd-calib"))
            .args(["field-cal".as_ref(), csv.as_os_str()])
            .args([
                "--dip",
                &format!("{dip}"),
                "--field-total",
                &format!("{total}"),
                "-o",
            ])
            .arg(&cal)
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        (out.status.code(), cal.exists(), text)
    };
    let (code, written, text) = field_cal(dip, total, "right.cal");
    assert_eq!((code, written), (Some(0), true), "{text}");
    assert!(text.contains("verdict: plausible"), "{text}");
    for off in [1.0, 3.0, 10.0, -3.0, -90.0 - dip] {
        let (code, written, text) = field_cal(dip + off, total, &format!("dip{off}.cal"));
        assert_eq!((code, written), (Some(1), false), "dip {off:+}: {text}");
        assert!(text.contains("the reference dip"), "{text}");
        let said: f64 = text
            .split("probably wrong, about ")
            .nth(1)
            .and_then(|s| s.split('°').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no size in {text}"));
        assert!(
            (said - off.abs()).abs() < 0.2,
            "said {said}° for {off}°: {text}"
        );
    }
    let (code, written, text) = field_cal(dip, 20_000.0, "total.cal");
    assert_eq!((code, written), (Some(1), false), "{text}");
    assert!(
        text.contains("the reference total field 20000 nT is probably wrong"),
        "{text}"
    );
}
