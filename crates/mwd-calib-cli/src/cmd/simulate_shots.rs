//! `mwd-calib simulate-shots`: a shots CSV for `mwd-calib field-cal` from a
//! sensor-error truth: independent pointing directions and roll runs, one noisy
//! reading per shot. A command of its own rather than a `simulate` mode: it
//! shares no flag with the stand simulation (no design, dials or samples) and
//! writes no stand file, as `simulate-well` for `msa`.

use crate::atomic::{check_output, write_output};
use anyhow::{bail, Result};
use clap::Args;
use mwd_calib::field_cal::simulate::{simulate, to_csv, ShotDesign, MAX_SHOTS};
use mwd_calib::sim::truth::Truth;
use std::path::PathBuf;

/// `mwd-calib simulate-shots` arguments.
#[derive(Debug, Args)]
pub struct SimulateShotsArgs {
    /// The sensor-error truth (TOML or JSON; see fixtures/field-cal-truth.toml).
    #[arg(long)]
    truth: PathBuf,
    /// Independent pointing directions, one shot each.
    #[arg(long, default_value_t = 8)]
    directions: usize,
    /// Roll runs (each at one pointing direction, rolled through a full turn).
    #[arg(long, default_value_t = 2)]
    roll_runs: usize,
    /// Shots per roll run.
    #[arg(long, default_value_t = 8)]
    shots_per_run: usize,
    /// Accelerometer noise per shot and axis, g (1σ).
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    noise_accel: f64,
    /// Magnetometer noise per shot and axis, nT (1σ).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    noise_mag: f64,
    /// Random seed (the same seed gives the same file).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Leave out the `# field_total_nt` and `# dip_deg` lines (field-cal then
    /// estimates them).
    #[arg(long)]
    omit_reference: bool,
    /// Output shots CSV (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

/// Runs `mwd-calib simulate-shots`.
pub fn run(a: &SimulateShotsArgs) -> Result<()> {
    for (flag, what, v) in [
        ("noise-accel", "accelerometer noise", a.noise_accel),
        ("noise-mag", "magnetometer noise", a.noise_mag),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("--{flag} {v}: the {what} must be a finite number ≥ 0");
        }
    }
    if a.roll_runs > 0 && a.shots_per_run == 0 {
        bail!("--shots-per-run must be at least 1 when there are roll runs");
    }
    let count = a
        .roll_runs
        .checked_mul(a.shots_per_run)
        .and_then(|r| r.checked_add(a.directions))
        .unwrap_or(usize::MAX);
    if count == 0 || count > MAX_SHOTS {
        bail!("--directions + --roll-runs × --shots-per-run must make 1…{MAX_SHOTS} shots, not {count}");
    }
    if let Some(o) = a
        .output
        .as_deref()
        .filter(|o| *o != std::path::Path::new("-"))
    {
        check_output(o)?;
    }
    let truth = Truth::read(&a.truth)?;
    let design = ShotDesign {
        directions: a.directions,
        roll_runs: a.roll_runs,
        shots_per_run: a.shots_per_run,
        accel_noise_g: a.noise_accel,
        mag_noise_nt: a.noise_mag,
        seed: a.seed,
    };
    let shots = simulate(&truth, &design)?;
    let notes = [
        format!(
            "Simulated by mwd-calib simulate-shots from {}: {} directions, {} roll runs of {} shots, seed {}",
            a.truth.display(),
            a.directions,
            a.roll_runs,
            a.shots_per_run,
            a.seed
        ),
        format!(
            "noise per shot and axis: {} g, {} nT",
            a.noise_accel, a.noise_mag
        ),
    ];
    write_output(
        a.output.as_deref(),
        to_csv(&truth, &shots, &notes, !a.omit_reference).as_bytes(),
    )
}
