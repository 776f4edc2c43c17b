//! The sensor model of one triad and of a probe (DESIGN.md "Sensor model"):
//! per-axis linearization, non-orthogonality (paper eq. 1), misalignment (eq. 5).
//!
//! The parameter types ([`AxisPolynomial`], [`NonOrthogonality`], [`Misalignment`],
//! [`TriadModel`], [`ProbeModel`]) are plain data: they are what the fit produces and
//! the blob stores. [`TriadCorrection`] and [`ProbeCorrection`] are built from them
//! once, with the matrices precomputed, and are what runs per sample.

use crate::{Mat3, Real, Vec3};

/// Linearization of one axis: `u = c0 + c1·r + c2·r² + c3·r³` with `r = raw / full_scale`.
///
/// Normalizing by a nominal full scale keeps `r` about ±1, so the cubic term stays
/// meaningful in `f32` even for 24-bit counts.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct AxisPolynomial<T> {
    /// Nominal full scale of the raw output (counts, or volts), > 0.
    pub full_scale: T,
    /// `[c0, c1, c2, c3]`: bias, scale and nonlinearity in output units (g, nT).
    pub coefficients: [T; 4],
}

impl<T: Real> AxisPolynomial<T> {
    /// A linear axis: `u = bias + scale · raw / full_scale`.
    pub fn linear(full_scale: T, bias: T, scale: T) -> Self {
        Self {
            full_scale,
            coefficients: [bias, scale, T::zero(), T::zero()],
        }
    }

    /// The identity (raw already in output units).
    pub fn identity() -> Self {
        Self::linear(T::one(), T::zero(), T::one())
    }

    /// The polynomial order: the highest non-zero term, at least 1.
    pub fn order(&self) -> usize {
        let [_, _, c2, c3] = self.coefficients;
        if c3 != T::zero() {
            3
        } else if c2 != T::zero() {
            2
        } else {
            1
        }
    }

    /// Corrected output for raw reading `raw`.
    #[inline]
    pub fn linearize(&self, raw: T) -> T {
        let r = raw / self.full_scale;
        let [c0, c1, c2, c3] = self.coefficients;
        c0 + r * (c1 + r * (c2 + r * c3))
    }

    fn slope_normalized(&self, r: T) -> T {
        let [_, c1, c2, c3] = self.coefficients;
        c1 + r * (T::of(2.0) * c2 + r * T::of(3.0) * c3)
    }

    /// True when the polynomial is strictly monotonic for `|r| ≤ 1`, so that
    /// [`Self::raw_for`] has exactly one answer in the sensor's range.
    pub fn is_monotonic(&self) -> bool {
        let [_, c1, c2, c3] = self.coefficients;
        let sign = c1.signum();
        if c1 == T::zero() {
            return false;
        }
        let positive = |r: T| self.slope_normalized(r) * sign > T::zero();
        let mut ok = positive(-T::one()) && positive(T::one()) && positive(T::zero());
        if c3 != T::zero() {
            // The slope is a parabola in r; its extremum is at r = −c2 / (3·c3).
            let vertex = -c2 / (T::of(3.0) * c3);
            if vertex.abs() <= T::one() {
                ok = ok && positive(vertex);
            }
        }
        ok
    }

    /// The raw reading that linearizes to `u` (the sensor's forward model), found by
    /// Newton's method from the linear estimate. `None` if it does not converge.
    pub fn raw_for(&self, u: T) -> Option<T> {
        let [c0, c1, _, _] = self.coefficients;
        if c1 == T::zero() || !u.is_finite() {
            return None;
        }
        let mut r = (u - c0) / c1;
        for _ in 0..64 {
            let f = self.linearize(r * self.full_scale) - u;
            let d = self.slope_normalized(r);
            if d == T::zero() || !d.is_finite() {
                return None;
            }
            let step = f / d;
            r = r - step;
            if step.abs() <= T::epsilon() * (T::one() + r.abs()) {
                // One more step polishes the last ulp.
                let f = self.linearize(r * self.full_scale) - u;
                r = r - f / self.slope_normalized(r);
                return Some(r * self.full_scale);
            }
        }
        None
    }

    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> AxisPolynomial<U> {
        let [a, b, c, d] = self.coefficients;
        AxisPolynomial {
            full_scale: U::of(self.full_scale.to_f64_lossless()),
            coefficients: [a, b, c, d].map(|x| U::of(x.to_f64_lossless())),
        }
    }
}

