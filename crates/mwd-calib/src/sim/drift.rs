//! The `[drift]` table of a drifting truth file, as written, and the drifting
//! model it makes of a triad's mid-range model (`thermal_truth` has the format).
//!
//! One file for the two readers of the format: `mwd-calib` (simulated stand runs)
//! and the firmware's build script, which includes it with `#[path]` to build its
//! simulated probe from the same fixture. So it uses serde and `mwd_core` only.

use mwd_core::thermal::{ThermalTriadModel, MAX_DRIFT_DEGREE};
use mwd_core::TriadModel;

/// One triad's drift: per parameter its τ, τ², τ³ coefficients (every key
/// optional: no drift).
#[derive(Debug, Clone, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriadDrift {
    /// Offsets' drift, per axis x, y, z.
    #[serde(default)]
    pub c0: [Vec<f64>; 3],
    /// Scales' drift, per axis.
    #[serde(default)]
    pub c1: [Vec<f64>; 3],
    /// Quadratic terms' drift, per axis.
    #[serde(default)]
    pub c2: [Vec<f64>; 3],
    /// Cubic terms' drift, per axis.
    #[serde(default)]
    pub c3: [Vec<f64>; 3],
    /// Non-orthogonality x–y.
    #[serde(default)]
    pub w_xy: Vec<f64>,
    /// Non-orthogonality x–z.
    #[serde(default)]
    pub w_xz: Vec<f64>,
    /// Non-orthogonality y–z.
    #[serde(default)]
    pub w_yz: Vec<f64>,
    /// Misalignment α, degrees.
    #[serde(default)]
    pub alpha_deg: Vec<f64>,
    /// Misalignment β, degrees.
    #[serde(default)]
    pub beta_deg: Vec<f64>,
    /// Misalignment γ, degrees.
    #[serde(default)]
    pub gamma_deg: Vec<f64>,
}

/// The `[drift]` table: the range and each triad's drift.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriftTable {
    /// Lowest temperature of the range, °C.
    pub min_c: f64,
    /// Highest temperature of the range, °C.
    pub max_c: f64,
    /// The accelerometer's drift.
    #[serde(default)]
    pub accelerometer: TriadDrift,
    /// The magnetometer's drift.
    #[serde(default)]
    pub magnetometer: TriadDrift,
}

/// A drift list longer than τ, τ², τ³: its key (`c0.y`, `alpha_deg`, …) and length.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TooManyTerms {
    /// The key.
    pub key: String,
    /// How many coefficients it has.
    pub len: usize,
}

/// Adds `extra` (the τ¹… coefficients) to the degree-0 drift `d`.
fn add_terms(d: &mut [f64; 4], extra: &[f64], key: &str) -> Result<(), TooManyTerms> {
    if extra.len() > MAX_DRIFT_DEGREE {
        return Err(TooManyTerms {
            key: key.to_string(),
            len: extra.len(),
        });
    }
    for (slot, v) in d.iter_mut().skip(1).zip(extra) {
        *slot = *v;
    }
    Ok(())
}

/// `base` (the model at mid-range, τ = 0) drifting as `drift` says.
pub fn drifting(
    base: &TriadModel<f64>,
    drift: &TriadDrift,
) -> Result<ThermalTriadModel<f64>, TooManyTerms> {
    let mut m = ThermalTriadModel::constant(base);
    for (k, per_axis) in [&drift.c0, &drift.c1, &drift.c2, &drift.c3]
        .into_iter()
        .enumerate()
    {
        for ((axis, name), extra) in m.axes.iter_mut().zip(["x", "y", "z"]).zip(per_axis) {
            if let Some(d) = axis.coefficients.get_mut(k) {
                add_terms(d, extra, &format!("c{k}.{name}"))?;
            }
        }
    }
    let n = &mut m.non_orthogonality;
    let r = &mut m.misalignment;
    for (d, extra, key) in [
        (&mut n.w_xy, &drift.w_xy, "w_xy"),
        (&mut n.w_xz, &drift.w_xz, "w_xz"),
        (&mut n.w_yz, &drift.w_yz, "w_yz"),
        (&mut r.alpha, &drift.alpha_deg, "alpha_deg"),
        (&mut r.beta, &drift.beta_deg, "beta_deg"),
        (&mut r.gamma, &drift.gamma_deg, "gamma_deg"),
    ] {
        add_terms(d, extra, key)?;
    }
    Ok(m)
}
