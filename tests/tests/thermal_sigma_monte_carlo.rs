//! Monte Carlo check of the thermal fit's coefficient σ ("thermal σ"):
//! `N` simulated oven runs of one drifting truth (`fixtures/thermal-truth.toml`,
//! standard-24 tumbled at 0, 50, 100 and 150 °C, the CLI's noise defaults), each
//! fitted at degree 2 in τ; the spread of every fitted coefficient over the runs
//! must match its predicted 1σ (RMS over the runs).
//!
//! For a correct σ the ratio sd/σ scatters by about `1/√(2N)` (χ² with N − 1
//! degrees of freedom): 7.1 % at the default `N = 100`, so the band 0.75…1.25 is
//! 3.5 such sigmas wide on each side. `N` is 100, not the single-temperature check's
//! 200, for time: one thermal fit (96 positions, 2 × 27 coefficients) takes about
//! ten times a plain one. `MWD_THERMAL_MC_RUNS` changes `N`.
//!
//! The plateaus have no temperature jitter here: the calibrated range (and so τ)
//! is then the same in every run, and coefficients of τ are comparable between
//! runs. Coefficients are compared per raw unit (`c_k / full_scale^k`), since the
//! fit's full scale moves with the noise.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use mwd_acceptance::fixtures;
use mwd_calib::fit::{fit_thermal, Degrees, Parameter, ThermalFit, ThermalOptions};
use mwd_calib::read::stand::{self, FieldOverrides};
use mwd_calib::sim::stand_run::{named_design, Noise};
use mwd_calib::sim::thermal_truth::{simulate_plateaus, to_thermal_stand_csv, ThermalTruth};
use mwd_core::blob::Sensor;
use std::path::Path;

const PLATEAUS: [f64; 4] = [0.0, 50.0, 100.0, 150.0];

fn one_fit(truth: &ThermalTruth, seed: u64) -> ThermalFit {
    let design = named_design("standard-24").unwrap();
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.02,
    };
    let sim = simulate_plateaus(truth, &design, noise, 10, &PLATEAUS, 0.0, seed).unwrap();
    let csv = to_thermal_stand_csv(truth, &sim, &[]);
    let table = mwd_calib::read::csv::Table::parse(
        Path::new("mc.csv"),
        csv.as_bytes(),
        &stand::STAND_COLUMNS,
    )
    .unwrap();
    let data = stand::parse(&table, FieldOverrides::default()).unwrap();
    let opts = ThermalOptions {
        degrees: Some(Degrees::all(2)),
        cross_validate: false,
        ..ThermalOptions::default()
    };
    fit_thermal(&data.positions, &data.field, &opts).unwrap()
}

/// Coefficient `k` of the fit (value, σ) per raw unit.
fn physical(t: &ThermalFit, k: usize) -> (f64, f64) {
    let e = &t.parameters[k];
    let f = match e.parameter.name {
        Parameter::Coefficient { axis, power } => {
            let triad = match e.parameter.sensor {
                Sensor::Accelerometer => &t.model.accelerometer,
                Sensor::Magnetometer => &t.model.magnetometer,
            };
            triad.axes[axis as usize].full_scale.powi(i32::from(power))
        }
        _ => 1.0,
    };
    (e.value / f, e.sigma / f)
}

fn sd(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn the_thermal_sigma_of_every_coefficient_matches_the_monte_carlo_spread() {
    let n: u64 = std::env::var("MWD_THERMAL_MC_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100);
    let (lo, hi) = (0.75, 1.25);
    let truth = ThermalTruth::read(&fixtures().join("thermal-truth.toml")).unwrap();
    // The runs are independent: one thread per core (a debug-build fit takes ~4 s).
    let threads = std::thread::available_parallelism().map_or(1, |c| c.get()) as u64;
    let fits: Vec<ThermalFit> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                let truth = &truth;
                scope.spawn(move || {
                    (0..n)
                        .filter(|s| s % threads == k)
                        .map(|s| (s, one_fit(truth, 5000 + s)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut all: Vec<(u64, ThermalFit)> = handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect();
        all.sort_by_key(|(s, _)| *s);
        all.into_iter().map(|(_, f)| f).collect()
    });
    let count = fits[0].parameters.len();
    assert!(fits.iter().all(|f| f.parameters.len() == count));
    let mut failures = Vec::new();
    let mut ratios = Vec::new();
    let mut table = String::from(
        "\n  coefficient                              empirical sd   predicted σ   sd/σ\n",
    );
    for k in 0..count {
        let name = fits[0].parameters[k].parameter.to_string();
        let (v, s): (Vec<f64>, Vec<f64>) = fits.iter().map(|f| physical(f, k)).unzip();
        let (e, p) = (sd(&v), rms(&s));
        let ratio = e / p;
        ratios.push(ratio);
        table += &format!("  {name:<40} {e:>12.4e} {p:>13.4e}   {ratio:.3}\n");
        if !(lo..=hi).contains(&ratio) {
            failures.push(format!("{name}: sd/σ = {ratio:.3}"));
        }
    }
    let worst = ratios
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), r| (a.min(*r), b.max(*r)));
    eprintln!(
        "{n} simulated oven runs (4 plateaus × standard-24), degree 2; sd/σ {:.3}…{:.3} over {count} coefficients:{table}",
        worst.0, worst.1
    );
    assert!(
        failures.is_empty(),
        "outside {lo}…{hi}: {failures:#?}{table}"
    );
}
