//! The thermal fit of one triad alone (an accelerometer-only probe, or a
//! magnetometer on a stand of its own): each plateau fitted by
//! [`fit_one`](crate::fit::fit_one), a polynomial start in τ through their values,
//! then one Levenberg–Marquardt refinement of every drift coefficient, as the
//! two-triad fit does for each triad. The magnetometer is refined against the
//! gravity the stand angles imply (there is no accelerometer to correct).

use super::joint::{
    choose_degrees, fit_plateaus, group_plateaus, model_range, per_position, refine_joint,
    rescaled, Joint,
};
use super::model::{
    Degrees, PlateauFit, ThermalEstimate, ThermalFitError, ThermalOptions, ThermalParameter,
};
use crate::fit::cost::Weights;
use crate::fit::{fit_one, reference_vectors, OneTriadFit, Parameter, StageReport};
use crate::read::stand::{FieldReference, StandPosition};
use crate::solve::layout::{normalizing_scale, Layout};
use mwd_core::blob::Sensor;
use mwd_core::thermal::ThermalTriadModel;
use mwd_core::{TemperatureRange, Vec3};

/// A temperature plateau and its own one-triad fit.
pub type TriadPlateauFit = PlateauFit<OneTriadFit>;

/// The thermal fit of one triad.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ThermalTriadFit {
    /// The triad.
    #[serde(serialize_with = "sensor_name")]
    pub sensor: Sensor,
    /// Its thermal model.
    pub model: ThermalTriadModel<f64>,
    /// The calibrated range.
    #[serde(skip)]
    pub range: TemperatureRange<f64>,
    /// The calibrated range, °C.
    pub range_c: (f64, f64),
    /// The degrees used.
    pub degrees: Degrees,
    /// The plateaus, coldest first.
    pub plateaus: Vec<TriadPlateauFit>,
    /// Every fitted coefficient with its σ (the magnetometer's local dip last).
    pub parameters: Vec<ThermalEstimate>,
    /// The joint refinement.
    pub stage: StageReport,
    /// The magnetometer's local dip against the stand's gravity, degrees.
    pub fitted_dip_deg: Option<f64>,
    /// Things the technician should know.
    pub warnings: Vec<String>,
}

fn sensor_name<S: serde::Serializer>(s: &Sensor, ser: S) -> Result<S::Ok, S::Error> {
    ser.collect_str(s)
}

/// Fits `sensor`'s triad alone over temperature: the degrees as given, or
/// min(2, plateaus − 1) (no cross-validation: it is the two-triad fit's).
pub fn fit_thermal_one(
    positions: &[StandPosition],
    field: &FieldReference,
    sensor: Sensor,
    opts: &ThermalOptions,
) -> Result<ThermalTriadFit, ThermalFitError> {
    let groups = group_plateaus(positions, opts.plateau_gap_c)?;
    let mut warnings = Vec::new();
    let degrees = choose_degrees(opts, groups.len(), &mut warnings)?;
    let temp_of = |i: usize| positions.get(i).and_then(|p| p.temp).unwrap_or(f64::NAN);
    let plateaus = fit_plateaus(positions, groups, &mut warnings, |subset| {
        fit_one(subset, field, sensor, &opts.fit)
    })?;
    let range = model_range(&plateaus, positions)?;
    let taus: Vec<f64> = (0..positions.len())
        .map(|i| range.tau_unclamped(temp_of(i)))
        .collect();
    let plateau_taus: Vec<f64> = plateaus
        .iter()
        .map(|p| range.tau_unclamped(p.temp_c))
        .collect();
    let magnetometer = sensor == Sensor::Magnetometer;
    let refs = reference_vectors(positions, field);
    let raw: Vec<Vec3<f64>> = positions
        .iter()
        .map(|p| if magnetometer { p.b_raw } else { p.g_raw })
        .collect();
    let reference: Vec<Vec3<f64>> = refs
        .iter()
        .map(|r| if magnetometer { r.1 } else { r.0 })
        .collect();
    let gravity: Vec<Vec3<f64>> = refs.iter().map(|r| r.0).collect();
    let joint = Joint::new(
        Layout {
            order: opts.fit.order,
            full_scale: normalizing_scale(&raw),
        },
        &degrees,
    );
    let start: Vec<Vec<f64>> = plateaus
        .iter()
        .map(|p| {
            joint
                .layout
                .params(&rescaled(&p.fit.fit.model, joint.layout.full_scale))
        })
        .collect();
    let data = per_position(
        sensor,
        positions,
        &raw,
        &reference,
        magnetometer.then_some(&gravity[..]),
        if magnetometer { field.b_total } else { 1.0 },
        joint.layout,
    );
    let q0 = joint.start(&plateau_taus, &start);
    let scales = joint.scales(start.first().map_or(&[][..], |v| v));
    let dip0 = plateaus
        .iter()
        .filter_map(|p| p.fit.fitted_dip_deg)
        .sum::<f64>()
        / plateaus.len().max(1) as f64;
    let w = Weights {
        magnitude: if magnetometer {
            opts.fit.mag_sigma_nt
        } else {
            opts.fit.accel_sigma_g
        },
        angle: opts.fit.dial_sigma_deg,
    };
    let j = refine_joint(sensor, &joint, &data, &taus, &q0, &scales, dip0, w, None)?;
    let model = joint.thermal(&j.q);
    if let Some((field, tau)) = model.invalid_field() {
        return Err(ThermalFitError::Unusable(mwd_core::thermal::ThermalFault {
            sensor,
            field,
            temp: range.temp_of(tau),
        }));
    }
    let mut parameters: Vec<ThermalEstimate> = joint
        .names(sensor)
        .into_iter()
        .zip(&j.q)
        .zip(&j.sigmas)
        .map(|((parameter, value), sigma)| ThermalEstimate {
            parameter,
            value: *value,
            sigma: *sigma,
        })
        .collect();
    if magnetometer {
        parameters.push(ThermalEstimate {
            parameter: ThermalParameter {
                sensor,
                name: Parameter::LocalDip,
                power: 0,
            },
            value: j.dip,
            sigma: j.sigmas.last().copied().unwrap_or(f64::NAN),
        });
    }
    if j.report.hit_iteration_limit {
        warnings.push(format!(
            "joint {} stopped at its iteration limit ({} iterations)",
            j.report.name(),
            j.report.iterations
        ));
    }
    Ok(ThermalTriadFit {
        sensor,
        model,
        range,
        range_c: (range.min(), range.max()),
        degrees,
        plateaus,
        parameters,
        stage: j.report,
        fitted_dip_deg: magnetometer.then_some(j.dip),
        warnings,
    })
}
