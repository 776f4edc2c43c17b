//! `mwd-calib inspect`: the contents of a coefficient blob, as text or JSON.

use super::json_text;
use crate::atomic::write_output;
use crate::calfile::{format_time, CalibrationDoc, LoadedBlob};
use anyhow::Result;
use clap::Args;
use mwd_core::TriadModel;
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

/// Runs `mwd-calib inspect`.
pub fn run(a: &InspectArgs) -> Result<()> {
    let (path, json) = (a.blob.as_path(), a.json);
    let blob = LoadedBlob::read(path)?;
    let cal = &blob.calibration;
    let doc = CalibrationDoc::from_calibration(cal, Some(&blob.bytes));
    let text = if json {
        json_text(&doc)?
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
