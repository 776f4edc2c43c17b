//! The certificate of a single-temperature fit, from its report and what only
//! the caller knows, and the ISCWSA terms from the fit's σ (mapping in the module
//! docs of [`super`]).

use super::types::*;
use crate::fit::{Parameter, ProbeFit, TriadFit};
use crate::report::{AngleErrors, FitReport, Stats};
use crate::{Sensor, STANDARD_GRAVITY};
use mwd_core::Axis;

fn triad(sensor: Sensor, t: &TriadFit) -> Triad {
    Triad {
        sensor: sensor.to_string(),
        full_scale: t.model.axes.map(|a| a.full_scale),
        coefficients: t
            .parameters
            .iter()
            .map(|p| Coefficient {
                name: p.name.to_string(),
                meaning: p.name.meaning().to_string(),
                value: p.value,
                sigma: p.sigma,
                unit: p.name.unit(sensor).to_string(),
            })
            .collect(),
    }
}

/// A parameter's (value, σ) in a triad's fit.
fn param(t: &TriadFit, name: Parameter) -> Option<(f64, f64)> {
    t.parameters
        .iter()
        .find(|p| p.name == name)
        .and_then(|p| Some((p.value, p.sigma?)))
}

/// The mean of the values, `None` when any is missing.
pub(super) fn mean(v: &[Option<f64>]) -> Option<f64> {
    let s: Option<Vec<f64>> = v.iter().copied().collect();
    let s = s?;
    if s.is_empty() {
        return None;
    }
    Some(s.iter().sum::<f64>() / s.len() as f64)
}

/// The ISCWSA terms from the fit's σ (the mapping is in the module docs).
pub fn error_terms(fit: &ProbeFit) -> Vec<ErrorTerm> {
    terms_from(|sensor, name| match sensor {
        Sensor::Accelerometer => param(&fit.accelerometer, name),
        Sensor::Magnetometer => param(&fit.magnetometer, name),
    })
}

/// The ISCWSA terms from a lookup of each triad's parameter (value, σ): the one
/// mapping for a fit and for a saved certificate's coefficients.
pub(super) fn terms_from(p: impl Fn(Sensor, Parameter) -> Option<(f64, f64)>) -> Vec<ErrorTerm> {
    let (a, m) = (Sensor::Accelerometer, Sensor::Magnetometer);
    let bias_sigma = |t, axis| p(t, coef(axis, 0)).map(|(_, s)| s);
    let scale_sigma =
        |t, axis| p(t, coef(axis, 1)).and_then(|(v, s)| (v != 0.0).then(|| s / v.abs()));
    let g = STANDARD_GRAVITY;
    let term =
        |name: &str, description: &str, unit: &str, predicted, standard, derivation: &str| {
            ErrorTerm {
                name: name.into(),
                description: description.into(),
                unit: unit.into(),
                predicted,
                standard,
                derivation: derivation.into(),
            }
        };
    let angle = |q| mean(&[p(a, q).map(|(_, s)| s), p(m, q).map(|(_, s)| s)]);
    vec![
        term(
            "ABXY",
            "accelerometer bias, x and y",
            "m/s²",
            mean(&[bias_sigma(a, Axis::X), bias_sigma(a, Axis::Y)]).map(|s| s * g),
            0.004,
            "mean of σ(x.c0), σ(y.c0) of the accelerometer (g) × 9.80665",
        ),
        term(
            "ABZ",
            "accelerometer bias, z",
            "m/s²",
            bias_sigma(a, Axis::Z).map(|s| s * g),
            0.004,
            "σ(z.c0) of the accelerometer (g) × 9.80665",
        ),
        term(
            "ASXY",
            "accelerometer scale factor, x and y",
            "–",
            mean(&[scale_sigma(a, Axis::X), scale_sigma(a, Axis::Y)]),
            5e-4,
            "mean of σ(c1)/|c1| over x, y of the accelerometer",
        ),
        term(
            "ASZ",
            "accelerometer scale factor, z",
            "–",
            scale_sigma(a, Axis::Z),
            5e-4,
            "σ(z.c1)/|z.c1| of the accelerometer",
        ),
        term(
            "MBXY",
            "magnetometer bias, x and y",
            "nT",
            mean(&[bias_sigma(m, Axis::X), bias_sigma(m, Axis::Y)]),
            70.0,
            "mean of σ(x.c0), σ(y.c0) of the magnetometer (nT)",
        ),
        term(
            "MBZ",
            "magnetometer bias, z",
            "nT",
            bias_sigma(m, Axis::Z),
            70.0,
            "σ(z.c0) of the magnetometer (nT)",
        ),
        term(
            "MSXY",
            "magnetometer scale factor, x and y",
            "–",
            mean(&[scale_sigma(m, Axis::X), scale_sigma(m, Axis::Y)]),
            1.6e-3,
            "mean of σ(c1)/|c1| over x, y of the magnetometer",
        ),
        term(
            "MSZ",
            "magnetometer scale factor, z",
            "–",
            scale_sigma(m, Axis::Z),
            1.6e-3,
            "σ(z.c1)/|z.c1| of the magnetometer",
        ),
        term(
            "MX",
            "sensor misalignment about x",
            "°",
            angle(Parameter::Gamma),
            0.1,
            "mean of σ(gamma_deg) of both triads",
        ),
        term(
            "MY",
            "sensor misalignment about y",
            "°",
            angle(Parameter::Beta),
            0.1,
            "mean of σ(beta_deg) of both triads",
        ),
    ]
}

