//! The closed-form start of a triad's fit, so Nelder–Mead never starts blind: a
//! linear least-squares affine map from the raw readings to the reference vectors the
//! stand angles and the reference field imply, split by a QL decomposition into
//! rotation × (non-orthogonality × scale) plus bias.
//!
//! The small dense matrices here are indexed directly: every index is bounded by the
//! dimensions the same function gave the matrix, never by input data.
#![allow(clippy::indexing_slicing)]

use super::cost::TriadData;
use super::FitError;
use mwd_core::{AxisPolynomial, Misalignment, NonOrthogonality, TriadModel, Vec3};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Least-squares affine map `reference ≈ A·r + b` (r the normalized raw reading),
/// split into the sensor model: `A = R·N·diag(c1)`, `b = R·N·c0`.
pub(crate) fn linear_start(data: &TriadData<'_>) -> Result<TriadModel<f64>, FitError> {
    let (a, b) = affine_map(data)?;
    let (r, l) = rotation_times_lower(a);
    let d = [l[(0, 0)], l[(1, 1)], l[(2, 2)]];
    if d.iter().any(|v| !v.is_finite() || v.abs() < 1e-12) {
        return Err(FitError::NoVariation {
            sensor: data.sensor,
        });
    }
    let non_orthogonality = NonOrthogonality {
        w_xy: -l[(1, 0)] / d[0],
        w_xz: l[(2, 0)] / d[0],
        w_yz: -l[(2, 1)] / d[1],
    };
    let beta = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let misalignment = Misalignment {
        alpha: r[(1, 0)].atan2(r[(0, 0)]).to_degrees(),
        beta: beta.to_degrees(),
        gamma: r[(2, 1)].atan2(r[(2, 2)]).to_degrees(),
    };
    // c0 = N⁻¹·Rᵀ·b.
    let rt_b = r.transpose() * b;
    let n_inv = non_orthogonality.inverse_matrix();
    let c0 = n_inv.apply(Vec3::new(rt_b[0], rt_b[1], rt_b[2]));
    let fs = data.layout.full_scale;
    let axis = |c0: f64, c1: f64| AxisPolynomial {
        full_scale: fs,
        coefficients: [c0, c1, 0.0, 0.0],
    };
    Ok(TriadModel {
        axes: [axis(c0.x, d[0]), axis(c0.y, d[1]), axis(c0.z, d[2])],
        non_orthogonality,
        misalignment,
    })
}

/// The least-squares `A` and `b` of `reference ≈ A·(raw / full_scale) + b`.
fn affine_map(data: &TriadData<'_>) -> Result<(Matrix3<f64>, Vector3<f64>), FitError> {
    let n = data.raw.len();
    let fs = data.layout.full_scale;
    let mut x = DMatrix::<f64>::zeros(n, 4);
    let mut y = DMatrix::<f64>::zeros(n, 3);
    for (i, (r, v)) in data.raw.iter().zip(&data.reference).enumerate() {
        for (j, c) in [r.x / fs, r.y / fs, r.z / fs, 1.0].into_iter().enumerate() {
            x[(i, j)] = c;
        }
        for (j, c) in [v.x, v.y, v.z].into_iter().enumerate() {
            y[(i, j)] = c;
        }
    }
    let svd = x.clone().svd(true, true);
    let w = svd
        .solve(&y, 1e-12)
        .map_err(|reason| FitError::NoLinearMap {
            sensor: data.sensor,
            reason,
        })?;
    let a = Matrix3::from_fn(|i, j| w[(j, i)]);
    let b = Vector3::new(w[(3, 0)], w[(3, 1)], w[(3, 2)]);
    Ok((a, b))
}

/// `A = R·L` with `R` a rotation and `L` lower triangular with a positive
/// diagonal (except a mirrored triad's negative z scale).
fn rotation_times_lower(a: Matrix3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    // QL: A·J = Q·U (QR) ⇒ A = (Q·J)·(J·U·J), J the exchange matrix.
    let jx = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let qr = (a * jx).qr();
    let mut r = qr.q() * jx;
    let mut l = jx * qr.r() * jx;
    for i in 0..3 {
        if l[(i, i)] < 0.0 {
            for k in 0..3 {
                r[(k, i)] = -r[(k, i)];
                l[(i, k)] = -l[(i, k)];
            }
        }
    }
    if r.determinant() < 0.0 {
        // A mirrored triad: keep R a rotation and let the z scale go negative.
        for k in 0..3 {
            r[(k, 2)] = -r[(k, 2)];
            l[(2, k)] = -l[(2, k)];
        }
    }
    (r, l)
}
