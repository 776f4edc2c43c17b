//! `mwd-calib records`: the fleet's calibration records in one SQLite file
//! (`mwd_calib::records`). `add` ([`crate::records::add`]) takes a JSON certificate only after it validates
//! against `docs/certificate.schema.json`, its derived numbers agree with its own
//! data (`certificate::check`) and, with `--blob`, the blob is the one it names;
//! `list`, `show`, `verify` and `trend` read the file without writing it; `list`
//! and `show` flag a record whose stored certificate, blob or columns no longer
//! match its digests, `verify` checks every record.

use super::json_text;
use crate::atomic::{write_atomic, write_output};
use crate::files::Files;
use crate::render::trend;
use anyhow::{anyhow, bail, Result};
use clap::{Args, Subcommand};
use mwd_calib::records::Records;
use std::path::{Path, PathBuf};

/// Default jump threshold, in σ of the difference: with 24 coefficients (order 1;
/// 42 at order 3), 4σ (two-sided 6.3e-5 each) flags a healthy probe once in about
/// 650 (380) recalibrations, where 3σ would once in 15 (9).
pub const DEFAULT_K_SIGMA: f64 = 4.0;

/// `mwd-calib records` arguments.
#[derive(Debug, Args)]
pub struct RecordsArgs {
    /// The records file (SQLite). Default: `$MWD_RECORDS_DB`, else
    /// `$XDG_DATA_HOME/mwd/records.sqlite`, else `~/.local/share/mwd/records.sqlite`.
    #[arg(long, global = true, env = "MWD_RECORDS_DB")]
    db: Option<PathBuf>,
    #[command(subcommand)]
    command: RecordsCommand,
}