/// The position with the largest |error| picked by `f`, if any.
fn argmax(r: &FitReport, f: impl Fn(&AngleErrors) -> Option<f64>) -> Option<String> {
    r.positions
        .iter()
        .filter_map(|p| p.after.as_ref().and_then(&f).map(|v| (v.abs(), &p.pos)))
        .max_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(_, p)| p.clone())
}

fn stand_design(r: &FitReport) -> StandDesign {
    let incs = r.positions.iter().map(|p| p.inc_ref);
    let inc_min = incs.clone().fold(f64::INFINITY, f64::min);
    let inc_max = incs.fold(f64::NEG_INFINITY, f64::max);
    let mut quadrants: Vec<u8> = r
        .positions
        .iter()
        .filter(|p| p.hs_ref.is_finite())
        .map(|p| (p.hs_ref.rem_euclid(360.0) / 90.0).floor().clamp(0.0, 3.0) as u8)
        .collect();
    quadrants.sort_unstable();
    quadrants.dedup();
    StandDesign {
        positions: r.positions.len(),
        rows: r.rows,
        inc_min_deg: if inc_min.is_finite() { inc_min } else { 0.0 },
        inc_max_deg: if inc_max.is_finite() { inc_max } else { 0.0 },
        toolface_quadrants: quadrants,
    }
}

fn verdict(r: &FitReport) -> Verdict {
    let s = &r.summary;
    let (inc, azi): (Stats, Stats) = (s.inc_after, s.azi_after);
    Verdict {
        pass: s.pass,
        spec_inc_deg: s.spec.inc_deg,
        spec_azi_deg: s.spec.azi_deg,
        max_inc_deg: inc.max_abs,
        max_inc_position: argmax(r, |e| Some(e.inc)),
        max_azi_deg: azi.max_abs,
        max_azi_position: argmax(r, |e| e.azi),
        rms_inc_deg: inc.rms,
        rms_azi_deg: azi.rms,
        qc_failures: s.qc_failures,
        field_failures: s.field_failures.clone(),
    }
}

/// The certificate of the fit `r` reports, with what the caller knows.
pub fn build(r: &FitReport, ctx: Context) -> Certificate {
    let [total_source, dip_source, declination_source] = ctx.sources;
    Certificate {
        version: CERTIFICATE_VERSION,
        identity: Identity {
            probe_id: r.probe_id.clone(),
            stand_id: ctx.stand_id,
            operator: ctx.operator,
            fit_time: ctx.fit_time,
            fit_time_unix: ctx.fit_time_unix,
            software: ctx.software,
            inputs: ctx.inputs,
            profile: ctx.profile,
            schedule: ctx.schedule,
            blob: ctx.blob,
            blob_written: ctx.blob_written,
            order: r.order,
            method: r.method.to_string(),
        },
        reference_field: ReferenceField {
            total_nt: r.field_total_nt,
            dip_deg: r.dip_deg,
            declination_deg: ctx.declination_deg,
            total_source,
            dip_source,
            declination_source,
            fitted_dip_deg: r.fit.fitted_dip_deg,
        },
        stand_design: stand_design(r),
        triads: vec![
            triad(Sensor::Accelerometer, &r.fit.accelerometer),
            triad(Sensor::Magnetometer, &r.fit.magnetometer),
        ],
        positions: r
            .positions
            .iter()
            .map(|p| Position {
                pos: p.pos.clone(),
                inc_ref_deg: p.inc_ref,
                azi_ref_deg: p.azi_ref,
                hs_ref_deg: p.hs_ref,
                before: p.before.map(Deltas::from),
                after: p.after.map(Deltas::from),
                dg_mg: p.g_total_dev_mg,
                db_nt: p.b_total_dev_nt,
                ddip_deg: p.dip_dev_deg,
                qc_pass: p.qc_pass,
                temp_c: None,
                plateau: None,
            })
            .collect(),
        verdict: verdict(r),
        error_terms: error_terms(&r.fit),
        warnings: r.warnings.clone(),
        thermal: None,
        signature: None,
    }
}
