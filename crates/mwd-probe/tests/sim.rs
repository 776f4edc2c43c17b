//! The simulated front end: a truth it cannot sense is an error (at construction,
//! at the start-up check, and per sample, counted), never physical vectors passed
//! off as counts.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::{EarthField, ModelField, ProbeModel};
use mwd_hal::{ErrorKind, FrontEnd, FrontEndError};
use mwd_probe::sim::{SimError, SimulatedFrontEnd, COUNTS_PER_G};

/// An accelerometer whose range ends below 1 g: `u = 0.5·r − 0.1·r³` with
/// `r = raw / 0.5` is monotonic over ±full scale (slope 0.2 at r = 1) but peaks
/// at 0.43 g (r = 1.29), so no raw reading gives 1 g.
fn short_range() -> ProbeModel<f64> {
    let mut m = ProbeModel::identity();
    for a in &mut m.accelerometer.axes {
        a.full_scale = 0.5;
        a.coefficients = [0.0, 0.5, 0.0, -0.1];
    }
    m
}

#[test]
fn an_invertible_truth_gives_counts() {
    let mut fe =
        SimulatedFrontEnd::new(&ProbeModel::identity(), EarthField::DAGANG, 0.0, 0.0, 1).unwrap();
    fe.check_orientations().unwrap();
    let s = fe.read_sample().unwrap();
    // Vertical, identity truth: Gz = 1 g.
    assert_eq!(s.accelerometer, [0, 0, COUNTS_PER_G as i32]);
    assert_eq!(fe.failures(), 0);
}

#[test]
fn an_unusable_truth_is_refused_at_construction() {
    let mut m = ProbeModel::identity();
    // Slope 1 − 3·0.5·r² < 0 near r = ±1: not monotonic.
    m.magnetometer.axes[1].coefficients = [0.0, 1.0, 0.0, -0.5];
    let err = SimulatedFrontEnd::new(&m, EarthField::DAGANG, 0.0, 0.0, 1).unwrap_err();
    assert_eq!(
        err,
        SimError::InvalidTruth {
            triad: "magnetometer",
            field: ModelField::Monotonicity(mwd_core::Axis::Y)
        }
    );
    assert_eq!(
        err.to_string(),
        "the sensor-error truth is unusable: magnetometer.axes.y (linearization not monotonic over ±full scale)"
    );
}

#[test]
fn a_truth_that_cannot_be_inverted_is_found_at_start_up_and_counted_per_sample() {
    let mut fe = SimulatedFrontEnd::new(&short_range(), EarthField::DAGANG, 0.0, 0.0, 1).unwrap();
    let Err(SimError::NotInvertible { orientation }) = fe.check_orientations() else {
        panic!("a truth that peaks at 0.43 g passed the start-up check");
    };
    // There, no raw reading corrects to the gravity vector: the sample fails too.
    fe.orientation = orientation;
    let err = fe.read_sample().unwrap_err();
    assert_eq!(err, SimError::NotInvertible { orientation });
    assert_eq!(err.kind(), ErrorKind::Device);
    assert!(
        err.to_string().starts_with(&format!(
            "the sensor-error truth cannot produce a reading at inc {:.2}°",
            orientation.inclination
        )),
        "{err}"
    );
    fe.read_sample().unwrap_err();
    assert_eq!(fe.failures(), 2);
}
