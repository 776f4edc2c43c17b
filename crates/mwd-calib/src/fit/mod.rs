//! Fitting a probe's sensor corrections from stand positions (DESIGN.md "Fitting on
//! the stand").
//!
//! Per triad, in order:
//!
//! 1. **Start** (closed form, module `start`): a linear least-squares affine
//!    map from the raw readings to the reference vectors the stand angles and the
//!    reference field imply, split by a QL decomposition into rotation ×
//!    (non-orthogonality × scale) plus bias. Nelder–Mead never starts blind.
//! 2. **Q1** (the paper's first stage, argmin `NelderMead`): linearization and
//!    non-orthogonality that make the corrected magnitudes equal; the overall scale
//!    is then fixed by 1 g or the reference Btotal. Needs no stand angles. The stage
//!    minimizes Q1 / DP² (scale-free); the reported [`TriadFit::q1`] is Q1 itself,
//!    in output units².
//! 3. **Q2** (the paper's second stage, `NelderMead`): the misalignment angles from
//!    the stand's inclination and high side (accelerometer), or from the magnetic
//!    azimuth computed with the corrected accelerometer and from dip constancy
//!    (magnetometer).
//! 4. **Refinement** (unless [`FitOptions::paper_only`]): a Levenberg–Marquardt
//!    least squares over every parameter at once, each residual divided by its noise
//!    (sensor noise for magnitudes, dial error for angles); its Jacobian at the
//!    optimum gives the parameter uncertainties.
//!
//! Modules by job: `start` (closed form), `cost` (Q1, Q2, refinement residuals),
//! `optimize` (Nelder–Mead, Levenberg–Marquardt), `design` (identifiability
//! checks), `uncertainty`, `triad` (one triad's stages); this module ties them
//! together in [`fit`]. `thermal` fits several temperature plateaus into one
//! temperature-dependent model ([`fit_thermal`]).

pub(crate) mod cost;
mod design;
mod error;
pub mod order;
pub(crate) mod result;
mod start;
mod thermal;
mod triad;

pub use error::FitError;
pub use order::{fit_choosing_order, OrderChoice, OrderTest};
pub use result::{ParamEstimate, Parameter, ProbeFit, Stage, StageReport, TriadFit};
pub use thermal::{
    errors_with, fit_thermal, group_plateaus, DegreeCheck, DegreeChoice, Degrees, HeldOutPlateau,
    ParameterGroup, PlateauFit, PositionError, ThermalEstimate, ThermalFit, ThermalFitError,
    ThermalOptions, ThermalParameter,
};

use crate::read::stand::{FieldReference, StandPosition};
use crate::solve::layout::{normalizing_scale, Layout};
use cost::{corrected, TriadData};
use mwd_core::blob::Sensor;
use mwd_core::{ideal_vectors, EarthField, Orientation, Vec3};

/// How to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Linearization order, 1…3.
    pub order: usize,
    /// The paper's two stages only, without the joint refinement.
    pub paper_only: bool,
    /// Nelder–Mead iteration limit per stage.
    pub max_iters: u64,
    /// Stand dial error, degrees (weights the angle residuals).
    pub dial_sigma_deg: f64,
    /// Accelerometer noise of a position mean, g (weights the magnitude residuals).
    pub accel_sigma_g: f64,
    /// Magnetometer noise of a position mean, nT.
    pub mag_sigma_nt: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            order: 1,
            paper_only: false,
            max_iters: 20_000,
            dial_sigma_deg: 0.02,
            accel_sigma_g: 1e-4,
            mag_sigma_nt: 20.0,
        }
    }
}

/// Every reading must be usable before anything is fitted.
fn check_readings(positions: &[StandPosition]) -> Result<(), FitError> {
    for p in positions {
        for (sensor, v) in [
            (Sensor::Accelerometer, p.g_raw),
            (Sensor::Magnetometer, p.b_raw),
        ] {
            if !v.is_finite() || v.norm() == 0.0 {
                return Err(FitError::BadReading {
                    position: p.id.clone(),
                    sensor,
                });
            }
        }
    }
    Ok(())
}

