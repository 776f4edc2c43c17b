//! Parameter uncertainties from the refinement's Jacobian, and the test that tells
//! an unidentifiable parameter (the stand design cannot see it) from a weak one.
//!
//! The matrices are indexed directly: every index is bounded by the dimensions the
//! same function gave the matrix, never by input data.
#![allow(clippy::indexing_slicing)]

use nalgebra::DMatrix;

/// The index of a parameter the (column-scaled) Jacobian cannot identify: the one
/// that moves most along a null direction of its SVD.
fn unidentifiable(js: &DMatrix<f64>) -> Option<usize> {
    let p = js.ncols();
    let svd = js.clone().svd(false, true);
    let smax = svd.singular_values.max();
    let vt = svd.v_t.as_ref()?;
    svd.singular_values
        .iter()
        .enumerate()
        .find(|(_, s)| **s < smax * 1e-9)
        .map(|(idx, _)| {
            let row = vt.row(idx);
            (0..p)
                .max_by(|a, b| row[*a].abs().total_cmp(&row[*b].abs()))
                .unwrap_or(0)
        })
}

/// The parameters' covariance from the residuals themselves: the cluster-robust
/// ("sandwich") estimate `B·(Σ_g J_gᵀ·A_g·r_g·r_gᵀ·A_g·J_g)·B`, `B = (JᵀJ)⁻¹`, with
/// one cluster per stand position (its magnitude and angle residuals share the
/// position's sensor noise and dial error) and Bell and McCaffrey's CR2 adjustment
/// `A_g = (I − H_gg)^(−1/2)`, `H_gg = J_g·B·J_gᵀ`, which undoes the shrinking of
/// residuals by the fit (24 positions against up to 19 parameters).
///
/// Why not `s²·(JᵀJ)⁻¹`: that holds only when every residual's weight is its true
/// noise. The weights are the `--accel-sigma`/`--mag-sigma`/`--dial-sigma` guesses,
/// and even right ones miss that a toolface residual `sin INC·ΔHS` carries the dial
/// error times `sin INC`; the Monte Carlo (`tests/tests/iscwsa_monte_carlo.rs`)
/// found biases' σ up to 2.6× too large and scales' σ up to 2× too small that way.
/// `cluster(i)` is residual `i`'s position, `< clusters`. Err: the index of an
/// unidentifiable parameter.
pub(crate) fn robust_covariance(
    j: &DMatrix<f64>,
    r: &[f64],
    cluster: impl Fn(usize) -> usize,
    clusters: usize,
) -> Result<DMatrix<f64>, usize> {
    let (m, p) = j.shape();
    let norms: Vec<f64> = (0..p).map(|k| j.column(k).norm().max(1e-300)).collect();
    let js = DMatrix::from_fn(m, p, |i, k| {
        j[(i, k)] / norms.get(k).copied().unwrap_or(1.0)
    });
    if let Some(k) = unidentifiable(&js) {
        return Err(k);
    }
    let bread = (js.transpose() * &js).try_inverse().ok_or(0_usize)?;
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); clusters.max(1)];
    for i in 0..m.min(r.len()) {
        if let Some(g) = members.get_mut(cluster(i)) {
            g.push(i);
        }
    }
    let mut meat = DMatrix::<f64>::zeros(p, p);
    for rows in members.iter().filter(|g| !g.is_empty()) {
        let jg = DMatrix::from_fn(rows.len(), p, |a, k| js[(rows[a], k)]);
        let rg = DMatrix::from_fn(rows.len(), 1, |a, _| r.get(rows[a]).copied().unwrap_or(0.0));
        let h = &jg * &bread * jg.transpose();
        let i_h = DMatrix::<f64>::identity(rows.len(), rows.len()) - h;
        // (I − H)^(−1/2) by its eigenvalues (symmetric, within (0, 1]).
        let eig = i_h.symmetric_eigen();
        let inv_sqrt = eig.eigenvalues.map(|l| 1.0 / l.max(1e-6).sqrt());
        let a =
            &eig.eigenvectors * DMatrix::from_diagonal(&inv_sqrt) * eig.eigenvectors.transpose();
        let score = jg.transpose() * a * rg;
        meat += &score * score.transpose();
    }
    let cov = &bread * meat * &bread;
    Ok(DMatrix::from_fn(p, p, |a, b| {
        cov[(a, b)] / (norms.get(a).copied().unwrap_or(1.0) * norms.get(b).copied().unwrap_or(1.0))
    }))
}

