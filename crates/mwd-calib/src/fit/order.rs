//! The linearization order chosen from the stand's evidence: each order the
//! positions can identify is fitted, and the lowest one whose refinement
//! residuals are not significantly worse than the highest's (a nested-model
//! F-test per triad) is taken.
//!
//! Why it matters: the probe linearizes every ADC conversion, so it removes
//! only the nonlinearity the calibration knows. An even-order term left out
//! (`c2·r²`) turns vibration into a bias: `E[c2·(g + a sin ωt)²] = c2·(g² + a²/2)`,
//! a shift no filter after the linearization can take out. A stand run at rest
//! sees the same term as residuals in |G| and |B| across its positions, which
//! is what the test looks for.

use super::{fit, FitError, FitOptions, ProbeFit, Stage, TriadFit};
use crate::read::stand::{FieldReference, StandPosition};
use mwd_core::blob::Sensor;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

/// A higher order is kept when the lower one's extra residual is this unlikely
/// to be noise (the F-test's p-value below it).
pub const SIGNIFICANCE: f64 = 0.01;

/// The highest linearization order a blob holds.
pub const MAX_ORDER: usize = 3;

/// One triad's test of a lower order against the highest fitted.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OrderTest {
    /// The triad.
    #[serde(serialize_with = "sensor_name")]
    pub sensor: Sensor,
    /// The lower order tested.
    pub order: usize,
    /// The order it is tested against.
    pub against: usize,
    /// The refinement's weighted residual sum of squares at each.
    pub rss: f64,
    /// And at `against`.
    pub rss_against: f64,
    /// Parameters the higher order adds.
    pub extra_parameters: usize,
    /// Residual degrees of freedom at `against`.
    pub dof_against: usize,
    /// The F statistic, `((rss − rss_against) / extra) / (rss_against / dof)`.
    pub f: f64,
    /// Its p-value: the chance of so large an F when the higher terms are zero.
    pub p_value: f64,
}

fn sensor_name<S: serde::Serializer>(s: &Sensor, ser: S) -> Result<S::Ok, S::Error> {
    ser.collect_str(s)
}

/// The order chosen, how, and the fit at it.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderChoice {
    /// The order chosen.
    pub order: usize,
    /// The fit at that order.
    pub fit: ProbeFit,
    /// How it was chosen, in words for the report.
    pub how: String,
    /// The tests made (empty when only one order could be fitted).
    pub tests: Vec<OrderTest>,
}

/// The p-value of `f` for an F distribution of `d1`, `d2` degrees of freedom
/// (1 when `f ≤ 0`; `None` when the degrees cannot be).
pub fn f_test_p_value(f: f64, d1: usize, d2: usize) -> Option<f64> {
    if d1 == 0 || d2 == 0 || !f.is_finite() {
        return None;
    }
    if f <= 0.0 {
        return Some(1.0);
    }
    let dist = FisherSnedecor::new(d1 as f64, d2 as f64).ok()?;
    Some(dist.sf(f))
}

/// The refinement's cost and residual degrees of freedom of a triad's fit.
fn refinement(t: &TriadFit) -> Option<(f64, usize)> {
    let r = t
        .stages
        .iter()
        .rev()
        .find(|s| s.stage == Stage::Refinement)?;
    Some((r.cost_end, r.degrees_of_freedom?))
}

/// One triad's test of `low` against `high`.
fn test(sensor: Sensor, low: (usize, &TriadFit), high: (usize, &TriadFit)) -> Option<OrderTest> {
    let (rss, dof) = refinement(low.1)?;
    let (rss_h, dof_h) = refinement(high.1)?;
    let extra = dof.checked_sub(dof_h).filter(|e| *e > 0)?;
    if !(rss.is_finite() && rss_h.is_finite() && rss_h > 0.0) {
        return None;
    }
    let f = ((rss - rss_h) / extra as f64) / (rss_h / dof_h as f64);
    Some(OrderTest {
        sensor,
        order: low.0,
        against: high.0,
        rss,
        rss_against: rss_h,
        extra_parameters: extra,
        dof_against: dof_h,
        f,
        p_value: f_test_p_value(f, extra, dof_h)?,
    })
}

