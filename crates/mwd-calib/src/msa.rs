//! Multi-station analysis (MSA) of downhole surveys, and the short-collar (axial)
//! correction it is compared with (DESIGN.md, "Multi-station analysis").
//!
//! Drill-string magnetization adds a field that turns with the tool, so it looks
//! like a magnetometer bias; MSA fits biases and scale factors to all stations at
//! once so that each corrected station's |B| and dip match the reference field.
//! The fit is only as good as the variety of the stations (SPE 125677), so
//! [`fit`] checks toolface, inclination and azimuth spread and the Jacobian's
//! condition number before it answers.
//!
//! Jacobian and covariance matrices are indexed directly: every index is bounded by
//! the dimensions the same function gave the matrix, never by input data.
#![allow(clippy::indexing_slicing)]

mod analysis;

pub use analysis::{
    run, MsaAngles, MsaMethod, MsaReport, MsaRequest, MsaRunError, MsaStationReport,
    STATION_COLUMNS,
};

use crate::solve::optimize::levenberg_marquardt;
use mwd_core::{wrap_degrees, Survey, Vec3};
use nalgebra::DMatrix;
use serde::Serialize;

/// One survey station: corrected-accelerometer gravity (g) and raw magnetometer
/// field (nT) in the tool frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Station {
    /// Gravity, g.
    pub g: Vec3<f64>,
    /// Magnetometer reading, nT.
    pub b: Vec3<f64>,
}

/// The reference field the stations are fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MsaField {
    /// Total field, nT.
    pub b_total: f64,
    /// Dip, degrees, positive down.
    pub dip: f64,
}

/// Which magnetometer parameters MSA estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MsaParams {
    /// Biases bx, by, bz and scale factors sx, sy, sz: needs toolface variety.
    #[default]
    All,
    /// Axial bias bz and scale sz only: the drill-string interference term, which
    /// stations at one toolface can still identify.
    Axial,
}

impl MsaParams {
    /// Parameter names, in the order of the estimate vector.
    pub fn names(self) -> &'static [&'static str] {
        match self {
            MsaParams::All => &["bx", "by", "bz", "sx", "sy", "sz"],
            MsaParams::Axial => &["bz", "sz"],
        }
    }

    /// The correction a parameter vector stands for.
    fn correction(self, p: &[f64]) -> Correction {
        let at = |i: usize| p.get(i).copied().unwrap_or(0.0);
        match self {
            MsaParams::All => Correction {
                bias: Vec3::new(at(0), at(1), at(2)),
                scale: Vec3::new(at(3), at(4), at(5)),
            },
            MsaParams::Axial => Correction {
                bias: Vec3::new(0.0, 0.0, at(0)),
                scale: Vec3::new(0.0, 0.0, at(1)),
            },
        }
    }

    /// Typical size of each parameter: the Jacobian's step and column scale.
    fn scales(self) -> Vec<f64> {
        self.names()
            .iter()
            .map(|n| if n.starts_with('b') { 100.0 } else { 1e-3 })
            .collect()
    }
}

/// A magnetometer correction: `B_true = (B_meas − bias) / (1 + scale)` per axis.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Correction {
    /// Bias, nT (includes the drill string's axial interference on z).
    pub bias: Vec3<f64>,
    /// Scale-factor error, dimensionless (0.001 = 0.1 %).
    pub scale: Vec3<f64>,
}

impl Correction {
    /// The corrected field.
    pub fn apply(&self, b: Vec3<f64>) -> Vec3<f64> {
        Vec3::new(
            (b.x - self.bias.x) / (1.0 + self.scale.x),
            (b.y - self.bias.y) / (1.0 + self.scale.y),
            (b.z - self.bias.z) / (1.0 + self.scale.z),
        )
    }
}