/// The ideal gravity and field at each position's reference orientation.
fn reference_vectors(
    positions: &[StandPosition],
    field: &FieldReference,
) -> Vec<(Vec3<f64>, Vec3<f64>)> {
    let earth = EarthField {
        gravity: 1.0,
        b_total: field.b_total,
        dip: field.dip,
    };
    positions
        .iter()
        .map(|p| {
            ideal_vectors(
                Orientation {
                    inclination: p.inc,
                    azimuth: p.azi,
                    toolface: p.hs,
                },
                earth,
            )
        })
        .collect()
}

/// Fits both triads to the positions of a stand run made in `field`: the
/// accelerometer first, then the magnetometer against the corrected gravity.
pub fn fit(
    positions: &[StandPosition],
    field: &FieldReference,
    opts: &FitOptions,
) -> Result<ProbeFit, FitError> {
    if !(1..=3).contains(&opts.order) {
        return Err(FitError::Order(opts.order));
    }
    if !(field.b_total.is_finite() && field.b_total > 0.0 && (-90.0..=90.0).contains(&field.dip)) {
        return Err(FitError::InvalidField {
            b_total: field.b_total,
            dip: field.dip,
        });
    }
    design::check_design(positions, opts.order, !opts.paper_only)?;
    check_readings(positions)?;
    let refs = reference_vectors(positions, field);
    let mut warnings = Vec::new();
    let triad = |sensor: Sensor, raw: Vec<Vec3<f64>>, gravity: Vec<Vec3<f64>>| TriadData {
        sensor,
        positions,
        layout: Layout {
            order: opts.order,
            full_scale: normalizing_scale(&raw),
        },
        raw,
        reference: refs
            .iter()
            .map(|r| match sensor {
                Sensor::Accelerometer => r.0,
                Sensor::Magnetometer => r.1,
            })
            .collect(),
        magnitude: match sensor {
            Sensor::Accelerometer => 1.0,
            Sensor::Magnetometer => field.b_total,
        },
        gravity,
    };
    let accel = triad(
        Sensor::Accelerometer,
        positions.iter().map(|p| p.g_raw).collect(),
        Vec::new(),
    );
    let acc = triad::fit_triad(&accel, opts, &mut warnings, None)?;
    let accelerometer = acc.fit;
    let gravity = corrected(&accelerometer.model, &accel.raw);
    let mag = triad(
        Sensor::Magnetometer,
        positions.iter().map(|p| p.b_raw).collect(),
        gravity,
    );
    // The magnetometer's σ include the accelerometer's, through the gravity.
    let upstream = acc.covariance.map(|covariance| triad::Upstream {
        data: &accel,
        params: acc.params,
        // The refinement's covariance covers the layout's parameters only.
        covariance,
    });
    let mag_fit = triad::fit_triad(&mag, opts, &mut warnings, upstream.as_ref())?;
    let (magnetometer, fitted_dip) = (mag_fit.fit, mag_fit.dip);
    // The fitted dip against the reference is part of the report's verdict
    // (`report::build`), not a warning.
    for (sensor, t) in [
        (Sensor::Accelerometer, &accelerometer.model),
        (Sensor::Magnetometer, &magnetometer.model),
    ] {
        if let Some(w) = mounting_warning(sensor, t) {
            warnings.push(w);
        }
    }
    if let Some(w) = design::coverage_warning(positions) {
        warnings.push(w);
    }
    if positions.iter().all(|p| p.samples == 1) {
        warnings.push(
            "one sample per position: repeat readings let the report show their scatter".into(),
        );
    }
    Ok(ProbeFit {
        accelerometer,
        magnetometer,
        fitted_dip_deg: fitted_dip,
        warnings,
    })
}

