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

/// `Σ x·e^{−iωt}` amplitude of `x` at `f` Hz (a whole number of cycles): a
/// sinusoid of amplitude `a` gives `a`.
fn amplitude_at(x: &[f64], f: f64, fs: f64) -> f64 {
    let (mut re, mut im) = (0.0, 0.0);
    for (n, v) in x.iter().enumerate() {
        let w = 2.0 * std::f64::consts::PI * f * n as f64 / fs;
        re += v * w.cos();
        im -= v * w.sin();
    }
    2.0 * (re * re + im * im).sqrt() / x.len() as f64
}

/// The disturbances have the sizes asked for (a tone's amplitude by its Fourier
/// coefficient, a random band's RMS and its band by the spectrum), and the
/// sensor noise is the same sequence with and without them.
#[test]
fn vibration_and_pulsation_have_the_sizes_asked_for() {
    use mwd_probe::sim::{Disturbance, RandomBand, Tone};
    let fs = 1000.0;
    let read = |d: Disturbance, noise: f64| {
        let mut fe =
            SimulatedFrontEnd::new(&ProbeModel::identity(), EarthField::DAGANG, noise, noise, 1)
                .unwrap();
        fe.set_acquisition(fs, d).unwrap();
        (0..10_000)
            .map(|_| {
                let s = fe.read_sample().unwrap();
                (
                    f64::from(s.accelerometer[0]) / COUNTS_PER_G,
                    f64::from(s.magnetometer[1]) / mwd_probe::sim::COUNTS_PER_NT,
                )
            })
            .unzip::<_, _, Vec<f64>, Vec<f64>>()
    };
    let mut d = Disturbance::none();
    d.accelerometer
        .tones
        .push(Tone {
            frequency_hz: 37.0,
            amplitude: 0.2,
        })
        .unwrap();
    d.magnetometer.random = Some(RandomBand {
        low_hz: 20.0,
        high_hz: 80.0,
        rms: 300.0,
    });
    let (g, b) = read(d.clone(), 0.0);
    let a37 = amplitude_at(&g, 37.0, fs);
    assert!((a37 - 0.2).abs() < 1e-5, "{a37}");
    assert!(amplitude_at(&g, 113.0, fs) < 1e-5);
    let mean = b.iter().sum::<f64>() / b.len() as f64;
    let rms = (b.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / b.len() as f64).sqrt();
    assert!((rms - 300.0).abs() < 30.0, "{rms}");
    // Nothing outside the band (10 s: bins every 0.1 Hz; a component between
    // bins leaks, but far from the band the leak is small).
    for f in [2.0, 5.0, 10.0, 110.0, 200.0] {
        assert!(amplitude_at(&b, f, fs) < 3.0, "{f} Hz");
    }
    // Same noise: the difference between a noisy run with and without the
    // disturbance is the disturbance itself (to a count's rounding).
    let (gn, _) = read(d, 1e-3);
    let (gq, _) = read(Disturbance::none(), 1e-3);
    let worst = g
        .iter()
        .zip(gn.iter().zip(&gq))
        .map(|(v, (n, q))| ((n - q) - (v - 0.0)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 3.0 / COUNTS_PER_G, "{worst}");
}

/// Without a disturbance the noise enters through the reading's Jacobian: for a
/// nonlinear, misaligned truth every count equals exact sensing of the noisy
/// vectors (the same noise drawn again) to within one count.
#[test]
fn quiet_conversions_equal_exact_sensing_to_a_count() {
    use mwd_core::{ideal_vectors, Orientation, ProbeCorrection, Vec3};
    use mwd_probe::sim::{Noise, COUNTS_PER_NT};
    let mut m = ProbeModel::<f64>::identity();
    m.accelerometer.axes[0].coefficients = [0.02, 1.0078, 2.0e-4, -3.0e-4];
    m.accelerometer.axes[2].coefficients = [-0.006, 1.0235, 1.0e-4, -2.0e-4];
    m.accelerometer.non_orthogonality.w_xy = -0.05;
    m.accelerometer.misalignment.gamma = 2.7;
    for a in &mut m.magnetometer.axes {
        a.full_scale = 60_000.0;
        a.coefficients = [-400.0, 65_000.0, 19.0, -26.0];
    }
    m.magnetometer.misalignment.beta = -3.3;
    let o = Orientation {
        inclination: 63.0,
        azimuth: 141.0,
        toolface: 222.0,
    };
    let (sigma_g, sigma_b) = (1e-3, 200.0);
    let mut fe = SimulatedFrontEnd::new(&m, EarthField::DAGANG, sigma_g, sigma_b, 9).unwrap();
    fe.orientation = o;
    let truth = ProbeCorrection::new(&m);
    let mut noise = Noise::new(9);
    let (g, b) = ideal_vectors(o, EarthField::DAGANG);
    let mut worst = 0.0_f64;
    for _ in 0..2000 {
        let s = fe.read_sample().unwrap();
        let mut n = |k: f64| k * noise.gaussian();
        let ng = Vec3::new(n(sigma_g), n(sigma_g), n(sigma_g));
        let nb = Vec3::new(n(sigma_b), n(sigma_b), n(sigma_b));
        let (rg, rb) = truth.sense(g + ng, b + nb).unwrap();
        for (c, v) in s.accelerometer.iter().zip([rg.x, rg.y, rg.z]) {
            worst = worst.max((f64::from(*c) - v * COUNTS_PER_G).abs());
        }
        for (c, v) in s.magnetometer.iter().zip([rb.x, rb.y, rb.z]) {
            worst = worst.max((f64::from(*c) - v * COUNTS_PER_NT).abs());
        }
    }
    // Rounding to counts is half of it; ten times the noise of the probe's
    // defaults still leaves the linear term's error far below a count.
    assert!(worst <= 1.0, "{worst} counts");
}
