//! Stand simulation as a call: a sensor-error truth file, a stand design and
//! noise levels make a stand CSV (one tumble, or one per temperature plateau),
//! with the command that makes it again in its notes; and a shots CSV for
//! `field-cal` the same way.

use anyhow::{anyhow, bail, Result};
use mwd_calib::field_cal::simulate::{simulate, to_csv, ShotDesign, MAX_SHOTS};
use mwd_calib::sim::stand_run::{self, SimulateError};
use mwd_calib::sim::thermal_truth::{self, ThermalSimulateError, ThermalTruth};
use mwd_calib::sim::truth::Truth;
use std::path::PathBuf;

/// What to simulate (the `mwd-calib simulate` flags, by the same names).
#[derive(Debug, Clone, PartialEq)]
pub struct StandSimulation {
    /// The sensor-error truth (TOML or JSON).
    pub truth: PathBuf,
    /// A named stand design or a design CSV file.
    pub design: String,
    /// Samples per position.
    pub samples: usize,
    /// Accelerometer noise per sample and axis, g (1σ).
    pub accel_noise: f64,
    /// Magnetometer noise per sample and axis, nT (1σ).
    pub mag_noise: f64,
    /// Stand dial error per angle and position, degrees (1σ).
    pub dial_noise: f64,
    /// Random seed.
    pub seed: u64,
    /// A stand profile whose layout the CSV is written in.
    pub profile: Option<PathBuf>,
    /// The triads the stand run holds.
    pub sensors: Option<SimSensors>,
    /// Plateau temperatures, °C (empty: one tumble, no `temp` column).
    pub temps: Vec<f64>,
    /// Jitter of the temperature reading around its plateau, °C (1σ).
    pub temp_jitter: f64,
}

/// Most stand-file rows (positions × samples) `simulate` makes.
pub const MAX_SIMULATED_ROWS: usize = 10_000_000;

impl StandSimulation {
    /// Checks the noise levels and sample count, the checks every simulation makes
    /// before it reads or writes anything.
    pub fn check(&self) -> Result<()> {
        let a = self;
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
        Ok(())
    }

    /// The stand CSV of one tumble of the design: in the profile's layout with one,
    /// with only the `sensors`' columns with those.
    pub fn stand_csv(&self) -> Result<String> {
        let a = self;
        a.check()?;
        let truth = Truth::read(&a.truth)?;
        let design = crate::cmd::design(&a.design)?;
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
            stand_run::simulate(&truth, &design, noise, a.samples, a.seed).map_err(
                |e| match e {
                    SimulateError::NoSamples => anyhow!("--samples must be at least 1"),
                    e => e.into(),
                },
            )?;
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
        Ok(csv)
    }

    /// The stand CSV of one tumble of the design per plateau of `temps` (with no
    /// temperatures, [`Self::stand_csv`]).
    pub fn csv(&self) -> Result<String> {
        let a = self;
        if a.temps.is_empty() {
            return a.stand_csv();
        }
        a.check()?;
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
        let design = crate::cmd::design(&a.design)?;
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
        Ok(thermal_truth::to_thermal_stand_csv(&truth, &sim, &notes))
    }
}

/// What `mwd-calib simulate-shots` simulates (its flags, by the same names): a
/// shots CSV for `field-cal` from a sensor-error truth.
#[derive(Debug, Clone, PartialEq)]
pub struct ShotSimulation {
    /// The sensor-error truth (TOML or JSON).
    pub truth: PathBuf,
    /// Independent pointing directions, one shot each.
    pub directions: usize,
    /// Roll runs.
    pub roll_runs: usize,
    /// Shots per roll run.
    pub shots_per_run: usize,
    /// Accelerometer noise per shot and axis, g (1σ).
    pub noise_accel: f64,
    /// Magnetometer noise per shot and axis, nT (1σ).
    pub noise_mag: f64,
    /// Random seed.
    pub seed: u64,
    /// Leave out the reference field lines.
    pub omit_reference: bool,
}

impl ShotSimulation {
    /// Checks the noise levels and the shot count before anything is read.
    pub fn check(&self) -> Result<()> {
        let a = self;
        for (flag, what, v) in [
            ("noise-accel", "accelerometer noise", a.noise_accel),
            ("noise-mag", "magnetometer noise", a.noise_mag),
        ] {
            // As simulate-well: a noise-free simulation is refused, since the
            // fit's σ and verdicts are made from the noise.
            if !(v.is_finite() && v > 0.0) {
                bail!(
                    "--{flag} {}: the {what} must be a positive finite number",
                    crate::cmd::shown(v)
                );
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
        Ok(())
    }

    /// The shots CSV: the truth read, the shots simulated, the notes that say how.
    pub fn csv(&self) -> Result<String> {
        let a = self;
        a.check()?;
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
        Ok(to_csv(&truth, &shots, &notes, !a.omit_reference))
    }
}

/// Which triads a simulated stand file holds (`--sensors`).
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
    pub(crate) fn set(self) -> mwd_core::SensorSet {
        match self {
            SimSensors::Accel => mwd_core::SensorSet::Accelerometer,
            SimSensors::Mag => mwd_core::SensorSet::Magnetometer,
            SimSensors::Both => mwd_core::SensorSet::Both,
        }
    }

    pub(crate) fn word(self) -> &'static str {
        match self {
            SimSensors::Accel => "accel",
            SimSensors::Mag => "mag",
            SimSensors::Both => "both",
        }
    }
}
