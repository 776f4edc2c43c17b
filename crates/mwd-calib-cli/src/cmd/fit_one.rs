//! `mwd-calib fit` on stand data holding one triad (an accelerometer-only probe,
//! or a magnetometer on its own stand): that triad is fitted alone and the blob
//! holds it alone (docs/DESIGN.md "Sensor sets").

use super::json_text;
use crate::atomic::{write_atomic, write_output};
use anyhow::{anyhow, bail, Result};
use mwd_calib::fit::{self, FitOptions};
use mwd_calib::report;
use mwd_calib::stand::StandData;
use mwd_core::Sensor;
use std::path::Path;

/// What the one-triad fit writes, and how.
pub struct OnePlan<'a> {
    /// The stand file, for messages.
    pub input: &'a Path,
    /// The blob to write.
    pub output: &'a Path,
    /// The probe id the blob carries.
    pub probe_id: String,
    /// Fit time, Unix seconds.
    pub fit_time: u64,
    /// Write the blob even when the fit misses the spec.
    pub force: bool,
    /// The inclination spec, degrees.
    pub spec_inc: f64,
    /// Print JSON instead of text.
    pub json: bool,
    /// Sign the blob with this key.
    pub signing_key: Option<&'a ed25519_dalek::SigningKey>,
}

/// Fits the one triad `stand` holds, prints the report, writes the blob.
pub fn run(stand: &StandData, opts: &FitOptions, plan: &OnePlan<'_>) -> Result<()> {
    let sensor = match stand.sensors {
        mwd_core::SensorSet::Accelerometer => Sensor::Accelerometer,
        mwd_core::SensorSet::Magnetometer => Sensor::Magnetometer,
        mwd_core::SensorSet::Both => bail!("internal: a two-triad stand in the one-triad fit"),
    };
    let fitted = fit::fit_one(&stand.positions, &stand.field, sensor, opts)
        .map_err(|e| anyhow!("{}: {e}", plan.input.display()))?;
    let input = plan.input.display().to_string();
    let r = report::build_one(&input, &plan.probe_id, stand, &fitted, opts, plan.spec_inc);
    let cal =
        mwd_core::blob::Calibration::triad(&plan.probe_id, plan.fit_time, sensor, fitted.fit.model)
            .map_err(|e| {
                let mounting: Vec<&str> = fitted
                    .warnings
                    .iter()
                    .filter(|w| w.contains(fit::MOUNTING_MARK))
                    .map(String::as_str)
                    .collect();
                if mounting.is_empty() {
                    anyhow!("cannot make the blob: {e}")
                } else {
                    anyhow!(
                        "{}: cannot make the blob: {e}; {}",
                        plan.input.display(),
                        mounting.join("; ")
                    )
                }
            })?;
    let bytes = cal
        .to_bytes()
        .map_err(|e| anyhow!("cannot make the blob: {e}"))?;
    let bytes = match plan.signing_key {
        Some(k) => crate::signing::sign_blob(&bytes, k, false)?,
        None => bytes.to_vec(),
    };
    let text = if plan.json {
        json_text(&r)?
    } else {
        crate::render::fit_one_text::text(&r)
    };
    write_output(None, text.as_bytes())?;
    if !r.summary.pass && !plan.force {
        let m = &r.summary;
        let why = match sensor {
            Sensor::Accelerometer => format!(
                "max |ΔINC| {:.4}° against the ±{}° spec",
                m.inc_after.map_or(f64::NAN, |s| s.max_abs),
                plan.spec_inc
            ),
            Sensor::Magnetometer => format!(
                "{} position(s) outside the Btotal / dip QC tolerances",
                m.qc_failures
            ),
        };
        bail!(
            "the fit misses the spec ({why}); {} not written (use --force to write it anyway)",
            plan.output.display()
        );
    }
    write_atomic(plan.output, &bytes)?;
    eprintln!(
        "wrote {} ({} bytes, probe {}, {})",
        plan.output.display(),
        bytes.len(),
        plan.probe_id,
        cal.model.sensors()
    );
    Ok(())
}
