//! `mwd-calib pack`: a coefficient blob from its JSON form (as `inspect --json`
//! prints it).

use crate::atomic::write_atomic;
use crate::calfile::CalibrationDoc;
use crate::files::Files;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `mwd-calib pack` arguments.
#[derive(Debug, Args)]
pub struct PackArgs {
    /// The JSON calibration.
    json: PathBuf,
    /// The blob to write.
    #[arg(short, long)]
    output: PathBuf,
}

/// Runs `mwd-calib pack`.
pub fn run(a: &PackArgs) -> Result<()> {
    let (json, output) = (a.json.as_path(), a.output.as_path());
    Files::new()
        .input("the JSON", json)
        .output("--output", output)
        .check()?;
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
