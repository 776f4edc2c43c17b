//! Coefficient blobs on disk, and their JSON form: what `inspect --json` prints and
//! `pack` reads, so a calibration can be reviewed, versioned as text, or entered by
//! hand from a vendor's sheet.

use crate::input::{InputError, Location};
use anyhow::Result;
use mwd_core::blob::{self, Calibration};
use mwd_core::thermal::RangeFields;
use mwd_core::{ThermalProbeModel, ThermalTriadModel, TriadModel};
use serde::{Deserialize, Serialize};
use std::path::Path;
use time::format_description::well_known::Rfc3339;
use time::OffsetDateTime;

/// Largest calibration JSON `pack` reads, bytes (`inspect --json` prints ~2 KB).
pub const MAX_JSON_BYTES: u64 = 64 * 1024;

/// A calibration as JSON. A single-temperature calibration has plain triads; a
/// temperature model has `temperature_range` and triads whose every parameter is
/// its drift `[a0, a1, a2, a3]` in τ (docs/DESIGN.md "Temperature"). A triad the
/// probe does not have is left out (an accelerometer-only probe has no
/// `magnetometer`); at least one is needed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationDoc {
    /// The probe's id.
    pub probe_id: String,
    /// Fit time, RFC 3339 (UTC).
    pub fit_time: String,
    /// The calibrated range, °C, of a temperature model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature_range: Option<RangeFields<f64>>,
    /// The accelerometer triad (output in g), when the probe has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accelerometer: Option<TriadDoc>,
    /// The magnetometer triad (output in nT), when the probe has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnetometer: Option<TriadDoc>,
    /// Facts about the blob it came from (ignored by `pack`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blob: Option<BlobFacts>,
}

/// A triad in a [`CalibrationDoc`]: plain, or with drifting parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TriadDoc {
    /// One value per parameter.
    Constant(TriadModel<f64>),
    /// A drift `[a0, a1, a2, a3]` per parameter.
    Thermal(Box<ThermalTriadModel<f64>>),
}

/// The document's shape, read first so the triads are parsed as the one type the
/// document declares (and their errors name the field, not "no variant matched").
#[derive(Deserialize)]
struct Shape {
    #[serde(default)]
    temperature_range: Option<serde::de::IgnoredAny>,
}

/// A document of one shape, parsed for its errors' line and column.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Typed<T> {
    probe_id: String,
    fit_time: String,
    #[serde(default)]
    temperature_range: Option<RangeFields<f64>>,
    #[serde(default = "none")]
    accelerometer: Option<T>,
    #[serde(default = "none")]
    magnetometer: Option<T>,
    #[serde(default)]
    blob: Option<BlobFacts>,
}

