//! One triad's fit, stage by stage: closed-form start, Q1, the scale, Q2, and
//! (unless the paper's method alone is asked for) the refinement.

use super::cost::{corrected, magnitude_spread, TriadData, Weights};
use super::start::linear_start;
use super::{FitError, FitOptions, ParamEstimate, Parameter, Stage, StageReport, TriadFit};
use crate::solve::optimize::{levenberg_marquardt, nelder_mead, Run};
use crate::solve::uncertainty::{robust_covariance, sensitivity, sigmas_of};
use mwd_core::blob::Sensor;
use nalgebra::DMatrix;

impl TriadData<'_> {
    fn report(&self, stage: Stage, run: Run, degrees_of_freedom: Option<usize>) -> StageReport {
        StageReport {
            sensor: self.sensor,
            stage,
            cost_start: run.cost_start,
            cost_end: run.cost_end,
            iterations: run.iterations,
            hit_iteration_limit: run.hit_iteration_limit,
            degrees_of_freedom,
        }
    }

    fn optimizer_error(&self, stage: Stage) -> impl Fn(String) -> FitError {
        let sensor = self.sensor;
        move |message| FitError::Optimizer {
            sensor,
            stage,
            message,
        }
    }

    /// The dip the magnetometer's Q2 holds its field to (unused by the accelerometer).
    fn dip_of(&self, p: &[f64]) -> f64 {
        match self.sensor {
            Sensor::Accelerometer => 0.0,
            Sensor::Magnetometer => self.mean_dip(&self.layout.model(p)),
        }
    }
}

/// Q1: linearization + non-orthogonality (rotation does not change magnitudes),
/// minimizing the relative Q1 over the first `lin + 3` parameters of `p`.
fn q1_stage(
    data: &TriadData<'_>,
    p: &mut [f64],
    scales: &[f64],
    max_iters: u64,
) -> Result<StageReport, FitError> {
    let layout = data.layout;
    let q1_idx: Vec<usize> = (0..layout.lin_len() + 3).collect();
    let base = p.to_vec();
    let q1_cost = |x: &[f64]| {
        let mut full = base.clone();
        for (k, v) in q1_idx.iter().zip(x) {
            if let Some(f) = full.get_mut(*k) {
                *f = *v;
            }
        }
        data.q1_relative(&layout.model(&full))
    };
    let x0: Vec<f64> = q1_idx.iter().filter_map(|k| p.get(*k).copied()).collect();
    let s0: Vec<f64> = q1_idx
        .iter()
        .filter_map(|k| scales.get(*k).copied())
        .collect();
    let (x, run) =
        nelder_mead(q1_cost, &x0, &s0, max_iters).map_err(data.optimizer_error(Stage::Q1))?;
    for (k, v) in q1_idx.iter().zip(&x) {
        if let Some(f) = p.get_mut(*k) {
            *f = *v;
        }
    }
    Ok(data.report(Stage::Q1, run, None))
}

/// Fixes the overall scale Q1 leaves free: the RMS magnitude DP becomes the
/// reference magnitude.
fn fix_scale(data: &TriadData<'_>, p: &mut [f64]) -> Result<(), FitError> {
    let d = data.magnitudes(&data.layout.model(p));
    let dp = magnitude_spread(&d).0.sqrt();
    if !(dp.is_finite() && dp > 0.0) {
        return Err(FitError::MagnitudesVanish {
            sensor: data.sensor,
        });
    }
    for c in p.iter_mut().take(data.layout.lin_len()) {
        *c *= data.magnitude / dp;
    }
    Ok(())
}

/// Q2: the misalignment angles, the last three parameters of `p`.
fn q2_stage(data: &TriadData<'_>, p: &mut [f64], max_iters: u64) -> Result<StageReport, FitError> {
    let layout = data.layout;
    let first = layout.lin_len() + 3;
    let base = p.to_vec();
    let q2_cost = |x: &[f64]| {
        let mut full = base.clone();
        for (k, v) in x.iter().enumerate() {
            if let Some(f) = full.get_mut(first + k) {
                *f = *v;
            }
        }
        let m = layout.model(&full);
        data.q2(&m, data.dip_of(&full))
    };
    let x0: Vec<f64> = p.iter().skip(first).copied().collect();
    let (x, run) = nelder_mead(q2_cost, &x0, &[0.05; 3], max_iters)
        .map_err(data.optimizer_error(Stage::Q2))?;
    for (k, v) in x.iter().enumerate() {
        if let Some(f) = p.get_mut(first + k) {
            *f = *v;
        }
    }
    Ok(data.report(Stage::Q2, run, None))
}

/// What the refinement found.
struct Refined {
    p: Vec<f64>,
    dip: f64,
    sigmas: Vec<f64>,
    covariance: DMatrix<f64>,
    report: StageReport,
}

