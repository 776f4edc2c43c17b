//! Survey angles against the published check vector, forward→inverse round trips,
//! and the undefined cases.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::{
    angle_difference, ideal_vectors, AzimuthReference, EarthField, Orientation, Qc, QcLimits,
    ReferenceField, Survey, SurveyError, Toolface, Vec3,
};

/// DESIGN.md's published vector (G in m/s², B in nT, inputs rounded to 6 decimals).
#[test]
fn published_check_vector() {
    let g = Vec3::new(-1.204548_f64, 1.204548, 9.660964);
    let b = Vec3::new(-1502.169_f64, -10590.069, 48842.542);
    let s = Survey::from_vectors(g, b).unwrap();
    assert!((s.inclination - 10.0).abs() < 1e-5, "INC {}", s.inclination);
    assert!(
        (s.azimuth.unwrap() - 30.0).abs() < 1e-5,
        "AZ {:?}",
        s.azimuth
    );
    assert!((s.gravity_toolface.unwrap() - 135.0).abs() < 1e-5);
    assert!((s.dip - 70.0).abs() < 1e-5, "dip {}", s.dip);
    assert!((s.g_total - 9.81).abs() < 1e-5);
    assert!((s.b_total - 50_000.0).abs() < 1e-2);
}

/// The same vector in single precision, as the firmware computes it.
#[test]
fn published_check_vector_f32() {
    let g = Vec3::new(-1.204548_f32, 1.204548, 9.660964);
    let b = Vec3::new(-1502.169_f32, -10590.069, 48842.542);
    let s = Survey::from_vectors(g, b).unwrap();
    assert!((s.inclination - 10.0).abs() < 1e-3);
    assert!((s.azimuth.unwrap() - 30.0).abs() < 1e-3);
    assert!((s.gravity_toolface.unwrap() - 135.0).abs() < 1e-3);
    assert!((s.dip - 70.0).abs() < 1e-3);
}

fn grid() -> impl Iterator<Item = Orientation<f64>> {
    (1..=359).flat_map(|i| {
        (0..24).flat_map(move |a| {
            (0..24).map(move |t| Orientation {
                inclination: f64::from(i) * 0.5,
                azimuth: f64::from(a) * 15.0 + 0.25,
                toolface: f64::from(t) * 15.0 + 0.75,
            })
        })
    })
}

fn worst(
    survey: impl Fn(Vec3<f64>, Vec3<f64>) -> (f64, f64, f64, f64),
    field: EarthField<f64>,
) -> [f64; 4] {
    let mut w = [0.0_f64; 4];
    for o in grid() {
        let (g, b) = ideal_vectors(o, field);
        let (inc, az, tf, dip) = survey(g, b);
        let e = [
            (inc - o.inclination).abs(),
            angle_difference(az, o.azimuth).abs(),
            angle_difference(tf, o.toolface).abs(),
            (dip - field.dip).abs(),
        ];
        for (w, e) in w.iter_mut().zip(e) {
            *w = w.max(e);
        }
    }
    w
}

#[test]
fn round_trip_f64_within_1e9_degrees() {
    for field in [
        EarthField::DAGANG,
        EarthField {
            gravity: 9.80665,
            b_total: 48_000.0,
            dip: -35.0,
        },
    ] {
        let w = worst(
            |g, b| {
                let s = Survey::from_vectors(g, b).unwrap();
                (
                    s.inclination,
                    s.azimuth.unwrap(),
                    s.gravity_toolface.unwrap(),
                    s.dip,
                )
            },
            field,
        );
        eprintln!("worst INC/AZ/GTF/dip error {w:?} (bound 1e-9)");
        assert!(
            w.iter().all(|&e| e <= 1e-9),
            "worst INC/AZ/GTF/dip error {w:?}"
        );
    }
}

#[test]
fn round_trip_f32_within_1e3_degrees() {
    let w = worst(
        |g, b| {
            let s = Survey::<f32>::from_vectors(g.cast(), b.cast()).unwrap();
            (
                f64::from(s.inclination),
                f64::from(s.azimuth.unwrap()),
                f64::from(s.gravity_toolface.unwrap()),
                f64::from(s.dip),
            )
        },
        EarthField::DAGANG,
    );
    eprintln!("worst INC/AZ/GTF/dip error {w:?} (bound 1e-3)");
    assert!(
        w.iter().all(|&e| e <= 1e-3),
        "worst INC/AZ/GTF/dip error {w:?}"
    );
}

