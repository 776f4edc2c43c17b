//! Fitting a probe's sensor corrections from stand positions (DESIGN.md "Fitting on
//! the stand").
//!
//! Per triad, in order:
//!
//! 1. **Start** (closed form): a linear least-squares affine map from the raw
//!    readings to the reference vectors the stand angles and the reference field
//!    imply, split by a QL decomposition into rotation × (non-orthogonality ×
//!    scale) plus bias. Nelder–Mead never starts blind.
//! 2. **Q1** (the paper's first stage, argmin `NelderMead`): linearization and
//!    non-orthogonality that make the corrected magnitudes equal; the overall scale
//!    is then fixed by 1 g or the reference Btotal. Needs no stand angles.
//! 3. **Q2** (the paper's second stage, `NelderMead`): the misalignment angles from
//!    the stand's inclination and high side (accelerometer), or from the magnetic
//!    azimuth computed with the corrected accelerometer and from dip constancy
//!    (magnetometer).
//! 4. **Refinement** (unless `--method paper`): a Levenberg–Marquardt least squares
//!    over every parameter at once, each residual weighted by its noise (sensor
//!    noise for magnitudes, dial error for angles); its Jacobian at the optimum gives
//!    the parameter uncertainties.
//!
//! Costs never return NaN or infinity (argmin's Nelder–Mead cannot cope): a
//! non-finite value becomes a large finite penalty.
//!
//! The small dense matrices here are indexed directly: every index is bounded by the
//! dimensions the same function gave the matrix, never by input data.
#![allow(clippy::indexing_slicing)]

use crate::stand::{StandData, StandPosition};
use argmin::core::{CostFunction, Executor, State, TerminationReason, TerminationStatus};
use argmin::solver::neldermead::NelderMead;
use mwd_core::{
    angle_difference, ideal_vectors, AxisPolynomial, EarthField, Misalignment, NonOrthogonality,
    Orientation, ProbeModel, Survey, TriadCorrection, TriadModel, Vec3,
};
use nalgebra::{DMatrix, DVector, Matrix3};
use serde::Serialize;

/// A cost that cannot be computed counts as this (finite, so Nelder–Mead stays sane).
const PENALTY: f64 = 1e30;

/// How to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Linearization order, 1…3.
    pub order: usize,
    /// The paper's two stages only, without the joint refinement.
    pub paper_only: bool,
    /// Nelder–Mead iteration limit per stage.
    pub max_iters: u64,
    /// Stand dial error, degrees (weights the angle residuals).
    pub dial_sigma_deg: f64,
    /// Accelerometer noise of a position mean, g (weights the magnitude residuals).
    pub accel_sigma_g: f64,
    /// Magnetometer noise of a position mean, nT.
    pub mag_sigma_nt: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            order: 1,
            paper_only: false,
            max_iters: 20_000,
            dial_sigma_deg: 0.02,
            accel_sigma_g: 1e-4,
            mag_sigma_nt: 20.0,
        }
    }
}

/// Why a stand run cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// The order is not 1, 2 or 3.
    #[error("polynomial order {0} is not supported (1, 2 or 3)")]
    Order(usize),
    /// Not enough positions for the parameters.
    #[error("{positions} stand positions cannot determine the {parameters} {sensor} parameters of an order-{order} fit: need at least {needed}")]
    TooFewPositions {
        /// Distinct positions.
        positions: usize,
        /// Parameters of the triad.
        parameters: usize,
        /// The triad.
        sensor: &'static str,
        /// The order.
        order: usize,
        /// Positions needed.
        needed: usize,
    },
    /// Every position has (nearly) the same high side.
    #[error("all positions are at one toolface (high side spread {spread:.1}°): the cross axes cannot be told apart; rotate the probe to at least three toolfaces")]
    OneToolface {
        /// Largest circular distance between toolfaces of inclined positions, degrees.
        spread: f64,
    },
    /// Every position has (nearly) the same inclination.
    #[error("all positions are at one inclination (spread {spread:.1}°): the tool axis cannot be told from the cross axes; use several inclinations")]
    OneInclination {
        /// Inclination range, degrees.
        spread: f64,
    },
    /// A parameter cannot be identified from this design.
    #[error("the {sensor} parameter {parameter} cannot be determined from these stand positions (the fit is singular)")]
    Unidentifiable {
        /// The triad.
        sensor: &'static str,
        /// The parameter.
        parameter: String,
    },
    /// The raw readings are unusable (zero, non-finite).
    #[error("{0}")]
    BadData(String),
    /// The optimizer failed.
    #[error("the {stage} stage failed: {message}")]
    Optimizer {
        /// The stage.
        stage: String,
        /// What happened.
        message: String,
    },
    /// The fitted correction is unusable.
    #[error("the fitted {sensor} correction is unusable: {field}")]
    Unusable {
        /// The triad.
        sensor: &'static str,
        /// Why.
        field: String,
    },
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamEstimate {
    /// Name (`x.c0`, `w_xy`, `alpha_deg` …).
    pub name: String,
    /// Value.
    pub value: f64,
    /// One standard deviation, from the Jacobian at the optimum (refined fits only).
    pub sigma: Option<f64>,
}

