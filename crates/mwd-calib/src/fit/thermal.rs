//! The thermal fit (DESIGN.md "Temperature"): stand positions tumbled at several
//! temperature plateaus give one model whose every parameter is a polynomial in
//! `τ = (T − T_mid) / T_half` over the calibrated range.
//!
//! 1. **Plateaus**: positions are sorted by their mean temperature and split where
//!    two neighbours are more than [`ThermalOptions::plateau_gap_c`] apart. The
//!    stand reader averages `temp` per position, so a position whose samples
//!    straddle two plateaus cannot be seen here; it lands at its mean temperature.
//! 2. **Per plateau**: the ordinary [`fit`](super::fit) (kept for the report).
//! 3. **Start**: per parameter, the least-squares polynomial in τ through the
//!    per-plateau values (all rescaled to one full scale first).
//! 4. **Joint refinement**: Levenberg–Marquardt over every drift coefficient of a
//!    triad at once, on the refinement's noise-weighted residuals of every position
//!    of every plateau, each position's model evaluated at its own τ; the
//!    accelerometer first, then the magnetometer against the thermally corrected
//!    gravity (with one local dip). Each coefficient's σ is the single-temperature
//!    refinement's: the cluster-robust CR2 covariance (one cluster per position),
//!    the accelerometer's carried into the magnetometer's (checked by a Monte Carlo,
//!    `tests/tests/thermal_sigma_monte_carlo.rs`).
//!
//! The degree is chosen per parameter group ([`Degrees`]), at most 3 and at most
//! plateaus − 1 (a degree-d polynomial needs d + 1 temperatures).

use super::cost::{TriadData, Weights};
use super::layout::{normalizing_scale, Layout};
use super::optimize::levenberg_marquardt;
use super::uncertainty::{robust_covariance, sensitivity, sigmas_of};
use super::{
    check_readings, fit, reference_vectors, FitError, FitOptions, Parameter, ProbeFit, Stage,
    StageReport,
};
use crate::stand::{FieldReference, StandPosition};
use mwd_core::blob::Sensor;
use mwd_core::thermal::{Drift, ThermalFault, ThermalProbeModel, ThermalTriadModel};
use mwd_core::{TemperatureRange, TriadCorrection, TriadModel, Vec3};
use nalgebra::{DMatrix, DVector};
use std::fmt;

/// A group of parameters that shares one degree in τ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParameterGroup {
    /// Linearization offsets `c0` (biases).
    Offsets,
    /// Linearization scales `c1`.
    Scales,
    /// Linearization higher terms `c2`, `c3`.
    Higher,
    /// Non-orthogonality `w_xy`, `w_xz`, `w_yz`.
    NonOrthogonality,
    /// Misalignment α, β, γ.
    Misalignment,
}

impl ParameterGroup {
    /// The group of a triad parameter.
    pub fn of(p: Parameter) -> Self {
        match p {
            Parameter::Coefficient { power: 0, .. } => Self::Offsets,
            Parameter::Coefficient { power: 1, .. } => Self::Scales,
            Parameter::Coefficient { .. } => Self::Higher,
            Parameter::WXy | Parameter::WXz | Parameter::WYz => Self::NonOrthogonality,
            _ => Self::Misalignment,
        }
    }
}

impl fmt::Display for ParameterGroup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Offsets => "offsets",
            Self::Scales => "scales",
            Self::Higher => "higher terms",
            Self::NonOrthogonality => "non-orthogonality",
            Self::Misalignment => "misalignment",
        })
    }
}

/// The degree in τ of each parameter group, 0…3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Degrees {
    /// Of the offsets `c0`.
    pub offsets: usize,
    /// Of the scales `c1`.
    pub scales: usize,
    /// Of the higher terms `c2`, `c3`.
    pub higher: usize,
    /// Of the non-orthogonality.
    pub non_orthogonality: usize,
    /// Of the misalignment.
    pub misalignment: usize,
}

impl Degrees {
    /// Every group at degree `d`.
    pub fn all(d: usize) -> Self {
        Self {
            offsets: d,
            scales: d,
            higher: d,
            non_orthogonality: d,
            misalignment: d,
        }
    }

    /// The degree of `group`.
    pub fn of(&self, group: ParameterGroup) -> usize {
        match group {
            ParameterGroup::Offsets => self.offsets,
            ParameterGroup::Scales => self.scales,
            ParameterGroup::Higher => self.higher,
            ParameterGroup::NonOrthogonality => self.non_orthogonality,
            ParameterGroup::Misalignment => self.misalignment,
        }
    }

    fn groups(&self) -> [(ParameterGroup, usize); 5] {
        [
            ParameterGroup::Offsets,
            ParameterGroup::Scales,
            ParameterGroup::Higher,
            ParameterGroup::NonOrthogonality,
            ParameterGroup::Misalignment,
        ]
        .map(|g| (g, self.of(g)))
    }

