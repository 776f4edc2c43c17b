//! The scalar type the core is generic over: `f64` on the host (fitting, reports),
//! `f32` in the firmware (single-precision FPU).

use num_traits::{Float, FloatConst};

/// A floating-point scalar usable by every `mwd-core` computation.
///
/// `num_traits::Float` (backed by `libm` in `no_std`) provides the math; this trait
/// adds an infallible conversion from `f64` literals, so no code path needs an
/// `unwrap` that could panic in the firmware.
///
/// Sealed: implemented for `f32` and `f64` only. The tolerances and the f32 parity
/// bounds are argued for these two types, and a new method can be added without
/// breaking anyone.
pub trait Real: sealed::Sealed + Float + FloatConst + Default + core::fmt::Debug + 'static {
    /// Zero, usable in `const fn`s (state that firmware places in a `static`).
    const ZERO: Self;
    /// Converts an `f64` constant or parameter (rounding to nearest for `f32`).
    fn of(x: f64) -> Self;
    /// Widens to `f64` (exact for both implementations).
    fn to_f64_lossless(self) -> f64;
    /// Below this size relative to its vector a horizontal component is treated as
    /// zero (toolface and azimuth undefined): `sqrt(f32::EPSILON)` ≈ 3.45e-4, an
    /// inclination of 0.0198°, where an `f32` angle keeps half its significant
    /// digits. The same for `f64`, so a host that surveys the probe's readings
    /// (`mwd-calib survey`) calls the same orientations vertical as the probe does;
    /// with `f64`'s own `sqrt(epsilon)` the host gave a toolface down to 1e-6°,
    /// where sensor noise alone sets it.
    fn vanishing() -> Self;
    /// The four-quadrant arctangent of `self / x`, radians (as `atan2`): libm's for
    /// `f64`; for `f32` [`atan2_f32`], which the probe's surveys use (five per
    /// sample).
    fn arctan2(self, x: Self) -> Self {
        self.atan2(x)
    }
    /// The square root, on the FPU where the target has one: `num_traits`'
    /// `sqrt` is libm's, software even on a Cortex-M4F (about 150 instructions
    /// against one `vsqrt.f32`). Both are IEEE 754's correctly rounded square root,
    /// so the result is the same bits either way (and the host's).
    fn square_root(self) -> Self {
        self.sqrt()
    }
}

/// [`Real::vanishing`]: `sqrt(f32::EPSILON)` = 2^−11.5, rounded to `f32` (a
/// constant: `f64`'s square root is software on the probe's FPU).
const VANISHING: f32 = 3.452_669_8e-4;

mod sealed {
    /// Only this crate can implement [`super::Real`].
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    #[inline]
    fn arctan2(self, x: Self) -> Self {
        atan2_f32(self, x)
    }
    #[inline]
    fn vanishing() -> Self {
        VANISHING
    }
    #[inline]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn to_f64_lossless(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn square_root(self) -> Self {
        fpu::sqrt(self)
    }
}

