//! `mwd-calib field-cal`: fit a probe's corrections from shots at unknown
//! orientations (pointing directions and roll runs), report the shots before and
//! after, and write the same coefficient blob as `fit`.

use super::{positive_finite, reference_field};
use crate::deliver::{deliver, Deliveries};
use crate::files::Files;
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use mwd_calib::field_cal::{shots, FieldCalOptions, SensorClass};
use mwd_calib::read::profile::Profile;
use mwd_calib::run::{self, FieldShots, RunContext};
use std::path::PathBuf;

/// The instrument class on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClassArg {
    /// An MWD probe (fluxgates in nT, industry QC).
    Mwd,
    /// A hand-held instrument with consumer MEMS sensors.
    ConsumerMems,
}

/// `mwd-calib field-cal` arguments.
#[derive(Debug, Args)]
pub struct FieldCalArgs {
    /// The shots CSV: gx,gy,gz,bx,by,bz (raw, nominal g and nT), optional run, id, temp.
    input: PathBuf,
    /// The blob to write (default: the input with extension .cal). Written
    /// atomically, only when the fit is identifiable and plausible.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Reference total field, nT (overrides `# field_total_nt`); without one the
    /// magnetometer keeps its nominal scale and the total is estimated.
    #[arg(long, allow_negative_numbers = true)]
    field_total: Option<f64>,
    /// Reference dip, degrees (overrides `# dip_deg`), compared with the fitted dip.
    #[arg(long, allow_negative_numbers = true)]
    dip: Option<f64>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// The input's layout (columns, sensor axes, units) as a stand profile TOML
    /// (docs/usage.md "Stand profiles").
    #[arg(long, value_name = "P.toml")]
    profile: Option<PathBuf>,
    /// Linearization polynomial order, 1…3.
    #[arg(long, default_value_t = 1)]
    order: usize,
    /// The instrument's class: its noise, σ limits and QC tolerances
    /// (docs/DESIGN.md "Field calibration"). `mwd`: 1e-4 g, 20 nT, spread 0.5°,
    /// industry QC. `consumer-mems`: hand-held MEMS instruments, magnetometer in
    /// any unit (its figures are relative to the field total).
    #[arg(long, value_enum, default_value = "mwd")]
    class: ClassArg,
    /// Accelerometer noise of one shot, g per axis (weights its residuals;
    /// default: the class's).
    #[arg(long, allow_negative_numbers = true)]
    accel_sigma: Option<f64>,
    /// Magnetometer noise of one shot, nT per axis (default: the class's).
    #[arg(long, allow_negative_numbers = true)]
    mag_sigma: Option<f64>,
    /// Largest RMS pointing spread of a roll run after correction, degrees
    /// (default: the class's).
    #[arg(long, allow_negative_numbers = true)]
    max_spread: Option<f64>,
    /// Levenberg–Marquardt iteration limit.
    #[arg(long, default_value_t = 200)]
    max_iters: u64,
    /// Probe id for the blob (default: `# probe`, else the file name).
    #[arg(long)]
    probe_id: Option<String>,
    /// Fit time for the blob, RFC 3339 (default: now).
    #[arg(long)]
    fit_time: Option<String>,
    /// Write the blob even when the fit is implausible (shots failing QC, a run
    /// spreading more than --max-spread). Never when it is not identifiable.
    #[arg(long)]
    force: bool,
}

/// Runs `mwd-calib field-cal`.
pub fn run(a: &FieldCalArgs) -> Result<()> {
    reference_field(1.0, a.field_total, a.dip)?;
    let class = match a.class {
        ClassArg::Mwd => SensorClass::Mwd,
        ClassArg::ConsumerMems => SensorClass::ConsumerMems,
    };
    let defaults = class.options();
    let accel_sigma = a.accel_sigma.unwrap_or(defaults.accel_sigma_g);
    let mag_sigma = a.mag_sigma.unwrap_or(defaults.mag_sigma_nt);
    let max_spread = a.max_spread.unwrap_or(defaults.max_spread_deg);
    positive_finite("accel-sigma", accel_sigma)?;
    positive_finite("mag-sigma", mag_sigma)?;
    positive_finite("max-spread", max_spread)?;
    if !(1..=3).contains(&a.order) {
        bail!("--order {} must be 1, 2 or 3", a.order);
    }
    if a.max_iters == 0 {
        bail!("--max-iters must be at least 1");
    }
    let fit_time = super::fit_time(a.fit_time.as_deref())?;
    let out = super::blob_path(a.output.as_deref(), &a.input);
    Files::new()
        .input("the shots file", &a.input)
        .input_opt("--profile", a.profile.as_deref())
        .output("the blob (--output)", &out)
        .check()?;
    let profile = match &a.profile {
        Some(p) => Profile::read(p)?,
        None => Profile::default(),
    };
    let file = shots::read(&a.input, &profile)?;
    let options = FieldCalOptions {
        order: a.order,
        accel_sigma_g: accel_sigma,
        mag_sigma_nt: mag_sigma,
        max_iters: a.max_iters,
        max_spread_deg: max_spread,
        ..defaults
    };
    let probe_id = super::probe_id(a.probe_id.as_deref(), file.probe.as_deref(), &a.input);
    let ctx = RunContext {
        force: a.force,
        ..RunContext::new(
            a.input.display().to_string(),
            probe_id,
            fit_time,
            out.display().to_string(),
        )
    };
    let shots = FieldShots {
        file: &file,
        field_total: a.field_total,
        dip: a.dip,
    };
    let outcome = run::field_cal(&shots, &options, &ctx)?;
    deliver(&outcome, &Deliveries::blob(&out, a.json))
}
