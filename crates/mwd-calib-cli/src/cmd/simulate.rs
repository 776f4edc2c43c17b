//! `mwd-calib simulate`: a stand CSV from a sensor-error truth, a stand design and
//! noise levels.

use crate::atomic::write_output;
use anyhow::{anyhow, Result};
use clap::Args;
use mwd_calib::simulate::{self, SimulateError};
use mwd_calib::truth::Truth;
use std::path::PathBuf;

/// `mwd-calib simulate` arguments.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The sensor-error truth (TOML or JSON; see fixtures/table1-truth.toml).
    #[arg(long)]
    truth: PathBuf,
    /// A named stand design (standard-24, table1) or a CSV file with inc,azi,hs.
    #[arg(long, default_value = "standard-24")]
    design: String,
    /// Samples per position.
    #[arg(long, default_value_t = 10)]
    samples: usize,
    /// Accelerometer noise per sample and axis, g (1σ).
    #[arg(long, default_value_t = 1e-4)]
    accel_noise: f64,
    /// Magnetometer noise per sample and axis, nT (1σ).
    #[arg(long, default_value_t = 20.0)]
    mag_noise: f64,
    /// Stand dial error per angle and position, degrees (1σ).
    #[arg(long, default_value_t = 0.02)]
    dial_noise: f64,
    /// Random seed (the same seed gives the same file).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output stand CSV (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

/// Runs `mwd-calib simulate`.
pub fn run(a: &SimulateArgs) -> Result<()> {
    let truth = Truth::read(&a.truth)?;
    let design = super::design(&a.design)?;
    let noise = simulate::Noise {
        accel_g: a.accel_noise,
        mag_nt: a.mag_noise,
        dial_deg: a.dial_noise,
    };
    let sim =
        simulate::simulate(&truth, &design, noise, a.samples, a.seed).map_err(|e| match e {
            SimulateError::NoSamples => anyhow!("--samples must be at least 1"),
            e => e.into(),
        })?;
    let notes = vec![
        format!(
            "simulated by mwd-calib simulate --truth {} --design {} --samples {} --accel-noise {} --mag-noise {} --dial-noise {} --seed {}",
            a.truth.display(),
            a.design,
            a.samples,
            a.accel_noise,
            a.mag_noise,
            a.dial_noise,
            a.seed
        ),
    ];
    let csv = simulate::to_stand_csv(&truth, &sim, &notes);
    write_output(a.output.as_deref(), csv.as_bytes())
}
