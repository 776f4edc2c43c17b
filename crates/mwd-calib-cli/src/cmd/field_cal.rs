//! `mwd-calib field-cal`: fit a probe's corrections from shots at unknown
//! orientations (pointing directions and roll runs), report the shots before and
//! after, and write the same coefficient blob as `fit`.

use super::{json_text, positive_finite, reference_field};
use crate::atomic::{check_output, write_atomic, write_output};
use anyhow::{anyhow, bail, Result};
use clap::Args;
use mwd_calib::field_cal::{self, shots, FieldCal, FieldCalOptions, Reference, Stats};
use mwd_calib::fit::MOUNTING_MARK;
use mwd_calib::profile::Profile;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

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
    /// (README "Stand profiles").
    #[arg(long, value_name = "P.toml")]
    profile: Option<PathBuf>,
    /// Linearization polynomial order, 1…3.
    #[arg(long, default_value_t = 1)]
    order: usize,
    /// Accelerometer noise of one shot, g per axis (weights its residuals).
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    accel_sigma: f64,
    /// Magnetometer noise of one shot, nT per axis.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    mag_sigma: f64,
    /// Largest RMS pointing spread of a roll run after correction, degrees.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    max_spread: f64,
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

/// Where a reference value came from.
#[derive(Debug, Clone, Copy, Serialize)]
#[serde(rename_all = "lowercase")]
enum Source {
    Flag,
    File,
    None,
}

#[derive(Debug, Serialize)]
struct References {
    field_total_nt: Option<f64>,
    field_total_source: Source,
    dip_deg: Option<f64>,
    dip_source: Source,
}

#[derive(Debug, Serialize)]
struct Blob {
    path: String,
    bytes: usize,
    written: bool,
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    input: String,
    probe_id: &'a str,
    shots: usize,
    reference: References,
    fit: &'a FieldCal,
    blob: Blob,
}

fn source(flag: bool, file: bool) -> Source {
    match (flag, file) {
        (true, _) => Source::Flag,
        (false, true) => Source::File,
        (false, false) => Source::None,
    }
}

/// Runs `mwd-calib field-cal`.
pub fn run(a: &FieldCalArgs) -> Result<()> {
    reference_field(1.0, a.field_total, a.dip)?;
    positive_finite("accel-sigma", a.accel_sigma)?;
    positive_finite("mag-sigma", a.mag_sigma)?;
    positive_finite("max-spread", a.max_spread)?;
    if !(1..=3).contains(&a.order) {
        bail!("--order {} must be 1, 2 or 3", a.order);
    }
    if a.max_iters == 0 {
        bail!("--max-iters must be at least 1");
    }
    let fit_time = super::fit_time(a.fit_time.as_deref())?;
    let out = a
        .output
        .clone()
        .unwrap_or_else(|| a.input.with_extension("cal"));
    check_output(&out)?;
    let profile = match &a.profile {
        Some(p) => Profile::read(p)?,
        None => Profile::default(),
    };
    let file = shots::read(&a.input, &profile)?;
    let reference = Reference {
        b_total: a.field_total.or(file.reference.b_total),
        dip: a.dip.or(file.reference.dip),
    };
    let references = References {
        field_total_nt: reference.b_total,
        field_total_source: source(a.field_total.is_some(), file.reference.b_total.is_some()),
        dip_deg: reference.dip,
        dip_source: source(a.dip.is_some(), file.reference.dip.is_some()),
    };
    let options = FieldCalOptions {
        order: a.order,
        accel_sigma_g: a.accel_sigma,
        mag_sigma_nt: a.mag_sigma,
        max_iters: a.max_iters,
        max_spread_deg: a.max_spread,
        ..FieldCalOptions::default()
    };
    let fitted = field_cal::fit(&file.shots, &reference, &options)
        .map_err(|e| anyhow!("{}: {e}", a.input.display()))?;
    let probe_id = a
        .probe_id
        .clone()
        .or_else(|| file.probe.clone())
        .or_else(|| {
            a.input
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "probe".into());
    let cal = mwd_core::blob::Calibration::new(&probe_id, fit_time, fitted.model).map_err(|e| {
        let mounting: Vec<&str> = fitted
            .warnings
            .iter()
            .filter(|w| w.contains(MOUNTING_MARK))
            .map(String::as_str)
            .collect();
        if mounting.is_empty() {
            anyhow!("{}: cannot make the blob: {e}", a.input.display())
        } else {
            anyhow!(
                "{}: cannot make the blob: {e}; {}",
                a.input.display(),
                mounting.join("; ")
            )
        }
    })?;
    let bytes = cal
        .to_bytes()
        .map_err(|e| anyhow!("cannot make the blob: {e}"))?;
    let written = fitted.plausible() || a.force;
    let report = Report {
        input: a.input.display().to_string(),
        probe_id: &probe_id,
        shots: file.shots.len(),
        reference: references,
        fit: &fitted,
        blob: Blob {
            path: out.display().to_string(),
            bytes: bytes.len(),
            written,
        },
    };
    let text = if a.json {
        json_text(&report)?
    } else {
        text(&report)
    };
    write_output(None, text.as_bytes())?;
    if !written {
        bail!(
            "{}: the fit is not plausible: {}; {} not written (use --force to write it anyway)",
            a.input.display(),
            fitted.implausible.join("; "),
            out.display()
        );
    }
    write_atomic(&out, &bytes)?;
    eprintln!(
        "wrote {} ({} bytes, probe {probe_id})",
        out.display(),
        bytes.len()
    );
    Ok(())
}

fn source_word(s: Source) -> &'static str {
    match s {
        Source::Flag => "flag",
        Source::File => "file",
        Source::None => "none",
    }
}

