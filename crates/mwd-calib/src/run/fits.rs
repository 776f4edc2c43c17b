//! The four fits as calibration runs, and the one chain after each: blob, signature,
//! certificate, verdict.

use super::error::RunError;
use super::outcome::{
    FieldReport, FieldReportBlob, FieldReportReferences, Outcome, Report, RunContext, StoredErrors,
    StoredTriadErrors, ThermalReport, ThermalTriadReport, Verdict,
};
use crate::certificate::{self, Certificate, CheckError, Context, FileDigest, Source};
use crate::digest::sha256_hex;
use crate::field_cal::{self, shots::ShotFile, FieldCalOptions, Reference};
use crate::fit::{self, FitOptions, ThermalOptions, MOUNTING_MARK};
use crate::read::stand::{StandData, StandPosition};
use crate::report::{self, Spec};
use crate::sign::sign_blob;
use crate::Sensor;
use mwd_core::blob::{BlobError, Calibration, CalibrationModel};

/// The fit's mounting diagnostics, for a blob the model does not fit in.
fn mounting(warnings: &[String]) -> Vec<String> {
    warnings
        .iter()
        .filter(|w| w.contains(MOUNTING_MARK))
        .cloned()
        .collect()
}

/// A blob error; the input is named when `always` or with a mounting diagnosis.
fn blob_error(input: &str, always: bool, error: BlobError, warnings: &[String]) -> RunError {
    let mounting = mounting(warnings);
    RunError::Blob {
        input: (always || !mounting.is_empty()).then(|| input.to_string()),
        error,
        mounting,
    }
}

/// Unix seconds as RFC 3339 UTC.
fn rfc3339(t: u64) -> Result<String, RunError> {
    let at = i64::try_from(t)
        .ok()
        .and_then(|t| time::OffsetDateTime::from_unix_timestamp(t).ok())
        .ok_or(RunError::FitTime(t))?;
    at.format(&time::format_description::well_known::Rfc3339)
        .map_err(|_| RunError::FitTime(t))
}

/// The blob's bytes (signed when asked), whether it is written, and the
/// certificate, when asked.
struct Sealed {
    blob: Vec<u8>,
    blob_written: bool,
    certificate: Option<Certificate>,
}

/// The chain after every fit: blob, signature, certificate (made by `certify`
/// from its context).
fn seal<F>(
    ctx: &RunContext<'_>,
    calibration: &Calibration,
    verdict: &Verdict,
    bytes_error_names_input: bool,
    certify: Option<F>,
) -> Result<Sealed, RunError>
where
    F: FnOnce(Context) -> Result<Certificate, RunError>,
{
    let bytes = calibration.to_bytes().map_err(|e| RunError::Blob {
        input: bytes_error_names_input.then(|| ctx.input.clone()),
        error: e,
        mounting: Vec::new(),
    })?;
    let blob = match ctx.signer {
        Some(k) => sign_blob(&bytes, k, false)?,
        None => bytes.to_vec(),
    };
    let blob_written = ctx.force || verdict.pass();
    let certificate = match (&ctx.certificate, certify) {
        (Some(req), Some(certify)) => Some(certify(Context {
            stand_id: req.stand_id.clone(),
            operator: req.operator.clone(),
            fit_time: rfc3339(ctx.fit_time)?,
            fit_time_unix: ctx.fit_time,
            software: req.software.clone(),
            inputs: req.inputs.clone(),
            profile: req.profile.clone(),
            schedule: req.schedule.clone(),
            blob: FileDigest {
                name: ctx.blob_name.clone(),
                sha256: sha256_hex(&blob),
                bytes: blob.len() as u64,
            },
            blob_written,
            sources: req.sources,
            declination_deg: None,
        })?),
        _ => None,
    };
    // The certificate of a signed blob is signed by the same key.
    let certificate = match (certificate, ctx.signer) {
        (Some(mut c), Some(k)) => {
            crate::sign::sign_certificate(&mut c, k)?;
            Some(c)
        }
        (c, _) => c,
    };
    Ok(Sealed {
        blob,
        blob_written,
        certificate,
    })
}

/// No certificate (one-triad and field fits make none).
type NoCertificate = fn(Context) -> Result<Certificate, RunError>;