/// What one optimization stage did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageReport {
    /// The stage.
    pub stage: String,
    /// Cost at the start.
    pub cost_start: f64,
    /// Cost at the end.
    pub cost_end: f64,
    /// Iterations run.
    pub iterations: u64,
    /// The iteration limit stopped it.
    pub hit_iteration_limit: bool,
}

/// One triad's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TriadFit {
    /// The correction.
    pub model: TriadModel<f64>,
    /// Its parameters with uncertainties.
    pub parameters: Vec<ParamEstimate>,
    /// The stages, in order.
    pub stages: Vec<StageReport>,
    /// Final Q1 (mean squared magnitude deviation, in output units²).
    pub q1: f64,
    /// Final Q2 (mean squared angle error, degrees²).
    pub q2: f64,
}

/// The whole fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeFit {
    /// Accelerometer.
    pub accelerometer: TriadFit,
    /// Magnetometer.
    pub magnetometer: TriadFit,
    /// The local dip the magnetometer fit found, degrees.
    pub fitted_dip_deg: f64,
    /// Things the technician should know.
    pub warnings: Vec<String>,
}

impl ProbeFit {
    /// The correction of both triads.
    pub fn model(&self) -> ProbeModel<f64> {
        ProbeModel {
            accelerometer: self.accelerometer.model,
            magnetometer: self.magnetometer.model,
        }
    }
}

/// Which triad, for the shared code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Which {
    Accel,
    Mag,
}

impl Which {
    fn name(self) -> &'static str {
        match self {
            Which::Accel => "accelerometer",
            Which::Mag => "magnetometer",
        }
    }
}

/// Layout of a triad's parameter vector: per axis `c0…c_order`, then `w_xy, w_xz,
/// w_yz`, then `alpha, beta, gamma` (degrees).
#[derive(Debug, Clone, Copy)]
struct Layout {
    order: usize,
    full_scale: f64,
}

impl Layout {
    fn per_axis(&self) -> usize {
        self.order + 1
    }
    fn lin_len(&self) -> usize {
        3 * self.per_axis()
    }
    fn len(&self) -> usize {
        self.lin_len() + 6
    }
    fn names(&self) -> Vec<String> {
        let mut v = Vec::new();
        for a in ["x", "y", "z"] {
            for k in 0..self.per_axis() {
                v.push(format!("{a}.c{k}"));
            }
        }
        v.extend(["w_xy", "w_xz", "w_yz", "alpha_deg", "beta_deg", "gamma_deg"].map(String::from));
        v
    }
    fn model(&self, p: &[f64]) -> TriadModel<f64> {
        let g = |i: usize| p.get(i).copied().unwrap_or(f64::NAN);
        let n = self.per_axis();
        let axis = |a: usize| {
            let mut c = [0.0; 4];
            for (k, ck) in c.iter_mut().enumerate().take(n) {
                *ck = g(a * n + k);
            }
            AxisPolynomial {
                full_scale: self.full_scale,
                coefficients: c,
            }
        };
        let l = self.lin_len();
        TriadModel {
            axes: [axis(0), axis(1), axis(2)],
            non_orthogonality: NonOrthogonality {
                w_xy: g(l),
                w_xz: g(l + 1),
                w_yz: g(l + 2),
            },
            misalignment: Misalignment {
                alpha: g(l + 3),
                beta: g(l + 4),
                gamma: g(l + 5),
            },
        }
    }
    fn params(&self, m: &TriadModel<f64>) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.len());
        for a in &m.axes {
            v.extend(a.coefficients.iter().take(self.per_axis()));
        }
        let (n, r) = (m.non_orthogonality, m.misalignment);
        v.extend([n.w_xy, n.w_xz, n.w_yz, r.alpha, r.beta, r.gamma]);
        v
    }
    /// Typical size of a change in each parameter (for simplex steps and
    /// finite-difference Jacobians).
    fn scales(&self, p: &[f64]) -> Vec<f64> {
        let n = self.per_axis();
        let mut s = Vec::with_capacity(self.len());
        for a in 0..3 {
            let c1 = p.get(a * n + 1).copied().unwrap_or(1.0).abs().max(1e-12);
            s.extend(std::iter::repeat_n(c1 * 1e-3, n));
        }
        s.extend([1e-3, 1e-3, 1e-3, 0.05, 0.05, 0.05]);
        s
    }
}

