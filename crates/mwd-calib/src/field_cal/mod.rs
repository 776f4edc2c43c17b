//! Field (roll) calibration: the probe's sensor model from shots at orientations
//! nobody measured (DESIGN.md "Field calibration").
//!
//! A probe is pointed in a few directions and rolled about its axis in some of
//! them. Without a stand's angles, what identifies the model is constancy: every
//! corrected |G| is 1 g and every |B| the local total (bias, scale and
//! non-orthogonality of each triad, the paper's Q1); the dip is the same in every
//! shot (the magnetometer's alignment to the accelerometer); and within a roll
//! run the tool axis points one way (the alignment of both triads to the tool
//! axis). The model is the stand fit's [`ProbeModel`], so the result is the same
//! blob.
//!
//! [`fit`] checks the shot set first (module `design`), starts from a closed-form
//! ellipsoid fit per triad (`start`), then solves the maximum-likelihood problem
//! of `problem` (every shot's orientation an unknown) with the stand fit's
//! Levenberg–Marquardt; its Jacobian gives σ per parameter and the final
//! identifiability verdict. `quality` scores the shots before and after;
//! [`shots`] reads the shots CSV and [`simulate`] makes shot sets from a truth.
//!
//! Jacobian and covariance matrices are indexed directly: every index is bounded
//! by the dimensions the same function gave the matrix, never by input data.
#![allow(clippy::indexing_slicing)]

mod class;
mod design;
mod error;
mod problem;
mod quality;
mod result;
pub mod shots;
pub mod simulate;
mod start;

pub use class::{QcTolerances, SensorClass, NOMINAL_FIELD_NT};
pub use design::{MIN_ROLL_ARC_DEG, MIN_RUN_SHOTS, MIN_SHOTS, MIN_THICKNESS};
pub use error::FieldCalError;
pub use quality::{Anomaly, RunQuality, ShotQuality, Spread, Stats, Uniformity};
pub use quality::{REFERENCE_DIP_SIGMA_DEG, REFERENCE_SIGMAS};
pub use result::{ClassApplied, FieldCal, FieldEstimate, FieldParameter, FittedField};

use crate::fit::{mounting_warning, Parameter};
use crate::solve::layout::{normalizing_scale, Layout};
use crate::solve::optimize::levenberg_marquardt;
use mwd_core::blob::Sensor;
use mwd_core::{ProbeModel, TriadCorrection, TriadModel, Vec3};
use nalgebra::{DMatrix, Matrix3};
use problem::{Problem, RunSlot, Slot};
use serde::Serialize;

/// One shot: the raw readings at one orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct Shot {
    /// The shot's id (`id` column), if it has one.
    pub id: Option<String>,
    /// The roll run it belongs to (`run` column); `None` for an independent shot.
    pub run: Option<String>,
    /// Raw accelerometer reading, tool frame, nominal g.
    pub g_raw: Vec3<f64>,
    /// Raw magnetometer reading, tool frame, nominal nT.
    pub b_raw: Vec3<f64>,
    /// Temperature, °C, if given.
    pub temp: Option<f64>,
    /// The shot's line in its file, if it came from one.
    pub line: Option<u64>,
}

impl Shot {
    /// What names the shot in messages: its id, else its line.
    pub fn name(&self) -> String {
        match (&self.id, self.line) {
            (Some(id), _) => id.clone(),
            (None, Some(l)) => format!("line {l}"),
            (None, None) => "?".into(),
        }
    }
}

/// The local field, as far as it is known.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Reference {
    /// Total field, nT: fixes the magnetometer's scale. Without it the scale is the
    /// sensor's nominal one (mean axis gain 1) and the total is estimated.
    pub b_total: Option<f64>,
    /// Dip, degrees: the fit always estimates the local dip; a reference is
    /// compared with it.
    pub dip: Option<f64>,
}

