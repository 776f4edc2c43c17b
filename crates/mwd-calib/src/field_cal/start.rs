//! The closed-form starts of a field calibration, so Levenberg–Marquardt starts
//! near the answer: per triad an algebraic ellipsoid fit to the raw readings
//! (bias, scale and non-orthogonality, no rotation) or a sphere fit (bias and one
//! scale), then each shot's orientation from its start-corrected gravity and
//! field. Both are free of the readings' scale: they work on readings divided by
//! their largest, and the magnitude is imposed afterwards.
//!
//! The small dense matrices here are indexed directly: every index is bounded by
//! the dimensions the same function gave the matrix, never by input data.
#![allow(clippy::indexing_slicing)]

use super::problem::vector;
use crate::solve::layout::Layout;
use mwd_core::{AxisPolynomial, Misalignment, NonOrthogonality, TriadModel, Vec3};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// The triad model (no rotation) whose corrected readings have magnitude
/// `magnitude`, from the quadric `rᵀ·M·r + 2·vᵀ·r = 1` through the normalized
/// readings `r = raw / full_scale`; `None` when they do not outline an ellipsoid.
pub(crate) fn ellipsoid(
    raw: &[Vec3<f64>],
    layout: Layout,
    magnitude: f64,
) -> Option<TriadModel<f64>> {
    let fs = layout.full_scale;
    let n = raw.len();
    let mut x = DMatrix::<f64>::zeros(n, 9);
    for (i, r) in raw.iter().enumerate() {
        let (a, b, c) = (r.x / fs, r.y / fs, r.z / fs);
        let row = [
            a * a,
            b * b,
            c * c,
            2.0 * a * b,
            2.0 * a * c,
            2.0 * b * c,
            2.0 * a,
            2.0 * b,
            2.0 * c,
        ];
        for (j, v) in row.into_iter().enumerate() {
            x[(i, j)] = v;
        }
    }
    let svd = x.svd(true, true);
    // Readings in a plane (or too few) leave the quadric undetermined.
    let sv = &svd.singular_values;
    if sv.len() < 9 || sv.min().is_nan() || sv.min() <= 1e-10 * sv.max() {
        return None;
    }
    let u = svd.solve(&DVector::from_element(n, 1.0), 0.0).ok()?;
    let m = Matrix3::new(u[0], u[3], u[4], u[3], u[1], u[5], u[4], u[5], u[2]);
    let v = Vector3::new(u[6], u[7], u[8]);
    let center = -(m.try_inverse()? * v);
    let k = 1.0 + center.dot(&(m * center));
    if !(k.is_finite() && k > 0.0) {
        return None;
    }
    let q = m / k;
    // Q = LᵀL with L lower triangular: the Cholesky factor of the reversed matrix,
    // reversed back (J·Q·J = C·Cᵀ ⇒ L = J·Cᵀ·J).
    let j = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let c = (j * q * j).cholesky()?.l();
    let l = j * c.transpose() * j * magnitude;
    let gain = [l[(0, 0)], l[(1, 1)], l[(2, 2)]];
    if gain.iter().any(|g| !(g.is_finite() && *g > 0.0)) {
        return None;
    }
    let axis = |k: usize| {
        let mut coefficients = [0.0; 4];
        coefficients[0] = -gain[k] * center[k];
        coefficients[1] = gain[k];
        AxisPolynomial {
            full_scale: fs,
            coefficients,
        }
    };
    Some(TriadModel {
        axes: [axis(0), axis(1), axis(2)],
        non_orthogonality: NonOrthogonality {
            w_xy: -l[(1, 0)] / gain[0],
            w_xz: l[(2, 0)] / gain[0],
            w_yz: -l[(2, 1)] / gain[1],
        },
        misalignment: Misalignment::default(),
    })
}

/// The triad model (no rotation, no non-orthogonality, one gain) whose
/// corrected readings have magnitude `magnitude`, from the sphere
/// `|r|² = 2·c·r + d` through the normalized readings: linear in (c, d), so it
/// exists for any readings that are not in a plane, whatever their scale and
/// however unevenly they cover the sphere (where the nine-term quadric of
/// [`ellipsoid`] can come out a hyperboloid). `None` for readings in a plane.
pub(crate) fn sphere(raw: &[Vec3<f64>], layout: Layout, magnitude: f64) -> Option<TriadModel<f64>> {
    let fs = layout.full_scale;
    let n = raw.len();
    let mut x = DMatrix::<f64>::zeros(n, 4);
    let mut y = DVector::<f64>::zeros(n);
    for (i, r) in raw.iter().enumerate() {
        let (a, b, c) = (r.x / fs, r.y / fs, r.z / fs);
        x[(i, 0)] = 2.0 * a;
        x[(i, 1)] = 2.0 * b;
        x[(i, 2)] = 2.0 * c;
        x[(i, 3)] = 1.0;
        y[i] = a * a + b * b + c * c;
    }
    let svd = x.svd(true, true);
    let sv = &svd.singular_values;
    if sv.len() < 4 || sv.min().is_nan() || sv.min() <= 1e-10 * sv.max() {
        return None;
    }
    let u = svd.solve(&y, 0.0).ok()?;
    let center = Vector3::new(u[0], u[1], u[2]);
    let radius2 = u[3] + center.norm_squared();
    if !(radius2.is_finite() && radius2 > 0.0) {
        return None;
    }
    let gain = magnitude / radius2.sqrt();
    let axis = |k: usize| {
        let mut coefficients = [0.0; 4];
        coefficients[0] = -gain * center[k];
        coefficients[1] = gain;
        AxisPolynomial {
            full_scale: fs,
            coefficients,
        }
    };
    Some(TriadModel {
        axes: [axis(0), axis(1), axis(2)],
        non_orthogonality: NonOrthogonality::default(),
        misalignment: Misalignment::default(),
    })
}

