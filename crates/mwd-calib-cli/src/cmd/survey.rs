//! `mwd-calib survey`: surveys (INC, AZ, toolface, Gtotal, Btotal, dip, QC) from a
//! raw CSV.

use super::{finite, json_text};
use crate::atomic::write_output;
use crate::calfile::LoadedBlob;
use crate::survey_cmd::{self, SurveySettings};
use anyhow::{bail, Result};
use clap::Args;
use mwd_core::{AzimuthReference, QcLimits, ReferenceField};
use std::path::PathBuf;

/// `mwd-calib survey` arguments.
#[derive(Debug, Args)]
pub struct SurveyArgs {
    /// The raw survey CSV.
    input: PathBuf,
    /// Correct the readings with this coefficient blob; without it the columns are
    /// taken as already in g and nT.
    #[arg(long)]
    cal: Option<PathBuf>,
    /// Output file (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Write JSON instead of CSV.
    #[arg(long)]
    json: bool,
    /// Reference gravity in the accelerometer's unit (1 for g, 9.80665 for m/s²).
    #[arg(long, default_value_t = 1.0)]
    gravity: f64,
    /// Reference total field, nT: enables the Btotal check.
    #[arg(long)]
    field_total: Option<f64>,
    /// Reference dip, degrees: enables the dip check.
    #[arg(long)]
    dip: Option<f64>,
    /// Magnetic declination, degrees east: adds the azi_true column.
    #[arg(long, allow_hyphen_values = true)]
    declination: Option<f64>,
    /// Grid convergence, degrees: azi_true becomes grid azimuth (needs --declination).
    #[arg(long, allow_hyphen_values = true, requires = "declination")]
    convergence: Option<f64>,
    /// Gtotal tolerance, mg (thousandths of the reference gravity).
    #[arg(long, default_value_t = 2.5)]
    g_tol_mg: f64,
    /// Btotal tolerance, nT.
    #[arg(long, default_value_t = 300.0)]
    b_tol: f64,
    /// Dip tolerance, degrees.
    #[arg(long, default_value_t = 0.45)]
    dip_tol: f64,
    /// Inclination below which magnetic toolface is reported, degrees.
    #[arg(long, default_value_t = mwd_core::DEFAULT_TOOLFACE_SWITCH_DEG)]
    toolface_switch: f64,
}

/// Runs `mwd-calib survey`.
pub fn run(a: &SurveyArgs) -> Result<()> {
    for (n, v) in [
        ("gravity", Some(a.gravity)),
        ("field-total", a.field_total),
        ("dip", a.dip),
        ("declination", a.declination),
        ("convergence", a.convergence),
        ("g-tol-mg", Some(a.g_tol_mg)),
        ("b-tol", Some(a.b_tol)),
        ("dip-tol", Some(a.dip_tol)),
        ("toolface-switch", Some(a.toolface_switch)),
    ] {
        if let Some(v) = v {
            finite(n, v)?;
        }
    }
    if a.gravity <= 0.0 {
        bail!("--gravity must be positive");
    }
    let mut s = SurveySettings {
        reference: ReferenceField {
            gravity: a.gravity,
            b_total: a.field_total,
            dip: a.dip,
        },
        limits: QcLimits {
            g_total: a.g_tol_mg * 1e-3 * a.gravity,
            b_total: a.b_tol,
            dip: a.dip_tol,
        },
        azimuth_reference: a.declination.map(|declination| match a.convergence {
            Some(convergence) => AzimuthReference::Grid {
                declination,
                convergence,
            },
            None => AzimuthReference::True { declination },
        }),
        toolface_switch: a.toolface_switch,
        ..SurveySettings::default()
    };
    if let Some(cal) = &a.cal {
        s.correction = LoadedBlob::read(cal)?.correction();
    }
    let (table, rows) = survey_cmd::run(&a.input, &s)?;
    let text = if a.json {
        json_text(&rows)?
    } else {
        survey_cmd::to_csv(&table, &rows, s.azimuth_reference.is_some())
    };
    write_output(a.output.as_deref(), text.as_bytes())
}
