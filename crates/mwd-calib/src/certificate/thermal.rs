//! The certificate of a fit over temperature plateaus (DESIGN.md "Calibration
//! certificate", thermal): the same certificate as a single-temperature fit's,
//! with the model at its reference temperature (τ = 0) as `triads`, every position
//! corrected at its own temperature by the model as the blob stores it, and the
//! [`Thermal`] section (drift polynomials with σ, plateaus, cross-validation).

use super::{
    build, parameter_named, Context, CrossValidation, DriftCoefficient, HeldOut, Plateau,
    PlateauCoefficient, Thermal, ThermalDegrees, ThermalTriad,
};
use super::{Certificate, Position};
use crate::fit::{FitOptions, ParamEstimate, Parameter, ProbeFit, ThermalFit, TriadFit};
use crate::read::stand::StandData;
use crate::report::{self, Spec};
use crate::Sensor;
use mwd_core::thermal::{Drift, ThermalProbeModel, ThermalTriadModel};
use mwd_core::TriadModel;

/// A parameter's drift in a thermal triad model, by its certificate name.
pub(crate) fn drift_of(m: &ThermalTriadModel<f64>, name: &str) -> Option<Drift<f64>> {
    Some(match parameter_named(name)? {
        Parameter::Coefficient { axis, power } => *m
            .axes
            .get(axis as usize)?
            .coefficients
            .get(usize::from(power))?,
        Parameter::WXy => m.non_orthogonality.w_xy,
        Parameter::WXz => m.non_orthogonality.w_xz,
        Parameter::WYz => m.non_orthogonality.w_yz,
        Parameter::Alpha => m.misalignment.alpha,
        Parameter::Beta => m.misalignment.beta,
        Parameter::Gamma => m.misalignment.gamma,
        Parameter::LocalDip => return None,
    })
}

/// A plain parameter's value in a triad model.
fn value_of(m: &TriadModel<f64>, name: Parameter) -> Option<f64> {
    Some(match name {
        Parameter::Coefficient { axis, power } => *m
            .axes
            .get(axis as usize)?
            .coefficients
            .get(usize::from(power))?,
        Parameter::WXy => m.non_orthogonality.w_xy,
        Parameter::WXz => m.non_orthogonality.w_xz,
        Parameter::WYz => m.non_orthogonality.w_yz,
        Parameter::Alpha => m.misalignment.alpha,
        Parameter::Beta => m.misalignment.beta,
        Parameter::Gamma => m.misalignment.gamma,
        Parameter::LocalDip => return None,
    })
}

/// The model at τ = 0 as a plain fit: the τ⁰ coefficients (exact in the blob) with
/// their σ, so the single-temperature certificate's code reports it unchanged.
fn reference_fit(t: &ThermalFit, stored: &ThermalProbeModel<f64>) -> ProbeFit {
    let triad = |sensor: Sensor, m: &ThermalTriadModel<f64>| {
        let model = m.at_tau(0.0);
        let parameters = t
            .parameters
            .iter()
            .filter(|e| {
                e.parameter.sensor == sensor
                    && e.parameter.power == 0
                    && e.parameter.name != Parameter::LocalDip
            })
            .map(|e| ParamEstimate {
                name: e.parameter.name,
                value: value_of(&model, e.parameter.name).unwrap_or(e.value),
                sigma: Some(e.sigma),
            })
            .collect();
        TriadFit {
            model,
            parameters,
            stages: t
                .stages
                .iter()
                .filter(|s| s.sensor == sensor)
                .cloned()
                .collect(),
            // Q1 and Q2 are the per-plateau fits' measures; the certificate shows
            // neither.
            q1: 0.0,
            q2: 0.0,
        }
    };
    ProbeFit {
        accelerometer: triad(Sensor::Accelerometer, &stored.accelerometer),
        magnetometer: triad(Sensor::Magnetometer, &stored.magnetometer),
        fitted_dip_deg: t.fitted_dip_deg,
        warnings: t.warnings.clone(),
    }
}

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// Max |ΔINC| and |ΔAZ| of positions' `pick`ed errors (0 without any).
pub(crate) fn maxima<'a>(
    positions: impl Iterator<Item = &'a Position> + Clone,
    pick: impl Fn(&Position) -> Option<super::Deltas>,
) -> (f64, f64) {
    (
        max_abs(positions.clone().filter_map(|p| pick(p).map(|d| d.inc_deg))),
        max_abs(positions.filter_map(|p| pick(p).and_then(|d| d.azi_deg))),
    )
}

