//! The joint fit at given degrees: plateaus grouped, each fitted on its own, a
//! polynomial start through their values, then one Levenberg–Marquardt refinement
//! per triad over every drift coefficient at once.

use super::model::{
    Degrees, ParameterGroup, PlateauFit, ThermalEstimate, ThermalFit, ThermalFitError,
    ThermalOptions, ThermalParameter,
};
use crate::fit::cost::{TriadData, Weights};
use crate::fit::{
    check_readings, fit, reference_vectors, FitError, OneTriadFit, Parameter, ProbeFit, Stage,
    StageReport,
};
use crate::read::stand::{FieldReference, StandPosition};
use crate::solve::layout::{normalizing_scale, Layout};
use crate::solve::optimize::levenberg_marquardt;
use crate::solve::uncertainty::{robust_covariance, sensitivity, sigmas_of};
use mwd_core::blob::Sensor;
use mwd_core::thermal::{Drift, ThermalProbeModel, ThermalTriadModel};
use mwd_core::{TemperatureRange, TriadCorrection, TriadModel, Vec3};
use nalgebra::{DMatrix, DVector};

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
pub(super) struct Joint {
    pub(super) layout: Layout,
    degrees: Vec<usize>,
}

impl Joint {
    pub(super) fn new(layout: Layout, degrees: &Degrees) -> Self {
        let degrees = layout
            .names()
            .into_iter()
            .map(|n| degrees.of(ParameterGroup::of(n)))
            .collect();
        Self { layout, degrees }
    }

    pub(super) fn len(&self) -> usize {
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

    pub(super) fn model_at(&self, q: &[f64], tau: f64) -> TriadModel<f64> {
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
    pub(super) fn thermal(&self, q: &[f64]) -> ThermalTriadModel<f64> {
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

    pub(super) fn names(&self, sensor: Sensor) -> Vec<ThermalParameter> {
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

    pub(super) fn scales(&self, plain: &[f64]) -> Vec<f64> {
        self.layout
            .scales(plain)
            .into_iter()
            .zip(&self.degrees)
            .flat_map(|(s, d)| std::iter::repeat_n(s, d + 1))
            .collect()
    }

    /// The least-squares polynomials in τ through the per-plateau plain parameters.
    pub(super) fn start(&self, taus: &[f64], plain: &[Vec<f64>]) -> Vec<f64> {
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
pub(super) fn poly_fit(x: &[f64], y: &[f64], d: usize) -> Vec<f64> {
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
pub(super) fn rescaled(m: &TriadModel<f64>, fs: f64) -> TriadModel<f64> {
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
pub(super) fn per_position<'a>(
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
pub(super) struct JointFit {
    pub(super) q: Vec<f64>,
    pub(super) dip: f64,
    pub(super) sigmas: Vec<f64>,
    /// The covariance of `q` (and the dip, last, for the magnetometer).
    pub(super) covariance: DMatrix<f64>,
    pub(super) report: StageReport,
}

/// The accelerometer's joint fit as the magnetometer's refinement sees it: its
/// coefficients, their covariance and LM scales, and the magnetometer's data with
/// gravity corrected by other accelerometer coefficients.
pub(super) struct JointUpstream<'u, 'a> {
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
pub(super) fn refine_joint(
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
pub(super) fn choose_degrees(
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

/// Each plateau fitted on its own by `fit_one`, coldest first; its warnings go
/// into `warnings` with its temperature.
pub(super) fn fit_plateaus<F: PlateauWarnings>(
    positions: &[StandPosition],
    groups: Vec<Vec<usize>>,
    warnings: &mut Vec<String>,
    fit_one: impl Fn(&[StandPosition]) -> Result<F, FitError>,
) -> Result<Vec<PlateauFit<F>>, ThermalFitError> {
    let temp_of = |i: usize| positions.get(i).and_then(|p| p.temp).unwrap_or(f64::NAN);
    let mut plateaus = Vec::with_capacity(groups.len());
    for idx in groups {
        let subset: Vec<StandPosition> = idx
            .iter()
            .filter_map(|i| positions.get(*i).cloned())
            .collect();
        let temps: Vec<f64> = idx.iter().map(|i| temp_of(*i)).collect();
        let temp_c = temps.iter().sum::<f64>() / temps.len().max(1) as f64;
        let fitted =
            fit_one(&subset).map_err(|source| ThermalFitError::Plateau { temp_c, source })?;
        warnings.extend(
            fitted
                .warnings()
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
    Ok(plateaus)
}

/// A plateau fit's own warnings.
pub(super) trait PlateauWarnings {
    fn warnings(&self) -> &[String];
}

impl PlateauWarnings for ProbeFit {
    fn warnings(&self) -> &[String] {
        &self.warnings
    }
}

impl PlateauWarnings for OneTriadFit {
    fn warnings(&self) -> &[String] {
        &self.warnings
    }
}

/// The model's temperature range: every position, widened by the scatter of a
/// position's own readings around its mean (RANGE_MARGIN_C), so the stand's own
/// samples are inside it; a single plateau gets at least 1 °C.
pub(super) fn model_range<F>(
    plateaus: &[PlateauFit<F>],
    positions: &[StandPosition],
) -> Result<TemperatureRange<f64>, ThermalFitError> {
    let lo = plateaus.first().map_or(f64::NAN, |p| p.min_c) - RANGE_MARGIN_C;
    let hi = plateaus.last().map_or(f64::NAN, |p| p.max_c) + RANGE_MARGIN_C;
    let (lo, hi) = if hi - lo < 1.0 {
        let mid = 0.5 * (lo + hi);
        (mid - 0.5, mid + 0.5)
    } else {
        (lo, hi)
    };
    TemperatureRange::new(lo, hi).map_err(|_| ThermalFitError::BadTemperature {
        position: positions.first().map(|p| p.id.clone()).unwrap_or_default(),
    })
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

    let plateaus = fit_plateaus(positions, groups, &mut warnings, |subset| {
        fit(subset, field, &opts.fit)
    })?;
    let range = model_range(&plateaus, positions)?;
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