/// Fits both triads of `stand` at one temperature and judges the fit against
/// `spec` (and the stand data against the reference field).
pub fn fit_stand(
    stand: &StandData,
    opts: &FitOptions,
    spec: Spec,
    ctx: &RunContext<'_>,
) -> Result<Outcome, RunError> {
    let fitted = fit::fit(&stand.positions, &stand.field, opts).map_err(|error| RunError::Fit {
        input: ctx.input.clone(),
        error,
    })?;
    let r = report::build(&ctx.input, &ctx.probe_id, stand, &fitted, opts, spec);
    let cal = Calibration::new(&ctx.probe_id, ctx.fit_time, fitted.model())
        .map_err(|e| blob_error(&ctx.input, false, e, &fitted.warnings))?;
    let s = &r.summary;
    let verdict = if !s.field_failures.is_empty() {
        Verdict::Fail(format!("{}: {}", ctx.input, s.field_failures.join("; ")))
    } else if !s.pass {
        Verdict::Fail(format!(
            "the fit misses the spec (max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°)",
            s.inc_after.max_abs, s.azi_after.max_abs
        ))
    } else {
        Verdict::Pass
    };
    let certify = |mut c: Context| {
        c.declination_deg = stand.field.declination;
        let mut c = certificate::build(&r, c);
        // The stand's temperatures: what the coefficients hold at.
        for (p, s) in c.positions.iter_mut().zip(&stand.positions) {
            p.temp_c = s.temp.filter(|t| t.is_finite());
        }
        Ok(c)
    };
    let sealed = seal(ctx, &cal, &verdict, false, Some(certify))?;
    Ok(Outcome {
        report: Report::Plain(r),
        calibration: cal,
        blob: sealed.blob,
        blob_written: sealed.blob_written,
        certificate: sealed.certificate,
        verdict,
    })
}

/// Fits the one triad `stand` holds (an accelerometer-only probe, or a
/// magnetometer on its own stand); `spec_inc_deg` judges an accelerometer, the
/// QC tolerances a magnetometer. It makes no certificate.
pub fn fit_one_triad(
    stand: &StandData,
    opts: &FitOptions,
    spec_inc_deg: f64,
    ctx: &RunContext<'_>,
) -> Result<Outcome, RunError> {
    let sensor = match stand.sensors {
        mwd_core::SensorSet::Magnetometer => Sensor::Magnetometer,
        // A two-triad stand is fitted by its accelerometer alone here.
        _ => Sensor::Accelerometer,
    };
    let fitted = fit::fit_one(&stand.positions, &stand.field, sensor, opts).map_err(|error| {
        RunError::Fit {
            input: ctx.input.clone(),
            error,
        }
    })?;
    let r = report::build_one(
        &ctx.input,
        &ctx.probe_id,
        stand,
        &fitted,
        opts,
        spec_inc_deg,
    );
    let cal = Calibration::triad(&ctx.probe_id, ctx.fit_time, sensor, fitted.fit.model)
        .map_err(|e| blob_error(&ctx.input, false, e, &fitted.warnings))?;
    let verdict = if r.summary.pass {
        Verdict::Pass
    } else {
        let m = &r.summary;
        let why = match sensor {
            Sensor::Accelerometer => format!(
                "max |ΔINC| {:.4}° against the ±{spec_inc_deg}° spec",
                m.inc_after.map_or(f64::NAN, |s| s.max_abs),
            ),
            Sensor::Magnetometer => format!(
                "{} position(s) outside the Btotal / dip QC tolerances",
                m.qc_failures
            ),
        };
        Verdict::Fail(format!("the fit misses the spec ({why})"))
    };
    let sealed = seal(ctx, &cal, &verdict, false, None::<NoCertificate>)?;
    Ok(Outcome {
        report: Report::OneTriad(r),
        calibration: cal,
        blob: sealed.blob,
        blob_written: sealed.blob_written,
        certificate: None,
        verdict,
    })
}

/// The blob model's worst errors over all positions.
fn stored_errors(cal: &Calibration, positions: &[StandPosition]) -> StoredErrors {
    let errors = fit::errors_with(positions, |t| match cal.model.at(Some(t)) {
        Ok((m, _)) => m,
        // A constant model needs no temperature; a thermal one was given one.
        Err(_) => mwd_core::ProbeModel::identity(),
    });
    let (mut inc, mut azi, mut failed) = (0.0_f64, 0.0_f64, 0);
    for (p, e) in positions.iter().zip(errors) {
        let Some(e) = e else {
            failed += 1;
            continue;
        };
        inc = inc.max(e.inc.abs());
        if (5.0..=175.0).contains(&p.inc) {
            match e.azi {
                Some(a) => azi = azi.max(a.abs()),
                None => failed += 1,
            }
        }
    }
    StoredErrors {
        max_inc_deg: inc,
        max_azi_deg: azi,
        unsurveyed: failed,
    }
}