/// Non-orthogonality of a triad's axes, paper eq. 1, with `X` as the reference axis:
/// `[X' Y' Z']ᵀ = [[1,0,0],[−w_xy,1,0],[w_xz,−w_yz,1]] · [X Y Z]ᵀ`.
///
/// The `w` are the matrix entries (small angles in radians, to first order).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct NonOrthogonality<T> {
    /// Coupling of X into Y.
    pub w_xy: T,
    /// Coupling of X into Z.
    pub w_xz: T,
    /// Coupling of Y into Z.
    pub w_yz: T,
}

impl<T: Real> NonOrthogonality<T> {
    /// The eq. 1 matrix.
    pub fn matrix(&self) -> Mat3<T> {
        let (o, z) = (T::one(), T::zero());
        Mat3::from_rows([[o, z, z], [-self.w_xy, o, z], [self.w_xz, -self.w_yz, o]])
    }

    /// The inverse of the eq. 1 matrix (exact: it is unit lower triangular).
    pub fn inverse_matrix(&self) -> Mat3<T> {
        let (o, z) = (T::one(), T::zero());
        // Solving v0 = u0, v1 = u1 + w_xy·v0, v2 = u2 − w_xz·v0 + w_yz·v1.
        Mat3::from_rows([
            [o, z, z],
            [self.w_xy, o, z],
            [self.w_yz * self.w_xy - self.w_xz, self.w_yz, o],
        ])
    }

    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> NonOrthogonality<U> {
        NonOrthogonality {
            w_xy: U::of(self.w_xy.to_f64_lossless()),
            w_xz: U::of(self.w_xz.to_f64_lossless()),
            w_yz: U::of(self.w_yz.to_f64_lossless()),
        }
    }
}

/// Misalignment of the sensor frame in the probe housing, paper eq. 5: three small
/// angles, in degrees.
///
/// The paper prints the small-angle matrix `[[1,−α',β'],[α',1,γ'],[−β',γ',1]]`,
/// whose (2,3) entry must be `−γ'` for a rotation. Here the exact rotation
/// `R = Rz(α) · Ry(β) · Rx(γ)` is used (α about the tool axis z, β about y, γ about
/// x, each right-handed), which equals `I + [[0,−α,β],[α,0,−γ],[−β,γ,0]]` to first
/// order. The correction applies `R` to the (orthogonalized) sensor vector.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Misalignment<T> {
    /// α', rotation about z, degrees.
    #[cfg_attr(feature = "serde", serde(rename = "alpha_deg"))]
    pub alpha: T,
    /// β', rotation about y, degrees.
    #[cfg_attr(feature = "serde", serde(rename = "beta_deg"))]
    pub beta: T,
    /// γ', rotation about x, degrees.
    #[cfg_attr(feature = "serde", serde(rename = "gamma_deg"))]
    pub gamma: T,
}

impl<T: Real> Misalignment<T> {
    /// The rotation `Rz(α) · Ry(β) · Rx(γ)`.
    pub fn rotation(&self) -> Mat3<T> {
        Self::rotation_from([
            self.alpha.to_radians().sin_cos(),
            self.beta.to_radians().sin_cos(),
            self.gamma.to_radians().sin_cos(),
        ])
    }

