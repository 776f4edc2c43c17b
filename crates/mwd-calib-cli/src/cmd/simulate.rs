//! `mwd-calib simulate`: a stand CSV from a sensor-error truth, a stand design and
//! noise levels.

use crate::atomic::{check_output, write_output};
use anyhow::{anyhow, bail, Result};
use clap::Args;
use mwd_calib::sim::stand_run::{self, SimulateError};
use mwd_calib::sim::thermal_truth::{self, ThermalSimulateError, ThermalTruth};
use mwd_calib::sim::truth::Truth;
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

/// `--sensors`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SimSensors {
    /// The accelerometer's columns only.
    Accel,
    /// The magnetometer's columns only.
    Mag,
    /// Both triads.
    Both,
}

impl SimSensors {
    fn set(self) -> mwd_core::SensorSet {
        match self {
            SimSensors::Accel => mwd_core::SensorSet::Accelerometer,
            SimSensors::Mag => mwd_core::SensorSet::Magnetometer,
            SimSensors::Both => mwd_core::SensorSet::Both,
        }
    }

    fn word(self) -> &'static str {
        match self {
            SimSensors::Accel => "accel",
            SimSensors::Mag => "mag",
            SimSensors::Both => "both",
        }
    }
}

/// Most stand-file rows (positions × samples) `simulate` makes.
pub const MAX_SIMULATED_ROWS: usize = 10_000_000;

/// The flags every simulation checks before it reads or writes anything.
fn check_args(a: &SimulateArgs) -> Result<()> {
    for (flag, what, v) in [
        ("accel-noise", "accelerometer noise", a.accel_noise),
        ("mag-noise", "magnetometer noise", a.mag_noise),
        ("dial-noise", "dial noise", a.dial_noise),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("--{flag} {v}: the {what} must be a finite number ≥ 0");
        }
    }
    if a.samples == 0 {
        bail!("--samples must be at least 1");
    }
    if let Some(o) = a
        .output
        .as_deref()
        .filter(|o| *o != std::path::Path::new("-"))
    {
        check_output(o)?;
    }
    Ok(())
}

/// Runs `mwd-calib simulate`.
pub fn run(a: &SimulateArgs) -> Result<()> {
    check_args(a)?;
    let truth = Truth::read(&a.truth)?;
    let design = super::design(&a.design)?;
    let rows = design.len().saturating_mul(a.samples);
    if rows > MAX_SIMULATED_ROWS {
        bail!(
            "--samples {}: {} positions × {} samples is {rows} rows, more than {MAX_SIMULATED_ROWS}",
            a.samples,
            design.len(),
            a.samples
        );
    }
    let noise = stand_run::Noise {
        accel_g: a.accel_noise,
        mag_nt: a.mag_noise,
        dial_deg: a.dial_noise,
    };
    let sim =
        stand_run::simulate(&truth, &design, noise, a.samples, a.seed).map_err(|e| match e {
            SimulateError::NoSamples => anyhow!("--samples must be at least 1"),
            e => e.into(),
        })?;
    // The command that makes this file again, every flag that shaped it
    // included (`--sensors` and `--profile` too).
    let mut made_by = format!(
        "simulated by mwd-calib simulate --truth {} --design {} --samples {} --accel-noise {} --mag-noise {} --dial-noise {} --seed {}",
        a.truth.display(),
        a.design,
        a.samples,
        a.accel_noise,
        a.mag_noise,
        a.dial_noise,
        a.seed
    );
    if let Some(p) = &a.profile {
        made_by.push_str(&format!(" --profile {}", p.display()));
    }
    if let Some(s) = a.sensors {
        made_by.push_str(&format!(" --sensors {}", s.word()));
    }
    let notes = vec![made_by];
    let csv = match (&a.profile, a.sensors) {
        (Some(p), sensors) => {
            let mut profile = mwd_calib::read::profile::Profile::read(p)?;
            if let Some(s) = sensors {
                if s.set() != profile.sensors && profile.sensors != mwd_core::SensorSet::Both {
                    bail!(
                        "--sensors {}: {} says its stand holds the {}; give one or the other",
                        s.word(),
                        p.display(),
                        profile.sensors
                    );
                }
                profile.sensors = s.set();
            }
            stand_run::to_stand_csv_with(&truth, &sim, &notes, &profile)
        }
        (None, Some(s)) if s.set() != mwd_core::SensorSet::Both => {
            let profile = mwd_calib::read::profile::Profile {
                sensors: s.set(),
                ..Default::default()
            };
            stand_run::to_stand_csv_with(&truth, &sim, &notes, &profile)
        }
        (None, _) => stand_run::to_stand_csv(&truth, &sim, &notes),
    };
    write_output(a.output.as_deref(), csv.as_bytes())
}

/// Runs `mwd-calib simulate`, with `--temps` one tumble of the design per plateau
/// (a separate entry so the plain path stays as it is).
pub fn run_with_temps(a: &SimulateArgs) -> Result<()> {
    if a.temps.is_empty() {
        return run(a);
    }
    check_args(a)?;
    if let Some(t) = a.temps.iter().find(|t| !t.is_finite()) {
        bail!("--temps: {t} is not a temperature");
    }
    if !(a.temp_jitter.is_finite() && a.temp_jitter >= 0.0) {
        bail!(
            "--temp-jitter {}: must be a finite number ≥ 0",
            a.temp_jitter
        );
    }
    let truth = ThermalTruth::read(&a.truth)?;
    let design = super::design(&a.design)?;
    let rows = design
        .len()
        .saturating_mul(a.samples)
        .saturating_mul(a.temps.len());
    if rows > MAX_SIMULATED_ROWS {
        bail!(
            "{} positions × {} samples × {} temperatures is {rows} rows, more than {MAX_SIMULATED_ROWS}",
            design.len(),
            a.samples,
            a.temps.len()
        );
    }
    let noise = stand_run::Noise {
        accel_g: a.accel_noise,
        mag_nt: a.mag_noise,
        dial_deg: a.dial_noise,
    };
    let sim = thermal_truth::simulate_plateaus(
        &truth,
        &design,
        noise,
        a.samples,
        &a.temps,
        a.temp_jitter,
        a.seed,
    )
    .map_err(|e| match e {
        ThermalSimulateError::Simulate(SimulateError::NoSamples) => {
            anyhow!("--samples must be at least 1")
        }
        e => e.into(),
    })?;
    let temps: Vec<String> = a.temps.iter().map(f64::to_string).collect();
    let mut notes = vec![format!(
        "simulated by mwd-calib simulate --truth {} --design {} --samples {} --accel-noise {} --mag-noise {} --dial-noise {} --seed {} --temps {} --temp-jitter {}",
        a.truth.display(),
        a.design,
        a.samples,
        a.accel_noise,
        a.mag_noise,
        a.dial_noise,
        a.seed,
        temps.join(","),
        a.temp_jitter
    )];
    if !truth.drifts {
        notes.push("the truth has no [drift] table: every plateau has the same errors".into());
    }
    let csv = thermal_truth::to_thermal_stand_csv(&truth, &sim, &notes);
    write_output(a.output.as_deref(), csv.as_bytes())
}
