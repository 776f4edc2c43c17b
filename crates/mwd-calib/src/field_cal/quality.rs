//! How good a shot set looks through a model: per roll run the spread of the
//! tool axis's direction, over all shots the uniformity of |G|, |B| and dip, and
//! the shots that stand out. Scored on the raw readings (taken as g and nT) and
//! on the corrected ones, so the report shows before and after.

use super::start::orientation;
use super::{FieldCalOptions, FittedField, Shot};
use mwd_core::qc::INDUSTRY_DIP_DEG;
use mwd_core::{ProbeCorrection, ProbeModel, Vec3};
use nalgebra::Vector3;
use serde::Serialize;

/// Spread of a run's tool-axis directions about their mean, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// RMS angle from the mean direction.
    pub rms_deg: f64,
    /// Largest angle from the mean direction.
    pub max_deg: f64,
}

/// One roll run, before and after correction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunQuality {
    /// The run's name.
    pub name: String,
    /// Its shots.
    pub shots: usize,
    /// The arc its raw toolfaces span, degrees.
    pub roll_arc_deg: f64,
    /// Inclination of its mean direction after correction, degrees.
    pub inclination_deg: f64,
    /// Magnetic azimuth of its mean direction after correction, degrees (none at
    /// vertical).
    pub azimuth_deg: Option<f64>,
    /// Pointing spread uncorrected.
    pub before: Spread,
    /// Pointing spread corrected.
    pub after: Spread,
}

/// Mean, standard deviation and largest deviation from the reference of one
/// quantity over all shots.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub std: f64,
    /// Largest |value − reference|.
    pub max_abs_dev: f64,
}

/// |G| (g), |B| (nT) and dip (degrees) over all shots, each against its
/// reference: 1 g, the fitted field's total, and its dip.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Uniformity {
    /// |G|, g.
    pub g_total: Stats,
    /// |B|, nT.
    pub b_total: Stats,
    /// Dip, degrees.
    pub dip: Stats,
}

/// One shot after correction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShotQuality {
    /// The shot (its id, else its line).
    pub shot: String,
    /// Its run.
    pub run: Option<String>,
    /// |G|, g.
    pub g_total: f64,
    /// |B|, nT.
    pub b_total: f64,
    /// Dip, degrees.
    pub dip: f64,
    /// Angle of its tool axis from its run's mean, degrees (run shots only).
    pub pointing_deviation_deg: Option<f64>,
}

/// A shot that stands out after correction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Anomaly {
    /// The shot.
    pub shot: String,
    /// Its line in the file, if known.
    pub line: Option<u64>,
    /// What is wrong with it.
    pub reasons: Vec<String>,
    /// Whether it fails the industry QC tolerances (2.5 mg, 300 nT, 0.45°), which
    /// makes the fit implausible.
    pub fails_qc: bool,
}

/// What [`assess`] finds.
pub(crate) struct Assessed {
    pub(crate) runs: Vec<RunQuality>,
    pub(crate) shots: Vec<ShotQuality>,
    pub(crate) before: Uniformity,
    pub(crate) after: Uniformity,
    pub(crate) anomalous: Vec<Anomaly>,
    pub(crate) implausible: Vec<String>,
    pub(crate) warnings: Vec<String>,
}

/// A shot seen through a model.
struct Seen {
    g_total: f64,
    b_total: f64,
    dip: f64,
    /// The tool axis in the Earth frame (north, east, down).
    axis: Option<Vector3<f64>>,
}

/// How far an MWD-class magnetometer's raw mean |B| may be from the reference
/// total, as a fraction: an uncalibrated fluxgate's scale is within a few percent
/// of nominal, while a mistyped or wrong-unit total is off by far more. The fit
/// cannot see it: the magnetometer scale absorbs any total.
pub const FLUXGATE_RAW_TOTAL_TOLERANCE: f64 = 0.10;

/// A number for a message: fixed point, or in exponent form when huge or tiny
/// (a typo of 1e300 must not print 300 digits).
fn shown(x: f64) -> String {
    if (1.0..1e7).contains(&x.abs()) {
        format!("{x:.0}")
    } else {
        format!("{x:e}")
    }
}