/// How to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldCalOptions {
    /// The instrument's class: what the magnetometer figures are relative to,
    /// and what the report names.
    pub class: SensorClass,
    /// Largest deviation of a corrected shot from the field before the fit is
    /// implausible.
    pub qc: QcTolerances,
    /// Linearization order, 1…3.
    pub order: usize,
    /// Accelerometer noise of one shot, g per axis (weights its residuals).
    pub accel_sigma_g: f64,
    /// Magnetometer noise of one shot, nT per axis (for a relative class, at
    /// [`NOMINAL_FIELD_NT`]).
    pub mag_sigma_nt: f64,
    /// Levenberg–Marquardt iteration limit.
    pub max_iters: u64,
    /// Largest RMS pointing spread of a run after correction, degrees, for the
    /// fit to be plausible.
    pub max_spread_deg: f64,
    /// Largest σ accepted per kind of parameter: beyond it the shot set does not
    /// determine the model.
    pub limits: SigmaLimits,
}

impl Default for FieldCalOptions {
    fn default() -> Self {
        Self {
            class: SensorClass::Mwd,
            qc: QcTolerances::INDUSTRY,
            order: 1,
            accel_sigma_g: 1e-4,
            mag_sigma_nt: 20.0,
            max_iters: 200,
            max_spread_deg: 0.5,
            limits: SigmaLimits::default(),
        }
    }
}

/// Largest σ a parameter may have for the shot set to determine it. The defaults
/// are the ISCWSA MWD error model's standard 1σ terms (Williamson, SPE-67616;
/// DESIGN.md "Calibration certificate"): a calibration less certain than the
/// model every well plan assumes is refused. Non-orthogonality and dip have no
/// ISCWSA term; their limits are of the same angular size (1e-3 ≈ 0.06°, 0.1°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaLimits {
    /// Misalignment angles, degrees (MX, MY: 0.1°).
    pub angle_deg: f64,
    /// Non-orthogonality terms.
    pub non_orthogonality: f64,
    /// Accelerometer scale `c1`, relative (ASXY, ASZ: 5e-4).
    pub accel_relative_scale: f64,
    /// Magnetometer scale `c1`, relative (MSXY, MSZ: 1.6e-3).
    pub mag_relative_scale: f64,
    /// Accelerometer bias, g (ABXY, ABZ: 0.004 m/s²).
    pub accel_bias_g: f64,
    /// Magnetometer bias, nT (MBXY, MBZ: 70 nT).
    pub mag_bias_nt: f64,
    /// The local dip, degrees.
    pub dip_deg: f64,
}

impl Default for SigmaLimits {
    fn default() -> Self {
        Self {
            angle_deg: 0.1,
            non_orthogonality: 1e-3,
            accel_relative_scale: 5e-4,
            mag_relative_scale: 1.6e-3,
            accel_bias_g: 0.004 / 9.806_65,
            mag_bias_nt: 70.0,
            dip_deg: 0.1,
        }
    }
}

fn check_options(reference: &Reference, o: &FieldCalOptions) -> Result<(), FieldCalError> {
    if !(1..=3).contains(&o.order) {
        return Err(FieldCalError::Order(o.order));
    }
    let positive = |v: f64| v.is_finite() && v > 0.0;
    for (name, v) in [
        ("accelerometer noise", o.accel_sigma_g),
        ("magnetometer noise", o.mag_sigma_nt),
        ("pointing-spread limit", o.max_spread_deg),
        ("angle σ limit", o.limits.angle_deg),
        ("non-orthogonality σ limit", o.limits.non_orthogonality),
        ("accelerometer scale σ limit", o.limits.accel_relative_scale),
        ("magnetometer scale σ limit", o.limits.mag_relative_scale),
        ("accelerometer bias σ limit", o.limits.accel_bias_g),
        ("magnetometer bias σ limit", o.limits.mag_bias_nt),
        ("dip σ limit", o.limits.dip_deg),
        ("|G| tolerance", o.qc.g_total_g),
        ("|B| tolerance", o.qc.b_total_nt),
        ("dip tolerance", o.qc.dip_deg),
    ] {
        if !positive(v) {
            return Err(FieldCalError::Options(format!(
                "{name} must be a positive finite number, got {v}"
            )));
        }
    }
    if let Some(b) = reference.b_total {
        if !positive(b) {
            return Err(FieldCalError::Options(format!(
                "reference total field must be a positive finite number of nT, got {b}"
            )));
        }
    }
    if let Some(d) = reference.dip {
        if !(d.is_finite() && d.abs() <= 90.0) {
            return Err(FieldCalError::Options(format!(
                "reference dip must be a finite angle within -90…90 degrees, got {d}"
            )));
        }
    }
    if o.max_iters == 0 {
        return Err(FieldCalError::Options(
            "the iteration limit must be at least 1".into(),
        ));
    }
    Ok(())
}

