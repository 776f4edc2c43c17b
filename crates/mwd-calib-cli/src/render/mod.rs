//! Rendering the library's data for people: the fit reports as terminal text (one
//! renderer per kind of fit) and the before/after error plot as SVG; the
//! calibration certificate as HTML and PDF; a probe's calibration trend.

pub mod certificate;
pub mod certificate_html;
pub mod certificate_pdf;
pub mod certificate_thermal;
pub mod field_cal_text;
pub mod fit_one_text;
pub mod fit_plot;
pub mod fit_text;
pub mod fit_thermal_text;
pub mod outcome;
pub mod trend;

use anyhow::{Context, Result};
use serde::Serialize;

/// Pretty JSON with a final newline, as every `--json` prints it.
pub fn json_text(value: &impl Serialize) -> Result<String> {
    let mut j = serde_json::to_string_pretty(value).context("cannot format JSON")?;
    j.push('\n');
    Ok(j)
}