/// One triad fitted alone, from stand data that hold only it: an
/// accelerometer-only probe, or a magnetometer on a stand of its own.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OneTriadFit {
    /// Which triad.
    #[serde(serialize_with = "sensor_name")]
    pub sensor: Sensor,
    /// Its fit.
    pub fit: TriadFit,
    /// The local dip the magnetometer fit found (against the stand's gravity),
    /// degrees; `None` for an accelerometer.
    pub fitted_dip_deg: Option<f64>,
    /// Things the technician should know.
    pub warnings: Vec<String>,
}

fn sensor_name<S: serde::Serializer>(s: &Sensor, ser: S) -> Result<S::Ok, S::Error> {
    ser.collect_str(s)
}

/// Fits `sensor`'s triad alone, the other triad's readings ignored. The
/// accelerometer's stages are those of [`fit`] (its data need no field); the
/// magnetometer's Q2 and refinement use the gravity the stand angles imply where
/// [`fit`] uses the corrected accelerometer.
pub fn fit_one(
    positions: &[StandPosition],
    field: &FieldReference,
    sensor: Sensor,
    opts: &FitOptions,
) -> Result<OneTriadFit, FitError> {
    if !(1..=3).contains(&opts.order) {
        return Err(FitError::Order(opts.order));
    }
    let magnetometer = sensor == Sensor::Magnetometer;
    if magnetometer
        && !(field.b_total.is_finite()
            && field.b_total > 0.0
            && (-90.0..=90.0).contains(&field.dip))
    {
        return Err(FitError::InvalidField {
            b_total: field.b_total,
            dip: field.dip,
        });
    }
    design::check_design_for(
        positions,
        opts.order,
        !opts.paper_only,
        mwd_core::SensorSet::only(sensor),
    )?;
    for p in positions {
        let v = match sensor {
            Sensor::Accelerometer => p.g_raw,
            Sensor::Magnetometer => p.b_raw,
        };
        if !v.is_finite() || v.norm() == 0.0 {
            return Err(FitError::BadReading {
                position: p.id.clone(),
                sensor,
            });
        }
    }
    let refs = reference_vectors(positions, field);
    let raw: Vec<Vec3<f64>> = positions
        .iter()
        .map(|p| match sensor {
            Sensor::Accelerometer => p.g_raw,
            Sensor::Magnetometer => p.b_raw,
        })
        .collect();
    let data = TriadData {
        sensor,
        positions,
        layout: Layout {
            order: opts.order,
            full_scale: normalizing_scale(&raw),
        },
        raw,
        reference: refs
            .iter()
            .map(|r| if magnetometer { r.1 } else { r.0 })
            .collect(),
        magnitude: if magnetometer { field.b_total } else { 1.0 },
        gravity: if magnetometer {
            refs.iter().map(|r| r.0).collect()
        } else {
            Vec::new()
        },
    };
    let mut warnings = Vec::new();
    let fitted = triad::fit_triad(&data, opts, &mut warnings, None)?;
    if let Some(w) = mounting_warning(sensor, &fitted.fit.model) {
        warnings.push(w);
    }
    if let Some(w) = design::coverage_warning(positions) {
        warnings.push(w);
    }
    if positions.iter().all(|p| p.samples == 1) {
        warnings.push(
            "one sample per position: repeat readings let the report show their scatter".into(),
        );
    }
    Ok(OneTriadFit {
        sensor,
        fit: fitted.fit,
        fitted_dip_deg: magnetometer.then_some(fitted.dip),
        warnings,
    })
}

/// The words every mounting warning carries (so a front end can pick them out).
pub const MOUNTING_MARK: &str = "mounting or axis-mapping problem";

/// Largest misalignment angle (β, γ) a sensor mounted on the tool's axes can have;
/// beyond it the fit has absorbed a swapped or negated axis.
pub const MOUNTING_LIMIT_DEG: f64 = 45.0;

