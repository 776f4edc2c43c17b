//! `mwd-calib msa`: multi-station analysis (or short collar) of a raw survey CSV,
//! with surveys and QC before and after the correction: the flags become an
//! [`MsaRequest`] for [`msa::run`], whose report is written as CSV or JSON.

use super::json_text;
use crate::atomic::write_output;
use crate::files::Files;
use crate::render::msa_text::{csv_text, summary};
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use mwd_calib::msa::{self, MsaMethod, MsaParams, MsaRequest};
use std::path::PathBuf;

/// Which parameters to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ParamsArg {
    /// bx, by, bz, sx, sy, sz.
    All,
    /// bz, sz.
    Axial,
}

/// Which correction to make.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Fit biases and scale factors to all stations at once.
    Msa,
    /// Solve each station's Bz from |B| and dip.
    ShortCollar,
}

/// `mwd-calib msa` arguments.
#[derive(Debug, Args)]
pub struct MsaArgs {
    /// Raw survey CSV: gx,gy,gz in g (corrected accelerometer), bx,by,bz in nT.
    input: PathBuf,
    /// Reference total field, nT (overrides the file's `# field_total_nt`).
    #[arg(long, allow_negative_numbers = true)]
    field_total: Option<f64>,
    /// Reference dip, degrees (overrides the file's `# dip_deg`).
    #[arg(long, allow_negative_numbers = true)]
    dip: Option<f64>,
    /// Write the corrected surveys even when the reference field is
    /// inconsistent with the stations (the residual test fails).
    #[arg(long)]
    force: bool,
    /// Magnetic declination, degrees east: adds true azimuths.
    #[arg(long, allow_negative_numbers = true)]
    declination: Option<f64>,
    /// Parameters MSA fits.
    #[arg(long, value_enum, default_value = "all")]
    params: ParamsArg,
    /// Correction method.
    #[arg(long, value_enum, default_value = "msa")]
    method: Method,
    /// |B| residual weight, nT (1σ).
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    sigma_b: f64,
    /// Dip residual weight, degrees (1σ).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    sigma_dip: f64,
    /// Corrected survey CSV (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Write JSON instead of CSV.
    #[arg(long)]
    json: bool,
}

impl MsaArgs {
    fn request(&self) -> MsaRequest {
        MsaRequest {
            field_total: self.field_total,
            dip: self.dip,
            declination: self.declination,
            params: match self.params {
                ParamsArg::All => MsaParams::All,
                ParamsArg::Axial => MsaParams::Axial,
            },
            method: match self.method {
                Method::Msa => MsaMethod::Msa,
                Method::ShortCollar => MsaMethod::ShortCollar,
            },
            sigma_b: self.sigma_b,
            sigma_dip: self.sigma_dip,
        }
    }
}

/// Runs `mwd-calib msa`: checks the request and the output before reading, analyses
/// the station file, and writes the corrected surveys (and the fit on standard
/// error for CSV).
pub fn run(a: &MsaArgs) -> Result<()> {
    let request = a.request();
    request.check()?;
    Files::new()
        .input("the survey file", &a.input)
        .output_opt("--output", a.output.as_deref())
        .check()?;
    let report = msa::run(&a.input, &request)?;
    eprintln!(
        "msa: reference Btotal {} nT ({}), dip {}° ({})",
        report.field.b_total, report.field_total_source, report.field.dip, report.dip_source
    );
    if let Some(f) = &report.fit {
        if !a.json {
            eprint!("{}", summary(f));
        }
    }
    if let Some(problem) = &report.reference_problem {
        if !a.force {
            bail!(
                "{}: {problem}; nothing written (use --force to write the corrected surveys anyway)",
                a.input.display()
            );
        }
        eprintln!("msa: warning: {problem}; written because of --force");
    }
    let text = if a.json {
        json_text(&report)?
    } else {
        csv_text(&report)
    };
    write_output(a.output.as_deref(), text.as_bytes())
}
