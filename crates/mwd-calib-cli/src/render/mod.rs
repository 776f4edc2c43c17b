//! Rendering the library's data for people: the fit reports as terminal text (one
//! renderer per kind of fit) and the before/after error plot as SVG; the
//! calibration certificate as HTML and PDF; the multi-station analysis as CSV; a probe's calibration trend.

pub mod certificate;
pub mod field_cal_text;
pub mod fit_one_text;
pub mod fit_plot;
pub mod fit_text;
pub mod fit_thermal_text;
pub mod fit_thermal_triad_text;
pub mod msa_text;
pub mod outcome;
pub mod trend;

use anyhow::{Context, Result};
use serde::Serialize;

/// Escapes text for HTML and SVG content and attribute values.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// Pretty JSON with a final newline, as every `--json` prints it.
pub fn json_text(value: &impl Serialize) -> Result<String> {
    let mut j = serde_json::to_string_pretty(value).context("cannot format JSON")?;
    j.push('\n');
    Ok(j)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_the_five_characters() {
        assert_eq!(
            escape(r#"<script>"a"&'b'</script>"#),
            "&lt;script&gt;&quot;a&quot;&amp;&#39;b&#39;&lt;/script&gt;"
        );
    }
}
