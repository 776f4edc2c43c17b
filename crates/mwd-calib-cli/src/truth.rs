//! A sensor-error truth: the errors of a simulated probe, written as the ideal
//! correction of its sensors (`true = R·N·p(raw / full_scale)` per triad), plus the
//! field it sits in. `mwd-calib simulate` makes stand data from it.

use crate::input::{InputError, Location};
use mwd_core::{ProbeModel, TriadModel};
use serde::Deserialize;
use std::path::Path;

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

impl Truth {
    /// Reads a truth from a `.toml` or `.json` file, checking it.
    pub fn read(path: &Path) -> Result<Self, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(Location::file(path), format!("cannot read: {e}")))?;
        let truth: Truth = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            serde_json::from_str(&text).map_err(|e| {
                let mut loc = Location::line(path, e.line() as u64);
                loc.column = Some(crate::input::Column::Number(e.column() as u64));
                InputError::new(loc, e.to_string())
            })?
        } else {
            toml::from_str(&text).map_err(|e| {
                let line = e
                    .span()
                    .map(|s| text.get(..s.start).unwrap_or("").matches('\n').count() as u64 + 1);
                let loc = match line {
                    Some(l) => Location::line(path, l),
                    None => Location::file(path),
                };
                InputError::new(loc, e.message().to_string())
            })?
        };
        for (name, t) in [
            ("accelerometer", &truth.accelerometer),
            ("magnetometer", &truth.magnetometer),
        ] {
            if let Some(f) = t.invalid_field() {
                return Err(InputError::new(
                    Location::file(path),
                    format!("{name}: invalid {f}"),
                ));
            }
        }
        let f = truth.field;
        if !(f.gravity > 0.0 && f.b_total_nt > 0.0 && (-90.0..=90.0).contains(&f.dip_deg)) {
            return Err(InputError::new(
                Location::file(path),
                "field: gravity and b_total_nt must be positive, dip_deg within ±90",
            ));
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