    /// [`Self::rotation`] from the sines and cosines of α, β, γ, for a caller that
    /// has them cheaper than `sin_cos` (a probe re-evaluating a temperature model:
    /// in `f32` on a Cortex-M4F, libm's `sincosf` runs in software `f64`).
    pub fn rotation_from(sin_cos: [(T, T); 3]) -> Mat3<T> {
        let [(sa, ca), (sb, cb), (sg, cg)] = sin_cos;
        let (o, z) = (T::one(), T::zero());
        let rz = Mat3::from_rows([[ca, -sa, z], [sa, ca, z], [z, z, o]]);
        let ry = Mat3::from_rows([[cb, z, sb], [z, o, z], [-sb, z, cb]]);
        let rx = Mat3::from_rows([[o, z, z], [z, cg, -sg], [z, sg, cg]]);
        rz.mul(&ry).mul(&rx)
    }

    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> Misalignment<U> {
        Misalignment {
            alpha: U::of(self.alpha.to_f64_lossless()),
            beta: U::of(self.beta.to_f64_lossless()),
            gamma: U::of(self.gamma.to_f64_lossless()),
        }
    }
}

/// Every correction parameter of one triad.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct TriadModel<T> {
    /// Linearization of the x, y and z axes.
    pub axes: [AxisPolynomial<T>; 3],
    /// Eq. 1.
    pub non_orthogonality: NonOrthogonality<T>,
    /// Eq. 5.
    pub misalignment: Misalignment<T>,
}

impl<T: Real> TriadModel<T> {
    /// A perfect triad whose raw output is already in physical units.
    pub fn identity() -> Self {
        Self {
            axes: [AxisPolynomial::identity(); 3],
            non_orthogonality: NonOrthogonality::default(),
            misalignment: Misalignment::default(),
        }
    }

    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> TriadModel<U> {
        TriadModel {
            axes: self.axes.map(|a| a.cast()),
            non_orthogonality: self.non_orthogonality.cast(),
            misalignment: self.misalignment.cast(),
        }
    }

    /// The first parameter that makes the model unusable, if any: a non-finite
    /// number, a full scale that is not positive, or a linearization that is not
    /// monotonic over the sensor's range.
    pub fn invalid_field(&self) -> Option<ModelField> {
        for (axis, p) in [Axis::X, Axis::Y, Axis::Z]
            .into_iter()
            .zip(self.axes.iter())
        {
            if !(p.full_scale.is_finite() && p.full_scale > T::zero()) {
                return Some(ModelField::FullScale(axis));
            }
            for (i, c) in p.coefficients.iter().enumerate() {
                if !c.is_finite() {
                    return Some(ModelField::Coefficient(axis, i as u8));
                }
            }
            if !p.is_monotonic() {
                return Some(ModelField::Monotonicity(axis));
            }
        }
        let n = &self.non_orthogonality;
        let m = &self.misalignment;
        let named = [
            (n.w_xy, ModelField::NonOrthogonality("w_xy")),
            (n.w_xz, ModelField::NonOrthogonality("w_xz")),
            (n.w_yz, ModelField::NonOrthogonality("w_yz")),
            (m.alpha, ModelField::Misalignment("alpha")),
            (m.beta, ModelField::Misalignment("beta")),
            (m.gamma, ModelField::Misalignment("gamma")),
        ];
        named
            .into_iter()
            .find(|(v, _)| !v.is_finite())
            .map(|(_, field)| field)
    }
}

/// A sensor axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Cross axis x.
    X,
    /// Cross axis y.
    Y,
    /// Tool axis z.
    Z,
}

impl core::fmt::Display for Axis {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        })
    }
}

/// Names a parameter of a [`TriadModel`] in error messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelField {
    /// An axis's full scale.
    FullScale(Axis),
    /// Coefficient `c<n>` of an axis.
    Coefficient(Axis, u8),
    /// An axis's linearization as a whole (not monotonic over ±full scale).
    Monotonicity(Axis),
    /// A non-orthogonality entry.
    NonOrthogonality(&'static str),
    /// A misalignment angle.
    Misalignment(&'static str),
}

impl core::fmt::Display for ModelField {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        // The bounds are the blob's plausibility limits (`mwd_core::blob`); the fit
        // and the truth reader refuse only the non-finite values.
        match self {
            ModelField::FullScale(a) => {
                write!(f, "axes.{a}.full_scale (must be finite, within 1e-6…1e9)")
            }
            ModelField::Coefficient(a, 1) => {
                write!(
                    f,
                    "axes.{a}.c1 (must be finite and positive, within 1e-6…1e9)"
                )
            }
            ModelField::Coefficient(a, 0) => {
                write!(f, "axes.{a}.c0 (must be finite, |c0| ≤ 10·c1)")
            }
            ModelField::Coefficient(a, i) => {
                write!(f, "axes.{a}.c{i} (must be finite, |c{i}| ≤ c1)")
            }
            ModelField::Monotonicity(a) => {
                write!(f, "axes.{a} (linearization not monotonic over ±full scale)")
            }
            ModelField::NonOrthogonality(n) => {
                write!(f, "non_orthogonality.{n} (must be finite, within ±0.2)")
            }
            ModelField::Misalignment(n) => {
                write!(f, "misalignment.{n} (must be finite, within ±10 degrees)")
            }
        }
    }
}

