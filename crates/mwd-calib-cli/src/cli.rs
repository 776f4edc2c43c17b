//! Command-line interface.

use crate::atomic::{write_atomic, write_output};
use crate::calfile::{format_time, CalibrationDoc, LoadedBlob};
use crate::survey_cmd::{self, SurveySettings};
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use mwd_core::{AzimuthReference, QcLimits, ReferenceField, TriadModel};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Calibration and survey tool for MWD directional probes.
#[derive(Debug, Parser)]
#[command(name = "mwd-calib", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Compute surveys (INC, AZ, toolface, Gtotal, Btotal, dip, QC) from a raw CSV
    /// with columns gx,gy,gz,bx,by,bz (optional t, temp, id).
    Survey(SurveyArgs),
    /// Print the contents of a coefficient blob.
    Inspect {
        /// The blob (*.cal).
        blob: PathBuf,
        /// Print JSON (the form `pack` reads) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Build a coefficient blob from its JSON form (as `inspect --json` prints it).
    Pack {
        /// The JSON calibration.
        json: PathBuf,
        /// The blob to write.
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Debug, Args)]
struct SurveyArgs {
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

fn finite(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        bail!("--{name} must be a finite number, got {v}")
    }
}

fn survey(a: &SurveyArgs) -> Result<()> {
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
        let mut j = serde_json::to_string_pretty(&rows).context("cannot format JSON")?;
        j.push('\n');
        j
    } else {
        survey_cmd::to_csv(&table, &rows, s.azimuth_reference.is_some())
    };
    write_output(a.output.as_deref(), text.as_bytes())
}

fn triad_text(out: &mut String, name: &str, t: &TriadModel<f64>) {
    let _ = writeln!(out, "{name}");
    let _ = writeln!(
        out,
        "  axis  {:>12}  {:>14}  {:>14}  {:>14}  {:>14}  order",
        "full_scale", "c0", "c1", "c2", "c3"
    );
    for (axis, p) in ["x", "y", "z"].iter().zip(t.axes.iter()) {
        let [c0, c1, c2, c3] = p.coefficients;
        let _ = writeln!(
            out,
            "  {axis:<4}  {:>12}  {c0:>14.7e}  {c1:>14.7e}  {c2:>14.7e}  {c3:>14.7e}  {}",
            p.full_scale,
            p.order()
        );
    }
    let n = &t.non_orthogonality;
    let _ = writeln!(
        out,
        "  non-orthogonality  w_xy {:+.6e}  w_xz {:+.6e}  w_yz {:+.6e}",
        n.w_xy, n.w_xz, n.w_yz
    );
    let m = &t.misalignment;
    let _ = writeln!(
        out,
        "  misalignment       alpha {:+.5}°  beta {:+.5}°  gamma {:+.5}°",
        m.alpha, m.beta, m.gamma
    );
}

fn inspect(path: &Path, json: bool) -> Result<()> {
    let blob = LoadedBlob::read(path)?;
    let cal = &blob.calibration;
    let doc = CalibrationDoc::from_calibration(cal, Some(&blob.bytes));
    let text = if json {
        let mut j = serde_json::to_string_pretty(&doc).context("cannot format JSON")?;
        j.push('\n');
        j
    } else {
        let mut out = String::new();
        let facts = doc.blob.as_ref();
        let _ = writeln!(
            out,
            "{}: calibration blob, format version {}, {} bytes, CRC-32 {} (verified)",
            path.display(),
            mwd_core::blob::FORMAT_VERSION,
            blob.bytes.len(),
            facts.map(|f| f.crc32.as_str()).unwrap_or("")
        );
        let _ = writeln!(out, "probe id   {}", cal.probe_id);
        let _ = writeln!(out, "fit time   {}", format_time(cal.fit_time));
        triad_text(&mut out, "accelerometer (g)", &cal.model.accelerometer);
        triad_text(&mut out, "magnetometer (nT)", &cal.model.magnetometer);
        out
    };
    write_output(None, text.as_bytes())
}

fn pack(json: &Path, output: &Path) -> Result<()> {
    let doc = CalibrationDoc::read(json)?;
    let cal = doc.to_calibration(json)?;
    let bytes = cal
        .to_bytes()
        .map_err(|e| anyhow::anyhow!("{}: {e}", json.display()))?;
    write_atomic(output, &bytes)?;
    eprintln!(
        "wrote {} ({} bytes, probe {})",
        output.display(),
        bytes.len(),
        cal.probe_id
    );
    Ok(())
}

/// Runs the tool with the given arguments.
pub fn run(cli: Cli) -> Result<()> {
    match &cli.command {
        Command::Survey(a) => survey(a),
        Command::Inspect { blob, json } => inspect(blob, *json),
        Command::Pack { json, output } => pack(json, output),
    }
}

/// The binary's entry point: errors go to standard error with exit status 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mwd-calib: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