/// The data of one triad's fit.
struct TriadData<'a> {
    which: Which,
    positions: &'a [StandPosition],
    raw: Vec<Vec3<f64>>,
    /// Reference vectors (accelerometer: gravity; magnetometer: field).
    reference: Vec<Vec3<f64>>,
    magnitude: f64,
    /// Corrected gravity at each position (magnetometer fit only).
    gravity: Vec<Vec3<f64>>,
    layout: Layout,
}

fn corrected(model: &TriadModel<f64>, raw: &[Vec3<f64>]) -> Vec<Vec3<f64>> {
    let c = TriadCorrection::new(model);
    raw.iter().map(|r| c.correct(*r)).collect()
}

fn finite_or_penalty(v: f64) -> f64 {
    if v.is_finite() {
        v.min(PENALTY)
    } else {
        PENALTY
    }
}

impl TriadData<'_> {
    /// Q1 = Σ (D_i − DP)² / N with DP = √(Σ D_i² / N), relative to DP² so it does
    /// not depend on the overall scale.
    fn q1_relative(&self, model: &TriadModel<f64>) -> f64 {
        let d: Vec<f64> = corrected(model, &self.raw)
            .iter()
            .map(|v| v.norm())
            .collect();
        let n = d.len() as f64;
        let dp2 = d.iter().map(|x| x * x).sum::<f64>() / n;
        let dp = dp2.sqrt();
        finite_or_penalty(d.iter().map(|x| (x - dp).powi(2)).sum::<f64>() / n / dp2)
    }

    /// Angle residuals in degrees: accelerometer ΔINC and sin(INC)·ΔHS;
    /// magnetometer sin(INC)·ΔAZ and the dip's deviation from `dip`.
    fn angle_residuals(&self, model: &TriadModel<f64>, dip: f64, out: &mut Vec<f64>) {
        let v = corrected(model, &self.raw);
        for (i, (p, x)) in self.positions.iter().zip(&v).enumerate() {
            let sin_i = p.inc.to_radians().sin();
            match self.which {
                Which::Accel => match Survey::from_vectors(*x, Vec3::new(1.0, 0.0, 0.0)) {
                    Ok(s) => {
                        out.push(s.inclination - p.inc);
                        out.push(
                            s.gravity_toolface
                                .map_or(0.0, |t| sin_i * angle_difference(t, p.hs)),
                        );
                    }
                    Err(_) => out.extend([PENALTY.sqrt(), PENALTY.sqrt()]),
                },
                Which::Mag => match self.gravity.get(i).map(|g| Survey::from_vectors(*g, *x)) {
                    Some(Ok(s)) => {
                        out.push(
                            s.azimuth
                                .map_or(0.0, |a| sin_i * angle_difference(a, p.azi)),
                        );
                        out.push(s.dip - dip);
                    }
                    _ => out.extend([PENALTY.sqrt(), PENALTY.sqrt()]),
                },
            }
        }
    }

    fn mean_dip(&self, model: &TriadModel<f64>) -> f64 {
        let v = corrected(model, &self.raw);
        let dips: Vec<f64> = self
            .gravity
            .iter()
            .zip(&v)
            .filter_map(|(g, b)| Survey::from_vectors(*g, *b).ok().map(|s| s.dip))
            .collect();
        dips.iter().sum::<f64>() / dips.len().max(1) as f64
    }

    fn q2(&self, model: &TriadModel<f64>, dip: f64) -> f64 {
        let mut r = Vec::new();
        self.angle_residuals(model, dip, &mut r);
        finite_or_penalty(r.iter().map(|x| x * x).sum::<f64>() / self.positions.len() as f64)
    }
}