/// A triad's correction, ready to run: `true = R · N · linearize(raw)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriadCorrection<T> {
    axes: [AxisPolynomial<T>; 3],
    /// `R · N`: applied after linearization.
    matrix: Mat3<T>,
    /// `N⁻¹ · Rᵀ`: the forward (sensing) direction.
    inverse: Mat3<T>,
}

impl<T: Real> TriadCorrection<T> {
    /// Precomputes the correction for `model`.
    pub fn new(model: &TriadModel<T>) -> Self {
        Self::with_rotation(model, model.misalignment.rotation())
    }

    /// The correction for `model` with its misalignment rotation given: `r` must
    /// be [`Misalignment::rotation`] of `model`'s angles (computed another way).
    pub fn with_rotation(model: &TriadModel<T>, r: Mat3<T>) -> Self {
        let n = &model.non_orthogonality;
        Self {
            axes: model.axes,
            matrix: r.mul(&n.matrix()),
            inverse: n.inverse_matrix().mul(&r.transpose()),
        }
    }

    /// Linearized readings, before the matrix corrections (what the limit filter and
    /// FIR of the probe pipeline operate on).
    #[inline]
    pub fn linearize(&self, raw: Vec3<T>) -> Vec3<T> {
        let [ax, ay, az] = &self.axes;
        Vec3::new(
            ax.linearize(raw.x),
            ay.linearize(raw.y),
            az.linearize(raw.z),
        )
    }

    /// The non-orthogonality and misalignment corrections of a linearized vector.
    #[inline]
    pub fn align(&self, linearized: Vec3<T>) -> Vec3<T> {
        self.matrix.apply(linearized)
    }

    /// Raw sensor readings → the true vector in the probe housing frame.
    #[inline]
    pub fn correct(&self, raw: Vec3<T>) -> Vec3<T> {
        self.align(self.linearize(raw))
    }

    /// The true vector → the raw readings this triad would output (simulation).
    /// `None` if an axis's linearization cannot be inverted at that value.
    pub fn sense(&self, truth: Vec3<T>) -> Option<Vec3<T>> {
        let u = self.inverse.apply(truth);
        let [ax, ay, az] = &self.axes;
        Some(Vec3::new(
            ax.raw_for(u.x)?,
            ay.raw_for(u.y)?,
            az.raw_for(u.z)?,
        ))
    }

    /// The combined matrix `R · N`.
    pub fn matrix(&self) -> Mat3<T> {
        self.matrix
    }
}

/// The full correction parameters of a probe.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ProbeModel<T> {
    /// The accelerometer triad (output in g).
    pub accelerometer: TriadModel<T>,
    /// The magnetometer (fluxgate) triad (output in nT).
    pub magnetometer: TriadModel<T>,
}

impl<T: Real> ProbeModel<T> {
    /// Both triads, named.
    pub fn triads(&self) -> [(Sensor, &TriadModel<T>); 2] {
        [
            (Sensor::Accelerometer, &self.accelerometer),
            (Sensor::Magnetometer, &self.magnetometer),
        ]
    }

    /// The first parameter that makes either triad unusable, if any
    /// ([`TriadModel::invalid_field`]), in this number type: a model checked in
    /// f64 can still overflow or underflow when a probe narrows it to f32.
    pub fn invalid_field(&self) -> Option<(Sensor, ModelField)> {
        self.triads()
            .into_iter()
            .find_map(|(sensor, t)| t.invalid_field().map(|f| (sensor, f)))
    }