/// How MSA weighs residuals and when it refuses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsaOptions {
    /// Parameters to estimate.
    pub params: MsaParams,
    /// Weight of the |B| residual, nT (1σ).
    pub sigma_b_nt: f64,
    /// Weight of the dip residual, degrees (1σ).
    pub sigma_dip_deg: f64,
    /// Smallest arc holding every toolface below which cross-axial parameters
    /// are refused, degrees.
    pub min_toolface_spread_deg: f64,
    /// Inclination or azimuth spread below which a warning is given, degrees.
    pub warn_spread_deg: f64,
    /// Largest condition number of the column-scaled Jacobian accepted.
    pub max_condition: f64,
    /// Levenberg–Marquardt iteration limit.
    pub max_iters: u64,
}

impl Default for MsaOptions {
    fn default() -> Self {
        Self {
            params: MsaParams::All,
            sigma_b_nt: 50.0,
            sigma_dip_deg: 0.1,
            min_toolface_spread_deg: 40.0,
            warn_spread_deg: 10.0,
            max_condition: 1e4,
            max_iters: 100,
        }
    }
}

/// Why MSA gives no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MsaError {
    /// Fewer stations than the fit needs.
    #[error("{found} station(s): MSA with {params} parameters needs at least {need}")]
    TooFewStations {
        /// Stations given.
        found: usize,
        /// Stations needed.
        need: usize,
        /// Parameters asked for.
        params: usize,
    },
    /// A station cannot be surveyed (non-finite or zero vector).
    #[error("station {index}: {source}")]
    Station {
        /// 0-based station index.
        index: usize,
        /// Why.
        source: mwd_core::SurveyError,
    },
    /// The reference field or a weight is out of range.
    #[error("{0}")]
    Options(String),
    /// Every toolface lies in a narrow arc: the cross-axial biases cannot be told
    /// apart from each other and from the scale factors.
    #[error("all stations within {half_spread:.0}° of toolface {center:.0}°: cross-axial biases are not identifiable; add stations at other toolfaces or use --params axial")]
    ToolfaceSpread {
        /// Half the arc holding every toolface, degrees.
        half_spread: f64,
        /// The arc's centre, degrees.
        center: f64,
    },
    /// The stations do not separate the parameters (the Jacobian is near singular).
    #[error("the stations do not separate the parameters (condition number {condition:.3e} > {limit:.0e}; most entangled: {pair}); add stations with other inclinations, azimuths or toolfaces, or use --params axial")]
    IllConditioned {
        /// Condition number of the column-scaled Jacobian.
        condition: f64,
        /// The limit.
        limit: f64,
        /// The two most correlated parameters.
        pair: String,
    },
    /// The fit produced a non-finite result.
    #[error("the fit did not converge to a finite answer")]
    NotFinite,
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    /// `bx`…`sz`.
    pub name: &'static str,
    /// Value (nT for biases, dimensionless for scale factors).
    pub value: f64,
    /// 1σ from the Jacobian, inflated by the residual when it exceeds the weights.
    pub sigma: f64,
}

/// Whether the reference field fits the stations: the fit's weighted residual
/// tested against its degrees of freedom.
///
/// With the residual weights as the 1σ of |B| and dip, the weighted sum of
/// squares of a right reference is χ² with `dof` degrees of freedom; beyond its
/// 99.9 % point ([`REFERENCE_QUANTILE_Z`]) the reference is inconsistent with the
/// stations, and the correction only bends the data toward it (a wrong dip is
/// "corrected" by a large bz and sz into worse azimuths).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceCheck {
    /// Weighted sum of squared residuals after the fit.
    pub chi2: f64,
    /// Its degrees of freedom (residuals minus parameters).
    pub dof: usize,
    /// The 99.9 % point of χ² with `dof` degrees of freedom.
    pub limit: f64,
    /// Whether `chi2` is within `limit` and the total is plausible.
    pub consistent: bool,
    /// The stations' raw mean |B|, nT.
    pub raw_b_total_nt: f64,
    /// Whether `raw_b_total_nt` is within [`REFERENCE_TOTAL_TOLERANCE`] of the
    /// reference total.
    pub total_plausible: bool,
    /// The dip the stations give when it is fitted with the correction,
    /// degrees (only when inconsistent).
    pub dip_fitted: Option<f64>,
    /// Mean |B| − reference over the stations after that fit, nT (only when
    /// inconsistent).
    pub b_total_offset_nt: Option<f64>,
}

