//! The forward survey model: the ideal gravity and field a perfect probe reads at a
//! given orientation. It is the truth for simulation and tests (DESIGN.md).

use crate::{Real, Vec3};

/// A probe orientation, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orientation<T> {
    /// Inclination `I`.
    pub inclination: T,
    /// Magnetic azimuth `A`.
    pub azimuth: T,
    /// High-side (gravity) toolface `τ`.
    pub toolface: T,
}

/// The local Earth field, as a probe at rest sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarthField<T> {
    /// Gravity magnitude, in the unit the gravity vector is wanted in (1 for g).
    pub gravity: T,
    /// Total magnetic field, in the unit the field vector is wanted in (nT).
    pub b_total: T,
    /// Dip of the field, degrees, positive down.
    pub dip: T,
}

impl EarthField<f64> {
    /// Dagang oilfield (WMM2010, 2010.5): 53 650 nT, dip 57.16°, gravity 1 g.
    pub const DAGANG: Self = Self {
        gravity: 1.0,
        b_total: 53_650.0,
        dip: 57.16,
    };
}

/// Ideal `(G, B)` in the tool frame for orientation `o` in field `f`.
pub fn ideal_vectors<T: Real>(o: Orientation<T>, f: EarthField<T>) -> (Vec3<T>, Vec3<T>) {
    let (si, ci) = o.inclination.to_radians().sin_cos();
    let (sa, ca) = o.azimuth.to_radians().sin_cos();
    let (st, ct) = o.toolface.to_radians().sin_cos();
    let (sd, cd) = f.dip.to_radians().sin_cos();
    let g = Vec3::new(-f.gravity * si * st, -f.gravity * si * ct, f.gravity * ci);
    let b = Vec3::new(
        f.b_total * (cd * (ci * ca * st + sa * ct) - sd * si * st),
        f.b_total * (cd * (ci * ca * ct - sa * st) - sd * si * ct),
        f.b_total * (cd * si * ca + sd * ci),
    );
    (g, b)
}