    /// No correction: raw readings are taken as g and nT.
    pub fn identity() -> Self {
        Self {
            accelerometer: TriadModel::identity(),
            magnetometer: TriadModel::identity(),
        }
    }

    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> ProbeModel<U> {
        ProbeModel {
            accelerometer: self.accelerometer.cast(),
            magnetometer: self.magnetometer.cast(),
        }
    }
}

/// A probe's correction, ready to run on raw `(G, B)` readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeCorrection<T> {
    /// Accelerometer correction.
    pub accelerometer: TriadCorrection<T>,
    /// Magnetometer correction.
    pub magnetometer: TriadCorrection<T>,
}

impl<T: Real> ProbeCorrection<T> {
    /// Precomputes both triads.
    pub fn new(model: &ProbeModel<T>) -> Self {
        Self {
            accelerometer: TriadCorrection::new(&model.accelerometer),
            magnetometer: TriadCorrection::new(&model.magnetometer),
        }
    }

    /// Raw `(G, B)` → corrected `(G, B)`.
    #[inline]
    pub fn correct(&self, g_raw: Vec3<T>, b_raw: Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        (
            self.accelerometer.correct(g_raw),
            self.magnetometer.correct(b_raw),
        )
    }

    /// True `(G, B)` → the raw readings the probe would output.
    pub fn sense(&self, g: Vec3<T>, b: Vec3<T>) -> Option<(Vec3<T>, Vec3<T>)> {
        Some((self.accelerometer.sense(g)?, self.magnetometer.sense(b)?))
    }
}

/// Which triad a parameter, an error or a reading belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sensor {
    /// The accelerometer triad.
    Accelerometer,
    /// The magnetometer triad.
    Magnetometer,
}

impl core::fmt::Display for Sensor {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Sensor::Accelerometer => "accelerometer",
            Sensor::Magnetometer => "magnetometer",
        })
    }
}

/// Which triads a probe has: both, or one alone (an inclinometer or a gyro-MWD
/// accelerometer package has no magnetometer; a magnetometer may be fitted alone
/// on its own stand). The blob's flags say which (DESIGN.md "Sensor sets").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum SensorSet {
    /// An accelerometer and a magnetometer triad.
    #[default]
    Both,
    /// An accelerometer triad only.
    Accelerometer,
    /// A magnetometer triad only.
    Magnetometer,
}

impl SensorSet {
    /// The set holding the triads flagged, `None` for neither.
    pub fn of(accelerometer: bool, magnetometer: bool) -> Option<Self> {
        match (accelerometer, magnetometer) {
            (true, true) => Some(SensorSet::Both),
            (true, false) => Some(SensorSet::Accelerometer),
            (false, true) => Some(SensorSet::Magnetometer),
            (false, false) => None,
        }
    }

    /// The set of one triad.
    pub fn only(sensor: Sensor) -> Self {
        match sensor {
            Sensor::Accelerometer => SensorSet::Accelerometer,
            Sensor::Magnetometer => SensorSet::Magnetometer,
        }
    }

    /// True when the set holds `sensor`.
    pub fn has(self, sensor: Sensor) -> bool {
        matches!(
            (self, sensor),
            (SensorSet::Both, _)
                | (SensorSet::Accelerometer, Sensor::Accelerometer)
                | (SensorSet::Magnetometer, Sensor::Magnetometer)
        )
    }

    /// The triads of the set, accelerometer first (the blob's order).
    pub fn sensors(self) -> &'static [Sensor] {
        match self {
            SensorSet::Both => &[Sensor::Accelerometer, Sensor::Magnetometer],
            SensorSet::Accelerometer => &[Sensor::Accelerometer],
            SensorSet::Magnetometer => &[Sensor::Magnetometer],
        }
    }
}

impl core::fmt::Display for SensorSet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            SensorSet::Both => "accelerometer and magnetometer",
            SensorSet::Accelerometer => "accelerometer only",
            SensorSet::Magnetometer => "magnetometer only",
        })
    }
}

