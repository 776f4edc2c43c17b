//! `mwd-calib simulate-shots`: a shots CSV for `mwd-calib field-cal` from a
//! sensor-error truth: independent pointing directions and roll runs, one noisy
//! reading per shot. A command of its own rather than a `simulate` mode: it
//! shares no flag with the stand simulation (no design, dials or samples) and
//! writes no stand file, as `simulate-well` for `msa`.

use crate::atomic::write_output;
use crate::files::Files;
use crate::simulate::ShotSimulation;
use anyhow::Result;
use clap::Args;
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

/// Runs `mwd-calib simulate-shots`: checks the flags and the output before
/// reading, simulates, writes.
pub fn run(a: &SimulateShotsArgs) -> Result<()> {
    let sim = ShotSimulation {
        truth: a.truth.clone(),
        directions: a.directions,
        roll_runs: a.roll_runs,
        shots_per_run: a.shots_per_run,
        noise_accel: a.noise_accel,
        noise_mag: a.noise_mag,
        seed: a.seed,
        omit_reference: a.omit_reference,
    };
    sim.check()?;
    Files::new()
        .input("--truth", &a.truth)
        .output_opt("--output", a.output.as_deref())
        .check()?;
    write_output(a.output.as_deref(), sim.csv()?.as_bytes())
}