/// Fits both triads of `data` (positions at several temperature plateaus) over
/// temperature. The verdict is the model's as the blob stores it, at every
/// position at its own temperature.
pub fn fit_thermal(
    data: &StandData,
    opts: &ThermalOptions,
    spec: Spec,
    ctx: &RunContext<'_>,
) -> Result<Outcome, RunError> {
    let inputs = &ctx.input;
    let t = fit::fit_thermal(&data.positions, &data.field, opts).map_err(|error| {
        RunError::Thermal {
            input: inputs.clone(),
            error,
        }
    })?;
    let cal = Calibration::thermal(&ctx.probe_id, ctx.fit_time, &t.model)
        .map_err(|e| blob_error(inputs, true, e, &[]))?;
    let stored = stored_errors(&cal, &data.positions);
    let verdict = if stored.unsurveyed > 0 {
        Verdict::Fail(format!(
            "{inputs}: the temperature model cannot survey {} position(s)",
            stored.unsurveyed
        ))
    } else if stored.max_inc_deg > spec.inc_deg || stored.max_azi_deg > spec.azi_deg {
        Verdict::Fail(format!(
            "the temperature model misses the spec at some position (max |ΔINC| {:.4}° against {}°, max |ΔAZ| {:.4}° against {}°)",
            stored.max_inc_deg, spec.inc_deg, stored.max_azi_deg, spec.azi_deg
        ))
    } else {
        Verdict::Pass
    };
    let certify = |mut c: Context| {
        let CalibrationModel::Thermal(model) = &cal.model else {
            return Err(RunError::Certificate {
                input: inputs.clone(),
                error: CheckError::Model("the blob holds no temperature model".into()),
            });
        };
        c.declination_deg = data.field.declination;
        let cert =
            certificate::build_thermal(inputs, &ctx.probe_id, data, &t, model, &opts.fit, spec, c);
        certificate::check(&cert).map_err(|error| RunError::Certificate {
            input: inputs.clone(),
            error,
        })?;
        Ok(cert)
    };
    let sealed = seal(ctx, &cal, &verdict, true, Some(certify))?;
    Ok(Outcome {
        report: Report::Thermal(Box::new(ThermalReport {
            inputs: inputs.clone(),
            data: data.clone(),
            fit: t,
            stored,
            spec,
        })),
        calibration: cal,
        blob: sealed.blob,
        blob_written: sealed.blob_written,
        certificate: sealed.certificate,
        verdict,
    })
}

