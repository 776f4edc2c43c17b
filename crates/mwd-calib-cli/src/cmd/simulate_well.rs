//! `mwd-calib simulate-well`: a survey CSV of a simulated build-and-turn well with
//! drill-string interference, to try `mwd-calib msa` on (and its truth as JSON).

use super::{json_text, positive_finite};
use crate::atomic::write_output;
use crate::files::Files;
use anyhow::{bail, Result};
use clap::Args;
use mwd_calib::sim::well::{simulate, WellSpec};
use std::path::PathBuf;

/// `mwd-calib simulate-well` arguments.
#[derive(Debug, Args)]
pub struct SimulateWellArgs {
    /// Stations along the well.
    #[arg(long, default_value_t = 60)]
    stations: usize,
    /// Random seed: the same seed gives the same well.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Magnetometer noise, nT (1σ).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    mag_noise: f64,
    /// Accelerometer noise, mg (1σ).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    accel_noise_mg: f64,
    /// Write the truth (orientations, bias, scale) as JSON here.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Survey CSV (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

/// Runs `mwd-calib simulate-well`.
pub fn run(a: &SimulateWellArgs) -> Result<()> {
    if a.stations == 0 || a.stations > 100_000 {
        bail!("--stations must be within 1…100000, got {}", a.stations);
    }
    positive_finite("mag-noise", a.mag_noise)?;
    positive_finite("accel-noise-mg", a.accel_noise_mg)?;
    Files::new()
        .output_opt("--output", a.output.as_deref())
        .output_opt("--truth", a.truth.as_deref())
        .check()?;
    let w = simulate(&WellSpec {
        stations: a.stations,
        seed: a.seed,
        mag_noise_nt: a.mag_noise,
        accel_noise_g: a.accel_noise_mg * 1e-3,
        ..WellSpec::default()
    })?;
    if let Some(t) = &a.truth {
        write_output(Some(t), json_text(&w)?.as_bytes())?;
    }
    write_output(a.output.as_deref(), w.to_csv().as_bytes())
}
