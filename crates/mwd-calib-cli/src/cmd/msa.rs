//! `mwd-calib msa`: multi-station analysis (or short collar) of a raw survey CSV,
//! with surveys and QC before and after the correction.

use super::{angle, json_text, positive_finite, reference_field};
use crate::atomic::{check_output, write_output};
use crate::input::InputError;
use crate::survey::RAW_COLUMNS;
use anyhow::{anyhow, bail, Result};
use clap::{Args, ValueEnum};
use mwd_calib::msa::{self, Estimate, MsaField, MsaOptions, MsaParams, Station};
use mwd_calib::read::csv::Table;
use mwd_core::{wrap_degrees, Qc, QcLimits, Survey, Vec3};
use serde::Serialize;
use std::fmt::Write as _;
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
    /// Reference total field, nT.
    #[arg(long, allow_negative_numbers = true)]
    field_total: f64,
    /// Reference dip, degrees.
    #[arg(long, allow_negative_numbers = true)]
    dip: f64,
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

/// One survey as reported.
#[derive(Debug, Clone, Copy, Serialize)]
struct Angles {
    inc: f64,
    az: Option<f64>,
    az_true: Option<f64>,
    toolface: Option<f64>,
    b_total: f64,
    dip: f64,
    qc_pass: bool,
}

/// One station as reported.
#[derive(Debug, Serialize)]
struct StationReport {
    id: String,
    before: Angles,
    after: Angles,
    /// Short collar only: σ of the azimuth and the ill-conditioned flag.
    #[serde(skip_serializing_if = "Option::is_none")]
    short_collar: Option<msa::ShortCollar>,
}

#[derive(Debug, Serialize)]
struct Report {
    method: &'static str,
    field: MsaField,
    #[serde(skip_serializing_if = "Option::is_none")]
    fit: Option<msa::MsaFit>,
    stations: Vec<StationReport>,
}

fn angles(g: Vec3<f64>, b: Vec3<f64>, a: &MsaArgs, line: usize) -> Result<Angles> {
    let s = Survey::from_vectors(g, b).map_err(|e| anyhow!("station {line}: {e}"))?;
    let reference = reference_field(1.0, Some(a.field_total), Some(a.dip))?;
    let qc = Qc::check(&s, &reference, &QcLimits::industry());
    Ok(Angles {
        inc: s.inclination,
        az: s.azimuth,
        az_true: a
            .declination
            .and_then(|d| s.azimuth.map(|z| wrap_degrees(z + d))),
        toolface: s.gravity_toolface,
        b_total: s.b_total,
        dip: s.dip,
        qc_pass: qc.pass(),
    })
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.3}")).unwrap_or_default()
}

