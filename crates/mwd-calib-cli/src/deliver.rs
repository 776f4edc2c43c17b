//! What a calibration run leaves behind, in one order for every fit: the report on
//! standard output (and the error plot), the certificate files, the record, and
//! then the blob, only when the verdict passes or the run is forced. Each file is
//! written atomically; a refused blob is named in the error.

use crate::atomic::{write_atomic, write_output};
use crate::render::{self, certificate::Format, certificate::Seal};
use anyhow::{bail, Result};
use mwd_calib::certificate::Certificate;
use mwd_calib::records::{Added, Records};
use mwd_calib::run::{Outcome, Report, Verdict};
use std::path::Path;

/// Where a run's outputs go.
#[derive(Debug, Clone, Copy)]
pub struct Deliveries<'a> {
    /// The blob.
    pub blob: &'a Path,
    /// Print the report as JSON.
    pub json: bool,
    /// The before/after error plot (SVG; a plain fit's).
    pub plot: Option<&'a Path>,
    /// The certificate as JSON.
    pub certificate_json: Option<&'a Path>,
    /// The certificate as HTML or PDF.
    pub certificate: Option<&'a Path>,
    /// The records file the certificate is added to.
    pub record: Option<&'a Path>,
}

impl<'a> Deliveries<'a> {
    /// The blob and the report, nothing else.
    pub fn blob(blob: &'a Path, json: bool) -> Self {
        Self {
            blob,
            json,
            plot: None,
            certificate_json: None,
            certificate: None,
            record: None,
        }
    }
}

/// Writes what `o` holds where `d` says, in the order of the module docs.
pub fn deliver(o: &Outcome, d: &Deliveries<'_>) -> Result<()> {
    write_output(None, render::outcome::report(o, d.json)?.as_bytes())?;
    if let (Some(path), Report::Plain(r)) = (d.plot, &o.report) {
        write_atomic(path, render::fit_plot::svg(r)?.as_bytes())?;
        eprintln!("wrote plot {}", path.display());
    }
    if let Some(cert) = &o.certificate {
        let text = render::json_text(cert)?;
        if let Some(path) = d.certificate_json {
            write_atomic(path, text.as_bytes())?;
            eprintln!("wrote certificate {}", path.display());
        }
        if let Some(path) = d.certificate {
            let format = Format::of(None, path)?;
            // Signed in this run with the key the blob was signed with, or not at all.
            let seal = match &cert.signature {
                Some(s) => Seal::Signed(format!("by the shop key {} (this fit)", s.key_id)),
                None => crate::records::seal(cert, &[]),
            };
            write_atomic(path, &render::certificate::render(cert, format, &seal)?)?;
            eprintln!("wrote certificate {}", path.display());
        }
        if let Some(db) = d.record {
            let kept = o.blob_written.then_some(o.blob.as_slice());
            record(db, cert, &text, kept)?;
        }
    }
    if let Verdict::Fail(why) = &o.verdict {
        if !o.blob_written {
            bail!(
                "{why}; {} not written (use --force to write it anyway)",
                d.blob.display()
            );
        }
    }
    write_atomic(d.blob, &o.blob)?;
    eprintln!("{}", render::outcome::wrote(o, d.blob));
    Ok(())
}

/// Adds a certificate (its JSON `text`, the blob's bytes when verified) to the
/// records file `db` ([`Records::record`]) and says what was done.
pub fn record(db: &Path, c: &Certificate, text: &str, blob: Option<&[u8]>) -> Result<()> {
    match Records::record(db, c, text, blob)? {
        Added::New(id) => eprintln!(
            "recorded #{id}: probe {}, fit {}, {} ({})",
            c.identity.probe_id,
            c.identity.fit_time,
            if c.verdict.pass { "PASS" } else { "FAIL" },
            db.display()
        ),
        Added::AlreadyRecorded(id) => eprintln!(
            "already recorded as #{id} ({}): nothing changed",
            db.display()
        ),
    }
    Ok(())
}