/// One value per triad a probe has: an absent triad has no value at all (not an
/// identity or a zero standing in for it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Triads<V> {
    /// Both triads.
    Both {
        /// The accelerometer's.
        accelerometer: V,
        /// The magnetometer's.
        magnetometer: V,
    },
    /// The accelerometer's only.
    Accelerometer(V),
    /// The magnetometer's only.
    Magnetometer(V),
}

impl<V> Triads<V> {
    /// One triad's value.
    pub fn one(sensor: Sensor, v: V) -> Self {
        match sensor {
            Sensor::Accelerometer => Triads::Accelerometer(v),
            Sensor::Magnetometer => Triads::Magnetometer(v),
        }
    }

    /// Which triads there are.
    pub fn sensors(&self) -> SensorSet {
        match self {
            Triads::Both { .. } => SensorSet::Both,
            Triads::Accelerometer(_) => SensorSet::Accelerometer,
            Triads::Magnetometer(_) => SensorSet::Magnetometer,
        }
    }

    /// The accelerometer's value, if the set has one.
    pub fn accelerometer(&self) -> Option<&V> {
        match self {
            Triads::Both { accelerometer, .. } | Triads::Accelerometer(accelerometer) => {
                Some(accelerometer)
            }
            Triads::Magnetometer(_) => None,
        }
    }

    /// The magnetometer's value, if the set has one.
    pub fn magnetometer(&self) -> Option<&V> {
        match self {
            Triads::Both { magnetometer, .. } | Triads::Magnetometer(magnetometer) => {
                Some(magnetometer)
            }
            Triads::Accelerometer(_) => None,
        }
    }

    /// `sensor`'s value, if the set has it.
    pub fn get(&self, sensor: Sensor) -> Option<&V> {
        match sensor {
            Sensor::Accelerometer => self.accelerometer(),
            Sensor::Magnetometer => self.magnetometer(),
        }
    }

    /// The values, named, accelerometer first (at most two).
    pub fn iter(&self) -> impl Iterator<Item = (Sensor, &V)> {
        [
            self.accelerometer().map(|v| (Sensor::Accelerometer, v)),
            self.magnetometer().map(|v| (Sensor::Magnetometer, v)),
        ]
        .into_iter()
        .flatten()
    }

    /// Each value mapped, the set kept.
    pub fn map<U>(self, mut f: impl FnMut(Sensor, V) -> U) -> Triads<U> {
        match self {
            Triads::Both {
                accelerometer,
                magnetometer,
            } => Triads::Both {
                accelerometer: f(Sensor::Accelerometer, accelerometer),
                magnetometer: f(Sensor::Magnetometer, magnetometer),
            },
            Triads::Accelerometer(v) => Triads::Accelerometer(f(Sensor::Accelerometer, v)),
            Triads::Magnetometer(v) => Triads::Magnetometer(f(Sensor::Magnetometer, v)),
        }
    }

    /// Each value by reference.
    pub fn as_ref(&self) -> Triads<&V> {
        match self {
            Triads::Both {
                accelerometer,
                magnetometer,
            } => Triads::Both {
                accelerometer,
                magnetometer,
            },
            Triads::Accelerometer(v) => Triads::Accelerometer(v),
            Triads::Magnetometer(v) => Triads::Magnetometer(v),
        }
    }
}

impl<T: Real> From<ProbeModel<T>> for Triads<TriadModel<T>> {
    fn from(m: ProbeModel<T>) -> Self {
        Triads::Both {
            accelerometer: m.accelerometer,
            magnetometer: m.magnetometer,
        }
    }
}

impl<T: Real> Triads<TriadModel<T>> {
    /// Both triads as a [`ProbeModel`], `None` for a one-triad set.
    pub fn both(&self) -> Option<ProbeModel<T>> {
        match *self {
            Triads::Both {
                accelerometer,
                magnetometer,
            } => Some(ProbeModel {
                accelerometer,
                magnetometer,
            }),
            _ => None,
        }
    }
}