/// The accelerometer's fit as the magnetometer's refinement sees it: its corrected
/// gravity is an estimate, so its parameters' uncertainty carries into the
/// magnetometer's (a toolface offset of the accelerometer reads as one of the
/// magnetometer).
pub(crate) struct Upstream<'a> {
    /// The accelerometer's data.
    pub(crate) data: &'a TriadData<'a>,
    /// Its fitted parameters (the layout's order).
    pub(crate) params: Vec<f64>,
    /// Their covariance.
    pub(crate) covariance: DMatrix<f64>,
}

/// The residual index `i`'s stand position: magnitudes first (one per position),
/// then two angle residuals per position.
fn position_of(i: usize, positions: usize) -> usize {
    if i < positions {
        i
    } else {
        (i - positions) / 2
    }
}

/// Levenberg–Marquardt over every parameter at once (the magnetometer's local dip as
/// a last one), each residual divided by its noise; the Jacobian at the optimum
/// gives the uncertainties.
fn refine(
    data: &TriadData<'_>,
    opts: &FitOptions,
    p: &[f64],
    scales: &[f64],
    dip: f64,
    upstream: Option<&Upstream<'_>>,
) -> Result<Refined, FitError> {
    let layout = data.layout;
    let weights = Weights {
        magnitude: match data.sensor {
            Sensor::Accelerometer => opts.accel_sigma_g,
            Sensor::Magnetometer => opts.mag_sigma_nt,
        },
        angle: opts.dial_sigma_deg,
    };
    let with_dip = data.sensor == Sensor::Magnetometer;
    let residuals = |q: &[f64]| -> Vec<f64> {
        let (params, dip) = match q.split_last() {
            Some((dip, params)) if with_dip => (params, *dip),
            _ => (q, 0.0),
        };
        data.weighted_residuals(&layout.model(params), dip, weights)
    };
    let mut q = p.to_vec();
    let mut qs = scales.to_vec();
    if with_dip {
        q.push(dip);
        qs.push(0.05);
    }
    let (q_opt, j, run) = levenberg_marquardt(residuals, &q, &qs, 200);
    let (m, n) = j.shape();
    let report = data.report(Stage::Refinement, run, Some(m.saturating_sub(n)));
    let n_pos = data.positions.len();
    let r_opt = residuals(&q_opt);
    let mut covariance =
        robust_covariance(&j, &r_opt, |i| position_of(i, n_pos), n_pos).map_err(|k| {
            let mut names = layout.names();
            names.push(Parameter::LocalDip);
            FitError::Unidentifiable {
                sensor: data.sensor,
                parameter: names.get(k).copied().unwrap_or(Parameter::LocalDip),
            }
        })?;
    if let Some(up) = upstream {
        // The magnetometer's residuals through gravity corrected by other
        // accelerometer parameters: the accelerometer's covariance carried over.
        let residuals_with = |a: &[f64]| -> Vec<f64> {
            let shifted = TriadData {
                sensor: data.sensor,
                positions: data.positions,
                raw: data.raw.clone(),
                reference: data.reference.clone(),
                magnitude: data.magnitude,
                gravity: corrected(&up.data.layout.model(a), &up.data.raw),
                layout: data.layout,
            };
            let (params, dip) = match q_opt.split_last() {
                Some((dip, params)) if with_dip => (params, *dip),
                _ => (q_opt.as_slice(), 0.0),
            };
            shifted.weighted_residuals(&layout.model(params), dip, weights)
        };
        let scales = up.data.layout.scales(&up.params);
        if let Some(d) = sensitivity(&j, &up.params, &scales, residuals_with) {
            covariance += &d * &up.covariance * d.transpose();
        }
    }
    let sigmas = sigmas_of(&covariance);
    Ok(Refined {
        p: q_opt.iter().take(layout.len()).copied().collect(),
        dip: if with_dip {
            q_opt.last().copied().unwrap_or(dip)
        } else {
            dip
        },
        sigmas,
        covariance,
        report,
    })
}

/// A parameter known worse than this is a sign the stand design is weak.
fn loose_parameter_warnings(
    sensor: Sensor,
    names: &[Parameter],
    sigmas: &[f64],
    values: &[f64],
    warnings: &mut Vec<String>,
) {
    for ((name, s), v) in names.iter().zip(sigmas).zip(values) {
        let loose = match name {
            Parameter::Alpha | Parameter::Beta | Parameter::Gamma | Parameter::LocalDip => {
                *s > 0.05
            }
            Parameter::WXy | Parameter::WXz | Parameter::WYz => *s > 1e-3,
            _ => false,
        };
        if loose {
            warnings.push(format!(
                "{sensor} {name} = {v:.5} is poorly determined (σ {s:.2e}): add positions at more toolfaces and inclinations"
            ));
        }
    }
}