/// The starting point: models from the ellipsoid fits, the mean dip, and every
/// shot's orientation from its start-corrected readings.
struct Start {
    problem: Problem,
    p: Vec<f64>,
}

fn mean_gain(m: &TriadModel<f64>) -> f64 {
    m.axes
        .iter()
        .map(|a| a.coefficients[1] / a.full_scale)
        .sum::<f64>()
        / 3.0
}

/// A closed-form start of one triad.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Closed {
    /// The nine-term algebraic ellipsoid: bias, scales and non-orthogonality.
    Ellipsoid,
    /// The sphere: bias and one scale; exists wherever the readings are not flat.
    Sphere,
}

impl Closed {
    fn model(self, raw: &[Vec3<f64>], layout: Layout, magnitude: f64) -> Option<TriadModel<f64>> {
        match self {
            Closed::Ellipsoid => start::ellipsoid(raw, layout, magnitude),
            Closed::Sphere => start::sphere(raw, layout, magnitude),
        }
    }
}

fn start(
    shots: &[Shot],
    reference: &Reference,
    o: &FieldCalOptions,
    runs: &[(String, Vec<usize>)],
    (accel_start, mag_start): (Closed, Closed),
) -> Result<Start, FieldCalError> {
    let g_raw: Vec<Vec3<f64>> = shots.iter().map(|s| s.g_raw).collect();
    let b_raw: Vec<Vec3<f64>> = shots.iter().map(|s| s.b_raw).collect();
    let layout = |raw: &[Vec3<f64>]| Layout {
        order: o.order,
        full_scale: normalizing_scale(raw),
    };
    let (la, lm) = (layout(&g_raw), layout(&b_raw));
    let accel = accel_start
        .model(&g_raw, la, 1.0)
        .ok_or(FieldCalError::NoEllipsoid {
            sensor: Sensor::Accelerometer,
        })?;
    let no_mag = || FieldCalError::NoEllipsoid {
        sensor: Sensor::Magnetometer,
    };
    // Without a reference total, the total that gives the sphere start a gain of
    // 1 (the magnetometer's nominal scale), the same for every start so that
    // their costs compare.
    let b_total = match reference.b_total {
        Some(b) => b,
        None => 1.0 / mean_gain(&start::sphere(&b_raw, lm, 1.0).ok_or_else(no_mag)?),
    };
    if !(b_total.is_finite() && b_total > 0.0) {
        return Err(no_mag());
    }
    let mag = mag_start.model(&b_raw, lm, b_total).ok_or_else(no_mag)?;
    let sigma_b = o.mag_sigma_nt * o.class.mag_unit(b_total);
    let (ca, cm) = (TriadCorrection::new(&accel), TriadCorrection::new(&mag));
    let mut bases = Vec::with_capacity(shots.len());
    let mut dip_sum = 0.0;
    for (s, (g, b)) in shots.iter().zip(g_raw.iter().zip(&b_raw)) {
        let (g, b) = (ca.correct(*g), cm.correct(*b));
        let q =
            start::orientation(g, b).ok_or_else(|| FieldCalError::Parallel { shot: s.name() })?;
        dip_sum += (g.dot(b) / (g.norm() * b.norm())).clamp(-1.0, 1.0).asin();
        bases.push(q);
    }
    let dip = (dip_sum / shots.len() as f64).to_degrees();
    let mut p = la.params(&accel);
    // α of the accelerometer is held at 0, not fitted.
    p.remove(la.lin_len() + 3);
    p.extend(lm.params(&mag));
    p.push(dip);
    let mut slots: Vec<Option<Slot>> = vec![None; shots.len()];
    let mut run_slots = Vec::with_capacity(runs.len());
    for (r, (_, members)) in runs.iter().enumerate() {
        let base = members
            .first()
            .and_then(|i| bases.get(*i))
            .copied()
            .unwrap_or_else(Matrix3::identity);
        run_slots.push(RunSlot { at: p.len(), base });
        p.extend([0.0, 0.0]);
        for i in members {
            if let (Some(slot), Some(q)) = (slots.get_mut(*i), bases.get(*i)) {
                *slot = Some(Slot::Rolled {
                    run: r,
                    at: p.len(),
                });
                p.push(start::roll_between(&base, q));
            }
        }
    }
    let slots: Vec<Slot> = slots
        .into_iter()
        .zip(&bases)
        .map(|(s, base)| match s {
            Some(s) => s,
            None => {
                let at = p.len();
                p.extend([0.0; 3]);
                Slot::Free { at, base: *base }
            }
        })
        .collect();
    let problem = Problem {
        accel: la,
        mag: lm,
        g_raw,
        b_raw,
        b_total,
        sigma_g: o.accel_sigma_g,
        sigma_b,
        slots,
        runs: run_slots,
        len: p.len(),
    };
    Ok(Start { problem, p })
}