/// The index of the position with the largest |error| `f` picks after correction
/// (the last of equal ones, as the verdict's `max_by`).
pub(crate) fn argmax_index(
    positions: &[Position],
    f: impl Fn(&Position) -> Option<f64>,
) -> Option<usize> {
    positions
        .iter()
        .enumerate()
        .filter_map(|(i, p)| f(p).map(|v| (v.abs(), i)))
        .max_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(_, i)| i)
}

/// The certificate of the thermal fit `t` of `stand` (its positions, in order),
/// with `stored` the model as the blob stores it (drift terms rounded to `f32`):
/// what the probe will run is what the certificate shows.
#[allow(clippy::too_many_arguments)]
pub fn build_thermal(
    input: &str,
    probe_id: &str,
    stand: &StandData,
    t: &ThermalFit,
    stored: &ThermalProbeModel<f64>,
    opts: &FitOptions,
    spec: Spec,
    ctx: Context,
) -> Certificate {
    let reference = reference_fit(t, stored);
    let mid = stored.range.mid();
    let r = report::build_with(input, probe_id, stand, &reference, opts, spec, |p| {
        stored.at(p.temp.unwrap_or(mid)).0
    });
    let mut c = build(&r, ctx);
    let mut plateau_of = vec![None; c.positions.len()];
    for (k, p) in t.plateaus.iter().enumerate() {
        for i in &p.positions {
            if let Some(slot) = plateau_of.get_mut(*i) {
                *slot = Some(k);
            }
        }
    }
    for ((p, s), k) in c
        .positions
        .iter_mut()
        .zip(&stand.positions)
        .zip(&plateau_of)
    {
        p.temp_c = s.temp;
        p.plateau = *k;
    }
    let d = &t.degrees;
    let degrees = ThermalDegrees {
        offsets: d.offsets,
        scales: d.scales,
        higher: d.higher,
        non_orthogonality: d.non_orthogonality,
        misalignment: d.misalignment,
    };
    let triads = [
        (Sensor::Accelerometer, &stored.accelerometer),
        (Sensor::Magnetometer, &stored.magnetometer),
    ]
    .into_iter()
    .map(|(sensor, m)| ThermalTriad {
        sensor: sensor.to_string(),
        full_scale: m.axes.map(|a| a.full_scale),
        coefficients: reference
            .triad(sensor)
            .parameters
            .iter()
            .map(|pe| {
                let name = pe.name.to_string();
                let degree = degrees.of(&name).unwrap_or(0);
                let drift = drift_of(m, &name).unwrap_or([f64::NAN; 4]);
                let sigma = |k: usize| {
                    t.parameters
                        .iter()
                        .find(|e| {
                            e.parameter.sensor == sensor
                                && e.parameter.name == pe.name
                                && usize::from(e.parameter.power) == k
                        })
                        .map_or(f64::NAN, |e| e.sigma)
                };
                DriftCoefficient {
                    name,
                    meaning: pe.name.meaning().to_string(),
                    unit: pe.name.unit(sensor).to_string(),
                    degree,
                    terms: drift.iter().take(degree + 1).copied().collect(),
                    sigmas: (0..=degree).map(sigma).collect(),
                }
            })
            .collect(),
    })
    .collect();
    let plateaus = t
        .plateaus
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mine = || c.positions.iter().filter(move |x| x.plateau == Some(k));
            let (before_inc, before_azi) = maxima(mine(), |x| x.before);
            let (inc, azi) = maxima(mine(), |x| x.after);
            // The plateau's own fit at its positions, azimuth where the certificate
            // has one (off vertical).
            let own = p.fit.model();
            let subset: Vec<_> = p
                .positions
                .iter()
                .filter_map(|i| stand.positions.get(*i).cloned())
                .collect();
            let own_errors = crate::fit::errors_with(&subset, |_| own);
            let own_inc = max_abs(own_errors.iter().flatten().map(|e| e.inc));
            let own_azi = max_abs(
                subset
                    .iter()
                    .zip(&own_errors)
                    .filter(|(s, _)| s.inc > 0.5 && s.inc < 179.5)
                    .filter_map(|(_, e)| e.and_then(|e| e.azi)),
            );
            let coefficients = [
                (
                    Sensor::Accelerometer,
                    &p.fit.accelerometer,
                    &stored.accelerometer,
                ),
                (
                    Sensor::Magnetometer,
                    &p.fit.magnetometer,
                    &stored.magnetometer,
                ),
            ]
            .into_iter()
            .flat_map(|(sensor, tf, m)| {
                tf.parameters.iter().map(move |pe| {
                    // c_k per normalized reading: to the thermal model's full scale,
                    // c_k·(fs / fs_plateau)^k.
                    let factor = match pe.name {
                        Parameter::Coefficient { axis, power } => {
                            let (fs, fp) = (
                                m.axes.get(axis as usize).map_or(1.0, |a| a.full_scale),
                                tf.model
                                    .axes
                                    .get(axis as usize)
                                    .map_or(1.0, |a| a.full_scale),
                            );
                            (fs / fp).powi(i32::from(power))
                        }
                        _ => 1.0,
                    };
                    PlateauCoefficient {
                        sensor: sensor.to_string(),
                        name: pe.name.to_string(),
                        value: pe.value * factor,
                        sigma: pe.sigma.map(|s| s * factor),
                    }
                })
            })
            .collect();
            Plateau {
                temp_c: p.temp_c,
                min_c: p.min_c,
                max_c: p.max_c,
                positions: p.positions.len(),
                before_max_inc_deg: before_inc,
                before_max_azi_deg: before_azi,
                own_max_inc_deg: own_inc,
                own_max_azi_deg: own_azi,
                max_inc_deg: inc,
                max_azi_deg: azi,
                coefficients,
            }
        })
        .collect();
    let (how, checks) = match &t.degree_choice {
        Some(dc) => (dc.how.clone(), dc.checks.clone()),
        None => ("given".to_string(), Vec::new()),
    };
    let cross_validation = checks
        .iter()
        .map(|chk| CrossValidation {
            degree: chk.degree,
            held_out: chk
                .held_out
                .iter()
                .map(|h| HeldOut {
                    temp_c: h.temp_c,
                    positions: h.positions,
                    interior: h.interior,
                    max_inc_deg: h.max_inc_deg,
                    max_azi_deg: h.max_azi_deg,
                    rms_pointing_deg: h.rms_pointing_deg,
                })
                .collect(),
            score_deg: chk.score_deg,
        })
        .collect();
    let plateau_at = |i: Option<usize>| i.and_then(|i| c.positions.get(i)).and_then(|p| p.plateau);
    let max_inc_plateau = plateau_at(argmax_index(&c.positions, |p| p.after.map(|d| d.inc_deg)));
    let max_azi_plateau = plateau_at(argmax_index(&c.positions, |p| {
        p.after.and_then(|d| d.azi_deg)
    }));
    c.thermal = Some(Thermal {
        range_c: [stored.range.min(), stored.range.max()],
        reference_temp_c: mid,
        half_range_c: stored.range.half(),
        degrees,
        degree_choice: how,
        cross_validation,
        triads,
        plateaus,
        max_inc_plateau,
        max_azi_plateau,
    });
    c
}