fn see(shots: &[Shot], model: &ProbeModel<f64>) -> Vec<Seen> {
    let c = ProbeCorrection::new(model);
    shots
        .iter()
        .map(|s| {
            let (g, b): (Vec3<f64>, Vec3<f64>) = c.correct(s.g_raw, s.b_raw);
            let (gn, bn) = (g.norm(), b.norm());
            Seen {
                g_total: gn,
                b_total: bn,
                dip: (g.dot(b) / (gn * bn)).clamp(-1.0, 1.0).asin().to_degrees(),
                // The tool axis (0, 0, 1) in the Earth frame: the last row of
                // the Earth → tool matrix.
                axis: orientation(g, b).map(|q| q.row(2).transpose()),
            }
        })
        .collect()
}

fn stats(v: impl Iterator<Item = f64> + Clone, reference: f64) -> Stats {
    let n = v.clone().count().max(1) as f64;
    let mean = v.clone().sum::<f64>() / n;
    let var = v.clone().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    Stats {
        mean,
        std: var.sqrt(),
        max_abs_dev: v.map(|x| (x - reference).abs()).fold(0.0, f64::max),
    }
}

fn uniformity(seen: &[Seen], field: &FittedField) -> Uniformity {
    Uniformity {
        g_total: stats(seen.iter().map(|s| s.g_total), 1.0),
        b_total: stats(seen.iter().map(|s| s.b_total), field.b_total),
        dip: stats(seen.iter().map(|s| s.dip), field.dip),
    }
}

/// The mean direction of `members` and each member's angle from it, degrees.
fn pointing(seen: &[Seen], members: &[usize]) -> (Option<Vector3<f64>>, Vec<(usize, f64)>) {
    let axes: Vec<(usize, Vector3<f64>)> = members
        .iter()
        .filter_map(|i| seen.get(*i).and_then(|s| s.axis).map(|a| (*i, a)))
        .collect();
    let mean = axes
        .iter()
        .fold(Vector3::zeros(), |m, (_, a)| m + a)
        .try_normalize(1e-12);
    let dev = match mean {
        Some(m) => axes
            .iter()
            .map(|(i, a)| (*i, a.cross(&m).norm().atan2(a.dot(&m)).to_degrees()))
            .collect(),
        None => Vec::new(),
    };
    (mean, dev)
}

fn spread(dev: &[(usize, f64)]) -> Spread {
    let n = dev.len().max(1) as f64;
    Spread {
        rms_deg: (dev.iter().map(|(_, d)| d * d).sum::<f64>() / n).sqrt(),
        max_deg: dev.iter().map(|(_, d)| *d).fold(0.0, f64::max),
    }
}

/// 1.4826 × the median |x|: a scale that one outlier does not inflate.
fn robust_scale(x: &[f64]) -> f64 {
    let mut a: Vec<f64> = x.iter().map(|v| v.abs()).collect();
    a.sort_by(f64::total_cmp);
    let n = a.len();
    if n == 0 {
        return 0.0;
    }
    let mid = if n % 2 == 1 {
        a.get(n / 2).copied().unwrap_or(0.0)
    } else {
        (a.get(n / 2 - 1).copied().unwrap_or(0.0) + a.get(n / 2).copied().unwrap_or(0.0)) / 2.0
    };
    1.4826 * mid
}

/// σ of a geomagnetic model's dip at a site (the ISCWSA MWD error model's MDI
/// term, 0.20°): a reference is taken as right to within it.
pub const REFERENCE_DIP_SIGMA_DEG: f64 = 0.2;

/// A reference further from the fitted value than this many σ (of the fit and
/// of the reference combined) is inconsistent with the data: for a right
/// reference that happens in 0.27 % of shot sets.
pub const REFERENCE_SIGMAS: f64 = 3.0;

/// A shot is anomalous beyond this many robust scales (or noise weights).
const OUTLIER: f64 = 5.0;

