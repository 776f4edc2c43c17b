//! The costs the stages minimize: the paper's Q1 (magnitude constancy) and Q2
//! (angle misfit), and the refinement's noise-weighted residuals.
//!
//! Costs never return NaN or infinity (argmin's Nelder–Mead cannot cope): a
//! non-finite value becomes a large finite penalty.

use crate::read::stand::StandPosition;
use crate::solve::layout::Layout;
use crate::solve::optimize::{finite_or_penalty, PENALTY};
use mwd_core::blob::Sensor;
use mwd_core::{angle_difference, Survey, TriadCorrection, TriadModel, Vec3};

/// The data of one triad's fit.
pub(crate) struct TriadData<'a> {
    pub(crate) sensor: Sensor,
    pub(crate) positions: &'a [StandPosition],
    pub(crate) raw: Vec<Vec3<f64>>,
    /// Reference vectors (accelerometer: gravity; magnetometer: field).
    pub(crate) reference: Vec<Vec3<f64>>,
    /// The reference magnitude (1 g; Btotal).
    pub(crate) magnitude: f64,
    /// Corrected gravity at each position (magnetometer fit only).
    pub(crate) gravity: Vec<Vec3<f64>>,
    pub(crate) layout: Layout,
}

/// The noise the refinement divides its residuals by.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Weights {
    /// Of a magnitude, output units.
    pub(crate) magnitude: f64,
    /// Of an angle, degrees.
    pub(crate) angle: f64,
}

pub(crate) fn corrected(model: &TriadModel<f64>, raw: &[Vec3<f64>]) -> Vec<Vec3<f64>> {
    let c = TriadCorrection::new(model);
    raw.iter().map(|r| c.correct(*r)).collect()
}

/// The corrected magnitudes' mean square `DP²` and their absolute Q1
/// `Σ (D_i − DP)² / N`.
pub(crate) fn magnitude_spread(d: &[f64]) -> (f64, f64) {
    let n = d.len() as f64;
    let dp2 = d.iter().map(|x| x * x).sum::<f64>() / n;
    let dp = dp2.sqrt();
    (dp2, d.iter().map(|x| (x - dp).powi(2)).sum::<f64>() / n)
}

impl TriadData<'_> {
    /// The corrected magnitudes `D_i`.
    pub(crate) fn magnitudes(&self, model: &TriadModel<f64>) -> Vec<f64> {
        corrected(model, &self.raw)
            .iter()
            .map(|v| v.norm())
            .collect()
    }

    /// Q1 relative to `DP²`, so it does not depend on the overall scale (the Q1
    /// stage's cost).
    pub(crate) fn q1_relative(&self, model: &TriadModel<f64>) -> f64 {
        let (dp2, q1) = magnitude_spread(&self.magnitudes(model));
        finite_or_penalty(q1 / dp2)
    }

    /// Q1 in output units² (the reported Q1).
    pub(crate) fn q1(&self, model: &TriadModel<f64>) -> f64 {
        magnitude_spread(&self.magnitudes(model)).1
    }

    /// Angle residuals in degrees: accelerometer ΔINC and sin(INC)·ΔHS;
    /// magnetometer sin(INC)·ΔAZ and the dip's deviation from `dip`.
    pub(crate) fn angle_residuals(&self, model: &TriadModel<f64>, dip: f64, out: &mut Vec<f64>) {
        let v = corrected(model, &self.raw);
        for (i, (p, x)) in self.positions.iter().zip(&v).enumerate() {
            let sin_i = p.inc.to_radians().sin();
            match self.sensor {
                Sensor::Accelerometer => match Survey::from_vectors(*x, Vec3::new(1.0, 0.0, 0.0)) {
                    Ok(s) => {
                        out.push(s.inclination - p.inc);
                        out.push(
                            s.gravity_toolface
                                .map_or(0.0, |t| sin_i * angle_difference(t, p.hs)),
                        );
                    }
                    Err(_) => out.extend([PENALTY.sqrt(), PENALTY.sqrt()]),
                },
                Sensor::Magnetometer => {
                    match self.gravity.get(i).map(|g| Survey::from_vectors(*g, *x)) {
                        Some(Ok(s)) => {
                            out.push(
                                s.azimuth
                                    .map_or(0.0, |a| sin_i * angle_difference(a, p.azi)),
                            );
                            out.push(s.dip - dip);
                        }
                        _ => out.extend([PENALTY.sqrt(), PENALTY.sqrt()]),
                    }
                }
            }
        }
    }

    /// The mean dip of the corrected field against the corrected gravity.
    pub(crate) fn mean_dip(&self, model: &TriadModel<f64>) -> f64 {
        let v = corrected(model, &self.raw);
        let dips: Vec<f64> = self
            .gravity
            .iter()
            .zip(&v)
            .filter_map(|(g, b)| Survey::from_vectors(*g, *b).ok().map(|s| s.dip))
            .collect();
        dips.iter().sum::<f64>() / dips.len().max(1) as f64
    }

    /// Q2: the squared angle residuals summed, per position, degrees².
    pub(crate) fn q2(&self, model: &TriadModel<f64>, dip: f64) -> f64 {
        let mut r = Vec::new();
        self.angle_residuals(model, dip, &mut r);
        finite_or_penalty(r.iter().map(|x| x * x).sum::<f64>() / self.positions.len() as f64)
    }

    /// The refinement's residuals: each magnitude's deviation and each angle
    /// residual divided by its noise.
    pub(crate) fn weighted_residuals(
        &self,
        model: &TriadModel<f64>,
        dip: f64,
        w: Weights,
    ) -> Vec<f64> {
        let mut r: Vec<f64> = corrected(model, &self.raw)
            .iter()
            .map(|v| (v.norm() - self.magnitude) / w.magnitude)
            .collect();
        let mut a = Vec::new();
        self.angle_residuals(model, dip, &mut a);
        r.extend(a.iter().map(|x| x / w.angle));
        r.iter()
            .map(|x| if x.is_finite() { *x } else { PENALTY.sqrt() })
            .collect()
    }
}