/// Covariance of the parameters, `s²·(JᵀJ)⁻¹` by the SVD of the column-scaled
/// Jacobian, with `s²` the residual cost per degree of freedom; or the null
/// direction (unit vector, scaled parameters) when `J` is singular.
fn covariance(j: &DMatrix<f64>, cost: f64) -> Result<DMatrix<f64>, Vec<f64>> {
    let (m, p) = j.shape();
    let norms: Vec<f64> = (0..p).map(|k| j.column(k).norm().max(1e-300)).collect();
    let js = DMatrix::from_fn(m, p, |i, k| j[(i, k)] / norms[k]);
    let svd = js.svd(false, true);
    let Some(vt) = svd.v_t else {
        return Err(vec![0.0; p]);
    };
    let smax = svd.singular_values.max();
    for (idx, s) in svd.singular_values.iter().enumerate() {
        if s.is_nan() || *s <= smax * 1e-9 {
            return Err(vt.row(idx).iter().copied().collect());
        }
    }
    let dof = (m as f64 - p as f64).max(1.0);
    let s2 = cost / dof;
    let mut c = DMatrix::<f64>::zeros(p, p);
    for (idx, s) in svd.singular_values.iter().enumerate() {
        let v = vt.row(idx);
        for a in 0..p {
            for b in 0..p {
                c[(a, b)] += v[a] * v[b] / (s * s);
            }
        }
    }
    Ok(DMatrix::from_fn(p, p, |a, b| {
        s2 * c[(a, b)] / (norms[a] * norms[b])
    }))
}

/// Condition number of the first `n` parameters' marginal information (their
/// covariance block, scaled to unit diagonal).
fn marginal_condition(cov: &DMatrix<f64>, n: usize) -> f64 {
    let d: Vec<f64> = (0..n).map(|k| cov[(k, k)].max(1e-300).sqrt()).collect();
    let corr = DMatrix::from_fn(n, n, |a, b| cov[(a, b)] / (d[a] * d[b]));
    let e = corr.symmetric_eigen().eigenvalues;
    let (lo, hi) = (e.min(), e.max());
    if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}

/// Names of every parameter of the problem, for identifiability messages.
fn parameter_names(
    problem: &Problem,
    shots: &[Shot],
    runs: &[(String, Vec<usize>)],
) -> Vec<String> {
    let mut names: Vec<String> = model_parameters(problem)
        .iter()
        .map(ToString::to_string)
        .collect();
    let mut extra = vec![String::new(); problem.len.saturating_sub(names.len())];
    let mut put = |at: usize, what: String| {
        if let Some(n) = at
            .checked_sub(problem.model_len())
            .and_then(|k| extra.get_mut(k))
        {
            *n = what;
        }
    };
    for (r, slot) in problem.runs.iter().enumerate() {
        let name = runs.get(r).map(|x| x.0.as_str()).unwrap_or("?");
        put(slot.at, format!("run '{name}' tool-axis direction"));
        put(slot.at + 1, format!("run '{name}' tool-axis direction"));
    }
    for (s, slot) in shots.iter().zip(&problem.slots) {
        match slot {
            Slot::Free { at, .. } => {
                for k in 0..3 {
                    put(at + k, format!("shot {} orientation", s.name()));
                }
            }
            Slot::Rolled { at, .. } => put(*at, format!("shot {} roll", s.name())),
        }
    }
    names.extend(extra);
    names
}

