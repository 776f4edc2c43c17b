//! A calibration run's outcome for people: its report, by kind of fit, and the
//! line that says which blob was written.

use super::{
    field_cal_text, fit_one_text, fit_text, fit_thermal_text, fit_thermal_triad_text, json_text,
};
use anyhow::Result;
use mwd_calib::run::{Outcome, Report};
use std::path::Path;

/// The report as text (or JSON).
pub fn report(o: &Outcome, json: bool) -> Result<String> {
    Ok(match (&o.report, json) {
        (Report::Plain(r), true) => json_text(r)?,
        (Report::Plain(r), false) => fit_text::text(r),
        (Report::OneTriad(r), true) => json_text(r)?,
        (Report::OneTriad(r), false) => fit_one_text::text(r),
        (Report::Thermal(t), true) => json_text(&t.fit)?,
        (Report::Thermal(t), false) => fit_thermal_text::text(t),
        (Report::ThermalTriad(t), true) => json_text(&t.fit)?,
        (Report::ThermalTriad(t), false) => fit_thermal_triad_text::text(t),
        (Report::Field(f), true) => json_text(f)?,
        (Report::Field(f), false) => field_cal_text::text(f),
    })
}

/// What was written to `path`: its length, the probe, and what the blob holds
/// where that is not both triads at one temperature.
pub fn wrote(o: &Outcome, path: &Path) -> String {
    let (path, bytes, probe) = (path.display(), o.blob.len(), &o.calibration.probe_id);
    match &o.report {
        Report::Plain(_) | Report::Field(_) => {
            format!("wrote {path} ({bytes} bytes, probe {probe})")
        }
        Report::OneTriad(_) => format!(
            "wrote {path} ({bytes} bytes, probe {probe}, {})",
            o.calibration.model.sensors()
        ),
        Report::ThermalTriad(t) => format!(
            "wrote {path} ({bytes} bytes, format version 2, {} temperature model over {:.2}…{:.2} °C, probe {probe}; max |{}| {:.4}{} as stored)",
            t.fit.sensor,
            t.fit.range_c.0,
            t.fit.range_c.1,
            if t.fit.sensor == mwd_calib::Sensor::Accelerometer { "ΔINC" } else { "ΔB" },
            t.stored.max_abs,
            if t.fit.sensor == mwd_calib::Sensor::Accelerometer { "°" } else { " nT" },
        ),
        Report::Thermal(t) => format!(
            "wrote {path} ({bytes} bytes, format version 2, temperature model over {:.2}…{:.2} °C, probe {probe}; max |ΔINC| {:.4}°, max |ΔAZ| {:.4}° as stored)",
            t.fit.model.range.min(),
            t.fit.model.range.max(),
            t.stored.max_inc_deg,
            t.stored.max_azi_deg
        ),
    }
}
