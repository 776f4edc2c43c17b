//! The calibration certificate rendered for people, in the format its file is
//! named for: one self-contained HTML file, or an A4 PDF.

pub mod cells;
pub mod html;
pub mod pdf;
pub mod svg;

use anyhow::{bail, Result};
use clap::ValueEnum;
use mwd_calib::certificate::Certificate;
use std::path::Path;

/// A rendered certificate's format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// One self-contained HTML file.
    Html,
    /// An A4 PDF, made natively (no browser).
    Pdf,
}

impl Format {
    /// By the flag, else by the extension (`.pdf`; anything else is HTML).
    pub fn of(flag: Option<Format>, path: &Path) -> Result<Format> {
        if let Some(f) = flag {
            return Ok(f);
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("pdf") => Ok(Format::Pdf),
            Some("html" | "htm") => Ok(Format::Html),
            _ => bail!(
                "{}: name the certificate .html or .pdf, or give --format html|pdf",
                path.display()
            ),
        }
    }
}

/// What a rendered certificate says of its signature, on every page.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Seal {
    /// Signed by the shop's key, and the signature verifies: the key id and what
    /// it was checked against.
    Signed(String),
    /// Not verified (unsigned, an unknown key, an edit after signing): why.
    Unsigned(String),
}

impl Seal {
    /// The line every page carries.
    pub fn line(&self) -> String {
        match self {
            Seal::Signed(by) => format!("Signed: {by}"),
            Seal::Unsigned(why) => {
                format!("UNSIGNED — {why}")
            }
        }
    }
}

/// The certificate rendered in `format`, every page marked with `seal`.
pub fn render(c: &Certificate, format: Format, seal: &Seal) -> Result<Vec<u8>> {
    Ok(match format {
        Format::Html => html::html(c, seal).into_bytes(),
        Format::Pdf => {
            check_text_lengths(c)?;
            pdf::pdf(c, seal)?
        }
    })
}

/// Longest text field a PDF certificate lays out, characters. The PDF's line
/// breaking is not linear in a field's length (60 000 characters took 55 s), and no
/// probe id, operator or file name comes near this.
pub const MAX_PDF_TEXT_CHARS: usize = 1_000;

/// Refuses a certificate with a text field longer than [`MAX_PDF_TEXT_CHARS`],
/// naming the field.
fn check_text_lengths(c: &Certificate) -> Result<()> {
    fn walk(v: &serde_json::Value, path: &mut String) -> Option<(String, usize)> {
        match v {
            serde_json::Value::String(s) => {
                let n = s.chars().count();
                (n > MAX_PDF_TEXT_CHARS).then(|| (path.clone(), n))
            }
            serde_json::Value::Array(a) => a.iter().enumerate().find_map(|(i, x)| {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                let r = walk(x, path);
                path.truncate(len);
                r
            }),
            serde_json::Value::Object(o) => o.iter().find_map(|(k, x)| {
                let len = path.len();
                path.push('.');
                path.push_str(k);
                let r = walk(x, path);
                path.truncate(len);
                r
            }),
            _ => None,
        }
    }
    let v = serde_json::to_value(c)?;
    if let Some((field, n)) = walk(&v, &mut String::new()) {
        bail!(
            "certificate field {} is {n} characters long; a PDF certificate lays out text fields of at most {MAX_PDF_TEXT_CHARS}",
            field.trim_start_matches('.')
        );
    }
    Ok(())
}