/// The model parameters in vector order: accelerometer (no α), magnetometer, dip.
fn model_parameters(problem: &Problem) -> Vec<FieldParameter> {
    let triad = |sensor| move |parameter| FieldParameter::Triad { sensor, parameter };
    let mut v: Vec<FieldParameter> = problem
        .accel
        .names()
        .into_iter()
        .filter(|p| *p != Parameter::Alpha)
        .map(triad(Sensor::Accelerometer))
        .collect();
    v.extend(
        problem
            .mag
            .names()
            .into_iter()
            .map(triad(Sensor::Magnetometer)),
    );
    v.push(FieldParameter::Dip);
    v
}

/// The refusal for a singular Jacobian with null direction `null`: the model
/// parameter that moves most along it (when any takes part), else the shot or
/// run whose orientation is undetermined.
fn unidentifiable(null: &[f64], names: &[String], model: &[FieldParameter]) -> FieldCalError {
    let nm = model.len();
    let by = |range: std::ops::Range<usize>| {
        range
            .filter(|k| *k < null.len())
            .max_by(|a, b| null[*a].abs().total_cmp(&null[*b].abs()))
    };
    let name = |k: usize| names.get(k).cloned().unwrap_or_else(|| "?".into());
    match by(0..nm).filter(|k| null[*k].abs() > 0.1) {
        Some(k) => FieldCalError::Unidentifiable {
            parameter: name(k),
            advice: model.get(k).map(|p| p.advice()).unwrap_or_default().into(),
        },
        None => FieldCalError::Unidentifiable {
            parameter: by(nm..null.len()).map_or_else(|| "?".into(), name),
            advice:
                "that shot's or run's orientation is undetermined: check its readings, or roll \
                     the run through more toolfaces"
                    .into(),
        },
    }
}

/// The limit on σ of `p` (value `v`), in its unit; `mag_unit` takes the
/// magnetometer bias limit into the shots' units.
fn sigma_limit(p: FieldParameter, v: f64, l: &SigmaLimits, mag_unit: f64) -> f64 {
    use Parameter as P;
    match p {
        FieldParameter::Dip => l.dip_deg,
        FieldParameter::Triad { sensor, parameter } => match parameter {
            P::Alpha | P::Beta | P::Gamma | P::LocalDip => l.angle_deg,
            P::WXy | P::WXz | P::WYz => l.non_orthogonality,
            P::Coefficient { power: 0, .. } => match sensor {
                Sensor::Accelerometer => l.accel_bias_g,
                Sensor::Magnetometer => l.mag_bias_nt * mag_unit,
            },
            P::Coefficient { power: 1, .. } => match sensor {
                Sensor::Accelerometer => l.accel_relative_scale * v.abs(),
                Sensor::Magnetometer => l.mag_relative_scale * v.abs(),
            },
            // Higher terms: no more than the scale's own limit of the scale.
            P::Coefficient { .. } => f64::INFINITY,
        },
    }
}

