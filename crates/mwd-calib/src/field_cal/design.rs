//! Checks of a shot set before anything is fitted: enough shots, usable readings,
//! roll runs that roll, and readings that outline an ellipsoid rather than a
//! plane. Each refusal says which parameter cannot be had and what shots would
//! give it.
//!
//! The 3×3 scatter matrices are indexed directly: every index is bounded by their
//! fixed size, never by input data.
#![allow(clippy::indexing_slicing)]

use super::{FieldCalError, Shot};
use crate::msa::circular_spread;
use mwd_core::blob::Sensor;
use mwd_core::Vec3;
use nalgebra::{Matrix3, Vector3};

/// Fewest shots a field calibration takes (24 model parameters; 8 independent
/// directions and two 8-shot roll runs is the usual set).
pub const MIN_SHOTS: usize = 12;
/// Fewest shots in a roll run: three points fix a circle.
pub const MIN_RUN_SHOTS: usize = 3;
/// A roll run must turn through at least this arc (degrees) for the tool-axis
/// alignment to be identifiable.
pub const MIN_ROLL_ARC_DEG: f64 = 90.0;
/// Readings thinner than this (the scatter's smallest axis over its largest)
/// lie in a plane and outline no ellipsoid.
pub const MIN_THICKNESS: f64 = 0.05;

/// The runs of a shot set, in order of first appearance: name and shot indices.
pub(crate) fn runs(shots: &[Shot]) -> Vec<(String, Vec<usize>)> {
    let mut runs: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, s) in shots.iter().enumerate() {
        if let Some(r) = &s.run {
            match runs.iter_mut().find(|(n, _)| n == r) {
                Some((_, v)) => v.push(i),
                None => runs.push((r.clone(), vec![i])),
            }
        }
    }
    runs
}

/// The arc (degrees) a run's shots are rolled through: the larger of the
/// gravity and the magnetic toolface arcs of the raw readings (near vertical
/// only the field shows the roll).
pub(crate) fn roll_arc(shots: &[Shot], members: &[usize]) -> f64 {
    let mut gtf = Vec::new();
    let mut mtf = Vec::new();
    for s in members.iter().filter_map(|i| shots.get(*i)) {
        let (g, b) = (s.g_raw, s.b_raw);
        if g.cross_axial() > 1e-3 * g.norm() {
            gtf.push((-g.x).atan2(-g.y).to_degrees());
        }
        if b.cross_axial() > 1e-3 * b.norm() {
            mtf.push(b.x.atan2(b.y).to_degrees());
        }
    }
    circular_spread(&gtf).0.max(circular_spread(&mtf).0)
}

/// How flat a triad's readings are: the scatter's smallest axis over its largest
/// (0 for a plane), and that smallest axis's direction. `None` when the readings
/// do not vary at all.
pub(crate) fn thickness(raw: &[Vec3<f64>]) -> Option<(f64, Vector3<f64>)> {
    let n = raw.len() as f64;
    let mean = raw
        .iter()
        .fold(Vector3::zeros(), |m, v| m + Vector3::new(v.x, v.y, v.z))
        / n;
    let mut c = Matrix3::zeros();
    for v in raw {
        let d = Vector3::new(v.x, v.y, v.z) - mean;
        c += d * d.transpose();
    }
    c /= n;
    let e = c.symmetric_eigen();
    let (mut lo, mut hi) = (0, 0);
    for k in 0..3 {
        if e.eigenvalues[k] < e.eigenvalues[lo] {
            lo = k;
        }
        if e.eigenvalues[k] > e.eigenvalues[hi] {
            hi = k;
        }
    }
    let scale = raw.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let (l_lo, l_hi) = (e.eigenvalues[lo].max(0.0), e.eigenvalues[hi]);
    if !(l_hi.is_finite() && l_hi > (1e-9 * scale).powi(2)) {
        return None;
    }
    Some(((l_lo / l_hi).sqrt(), e.eigenvectors.column(lo).into_owned()))
}

/// What shots would thicken a triad's readings that lie in the plane with this
/// normal (tool frame).
fn plane_advice(sensor: Sensor, normal: Vector3<f64>) -> String {
    let what = match sensor {
        Sensor::Accelerometer => "gravity",
        Sensor::Magnetometer => "the field",
    };
    if normal.z.abs() > 0.7 {
        format!(
            "{what} makes about the same angle with the tool axis in every shot: add shots with \
             the tool pointing in other directions, steeper up and down"
        )
    } else {
        format!(
            "{what} never has a component along the tool-frame direction ({:.2}, {:.2}, {:.2}): \
             add shots rolled about 90° from the ones given",
            normal.x, normal.y, normal.z
        )
    }
}

/// Every check that needs no fit.
pub(crate) fn check(shots: &[Shot]) -> Result<Vec<String>, FieldCalError> {
    if shots.len() < MIN_SHOTS {
        return Err(FieldCalError::TooFewShots {
            found: shots.len(),
            need: MIN_SHOTS,
        });
    }
    for s in shots {
        for (sensor, v) in [
            (Sensor::Accelerometer, s.g_raw),
            (Sensor::Magnetometer, s.b_raw),
        ] {
            if !v.is_finite() || v.norm() == 0.0 {
                return Err(FieldCalError::BadReading {
                    shot: s.name(),
                    sensor,
                });
            }
        }
    }
    for (sensor, raw) in [
        (
            Sensor::Accelerometer,
            shots.iter().map(|s| s.g_raw).collect::<Vec<_>>(),
        ),
        (
            Sensor::Magnetometer,
            shots.iter().map(|s| s.b_raw).collect(),
        ),
    ] {
        match thickness(&raw) {
            None => return Err(FieldCalError::NoVariation { sensor }),
            Some((t, normal)) if t < MIN_THICKNESS => {
                return Err(FieldCalError::Planar {
                    sensor,
                    normal: [normal.x, normal.y, normal.z],
                    thickness: t,
                    advice: plane_advice(sensor, normal),
                })
            }
            Some(_) => {}
        }
    }
    let runs = runs(shots);
    for (name, members) in &runs {
        if members.len() < MIN_RUN_SHOTS {
            return Err(FieldCalError::RunTooSmall {
                run: name.clone(),
                first: members
                    .first()
                    .and_then(|i| shots.get(*i))
                    .map(Shot::name)
                    .unwrap_or_default(),
                shots: members.len(),
                need: MIN_RUN_SHOTS,
            });
        }
    }
    if runs.is_empty() {
        return Err(FieldCalError::NoRollRun);
    }
    let mut warnings = Vec::new();
    let arcs: Vec<(String, f64)> = runs
        .iter()
        .map(|(n, m)| (n.clone(), roll_arc(shots, m)))
        .collect();
    let best = arcs
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .cloned()
        .unwrap_or_default();
    if best.1 < MIN_ROLL_ARC_DEG {
        return Err(FieldCalError::RollTooSmall {
            run: best.0,
            arc_deg: best.1,
            need_deg: MIN_ROLL_ARC_DEG,
        });
    }
    for (n, arc) in &arcs {
        if *arc < MIN_ROLL_ARC_DEG {
            warnings.push(format!(
                "run '{n}' is rolled through only {arc:.0}°: it adds little to the tool-axis alignment \
                 (roll a run through a full turn)"
            ));
        }
    }
    Ok(warnings)
}
