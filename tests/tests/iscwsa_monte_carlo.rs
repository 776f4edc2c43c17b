//! Monte Carlo check of the fit's parameter σ and of the certificate's ISCWSA terms
//! derived from them: `N` stand runs of one truth with independent noise
//! (`mwd_calib::sim::stand_run`, seeds 1000…), each fitted; the spread of each fitted
//! parameter over the runs must match its predicted 1σ (RMS over the runs) within
//! 20 %. For `N = 200` the ratio sd/σ of a correct σ scatters by `1/√(2N)` = 5 %
//! (χ² with N−1 degrees of freedom), so 0.8…1.2 is a 4-sigma band.
//!
//! The truth is the Table 1 fixture without its quadratic and cubic terms, fitted
//! at order 1: σ describes noise, and a model that cannot represent the sensor
//! (order 1 against a cubic truth) leaves a bias that is the same in every run and
//! that no σ can describe. `MWD_MC_RUNS` changes `N`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use mwd_acceptance::fixtures;
use mwd_calib::certificate::error_terms;
use mwd_calib::fit::{fit, FitOptions, Parameter, ProbeFit, TriadFit};
use mwd_calib::read::stand::{self, FieldOverrides};
use mwd_calib::sim::stand_run::{named_design, simulate, to_stand_csv, Noise};
use mwd_calib::sim::truth::Truth;
use mwd_calib::STANDARD_GRAVITY;
use std::path::Path;

fn truth() -> Truth {
    let mut t = Truth::read(&fixtures().join("table1-truth.toml")).unwrap();
    for triad in [&mut t.accelerometer, &mut t.magnetometer] {
        for a in &mut triad.axes {
            a.coefficients[2] = 0.0;
            a.coefficients[3] = 0.0;
        }
    }
    t
}

/// One simulated stand run (the CLI's defaults: standard-24, 10 samples, 1e-4 g,
/// 20 nT, 0.02° dial), through the stand-file parser, fitted with the defaults.
fn one_fit(truth: &Truth, seed: u64) -> ProbeFit {
    let design = named_design("standard-24").unwrap();
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.02,
    };
    let sim = simulate(truth, &design, noise, 10, seed).unwrap();
    let csv = to_stand_csv(truth, &sim, &[]);
    let table = mwd_calib::read::csv::Table::parse(
        Path::new("mc.csv"),
        csv.as_bytes(),
        &stand::STAND_COLUMNS,
    )
    .unwrap();
    let data = stand::parse(&table, FieldOverrides::default()).unwrap();
    fit(&data.positions, &data.field, &FitOptions::default()).unwrap()
}

/// A parameter in a run-independent unit: `c_k` is per normalized reading
/// `raw/full_scale`, and the full scale (the run's largest |raw|) moves with the
/// noise, so `c_k/full_scale^k` is the sensor's own coefficient.
fn physical(t: &TriadFit, k: usize) -> (f64, f64) {
    let p = &t.parameters[k];
    let f = match p.name {
        Parameter::Coefficient { axis, power } => t.model.axes[axis as usize]
            .full_scale
            .powi(i32::from(power)),
        _ => 1.0,
    };
    (p.value / f, p.sigma.unwrap() / f)
}

fn sd(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn the_predicted_sigma_of_every_parameter_and_term_matches_the_monte_carlo_spread() {
    let n: u64 = std::env::var("MWD_MC_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    let (lo, hi) = (0.8, 1.2);
    let truth = truth();
    let fits: Vec<ProbeFit> = (0..n).map(|s| one_fit(&truth, 1000 + s)).collect();
    let mut failures = Vec::new();
    let mut table =
        String::from("\n  triad          parameter     empirical sd   predicted σ   sd/σ\n");
    // Empirical sd by (triad, name), for the terms below.
    let mut spread = std::collections::HashMap::new();
    for (triad, pick) in [
        (
            "accelerometer",
            (|f: &ProbeFit| &f.accelerometer) as fn(&ProbeFit) -> &TriadFit,
        ),
        ("magnetometer", |f: &ProbeFit| &f.magnetometer),
    ] {
        let first = pick(&fits[0]);
        for k in 0..first.parameters.len() {
            let name = first.parameters[k].name.to_string();
            let (v, s): (Vec<f64>, Vec<f64>) = fits.iter().map(|f| physical(pick(f), k)).unzip();
            let (e, p) = (sd(&v), rms(&s));
            let ratio = e / p;
            table += &format!("  {triad:<14} {name:<12} {e:>13.4e} {p:>13.4e}   {ratio:.3}\n");
            if !(lo..=hi).contains(&ratio) {
                failures.push(format!("{triad} {name}: sd/σ = {ratio:.3}"));
            }
            spread.insert((triad, name), (e, mean(&v)));
        }
    }
    // The ISCWSA terms: what each certificate predicts (RMS over the runs) against
    // the same combination of the empirical spreads.
    table += "\n  term   empirical     predicted     ratio\n";
    let sd_of = |triad: &'static str, name: &str| spread[&(triad, name.to_string())].0;
    let rel = |triad: &'static str, name: &str| {
        let (e, m) = spread[&(triad, name.to_string())];
        e / m.abs()
    };
    let (a, m) = ("accelerometer", "magnetometer");
    let empirical = [
        (
            "ABXY",
            (sd_of(a, "x.c0") + sd_of(a, "y.c0")) / 2.0 * STANDARD_GRAVITY,
        ),
        ("ABZ", sd_of(a, "z.c0") * STANDARD_GRAVITY),
        ("ASXY", (rel(a, "x.c1") + rel(a, "y.c1")) / 2.0),
        ("ASZ", rel(a, "z.c1")),
        ("MBXY", (sd_of(m, "x.c0") + sd_of(m, "y.c0")) / 2.0),
        ("MBZ", sd_of(m, "z.c0")),
        ("MSXY", (rel(m, "x.c1") + rel(m, "y.c1")) / 2.0),
        ("MSZ", rel(m, "z.c1")),
        ("MX", (sd_of(a, "gamma_deg") + sd_of(m, "gamma_deg")) / 2.0),
        ("MY", (sd_of(a, "beta_deg") + sd_of(m, "beta_deg")) / 2.0),
    ];
    let terms: Vec<_> = fits.iter().map(error_terms).collect();
    assert_eq!(terms[0].len(), empirical.len(), "a term without a check");
    for (i, (name, e)) in empirical.iter().enumerate() {
        assert_eq!(terms[0][i].name, *name);
        let predicted: Vec<f64> = terms.iter().map(|t| t[i].predicted.unwrap()).collect();
        let p = rms(&predicted);
        let ratio = e / p;
        table += &format!("  {name:<5} {e:>11.4e} {p:>13.4e}   {ratio:.3}\n");
        if !(lo..=hi).contains(&ratio) {
            failures.push(format!("{name}: empirical/predicted = {ratio:.3}"));
        }
    }
    eprintln!("{n} simulated stand runs, fitted at order 1:{table}");
    assert!(
        failures.is_empty(),
        "outside {lo}…{hi}: {failures:#?}{table}"
    );
}
