//! Is the stand design able to determine the parameters? Checked before any
//! fitting, so a weak design is refused with the reason rather than fitted badly.

use super::FitError;
use crate::read::stand::StandPosition;
use mwd_core::angle_difference;
use mwd_core::blob::Sensor;
use mwd_core::SensorSet;

/// Parameters of one triad's fit: per axis `order + 1` coefficients, three
/// non-orthogonalities, three misalignments; the magnetometer's refinement also
/// fits the local dip.
pub(crate) fn parameter_count(sensor: Sensor, order: usize, refined: bool) -> usize {
    let triad = 3 * (order + 1) + 6;
    match sensor {
        Sensor::Magnetometer if refined => triad + 1,
        _ => triad,
    }
}

/// Each position gives a triad three residuals (a magnitude, two angles); it needs
/// more residuals than parameters, so the residual scatter (and with it the
/// uncertainties) can be estimated.
pub(crate) fn check_count(
    sensor: Sensor,
    positions: usize,
    order: usize,
    refined: bool,
) -> Result<(), FitError> {
    let parameters = parameter_count(sensor, order, refined);
    let needed = parameters / 3 + 1;
    if positions < needed {
        return Err(FitError::TooFewPositions {
            positions,
            parameters,
            sensor,
            order,
            needed,
        });
    }
    Ok(())
}

/// A design that fits but only covers part of the sphere: the verdict is measured
/// on these positions, and a probe can miss the spec elsewhere (five positions at
/// INC 5…30° passed, then missed by 0.2° INC and 1.5° AZ on a full tumble).
pub(crate) fn coverage_warning(positions: &[StandPosition]) -> Option<String> {
    let lo = positions.iter().map(|p| p.inc).fold(f64::MAX, f64::min);
    let hi = positions.iter().map(|p| p.inc).fold(f64::MIN, f64::max);
    let quadrants = [0.0, 90.0, 180.0, 270.0]
        .iter()
        .filter(|q| {
            positions
                .iter()
                .any(|p| p.inc > 5.0 && p.inc < 175.0 && angle_difference(p.hs, **q).abs() <= 45.0)
        })
        .count();
    (hi - lo < 90.0 || quadrants < 4).then(|| {
        format!(
            "the positions cover INC {lo:.0}…{hi:.0}° and {quadrants} of 4 toolface quadrants: \
             the verdict holds for these positions; add positions across INC 0…180° and all \
             toolfaces to check the calibration everywhere"
        )
    })
}

/// The positions must span inclinations (to tell the tool axis from the cross axes)
/// and toolfaces (to tell the cross axes apart).
pub(crate) fn check_spread(positions: &[StandPosition]) -> Result<(), FitError> {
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

/// Both triads' counts, then the spread.
pub(crate) fn check_design(
    positions: &[StandPosition],
    order: usize,
    refined: bool,
) -> Result<(), FitError> {
    check_design_for(positions, order, refined, SensorSet::Both)
}

/// [`check_design`] for the triads of `sensors`.
pub(crate) fn check_design_for(
    positions: &[StandPosition],
    order: usize,
    refined: bool,
    sensors: SensorSet,
) -> Result<(), FitError> {
    for sensor in sensors.sensors() {
        check_count(*sensor, positions.len(), order, refined)?;
    }
    check_spread(positions)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thresholds_are_those_of_three_residuals_per_position() {
        // Order 1: 12 parameters need 5 positions (15 residuals); so do the
        // magnetometer's 13 (12 + the local dip).
        for (order, needed) in [(1, 5), (2, 6), (3, 7)] {
            for sensor in [Sensor::Accelerometer, Sensor::Magnetometer] {
                for refined in [false, true] {
                    assert!(check_count(sensor, needed, order, refined).is_ok());
                    assert!(check_count(sensor, needed - 1, order, refined).is_err());
                }
            }
        }
    }

    #[test]
    fn too_few_positions_names_the_sensor_that_is_short() {
        let e = check_count(Sensor::Magnetometer, 4, 1, true).unwrap_err();
        assert_eq!(
            e,
            FitError::TooFewPositions {
                positions: 4,
                parameters: 13,
                sensor: Sensor::Magnetometer,
                order: 1,
                needed: 5
            }
        );
        assert!(e
            .to_string()
            .starts_with("4 stand positions cannot determine the 13 magnetometer parameters"));
        let e = check_count(Sensor::Accelerometer, 4, 1, true).unwrap_err();
        assert!(e.to_string().contains("12 accelerometer parameters"));
    }
}