impl ReferenceCheck {
    /// Why the reference is refused, with the size of the likely error, or
    /// `None` when it is consistent.
    pub fn problem(&self, field: &MsaField, o: &MsaOptions) -> Option<String> {
        if self.consistent {
            return None;
        }
        if !self.total_plausible {
            return Some(format!(
                "the reference total field {} nT is probably wrong: the stations' raw |B| averages \
                 {:.0} nT, {} % away (drill-string interference moves it by a few percent, at \
                 most {:.0} % is accepted); the scale factors would absorb the difference unseen",
                shown_nt(field.b_total),
                self.raw_b_total_nt,
                shown_nt(100.0 * (self.raw_b_total_nt - field.b_total).abs() / field.b_total),
                100.0 * REFERENCE_TOTAL_TOLERANCE
            ));
        }
        let mut s = format!(
            "the reference field is inconsistent with the stations: weighted residual χ² {:.0} for \
             {} degrees of freedom, beyond its 99.9 % point {:.0} at the weights (σ |B| {} nT, σ \
             dip {}°)",
            self.chi2, self.dof, self.limit, o.sigma_b_nt, o.sigma_dip_deg
        );
        if let Some(d) = self.dip_fitted {
            let off = field.dip - d;
            if off.abs() > 3.0 * o.sigma_dip_deg {
                s += &format!(
                    ": the reference dip {:.2}° is probably wrong, about {:.1}° too {} (the \
                     stations give {d:.2}° when the dip is fitted too)",
                    field.dip,
                    off.abs(),
                    if off > 0.0 { "high" } else { "low" }
                );
            }
        }
        if let Some(b) = self.b_total_offset_nt {
            if b.abs() > 3.0 * o.sigma_b_nt {
                s += &format!(
                    "; the corrected |B| is {b:+.0} nT from the reference total {:.0} nT: the \
                     total field is probably wrong by about that much",
                    field.b_total
                );
            }
        }
        Some(s)
    }
}

/// The standard normal quantile of the reference test: 99.9 %.
pub const REFERENCE_QUANTILE_Z: f64 = 3.090_232;

/// The `z`-quantile of χ² with `k` degrees of freedom (Wilson–Hilferty: within
/// 1 % of the exact point for k ≥ 10).
pub fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// The reference test of a fit with parameters `p` and residual `cost`; when it
/// fails, the fit again with the dip free gives the dip the stations hold and the
/// mean |B| offset, for the message.
fn check_reference(
    stations: &[Station],
    field: &MsaField,
    o: &MsaOptions,
    p: &[f64],
    cost: f64,
    dof: usize,
) -> ReferenceCheck {
    let limit = chi2_quantile(dof.max(1) as f64, REFERENCE_QUANTILE_Z);
    let raw_b_total_nt = raw_mean_total(stations);
    let total_plausible =
        (raw_b_total_nt - field.b_total).abs() <= REFERENCE_TOTAL_TOLERANCE * field.b_total;
    let consistent = cost <= limit && total_plausible;
    let mut check = ReferenceCheck {
        chi2: cost,
        dof,
        limit,
        consistent,
        raw_b_total_nt,
        total_plausible,
        dip_fitted: None,
        b_total_offset_nt: None,
    };
    if consistent {
        return check;
    }
    let np = p.len();
    let with_dip = |q: &[f64]| MsaField {
        dip: q.get(np).copied().unwrap_or(field.dip),
        ..*field
    };
    let residuals = |q: &[f64]| -> Vec<f64> {
        let c = o.params.correction(q);
        let f = with_dip(q);
        stations
            .iter()
            .flat_map(|s| station_residuals(s.g, c.apply(s.b), &f, o))
            .collect()
    };
    // From the nominal correction and the dip the raw stations give, not from
    // the fit against the wrong reference: that one sits in the reference's own
    // minimum, and a dip far off would be "found" there.
    let _ = p;
    let mut p0 = vec![0.0; np];
    p0.push(raw_mean_dip(stations));
    let mut scales = o.params.scales();
    scales.push(0.05);
    let (q, _, run) = levenberg_marquardt(residuals, &p0, &scales, o.max_iters);
    if q.iter().all(|x| x.is_finite()) && run.cost_end.is_finite() {
        let c = o.params.correction(&q);
        let n = stations.len().max(1) as f64;
        let offset = stations
            .iter()
            .map(|s| c.apply(s.b).norm() - field.b_total)
            .sum::<f64>()
            / n;
        check.dip_fitted = Some(with_dip(&q).dip);
        check.b_total_offset_nt = Some(offset);
    }
    check
}

