//! Coefficient blobs on disk, and their JSON form: what `inspect --json` prints and
//! `pack` reads, so a calibration can be reviewed, versioned as text, or entered by
//! hand from a vendor's sheet.

use crate::input::{InputError, Location};
use anyhow::Result;
use mwd_core::blob::{self, Calibration};
use mwd_core::{ProbeCorrection, TriadModel};
use serde::{Deserialize, Serialize};
use std::path::Path;
use time::format_description::well_known::Rfc3339;
use time::OffsetDateTime;

/// Largest calibration JSON `pack` reads, bytes (`inspect --json` prints ~2 KB).
pub const MAX_JSON_BYTES: u64 = 64 * 1024;

/// A calibration as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationDoc {
    /// The probe's id.
    pub probe_id: String,
    /// Fit time, RFC 3339 (UTC).
    pub fit_time: String,
    /// The accelerometer triad (output in g).
    pub accelerometer: TriadModel<f64>,
    /// The magnetometer triad (output in nT).
    pub magnetometer: TriadModel<f64>,
    /// Facts about the blob it came from (ignored by `pack`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blob: Option<BlobFacts>,
}

/// Facts about an encoded blob.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlobFacts {
    /// Format version.
    pub format_version: u16,
    /// Size, bytes.
    pub size: usize,
    /// The stored CRC-32, as `0x…`.
    pub crc32: String,
}

/// Formats Unix seconds as RFC 3339.
pub fn format_time(unix: u64) -> String {
    i64::try_from(unix)
        .ok()
        .and_then(|t| OffsetDateTime::from_unix_timestamp(t).ok())
        .and_then(|t| t.format(&Rfc3339).ok())
        .unwrap_or_else(|| format!("@{unix}"))
}

impl CalibrationDoc {
    /// The JSON form of a decoded blob.
    pub fn from_calibration(cal: &Calibration, bytes: Option<&[u8]>) -> Self {
        let blob = bytes.map(|b| BlobFacts {
            format_version: blob::FORMAT_VERSION,
            size: b.len(),
            crc32: b
                .last_chunk::<4>()
                .map(|c| format!("{:#010x}", u32::from_le_bytes(*c)))
                .unwrap_or_default(),
        });
        Self {
            probe_id: cal.probe_id.to_string(),
            fit_time: format_time(cal.fit_time),
            accelerometer: cal.model.accelerometer,
            magnetometer: cal.model.magnetometer,
            blob,
        }
    }

    /// The calibration this document describes, checked.
    pub fn to_calibration(&self, path: &Path) -> Result<Calibration, InputError> {
        let at = |m: String| InputError::new(Location::file(path), m);
        let t = OffsetDateTime::parse(&self.fit_time, &Rfc3339).map_err(|e| {
            at(format!(
                "fit_time '{}' is not an RFC 3339 time: {e}",
                self.fit_time
            ))
        })?;
        let secs = u64::try_from(t.unix_timestamp())
            .map_err(|_| at(format!("fit_time '{}' is before 1970", self.fit_time)))?;
        let model = mwd_core::ProbeModel {
            accelerometer: self.accelerometer,
            magnetometer: self.magnetometer,
        };
        Calibration::new(&self.probe_id, secs, model).map_err(|e| at(e.to_string()))
    }

    /// Reads a JSON document; syntax and schema errors name the line and column.
    pub fn read(path: &Path) -> Result<Self, InputError> {
        let bytes = crate::input::read_bounded(path, MAX_JSON_BYTES)?;
        let text = String::from_utf8(bytes)
            .map_err(|_| InputError::new(Location::file(path), "not valid UTF-8 text"))?;
        serde_json::from_str(&text).map_err(|e| {
            let mut loc = Location::line(path, e.line() as u64);
            loc.column = Some(crate::input::Column::Number(e.column() as u64));
            let text = e.to_string();
            // serde_json appends " at line L column C"; the location already says it.
            let message = text
                .rsplit_once(" at line ")
                .map_or(text.as_str(), |(m, _)| m);
            InputError::new(loc, message)
        })
    }
}

/// A blob read from disk and verified.
#[derive(Debug, Clone)]
pub struct LoadedBlob {
    /// The decoded calibration.
    pub calibration: Calibration,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

impl LoadedBlob {
    /// Reads and verifies `path`.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = crate::input::read_bounded(path, blob::MAX_BLOB_LEN as u64)?;
        let calibration = Calibration::decode(&bytes)
            .map_err(|e| InputError::new(Location::file(path), e.to_string()))?;
        Ok(Self { calibration, bytes })
    }

    /// The correction, ready to run in `f64`.
    pub fn correction(&self) -> ProbeCorrection<f64> {
        ProbeCorrection::new(&self.calibration.model)
    }
}
