//! Leave-one-plateau-out cross-validation of a thermal fit: each plateau in turn is
//! left out, the model is fitted on the others and surveyed at the plateau's
//! positions. It tests what matters downhole, accuracy between plateaus, and
//! chooses the default degree where it can test it.
//!
//! The yardstick is the pointing error of the tool axis,
//! `√(ΔINC² + (sin INC · ΔAZ)²)` in degrees, so an azimuth error near vertical,
//! where it does not move the hole, does not dominate.

use super::joint::fit_with_degrees;
use super::model::{
    DegreeCheck, DegreeChoice, Degrees, HeldOutPlateau, ThermalFitError, ThermalOptions,
};
use crate::read::stand::{FieldReference, StandPosition};

/// A score within this factor of the best counts as equally good, and the lower
/// degree wins (fewer coefficients, less to go wrong between plateaus).
const PARSIMONY: f64 = 1.05;

/// Cross-validates `degrees` over the plateaus `groups` (indices into
/// `positions`), or `None` when they cannot test it (fewer than `degree + 2`
/// plateaus) or a reduced fit fails.
fn check(
    positions: &[StandPosition],
    field: &FieldReference,
    opts: &ThermalOptions,
    groups: &[Vec<usize>],
    degree: usize,
) -> Option<DegreeCheck> {
    if groups.len() < degree + 2 {
        return None;
    }
    let degrees = Degrees::all(degree);
    let mut held_out = Vec::with_capacity(groups.len());
    let mut interior_sq = (0.0_f64, 0_usize);
    for (k, left) in groups.iter().enumerate() {
        let reduced: Vec<StandPosition> = groups
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .flat_map(|(_, g)| g.iter().filter_map(|i| positions.get(*i).cloned()))
            .collect();
        let fit = fit_with_degrees(&reduced, field, opts, degrees).ok()?;
        let out: Vec<StandPosition> = left
            .iter()
            .filter_map(|i| positions.get(*i).cloned())
            .collect();
        let interior = k > 0 && k + 1 < groups.len();
        let (mut max_inc, mut max_azi, mut sum_sq) = (0.0_f64, 0.0_f64, 0.0_f64);
        let errors = fit.errors_at(&out);
        for (p, e) in out.iter().zip(&errors) {
            let e = (*e)?;
            max_inc = max_inc.max(e.inc.abs());
            let daz = if (5.0..=175.0).contains(&p.inc) {
                let a = e.azi?;
                max_azi = max_azi.max(a.abs());
                a
            } else {
                0.0
            };
            let sq = e.inc.powi(2) + (p.inc.to_radians().sin() * daz).powi(2);
            sum_sq += sq;
            if interior {
                interior_sq.0 += sq;
                interior_sq.1 += 1;
            }
        }
        let temps: Vec<f64> = out.iter().filter_map(|p| p.temp).collect();
        held_out.push(HeldOutPlateau {
            temp_c: temps.iter().sum::<f64>() / temps.len().max(1) as f64,
            positions: out.len(),
            interior,
            max_inc_deg: max_inc,
            max_azi_deg: max_azi,
            rms_pointing_deg: (sum_sq / out.len().max(1) as f64).sqrt(),
        });
    }
    let score_deg = (interior_sq.1 > 0).then(|| (interior_sq.0 / interior_sq.1 as f64).sqrt());
    Some(DegreeCheck {
        degree,
        held_out,
        score_deg,
    })
}

/// The degrees to fit with: the user's, or by default the degree (every group
/// alike) that surveys the interior plateaus best when left out, the lowest of
/// those within 5 % of the best. When the plateaus cannot test the usual default
/// min(2, plateaus − 1) (three plateaus test degree 1 at most), the default stays
/// and the report says the accuracy between plateaus is untested: a low degree is
/// not chosen only because a higher one could not be tested.
pub(super) fn choose(
    positions: &[StandPosition],
    field: &FieldReference,
    opts: &ThermalOptions,
    groups: &[Vec<usize>],
) -> Result<DegreeChoice, ThermalFitError> {
    let p = groups.len();
    if !opts.cross_validate {
        let default = 2.min(p.saturating_sub(1));
        return Ok(DegreeChoice {
            degrees: opts.degrees.unwrap_or(Degrees::all(default)),
            how: if opts.degrees.is_some() {
                "as given (no cross-validation)".into()
            } else {
                format!("degree {default}, the default min(2, plateaus − 1) (no cross-validation)")
            },
            checks: Vec::new(),
        });
    }
    let testable = p.saturating_sub(2).min(mwd_core::thermal::MAX_DRIFT_DEGREE);
    if let Some(d) = opts.degrees {
        let mut used = vec![d.offsets, d.scales, d.non_orthogonality, d.misalignment];
        if opts.fit.order >= 2 {
            used.push(d.higher);
        }
        let top = used.iter().copied().max().unwrap_or(0);
        // Only a uniform choice is cross-validated (as the default's candidates are).
        let uniform = used.iter().all(|x| *x == top);
        let checks: Vec<DegreeCheck> = if uniform && p >= 3 {
            check(positions, field, opts, groups, top)
                .into_iter()
                .collect()
        } else {
            Vec::new()
        };
        return Ok(DegreeChoice {
            degrees: d,
            how: "as given".into(),
            checks,
        });
    }
    let default = 2.min(p.saturating_sub(1));
    let checks: Vec<DegreeCheck> = if p >= 3 {
        (0..=testable)
            .filter_map(|d| check(positions, field, opts, groups, d))
            .collect()
    } else {
        Vec::new()
    };
    let scored: Vec<(usize, f64)> = checks
        .iter()
        .filter_map(|c| c.score_deg.map(|s| (c.degree, s)))
        .collect();
    let best = scored.iter().map(|(_, s)| *s).fold(f64::INFINITY, f64::min);
    if default <= testable && best.is_finite() {
        let chosen = scored
            .iter()
            .filter(|(_, s)| *s <= PARSIMONY * best)
            .map(|(d, _)| *d)
            .min()
            .unwrap_or(default);
        return Ok(DegreeChoice {
            degrees: Degrees::all(chosen),
            how: format!(
                "degree {chosen} chosen by leave-one-plateau-out cross-validation (the lowest degree within 5 % of the best RMS pointing error at the interior plateaus)"
            ),
            checks,
        });
    }
    Ok(DegreeChoice {
        degrees: Degrees::all(default),
        how: format!(
            "degree {default}, the default min(2, plateaus − 1): {p} plateaus can cross-validate only up to degree {}, so accuracy between plateaus at degree {default} is untested; add plateaus to test it",
            p.saturating_sub(2)
        ),
        checks,
    })
}