/// The mean dip of the stations' raw readings, degrees (0 when none is finite).
fn raw_mean_dip(stations: &[Station]) -> f64 {
    let dips: Vec<f64> = stations
        .iter()
        .map(|s| {
            let x = s.g.dot(s.b) / (s.g.norm() * s.b.norm());
            x.clamp(-1.0, 1.0).asin().to_degrees()
        })
        .filter(|d| d.is_finite())
        .collect();
    if dips.is_empty() {
        0.0
    } else {
        dips.iter().sum::<f64>() / dips.len() as f64
    }
}

/// A field value for a message: whole nT, or in exponent form when far out of
/// any Earth field's range (a typo of 1e-300 must not print 300 digits).
fn shown_nt(x: f64) -> String {
    if (1.0..1e7).contains(&x.abs()) {
        format!("{x:.0}")
    } else {
        format!("{x:e}")
    }
}

/// The mean |B| of the stations' raw readings, nT.
fn raw_mean_total(stations: &[Station]) -> f64 {
    stations.iter().map(|s| s.b.norm()).sum::<f64>() / stations.len().max(1) as f64
}

/// How far the stations' raw mean |B| may be from the reference total, as a
/// fraction of it. Drill-string interference moves |B| by a few hundred to a
/// couple of thousand nT (a few percent of the Earth's field); a reference
/// further off than this is a wrong total, which the scale factors would absorb
/// unseen (the residual test cannot see it).
pub const REFERENCE_TOTAL_TOLERANCE: f64 = 0.10;

/// What MSA found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MsaFit {
    /// Whether the reference field fits the stations.
    pub reference: ReferenceCheck,
    /// The correction to apply to every station.
    pub correction: Correction,
    /// The estimated parameters with σ.
    pub estimates: Vec<Estimate>,
    /// Parameter correlation matrix, in estimate order.
    pub correlation: Vec<Vec<f64>>,
    /// Condition number of the column-scaled Jacobian.
    pub condition: f64,
    /// Smallest arc holding every toolface, degrees.
    pub toolface_spread_deg: f64,
    /// Inclination range, degrees.
    pub inclination_spread_deg: f64,
    /// Smallest arc holding every azimuth, degrees.
    pub azimuth_spread_deg: f64,
    /// Weighted RMS residual before and after.
    pub rms_before: f64,
    /// Weighted RMS residual after the fit.
    pub rms_after: f64,
    /// Iterations used.
    pub iterations: u64,
    /// Identifiability concerns that did not stop the fit.
    pub warnings: Vec<String>,
}

/// The two residuals of one station, weighted: (|B| − B_ref)/σ_B, (dip − dip_ref)/σ_dip.
fn station_residuals(g: Vec3<f64>, b: Vec3<f64>, f: &MsaField, o: &MsaOptions) -> [f64; 2] {
    let bt = b.norm();
    let s = (g.dot(b) / (g.norm() * bt)).clamp(-1.0, 1.0);
    [
        (bt - f.b_total) / o.sigma_b_nt,
        (s.asin().to_degrees() - f.dip) / o.sigma_dip_deg,
    ]
}