/// The records subcommands.
#[derive(Debug, Subcommand)]
pub enum RecordsCommand {
    /// Record a JSON certificate (`fit --certificate-json`); the same one twice is
    /// recorded once, a different one for the same blob is refused.
    Add {
        /// The JSON certificate.
        certificate: PathBuf,
        /// The blob the certificate was made with: its SHA-256 and coefficients must
        /// be the certificate's; its bytes are then kept in the record.
        #[arg(long)]
        blob: Option<PathBuf>,
        /// A shop's public key (SPKI PEM; repeatable): the certificate must be
        /// signed by one of them (`fit --sign`), else it is refused.
        #[arg(long, value_name = "P")]
        trusted_key: Vec<PathBuf>,
    },
    /// List the recorded calibrations, oldest fit first.
    List {
        /// Only this probe's.
        #[arg(long)]
        probe: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print one record's certificate JSON (as it was added).
    Show {
        /// The record's number (`records list`).
        id: i64,
        /// Write it to this file instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Check every record against its digests and its own columns (bit rot, hand
    /// edits); exits non-zero naming the damaged records.
    Verify {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Draw one probe's coefficients and ISCWSA terms over its calibrations (SVG or
    /// HTML by the extension), flagging a jump beyond kσ between calibrations at
    /// the same temperature. Exits 3 when it finds a jump (the picture is written),
    /// 1 on an error (a damaged record of the probe among them).
    Trend {
        /// The probe.
        #[arg(long)]
        probe: String,
        /// The picture: `.svg` or `.html`.
        #[arg(short, long)]
        output: PathBuf,
        /// Flag a change between successive calibrations beyond this many σ of the
        /// difference, `√(σ₁² + σ₂²)`.
        #[arg(long, default_value_t = DEFAULT_K_SIGMA)]
        k_sigma: f64,
        /// Print the trend (series and jumps) as JSON on standard output.
        #[arg(long)]
        json: bool,
    },
}

/// Exit status of `records trend` when it found jumps (the trend is written).
pub const JUMPS_FOUND_EXIT: u8 = 3;

/// `records trend` found jumps: not an error of the run, an outcome scripts test.
#[derive(Debug, thiserror::Error)]
#[error("{count} jump(s) beyond {k}σ found (exit status 3)")]
pub struct JumpsFound {
    /// How many.
    pub count: usize,
    /// The threshold.
    pub k: f64,
}

/// The records file by flag, environment or the documented default.
fn db_path(flag: Option<&Path>) -> Result<PathBuf> {
    if let Some(p) = flag {
        return Ok(p.to_path_buf());
    }
    let base = match std::env::var_os("XDG_DATA_HOME").filter(|v| !v.is_empty()) {
        Some(d) => PathBuf::from(d),
        None => std::env::var_os("HOME")
            .filter(|v| !v.is_empty())
            .map(|h| PathBuf::from(h).join(".local/share"))
            .ok_or_else(|| anyhow!("no records file: give --db FILE (HOME is not set)"))?,
    };
    Ok(base.join("mwd").join("records.sqlite"))
}

fn list(db: &Path, probe: Option<&str>, json: bool) -> Result<()> {
    Files::new().database("--db", db).check()?;
    let r = Records::open_read_only(db)?;
    let rows = r.list(probe)?;
    let text = if json {
        json_text(&rows)?
    } else {
        let mut s = format!(
            "{:>5}  {:<20}  {:<20}  {:<10}  {:<12}  {:<7}  blob SHA-256\n",
            "#", "probe", "fit time", "stand", "operator", "verdict"
        );
        for c in &rows {
            s += &format!(
                "{:>5}  {:<20}  {:<20}  {:<10}  {:<12}  {:<7}  {}{}\n",
                c.id,
                c.probe_id,
                c.fit_time,
                c.stand_id.as_deref().unwrap_or("—"),
                c.operator.as_deref().unwrap_or("—"),
                if c.pass { "PASS" } else { "FAIL" },
                c.blob_sha256.get(..16).unwrap_or(&c.blob_sha256),
                if c.blob_kept { " (blob kept)" } else { "" }
            );
            if let Some(why) = &c.damaged {
                s += &format!("{:>5}  DAMAGED: {why}\n", "");
            }
        }
        s += &format!("{} calibrations\n", rows.len());
        let damaged: Vec<String> = rows
            .iter()
            .filter(|c| c.damaged.is_some())
            .map(|c| format!("#{}", c.id))
            .collect();
        if !damaged.is_empty() {
            s += &format!(
                "DAMAGED records: {} (`records verify` checks the whole file)\n",
                damaged.join(", ")
            );
        }
        s
    };
    write_output(None, text.as_bytes())
}

fn verify(db: &Path, json: bool) -> Result<()> {
    Files::new().database("--db", db).check()?;
    let r = Records::open_read_only(db)?;
    let (count, damaged) = r.verify()?;
    if json {
        let rows: Vec<serde_json::Value> = damaged
            .iter()
            .map(|(id, why)| serde_json::json!({ "id": id, "damaged": why }))
            .collect();
        write_output(
            None,
            json_text(&serde_json::json!({ "records": count, "damaged": rows }))?.as_bytes(),
        )?;
    } else {
        let mut s = String::new();
        for (id, why) in &damaged {
            s += &format!("#{id}: DAMAGED: {why}\n");
        }
        s += &format!("{count} records checked, {} damaged\n", damaged.len());
        write_output(None, s.as_bytes())?;
    }
    if !damaged.is_empty() {
        let ids: Vec<String> = damaged
            .iter()
            .map(|(id, why)| format!("#{id} ({why})"))
            .collect();
        bail!(
            "{}: {} damaged record(s): {}; restore them from a backup or the certificates",
            db.display(),
            damaged.len(),
            ids.join(", ")
        );
    }
    Ok(())
}

fn trend_cmd(db: &Path, probe: &str, output: &Path, k: f64, json: bool) -> Result<()> {
    if !(k.is_finite() && k > 0.0) {
        bail!("--k-sigma must be a positive finite number, got {k}");
    }
    Files::new()
        .database("--db", db)
        .output("--output", output)
        .check()?;
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let html = match ext.as_deref() {
        Some("svg") => false,
        Some("html" | "htm") => true,
        _ => bail!(
            "{}: the trend is written as .svg or .html (by the extension)",
            output.display()
        ),
    };
    let r = Records::open_read_only(db)?;
    let mut t = r.trend(probe)?;
    if t.calibrations.is_empty() {
        bail!(
            "{}: no calibrations of probe {probe} are recorded",
            db.display()
        );
    }
    t.flag_jumps(k);
    let body = if html {
        trend::html(&t, k)?
    } else {
        trend::svg(&t, k)?
    };
    write_atomic(output, body.as_bytes())?;
    for j in &t.jumps {
        let when = |i: usize| t.calibrations.get(i).map_or("?", |c| c.fit_time.as_str());
        eprintln!(
            "JUMP {}: {:+.4e} ({:+.1}σ) between {} and {}",
            j.parameter,
            j.change,
            j.sigmas,
            when(j.from),
            when(j.to)
        );
    }
    if let Some(note) = &t.note {
        eprintln!("note: {note}");
    }
    eprintln!(
        "wrote trend {} ({} calibrations, {} parameters, {} jumps beyond {k}σ)",
        output.display(),
        t.calibrations.len(),
        t.series.len(),
        t.jumps.len()
    );
    if json {
        write_output(None, json_text(&t)?.as_bytes())?;
    }
    if !t.jumps.is_empty() {
        return Err(JumpsFound {
            count: t.jumps.len(),
            k,
        }
        .into());
    }
    Ok(())
}

/// Runs `mwd-calib records`.
pub fn run(a: &RecordsArgs) -> Result<()> {
    let db = db_path(a.db.as_deref())?;
    match &a.command {
        RecordsCommand::Add {
            certificate,
            blob,
            trusted_key,
        } => {
            Files::new()
                .input("the certificate", certificate)
                .input_opt("--blob", blob.as_deref())
                .inputs("--trusted-key", trusted_key)
                .database("--db", &db)
                .check()?;
            let trusted = crate::signing::read_public_keys(trusted_key)?;
            // Only the default location's folder is made; a given path's must exist.
            crate::records::add(&db, certificate, blob.as_deref(), &trusted, a.db.is_none())
        }
        RecordsCommand::List { probe, json } => list(&db, probe.as_deref(), *json),
        RecordsCommand::Show { id, output } => {
            Files::new()
                .database("--db", &db)
                .output_opt("--output", output.as_deref())
                .check()?;
            let r = Records::open_read_only(&db)?;
            if let Some(why) = r.damage(*id)?.filter(|_| r.exists(*id)) {
                bail!("{}: record #{id} is DAMAGED: {why}", db.display());
            }
            let text = r
                .certificate_json(*id)?
                .ok_or_else(|| anyhow!("{}: no record #{id}", db.display()))?;
            if let Some(o) = output {
                write_atomic(o, text.as_bytes())
            } else {
                write_output(None, text.as_bytes())
            }
        }
        RecordsCommand::Verify { json } => verify(&db, *json),
        RecordsCommand::Trend {
            probe,
            output,
            k_sigma,
            json,
        } => trend_cmd(&db, probe, output, *k_sigma, *json),
    }
}
