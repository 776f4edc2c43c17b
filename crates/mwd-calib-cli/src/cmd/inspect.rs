//! `mwd-calib inspect`: the contents of a coefficient blob, as text or JSON.

use super::json_text;
use crate::atomic::write_output;
use crate::calfile::{format_time, CalibrationDoc, LoadedBlob};
use crate::signing::{self, Trust};
use anyhow::{bail, Result};
use clap::Args;
use mwd_core::blob::v2;
use mwd_core::{ThermalTriadModel, TriadModel};
use std::fmt::Write as _;
use std::path::PathBuf;

/// `mwd-calib inspect` arguments.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The blob (*.cal).
    blob: PathBuf,
    /// Print JSON (the form `pack` reads) instead of text.
    #[arg(long)]
    json: bool,
    /// Check the signature against this public key (SPKI PEM); repeat for several.
    /// A signature that names one of them and does not verify is an error.
    #[arg(long = "key-pub", value_name = "P")]
    key_pub: Vec<PathBuf>,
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

fn thermal_triad_text(out: &mut String, name: &str, t: &ThermalTriadModel<f64>) {
    let deg = v2::degrees(t);
    let groups: Vec<String> = v2::GROUPS
        .iter()
        .zip(deg)
        .map(|((g, _), d)| format!("{g} {d}"))
        .collect();
    let _ = writeln!(out, "{name}: drift degrees {}", groups.join(", "));
    let fs = t.axes.map(|a| a.full_scale);
    let _ = writeln!(
        out,
        "  full scale x {}  y {}  z {} (constant)",
        fs[0], fs[1], fs[2]
    );
    let _ = writeln!(
        out,
        "  {:<6}  {:>15}  {:>15}  {:>15}  {:>15}",
        "", "τ⁰", "τ¹", "τ²", "τ³"
    );
    for (pname, d) in v2::PARAMS.iter().zip(v2::params(t)) {
        let unit = if pname.starts_with("alpha")
            || pname.starts_with("beta")
            || pname.starts_with("gamma")
        {
            " (°)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "  {:<6}  {:>+15.8e}  {:>+15.8e}  {:>+15.8e}  {:>+15.8e}{unit}",
            pname, d[0], d[1], d[2], d[3]
        );
    }
}

/// Runs `mwd-calib inspect`.
pub fn run(a: &InspectArgs) -> Result<()> {
    let (path, json) = (a.blob.as_path(), a.json);
    // The JSON says who signed (`blob.signed_by`); with --key-pub a failed check is
    // an error in either form.
    let trusted = signing::read_public_keys(&a.key_pub)?;
    let blob = LoadedBlob::read(path)?;
    let cal = &blob.calibration;
    let doc = CalibrationDoc::from_calibration(cal, Some(&blob.bytes));
    let report = signing::check(&blob.bytes, &trusted)?;
    let signature_line = match &report.trust {
        Trust::Unsigned => "unsigned".to_string(),
        Trust::UnknownKey { key_id } if trusted.is_empty() => format!(
            "signed by key {}, not checked (give --key-pub P)",
            mwd_calib::digest::hex(key_id)
        ),
        Trust::UnknownKey { key_id } => format!(
            "signed by key {}, which is none of the given keys: not verified",
            mwd_calib::digest::hex(key_id)
        ),
        Trust::Verified { key_id, key_file } => format!(
            "signed by key {}, verified against {}",
            mwd_calib::digest::hex(key_id),
            key_file.display()
        ),
        Trust::Invalid { key_id, key_file } => bail!(
            "{}: the signature by key {} does NOT verify against {}: the blob or its signature was changed",
            path.display(),
            mwd_calib::digest::hex(key_id),
            key_file.display()
        ),
    };
    let text = if json {
        json_text(&doc)?
    } else {
        let mut out = String::new();
        let facts = doc.blob.as_ref();
        let _ = writeln!(
            out,
            "{}: calibration blob, format version {}, {} bytes, CRC-32 {} (verified)",
            path.display(),
            facts.map_or(mwd_core::blob::FORMAT_VERSION, |f| f.format_version),
            blob.bytes.len(),
            facts.map(|f| f.crc32.as_str()).unwrap_or("")
        );
        let _ = writeln!(out, "digest     {}", report.digest);
        let _ = writeln!(out, "signature  {signature_line}");
        // Escaped: an id's control characters must not reach the terminal.
        let _ = writeln!(out, "probe id   {}", cal.probe_id.escape_debug());
        let _ = writeln!(out, "fit time   {}", format_time(cal.fit_time));
        let _ = writeln!(out, "sensors    {}", cal.model.sensors());
        let name = |s: mwd_core::Sensor| match s {
            mwd_core::Sensor::Accelerometer => "accelerometer (g)",
            mwd_core::Sensor::Magnetometer => "magnetometer (nT)",
        };
        match (cal.model.constant_triads(), cal.model.range()) {
            (Some(triads), _) => {
                let _ = writeln!(out, "model      single temperature");
                for (s, t) in triads.iter() {
                    triad_text(&mut out, name(s), t);
                }
            }
            (None, Some(r)) => {
                let _ = writeln!(
                    out,
                    "model      temperature-compensated over {:.3}…{:.3} °C: each parameter p(τ) = Σ a_k τ^k, τ = (T − {:.4}) / {:.4}; outside the range clamped (temp-range)",
                    r.min(),
                    r.max(),
                    r.mid(),
                    r.half()
                );
                for (s, t) in cal.model.triads().iter() {
                    thermal_triad_text(&mut out, name(s), t);
                }
            }
            // Every model is either constant or has a range.
            (None, None) => {}
        }
        out
    };
    write_output(None, text.as_bytes())
}