/// Smallest arc holding every angle, and its centre, degrees.
pub fn circular_spread(angles: &[f64]) -> (f64, f64) {
    let mut a: Vec<f64> = angles.iter().map(|x| wrap_degrees(*x)).collect();
    a.sort_by(f64::total_cmp);
    let (Some(&first), Some(&last)) = (a.first(), a.last()) else {
        return (0.0, 0.0);
    };
    // The largest gap between neighbours (wrapping) is what the arc leaves out.
    let mut gap = first + 360.0 - last;
    let mut start = first;
    for w in a.windows(2) {
        if let [x, y] = w {
            if y - x > gap {
                gap = y - x;
                start = *y;
            }
        }
    }
    let spread = 360.0 - gap;
    (spread, wrap_degrees(start + spread / 2.0))
}

fn check_options(f: &MsaField, o: &MsaOptions) -> Result<(), MsaError> {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if !ok(f.b_total) {
        return Err(MsaError::Options(format!(
            "reference total field must be positive and finite, got {}",
            f.b_total
        )));
    }
    if !(f.dip.is_finite() && f.dip.abs() <= 90.0) {
        return Err(MsaError::Options(format!(
            "reference dip must be within -90…90 degrees, got {}",
            f.dip
        )));
    }
    if !ok(o.sigma_b_nt) || !ok(o.sigma_dip_deg) {
        return Err(MsaError::Options(
            "the residual weights must be positive and finite".into(),
        ));
    }
    Ok(())
}

/// Surveys of every station (checks each is finite and non-zero).
fn surveys(stations: &[Station]) -> Result<Vec<Survey<f64>>, MsaError> {
    stations
        .iter()
        .enumerate()
        .map(|(index, s)| {
            Survey::from_vectors(s.g, s.b).map_err(|source| MsaError::Station { index, source })
        })
        .collect()
}