/// Runs `mwd-calib msa`: validates flags and output, reads every station, fits,
/// and writes the corrected surveys (and the fit on standard error for CSV).
pub fn run(a: &MsaArgs) -> Result<()> {
    reference_field(1.0, Some(a.field_total), Some(a.dip))?;
    if let Some(d) = a.declination {
        angle("declination", d, 180.0)?;
    }
    positive_finite("sigma-b", a.sigma_b)?;
    positive_finite("sigma-dip", a.sigma_dip)?;
    if let Some(o) = a
        .output
        .as_deref()
        .filter(|o| *o != std::path::Path::new("-"))
    {
        check_output(o)?;
    }
    let table = Table::read(&a.input, &RAW_COLUMNS).map_err(InputError::from)?;
    let mut ids = Vec::new();
    let mut stations = Vec::new();
    for row in table.rows() {
        let n = |c: &str| row.number(c).map_err(InputError::from);
        let g = Vec3::new(n("gx")?, n("gy")?, n("gz")?);
        let b = Vec3::new(n("bx")?, n("by")?, n("bz")?);
        ids.push(
            row.text("id")
                .map(str::to_owned)
                .unwrap_or_else(|| row.line().to_string()),
        );
        stations.push(Station { g, b });
    }
    if stations.is_empty() {
        bail!("{}: no stations", a.input.display());
    }
    let field = MsaField {
        b_total: a.field_total,
        dip: a.dip,
    };
    let o = MsaOptions {
        params: match a.params {
            ParamsArg::All => MsaParams::All,
            ParamsArg::Axial => MsaParams::Axial,
        },
        sigma_b_nt: a.sigma_b,
        sigma_dip_deg: a.sigma_dip,
        ..MsaOptions::default()
    };
    let mut reports = Vec::with_capacity(stations.len());
    let (method, fit) = match a.method {
        Method::Msa => {
            let f = msa::fit(&stations, &field, &o)
                .map_err(|e| anyhow!("{}: {e}", a.input.display()))?;
            for (i, (s, id)) in stations.iter().zip(&ids).enumerate() {
                reports.push(StationReport {
                    id: id.clone(),
                    before: angles(s.g, s.b, a, i + 1)?,
                    after: angles(s.g, f.correction.apply(s.b), a, i + 1)?,
                    short_collar: None,
                });
            }
            ("msa", Some(f))
        }
        Method::ShortCollar => {
            for (i, (s, id)) in stations.iter().zip(&ids).enumerate() {
                let sc = msa::short_collar(s, &field, &o, 0.5)
                    .map_err(|e| anyhow!("station {id}: {e}"))?;
                reports.push(StationReport {
                    id: id.clone(),
                    before: angles(s.g, s.b, a, i + 1)?,
                    after: angles(s.g, Vec3::new(s.b.x, s.b.y, sc.bz), a, i + 1)?,
                    short_collar: Some(sc),
                });
            }
            ("short-collar", None)
        }
    };
    let report = Report {
        method,
        field,
        fit,
        stations: reports,
    };
    let text = if a.json {
        json_text(&report)?
    } else {
        if let Some(f) = &report.fit {
            eprint!("{}", summary(f));
        }
        csv_text(&report)
    };
    write_output(a.output.as_deref(), text.as_bytes())
}

fn summary(f: &msa::MsaFit) -> String {
    let mut s = format!(
        "msa: condition {:.1}, weighted rms {:.2} -> {:.2}, toolface spread {:.0}°, INC spread {:.0}°, AZ spread {:.0}°\n",
        f.condition,
        f.rms_before,
        f.rms_after,
        f.toolface_spread_deg,
        f.inclination_spread_deg,
        f.azimuth_spread_deg
    );
    for Estimate { name, value, sigma } in &f.estimates {
        let _ = writeln!(s, "  {name} = {value:.6} ± {sigma:.6}");
    }
    for w in &f.warnings {
        let _ = writeln!(s, "  warning: {w}");
    }
    s
}

fn csv_text(r: &Report) -> String {
    let mut out = String::from(
        "id,inc,az,az_true,tf,btotal,dip,qc,inc_corr,az_corr,az_true_corr,tf_corr,btotal_corr,dip_corr,qc_corr,sigma_az_sc,ill_conditioned\n",
    );
    let pass = |p: bool| if p { "pass" } else { "fail" };
    for s in &r.stations {
        let (b, c) = (&s.before, &s.after);
        let _ = writeln!(
            out,
            "{},{:.3},{},{},{},{:.1},{:.3},{},{:.3},{},{},{},{:.1},{:.3},{},{},{}",
            s.id,
            b.inc,
            opt(b.az),
            opt(b.az_true),
            opt(b.toolface),
            b.b_total,
            b.dip,
            pass(b.qc_pass),
            c.inc,
            opt(c.az),
            opt(c.az_true),
            opt(c.toolface),
            c.b_total,
            c.dip,
            pass(c.qc_pass),
            s.short_collar
                .map(|x| format!("{:.3}", x.sigma_az_deg))
                .unwrap_or_default(),
            s.short_collar
                .map(|x| x.ill_conditioned.to_string())
                .unwrap_or_default(),
        );
    }
    out
}