/// Every start the shots allow, each solved by Levenberg–Marquardt; the one of
/// least cost wins. The ellipsoid start is near the answer when the shots cover
/// the sphere well, but real shot sets (two roll circles and a few directions)
/// often make its quadric a hyperboloid; the sphere start always exists. Solving
/// from both and keeping the better answer costs a second solve and makes the
/// result not depend on which start happened to be closer.
#[allow(clippy::type_complexity)]
fn solve(
    shots: &[Shot],
    reference: &Reference,
    o: &FieldCalOptions,
    runs: &[(String, Vec<usize>)],
) -> Result<(Problem, Vec<f64>, DMatrix<f64>, crate::solve::optimize::Run), FieldCalError> {
    let mut best: Option<(Problem, Vec<f64>, DMatrix<f64>, crate::solve::optimize::Run)> = None;
    let mut first_error = None;
    for kinds in [
        (Closed::Ellipsoid, Closed::Ellipsoid),
        (Closed::Sphere, Closed::Sphere),
    ] {
        let Start { problem, p } = match start(shots, reference, o, runs, kinds) {
            Ok(s) => s,
            Err(e) => {
                first_error.get_or_insert(e);
                continue;
            }
        };
        let scales = problem.scales(&p);
        let (p, j, run) =
            levenberg_marquardt(|q: &[f64]| problem.residuals(q), &p, &scales, o.max_iters);
        if !p.iter().all(|x| x.is_finite()) || !run.cost_end.is_finite() {
            first_error.get_or_insert(FieldCalError::NotFinite);
            continue;
        }
        if best.as_ref().is_none_or(|b| run.cost_end < b.3.cost_end) {
            best = Some((problem, p, j, run));
        }
    }
    best.ok_or_else(|| first_error.unwrap_or(FieldCalError::NotFinite))
}

/// The refusal for a triad whose fitted rotation the blob cannot hold: which
/// sensor axis leans furthest from its tool axis, toward which, and by how much,
/// and the stand profile's axis mapping that removes the rotation when a
/// relabelling of the axes does (a rotation near a multiple of 90°); otherwise
/// it says that none does, since the triad itself is skewed or tilted.
fn mounting_beyond_blob(sensor: Sensor, t: &TriadModel<f64>) -> Option<FieldCalError> {
    let m = t.misalignment;
    let limit = mwd_core::blob::MAX_MISALIGNMENT_DEG;
    if [m.alpha, m.beta, m.gamma].iter().all(|a| a.abs() <= limit) {
        return None;
    }
    if let Some(w) = mounting_warning(sensor, t) {
        // Beyond the stand fit's mounting limit: an axis mapping removes it.
        return Some(FieldCalError::Mounting {
            sensor,
            alpha: m.alpha,
            beta: m.beta,
            gamma: m.gamma,
            limit,
            why: w,
        });
    }
    // Tool = R·N·raw: column k is sensor axis k's direction in the tool frame.
    let rn = m.rotation().mul(&t.non_orthogonality.matrix()).to_rows();
    let names = ["x", "y", "z"];
    let mut worst = (0.0_f64, 0usize, 0usize);
    for k in 0..3 {
        let col = [rn[0][k], rn[1][k], rn[2][k]];
        let norm = col.iter().map(|c| c * c).sum::<f64>().sqrt();
        let off = (col[k] / norm).clamp(-1.0, 1.0).acos().to_degrees();
        // The tool axis it leans toward: its largest other component.
        let toward = (0..3)
            .filter(|j| *j != k)
            .max_by(|a, b| col[*a].abs().total_cmp(&col[*b].abs()))
            .unwrap_or(k);
        if off > worst.0 {
            worst = (off, k, toward);
        }
    }
    let (off, k, toward) = worst;
    Some(FieldCalError::Mounting {
        sensor,
        alpha: m.alpha,
        beta: m.beta,
        gamma: m.gamma,
        limit,
        why: format!(
            "its {} axis leans {off:.1}° toward tool {} (the non-orthogonality terms hold a skew \
             only toward the axes before it); the axes already map to the tool's, so no axis \
             mapping removes this: the sensor is tilted or skewed on its board, beyond what the \
             blob represents",
            names.get(k).copied().unwrap_or("?"),
            names.get(toward).copied().unwrap_or("?"),
        ),
    })
}