#[test]
fn magnetic_toolface_is_azimuth_plus_gravity_toolface_at_vertical() {
    for a in (0..36).map(|k| f64::from(k) * 10.0 + 3.0) {
        for t in (0..36).map(|k| f64::from(k) * 10.0 + 7.0) {
            let o = Orientation {
                inclination: 0.0,
                azimuth: a,
                toolface: t,
            };
            let (g, b) = ideal_vectors(o, EarthField::DAGANG);
            let s = Survey::from_vectors(g, b).unwrap();
            let mtf = s.magnetic_toolface.unwrap();
            assert!(
                angle_difference(mtf, a + t).abs() < 1e-9,
                "A {a} τ {t}: MTF {mtf}"
            );
            // Exactly vertical: azimuth and high side are undefined, MTF is reported.
            assert_eq!(s.azimuth, None);
            assert_eq!(s.gravity_toolface, None);
            assert_eq!(s.toolface(5.0), Some(Toolface::Magnetic(mtf)));
        }
    }
    // Within 0.0198° of vertical (`Real::vanishing`, the same in f64 as in the
    // probe's f32) both are undefined; the f32 survey of the same vectors agrees.
    for inc in [1e-3, 0.0195] {
        let o = Orientation {
            inclination: inc,
            azimuth: 100.0,
            toolface: 50.0,
        };
        let (g, b) = ideal_vectors(o, EarthField::DAGANG);
        let s = Survey::from_vectors(g, b).unwrap();
        let s32 = Survey::from_vectors(g.cast::<f32>(), b.cast::<f32>()).unwrap();
        assert_eq!((s.azimuth, s.gravity_toolface), (None, None), "INC {inc}");
        assert_eq!(
            (s32.azimuth, s32.gravity_toolface),
            (None, None),
            "INC {inc}"
        );
    }
    // Slightly beyond it both are defined and MTF ≈ AZ + GTF to first order in INC.
    let o = Orientation {
        inclination: 0.03,
        azimuth: 100.0,
        toolface: 50.0,
    };
    let s = Survey::from_vectors(
        ideal_vectors(o, EarthField::DAGANG).0,
        ideal_vectors(o, EarthField::DAGANG).1,
    )
    .unwrap();
    let sum = s.azimuth.unwrap() + s.gravity_toolface.unwrap();
    // (The difference is first order in INC: within 10·INC, as at 1e-3° before.)
    let d = angle_difference(s.magnetic_toolface.unwrap(), sum).abs();
    assert!(d < 10.0 * o.inclination, "{d}");
}

#[test]
fn toolface_switches_at_the_configured_inclination() {
    let at = |inc: f64| {
        let o = Orientation {
            inclination: inc,
            azimuth: 40.0,
            toolface: 200.0,
        };
        let (g, b) = ideal_vectors(o, EarthField::DAGANG);
        Survey::from_vectors(g, b).unwrap()
    };
    assert!(matches!(at(4.9).toolface(5.0), Some(Toolface::Magnetic(_))));
    match at(5.1).toolface(5.0) {
        Some(Toolface::Gravity(t)) => assert!((t - 200.0).abs() < 1e-9),
        other => panic!("expected GTF, got {other:?}"),
    }
    assert!(matches!(at(3.0).toolface(2.0), Some(Toolface::Gravity(_))));
    // Upside down near 180° is just as vertical.
    assert!(matches!(
        at(177.0).toolface(5.0),
        Some(Toolface::Magnetic(_))
    ));
}

