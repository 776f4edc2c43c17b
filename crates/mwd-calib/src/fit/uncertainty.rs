//! Parameter uncertainties from the refinement's Jacobian, and the test that tells
//! an unidentifiable parameter (the stand design cannot see it) from a weak one.
//!
//! The matrices are indexed directly: every index is bounded by the dimensions the
//! same function gave the matrix, never by input data.
#![allow(clippy::indexing_slicing)]

use nalgebra::DMatrix;

/// Parameter uncertainties `σ = √diag(s²·(JᵀJ)⁻¹)` with `s²` the residual cost per
/// degree of freedom, or the index of an unidentifiable parameter when `JᵀJ` is
/// singular.
pub(crate) fn uncertainties(j: &DMatrix<f64>, residual_cost: f64) -> Result<Vec<f64>, usize> {
    let (m, p) = j.shape();
    // Scale columns so the test for singularity does not depend on units.
    let norms: Vec<f64> = (0..p).map(|k| j.column(k).norm().max(1e-300)).collect();
    let js = DMatrix::from_fn(m, p, |i, k| {
        j[(i, k)] / norms.get(k).copied().unwrap_or(1.0)
    });
    let svd = js.clone().svd(false, true);
    let smax = svd.singular_values.max();
    if let Some(vt) = &svd.v_t {
        for (idx, s) in svd.singular_values.iter().enumerate() {
            if *s < smax * 1e-9 {
                // The parameter that moves most along the null direction.
                let row = vt.row(idx);
                let k = (0..p)
                    .max_by(|a, b| row[*a].abs().total_cmp(&row[*b].abs()))
                    .unwrap_or(0);
                return Err(k);
            }
        }
    }
    let dof = (m as f64 - p as f64).max(1.0);
    let s2 = residual_cost / dof;
    let jtj = js.transpose() * &js;
    let inv = jtj.try_inverse().ok_or(0_usize)?;
    Ok((0..p)
        .map(|k| (s2 * inv[(k, k)]).max(0.0).sqrt() / norms.get(k).copied().unwrap_or(1.0))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_singular_jacobian_names_the_parameter() {
        // The second parameter does nothing.
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 2.0, 0.0, 3.0, 0.0]);
        assert_eq!(uncertainties(&j, 1.0), Err(1));
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let s = uncertainties(&j, 1.0).unwrap();
        // (JᵀJ)⁻¹ = [[2,1],[1,2]]⁻¹ = [[2,−1],[−1,2]]/3; s² = 1/(3−2).
        assert!((s[0] - (2.0_f64 / 3.0).sqrt()).abs() < 1e-12);
    }
}