/// `sqrt` for `f32`: `vsqrt.f32` on an ARM target with a hardware FPU (the
/// `eabihf` ABI has one), libm elsewhere.
mod fpu {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    #[inline]
    #[allow(unsafe_code)]
    pub fn sqrt(x: f32) -> f32 {
        let bits: u32;
        // SAFETY: the instructions touch two core registers (declared) and s0,
        // which they save and restore on the stack; no other memory. Through core
        // registers because Rust knows this target's single-precision FPU by no
        // target feature it can name, so it offers no `sreg` operands. A negative
        // or NaN input gives the default NaN, as libm's `sqrtf` does.
        unsafe {
            core::arch::asm!(
                "vpush {{s0}}",
                "vmov s0, {x}",
                "vsqrt.f32 s0, s0",
                "vmov {r}, s0",
                "vpop {{s0}}",
                x = in(reg) x.to_bits(),
                r = lateout(reg) bits,
                options(pure, nomem, preserves_flags)
            );
        }
        f32::from_bits(bits)
    }

    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    #[inline]
    pub fn sqrt(x: f32) -> f32 {
        libm::sqrtf(x)
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    #[inline]
    fn vanishing() -> Self {
        f64::from(VANISHING)
    }
    #[inline]
    fn of(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64_lossless(self) -> f64 {
        self
    }
}

/// `atan(t)/t = P(t²)` on `0 ≤ t ≤ 1`, degree 7 (a relative-error fit made by
/// `fixtures/atan_coefficients.py`, numpy): with `f32` arithmetic within 1.9e-7
/// rad (3.2 ulp) of `atan` there.
const ATAN: [f32; 8] = [
    0.999_999_94,
    -0.333_320_95,
    0.199_713_8,
    -0.140_294_4,
    0.099_428_11,
    -0.059_905_414,
    0.024_557_598,
    -0.004_780_584,
];

/// `atan2(y, x)` in `f32` for the probe: one division and a polynomial, about 30
/// instructions against libm's `atan2f`'s 70 on a Cortex-M4F; within 4e-7 rad
/// (2.3e-5°, two `f32` ulps near π) of the exact value (`f64`'s `atan2`), far
/// below any survey's resolution. The quadrants, signed zeros and the axes are libm's (±0, ±π/2,
/// ±π); a NaN or an infinity goes to libm.
pub fn atan2_f32(y: f32, x: f32) -> f32 {
    use core::f32::consts::{FRAC_PI_2, PI};
    if !(y.is_finite() && x.is_finite()) {
        return libm::atan2f(y, x);
    }
    let (ax, ay) = (x.abs(), y.abs());
    if ay == 0.0 {
        // On the x axis (and at the origin): ±0 or ±π, by the signs, as libm.
        let r = if x.is_sign_negative() { PI } else { 0.0 };
        return r.copysign(y);
    }
    let (t, swapped) = if ay <= ax {
        (ay / ax, false)
    } else {
        (ax / ay, true)
    };
    let u = t * t;
    let [c0, c1, c2, c3, c4, c5, c6, c7] = ATAN;
    let p = ((((((c7 * u + c6) * u + c5) * u + c4) * u + c3) * u + c2) * u + c1) * u + c0;
    let mut r = p * t;
    if swapped {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    r.copysign(y)
}

/// Wraps an angle in degrees into `[0, 360)`.
#[inline]
pub fn wrap_degrees<T: Real>(angle: T) -> T {
    let full = T::of(360.0);
    // Angles from atan2 are within one turn: skip the (software, slow on an FPU
    // without a remainder instruction) `%` for them. Same result: for
    // |angle| < 360, `angle % 360` is `angle` exactly.
    let mut r = if angle.abs() < full {
        angle
    } else {
        angle % full
    };
    if r < T::zero() {
        r = r + full;
    }
    // A tiny negative remainder plus 360 can round to exactly 360.
    if r >= full {
        r = T::zero();
    }
    r
}

/// Smallest signed difference `a − b` between two angles in degrees, in `[−180, 180)`.
#[inline]
pub fn angle_difference<T: Real>(a: T, b: T) -> T {
    let half = T::of(180.0);
    wrap_degrees(a - b + half) - half
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_covers_edges() {
        assert_eq!(wrap_degrees(360.0_f64), 0.0);
        assert_eq!(wrap_degrees(-90.0_f64), 270.0);
        assert_eq!(wrap_degrees(725.0_f64), 5.0);
        assert_eq!(wrap_degrees(-1e-20_f64), 0.0);
        assert_eq!(wrap_degrees(-1e-9_f32), 0.0);
    }

    /// The threshold is √ε of `f32` rounded to `f32`, and the same value in `f64`.
    #[test]
    fn vanishing_is_the_root_of_f32_epsilon_for_both_types() {
        let root = f64::from(f32::EPSILON).sqrt();
        assert_eq!(<f32 as Real>::vanishing(), root as f32);
        assert_eq!(<f64 as Real>::vanishing(), f64::from(root as f32));
        assert!((f64::from(VANISHING) - 2f64.powf(-11.5)).abs() < 1e-10);
    }

    /// Against `f64`'s `atan2` (exact to far below an `f32` ulp) over every
    /// quadrant, near the axes and the diagonal, tiny and huge ratios: within
    /// 4e-7 rad (the polynomial's 1.9e-7 and the rounding of π − r); the axes,
    /// signed zeros and non-finite inputs as libm's.
    #[test]
    fn atan2_f32_is_within_4e_7_rad() {
        let mut worst: f64 = 0.0;
        let mut check = |y: f32, x: f32| {
            let got = f64::from(atan2_f32(y, x));
            let exact = f64::from(y).atan2(f64::from(x));
            worst = worst.max((got - exact).abs());
        };
        for i in 0..20_000 {
            let a = f64::from(i) / 20_000.0 * core::f64::consts::TAU - core::f64::consts::PI;
            for r in [1e-30_f64, 1e-3, 1.0, 53_650.0, 1e30] {
                check((r * a.sin()) as f32, (r * a.cos()) as f32);
            }
        }
        for (y, x) in [
            (1e-20, 1.0),
            (1.0, 1e-20),
            (1.0, 1.0),
            (-1.0, -1.0),
            (3.0, -1e-7),
        ] {
            check(y, x);
            check(-y, x);
            check(y, -x);
        }
        assert!(worst <= 4e-7, "{worst}");
        for (y, x) in [
            (0.0_f32, 1.0_f32),
            (-0.0, 1.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (1.0, -0.0),
            (f32::INFINITY, 1.0),
            (1.0, f32::NEG_INFINITY),
        ] {
            let (got, libm) = (atan2_f32(y, x), libm::atan2f(y, x));
            assert_eq!(got.to_bits(), libm.to_bits(), "atan2({y}, {x})");
        }
        assert!(atan2_f32(f32::NAN, 1.0).is_nan() && atan2_f32(1.0, f32::NAN).is_nan());
    }

    #[test]
    fn difference_is_shortest_way_round() {
        assert!((angle_difference(359.0_f64, 1.0) - -2.0).abs() < 1e-12);
        assert!((angle_difference(1.0_f64, 359.0) - 2.0).abs() < 1e-12);
        assert!((angle_difference(90.0_f64, 45.0) - 45.0).abs() < 1e-12);
    }
}