/// Least-squares affine map `reference ≈ A·r + b` (r the normalized raw reading),
/// split into the sensor model: `A = R·N·diag(c1)`, `b = R·N·c0`.
fn linear_start(data: &TriadData<'_>) -> Result<TriadModel<f64>, FitError> {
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
    let w = svd.solve(&y, 1e-12).map_err(|e| {
        FitError::BadData(format!(
            "{}: the readings do not determine a linear map ({e})",
            data.which.name()
        ))
    })?;
    let a = Matrix3::from_fn(|i, j| w[(j, i)]);
    let b = nalgebra::Vector3::new(w[(3, 0)], w[(3, 1)], w[(3, 2)]);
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
    let d = [l[(0, 0)], l[(1, 1)], l[(2, 2)]];
    if d.iter().any(|v| !v.is_finite() || v.abs() < 1e-12) {
        return Err(FitError::BadData(format!(
            "{}: the readings do not vary with orientation on every axis",
            data.which.name()
        )));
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

struct Objective<F: Fn(&[f64]) -> f64>(F);

impl<F: Fn(&[f64]) -> f64> CostFunction for Objective<F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(finite_or_penalty((self.0)(p)))
    }
}

/// Minimizes `cost` over `x0 + steps ⊙ u` with Nelder–Mead from a simplex of unit
/// steps; returns the best point and the stage report.
fn nelder_mead(
    stage: &str,
    cost: impl Fn(&[f64]) -> f64,
    x0: &[f64],
    steps: &[f64],
    max_iters: u64,
) -> Result<(Vec<f64>, StageReport), FitError> {
    let to_x = |u: &[f64]| -> Vec<f64> {
        x0.iter()
            .zip(steps)
            .zip(u)
            .map(|((x, s), u)| x + s * u)
            .collect()
    };
    let objective = Objective(|u: &[f64]| cost(&to_x(u)));
    let start = finite_or_penalty(objective.0(&vec![0.0; x0.len()]));
    let mut simplex = vec![vec![0.0; x0.len()]];
    for i in 0..x0.len() {
        let mut v = vec![0.0; x0.len()];
        if let Some(e) = v.get_mut(i) {
            *e = 1.0;
        }
        simplex.push(v);
    }
    let err = |e: argmin::core::Error| FitError::Optimizer {
        stage: stage.to_string(),
        message: e.to_string(),
    };
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-14)
        .map_err(err)?;
    let res = Executor::new(objective, solver)
        .configure(|s| s.max_iters(max_iters))
        .run()
        .map_err(err)?;
    let state = res.state();
    let best = state
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| vec![0.0; x0.len()]);
    let hit = matches!(
        state.get_termination_status(),
        TerminationStatus::Terminated(TerminationReason::MaxItersReached)
    );
    let x = to_x(&best);
    let report = StageReport {
        stage: stage.to_string(),
        cost_start: start,
        cost_end: finite_or_penalty(cost(&x)),
        iterations: state.get_iter(),
        hit_iteration_limit: hit,
    };
    Ok((x, report))
}