/// `∂q/∂a` of the refinement's optimum `q` with respect to the upstream parameters
/// `a` (the implicit-function result `−(JᵀJ)⁻¹Jᵀ·∂r/∂a` of a least-squares
/// optimum), `j` the Jacobian in `q`, `residuals_with(a)` the residuals at `q` with
/// the upstream parameters `a` (central differences, steps `scales·1e-3`).
pub(crate) fn sensitivity(
    j: &DMatrix<f64>,
    upstream: &[f64],
    scales: &[f64],
    residuals_with: impl Fn(&[f64]) -> Vec<f64>,
) -> Option<DMatrix<f64>> {
    let (m, n) = j.shape();
    let k_up = upstream.len();
    let mut ja = DMatrix::<f64>::zeros(m, k_up);
    for k in 0..k_up {
        let h = scales.get(k).copied().unwrap_or(1e-6) * 1e-3;
        let (mut a, mut b) = (upstream.to_vec(), upstream.to_vec());
        if let (Some(x), Some(y)) = (a.get_mut(k), b.get_mut(k)) {
            *x += h;
            *y -= h;
        }
        let (ra, rb) = (residuals_with(&a), residuals_with(&b));
        if ra.len() != m || rb.len() != m {
            return None;
        }
        for (i, (x, y)) in ra.iter().zip(&rb).enumerate() {
            ja[(i, k)] = (x - y) / (2.0 * h);
        }
    }
    // Columns scaled to unit norm for the inverse, as in the covariance.
    let norms: Vec<f64> = (0..n).map(|k| j.column(k).norm().max(1e-300)).collect();
    let js = DMatrix::from_fn(m, n, |i, k| {
        j[(i, k)] / norms.get(k).copied().unwrap_or(1.0)
    });
    let inv = (js.transpose() * &js).try_inverse()?;
    let d = -(inv * js.transpose() * ja);
    Some(DMatrix::from_fn(n, k_up, |r, c| {
        d[(r, c)] / norms.get(r).copied().unwrap_or(1.0)
    }))
}

/// The standard deviations on a covariance's diagonal.
pub(crate) fn sigmas_of(cov: &DMatrix<f64>) -> Vec<f64> {
    (0..cov.nrows())
        .map(|k| cov[(k, k)].max(0.0).sqrt())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_singular_jacobian_names_the_parameter() {
        // The second parameter does nothing.
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 2.0, 0.0, 3.0, 0.0]);
        assert_eq!(robust_covariance(&j, &[0.1, -0.2, 0.3], |i| i, 3), Err(1));
    }

    #[test]
    fn the_robust_variance_of_a_mean_is_the_textbook_one() {
        // Estimating a mean: J = 1, one cluster per residual. CR2 gives
        // Σ rᵢ²/(1 − 1/m) / m² = s²/m with s² = Σ rᵢ²/(m − 1), the textbook result.
        let r = [0.3, -1.1, 0.4, 0.9, -0.5];
        let m = r.len();
        let j = DMatrix::from_element(m, 1, 1.0);
        let c = robust_covariance(&j, &r, |i| i, m).unwrap();
        let s2 = r.iter().map(|x| x * x).sum::<f64>() / (m as f64 - 1.0);
        assert!((c[(0, 0)] - s2 / m as f64).abs() < 1e-15);
        // One cluster holding everything has no spread to measure: the
        // adjustment's floor, not a division by zero.
        assert!(robust_covariance(&j, &r, |_| 0, 1).unwrap()[(0, 0)].is_finite());
    }
}