/// Fits the one triad `data` holds over temperature. The verdict is the model's
/// as the blob stores it, at every position at its own temperature: the
/// accelerometer's |ΔINC| against `spec_inc_deg`, the magnetometer's |ΔBtotal|
/// against the QC tolerance. It makes no certificate.
pub fn fit_thermal_one_triad(
    data: &StandData,
    opts: &ThermalOptions,
    spec_inc_deg: f64,
    ctx: &RunContext<'_>,
) -> Result<Outcome, RunError> {
    let inputs = &ctx.input;
    let sensor = match data.sensors {
        mwd_core::SensorSet::Magnetometer => Sensor::Magnetometer,
        _ => Sensor::Accelerometer,
    };
    let t = fit::fit_thermal_one(&data.positions, &data.field, sensor, opts).map_err(|error| {
        RunError::Thermal {
            input: inputs.clone(),
            error,
        }
    })?;
    let cal = Calibration::thermal_triad(&ctx.probe_id, ctx.fit_time, sensor, t.range, &t.model)
        .map_err(|e| blob_error(inputs, true, e, &[]))?;
    let mut stored = StoredTriadErrors {
        positions: Vec::with_capacity(data.positions.len()),
        max_abs: 0.0,
        unsurveyed: 0,
    };
    for p in &data.positions {
        let temp = p.temp.unwrap_or(f64::NAN);
        let error = cal
            .model
            .triads_at(p.temp)
            .ok()
            .and_then(|(triads, _)| match sensor {
                Sensor::Accelerometer => {
                    let m = triads.accelerometer()?;
                    let g = mwd_core::TriadCorrection::new(m).correct(p.g_raw);
                    let s = mwd_core::GravitySurvey::from_gravity(g).ok()?;
                    Some(s.inclination - p.inc)
                }
                Sensor::Magnetometer => {
                    let m = triads.magnetometer()?;
                    let b = mwd_core::TriadCorrection::new(m).correct(p.b_raw);
                    b.is_finite().then(|| b.norm() - data.field.b_total)
                }
            });
        match error {
            Some(e) => stored.max_abs = stored.max_abs.max(e.abs()),
            None => stored.unsurveyed += 1,
        }
        stored.positions.push((p.id.clone(), temp, error));
    }
    let limit = match sensor {
        Sensor::Accelerometer => spec_inc_deg,
        Sensor::Magnetometer => mwd_core::qc::INDUSTRY_B_TOTAL_NT,
    };
    let verdict = if stored.unsurveyed > 0 {
        Verdict::Fail(format!(
            "{inputs}: the temperature model cannot survey {} position(s)",
            stored.unsurveyed
        ))
    } else if stored.max_abs > limit {
        Verdict::Fail(match sensor {
            Sensor::Accelerometer => format!(
                "the temperature model misses the spec at some position (max |ΔINC| {:.4}° against {limit}°)",
                stored.max_abs
            ),
            Sensor::Magnetometer => format!(
                "the temperature model misses the Btotal QC tolerance at some position (max |ΔB| {:.1} nT against {limit} nT)",
                stored.max_abs
            ),
        })
    } else {
        Verdict::Pass
    };
    let sealed = seal(ctx, &cal, &verdict, true, None::<NoCertificate>)?;
    Ok(Outcome {
        report: Report::ThermalTriad(Box::new(ThermalTriadReport {
            inputs: inputs.clone(),
            data: data.clone(),
            fit: t,
            stored,
            limit,
        })),
        calibration: cal,
        blob: sealed.blob,
        blob_written: sealed.blob_written,
        certificate: None,
        verdict,
    })
}

/// Field shots and where their reference came from.
#[derive(Debug, Clone)]
pub struct FieldShots<'a> {
    /// The shots file as read.
    pub file: &'a ShotFile,
    /// A reference total field given by the caller, nT (overrides the file's).
    pub field_total: Option<f64>,
    /// A reference dip given by the caller, degrees (overrides the file's).
    pub dip: Option<f64>,
}

/// Fits both triads from shots at unknown orientations (field, or roll,
/// calibration). The verdict is whether the fit is plausible.
pub fn field_cal(
    shots: &FieldShots<'_>,
    options: &FieldCalOptions,
    ctx: &RunContext<'_>,
) -> Result<Outcome, RunError> {
    let file = shots.file;
    let reference = Reference {
        b_total: shots.field_total.or(file.reference.b_total),
        dip: shots.dip.or(file.reference.dip),
    };
    let source = |flag: bool, known: bool| match (flag, known) {
        (true, _) => Source::Flag,
        (false, true) => Source::File,
        (false, false) => Source::None,
    };
    let references = FieldReportReferences {
        field_total_nt: reference.b_total,
        field_total_source: source(
            shots.field_total.is_some(),
            file.reference.b_total.is_some(),
        ),
        dip_deg: reference.dip,
        dip_source: source(shots.dip.is_some(), file.reference.dip.is_some()),
    };
    let fitted =
        field_cal::fit(&file.shots, &reference, options).map_err(|error| RunError::FieldCal {
            input: ctx.input.clone(),
            error,
        })?;
    let cal = Calibration::new(&ctx.probe_id, ctx.fit_time, fitted.model)
        .map_err(|e| blob_error(&ctx.input, true, e, &fitted.warnings))?;
    let verdict = if fitted.plausible() {
        Verdict::Pass
    } else {
        Verdict::Fail(format!(
            "{}: the fit is not plausible: {}",
            ctx.input,
            fitted.implausible.join("; ")
        ))
    };
    let sealed = seal(ctx, &cal, &verdict, false, None::<NoCertificate>)?;
    Ok(Outcome {
        report: Report::Field(Box::new(FieldReport {
            input: ctx.input.clone(),
            probe_id: ctx.probe_id.clone(),
            shots: file.shots.len(),
            reference: references,
            fit: fitted,
            blob: FieldReportBlob {
                path: ctx.blob_name.clone(),
                bytes: sealed.blob.len(),
                written: sealed.blob_written,
            },
        })),
        calibration: cal,
        blob: sealed.blob,
        blob_written: sealed.blob_written,
        certificate: None,
        verdict,
    })
}