/// Levenberg–Marquardt on `residuals(p)`; returns the optimum, the Jacobian there,
/// and the stage report.
fn levenberg_marquardt(
    stage: &str,
    residuals: impl Fn(&[f64]) -> Vec<f64>,
    p0: &[f64],
    scales: &[f64],
    max_iters: u64,
) -> (Vec<f64>, DMatrix<f64>, StageReport) {
    let cost = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let jacobian = |p: &[f64]| {
        let r0 = residuals(p);
        let mut j = DMatrix::<f64>::zeros(r0.len(), p.len());
        for k in 0..p.len() {
            let h = scales.get(k).copied().unwrap_or(1e-6) * 1e-3;
            let mut a = p.to_vec();
            let mut b = p.to_vec();
            if let (Some(x), Some(y)) = (a.get_mut(k), b.get_mut(k)) {
                *x += h;
                *y -= h;
            }
            let (ra, rb) = (residuals(&a), residuals(&b));
            for (i, (x, y)) in ra.iter().zip(&rb).enumerate() {
                j[(i, k)] = (x - y) / (2.0 * h);
            }
        }
        (r0, j)
    };
    let mut p = p0.to_vec();
    let (mut r, mut j) = jacobian(&p);
    let start = cost(&r);
    let mut current = start;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < max_iters {
        iterations += 1;
        let jt = j.transpose();
        let jtj = &jt * &j;
        let g = &jt * DVector::from_column_slice(&r);
        let mut improved = false;
        for _ in 0..20 {
            let mut a = jtj.clone();
            for k in 0..a.nrows() {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-300);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = p.iter().zip(step.iter()).map(|(x, d)| x + d).collect();
            let rt = residuals(&trial);
            let ct = cost(&rt);
            if ct.is_finite() && ct < current {
                let gain = (current - ct) / current.max(1e-300);
                p = trial;
                current = ct;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                if gain < 1e-13 {
                    converged = true;
                }
                break;
            }
            lambda *= 4.0;
        }
        if !improved || converged {
            break;
        }
        (r, j) = jacobian(&p);
    }
    let (r_end, j_end) = jacobian(&p);
    let report = StageReport {
        stage: stage.to_string(),
        cost_start: start,
        cost_end: cost(&r_end),
        iterations,
        hit_iteration_limit: iterations >= max_iters && !converged,
    };
    (p, j_end, report)
}

/// Parameter uncertainties `σ = √diag(s²·(JᵀJ)⁻¹)`, or the name of an unidentifiable
/// parameter when `JᵀJ` is singular.
fn uncertainties(
    j: &DMatrix<f64>,
    residual_cost: f64,
    names: &[String],
) -> Result<Vec<f64>, String> {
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
                return Err(names.get(k).cloned().unwrap_or_default());
            }
        }
    }
    let dof = (m as f64 - p as f64).max(1.0);
    let s2 = residual_cost / dof;
    let jtj = js.transpose() * &js;
    let inv = jtj
        .try_inverse()
        .ok_or_else(|| names.first().cloned().unwrap_or_default())?;
    Ok((0..p)
        .map(|k| (s2 * inv[(k, k)]).max(0.0).sqrt() / norms.get(k).copied().unwrap_or(1.0))
        .collect())
}

fn check_design(stand: &StandData, order: usize) -> Result<(), FitError> {
    let positions = &stand.positions;
    let parameters = 3 * (order + 1) + 6;
    // Three residuals per position (a magnitude, two angles), and some to spare.
    let needed = parameters.div_ceil(3) + 1;
    if positions.len() < needed {
        return Err(FitError::TooFewPositions {
            positions: positions.len(),
            parameters,
            sensor: "accelerometer",
            order,
            needed,
        });
    }
    let incs: Vec<f64> = positions.iter().map(|p| p.inc).collect();
    let spread = incs.iter().copied().fold(f64::MIN, f64::max)
        - incs.iter().copied().fold(f64::MAX, f64::min);
    if spread < 10.0 {
        return Err(FitError::OneInclination { spread });
    }
    let tf: Vec<f64> = positions
        .iter()
        .filter(|p| p.inc > 5.0 && p.inc < 175.0)
        .map(|p| p.hs)
        .collect();
    let tf_spread = tf
        .iter()
        .flat_map(|a| tf.iter().map(move |b| angle_difference(*a, *b).abs()))
        .fold(0.0, f64::max);
    if tf_spread < 30.0 {
        return Err(FitError::OneToolface { spread: tf_spread });
    }
    Ok(())
}

fn normalizing_scale(raw: &[Vec3<f64>]) -> f64 {
    raw.iter()
        .flat_map(|v| v.to_array())
        .fold(0.0_f64, |m, x| m.max(x.abs()))
}