fn none<T>() -> Option<T> {
    None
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
    /// The calibration digest: first 8 bytes of SHA-256 of the unsigned blob, hex
    /// (docs/DESIGN.md "Signed calibrations").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub digest: Option<String>,
    /// The signature block's key id, hex, when the blob is signed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signed_by: Option<String>,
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
        let blob = bytes.map(|b| {
            // The CRC ends the unsigned blob, before any signature block.
            let (unsigned, block) = blob::split_signature(b).unwrap_or((b, None));
            BlobFacts {
                format_version: Calibration::version_of(b).unwrap_or(blob::FORMAT_VERSION),
                size: b.len(),
                crc32: unsigned
                    .last_chunk::<4>()
                    .map(|c| format!("{:#010x}", u32::from_le_bytes(*c)))
                    .unwrap_or_default(),
                digest: Some(mwd_calib::digest::hex(
                    &blob::signature::calibration_digest(unsigned),
                )),
                signed_by: block.map(|k| mwd_calib::digest::hex(&k.key_id)),
            }
        });
        let range = cal.model.range().copied().map(RangeFields::from);
        let triads = match cal.model.constant_triads() {
            Some(t) => t.map(|_, m| TriadDoc::Constant(m)),
            None => cal
                .model
                .triads()
                .map(|_, m| TriadDoc::Thermal(Box::new(m))),
        };
        let (temperature_range, accelerometer, magnetometer) = (
            range,
            triads.accelerometer().cloned(),
            triads.magnetometer().cloned(),
        );
        Self {
            probe_id: cal.probe_id.to_string(),
            fit_time: format_time(cal.fit_time),
            temperature_range,
            accelerometer,
            magnetometer,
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
        let range = self
            .temperature_range
            .map(|r| {
                mwd_core::TemperatureRange::try_from(r)
                    .map_err(|e| at(format!("temperature_range: {e}")))
            })
            .transpose()?;
        use mwd_core::Sensor;
        let one = |s: Sensor, t: &TriadDoc| match (range, t) {
            (None, TriadDoc::Constant(m)) => Some(Calibration::triad(&self.probe_id, secs, s, *m)),
            (Some(r), TriadDoc::Thermal(m)) => {
                Some(Calibration::thermal_triad(&self.probe_id, secs, s, r, m))
            }
            _ => None,
        };
        let mismatch = || {
            at(
                "the triads must be plain values without temperature_range, or drifts \
                 ([a0, a1, a2, a3] per parameter) with it"
                    .into(),
            )
        };
        let cal = match (range, &self.accelerometer, &self.magnetometer) {
            (_, None, None) => return Err(at(
                "no triad: a calibration needs an \"accelerometer\", a \"magnetometer\" or both"
                    .into(),
            )),
            (_, Some(t), None) => one(Sensor::Accelerometer, t).ok_or_else(mismatch)?,
            (_, None, Some(t)) => one(Sensor::Magnetometer, t).ok_or_else(mismatch)?,
            (None, Some(TriadDoc::Constant(a)), Some(TriadDoc::Constant(m))) => {
                let model = mwd_core::ProbeModel {
                    accelerometer: *a,
                    magnetometer: *m,
                };
                Calibration::new(&self.probe_id, secs, model)
            }
            (Some(range), Some(TriadDoc::Thermal(a)), Some(TriadDoc::Thermal(m))) => {
                let model = ThermalProbeModel {
                    range,
                    accelerometer: **a,
                    magnetometer: **m,
                };
                Calibration::thermal(&self.probe_id, secs, &model)
            }
            _ => {
                return Err(at(
                    "the triads must be plain values without temperature_range, or drifts \
                     ([a0, a1, a2, a3] per parameter) with it"
                        .into(),
                ))
            }
        };
        cal.map_err(|e| at(e.to_string()))
    }

    /// Reads a JSON document; syntax and schema errors name the line and column.
    pub fn read(path: &Path) -> Result<Self, InputError> {
        let bytes = crate::input::read_bounded(path, MAX_JSON_BYTES)?;
        let text = String::from_utf8(bytes)
            .map_err(|_| InputError::new(Location::file(path), "not valid UTF-8 text"))?;
        let located = |e: serde_json::Error| {
            let mut loc = Location::line(path, e.line() as u64);
            loc.column = Some(crate::input::Column::Number(e.column() as u64));
            let text = e.to_string();
            // serde_json appends " at line L column C"; the location already says it.
            let message = text
                .rsplit_once(" at line ")
                .map_or(text.as_str(), |(m, _)| m);
            InputError::new(loc, message)
        };
        let shape: Shape = serde_json::from_str(&text).map_err(located)?;
        let doc = if shape.temperature_range.is_some() {
            let t: Typed<ThermalTriadModel<f64>> = serde_json::from_str(&text).map_err(located)?;
            Self::of(t, |x| TriadDoc::Thermal(Box::new(x)))
        } else {
            let t: Typed<TriadModel<f64>> = serde_json::from_str(&text).map_err(|e| {
                let drift = e.to_string().contains("invalid type: sequence, expected f64");
                let mut err = located(e);
                if drift {
                    err.message.push_str(
                        " (drift terms [a0, a1, a2, a3] need a \"temperature_range\": {\"min_c\", \"max_c\"})",
                    );
                }
                err
            })?;
            Self::of(t, TriadDoc::Constant)
        };
        Ok(doc)
    }

    fn of<T>(t: Typed<T>, triad: fn(T) -> TriadDoc) -> Self {
        Self {
            probe_id: t.probe_id,
            fit_time: t.fit_time,
            temperature_range: t.temperature_range,
            accelerometer: t.accelerometer.map(triad),
            magnetometer: t.magnetometer.map(triad),
            blob: t.blob,
        }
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

    /// The calibration's model at `temp` (°C; `None` when the reading has none),
    /// or why it cannot be had.
    pub fn model_at(
        &self,
        temp: Option<f64>,
    ) -> Result<(mwd_core::ProbeModel<f64>, mwd_core::InRange), blob::ModelAtError> {
        self.calibration.model.at(temp)
    }
}
