//! A sensor-error truth: the errors of a simulated probe, written as the ideal
//! correction of its sensors (`true = R·N·p(raw / full_scale)` per triad), plus the
//! field it sits in. `mwd-calib simulate` makes stand data from it.

use crate::read::input::{Column, Location};
use mwd_core::blob::Sensor;
use mwd_core::{ModelField, ProbeModel, TriadModel};
use serde::Deserialize;
use std::path::Path;

/// Why a truth file cannot be used; every variant says where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TruthError {
    /// The file cannot be read.
    #[error("{at}: cannot read: {source}")]
    Read {
        /// The file.
        at: Location,
        /// Why.
        source: std::io::Error,
    },
    /// TOML or JSON syntax, or a field of the wrong type, missing or unknown.
    #[error("{at}: {message}")]
    Syntax {
        /// Where the parser stopped.
        at: Location,
        /// The parser's message.
        message: String,
    },
    /// A triad's model is unusable.
    #[error("{at}: {sensor}: invalid {field}")]
    InvalidModel {
        /// The file.
        at: Location,
        /// The triad.
        sensor: Sensor,
        /// The offending field.
        field: ModelField,
    },
    /// The field cannot be a real one.
    #[error("{at}: field: gravity and b_total_nt must be positive, dip_deg within ±90")]
    InvalidField {
        /// The file.
        at: Location,
    },
}

/// The reference field of a truth.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthField {
    /// Gravity, g (1).
    #[serde(default = "one")]
    pub gravity: f64,
    /// Total field, nT.
    pub b_total_nt: f64,
    /// Dip, degrees.
    pub dip_deg: f64,
    /// Declination, degrees.
    #[serde(default)]
    pub declination_deg: Option<f64>,
}

fn one() -> f64 {
    1.0
}

/// A sensor-error truth (TOML or JSON).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Truth {
    /// Probe id written into the stand file.
    #[serde(default)]
    pub probe_id: Option<String>,
    /// The field.
    pub field: TruthField,
    /// Accelerometer errors, as their ideal correction.
    pub accelerometer: TriadModel<f64>,
    /// Magnetometer errors, as their ideal correction.
    pub magnetometer: TriadModel<f64>,
}

/// Largest truth file read, bytes.
pub const MAX_TRUTH_BYTES: u64 = 1024 * 1024;

/// A truth file's text, read with a bound: a truth is a few kilobytes, and an
/// endless input is not read to its end.
pub(crate) fn read_bounded(path: &Path) -> Result<String, TruthError> {
    let read_error = |source| TruthError::Read {
        at: Location::file(path),
        source,
    };
    // Bounded: a truth is a few kilobytes; an endless input is not read to
    // its end.
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(
        &mut std::io::Read::take(
            std::fs::File::open(path).map_err(read_error)?,
            MAX_TRUTH_BYTES + 1,
        ),
        &mut bytes,
    )
    .map_err(read_error)?;
    if bytes.len() as u64 > MAX_TRUTH_BYTES {
        return Err(read_error(std::io::Error::other(format!(
            "too large: more than {MAX_TRUTH_BYTES} bytes"
        ))));
    }
    String::from_utf8(bytes).map_err(|_| read_error(std::io::Error::other("not valid UTF-8 text")))
}

/// A truth file's text as `T`: JSON for a `.json` file, TOML otherwise, with the
/// syntax error's line (and column, for JSON).
pub(crate) fn parse<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
) -> Result<T, TruthError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        serde_json::from_str(text).map_err(|e| {
            let mut at = Location::line(path, e.line() as u64);
            at.column = Some(Column::Number(e.column() as u64));
            TruthError::Syntax {
                at,
                message: e.to_string(),
            }
        })
    } else {
        toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text.get(..s.start).unwrap_or("").matches('\n').count() as u64 + 1);
            let at = match line {
                Some(l) => Location::line(path, l),
                None => Location::file(path),
            };
            TruthError::Syntax {
                at,
                message: e.message().to_string(),
            }
        })
    }
}

impl Truth {
    /// Reads a truth from a `.toml` or `.json` file, checking it.
    pub fn read(path: &Path) -> Result<Self, TruthError> {
        let text = read_bounded(path)?;
        let truth: Truth = parse(path, &text)?;
        for (sensor, t) in [
            (Sensor::Accelerometer, &truth.accelerometer),
            (Sensor::Magnetometer, &truth.magnetometer),
        ] {
            if let Some(field) = t.invalid_field() {
                return Err(TruthError::InvalidModel {
                    at: Location::file(path),
                    sensor,
                    field,
                });
            }
        }
        let f = truth.field;
        if !(f.gravity > 0.0 && f.b_total_nt > 0.0 && (-90.0..=90.0).contains(&f.dip_deg)) {
            return Err(TruthError::InvalidField {
                at: Location::file(path),
            });
        }
        Ok(truth)
    }

    /// The probe model the truth describes.
    pub fn model(&self) -> ProbeModel<f64> {
        ProbeModel {
            accelerometer: self.accelerometer,
            magnetometer: self.magnetometer,
        }
    }
}