fn fit_triad(
    data: &TriadData<'_>,
    opts: &FitOptions,
    warnings: &mut Vec<String>,
) -> Result<(TriadFit, f64), FitError> {
    let which = data.which;
    let layout = data.layout;
    let mut stages = Vec::new();
    let start = linear_start(data)?;
    let mut p = layout.params(&start);
    let scales = layout.scales(&p);
    let lin = layout.lin_len();

    // Q1: linearization + non-orthogonality (rotation does not change magnitudes).
    let q1_idx: Vec<usize> = (0..lin + 3).collect();
    let base = p.clone();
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
    let (x, rep) = nelder_mead(
        &format!("{} Q1 (Nelder–Mead)", which.name()),
        q1_cost,
        &x0,
        &s0,
        opts.max_iters,
    )?;
    stages.push(rep);
    for (k, v) in q1_idx.iter().zip(&x) {
        if let Some(f) = p.get_mut(*k) {
            *f = *v;
        }
    }
    // Fix the overall scale: DP equals the reference magnitude.
    let d: Vec<f64> = corrected(&layout.model(&p), &data.raw)
        .iter()
        .map(|v| v.norm())
        .collect();
    let dp = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    if !(dp.is_finite() && dp > 0.0) {
        return Err(FitError::BadData(format!(
            "{}: corrected magnitudes vanish",
            which.name()
        )));
    }
    for c in p.iter_mut().take(lin) {
        *c *= data.magnitude / dp;
    }

    // Q2: the misalignment angles.
    let dip_of = |p: &[f64]| match which {
        Which::Accel => 0.0,
        Which::Mag => data.mean_dip(&layout.model(p)),
    };
    let base = p.clone();
    let q2_cost = |x: &[f64]| {
        let mut full = base.clone();
        for (k, v) in x.iter().enumerate() {
            if let Some(f) = full.get_mut(lin + 3 + k) {
                *f = *v;
            }
        }
        let m = layout.model(&full);
        data.q2(&m, dip_of(&full))
    };
    let x0: Vec<f64> = p.iter().skip(lin + 3).copied().collect();
    let (x, rep) = nelder_mead(
        &format!("{} Q2 (Nelder–Mead)", which.name()),
        q2_cost,
        &x0,
        &[0.05; 3],
        opts.max_iters,
    )?;
    stages.push(rep);
    for (k, v) in x.iter().enumerate() {
        if let Some(f) = p.get_mut(lin + 3 + k) {
            *f = *v;
        }
    }
    let mut dip = dip_of(&p);
    let names = layout.names();
    let mut sigmas: Vec<Option<f64>> = vec![None; layout.len()];

    if !opts.paper_only {
        let (sigma_mag, sigma_ang) = match which {
            Which::Accel => (opts.accel_sigma_g, opts.dial_sigma_deg),
            Which::Mag => (opts.mag_sigma_nt, opts.dial_sigma_deg),
        };
        // The magnetometer also fits the local dip (dip constancy), as a last parameter.
        let with_dip = which == Which::Mag;
        let residuals = |q: &[f64]| -> Vec<f64> {
            let (params, dip) = if with_dip {
                (&q[..q.len() - 1], q[q.len() - 1])
            } else {
                (q, 0.0)
            };
            let m = layout.model(params);
            let mut r: Vec<f64> = corrected(&m, &data.raw)
                .iter()
                .map(|v| (v.norm() - data.magnitude) / sigma_mag)
                .collect();
            let mut a = Vec::new();
            data.angle_residuals(&m, dip, &mut a);
            r.extend(a.iter().map(|x| x / sigma_ang));
            r.iter()
                .map(|x| if x.is_finite() { *x } else { PENALTY.sqrt() })
                .collect()
        };
        let mut q = p.clone();
        let mut qs = scales.clone();
        if with_dip {
            q.push(dip);
            qs.push(0.05);
        }
        let (q_opt, j, rep) = levenberg_marquardt(
            &format!("{} refinement (Levenberg–Marquardt)", which.name()),
            residuals,
            &q,
            &qs,
            200,
        );
        let cost_end = rep.cost_end;
        stages.push(rep);
        let mut all_names = names.clone();
        if with_dip {
            all_names.push("dip_deg".into());
        }
        let sig = uncertainties(&j, cost_end, &all_names).map_err(|parameter| {
            FitError::Unidentifiable {
                sensor: which.name(),
                parameter,
            }
        })?;
        p = q_opt.iter().take(layout.len()).copied().collect();
        if with_dip {
            dip = q_opt.last().copied().unwrap_or(dip);
        }
        for (s, v) in sigmas.iter_mut().zip(&sig) {
            *s = Some(*v);
        }
        // A parameter known worse than this is a sign the stand design is weak.
        for ((name, s), v) in names.iter().zip(&sig).zip(&p) {
            let loose = match name.as_str() {
                n if n.ends_with("_deg") => *s > 0.05,
                n if n.starts_with('w') => *s > 1e-3,
                _ => false,
            };
            if loose {
                warnings.push(format!(
                    "{} {name} = {v:.5} is poorly determined (σ {s:.2e}): add positions at more toolfaces and inclinations",
                    which.name()
                ));
            }
        }
    }
    let model = layout.model(&p);
    if let Some(f) = model.invalid_field() {
        return Err(FitError::Unusable {
            sensor: which.name(),
            field: f.to_string(),
        });
    }
    let q1 = {
        let d: Vec<f64> = corrected(&model, &data.raw)
            .iter()
            .map(|v| v.norm())
            .collect();
        let n = d.len() as f64;
        let dp = (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        d.iter().map(|x| (x - dp).powi(2)).sum::<f64>() / n
    };
    let q2 = data.q2(&model, dip);
    for s in &stages {
        if s.hit_iteration_limit {
            warnings.push(format!(
                "{} stopped at its iteration limit ({} iterations)",
                s.stage, s.iterations
            ));
        }
    }
    let parameters = names
        .into_iter()
        .zip(p)
        .zip(sigmas)
        .map(|((name, value), sigma)| ParamEstimate { name, value, sigma })
        .collect();
    Ok((
        TriadFit {
            model,
            parameters,
            stages,
            q1,
            q2,
        },
        dip,
    ))
}

/// Fits both triads to a stand run.
pub fn fit(stand: &StandData, opts: &FitOptions) -> Result<ProbeFit, FitError> {
    if !(1..=3).contains(&opts.order) {
        return Err(FitError::Order(opts.order));
    }
    check_design(stand, opts.order)?;
    let positions = &stand.positions;
    for p in positions {
        if !(p.g_raw.is_finite() && p.b_raw.is_finite())
            || p.g_raw.norm() == 0.0
            || p.b_raw.norm() == 0.0
        {
            return Err(FitError::BadData(format!(
                "position '{}' (line {}) has a zero or non-finite reading",
                p.id, p.line
            )));
        }
    }
    let field = EarthField {
        gravity: 1.0,
        b_total: stand.field.b_total,
        dip: stand.field.dip,
    };
    let refs: Vec<(Vec3<f64>, Vec3<f64>)> = positions
        .iter()
        .map(|p| {
            ideal_vectors(
                Orientation {
                    inclination: p.inc,
                    azimuth: p.azi,
                    toolface: p.hs,
                },
                field,
            )
        })
        .collect();
    let mut warnings = Vec::new();
    let g_raw: Vec<Vec3<f64>> = positions.iter().map(|p| p.g_raw).collect();
    let b_raw: Vec<Vec3<f64>> = positions.iter().map(|p| p.b_raw).collect();
    let accel = TriadData {
        which: Which::Accel,
        positions,
        layout: Layout {
            order: opts.order,
            full_scale: normalizing_scale(&g_raw),
        },
        raw: g_raw,
        reference: refs.iter().map(|r| r.0).collect(),
        magnitude: 1.0,
        gravity: Vec::new(),
    };
    let (accelerometer, _) = fit_triad(&accel, opts, &mut warnings)?;
    let gravity = corrected(&accelerometer.model, &accel.raw);
    let mag = TriadData {
        which: Which::Mag,
        positions,
        layout: Layout {
            order: opts.order,
            full_scale: normalizing_scale(&b_raw),
        },
        raw: b_raw,
        reference: refs.iter().map(|r| r.1).collect(),
        magnitude: stand.field.b_total,
        gravity,
    };
    let (magnetometer, fitted_dip) = fit_triad(&mag, opts, &mut warnings)?;
    if (fitted_dip - stand.field.dip).abs() > 0.45 {
        warnings.push(format!(
            "the fitted local dip {fitted_dip:.3}° differs from the reference {:.3}° by more than the 0.45° QC tolerance: check the reference field or magnetic interference at the stand",
            stand.field.dip
        ));
    }
    if positions.iter().all(|p| p.samples == 1) {
        warnings.push(
            "one sample per position: repeat readings let the report show their scatter".into(),
        );
    }
    Ok(ProbeFit {
        accelerometer,
        magnetometer,
        fitted_dip_deg: fitted_dip,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cost that is NaN or infinite over part of the space: Nelder–Mead sees a
    /// finite penalty there, does not panic, and still finds the minimum.
    #[test]
    fn nelder_mead_survives_nan_and_infinite_costs() {
        let cost = |x: &[f64]| {
            let (a, b) = (x[0], x[1]);
            if a < -0.5 {
                f64::NAN
            } else if b > 3.0 {
                f64::INFINITY
            } else {
                (a - 1.0).powi(2) + (b - 2.0).powi(2)
            }
        };
        // Start inside the NaN region: the first vertex costs NaN.
        let (x, rep) = nelder_mead("test", cost, &[-0.6, 0.0], &[1.0, 1.0], 5_000).unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-5 && (x[1] - 2.0).abs() < 1e-5,
            "{x:?}"
        );
        assert_eq!(rep.cost_start, PENALTY);
        assert!(!rep.hit_iteration_limit);
    }

    #[test]
    fn nelder_mead_reports_the_iteration_limit() {
        let rosenbrock = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (_, rep) = nelder_mead("test", rosenbrock, &[-1.2, 1.0], &[0.1, 0.1], 10).unwrap();
        assert!(rep.hit_iteration_limit);
        assert_eq!(rep.iterations, 10);
    }

    #[test]
    fn levenberg_marquardt_fits_a_known_curve() {
        // y = a·exp(b·t) with a = 2, b = −0.5, sampled without noise.
        let t: Vec<f64> = (0..20).map(|k| f64::from(k) * 0.25).collect();
        let res = |p: &[f64]| {
            t.iter()
                .map(|t| p[0] * (p[1] * t).exp() - 2.0 * (-0.5 * t).exp())
                .collect::<Vec<_>>()
        };
        let (p, j, rep) = levenberg_marquardt("test", res, &[1.0, 0.0], &[1.0, 1.0], 100);
        assert!(
            (p[0] - 2.0).abs() < 1e-9 && (p[1] + 0.5).abs() < 1e-9,
            "{p:?}"
        );
        assert_eq!(j.shape(), (20, 2));
        assert!(rep.cost_end < 1e-20);
    }

    #[test]
    fn a_singular_jacobian_names_the_parameter() {
        // The second parameter does nothing.
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 2.0, 0.0, 3.0, 0.0]);
        let names = ["a".to_string(), "b".to_string()];
        assert_eq!(uncertainties(&j, 1.0, &names), Err("b".to_string()));
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let s = uncertainties(&j, 1.0, &names).unwrap();
        // (JᵀJ)⁻¹ = [[2,1],[1,2]]⁻¹ = [[2,−1],[−1,2]]/3; s² = 1/(3−2).
        assert!((s[0] - (2.0_f64 / 3.0).sqrt()).abs() < 1e-12);
    }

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
                line: 0,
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
        let data = TriadData {
            which: Which::Accel,
            positions: &positions,
            raw,
            reference,
            magnitude: 1.0,
            gravity: Vec::new(),
            layout: Layout {
                order: 1,
                full_scale: 1.0,
            },
        };
        let m = linear_start(&data).unwrap();
        let (a, b) = (
            Layout {
                order: 1,
                full_scale: 1.0,
            }
            .params(&m),
            Layout {
                order: 1,
                full_scale: 1.0,
            }
            .params(&truth),
        );
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-9, "{a:?}\n{b:?}");
        }
    }
}
