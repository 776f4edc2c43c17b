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

    #[test]
    fn difference_is_shortest_way_round() {
        assert!((angle_difference(359.0_f64, 1.0) - -2.0).abs() < 1e-12);
        assert!((angle_difference(1.0_f64, 359.0) - 2.0).abs() < 1e-12);
        assert!((angle_difference(90.0_f64, 45.0) - 45.0).abs() < 1e-12);
    }
}