/// What [`fit_triad`] gives back: the fit, the dip it settled on (magnetometer)
/// and the refinement's covariance of the layout's parameters (and the dip).
pub(crate) struct FittedTriad {
    pub(crate) fit: TriadFit,
    pub(crate) dip: f64,
    pub(crate) params: Vec<f64>,
    pub(crate) covariance: Option<DMatrix<f64>>,
}

/// Fits one triad; the magnetometer's takes the accelerometer's fit as `upstream`.
pub(crate) fn fit_triad(
    data: &TriadData<'_>,
    opts: &FitOptions,
    warnings: &mut Vec<String>,
    upstream: Option<&Upstream<'_>>,
) -> Result<FittedTriad, FitError> {
    let layout = data.layout;
    let mut p = layout.params(&linear_start(data)?);
    let scales = layout.scales(&p);
    let mut stages = vec![q1_stage(data, &mut p, &scales, opts.max_iters)?];
    fix_scale(data, &mut p)?;
    stages.push(q2_stage(data, &mut p, opts.max_iters)?);
    let mut dip = data.dip_of(&p);
    let names = layout.names();
    let mut sigmas: Vec<Option<f64>> = vec![None; layout.len()];
    let mut covariance = None;
    if !opts.paper_only {
        let r = refine(data, opts, &p, &scales, dip, upstream)?;
        covariance = Some(r.covariance);
        stages.push(r.report);
        (p, dip) = (r.p, r.dip);
        for (s, v) in sigmas.iter_mut().zip(&r.sigmas) {
            *s = Some(*v);
        }
        loose_parameter_warnings(data.sensor, &names, &r.sigmas, &p, warnings);
    }
    let model = layout.model(&p);
    if let Some(field) = model.invalid_field() {
        return Err(FitError::Unusable {
            sensor: data.sensor,
            field,
        });
    }
    for s in &stages {
        if s.hit_iteration_limit {
            warnings.push(format!(
                "{} stopped at its iteration limit ({} iterations)",
                s.name(),
                s.iterations
            ));
        }
    }
    let params = p.clone();
    let parameters = names
        .into_iter()
        .zip(p)
        .zip(sigmas)
        .map(|((name, value), sigma)| ParamEstimate { name, value, sigma })
        .collect();
    let fit = TriadFit {
        q1: data.q1(&model),
        q2: data.q2(&model, dip),
        model,
        parameters,
        stages,
    };
    Ok(FittedTriad {
        fit,
        dip,
        params,
        covariance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::read::stand::StandPosition;
    use crate::solve::layout::Layout;
    use mwd_core::{
        ideal_vectors, AxisPolynomial, EarthField, Misalignment, NonOrthogonality, Orientation,
        TriadCorrection, TriadModel, Vec3,
    };

    #[test]
    fn the_linear_start_recovers_an_exact_affine_sensor() {
        // An order-1 triad seen at 12 orientations without noise: the closed form
        // alone gives back its parameters.
        let truth = TriadModel {
            axes: [
                AxisPolynomial {
                    full_scale: 1.0,
                    coefficients: [0.01, 1.02, 0.0, 0.0],
                },
                AxisPolynomial {
                    full_scale: 1.0,
                    coefficients: [-0.02, 0.98, 0.0, 0.0],
                },
                AxisPolynomial {
                    full_scale: 1.0,
                    coefficients: [0.005, 1.01, 0.0, 0.0],
                },
            ],
            non_orthogonality: NonOrthogonality {
                w_xy: 0.003,
                w_xz: -0.002,
                w_yz: 0.004,
            },
            misalignment: Misalignment {
                alpha: 0.4,
                beta: -0.3,
                gamma: 0.2,
            },
        };
        let c = TriadCorrection::new(&truth);
        let mut positions = Vec::new();
        let mut raw = Vec::new();
        let mut reference = Vec::new();
        for k in 0..12 {
            let o = Orientation {
                inclination: 15.0 * f64::from(k) + 5.0,
                azimuth: 0.0,
                toolface: 97.0 * f64::from(k),
            };
            let (g, _) = ideal_vectors(o, EarthField::DAGANG);
            raw.push(c.sense(g).unwrap());
            reference.push(g);
            positions.push(StandPosition {
                id: k.to_string(),
                inc: o.inclination,
                azi: 0.0,
                hs: o.toolface,
                g_raw: Vec3::default(),
                b_raw: Vec3::default(),
                samples: 1,
                g_scatter: None,
                b_scatter: None,
                temp: None,
            });
        }
        let layout = Layout {
            order: 1,
            full_scale: 1.0,
        };
        let data = TriadData {
            sensor: Sensor::Accelerometer,
            positions: &positions,
            raw,
            reference,
            magnitude: 1.0,
            gravity: Vec::new(),
            layout,
        };
        let m = linear_start(&data).unwrap();
        let (a, b) = (layout.params(&m), layout.params(&truth));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-9, "{a:?}\n{b:?}");
        }
    }
}
