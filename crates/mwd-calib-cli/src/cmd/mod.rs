//! One module per subcommand: its clap arguments and what it does. `crate::cli`
//! holds the top-level parser and hands each subcommand to its module here.

pub mod filter;
pub mod fit;
pub mod fit_thermal;
pub mod inspect;
pub mod pack;
pub mod probe;
pub mod simulate;
pub mod survey;

use anyhow::{bail, Context, Result};
use serde::Serialize;

/// Checks that a numeric flag is positive and finite.
pub(crate) fn positive_finite(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        bail!("--{name} must be a positive finite number, got {v}")
    }
}

/// Checks that a numeric flag is finite.
pub(crate) fn finite(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        bail!("--{name} must be a finite number, got {v}")
    }
}

/// Pretty JSON with a final newline, as every `--json` prints it.
pub(crate) fn json_text(value: &impl Serialize) -> Result<String> {
    let mut j = serde_json::to_string_pretty(value).context("cannot format JSON")?;
    j.push('\n');
    Ok(j)
}

/// A stand design by name (`standard-24`, `table1`) or from a CSV file.
pub(crate) fn design(name: &str) -> Result<Vec<mwd_calib::simulate::DesignedPosition>> {
    let path = std::path::Path::new(name);
    Ok(if path.is_file() {
        mwd_calib::simulate::design_file(path)?
    } else {
        mwd_calib::simulate::named_design(name)?
    })
}
