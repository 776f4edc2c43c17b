//! The sensor model: correction inverts sensing, the matrices are what the paper's
//! equations say, and the linearization is checked for usability.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::{
    AxisPolynomial, Mat3, Misalignment, ModelField, NonOrthogonality, ProbeCorrection, ProbeModel,
    TriadCorrection, TriadModel, Vec3,
};
use proptest::prelude::*;

/// A realistic triad error: bias and scale of a few percent, non-orthogonality and
/// misalignment up to half a degree, nonlinearity up to 1 % of full scale.
fn triad(unit: f64, full_scale: f64) -> impl Strategy<Value = TriadModel<f64>> {
    let axis = (
        -0.05..0.05_f64,
        0.95..1.05_f64,
        -0.01..0.01_f64,
        -0.01..0.01_f64,
    )
        .prop_map(move |(b, s, c2, c3)| AxisPolynomial {
            full_scale,
            coefficients: [b * unit, s * unit, c2 * unit, c3 * unit],
        });
    let w = -0.009..0.009_f64;
    let ang = -0.5..0.5_f64;
    (
        [axis.clone(), axis.clone(), axis],
        (w.clone(), w.clone(), w),
        (ang.clone(), ang.clone(), ang),
    )
        .prop_map(
            |(axes, (w_xy, w_xz, w_yz), (alpha, beta, gamma))| TriadModel {
                axes,
                non_orthogonality: NonOrthogonality { w_xy, w_xz, w_yz },
                misalignment: Misalignment { alpha, beta, gamma },
            },
        )
}

fn unit_vector() -> impl Strategy<Value = Vec3<f64>> {
    (0.0..180.0_f64, 0.0..360.0_f64).prop_map(|(t, p)| {
        let (st, ct) = t.to_radians().sin_cos();
        let (sp, cp) = p.to_radians().sin_cos();
        Vec3::new(st * cp, st * sp, ct)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// `correct(sense(v)) == v` to 1e-12 relative, for both triads of a probe.
    #[test]
    fn correction_inverts_sensing(
        acc in triad(1.0, 8_388_608.0),
        mag in triad(60_000.0, 8_388_608.0),
        gdir in unit_vector(),
        bdir in unit_vector(),
    ) {
        let probe = ProbeCorrection::new(&ProbeModel { accelerometer: acc, magnetometer: mag });
        let (g, b) = (gdir, bdir * 53_650.0);
        let (g_raw, b_raw) = probe.sense(g, b).unwrap();
        let (g2, b2) = probe.correct(g_raw, b_raw);
        prop_assert!((g2 - g).norm() <= 1e-12 * g.norm(), "G {g:?} → {g2:?}");
        prop_assert!((b2 - b).norm() <= 1e-12 * b.norm(), "B {b:?} → {b2:?}");
    }
}

fn close(a: &Mat3<f64>, b: &Mat3<f64>, tol: f64) -> bool {
    a.to_rows()
        .iter()
        .flatten()
        .zip(b.to_rows().iter().flatten())
        .all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn non_orthogonality_is_equation_1() {
    let n = NonOrthogonality {
        w_xy: 0.01,
        w_xz: 0.02,
        w_yz: 0.03,
    };
    let expected = Mat3::from_rows([[1.0, 0.0, 0.0], [-0.01, 1.0, 0.0], [0.02, -0.03, 1.0]]);
    assert_eq!(n.matrix(), expected);
    assert!(close(
        &n.matrix().mul(&n.inverse_matrix()),
        &Mat3::identity(),
        1e-15
    ));
}

#[test]
fn misalignment_is_a_rotation_matching_the_corrected_equation_5() {
    let m = Misalignment {
        alpha: 0.2,
        beta: -0.3,
        gamma: 0.4,
    };
    let r = m.rotation();
    assert!(close(&r.mul(&r.transpose()), &Mat3::identity(), 1e-15));
    // First order: I + [[0,−α,β],[α,0,−γ],[−β,γ,0]] (the paper's eq. 5 with the
    // (2,3) misprint corrected); the second-order remainder is ~ (0.4°)² ≈ 5e-5.
    let (a, b, g) = (
        0.2_f64.to_radians(),
        -0.3_f64.to_radians(),
        0.4_f64.to_radians(),
    );
    let skew = Mat3::from_rows([[1.0, -a, b], [a, 1.0, -g], [-b, g, 1.0]]);
    assert!(close(&r, &skew, 5e-5));
    assert!(!close(&r, &skew, 1e-6), "second-order terms are present");
    // Each angle alone is the textbook rotation about its axis.
    let rz = Misalignment {
        alpha: 90.0,
        beta: 0.0,
        gamma: 0.0,
    }
    .rotation();
    let v = rz.apply(Vec3::new(1.0, 0.0, 0.0));
    assert!(
        (v - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-15,
        "Rz(90°)·x = y"
    );
    let rx = Misalignment {
        alpha: 0.0,
        beta: 0.0,
        gamma: 90.0,
    }
    .rotation();
    let v = rx.apply(Vec3::new(0.0, 1.0, 0.0));
    assert!(
        (v - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-15,
        "Rx(90°)·y = z"
    );
}

#[test]
fn linearization_evaluates_on_the_normalized_input() {
    let p = AxisPolynomial::<f64> {
        full_scale: 1000.0,
        coefficients: [0.1, 2.0, 0.3, -0.4],
    };
    // r = 0.5: 0.1 + 1.0 + 0.075 − 0.05
    assert!((p.linearize(500.0) - 1.125).abs() < 1e-15);
    assert_eq!(p.order(), 3);
    assert_eq!(AxisPolynomial::linear(1.0, 0.0, 1.0).order(), 1);
    let raw = p.raw_for(1.125).unwrap();
    assert!((raw - 500.0).abs() < 1e-9);
}

#[test]
fn unusable_models_are_named() {
    let mut t = TriadModel::<f64>::identity();
    assert_eq!(t.invalid_field(), None);
    t.axes[1].full_scale = 0.0;
    assert_eq!(
        t.invalid_field(),
        Some(ModelField::FullScale(mwd_core::Axis::Y))
    );
    let mut t = TriadModel::<f64>::identity();
    t.axes[2].coefficients[3] = f64::NAN;
    assert_eq!(
        t.invalid_field(),
        Some(ModelField::Coefficient(mwd_core::Axis::Z, 3))
    );
    // Slope 1 − 3r² turns negative inside ±1: not monotonic, cannot be inverted.
    let mut t = TriadModel::<f64>::identity();
    t.axes[0].coefficients = [0.0, 1.0, 0.0, -1.0];
    assert_eq!(
        t.invalid_field(),
        Some(ModelField::Monotonicity(mwd_core::Axis::X))
    );
    // Monotonic with a vertex inside the range but a positive minimum slope.
    t.axes[0].coefficients = [0.0, 1.0, 0.0, -0.3];
    assert_eq!(t.invalid_field(), None);
    let mut t = TriadModel::<f64>::identity();
    t.misalignment.beta = f64::INFINITY;
    assert_eq!(t.invalid_field(), Some(ModelField::Misalignment("beta")));
}

#[test]
fn identity_correction_passes_readings_through() {
    let c = TriadCorrection::new(&TriadModel::<f32>::identity());
    let v = Vec3::new(0.25_f32, -0.5, 0.75);
    assert_eq!(c.correct(v), v);
    assert_eq!(c.sense(v), Some(v));
}
