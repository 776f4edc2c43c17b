//! Three-component vectors and 3×3 matrices: all a triad needs, without pulling a
//! general linear-algebra crate into the firmware image.

use crate::Real;
use core::ops::{Add, Mul, Neg, Sub};

/// A tool-frame vector: `x`, `y` the cross axes, `z` along the tool axis, downhole.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Vec3<T> {
    /// Cross axis x.
    pub x: T,
    /// Cross axis y.
    pub y: T,
    /// Tool axis, pointing downhole.
    pub z: T,
}

impl<T: Real> Vec3<T> {
    /// Builds a vector from its components.
    #[inline]
    pub const fn new(x: T, y: T, z: T) -> Self {
        Self { x, y, z }
    }
    /// Components as an array `[x, y, z]`.
    #[inline]
    pub fn to_array(self) -> [T; 3] {
        [self.x, self.y, self.z]
    }
    /// Builds a vector from `[x, y, z]`.
    #[inline]
    pub fn from_array(a: [T; 3]) -> Self {
        let [x, y, z] = a;
        Self { x, y, z }
    }
    /// Scalar product.
    #[inline]
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Vector product.
    #[inline]
    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Euclidean length.
    #[inline]
    pub fn norm(self) -> T {
        self.dot(self).square_root()
    }
    /// Length of the cross-axis (x, y) part.
    ///
    /// `√(x² + y²)` rather than `hypot`: libm's `hypotf` works in double precision,
    /// which a single-precision FPU emulates in software (hundreds of instructions);
    /// sensor values are nowhere near where the squares could overflow, and a
    /// non-finite result is caught where the magnitudes are checked.
    #[inline]
    pub fn cross_axial(self) -> T {
        (self.x * self.x + self.y * self.y).square_root()
    }
    /// True when every component is finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    /// Converts the scalar type.
    #[inline]
    pub fn cast<U: Real>(self) -> Vec3<U> {
        Vec3::new(
            U::of(self.x.to_f64_lossless()),
            U::of(self.y.to_f64_lossless()),
            U::of(self.z.to_f64_lossless()),
        )
    }
}

impl<T: Real> Add for Vec3<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<T: Real> Sub for Vec3<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<T: Real> Neg for Vec3<T> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}

impl<T: Real> Mul<T> for Vec3<T> {
    type Output = Self;
    #[inline]
    fn mul(self, s: T) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
}

/// A 3×3 matrix, row-major.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mat3<T> {
    /// Rows.
    pub rows: [Vec3<T>; 3],
}

impl<T: Real> Mat3<T> {
    /// The identity.
    pub fn identity() -> Self {
        let (o, z) = (T::one(), T::zero());
        Self::from_rows([[o, z, z], [z, o, z], [z, z, o]])
    }
    /// Builds a matrix from row arrays.
    pub fn from_rows(r: [[T; 3]; 3]) -> Self {
        let [a, b, c] = r;
        Self {
            rows: [
                Vec3::from_array(a),
                Vec3::from_array(b),
                Vec3::from_array(c),
            ],
        }
    }
    /// Row arrays.
    pub fn to_rows(self) -> [[T; 3]; 3] {
        let [a, b, c] = self.rows;
        [a.to_array(), b.to_array(), c.to_array()]
    }
    /// Matrix–vector product.
    #[inline]
    pub fn apply(&self, v: Vec3<T>) -> Vec3<T> {
        let [a, b, c] = self.rows;
        Vec3::new(a.dot(v), b.dot(v), c.dot(v))
    }
    /// Transpose.
    pub fn transpose(&self) -> Self {
        let [a, b, c] = self.rows;
        Self::from_rows([[a.x, b.x, c.x], [a.y, b.y, c.y], [a.z, b.z, c.z]])
    }
    /// Matrix product `self · o`.
    pub fn mul(&self, o: &Self) -> Self {
        let t = o.transpose();
        let [a, b, c] = self.rows;
        let [p, q, r] = t.rows;
        Self::from_rows([
            [a.dot(p), a.dot(q), a.dot(r)],
            [b.dot(p), b.dot(q), b.dot(r)],
            [c.dot(p), c.dot(q), c.dot(r)],
        ])
    }
}
