//! `mwd-calib certificate`: the HTML or PDF certificate from a saved JSON
//! certificate (`fit --certificate-json`). Every number in either comes from the
//! JSON.

use crate::atomic::write_atomic;
use crate::files::Files;
use crate::input::{read_bounded, InputError, Location};
use crate::render::certificate::{render, Format, Seal};
use anyhow::{bail, Result};
use clap::Args;
use mwd_calib::certificate::{Certificate, CERTIFICATE_VERSION, OLDEST_READABLE_VERSION};
use std::path::{Path, PathBuf};

/// A JSON certificate is at most this long (24 positions take about 20 KiB, a
/// thermal fit's 4 × 24 about 120 KiB).
pub const MAX_CERTIFICATE_BYTES: u64 = 4 * 1024 * 1024;

/// `mwd-calib certificate` arguments.
#[derive(Debug, Args)]
pub struct CertificateArgs {
    /// The JSON certificate (as `fit --certificate-json` writes it).
    json: PathBuf,
    /// The certificate to write: HTML, or PDF (A4) when it ends in `.pdf`.
    #[arg(short, long)]
    output: PathBuf,
    /// The output format, when not by the extension.
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// A shop's public key (SPKI PEM; repeatable) to check the certificate's
    /// signature against. A certificate not signed by one of them is rendered
    /// marked UNSIGNED on every page.
    #[arg(long, value_name = "P")]
    trusted_key: Vec<PathBuf>,
}

/// Reads and checks a JSON certificate (bounded; its version must be known).
pub fn read(path: &Path) -> Result<Certificate> {
    read_text(path).map(|(c, _)| c)
}

/// [`read`], also giving the text as read (one read: what is parsed is what is
/// kept).
pub fn read_text(path: &Path) -> Result<(Certificate, String)> {
    let bytes = read_bounded(path, MAX_CERTIFICATE_BYTES)?;
    let text = String::from_utf8(bytes)
        .map_err(|_| InputError::new(Location::file(path), "not valid UTF-8 text"))?;
    // The version first, so a newer certificate gets a plain message.
    let version = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.get("version").and_then(serde_json::Value::as_u64));
    let known = u64::from(OLDEST_READABLE_VERSION)..=u64::from(CERTIFICATE_VERSION);
    if let Some(v) = version.filter(|v| !known.contains(v)) {
        bail!(
            "{}: certificate version {v}, this mwd-calib reads versions {OLDEST_READABLE_VERSION}…{CERTIFICATE_VERSION}",
            path.display()
        );
    }
    let c = serde_json::from_str(&text).map_err(|e| {
        let mut loc = Location::line(path, e.line() as u64);
        loc.column = Some(crate::input::Column::Number(e.column() as u64));
        let text = e.to_string();
        let message = text
            .rsplit_once(" at line ")
            .map_or(text.as_str(), |(m, _)| m);
        anyhow::Error::from(InputError::new(
            loc,
            format!("not a certificate: {message}"),
        ))
    })?;
    Ok((c, text))
}

/// Runs `mwd-calib certificate`.
pub fn run(a: &CertificateArgs) -> Result<()> {
    Files::new()
        .input("the JSON certificate", &a.json)
        .inputs("--trusted-key", &a.trusted_key)
        .output("--output", &a.output)
        .check()?;
    let trusted = crate::signing::read_public_keys(&a.trusted_key)?;
    // What is rendered passes the checks `records add` makes (schema, its own
    // consistency): a hand-edited number that breaks them is refused; one that
    // keeps them breaks the signature, and the pages say UNSIGNED.
    let (c, _) = crate::records::read_checked(&a.json)?;
    let seal = crate::records::seal(&c, &trusted);
    if let Seal::Unsigned(why) = &seal {
        eprintln!(
            "mwd-calib: warning: {}: UNSIGNED: {why}; every page says so",
            a.json.display()
        );
    }
    let bytes = render(&c, Format::of(a.format, &a.output)?, &seal)?;
    write_atomic(&a.output, &bytes)?;
    eprintln!("wrote certificate {}", a.output.display());
    Ok(())
}