/// The orientation (Earth north-east-down → tool frame) that gravity `g` and
/// field `b` in the tool frame imply: the Earth's axes are the columns. `None`
/// when the two are parallel or vanish.
pub(crate) fn orientation(g: Vec3<f64>, b: Vec3<f64>) -> Option<Matrix3<f64>> {
    let d = vector(g).try_normalize(1e-300)?;
    let e = d.cross(&vector(b)).try_normalize(1e-12 * b.norm())?;
    let n = e.cross(&d);
    let q = Matrix3::from_columns(&[n, e, d]);
    q.iter().all(|x| x.is_finite()).then_some(q)
}

/// The rotation angle about the tool axis that takes `from` nearest to `to`
/// (both Earth → tool), radians.
pub(crate) fn roll_between(from: &Matrix3<f64>, to: &Matrix3<f64>) -> f64 {
    let m = to * from.transpose();
    m[(1, 0)].atan2(m[(0, 0)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use mwd_core::TriadCorrection;

    #[test]
    fn the_ellipsoid_fit_recovers_an_unrotated_affine_triad() {
        let truth = TriadModel {
            axes: [
                AxisPolynomial::linear(2.0, 0.02, 1.9),
                AxisPolynomial::linear(2.0, -0.01, 2.1),
                AxisPolynomial::linear(2.0, 0.03, 2.02),
            ],
            non_orthogonality: NonOrthogonality {
                w_xy: 0.01,
                w_xz: -0.02,
                w_yz: 0.015,
            },
            misalignment: Misalignment::default(),
        };
        let c = TriadCorrection::new(&truth);
        // Fibonacci points on the unit sphere, sensed.
        let raw: Vec<Vec3<f64>> = (0..20)
            .map(|k| {
                let z = 1.0 - (2.0 * f64::from(k) + 1.0) / 20.0;
                let a = 2.399_963 * f64::from(k);
                let s = (1.0 - z * z).sqrt();
                c.sense(Vec3::new(s * a.cos(), s * a.sin(), z)).unwrap()
            })
            .collect();
        let m = ellipsoid(
            &raw,
            Layout {
                order: 1,
                full_scale: 2.0,
            },
            1.0,
        )
        .unwrap();
        for (a, b) in m.axes.iter().zip(&truth.axes) {
            assert!((a.coefficients[0] - b.coefficients[0]).abs() < 1e-9);
            assert!((a.coefficients[1] - b.coefficients[1]).abs() < 1e-9);
        }
        assert!((m.non_orthogonality.w_xz - truth.non_orthogonality.w_xz).abs() < 1e-9);
        assert!((m.non_orthogonality.w_yz - truth.non_orthogonality.w_yz).abs() < 1e-9);
        // Points on one circle outline no ellipsoid.
        let flat: Vec<Vec3<f64>> = (0..12)
            .map(|k| {
                let a = 0.5 * f64::from(k);
                Vec3::new(a.cos(), a.sin(), 0.3)
            })
            .collect();
        assert!(ellipsoid(
            &flat,
            Layout {
                order: 1,
                full_scale: 1.0
            },
            1.0
        )
        .is_none());
    }

    #[test]
    fn orientation_of_the_forward_model() {
        let o = mwd_core::Orientation {
            inclination: 37.0,
            azimuth: 211.0,
            toolface: 95.0,
        };
        let (g, b) = mwd_core::ideal_vectors(o, mwd_core::EarthField::DAGANG);
        let q = orientation(g, b).unwrap();
        let (s, c) = 57.16_f64.to_radians().sin_cos();
        let be = Vector3::new(53_650.0 * c, 0.0, 53_650.0 * s);
        assert!((q * be - vector(b)).norm() < 1e-9);
        assert!((q * Vector3::z() - vector(g)).norm() < 1e-12);
    }
}
