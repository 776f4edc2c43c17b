//! The accelerometer-only survey: inclination, gravity toolface and Gtotal from
//! gravity alone, the magnetic quantities "not measured" (never a number).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::{
    angle_difference, GravitySurvey, Measured, Qc, QcLimits, ReferenceField, SensorSurvey, Survey,
    Toolface, Vec3,
};
use proptest::prelude::*;

/// Gravity in the tool frame for inclination `inc` and high-side toolface `hs`
/// (degrees), written out from DESIGN.md's convention, not through
/// `mwd_core::forward`: g = (−sin I sin HS, −sin I cos HS, cos I).
fn gravity(inc: f64, hs: f64) -> Vec3<f64> {
    let (i, t) = (inc.to_radians(), hs.to_radians());
    Vec3::new(-i.sin() * t.sin(), -i.sin() * t.cos(), i.cos())
}

#[test]
fn inclination_and_toolface_come_back_from_gravity_alone() {
    for inc in [1.0, 10.0, 45.0, 90.0, 135.0, 179.0] {
        for hs in [0.0, 30.0, 90.0, 200.0, 359.0] {
            let g = gravity(inc, hs) * 0.9993;
            let s = GravitySurvey::from_gravity(g).unwrap();
            assert!((s.inclination - inc).abs() < 1e-9, "{inc} {hs}");
            let gtf = s.gravity_toolface.unwrap();
            assert!(angle_difference(gtf, hs).abs() < 1e-9, "{inc} {hs}: {gtf}");
            assert!((s.g_total - 0.9993).abs() < 1e-12);
        }
    }
    // Vertical: no high side.
    let s = GravitySurvey::from_gravity(Vec3::new(0.0, 0.0, 1.0)).unwrap();
    assert_eq!(s.gravity_toolface, None);
    assert!(GravitySurvey::from_gravity(Vec3::new(0.0, 0.0, 0.0)).is_err());
    assert!(GravitySurvey::from_gravity(Vec3::new(f64::NAN, 0.0, 1.0)).is_err());
}

#[test]
fn the_magnetic_quantities_are_not_measured_and_qc_checks_gtotal_alone() {
    let g = GravitySurvey::from_gravity(gravity(60.0, 120.0) * 1.004).unwrap();
    let s = SensorSurvey::Gravity(g);
    assert_eq!(s.b_total(), Measured::NotMeasured);
    assert_eq!(s.dip(), Measured::NotMeasured);
    assert_eq!(s.azimuth(), Measured::NotMeasured);
    assert_eq!(s.magnetic_toolface(), Measured::NotMeasured);
    assert_eq!(
        s.toolface(5.0),
        Some(Toolface::Gravity(g.gravity_toolface.unwrap()))
    );
    // A reference that knows the field changes nothing: no triad measured it.
    let reference = ReferenceField::new(1.0, Some(50_000.0), Some(60.0)).unwrap();
    let qc = Qc::check_sensors(&s, &reference, &QcLimits::industry());
    assert_eq!(qc.b_total, None);
    assert_eq!(qc.dip, None);
    assert!((qc.g_total.deviation - 0.004).abs() < 1e-12);
    assert!(!qc.pass(), "4 mg is beyond the 2.5 mg tolerance");
}

proptest! {
    /// A two-triad survey's INC, GTF and Gtotal are the gravity survey's, bit for
    /// bit: dropping the magnetometer changes no gravity number.
    #[test]
    fn the_gravity_half_of_a_survey_is_the_gravity_survey(
        g in prop::array::uniform3(-2.0f64..2.0),
        b in prop::array::uniform3(-60_000.0f64..60_000.0),
    ) {
        let (g, b) = (Vec3::new(g[0], g[1], g[2]), Vec3::new(b[0], b[1], b[2]));
        if let (Ok(full), Ok(grav)) = (Survey::from_vectors(g, b), GravitySurvey::from_gravity(g)) {
            prop_assert_eq!(full.inclination.to_bits(), grav.inclination.to_bits());
            prop_assert_eq!(full.g_total.to_bits(), grav.g_total.to_bits());
            prop_assert_eq!(full.gravity_toolface.map(f64::to_bits), grav.gravity_toolface.map(f64::to_bits));
            prop_assert_eq!(SensorSurvey::Full(full).gravity(), grav);
        }
    }
}