/// Fits the magnetometer correction to all stations against the reference field.
///
/// Refuses, with the reason, when the stations cannot identify the parameters:
/// a narrow toolface arc for cross-axial parameters, or a near-singular Jacobian.
pub fn fit(stations: &[Station], field: &MsaField, o: &MsaOptions) -> Result<MsaFit, MsaError> {
    check_options(field, o)?;
    let names = o.params.names();
    let np = names.len();
    // Two residuals per station; one more station than strictly needed so the
    // residual says something about the fit.
    let need = np / 2 + 2;
    if stations.len() < need {
        return Err(MsaError::TooFewStations {
            found: stations.len(),
            need,
            params: np,
        });
    }
    let sv = surveys(stations)?;
    let toolfaces: Vec<f64> = sv.iter().filter_map(|s| s.gravity_toolface).collect();
    let (tf_spread, tf_center) = circular_spread(&toolfaces);
    let incs: Vec<f64> = sv.iter().map(|s| s.inclination).collect();
    let inc_spread = incs.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - incs.iter().copied().fold(f64::INFINITY, f64::min);
    let azs: Vec<f64> = sv.iter().filter_map(|s| s.azimuth).collect();
    let (az_spread, _) = circular_spread(&azs);
    if o.params == MsaParams::All && tf_spread < o.min_toolface_spread_deg {
        return Err(MsaError::ToolfaceSpread {
            half_spread: tf_spread / 2.0,
            center: tf_center,
        });
    }
    let mut warnings = Vec::new();
    if inc_spread < o.warn_spread_deg {
        warnings.push(format!(
            "inclination spread {inc_spread:.1}° < {:.0}°: scale factors are weakly determined",
            o.warn_spread_deg
        ));
    }
    if az_spread < o.warn_spread_deg {
        warnings.push(format!(
            "azimuth spread {az_spread:.1}° < {:.0}°: axial bias and scale are weakly separated",
            o.warn_spread_deg
        ));
    }
    if o.params != MsaParams::All && tf_spread < o.min_toolface_spread_deg {
        // The axial fit answers, but any cross-axial bias in the data goes into it
        // (a check gave bz 247 nT for a true 461 nT at one toolface).
        warnings.push(format!(
            "every toolface lies within {:.0}° of {tf_center:.0}°: cross-axial biases, if present, \
             cannot be told from the axial ones and bias this estimate; add stations at other toolfaces",
            tf_spread / 2.0
        ));
    }

    let residuals = |p: &[f64]| -> Vec<f64> {
        let c = o.params.correction(p);
        stations
            .iter()
            .flat_map(|s| station_residuals(s.g, c.apply(s.b), field, o))
            .collect()
    };
    let scales = o.params.scales();
    let (p, j, run) = levenberg_marquardt(residuals, &vec![0.0; np], &scales, o.max_iters);
    if !p.iter().all(|x| x.is_finite()) || !run.cost_end.is_finite() {
        return Err(MsaError::NotFinite);
    }

    // Column-scaled Jacobian: its condition number does not depend on units.
    let mut js = j.clone();
    for k in 0..np {
        let n = js.column(k).norm();
        if n > 0.0 {
            js.column_mut(k).unscale_mut(n);
        }
    }
    let sv_j = js.singular_values();
    let (smax, smin) = (sv_j.max(), sv_j.min());
    let condition = if smin > 0.0 {
        smax / smin
    } else {
        f64::INFINITY
    };

    let jtj = j.transpose() * &j;
    let cov = jtj
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(np, np, f64::INFINITY));
    let m = stations.len() * 2;
    let dof = m.saturating_sub(np).max(1) as f64;
    let inflate = (run.cost_end / dof).max(1.0).sqrt();
    let sig: Vec<f64> = (0..np).map(|k| cov[(k, k)].max(0.0).sqrt()).collect();
    let correlation: Vec<Vec<f64>> = (0..np)
        .map(|a| {
            (0..np)
                .map(|b| {
                    let d = sig[a] * sig[b];
                    if d > 0.0 && d.is_finite() {
                        cov[(a, b)] / d
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    if !condition.is_finite() || condition > o.max_condition {
        let mut best = (0.0, String::from("?"));
        for a in 0..np {
            for b in a + 1..np {
                let r = correlation[a][b].abs();
                if r >= best.0 {
                    best = (
                        r,
                        format!("{}–{} (r = {:.3})", names[a], names[b], correlation[a][b]),
                    );
                }
            }
        }
        return Err(MsaError::IllConditioned {
            condition,
            limit: o.max_condition,
            pair: best.1,
        });
    }
    let estimates = names
        .iter()
        .zip(&p)
        .zip(&sig)
        .map(|((name, value), s)| Estimate {
            name,
            value: *value,
            sigma: s * inflate,
        })
        .collect();
    let reference = check_reference(stations, field, o, &p, run.cost_end, m.saturating_sub(np));
    Ok(MsaFit {
        reference,
        correction: o.params.correction(&p),
        estimates,
        correlation,
        condition,
        toolface_spread_deg: tf_spread,
        inclination_spread_deg: inc_spread,
        azimuth_spread_deg: az_spread,
        rms_before: (run.cost_start / m as f64).sqrt(),
        rms_after: (run.cost_end / m as f64).sqrt(),
        iterations: run.iterations,
        warnings,
    })
}

/// The short-collar answer for one station.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShortCollar {
    /// The solved axial field, nT.
    pub bz: f64,
    /// 1σ of `bz` from the residual weights, nT.
    pub sigma_bz: f64,
    /// 1σ of the azimuth that follows, degrees.
    pub sigma_az_deg: f64,
    /// The solution is ill-conditioned (σ of the azimuth above the limit): near
    /// east–west at high inclination |B| and dip hardly depend on Bz.
    pub ill_conditioned: bool,
}

/// Short-collar correction of one station: the Bz that best matches |B| and dip
/// with the measured Bx, By (weighted 1-D Gauss–Newton from the closed-form roots,
/// keeping the best fit, the one nearest the measured Bz among equals).
///
/// `max_sigma_az_deg` sets when the station is flagged.
pub fn short_collar(
    s: &Station,
    field: &MsaField,
    o: &MsaOptions,
    max_sigma_az_deg: f64,
) -> Result<ShortCollar, MsaError> {
    check_options(field, o)?;
    Survey::from_vectors(s.g, s.b).map_err(|source| MsaError::Station { index: 0, source })?;
    let with = |bz: f64| Vec3::new(s.b.x, s.b.y, bz);
    let cost = |bz: f64| {
        let [a, b] = station_residuals(s.g, with(bz), field, o);
        a * a + b * b
    };
    let h = 1.0;
    let grad = |bz: f64| {
        let [a1, b1] = station_residuals(s.g, with(bz + h), field, o);
        let [a0, b0] = station_residuals(s.g, with(bz - h), field, o);
        ((a1 - a0) / (2.0 * h), (b1 - b0) / (2.0 * h))
    };
    let bxy2 = s.b.x * s.b.x + s.b.y * s.b.y;
    let root = (field.b_total * field.b_total - bxy2).max(0.0).sqrt();
    let mut starts = vec![s.b.z, root, -root];
    let gn = s.g.norm();
    if s.g.z.abs() > 1e-3 * gn {
        let sd = field.dip.to_radians().sin();
        starts.push((gn * field.b_total * sd - s.g.x * s.b.x - s.g.y * s.b.y) / s.g.z);
    }
    let mut best: Option<(f64, f64)> = None;
    for z0 in starts {
        let mut z = z0;
        for _ in 0..30 {
            let [ra, rb] = station_residuals(s.g, with(z), field, o);
            let (ja, jb) = grad(z);
            let n = ja * ja + jb * jb;
            if n <= 0.0 || !n.is_finite() {
                break;
            }
            let mut step = -(ja * ra + jb * rb) / n;
            // Damped: never jump past the field's own size.
            step = step.clamp(-field.b_total, field.b_total);
            let c0 = cost(z);
            let mut t = 1.0;
            while t > 1e-4 && cost(z + t * step) > c0 {
                t *= 0.5;
            }
            z += t * step;
            if (t * step).abs() < 1e-6 {
                break;
            }
        }
        let c = cost(z);
        let better = match best {
            None => true,
            Some((bz, bc)) => {
                c < bc - 1e-9 || ((c - bc).abs() <= 1e-9 && (z - s.b.z).abs() < (bz - s.b.z).abs())
            }
        };
        if c.is_finite() && better {
            best = Some((z, c));
        }
    }
    let (bz, _) = best.ok_or(MsaError::NotFinite)?;
    let (ja, jb) = grad(bz);
    let info = ja * ja + jb * jb;
    let sigma_bz = if info > 0.0 {
        1.0 / info.sqrt()
    } else {
        f64::INFINITY
    };
    let az = |z: f64| {
        Survey::from_vectors(s.g, with(z))
            .ok()
            .and_then(|v| v.azimuth)
    };
    let daz = match (az(bz + h), az(bz - h)) {
        (Some(a), Some(b)) => (wrap_degrees(a - b + 180.0) - 180.0) / (2.0 * h),
        _ => f64::INFINITY,
    };
    let sigma_az_deg = (sigma_bz * daz).abs();
    Ok(ShortCollar {
        bz,
        sigma_bz,
        sigma_az_deg,
        ill_conditioned: sigma_az_deg.is_nan() || sigma_az_deg > max_sigma_az_deg,
    })
}

#[cfg(test)]
mod reference_tests {
    use super::*;

    #[test]
    fn the_chi2_point_matches_the_exact_quantile() {
        // chi2.ppf(0.999, k), by bisection on the regularized incomplete gamma
        // (Python, math.lgamma and its series; scipy gives the same: 29.588 at
        // k = 10 is the printed tables' value).
        for (k, exact) in [
            (10.0, 29.588_298),
            (46.0, 81.400_326),
            (114.0, 166.406_085),
            (1000.0, 1_143.917_093),
        ] {
            let wh = chi2_quantile(k, REFERENCE_QUANTILE_Z);
            assert!((wh - exact).abs() < 0.01 * exact, "k {k}: {wh} vs {exact}");
        }
    }
}