/// Scores `shots` through the identity (before) and `model` (after).
pub(crate) fn assess(
    shots: &[Shot],
    runs: &[(String, Vec<usize>)],
    model: &ProbeModel<f64>,
    field: &FittedField,
    o: &FieldCalOptions,
    mag_unit: f64,
) -> Assessed {
    let mag_sigma = o.mag_sigma_nt * mag_unit;
    let tol = o.qc;
    let b_tol = tol.b_total_nt * mag_unit;
    let raw = see(shots, &ProbeModel::identity());
    let fitted = see(shots, model);
    let mut warnings = Vec::new();
    let mut implausible = Vec::new();
    let mut deviation: Vec<Option<f64>> = vec![None; shots.len()];
    let mut run_quality = Vec::with_capacity(runs.len());
    for (name, members) in runs {
        let (_, before) = pointing(&raw, members);
        let (mean, after) = pointing(&fitted, members);
        for (i, d) in &after {
            if let Some(slot) = deviation.get_mut(*i) {
                *slot = Some(*d);
            }
        }
        let (inc, azi) = match mean {
            Some(m) => {
                let inc = m.z.clamp(-1.0, 1.0).acos().to_degrees();
                let azi = (m.x.hypot(m.y) > 1e-6)
                    .then(|| mwd_core::wrap_degrees(m.y.atan2(m.x).to_degrees()));
                (inc, azi)
            }
            None => (f64::NAN, None),
        };
        let q = RunQuality {
            name: name.clone(),
            shots: members.len(),
            roll_arc_deg: super::design::roll_arc(shots, members),
            inclination_deg: inc,
            azimuth_deg: azi,
            before: spread(&before),
            after: spread(&after),
        };
        // NaN counts as beyond.
        if q.after.rms_deg.is_nan() || q.after.rms_deg > o.max_spread_deg {
            implausible.push(format!(
                "run '{name}': pointing spread after correction {:.3}° RMS exceeds {:.2}°",
                q.after.rms_deg, o.max_spread_deg
            ));
        }
        run_quality.push(q);
    }

    // Anomalies: beyond the QC tolerances, or far beyond the rest of the shots.
    let angle_noise = o
        .accel_sigma_g
        .hypot(mag_sigma / field.b_total)
        .to_degrees();
    let dg: Vec<f64> = fitted.iter().map(|s| s.g_total - 1.0).collect();
    let db: Vec<f64> = fitted.iter().map(|s| s.b_total - field.b_total).collect();
    let dd: Vec<f64> = fitted.iter().map(|s| s.dip - field.dip).collect();
    let dp: Vec<f64> = deviation.iter().flatten().copied().collect();
    let scale = |x: &[f64], floor: f64| OUTLIER * robust_scale(x).max(floor);
    let (lg, lb, ld, lp) = (
        scale(&dg, o.accel_sigma_g),
        scale(&db, mag_sigma),
        scale(&dd, angle_noise),
        scale(&dp, angle_noise),
    );
    let mut anomalous = Vec::new();
    let mut qc_failures = Vec::new();
    for (i, s) in shots.iter().enumerate() {
        let (g, b, d) = (
            dg.get(i).copied().unwrap_or(0.0),
            db.get(i).copied().unwrap_or(0.0),
            dd.get(i).copied().unwrap_or(0.0),
        );
        let mut reasons = Vec::new();
        let qc = [
            (
                g.abs() > tol.g_total_g,
                format!("|G| off by {:+.2} mg", g * 1e3),
            ),
            (b.abs() > b_tol, format!("|B| off by {b:+.0} nT")),
            (d.abs() > tol.dip_deg, format!("dip off by {d:+.3}°")),
        ];
        let fails_qc = qc.iter().any(|(f, _)| *f);
        for (fail, why) in qc.iter() {
            if *fail {
                reasons.push(format!("{why} (beyond the QC tolerance)"));
            }
        }
        for (x, limit, why) in [
            (g, lg, format!("|G| off by {:+.3} mg", g * 1e3)),
            (b, lb, format!("|B| off by {b:+.1} nT")),
            (d, ld, format!("dip off by {d:+.4}°")),
        ] {
            if x.abs() > limit && !fails_qc {
                reasons.push(format!("{why}, beyond {OUTLIER}× the other shots' scatter"));
            }
        }
        if let Some(p) = deviation.get(i).copied().flatten() {
            if p > lp {
                reasons.push(format!(
                    "points {p:.3}° off its run's direction, beyond {OUTLIER}× the other shots' scatter"
                ));
            }
        }
        if !reasons.is_empty() {
            if fails_qc {
                qc_failures.push(s.name());
            }
            anomalous.push(Anomaly {
                shot: s.name(),
                line: s.line,
                reasons,
                fails_qc,
            });
        }
    }
    if !qc_failures.is_empty() {
        implausible.push(format!(
            "shot(s) {} fail QC after correction: the model cannot explain them (a disturbed \
             shot, a magnetic object nearby?); remove them or take them again",
            qc_failures.join(", ")
        ));
    }
    if let Some(r) = field.dip_reference {
        let d = field.dip - r;
        let sigma = field.dip_sigma.hypot(REFERENCE_DIP_SIGMA_DEG);
        // NaN counts as beyond.
        if d.abs() > REFERENCE_SIGMAS * sigma || d.is_nan() || sigma.is_nan() {
            implausible.push(format!(
                "the reference dip {r:.3}° is inconsistent with the shots: they give {:.3}° ± \
                 {:.3}°, {:+.3}° from it, beyond {REFERENCE_SIGMAS}σ = {:.3}° (σ of the fit and of a \
                 geomagnetic model's dip, {REFERENCE_DIP_SIGMA_DEG}°, combined): the reference dip \
                 is probably wrong, about {:.1}° too {} (or the site has a local anomaly)",
                field.dip,
                field.dip_sigma,
                d,
                REFERENCE_SIGMAS * sigma,
                d.abs(),
                if d < 0.0 { "high" } else { "low" }
            ));
        } else if d.abs() > INDUSTRY_DIP_DEG {
            warnings.push(format!(
                "the shots' dip {:.3}° differs from the reference {r:.3}° by {d:+.3}°: a local field \
                 anomaly, or a wrong reference",
                field.dip
            ));
        }
    }
    if o.class == super::SensorClass::Mwd && !field.b_total_estimated {
        let raw_b: Vec<f64> = raw
            .iter()
            .map(|s| s.b_total)
            .filter(|b| b.is_finite())
            .collect();
        let mean = raw_b.iter().sum::<f64>() / raw_b.len().max(1) as f64;
        let off = (mean - field.b_total).abs() / field.b_total;
        if off.is_nan() || off > FLUXGATE_RAW_TOTAL_TOLERANCE {
            implausible.push(format!(
                "the reference total field {} nT is probably wrong: the shots' raw |B| averages \
                 {mean:.0} nT, {} % away, and an MWD fluxgate reads nT within a few percent before \
                 calibration (at most {:.0} % is accepted); the fit would scale the magnetometer \
                 to the wrong total unseen (a sensor in other units: --class consumer-mems)",
                shown(field.b_total),
                shown(100.0 * off),
                100.0 * FLUXGATE_RAW_TOTAL_TOLERANCE
            ));
        }
    }
    let temps: Vec<f64> = shots.iter().filter_map(|s| s.temp).collect();
    if let (Some(lo), Some(hi)) = (
        temps.iter().copied().reduce(f64::min),
        temps.iter().copied().reduce(f64::max),
    ) {
        if hi - lo > 5.0 {
            warnings.push(format!(
                "the shots span {:.1} °C ({lo:.1}…{hi:.1}): the fit assumes one temperature",
                hi - lo
            ));
        }
    }
    let shot_quality = shots
        .iter()
        .zip(&fitted)
        .zip(&deviation)
        .map(|((s, f), d)| ShotQuality {
            shot: s.name(),
            run: s.run.clone(),
            g_total: f.g_total,
            b_total: f.b_total,
            dip: f.dip,
            pointing_deviation_deg: *d,
        })
        .collect();
    // "Before" is scored against the same references: the raw readings read as g
    // and nT, the fitted field.
    Assessed {
        runs: run_quality,
        shots: shot_quality,
        before: uniformity(&raw, field),
        after: uniformity(&fitted, field),
        anomalous,
        implausible,
        warnings,
    }
}