    /// The highest degree of the groups a fit of `order` has.
    fn max_used(&self, order: usize) -> usize {
        self.groups()
            .into_iter()
            .filter(|(g, _)| *g != ParameterGroup::Higher || order >= 2)
            .map(|(_, d)| d)
            .max()
            .unwrap_or(0)
    }
}

/// How to fit over temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalOptions {
    /// The per-plateau fit's options (order, noise weights, …); the joint
    /// refinement uses the same order and weights.
    pub fit: FitOptions,
    /// Degrees per group; `None`: chosen by cross-validation where the plateaus can
    /// test min(2, plateaus − 1), else that (see [`super::cross_validation`]).
    pub degrees: Option<Degrees>,
    /// Sorted position temperatures further apart than this start a new plateau, °C.
    pub plateau_gap_c: f64,
    /// Run the leave-one-plateau-out cross-validation (it chooses the default
    /// degree and is reported; it costs one reduced fit per plateau and degree).
    pub cross_validate: bool,
}

impl Default for ThermalOptions {
    fn default() -> Self {
        Self {
            fit: FitOptions::default(),
            degrees: None,
            plateau_gap_c: 5.0,
            cross_validate: true,
        }
    }
}

/// One coefficient of the thermal model: the τ^`power` term of a triad parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ThermalParameter {
    /// The triad.
    pub sensor: Sensor,
    /// The parameter (as in the plain fit).
    pub name: Parameter,
    /// The power of τ it multiplies, 0…3.
    pub power: u8,
}

impl fmt::Display for ThermalParameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}·τ^{}", self.sensor, self.name, self.power)
    }
}

impl serde::Serialize for ThermalParameter {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One fitted coefficient.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ThermalEstimate {
    /// Which.
    pub parameter: ThermalParameter,
    /// Value, in the parameter's unit ([`Parameter::unit`]) per τ^power.
    pub value: f64,
    /// One standard deviation: the joint refinement's cluster-robust covariance.
    pub sigma: f64,
}

/// A temperature plateau and its own fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlateauFit {
    /// Mean of its positions' temperatures, °C.
    pub temp_c: f64,
    /// Coldest position, °C.
    pub min_c: f64,
    /// Warmest position, °C.
    pub max_c: f64,
    /// Indices of its positions in the input.
    pub positions: Vec<usize>,
    /// The ordinary fit of these positions alone.
    pub fit: ProbeFit,
}

/// The whole thermal fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ThermalFit {
    /// The thermal model of both triads and its range.
    pub model: ThermalProbeModel<f64>,
    /// The calibrated range, °C (the coldest and warmest position).
    pub range_c: (f64, f64),
    /// The degrees used.
    pub degrees: Degrees,
    /// The plateaus, coldest first.
    pub plateaus: Vec<PlateauFit>,
    /// Every fitted coefficient with its σ (the magnetometer's local dip last).
    pub parameters: Vec<ThermalEstimate>,
    /// The joint refinement of each triad.
    pub stages: Vec<StageReport>,
    /// The local dip of the joint magnetometer fit, degrees.
    pub fitted_dip_deg: f64,
    /// Things the technician should know.
    pub warnings: Vec<String>,
    /// How the degrees were chosen, with the leave-one-plateau-out evidence.
    pub degree_choice: Option<super::cross_validation::DegreeChoice>,
}

/// The angle errors at one stand position: surveyed with a model, against the
/// stand's reference angles, degrees.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PositionError {
    /// Surveyed minus reference inclination.
    pub inc: f64,
    /// Surveyed minus reference azimuth (`None` where the azimuth is undefined).
    pub azi: Option<f64>,
}

impl ThermalFit {
    /// The errors of the thermal model at `positions`, each corrected at its own
    /// temperature; `None` for a position without one or whose survey fails.
    pub fn errors_at(&self, positions: &[StandPosition]) -> Vec<Option<PositionError>> {
        errors_with(positions, |t| self.model.at(t).0)
    }
}

/// The errors at `positions` of the model `model_at(temp)` gives for each
/// position's temperature; `None` for a position without one or whose survey fails.
pub fn errors_with(
    positions: &[StandPosition],
    model_at: impl Fn(f64) -> mwd_core::ProbeModel<f64>,
) -> Vec<Option<PositionError>> {
    positions
        .iter()
        .map(|p| {
            let m = model_at(p.temp?);
            let (g, b) = mwd_core::ProbeCorrection::new(&m).correct(p.g_raw, p.b_raw);
            let s = mwd_core::Survey::from_vectors(g, b).ok()?;
            Some(PositionError {
                inc: s.inclination - p.inc,
                azi: s.azimuth.map(|a| mwd_core::angle_difference(a, p.azi)),
            })
        })
        .collect()
}