fn row(s: &mut String, what: &str, scale: f64, digits: usize, before: &Stats, after: &Stats) {
    let _ = writeln!(
        s,
        "  {what:<9} {:>11.d$} {:>9.d$} {:>9.d$}    {:>11.d$} {:>9.d$} {:>9.d$}",
        before.mean * scale,
        before.std * scale,
        before.max_abs_dev * scale,
        after.mean * scale,
        after.std * scale,
        after.max_abs_dev * scale,
        d = digits
    );
}

/// The text report.
fn text(r: &Report<'_>) -> String {
    let f = r.fit;
    let mut s = String::new();
    let runs = f.runs.len();
    let in_runs: usize = f.runs.iter().map(|x| x.shots).sum();
    let _ = writeln!(
        s,
        "field calibration of {} ({} shots: {} independent, {in_runs} in {runs} roll run(s)), probe {}",
        r.input,
        r.shots,
        r.shots - in_runs,
        r.probe_id
    );
    let field = &f.field;
    let total = if field.b_total_estimated {
        format!(
            "Btotal {:.0} nT estimated (no reference: the magnetometer's nominal scale, mean axis \
             gain 1; give --field-total for Btotal QC)",
            field.b_total
        )
    } else {
        format!(
            "Btotal {:.1} nT ({})",
            field.b_total,
            source_word(r.reference.field_total_source)
        )
    };
    let dip = match field.dip_reference {
        Some(d) => format!(
            "dip {:.4}° ± {:.4}° fitted, reference {d:.3}° ({}), Δ {:+.4}°",
            field.dip,
            field.dip_sigma,
            source_word(r.reference.dip_source),
            field.dip - d
        ),
        None => format!(
            "dip {:.4}° ± {:.4}° fitted (no reference)",
            field.dip, field.dip_sigma
        ),
    };
    let _ = writeln!(s, "field: {total}; {dip}");
    let _ = writeln!(
        s,
        "fit: {} iterations, weighted RMS residual {:.3} ({} degrees of freedom), condition {:.1}",
        f.iterations, f.rms_weighted, f.degrees_of_freedom, f.condition
    );
    let _ = writeln!(
        s,
        "\npointing spread per roll run, degrees (RMS / max from the run's mean direction):"
    );
    let _ = writeln!(
        s,
        "  run          shots   roll    INC      AZ        before            after"
    );
    for q in &f.runs {
        let az = q
            .azimuth_deg
            .map_or_else(|| "   –  ".into(), |a| format!("{a:7.2}"));
        let _ = writeln!(
            s,
            "  {:<12} {:>5} {:>5.0}° {:>7.2} {az}   {:>7.3} / {:<7.3}  {:>7.4} / {:<7.4}",
            q.name,
            q.shots,
            q.roll_arc_deg,
            q.inclination_deg,
            q.before.rms_deg,
            q.before.max_deg,
            q.after.rms_deg,
            q.after.max_deg
        );
    }
    let _ = writeln!(
        s,
        "\nuniformity over all shots    before (raw as g, nT)                 after"
    );
    let _ = writeln!(
        s,
        "  {:<9} {:>11} {:>9} {:>9}    {:>11} {:>9} {:>9}",
        "", "mean", "std", "max|Δ|", "mean", "std", "max|Δ|"
    );
    row(
        &mut s,
        "|G| mg",
        1e3,
        3,
        &f.before.g_total,
        &f.after.g_total,
    );
    row(
        &mut s,
        "|B| nT",
        1.0,
        1,
        &f.before.b_total,
        &f.after.b_total,
    );
    row(&mut s, "dip °", 1.0, 4, &f.before.dip, &f.after.dip);
    let _ = writeln!(
        s,
        "  (max|Δ| from 1 g, Btotal {:.0} nT and the fitted dip)",
        field.b_total
    );
    let _ = writeln!(s, "\nparameters (σ from the Jacobian):");
    for e in &f.parameters {
        let _ = writeln!(
            s,
            "  {:<28} {:>16.6} {:<13} ± {:.3e}",
            e.name.to_string(),
            e.value,
            e.name.unit(),
            e.sigma
        );
    }
    let _ = writeln!(
        s,
        "  (accelerometer alpha_deg is 0 by definition: a shot set cannot see the toolface zero)"
    );
    if f.anomalous.is_empty() {
        let _ = writeln!(s, "\nanomalous shots: none");
    } else {
        let _ = writeln!(s, "\nanomalous shots:");
        for x in &f.anomalous {
            let line = x.line.map(|l| format!(" (line {l})")).unwrap_or_default();
            let _ = writeln!(s, "  {}{line}: {}", x.shot, x.reasons.join("; "));
        }
    }
    for w in &f.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    if f.plausible() {
        let _ = writeln!(s, "\nverdict: plausible");
    } else {
        let _ = writeln!(s, "\nverdict: NOT plausible: {}", f.implausible.join("; "));
    }
    s
}