/// When the fit converged to |β| or |γ| beyond [`MOUNTING_LIMIT_DEG`], the sensor's
/// axes are not the tool's: a warning naming the axis mapping (a stand profile's
/// `tool_x = "…"`) that would remove the rotation, read off the fitted linear map.
pub fn mounting_warning(sensor: Sensor, m: &mwd_core::TriadModel<f64>) -> Option<String> {
    let mis = m.misalignment;
    // α beyond it too: a rotation about the tool axis that large swaps x and y.
    if [mis.alpha, mis.beta, mis.gamma]
        .iter()
        .all(|a| a.abs() <= MOUNTING_LIMIT_DEG)
    {
        return None;
    }
    // tool = R · N · diag(c1 / fs) · raw, to first order in the bias.
    let rn = mis.rotation().mul(&m.non_orthogonality.matrix()).to_rows();
    let gain = m
        .axes
        .map(|a| a.coefficients.get(1).copied().unwrap_or(0.0) / a.full_scale);
    let names = ["X", "Y", "Z"];
    let mut parts = Vec::new();
    let mut keys = Vec::new();
    for (row, tool) in rn.iter().zip(["x", "y", "z"]) {
        let mut best = (0usize, 0.0f64);
        for (j, (r, g)) in row.iter().zip(gain).enumerate() {
            let v = r * g;
            if v.abs() > best.1.abs() {
                best = (j, v);
            }
        }
        let sign = if best.1 < 0.0 { "-" } else { "" };
        let axis = names.get(best.0).copied().unwrap_or("?");
        if !sign.is_empty() || !axis.eq_ignore_ascii_case(tool) {
            parts.push(format!("tool {tool} looks like sensor {sign}{axis}"));
        }
        keys.push(format!("tool_{tool} = \"{sign}{axis}\""));
    }
    Some(format!(
        "{sensor} misalignment α = {:.1}°, β = {:.1}°, γ = {:.1}° (beyond ±{MOUNTING_LIMIT_DEG}°): the sensor's axes \
         are not the tool's, a mounting or axis-mapping problem: {}: use a profile with \
         [{}] {}",
        mis.alpha,
        mis.beta,
        mis.gamma,
        parts.join(", "),
        match sensor {
            Sensor::Accelerometer => "accelerometer",
            Sensor::Magnetometer => "magnetometer",
        },
        keys.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn position(k: u32) -> StandPosition {
        StandPosition {
            id: format!("P{k}"),
            inc: 20.0 * f64::from(k),
            azi: 0.0,
            hs: 90.0 * f64::from(k),
            g_raw: Vec3::new(0.1, 0.2, 0.9),
            b_raw: Vec3::new(1.0, 2.0, 3.0),
            samples: 1,
            g_scatter: None,
            b_scatter: None,
            temp: None,
        }
    }

    const FIELD: FieldReference = FieldReference {
        b_total: 50_000.0,
        dip: 60.0,
        declination: None,
    };

    #[test]
    fn refusals_are_typed_and_name_the_sensor() {
        let four: Vec<StandPosition> = (0..4).map(position).collect();
        let opts = FitOptions::default();
        assert!(matches!(
            fit(&four, &FIELD, &opts),
            Err(FitError::TooFewPositions {
                sensor: Sensor::Accelerometer,
                positions: 4,
                ..
            })
        ));
        let mut six: Vec<StandPosition> = (0..6).map(position).collect();
        six[3].b_raw = Vec3::default();
        assert_eq!(
            fit(&six, &FIELD, &opts),
            Err(FitError::BadReading {
                position: "P3".into(),
                sensor: Sensor::Magnetometer
            })
        );
        let bad_field = FieldReference {
            b_total: -1.0,
            ..FIELD
        };
        assert!(matches!(
            fit(&six, &bad_field, &opts),
            Err(FitError::InvalidField { .. })
        ));
        let order4 = FitOptions { order: 4, ..opts };
        assert_eq!(fit(&six, &FIELD, &order4), Err(FitError::Order(4)));
    }
}