/// Why a stand run cannot be fitted over temperature.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ThermalFitError {
    /// A position has no temperature.
    #[error("position '{position}' has no temperature: a thermal fit needs a temp column")]
    NoTemperature {
        /// The position's id.
        position: String,
    },
    /// A position's temperature is not finite.
    #[error("position '{position}' has a non-finite temperature")]
    BadTemperature {
        /// The position's id.
        position: String,
    },
    /// The plateau gap option is not a positive number.
    #[error("the plateau gap must be a positive number of °C, got {0}")]
    PlateauGap(f64),
    /// A degree above 3.
    #[error("degree {degree} for the {group} is not supported (0…3)")]
    Degree {
        /// The group.
        group: ParameterGroup,
        /// The degree asked for.
        degree: usize,
    },
    /// Not enough plateaus for a degree.
    #[error("a degree-{degree} drift of the {group} needs at least {needed} temperature plateaus, the stand run has {plateaus}")]
    TooFewPlateaus {
        /// The group.
        group: ParameterGroup,
        /// The degree asked for.
        degree: usize,
        /// Plateaus found.
        plateaus: usize,
        /// Plateaus needed (degree + 1).
        needed: usize,
    },
    /// A plateau's own fit failed.
    #[error("plateau at {temp_c:.1} °C: {source}")]
    Plateau {
        /// The plateau's mean temperature, °C.
        temp_c: f64,
        /// Why.
        source: FitError,
    },
    /// The stand run as a whole is unusable (field, readings).
    #[error(transparent)]
    Fit(#[from] FitError),
    /// A coefficient the plateaus cannot determine.
    #[error("the {parameter} coefficient cannot be determined from these plateaus (the joint fit is singular): lower its group's degree")]
    Unidentifiable {
        /// The coefficient.
        parameter: ThermalParameter,
    },
    /// The fitted model is unusable somewhere in the range.
    #[error("the fitted thermal model is unusable: {0}")]
    Unusable(ThermalFault<f64>),
}

/// Plateaus of `positions` by their temperatures: index lists, coldest first.
pub fn group_plateaus(
    positions: &[StandPosition],
    gap_c: f64,
) -> Result<Vec<Vec<usize>>, ThermalFitError> {
    if !(gap_c.is_finite() && gap_c > 0.0) {
        return Err(ThermalFitError::PlateauGap(gap_c));
    }
    let mut temps = Vec::with_capacity(positions.len());
    for (i, p) in positions.iter().enumerate() {
        let t = p.temp.ok_or_else(|| ThermalFitError::NoTemperature {
            position: p.id.clone(),
        })?;
        if !t.is_finite() {
            return Err(ThermalFitError::BadTemperature {
                position: p.id.clone(),
            });
        }
        temps.push((t, i));
    }
    temps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut last = f64::NEG_INFINITY;
    for (t, i) in temps {
        match out.last_mut() {
            Some(group) if t - last <= gap_c => group.push(i),
            _ => out.push(vec![i]),
        }
        last = t;
    }
    Ok(out)
}

/// A triad's joint parameter vector: for each plain parameter `j` (the plain
/// layout's order), its `degree_j + 1` coefficients of τ⁰…τ^degree.
struct Joint {
    layout: Layout,
    degrees: Vec<usize>,
}

impl Joint {
    fn new(layout: Layout, degrees: &Degrees) -> Self {
        let degrees = layout
            .names()
            .into_iter()
            .map(|n| degrees.of(ParameterGroup::of(n)))
            .collect();
        Self { layout, degrees }
    }

    fn len(&self) -> usize {
        self.degrees.iter().map(|d| d + 1).sum()
    }

    /// The plain parameter vector at `tau`.
    fn plain_at(&self, q: &[f64], tau: f64) -> Vec<f64> {
        let mut it = q.iter();
        self.degrees
            .iter()
            .map(|d| {
                // Horner over the coefficients τ⁰…τ^d, highest first.
                let c: Vec<f64> = it.by_ref().take(d + 1).copied().collect();
                c.iter().rev().fold(0.0, |acc, a| acc * tau + a)
            })
            .collect()
    }

    fn model_at(&self, q: &[f64], tau: f64) -> TriadModel<f64> {
        self.layout.model(&self.plain_at(q, tau))
    }

    /// The coefficients of τ^`power` of every plain parameter (0 beyond its degree).
    fn term(&self, q: &[f64], power: usize) -> Vec<f64> {
        let mut offset = 0;
        self.degrees
            .iter()
            .map(|d| {
                let v = if power <= *d {
                    q.get(offset + power).copied().unwrap_or(f64::NAN)
                } else {
                    0.0
                };
                offset += d + 1;
                v
            })
            .collect()
    }

