//! Recovery of injected errors: random sensor-error truths within realistic bounds,
//! a simulated 24-position stand run with realistic noise, the fit, and the fitted
//! correction against the truth at random orientations (Monte Carlo, fixed seeds).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_calib::fit::{fit, FitOptions};
use mwd_calib::read::stand::{self, FieldOverrides};
use mwd_calib::sim::stand_run::{named_design, simulate, to_stand_csv, Noise};
use mwd_calib::sim::truth::{Truth, TruthField};
use mwd_core::{
    ideal_vectors, AxisPolynomial, EarthField, Misalignment, NonOrthogonality, Orientation,
    ProbeCorrection, TriadModel, Vec3,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn triad(rng: &mut ChaCha8Rng, unit: f64, bias: f64, nonlinear: bool) -> TriadModel<f64> {
    let mut axis = || {
        let c1 = unit * rng.random_range(0.95..1.05);
        let (c2, c3) = if nonlinear {
            (
                c1 * rng.random_range(-3e-4..3e-4),
                c1 * rng.random_range(-3e-4..3e-4),
            )
        } else {
            (0.0, 0.0)
        };
        AxisPolynomial {
            full_scale: unit,
            coefficients: [rng.random_range(-bias..bias), c1, c2, c3],
        }
    };
    let axes = [axis(), axis(), axis()];
    let mut w = || rng.random_range(-0.01..0.01);
    let non_orthogonality = NonOrthogonality {
        w_xy: w(),
        w_xz: w(),
        w_yz: w(),
    };
    let mut a = || rng.random_range(-1.0..1.0);
    TriadModel {
        axes,
        non_orthogonality,
        misalignment: Misalignment {
            alpha: a(),
            beta: a(),
            gamma: a(),
        },
    }
}

fn angle_deg(a: Vec3<f64>, b: Vec3<f64>) -> f64 {
    let c = a.dot(b) / (a.norm() * b.norm());
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Worst direction error (degrees) and relative magnitude error of the fitted
/// correction over random orientations, for both triads.
fn recovery(seed: u64, order: usize, nonlinear: bool) -> [f64; 4] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let field = TruthField {
        gravity: 1.0,
        b_total_nt: 53_650.0,
        dip_deg: 57.16,
        declination_deg: None,
    };
    let truth = Truth {
        probe_id: Some(format!("MC-{seed}")),
        field,
        accelerometer: triad(&mut rng, 1.0, 0.03, nonlinear),
        magnetometer: triad(&mut rng, 60_000.0, 800.0, nonlinear),
    };
    let noise = Noise {
        accel_g: 1e-4,
        mag_nt: 20.0,
        dial_deg: 0.02,
    };
    let sim = simulate(
        &truth,
        &named_design("standard-24").unwrap(),
        noise,
        10,
        seed,
    )
    .unwrap();
    let csv = to_stand_csv(&truth, &sim, &[]);
    let table = mwd_calib::read::csv::Table::parse(
        std::path::Path::new("mc.csv"),
        csv.as_bytes(),
        &stand::STAND_COLUMNS,
    )
    .unwrap();
    let data = stand::parse(&table, FieldOverrides::default()).unwrap();
    let fitted = fit(
        &data.positions,
        &data.field,
        &FitOptions {
            order,
            ..FitOptions::default()
        },
    )
    .unwrap();
    let sensor = ProbeCorrection::new(&truth.model());
    let correction = ProbeCorrection::new(&fitted.model());
    let earth = EarthField {
        gravity: 1.0,
        b_total: 53_650.0,
        dip: 57.16,
    };
    let mut worst = [0.0_f64; 4];
    for _ in 0..300 {
        let o = Orientation {
            inclination: rng.random_range(0.0..180.0),
            azimuth: rng.random_range(0.0..360.0),
            toolface: rng.random_range(0.0..360.0),
        };
        let (g, b) = ideal_vectors(o, earth);
        let (gr, br) = sensor.sense(g, b).unwrap();
        let (gc, bc) = correction.correct(gr, br);
        let e = [
            angle_deg(gc, g),
            (gc.norm() - 1.0).abs(),
            angle_deg(bc, b),
            (bc.norm() / 53_650.0 - 1.0).abs(),
        ];
        for (w, e) in worst.iter_mut().zip(e) {
            *w = w.max(e);
        }
    }
    worst
}

/// Bounds from the noise, for 24 positions of 10 samples.
///
/// Directions: dial errors of σ_d = 0.02° per angle leave the fitted axes uncertain
/// by about σ_d·√(6/24) ≈ 0.01°; the bound is six times that.
const DIRECTION_BOUND_DEG: f64 = 0.06;

/// Magnitudes: a position mean has noise σ/√10 per axis; `p` parameters fitted to 24
/// positions are each uncertain by about √(p/24) of that, and a magnitude depends
/// on six of them (biases, scales): four standard deviations of that sum, relative
/// to the magnitude (σ = 0.1 mg of 1 g, 20 nT of 53 650 nT).
fn magnitude_bound(sigma: f64, magnitude: f64, parameters: f64) -> f64 {
    4.0 * 6.0_f64.sqrt() * (parameters / 24.0).sqrt() * sigma / 10.0_f64.sqrt() / magnitude
}

fn check(w: [f64; 4], order: usize, what: &str) {
    let p = (3 * (order + 1) + 6) as f64;
    let (gb, bb) = (
        magnitude_bound(1e-4, 1.0, p),
        magnitude_bound(20.0, 53_650.0, p),
    );
    eprintln!(
        "{what}: G {:.4}° {:.1e} (bound {gb:.1e}), B {:.4}° {:.1e} (bound {bb:.1e})",
        w[0], w[1], w[2], w[3]
    );
    assert!(
        w[0] <= DIRECTION_BOUND_DEG && w[2] <= DIRECTION_BOUND_DEG,
        "{what}: {w:?}"
    );
    assert!(w[1] <= gb && w[3] <= bb, "{what}: {w:?}");
}

#[test]
fn injected_errors_are_recovered_linear_truths_order_1() {
    for seed in 1..=6 {
        check(
            recovery(seed, 1, false),
            1,
            &format!("seed {seed}, order 1"),
        );
    }
}

#[test]
fn injected_errors_are_recovered_nonlinear_truths_order_3() {
    for seed in 101..=106 {
        check(recovery(seed, 3, true), 3, &format!("seed {seed}, order 3"));
    }
}