/// Fits the sensor model to `shots` made in a field described by `reference`.
///
/// Refuses, with the parameter and what shots would fix it, when the shots cannot
/// identify the model: too few, unusable readings, no roll run (or none rolled
/// far enough), readings in a plane, a singular or too loose Jacobian.
pub fn fit(
    shots: &[Shot],
    reference: &Reference,
    o: &FieldCalOptions,
) -> Result<FieldCal, FieldCalError> {
    check_options(reference, o)?;
    let mut warnings = design::check(shots)?;
    let runs = design::runs(shots);
    let (mut problem, p, j, run) = solve(shots, reference, o, &runs)?;
    if run.hit_iteration_limit {
        warnings.push(format!(
            "the fit stopped at its iteration limit ({} iterations)",
            run.iterations
        ));
    }
    let names = parameter_names(&problem, shots, &runs);
    let model_params = model_parameters(&problem);
    let nm = problem.model_len();
    let mut cov = covariance(&j, run.cost_end)
        .map_err(|null| unidentifiable(&null, &names, &model_params))?;
    let condition = marginal_condition(&cov, nm);
    // σ as the noise weights alone predict it (s² = 1): what the shot set's
    // geometry can determine, whatever the residual. The reported σ is scaled by
    // the residual (as the stand fit's), so a disturbed shot inflates it but is
    // reported as the anomaly it is, not as a weak design.
    let (m_rows, n_cols) = j.shape();
    let s2 = run.cost_end / (m_rows as f64 - n_cols as f64).max(1.0);
    let prior_sigma = |k: usize, c: &DMatrix<f64>| (c[(k, k)] / s2).max(0.0).sqrt();

    let mut accel = problem.accel_model(&p);
    let mut mag = problem.mag_model(&p);
    let mut values: Vec<f64> = problem.accel_params(&p);
    values.remove(problem.accel.lin_len() + 3);
    values.extend(problem.mag.params(&mag));
    values.push(problem.dip(&p));
    // Without a reference total the magnetometer is rescaled to a mean axis gain of
    // exactly 1 (its nominal scale); the total follows. Its error is the sensor's
    // scale error, which no shot set can see, so it gets no σ.
    if reference.b_total.is_none() {
        let s = 1.0 / mean_gain(&mag);
        let at = problem.mag_at();
        for k in at..at + problem.mag.lin_len() {
            if let Some(v) = values.get_mut(k) {
                *v *= s;
            }
            for c in 0..cov.ncols() {
                cov[(k, c)] *= s;
                cov[(c, k)] *= s;
            }
        }
        for a in &mut mag.axes {
            for c in &mut a.coefficients {
                *c *= s;
            }
        }
        problem.b_total *= s;
    }
    let mag_unit = o.class.mag_unit(problem.b_total);
    accel.misalignment.alpha = 0.0;
    let model = ProbeModel {
        accelerometer: accel,
        magnetometer: mag,
    };
    if let Some((sensor, field)) = model.invalid_field() {
        return Err(FieldCalError::Unusable { sensor, field });
    }
    let parameters: Vec<FieldEstimate> = model_params
        .iter()
        .zip(&values)
        .enumerate()
        .map(|(k, (name, value))| FieldEstimate {
            name: *name,
            value: *value,
            sigma: cov[(k, k)].max(0.0).sqrt(),
        })
        .collect();
    // The parameter furthest beyond its limit is the one named.
    let loose: Vec<(f64, &FieldEstimate, f64, f64)> = parameters
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let limit = sigma_limit(e.name, e.value, &o.limits, mag_unit);
            let prior = prior_sigma(k, &cov);
            (prior / limit, e, limit, prior)
        })
        .filter(|(ratio, ..)| ratio.is_nan() || *ratio > 1.0)
        .collect();
    if let Some((_, e, limit, sigma)) = loose.iter().max_by(|a, b| a.0.total_cmp(&b.0)).copied() {
        return Err(FieldCalError::PoorlyDetermined {
            parameter: e.name,
            sigma,
            unit: e.name.unit(),
            limit,
            others: loose.len() - 1,
            advice: e.name.advice(),
        });
    }
    // Only a determined model's mounting is worth naming.
    for (sensor, t) in model.triads() {
        if let Some(e) = mounting_beyond_blob(sensor, t) {
            return Err(e);
        }
    }
    let dip = problem.dip(&p);
    let dip_sigma = parameters.last().map_or(f64::NAN, |e| e.sigma);
    let field = FittedField {
        b_total: problem.b_total,
        b_total_estimated: reference.b_total.is_none(),
        dip,
        dip_sigma,
        dip_reference: reference.dip,
    };
    for (sensor, t) in model.triads() {
        if let Some(w) = mounting_warning(sensor, t) {
            warnings.push(w);
        }
    }
    let (m, n) = j.shape();
    let dof = m.saturating_sub(n);
    let assessed = quality::assess(shots, &runs, &model, &field, o, mag_unit);
    warnings.extend(assessed.warnings);
    let mut implausible = assessed.implausible;
    if let Err(e) = mwd_core::blob::validate(&model) {
        implausible.push(format!("the blob refuses the fitted model: {e}"));
    }
    Ok(FieldCal {
        class: ClassApplied {
            class: o.class,
            accel_sigma_g: o.accel_sigma_g,
            mag_sigma_nt: o.mag_sigma_nt * mag_unit,
            qc: QcTolerances {
                b_total_nt: o.qc.b_total_nt * mag_unit,
                ..o.qc
            },
            max_spread_deg: o.max_spread_deg,
            mag_unit,
        },
        model,
        parameters,
        field,
        runs: assessed.runs,
        shots: assessed.shots,
        before: assessed.before,
        after: assessed.after,
        anomalous: assessed.anomalous,
        condition,
        rms_weighted: (run.cost_end / m.max(1) as f64).sqrt(),
        degrees_of_freedom: dof,
        iterations: run.iterations,
        implausible,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_singular_jacobian_names_the_parameter_or_the_shot() {
        // Three parameters; the second and third move the residuals together.
        let j = DMatrix::from_row_slice(
            4,
            3,
            &[1.0, 0.0, 0.0, 0.0, 1.0, 2.0, 1.0, 2.0, 4.0, 2.0, 0.0, 0.0],
        );
        let null = covariance(&j, 1.0).unwrap_err();
        let model = [
            FieldParameter::Triad {
                sensor: Sensor::Accelerometer,
                parameter: Parameter::Beta,
            },
            FieldParameter::Dip,
        ];
        let names: Vec<String> = ["accelerometer beta_deg", "dip_deg", "shot S3 roll"]
            .map(String::from)
            .to_vec();
        // The null direction is (0, 2, −1)/√5 in scaled units: the dip takes part.
        match unidentifiable(&null, &names, &model) {
            FieldCalError::Unidentifiable { parameter, advice } => {
                assert_eq!(parameter, "dip_deg");
                assert!(advice.contains("other pointing directions"));
            }
            e => panic!("{e:?}"),
        }
        // Only a nuisance column is dead: the shot is named.
        let j = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0]);
        let null = covariance(&j, 1.0).unwrap_err();
        match unidentifiable(&null, &names, &model) {
            FieldCalError::Unidentifiable { parameter, .. } => {
                assert_eq!(parameter, "shot S3 roll")
            }
            e => panic!("{e:?}"),
        }
        // A regular one gives s²·(JᵀJ)⁻¹: here JᵀJ = diag(2, 1, 1) scaled, s² = 3/(4−3).
        let j = DMatrix::from_row_slice(
            4,
            3,
            &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        );
        let c = covariance(&j, 3.0).unwrap();
        assert!((c[(0, 0)] - 1.5).abs() < 1e-12 && (c[(1, 1)] - 3.0).abs() < 1e-12);
        assert!(c[(0, 1)].abs() < 1e-12);
    }

    #[test]
    fn options_are_checked() {
        let r = Reference::default();
        let bad = |o: FieldCalOptions| fit(&[], &r, &o).unwrap_err();
        assert_eq!(
            bad(FieldCalOptions {
                order: 4,
                ..FieldCalOptions::default()
            }),
            FieldCalError::Order(4)
        );
        assert!(bad(FieldCalOptions {
            accel_sigma_g: f64::NAN,
            ..FieldCalOptions::default()
        })
        .to_string()
        .contains("accelerometer noise"));
        let e = fit(
            &[],
            &Reference {
                b_total: Some(-5.0),
                dip: None,
            },
            &FieldCalOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("reference total field"));
        let e = fit(&[], &r, &FieldCalOptions::default()).unwrap_err();
        assert_eq!(
            e,
            FieldCalError::TooFewShots {
                found: 0,
                need: MIN_SHOTS
            }
        );
    }
}