    /// The thermal model: the plain layout read once per power of τ.
    fn thermal(&self, q: &[f64]) -> ThermalTriadModel<f64> {
        let terms: Vec<TriadModel<f64>> = (0..4)
            .map(|k| self.layout.model(&self.term(q, k)))
            .collect();
        let zero = TriadModel {
            axes: [mwd_core::AxisPolynomial {
                full_scale: self.layout.full_scale,
                coefficients: [0.0; 4],
            }; 3],
            non_orthogonality: Default::default(),
            misalignment: Default::default(),
        };
        let t = |k: usize| terms.get(k).copied().unwrap_or(zero);
        let drift = |f: &dyn Fn(&TriadModel<f64>) -> f64| -> Drift<f64> {
            [f(&t(0)), f(&t(1)), f(&t(2)), f(&t(3))]
        };
        let mut m = ThermalTriadModel::constant(&t(0));
        for (a, axis) in m.axes.iter_mut().enumerate() {
            for (k, c) in axis.coefficients.iter_mut().enumerate() {
                *c = drift(&|tm| {
                    tm.axes
                        .get(a)
                        .and_then(|x| x.coefficients.get(k))
                        .copied()
                        .unwrap_or(0.0)
                });
            }
        }
        m.non_orthogonality.w_xy = drift(&|tm| tm.non_orthogonality.w_xy);
        m.non_orthogonality.w_xz = drift(&|tm| tm.non_orthogonality.w_xz);
        m.non_orthogonality.w_yz = drift(&|tm| tm.non_orthogonality.w_yz);
        m.misalignment.alpha = drift(&|tm| tm.misalignment.alpha);
        m.misalignment.beta = drift(&|tm| tm.misalignment.beta);
        m.misalignment.gamma = drift(&|tm| tm.misalignment.gamma);
        m
    }

    fn names(&self, sensor: Sensor) -> Vec<ThermalParameter> {
        self.layout
            .names()
            .into_iter()
            .zip(&self.degrees)
            .flat_map(|(name, d)| {
                (0..=*d).map(move |k| ThermalParameter {
                    sensor,
                    name,
                    power: u8::try_from(k).unwrap_or(u8::MAX),
                })
            })
            .collect()
    }

    fn scales(&self, plain: &[f64]) -> Vec<f64> {
        self.layout
            .scales(plain)
            .into_iter()
            .zip(&self.degrees)
            .flat_map(|(s, d)| std::iter::repeat_n(s, d + 1))
            .collect()
    }

    /// The least-squares polynomials in τ through the per-plateau plain parameters.
    fn start(&self, taus: &[f64], plain: &[Vec<f64>]) -> Vec<f64> {
        let mut q = Vec::with_capacity(self.len());
        for (j, d) in self.degrees.iter().enumerate() {
            let ys: Vec<f64> = plain
                .iter()
                .map(|p| p.get(j).copied().unwrap_or(0.0))
                .collect();
            q.extend(poly_fit(taus, &ys, *d));
        }
        q
    }
}

/// Least-squares coefficients (τ⁰ first) of a degree-`d` polynomial through
/// `(x, y)`; the mean (degree 0) when the system is degenerate.
fn poly_fit(x: &[f64], y: &[f64], d: usize) -> Vec<f64> {
    let n = x.len();
    let a = DMatrix::from_fn(n, d + 1, |i, k| {
        x.get(i).copied().unwrap_or(0.0).powi(k as i32)
    });
    let b = DVector::from_iterator(n, y.iter().copied());
    let mean = y.iter().sum::<f64>() / n.max(1) as f64;
    let fallback = || {
        let mut v = vec![0.0; d + 1];
        if let Some(c) = v.first_mut() {
            *c = mean;
        }
        v
    };
    match a.svd(true, true).solve(&b, 1e-12) {
        Ok(c) if c.iter().all(|v| v.is_finite()) => c.iter().copied().collect(),
        _ => fallback(),
    }
}

/// A plain model's parameters at another full scale: `c_k·(fs / fs_model)^k`.
fn rescaled(m: &TriadModel<f64>, fs: f64) -> TriadModel<f64> {
    let mut m = *m;
    for a in &mut m.axes {
        let ratio = fs / a.full_scale;
        for (k, c) in a.coefficients.iter_mut().enumerate() {
            *c *= ratio.powi(k as i32);
        }
        a.full_scale = fs;
    }
    m
}

/// The single-position data the joint residuals are built from, so the plain fit's
/// residual code serves unchanged (each position has its own model).
fn per_position<'a>(
    sensor: Sensor,
    positions: &'a [StandPosition],
    raw: &[Vec3<f64>],
    reference: &[Vec3<f64>],
    gravity: Option<&[Vec3<f64>]>,
    magnitude: f64,
    layout: Layout,
) -> Vec<TriadData<'a>> {
    positions
        .chunks(1)
        .zip(raw)
        .zip(reference)
        .enumerate()
        .map(|(i, ((p, r), v))| TriadData {
            sensor,
            positions: p,
            raw: vec![*r],
            reference: vec![*v],
            magnitude,
            gravity: gravity
                .and_then(|g| g.get(i))
                .map(|g| vec![*g])
                .unwrap_or_default(),
            layout,
        })
        .collect()
}

