//! `mwd-calib simulate`: a stand CSV from a sensor-error truth, a stand design and
//! noise levels.

use crate::atomic::write_output;
use crate::files::Files;
use crate::simulate::StandSimulation;
use anyhow::Result;
use clap::Args;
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
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    accel_noise: f64,
    /// Magnetometer noise per sample and axis, nT (1σ).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    mag_noise: f64,
    /// Stand dial error per angle and position, degrees (1σ).
    #[arg(long, default_value_t = 0.02, allow_negative_numbers = true)]
    dial_noise: f64,
    /// Random seed (the same seed gives the same file).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output stand CSV (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Write the stand CSV in this stand profile's layout (docs/usage.md
    /// "Stand profiles"): its columns, sensor axes, units and angle conventions.
    #[arg(long, value_name = "P.toml", conflicts_with = "temps")]
    profile: Option<PathBuf>,
    /// Tumble the design once per plateau at these temperatures (°C, comma
    /// separated): the CSV gets a `temp` column and the truth (with a `[drift]`
    /// table) is evaluated at each row's temperature.
    #[arg(long, value_delimiter = ',', num_args = 1.., allow_negative_numbers = true)]
    temps: Vec<f64>,
    /// Jitter of the probe's temperature reading around its plateau, °C (1σ).
    #[arg(
        long,
        default_value_t = 0.2,
        requires = "temps",
        allow_negative_numbers = true
    )]
    temp_jitter: f64,
    /// The triads the stand run holds: `accel` writes the accelerometer's
    /// columns alone (an accelerometer-only probe), `mag` the magnetometer's;
    /// default both (or the profile's `sensors`).
    #[arg(long, value_enum, conflicts_with = "temps")]
    sensors: Option<SimSensors>,
}

pub use crate::simulate::SimSensors;

/// Most stand-file rows (positions × samples) `simulate` makes.
pub use crate::simulate::MAX_SIMULATED_ROWS;

impl SimulateArgs {
    fn simulation(&self) -> StandSimulation {
        StandSimulation {
            truth: self.truth.clone(),
            design: self.design.clone(),
            samples: self.samples,
            accel_noise: self.accel_noise,
            mag_noise: self.mag_noise,
            dial_noise: self.dial_noise,
            seed: self.seed,
            profile: self.profile.clone(),
            sensors: self.sensors,
            temps: self.temps.clone(),
            temp_jitter: self.temp_jitter,
        }
    }
}

/// Runs `mwd-calib simulate` (with `--temps`, one tumble of the design per
/// plateau): checks the flags and the output before reading, simulates, writes.
pub fn run_with_temps(a: &SimulateArgs) -> Result<()> {
    let sim = a.simulation();
    sim.check()?;
    let design = std::path::Path::new(&a.design);
    Files::new()
        .input("--truth", &a.truth)
        .input_opt("--profile", a.profile.as_deref())
        .input_opt("--design", design.exists().then_some(design))
        .output_opt("--output", a.output.as_deref())
        .check()?;
    let csv = sim.csv()?;
    write_output(a.output.as_deref(), csv.as_bytes())
}
