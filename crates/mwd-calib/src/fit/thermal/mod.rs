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

mod cross_validation;
mod joint;
mod model;
mod one_triad;

pub use joint::group_plateaus;
pub use model::{
    errors_with, DegreeCheck, DegreeChoice, Degrees, HeldOutPlateau, ParameterGroup, PlateauFit,
    PositionError, ThermalEstimate, ThermalFit, ThermalFitError, ThermalOptions, ThermalParameter,
};
pub use one_triad::{fit_thermal_one, ThermalTriadFit, TriadPlateauFit};

use crate::fit::check_readings;
use crate::read::stand::{FieldReference, StandPosition};
use joint::{choose_degrees, fit_with_degrees};

/// Fits both triads over temperature (see the module docs), the degrees chosen as
/// the leave-one-plateau-out cross-validation says ([`DegreeChoice`]), and reports it.
pub fn fit_thermal(
    positions: &[StandPosition],
    field: &FieldReference,
    opts: &ThermalOptions,
) -> Result<ThermalFit, ThermalFitError> {
    let groups = group_plateaus(positions, opts.plateau_gap_c)?;
    check_readings(positions)?;
    // The given degrees are checked against the plateaus before any reduced fit.
    choose_degrees(opts, groups.len(), &mut Vec::new())?;
    let choice = cross_validation::choose(positions, field, opts, &groups)?;
    let mut fit = fit_with_degrees(positions, field, opts, choice.degrees)?;
    fit.degree_choice = Some(choice);
    Ok(fit)
}

#[cfg(test)]
mod tests {
    use super::joint::{poly_fit, rescaled};
    use super::*;
    use mwd_core::{TriadModel, Vec3};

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