/// What one triad's joint refinement found.
struct JointFit {
    q: Vec<f64>,
    dip: f64,
    sigmas: Vec<f64>,
    /// The covariance of `q` (and the dip, last, for the magnetometer).
    covariance: DMatrix<f64>,
    report: StageReport,
}

/// The accelerometer's joint fit as the magnetometer's refinement sees it: its
/// coefficients, their covariance and LM scales, and the magnetometer's data with
/// gravity corrected by other accelerometer coefficients.
struct JointUpstream<'u, 'a> {
    q: &'u [f64],
    covariance: &'u DMatrix<f64>,
    scales: &'u [f64],
    data_with: &'u dyn Fn(&[f64]) -> Vec<TriadData<'a>>,
}

/// Levenberg–Marquardt over a triad's drift coefficients (the magnetometer's local
/// dip last). σ as the single-temperature refinement's (`triad.rs`): the
/// cluster-robust CR2 covariance with one cluster per stand position
/// ([`robust_covariance`]), and for the magnetometer the accelerometer's covariance
/// carried through the corrected gravity ([`sensitivity`]).
#[allow(clippy::too_many_arguments)]
fn refine_joint(
    sensor: Sensor,
    joint: &Joint,
    data: &[TriadData<'_>],
    taus: &[f64],
    q0: &[f64],
    scales: &[f64],
    dip0: f64,
    w: Weights,
    upstream: Option<&JointUpstream<'_, '_>>,
) -> Result<JointFit, ThermalFitError> {
    let with_dip = sensor == Sensor::Magnetometer;
    let split = |q: &[f64]| -> (Vec<f64>, f64) {
        match q.split_last() {
            Some((dip, params)) if with_dip => (params.to_vec(), *dip),
            _ => (q.to_vec(), 0.0),
        }
    };
    let residuals_of = |data: &[TriadData<'_>], q: &[f64]| -> Vec<Vec<f64>> {
        let (params, dip) = split(q);
        data.iter()
            .zip(taus)
            .map(|(d, tau)| d.weighted_residuals(&joint.model_at(&params, *tau), dip, w))
            .collect()
    };
    let residuals = |q: &[f64]| -> Vec<f64> { residuals_of(data, q).concat() };
    let mut q = q0.to_vec();
    let mut qs = scales.to_vec();
    if with_dip {
        q.push(dip0);
        qs.push(0.05);
    }
    let (q_opt, j, run) = levenberg_marquardt(residuals, &q, &qs, 200);
    let (m, n) = j.shape();
    let report = StageReport {
        sensor,
        stage: Stage::Refinement,
        cost_start: run.cost_start,
        cost_end: run.cost_end,
        iterations: run.iterations,
        hit_iteration_limit: run.hit_iteration_limit,
        degrees_of_freedom: Some(m.saturating_sub(n)),
    };
    let unidentifiable = |k: usize| {
        let parameter = joint
            .names(sensor)
            .get(k)
            .copied()
            .unwrap_or(ThermalParameter {
                sensor,
                name: Parameter::LocalDip,
                power: 0,
            });
        ThermalFitError::Unidentifiable { parameter }
    };
    // One cluster per stand position: its magnitude and angle residuals share the
    // position's sensor noise and dial error.
    let per_position = residuals_of(data, &q_opt);
    let cluster: Vec<usize> = per_position
        .iter()
        .enumerate()
        .flat_map(|(i, r)| std::iter::repeat_n(i, r.len()))
        .collect();
    let r_opt = per_position.concat();
    let mut covariance = robust_covariance(
        &j,
        &r_opt,
        |i| cluster.get(i).copied().unwrap_or(0),
        per_position.len(),
    )
    .map_err(unidentifiable)?;
    if let Some(up) = upstream {
        let residuals_with = |a: &[f64]| residuals_of(&(up.data_with)(a), &q_opt).concat();
        if let Some(d) = sensitivity(&j, up.q, up.scales, residuals_with) {
            covariance += &d * up.covariance * d.transpose();
        }
    }
    let sigmas = sigmas_of(&covariance);
    let dip = if with_dip {
        q_opt.last().copied().unwrap_or(dip0)
    } else {
        dip0
    };
    Ok(JointFit {
        q: q_opt.iter().take(joint.len()).copied().collect(),
        dip,
        sigmas,
        covariance,
        report,
    })
}

/// The degrees to fit with, checked against the plateaus.
fn choose_degrees(
    opts: &ThermalOptions,
    plateaus: usize,
    warnings: &mut Vec<String>,
) -> Result<Degrees, ThermalFitError> {
    let degrees = opts
        .degrees
        .unwrap_or_else(|| Degrees::all(2.min(plateaus.saturating_sub(1))));
    for (group, degree) in degrees.groups() {
        if group == ParameterGroup::Higher && opts.fit.order < 2 {
            // An order-1 fit has no higher terms to drift.
            continue;
        }
        if degree > mwd_core::thermal::MAX_DRIFT_DEGREE {
            return Err(ThermalFitError::Degree { group, degree });
        }
        if degree + 1 > plateaus {
            return Err(ThermalFitError::TooFewPlateaus {
                group,
                degree,
                plateaus,
                needed: degree + 1,
            });
        }
    }
    let top = degrees.max_used(opts.fit.order);
    if top >= 1 && top + 1 == plateaus {
        warnings.push(format!(
            "{plateaus} plateaus determine a degree-{top} drift exactly: accuracy between the plateaus is untested; add a plateau to check it"
        ));
    }
    Ok(degrees)
}

/// How far the calibrated range reaches beyond the coldest and warmest position
/// means, °C: a position's readings scatter around its mean (a probe's reading
/// jitters by tenths of a degree), and the model is smooth over this much.
pub const RANGE_MARGIN_C: f64 = 1.0;

/// Fits both triads over temperature (see the module docs), the degrees chosen as
/// [`super::cross_validation`] says, and reports the cross-validation.
pub fn fit_thermal(
    positions: &[StandPosition],
    field: &FieldReference,
    opts: &ThermalOptions,
) -> Result<ThermalFit, ThermalFitError> {
    let groups = group_plateaus(positions, opts.plateau_gap_c)?;
    check_readings(positions)?;
    // The given degrees are checked against the plateaus before any reduced fit.
    choose_degrees(opts, groups.len(), &mut Vec::new())?;
    let choice = super::cross_validation::choose(positions, field, opts, &groups)?;
    let mut fit = fit_with_degrees(positions, field, opts, choice.degrees)?;
    fit.degree_choice = Some(choice);
    Ok(fit)
}

/// [`fit_thermal`] at the given degrees, without cross-validation.
pub(super) fn fit_with_degrees(
    positions: &[StandPosition],
    field: &FieldReference,
    opts: &ThermalOptions,
    degrees: Degrees,
) -> Result<ThermalFit, ThermalFitError> {
    let opts = &ThermalOptions {
        degrees: Some(degrees),
        ..*opts
    };
    let groups = group_plateaus(positions, opts.plateau_gap_c)?;
    check_readings(positions)?;
    let mut warnings = Vec::new();
    let degrees = choose_degrees(opts, groups.len(), &mut warnings)?;
    let temp_of = |i: usize| positions.get(i).and_then(|p| p.temp).unwrap_or(f64::NAN);

    // Per-plateau fits.
    let mut plateaus = Vec::with_capacity(groups.len());
    for idx in groups {
        let subset: Vec<StandPosition> = idx
            .iter()
            .filter_map(|i| positions.get(*i).cloned())
            .collect();
        let temps: Vec<f64> = idx.iter().map(|i| temp_of(*i)).collect();
        let temp_c = temps.iter().sum::<f64>() / temps.len().max(1) as f64;
        let fitted = fit(&subset, field, &opts.fit)
            .map_err(|source| ThermalFitError::Plateau { temp_c, source })?;
        warnings.extend(
            fitted
                .warnings
                .iter()
                .map(|w| format!("plateau {temp_c:.1} °C: {w}")),
        );
        plateaus.push(PlateauFit {
            temp_c,
            min_c: temps.iter().copied().fold(f64::INFINITY, f64::min),
            max_c: temps.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            positions: idx,
            fit: fitted,
        });
    }

    // The range covers every position, widened by the scatter of a position's
    // own readings around its mean (RANGE_MARGIN_C), so the stand's own samples
    // are inside it; a single plateau gets at least 1 °C.
    let lo = plateaus.first().map_or(f64::NAN, |p| p.min_c) - RANGE_MARGIN_C;
    let hi = plateaus.last().map_or(f64::NAN, |p| p.max_c) + RANGE_MARGIN_C;
    let (lo, hi) = if hi - lo < 1.0 {
        let mid = 0.5 * (lo + hi);
        (mid - 0.5, mid + 0.5)
    } else {
        (lo, hi)
    };
    let range = TemperatureRange::new(lo, hi).map_err(|_| ThermalFitError::BadTemperature {
        position: positions.first().map(|p| p.id.clone()).unwrap_or_default(),
    })?;
    let taus: Vec<f64> = (0..positions.len())
        .map(|i| range.tau_unclamped(temp_of(i)))
        .collect();
    let plateau_taus: Vec<f64> = plateaus
        .iter()
        .map(|p| range.tau_unclamped(p.temp_c))
        .collect();

    let refs = reference_vectors(positions, field);
    let g_raw: Vec<Vec3<f64>> = positions.iter().map(|p| p.g_raw).collect();
    let b_raw: Vec<Vec3<f64>> = positions.iter().map(|p| p.b_raw).collect();
    let g_ref: Vec<Vec3<f64>> = refs.iter().map(|r| r.0).collect();
    let b_ref: Vec<Vec3<f64>> = refs.iter().map(|r| r.1).collect();
    let fs_g = normalizing_scale(&g_raw);
    let fs_b = normalizing_scale(&b_raw);
    let order = opts.fit.order;
    let joint_g = Joint::new(
        Layout {
            order,
            full_scale: fs_g,
        },
        &degrees,
    );
    let joint_b = Joint::new(
        Layout {
            order,
            full_scale: fs_b,
        },
        &degrees,
    );
    let plain = |joint: &Joint, m: &TriadModel<f64>| {
        joint.layout.params(&rescaled(m, joint.layout.full_scale))
    };
    let start_g: Vec<Vec<f64>> = plateaus
        .iter()
        .map(|p| plain(&joint_g, &p.fit.accelerometer.model))
        .collect();
    let start_b: Vec<Vec<f64>> = plateaus
        .iter()
        .map(|p| plain(&joint_b, &p.fit.magnetometer.model))
        .collect();
    let fo = &opts.fit;

    // Accelerometer.
    let data_g = per_position(
        Sensor::Accelerometer,
        positions,
        &g_raw,
        &g_ref,
        None,
        1.0,
        joint_g.layout,
    );
    let q0 = joint_g.start(&plateau_taus, &start_g);
    let scales_g = joint_g.scales(start_g.first().map_or(&[][..], |v| v));
    let wg = Weights {
        magnitude: fo.accel_sigma_g,
        angle: fo.dial_sigma_deg,
    };
    let jg = refine_joint(
        Sensor::Accelerometer,
        &joint_g,
        &data_g,
        &taus,
        &q0,
        &scales_g,
        0.0,
        wg,
        None,
    )?;

    // Magnetometer, against the thermally corrected gravity.
    let gravity_with = |q: &[f64]| -> Vec<Vec3<f64>> {
        g_raw
            .iter()
            .zip(&taus)
            .map(|(r, t)| TriadCorrection::new(&joint_g.model_at(q, *t)).correct(*r))
            .collect()
    };
    let data_b_with = |q: &[f64]| {
        per_position(
            Sensor::Magnetometer,
            positions,
            &b_raw,
            &b_ref,
            Some(&gravity_with(q)),
            field.b_total,
            joint_b.layout,
        )
    };
    let data_b = data_b_with(&jg.q);
    let q0 = joint_b.start(&plateau_taus, &start_b);
    let scales = joint_b.scales(start_b.first().map_or(&[][..], |v| v));
    let dip0 =
        plateaus.iter().map(|p| p.fit.fitted_dip_deg).sum::<f64>() / plateaus.len().max(1) as f64;
    let wb = Weights {
        magnitude: fo.mag_sigma_nt,
        angle: fo.dial_sigma_deg,
    };
    let jb = refine_joint(
        Sensor::Magnetometer,
        &joint_b,
        &data_b,
        &taus,
        &q0,
        &scales,
        dip0,
        wb,
        Some(&JointUpstream {
            q: &jg.q,
            covariance: &jg.covariance,
            scales: &scales_g,
            data_with: &data_b_with,
        }),
    )?;

    let model = ThermalProbeModel {
        range,
        accelerometer: joint_g.thermal(&jg.q),
        magnetometer: joint_b.thermal(&jb.q),
    };
    if let Some(fault) = model.invalid_field() {
        return Err(ThermalFitError::Unusable(fault));
    }
    if (jb.dip - field.dip).abs() > 0.45 {
        warnings.push(format!(
            "the fitted local dip {:.3}° differs from the reference {:.3}° by more than the 0.45° QC tolerance",
            jb.dip, field.dip
        ));
    }
    let mut parameters: Vec<ThermalEstimate> = Vec::new();
    for (names, q, sigmas) in [
        (joint_g.names(Sensor::Accelerometer), &jg.q, &jg.sigmas),
        (joint_b.names(Sensor::Magnetometer), &jb.q, &jb.sigmas),
    ] {
        parameters.extend(names.into_iter().zip(q.iter()).zip(sigmas.iter()).map(
            |((parameter, value), sigma)| ThermalEstimate {
                parameter,
                value: *value,
                sigma: *sigma,
            },
        ));
    }
    parameters.push(ThermalEstimate {
        parameter: ThermalParameter {
            sensor: Sensor::Magnetometer,
            name: Parameter::LocalDip,
            power: 0,
        },
        value: jb.dip,
        sigma: jb.sigmas.last().copied().unwrap_or(f64::NAN),
    });
    for s in [&jg.report, &jb.report] {
        if s.hit_iteration_limit {
            warnings.push(format!(
                "joint {} stopped at its iteration limit ({} iterations)",
                s.name(),
                s.iterations
            ));
        }
    }
    Ok(ThermalFit {
        model,
        range_c: (range.min(), range.max()),
        degrees,
        plateaus,
        parameters,
        stages: vec![jg.report, jb.report],
        fitted_dip_deg: jb.dip,
        warnings,
        degree_choice: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(temp: Option<f64>, id: &str) -> StandPosition {
        StandPosition {
            id: id.into(),
            inc: 30.0,
            azi: 0.0,
            hs: 0.0,
            g_raw: Vec3::new(0.1, 0.2, 0.9),
            b_raw: Vec3::new(1.0, 2.0, 3.0),
            samples: 1,
            g_scatter: None,
            b_scatter: None,
            temp,
        }
    }

    #[test]
    fn plateaus_split_at_gaps() {
        let p: Vec<StandPosition> = [50.2, 0.1, 49.9, -0.2, 100.0, 104.0, 110.0]
            .iter()
            .enumerate()
            .map(|(i, t)| at(Some(*t), &format!("P{i}")))
            .collect();
        let g = group_plateaus(&p, 5.0).unwrap();
        // 100 and 104 are within 5 °C, 104 → 110 is not.
        assert_eq!(g, vec![vec![3, 1], vec![2, 0], vec![4, 5], vec![6]]);
        assert_eq!(
            group_plateaus(&p, 0.0),
            Err(ThermalFitError::PlateauGap(0.0))
        );
        let mut q = p.clone();
        q[2].temp = None;
        assert_eq!(
            group_plateaus(&q, 5.0),
            Err(ThermalFitError::NoTemperature {
                position: "P2".into()
            })
        );
    }

    #[test]
    fn degrees_are_refused_beyond_the_plateaus() {
        let mut w = Vec::new();
        let opts = ThermalOptions {
            degrees: Some(Degrees {
                misalignment: 3,
                ..Degrees::all(1)
            }),
            ..ThermalOptions::default()
        };
        let e = choose_degrees(&opts, 3, &mut w).unwrap_err();
        assert_eq!(
            e,
            ThermalFitError::TooFewPlateaus {
                group: ParameterGroup::Misalignment,
                degree: 3,
                plateaus: 3,
                needed: 4
            }
        );
        assert!(e
            .to_string()
            .contains("needs at least 4 temperature plateaus"));
        // The default: min(2, plateaus − 1), warned about when exactly determined.
        let d = choose_degrees(&ThermalOptions::default(), 3, &mut w).unwrap();
        assert_eq!(d, Degrees::all(2));
        assert_eq!(w.len(), 1);
        w.clear();
        assert_eq!(
            choose_degrees(&ThermalOptions::default(), 5, &mut w).unwrap(),
            Degrees::all(2)
        );
        assert!(w.is_empty());
        assert_eq!(
            choose_degrees(&ThermalOptions::default(), 1, &mut w).unwrap(),
            Degrees::all(0)
        );
        // Higher terms only count from order 2.
        let higher = Degrees {
            higher: 3,
            ..Degrees::all(1)
        };
        let mut opts = ThermalOptions {
            degrees: Some(higher),
            ..ThermalOptions::default()
        };
        assert_eq!(choose_degrees(&opts, 2, &mut w), Ok(higher));
        opts.fit.order = 2;
        assert!(matches!(
            choose_degrees(&opts, 2, &mut w),
            Err(ThermalFitError::TooFewPlateaus {
                group: ParameterGroup::Higher,
                ..
            })
        ));
    }

    #[test]
    fn poly_fit_recovers_a_quadratic() {
        // y = 1 − 2x + 0.5x² at four points: exact.
        let x = [-1.0, -0.3, 0.4, 1.0];
        let y: Vec<f64> = x.iter().map(|x| 1.0 - 2.0 * x + 0.5 * x * x).collect();
        let c = poly_fit(&x, &y, 2);
        for (a, b) in c.iter().zip([1.0, -2.0, 0.5]) {
            assert!((a - b).abs() < 1e-12, "{c:?}");
        }
    }

    #[test]
    fn rescaling_keeps_the_polynomial() {
        let m = TriadModel {
            axes: [mwd_core::AxisPolynomial {
                full_scale: 2.0,
                coefficients: [0.1, 1.0, 0.2, -0.3],
            }; 3],
            ..TriadModel::identity()
        };
        let r = rescaled(&m, 5.0);
        for raw in [-3.0, 0.7, 4.0] {
            let (a, b) = (m.axes[0].linearize(raw), r.axes[0].linearize(raw));
            assert!((a - b).abs() < 1e-12);
        }
    }
}