/// Fits the positions at each order 1…3 they can identify and takes the lowest
/// whose refinement residuals, for both triads, are not significantly larger
/// than the highest order's ([`SIGNIFICANCE`]). `opts.order` is ignored. When
/// only order 1 can be fitted (too few positions for the higher terms, or the
/// paper's stages only, which give no residual degrees of freedom) it is order 1,
/// and `how` says the choice was not tested.
pub fn fit_choosing_order(
    positions: &[StandPosition],
    field: &FieldReference,
    opts: &FitOptions,
) -> Result<OrderChoice, FitError> {
    let at = |order: usize| fit(positions, field, &FitOptions { order, ..*opts });
    let first = at(1)?;
    let mut fits = vec![(1, first)];
    if !opts.paper_only {
        for order in 2..=MAX_ORDER {
            match at(order) {
                Ok(f) => fits.push((order, f)),
                // Too few positions (or a fit that fails) at this order: the
                // lower ones are all that can be compared.
                Err(_) => break,
            }
        }
    }
    let Some((high, high_fit)) = fits.last().cloned() else {
        return Err(FitError::Order(1));
    };
    if high == 1 {
        let (_, fit) = fits.swap_remove(0);
        return Ok(OrderChoice {
            order: 1,
            fit,
            how: if opts.paper_only {
                "order 1: the paper's stages leave no residual degrees of freedom to test a higher order".into()
            } else {
                "order 1: the positions cannot identify a higher order, so it is untested".into()
            },
            tests: Vec::new(),
        });
    }
    let mut tests = Vec::new();
    let mut chosen = high;
    for (order, f) in fits.iter().filter(|(o, _)| *o < high) {
        let t: Vec<OrderTest> = [Sensor::Accelerometer, Sensor::Magnetometer]
            .into_iter()
            .filter_map(|s| test(s, (*order, f.triad(s)), (high, high_fit.triad(s))))
            .collect();
        let enough = t.len() == 2 && t.iter().all(|t| t.p_value >= SIGNIFICANCE);
        tests.extend(t);
        if enough && *order < chosen {
            chosen = *order;
            break;
        }
    }
    let worst = |o: usize| {
        tests
            .iter()
            .filter(|t| t.order == o)
            .map(|t| t.p_value)
            .fold(f64::INFINITY, f64::min)
    };
    let how = if chosen == high {
        let lower = chosen - 1;
        format!(
            "order {chosen} chosen by F-test against the stand residuals: order {lower} leaves residuals a higher-order term explains (p = {:.2e} < {SIGNIFICANCE})",
            worst(lower)
        )
    } else {
        format!(
            "order {chosen} chosen by F-test against the stand residuals: order {high} explains no more of them (p = {:.3} ≥ {SIGNIFICANCE} for both triads)",
            worst(chosen)
        )
    };
    let fit = fits
        .into_iter()
        .find(|(o, _)| *o == chosen)
        .map(|(_, f)| f)
        .unwrap_or(high_fit);
    Ok(OrderChoice {
        order: chosen,
        fit,
        how,
        tests,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The F distribution's survival function in closed form where one exists:
    /// with 2 numerator degrees `(1 + 2f/d2)^(−d2/2)`, with 2 denominator degrees
    /// `1 − (d1·f / (d1·f + 2))^(d1/2)`.
    #[test]
    fn p_values_match_the_closed_forms() {
        for d2 in [3_usize, 10, 40, 141] {
            for f in [0.1, 1.0, 2.5, 7.0, 30.0] {
                let exact = (1.0 + 2.0 * f / d2 as f64).powf(-(d2 as f64) / 2.0);
                let p = f_test_p_value(f, 2, d2).unwrap_or(f64::NAN);
                assert!(
                    (p - exact).abs() < 1e-10 * exact.max(1e-3),
                    "{f} {d2}: {p} {exact}"
                );
            }
        }
        for d1 in [1_usize, 3, 6] {
            for f in [0.2, 1.0, 5.0, 50.0] {
                let x = d1 as f64 * f;
                let exact = 1.0 - (x / (x + 2.0)).powf(d1 as f64 / 2.0);
                let p = f_test_p_value(f, d1, 2).unwrap_or(f64::NAN);
                assert!((p - exact).abs() < 1e-10, "{f} {d1}: {p} {exact}");
            }
        }
        assert_eq!(f_test_p_value(-1.0, 3, 10), Some(1.0));
        assert_eq!(f_test_p_value(1.0, 0, 10), None);
    }
}
