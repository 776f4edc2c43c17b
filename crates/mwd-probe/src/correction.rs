//! The correction of a temperature model at the probe's temperature, built fast
//! enough to re-evaluate on the probe: the misalignment angles' sines and cosines
//! by their series instead of libm's `sincosf`, which on a Cortex-M4F computes in
//! software `f64` (about 1 200 instructions a call; six per re-evaluation made it
//! cost 15 000 instructions). A host that reproduces the probe's surveys uses
//! [`correction`] too.

use mwd_core::{Misalignment, ProbeCorrection, ProbeModel, TriadCorrection, TriadModel};

/// Largest angle the series serve directly, radians (20°; a blob's misalignment is
/// at most 10°): beyond it the angle is halved until it is within, and doubled
/// back.
pub const SERIES_LIMIT_RAD: f32 = 0.35;

/// `(sin x, cos x)` for `|x| ≤` [`SERIES_LIMIT_RAD`] by their Taylor series to
/// x⁷ and x⁸ (truncation below 3e-10 there, under half an `f32` ulp of either
/// value). A larger angle (never one of a verified blob) is halved until it is
/// within the limit and doubled back, an ulp or so lost per doubling; libm's
/// `sincosf` is not linked at all (3 KB of the probe's flash). NaN and infinities
/// give NaN.
pub fn sin_cos(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    let (mut y, mut halvings) = (x, 0u32);
    while y.abs() > SERIES_LIMIT_RAD {
        y *= 0.5;
        halvings += 1;
    }
    let y2 = y * y;
    let mut sin = y * (1.0 - y2 / 6.0 * (1.0 - y2 / 20.0 * (1.0 - y2 / 42.0)));
    let mut cos = 1.0 - y2 / 2.0 * (1.0 - y2 / 12.0 * (1.0 - y2 / 30.0 * (1.0 - y2 / 56.0)));
    for _ in 0..halvings {
        (sin, cos) = (2.0 * sin * cos, (cos - sin) * (cos + sin));
    }
    (sin, cos)
}

fn triad(model: &TriadModel<f32>) -> TriadCorrection<f32> {
    let m: &Misalignment<f32> = &model.misalignment;
    let r = Misalignment::rotation_from([
        sin_cos(m.alpha.to_radians()),
        sin_cos(m.beta.to_radians()),
        sin_cos(m.gamma.to_radians()),
    ]);
    TriadCorrection::with_rotation(model, r)
}

/// The probe's correction for `model`: [`ProbeCorrection::new`] with the
/// misalignment's sines and cosines from [`sin_cos`] (equal to it within `f32`
/// rounding).
pub fn correction(model: &ProbeModel<f32>) -> ProbeCorrection<f32> {
    ProbeCorrection {
        accelerometer: triad(&model.accelerometer),
        magnetometer: triad(&model.magnetometer),
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    /// Against `f64`'s sine and cosine (correctly rounded to well below an `f32`
    /// ulp): within one `f32` ulp of the true value over the whole series range,
    /// and libm's `sincosf` beyond it.
    #[test]
    fn the_series_are_within_an_ulp() {
        let mut worst: f64 = 0.0;
        for i in -3500..=3500 {
            let x = i as f32 * 1e-4;
            let (s, c) = sin_cos(x);
            let (ts, tc) = (f64::from(x)).sin_cos();
            let ulp = |v: f64| f64::from(f32::EPSILON) * v.abs().max(f64::from(f32::MIN_POSITIVE));
            let es = (f64::from(s) - ts).abs() / ulp(ts);
            let ec = (f64::from(c) - tc).abs() / ulp(tc);
            worst = worst.max(es).max(ec);
        }
        assert!(worst <= 1.0, "{worst} ulp");
        // Beyond the series: within 32 ulps of f64's up to a turn (error grows about
        // twofold per doubling; five at most here),
        // against absolute error since cos crosses zero.
        for i in -6300..=6300 {
            let x = i as f32 * 1e-3;
            let (s, c) = sin_cos(x);
            let (ts, tc) = f64::from(x).sin_cos();
            let e = (f64::from(s) - ts).abs().max((f64::from(c) - tc).abs());
            assert!(e <= 32.0 * f64::from(f32::EPSILON), "{x}: {e}");
        }
        assert!(sin_cos(f32::NAN).0.is_nan() && sin_cos(f32::INFINITY).1.is_nan());
    }

    /// The correction equals `ProbeCorrection::new`'s within `f32` rounding, for
    /// angles up to the blob's ±10°.
    #[test]
    fn the_correction_is_the_plain_one() {
        let mut m = ProbeModel::<f32>::identity();
        m.accelerometer.misalignment = Misalignment {
            alpha: -0.64,
            beta: 9.9,
            gamma: 2.73,
        };
        m.magnetometer.misalignment = Misalignment {
            alpha: -10.0,
            beta: -3.35,
            gamma: 0.001,
        };
        m.accelerometer.non_orthogonality.w_xy = -0.05;
        let (fast, plain) = (correction(&m), ProbeCorrection::new(&m));
        for (f, p) in [
            (fast.accelerometer.matrix(), plain.accelerometer.matrix()),
            (fast.magnetometer.matrix(), plain.magnetometer.matrix()),
        ] {
            for (a, b) in f
                .to_rows()
                .iter()
                .flatten()
                .zip(p.to_rows().iter().flatten())
            {
                assert!((a - b).abs() <= 4.0 * f32::EPSILON, "{a} vs {b}");
            }
        }
    }
}