#[test]
fn undefined_angles_are_none_never_nan() {
    // Vertical, both ways up.
    for gz in [1.0_f64, -1.0] {
        let s = Survey::from_vectors(Vec3::new(0.0, 0.0, gz), Vec3::new(0.3, 0.2, 0.8)).unwrap();
        assert_eq!(s.inclination, if gz > 0.0 { 0.0 } else { 180.0 });
        assert_eq!((s.azimuth, s.gravity_toolface), (None, None));
        assert!(s.magnetic_toolface.is_some() && !s.dip.is_nan());
    }
    // Field along the tool axis: MTF undefined.
    let s = Survey::from_vectors(Vec3::new(0.5, 0.0, 0.8), Vec3::new(0.0, 0.0, 1.0)).unwrap();
    assert_eq!(s.magnetic_toolface, None);
    let f = Survey::from_vectors(Vec3::new(0.0_f32, -0.5, 0.8), Vec3::new(0.0, 0.0, 0.0));
    assert_eq!(f, Err(SurveyError::NoField));
    assert_eq!(
        Survey::from_vectors(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0)),
        Err(SurveyError::NoGravity)
    );
    assert_eq!(
        Survey::from_vectors(Vec3::new(f64::NAN, 0.0, 1.0), Vec3::new(1.0, 0.0, 0.0)),
        Err(SurveyError::NonFiniteGravity)
    );
    assert_eq!(
        Survey::from_vectors(Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, f64::INFINITY, 0.0)),
        Err(SurveyError::NonFiniteField)
    );
    // Overflowing magnitudes are refused, not turned into NaN angles, and said to
    // be too large (they used to be reported as "zero").
    assert_eq!(
        Survey::from_vectors(Vec3::new(f32::MAX, f32::MAX, 0.0), Vec3::new(1.0, 0.0, 0.0)),
        Err(SurveyError::GravityOverflow)
    );
    assert_eq!(
        Survey::from_vectors(Vec3::new(0.0, 0.0, 1.0), Vec3::new(1e200, 0.0, 1e200)),
        Err(SurveyError::FieldOverflow)
    );
}

#[test]
fn true_and_grid_azimuth() {
    let o = Orientation {
        inclination: 30.0,
        azimuth: 3.0,
        toolface: 0.0,
    };
    let (g, b) = ideal_vectors(o, EarthField::DAGANG);
    let s = Survey::from_vectors(g, b).unwrap();
    // Dagang declination −6.46°: true azimuth wraps below zero.
    let t = s
        .azimuth_from(AzimuthReference::True { declination: -6.46 })
        .unwrap();
    assert!((t - 356.54).abs() < 1e-9, "{t}");
    let grid = s
        .azimuth_from(AzimuthReference::Grid {
            declination: -6.46,
            convergence: 1.5,
        })
        .unwrap();
    assert!((grid - 355.04).abs() < 1e-9, "{grid}");
}

#[test]
fn qc_against_the_industry_tolerances() {
    let o = Orientation {
        inclination: 45.0,
        azimuth: 120.0,
        toolface: 30.0,
    };
    let field = EarthField::DAGANG;
    let (g, b) = ideal_vectors(o, field);
    let reference = ReferenceField::new(1.0, Some(53_650.0), Some(57.16)).unwrap();
    let limits = QcLimits::industry();
    let ok = Qc::check(&Survey::from_vectors(g, b).unwrap(), &reference, &limits);
    assert!(ok.pass());
    // 3 mg too much gravity fails Gtotal only.
    let s = Survey::from_vectors(g * 1.003, b).unwrap();
    let q = Qc::check(&s, &reference, &limits);
    assert!(!q.g_total.pass && q.b_total.unwrap().pass && q.dip.unwrap().pass && !q.pass());
    assert!((q.g_total.deviation - 0.003).abs() < 1e-12);
    // A field 0.6° steeper fails dip; 400 nT more fails Btotal.
    let steeper = EarthField {
        dip: 57.76,
        ..field
    };
    let (_, b2) = ideal_vectors(o, steeper);
    let q = Qc::check(&Survey::from_vectors(g, b2).unwrap(), &reference, &limits);
    assert!(!q.dip.unwrap().pass && q.b_total.unwrap().pass);
    let q = Qc::check(
        &Survey::from_vectors(g, b * (54_050.0 / 53_650.0)).unwrap(),
        &reference,
        &limits,
    );
    assert!(!q.b_total.unwrap().pass && q.dip.unwrap().pass);
    // Unknown references are not checked.
    let q = Qc::check(
        &Survey::from_vectors(g, b * 2.0).unwrap(),
        &ReferenceField::new(1.0, None, None).unwrap(),
        &limits,
    );
    assert!(q.pass() && q.b_total.is_none());
}
