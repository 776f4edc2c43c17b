//! Temperature-dependent sensor model (DESIGN.md "Temperature"): every
//! [`TriadModel`] parameter is a polynomial in the normalized temperature
//! `τ = (T − T_mid) / T_half` over the calibrated range `[T_min, T_max]`.
//!
//! Why τ and not °C: over a 0…150 °C range, `T³` spans 3·10⁶ and its coefficient
//! would be tiny, so `f32` would lose the drift; with `τ ∈ [−1, 1]` every term is of
//! the size of its effect. Outside the range the model does not extrapolate: τ is
//! clamped to ±1 and the evaluation says so ([`InRange`]), so a probe can raise its
//! `temp-range` flag.
//!
//! Units: °C. The axis full scale is the raw normalization, not a fitted quantity,
//! so it does not drift. A single-temperature calibration is the degree-0 case
//! ([`ThermalTriadModel::constant`]).

use crate::sensor::{
    AxisPolynomial, Misalignment, ModelField, NonOrthogonality, ProbeModel, Sensor, TriadModel,
};
use crate::Real;

/// Terms of a drift polynomial: degrees 0…3.
pub const DRIFT_TERMS: usize = 4;

/// Highest degree in τ a parameter may have.
pub const MAX_DRIFT_DEGREE: usize = DRIFT_TERMS - 1;

/// A parameter's drift: `p(τ) = a[0] + a[1]·τ + a[2]·τ² + a[3]·τ³` (unused terms 0).
pub type Drift<T> = [T; DRIFT_TERMS];

/// Evaluates a drift polynomial at `tau` (Horner).
#[inline]
pub fn eval_drift<T: Real>(a: &Drift<T>, tau: T) -> T {
    let [a0, a1, a2, a3] = *a;
    a0 + tau * (a1 + tau * (a2 + tau * a3))
}

/// A drift that does not drift: `value` at every temperature.
#[inline]
pub fn constant_drift<T: Real>(value: T) -> Drift<T> {
    [value, T::zero(), T::zero(), T::zero()]
}

/// Why a temperature range is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum RangeError {
    /// A bound is NaN or infinite.
    #[error("temperature range bounds must be finite")]
    NotFinite,
    /// `min ≥ max`: τ would divide by zero or run backwards.
    #[error("temperature range minimum must be below its maximum")]
    Empty,
}

/// The calibrated temperature range, °C: finite, `min < max`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "RangeFields<T>", into = "RangeFields<T>")
)]
#[cfg_attr(
    feature = "serde",
    serde(bound = "T: Real + serde::Serialize + serde::de::DeserializeOwned")
)]
pub struct TemperatureRange<T> {
    min: T,
    max: T,
}

/// The serialized form of a [`TemperatureRange`], validated on the way in.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RangeFields<T> {
    /// Lowest calibrated temperature, °C.
    pub min_c: T,
    /// Highest calibrated temperature, °C.
    pub max_c: T,
}

impl<T: Real> TryFrom<RangeFields<T>> for TemperatureRange<T> {
    type Error = RangeError;
    fn try_from(f: RangeFields<T>) -> Result<Self, RangeError> {
        Self::new(f.min_c, f.max_c)
    }
}

impl<T: Real> From<TemperatureRange<T>> for RangeFields<T> {
    fn from(r: TemperatureRange<T>) -> Self {
        RangeFields {
            min_c: r.min,
            max_c: r.max,
        }
    }
}

/// Where a temperature lies relative to the calibrated range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InRange {
    /// Within `[min, max]`: the model is evaluated there.
    Inside,
    /// Below `min`: evaluated at `min` (τ = −1), not extrapolated.
    Below,
    /// Above `max`: evaluated at `max` (τ = +1), not extrapolated.
    Above,
    /// NaN or infinite reading: evaluated at the middle of the range (τ = 0).
    NotFinite,
}

impl InRange {
    /// True when the temperature was inside the range (no `temp-range` flag).
    pub fn is_inside(self) -> bool {
        self == InRange::Inside
    }
}

macro_rules! const_range {
    ($($t:ty),*) => {$(
        impl TemperatureRange<$t> {
            /// A range known when the program is built (a firmware's constants):
            /// `None` unless [`Self::new`] would accept it. `const`, so a bad
            /// constant fails the build rather than the running probe.
            pub const fn new_const(min: $t, max: $t) -> Option<Self> {
                if min.is_finite() && max.is_finite() && min < max {
                    Some(Self { min, max })
                } else {
                    None
                }
            }
        }
    )*};
}

const_range!(f32, f64);

impl<T: Real> TemperatureRange<T> {
    /// A range `[min, max]`, °C.
    pub fn new(min: T, max: T) -> Result<Self, RangeError> {
        if !(min.is_finite() && max.is_finite()) {
            return Err(RangeError::NotFinite);
        }
        if min >= max {
            return Err(RangeError::Empty);
        }
        Ok(Self { min, max })
    }

    /// Lowest calibrated temperature, °C.
    pub fn min(&self) -> T {
        self.min
    }

    /// Highest calibrated temperature, °C.
    pub fn max(&self) -> T {
        self.max
    }

    /// `T_mid = (min + max) / 2`.
    pub fn mid(&self) -> T {
        (self.min + self.max) * T::of(0.5)
    }

    /// `T_half = (max − min) / 2`, > 0.
    pub fn half(&self) -> T {
        (self.max - self.min) * T::of(0.5)
    }

    /// τ of `temp`, unclamped (for fitting inside the range).
    pub fn tau_unclamped(&self, temp: T) -> T {
        (temp - self.mid()) / self.half()
    }

    /// τ of `temp`, clamped to `[−1, 1]`, and whether it had to be.
    pub fn tau(&self, temp: T) -> (T, InRange) {
        if !temp.is_finite() {
            return (T::zero(), InRange::NotFinite);
        }
        if temp < self.min {
            return (-T::one(), InRange::Below);
        }
        if temp > self.max {
            return (T::one(), InRange::Above);
        }
        // Rounding at the bounds must not leave [−1, 1].
        let t = self.tau_unclamped(temp).max(-T::one()).min(T::one());
        (t, InRange::Inside)
    }

    /// The temperature of `tau`, °C.
    pub fn temp_of(&self, tau: T) -> T {
        self.mid() + tau * self.half()
    }

    /// Converts the scalar type (bounds rounded; still ordered for any sane range).
    pub fn cast<U: Real>(&self) -> Result<TemperatureRange<U>, RangeError> {
        TemperatureRange::new(
            U::of(self.min.to_f64_lossless()),
            U::of(self.max.to_f64_lossless()),
        )
    }
}

/// One axis's linearization with drifting coefficients: `c_k(τ)` for `k = 0…3`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ThermalAxis<T> {
    /// Nominal full scale of the raw output (constant over temperature), > 0.
    pub full_scale: T,
    /// `coefficients[k]` is the drift of `c_k`.
    pub coefficients: [Drift<T>; 4],
}

/// A triad model whose every parameter drifts with temperature (see the module docs).
///
/// Non-orthogonality and misalignment reuse the plain types with a [`Drift`] per
/// entry, so their names (and serialized field names) are those of [`TriadModel`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ThermalTriadModel<T> {
    /// Linearization of the x, y and z axes.
    pub axes: [ThermalAxis<T>; 3],
    /// Eq. 1, each entry a drift.
    pub non_orthogonality: NonOrthogonality<Drift<T>>,
    /// Eq. 5, each angle a drift (degrees).
    pub misalignment: Misalignment<Drift<T>>,
}

/// Points of τ at which [`ThermalTriadModel::invalid_field`] evaluates the model: the
/// ends, the middle and a few between (a drift below cubic cannot turn a usable
/// model unusable between them except by a very large drift).
const CHECK_TAUS: [f64; 9] = [-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0];

impl<T: Real> ThermalTriadModel<T> {
    /// The degree-0 model: `model` at every temperature.
    pub fn constant(model: &TriadModel<T>) -> Self {
        let axis = |a: &AxisPolynomial<T>| ThermalAxis {
            full_scale: a.full_scale,
            coefficients: a.coefficients.map(constant_drift),
        };
        let n = &model.non_orthogonality;
        let m = &model.misalignment;
        Self {
            axes: model.axes.each_ref().map(axis),
            non_orthogonality: NonOrthogonality {
                w_xy: constant_drift(n.w_xy),
                w_xz: constant_drift(n.w_xz),
                w_yz: constant_drift(n.w_yz),
            },
            misalignment: Misalignment {
                alpha: constant_drift(m.alpha),
                beta: constant_drift(m.beta),
                gamma: constant_drift(m.gamma),
            },
        }
    }

    /// The plain model at normalized temperature `tau` (not clamped here).
    pub fn at_tau(&self, tau: T) -> TriadModel<T> {
        let axis = |a: &ThermalAxis<T>| AxisPolynomial {
            full_scale: a.full_scale,
            coefficients: a.coefficients.map(|d| eval_drift(&d, tau)),
        };
        let n = &self.non_orthogonality;
        let m = &self.misalignment;
        TriadModel {
            axes: self.axes.each_ref().map(axis),
            non_orthogonality: NonOrthogonality {
                w_xy: eval_drift(&n.w_xy, tau),
                w_xz: eval_drift(&n.w_xz, tau),
                w_yz: eval_drift(&n.w_yz, tau),
            },
            misalignment: Misalignment {
                alpha: eval_drift(&m.alpha, tau),
                beta: eval_drift(&m.beta, tau),
                gamma: eval_drift(&m.gamma, tau),
            },
        }
    }

    /// The plain model at `temp` (°C) in `range`, τ clamped, and whether it was.
    pub fn at(&self, range: &TemperatureRange<T>, temp: T) -> (TriadModel<T>, InRange) {
        let (tau, where_) = range.tau(temp);
        (self.at_tau(tau), where_)
    }

    /// The first reason the model is unusable somewhere in its range, with the τ
    /// where it was found: a non-finite drift coefficient (τ = 0 then), a
    /// [`TriadModel::invalid_field`] of the model evaluated at one of nine τ in
    /// `[−1, 1]`, or an axis scale whose sign differs there from the cold end's
    /// (reported as [`ModelField::Monotonicity`]: in between it was flat).
    pub fn invalid_field(&self) -> Option<(ModelField, T)> {
        // Non-finite drift terms first: they can cancel at a checked τ (0·∞ aside).
        let plain = self.at_tau(T::zero());
        if let Some(f) = plain.invalid_field() {
            return Some((f, T::zero()));
        }
        for (axis, a) in [crate::Axis::X, crate::Axis::Y, crate::Axis::Z]
            .into_iter()
            .zip(self.axes.iter())
        {
            for (k, d) in a.coefficients.iter().enumerate() {
                if d.iter().any(|x| !x.is_finite()) {
                    return Some((ModelField::Coefficient(axis, k as u8), T::zero()));
                }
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
        if let Some((_, f)) = named
            .into_iter()
            .find(|(d, _)| d.iter().any(|x| !x.is_finite()))
        {
            return Some((f, T::zero()));
        }
        // Each axis's scale must keep the sign it has at the cold end: a sign change
        // between two checked points would pass through a flat (unusable) polynomial.
        let cold = self.at_tau(-T::one());
        // The checked points: the fixed grid, then where each axis's scale has an
        // extremum inside the range (a sign change between grid points has one).
        let mut taus = [T::zero(); CHECK_TAUS.len() + 6];
        for (t, c) in taus.iter_mut().zip(CHECK_TAUS) {
            *t = T::of(c);
        }
        let mut n = CHECK_TAUS.len();
        for a in &self.axes {
            for t in scale_extrema(&a.coefficients[1]).into_iter().flatten() {
                if let Some(slot) = taus.get_mut(n) {
                    *slot = t;
                    n += 1;
                }
            }
        }
        taus.into_iter().take(n).find_map(|tau| {
            let here = self.at_tau(tau);
            if let Some(f) = here.invalid_field() {
                return Some((f, tau));
            }
            [crate::Axis::X, crate::Axis::Y, crate::Axis::Z]
                .into_iter()
                .zip(here.axes.iter().zip(cold.axes.iter()))
                .find(|(_, (h, c))| {
                    let [_, h1, _, _] = h.coefficients;
                    let [_, c1, _, _] = c.coefficients;
                    h1.signum() != c1.signum()
                })
                .map(|(axis, _)| (ModelField::Monotonicity(axis), tau))
        })
    }

    /// The highest degree in τ with a non-zero coefficient, over all parameters.
    pub fn degree(&self) -> usize {
        let deg = |d: &Drift<T>| d.iter().rposition(|x| *x != T::zero()).unwrap_or(0);
        let n = &self.non_orthogonality;
        let m = &self.misalignment;
        let others = [n.w_xy, n.w_xz, n.w_yz, m.alpha, m.beta, m.gamma];
        self.axes
            .iter()
            .flat_map(|a| a.coefficients.iter())
            .chain(others.iter())
            .map(deg)
            .max()
            .unwrap_or(0)
    }

    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> ThermalTriadModel<U> {
        let d = |d: &Drift<T>| d.map(|x| U::of(x.to_f64_lossless()));
        let n = &self.non_orthogonality;
        let m = &self.misalignment;
        ThermalTriadModel {
            axes: self.axes.each_ref().map(|a| ThermalAxis {
                full_scale: U::of(a.full_scale.to_f64_lossless()),
                coefficients: a.coefficients.each_ref().map(d),
            }),
            non_orthogonality: NonOrthogonality {
                w_xy: d(&n.w_xy),
                w_xz: d(&n.w_xz),
                w_yz: d(&n.w_yz),
            },
            misalignment: Misalignment {
                alpha: d(&m.alpha),
                beta: d(&m.beta),
                gamma: d(&m.gamma),
            },
        }
    }
}

/// Where inside (−1, 1) the drift `d` (a scale's) has a zero derivative: the roots
/// of `a1 + 2·a2·τ + 3·a3·τ²`.
fn scale_extrema<T: Real>(d: &Drift<T>) -> [Option<T>; 2] {
    let [_, a1, a2, a3] = *d;
    let inside = |t: T| (t > -T::one() && t < T::one() && t.is_finite()).then_some(t);
    let two = T::one() + T::one();
    let three = two + T::one();
    if a3 != T::zero() {
        let disc = two * two * a2 * a2 - two * two * three * a3 * a1;
        if disc < T::zero() {
            return [None, None];
        }
        let r = disc.sqrt();
        let den = two * three * a3;
        [inside((-two * a2 + r) / den), inside((-two * a2 - r) / den)]
    } else if a2 != T::zero() {
        [inside(-a1 / (two * a2)), None]
    } else {
        [None, None]
    }
}

/// Why a thermal probe model is unusable: which triad, which field, at what
/// temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalFault<T> {
    /// The triad.
    pub sensor: Sensor,
    /// The offending field.
    pub field: ModelField,
    /// Where in the range it was found, °C.
    pub temp: T,
}

impl<T: Real + core::fmt::Display> core::fmt::Display for ThermalFault<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} {} at {} °C", self.sensor, self.field, self.temp)
    }
}

/// Both triads' thermal models and the range they were calibrated over.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "T: Real + serde::Serialize + serde::de::DeserializeOwned")
)]
pub struct ThermalProbeModel<T> {
    /// The calibrated range, °C.
    pub range: TemperatureRange<T>,
    /// The accelerometer triad (output in g).
    pub accelerometer: ThermalTriadModel<T>,
    /// The magnetometer triad (output in nT).
    pub magnetometer: ThermalTriadModel<T>,
}

impl<T: Real> ThermalProbeModel<T> {
    /// The degree-0 model of a single-temperature calibration.
    pub fn constant(model: &ProbeModel<T>, range: TemperatureRange<T>) -> Self {
        Self {
            range,
            accelerometer: ThermalTriadModel::constant(&model.accelerometer),
            magnetometer: ThermalTriadModel::constant(&model.magnetometer),
        }
    }

    /// The plain probe model at `temp` (°C), τ clamped to the range, and whether it was.
    pub fn at(&self, temp: T) -> (ProbeModel<T>, InRange) {
        let (tau, where_) = self.range.tau(temp);
        (
            ProbeModel {
                accelerometer: self.accelerometer.at_tau(tau),
                magnetometer: self.magnetometer.at_tau(tau),
            },
            where_,
        )
    }

    /// The first reason either triad is unusable somewhere in the range.
    pub fn invalid_field(&self) -> Option<ThermalFault<T>> {
        [
            (Sensor::Accelerometer, &self.accelerometer),
            (Sensor::Magnetometer, &self.magnetometer),
        ]
        .into_iter()
        .find_map(|(sensor, m)| {
            m.invalid_field().map(|(field, tau)| ThermalFault {
                sensor,
                field,
                temp: self.range.temp_of(tau),
            })
        })
    }

    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> Result<ThermalProbeModel<U>, RangeError> {
        Ok(ThermalProbeModel {
            range: self.range.cast()?,
            accelerometer: self.accelerometer.cast(),
            magnetometer: self.magnetometer.cast(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn triad() -> TriadModel<f64> {
        TriadModel {
            axes: [
                AxisPolynomial::linear(2.0, 0.01, 1.02),
                AxisPolynomial::linear(2.0, -0.02, 0.98),
                AxisPolynomial::linear(2.0, 0.005, 1.01),
            ],
            non_orthogonality: NonOrthogonality {
                w_xy: 0.003,
                w_xz: -0.002,
                w_yz: 0.004,
            },
            misalignment: Misalignment {
                alpha: 0.4,
                beta: -0.3,
                gamma: 0.2,
            },
        }
    }

    #[test]
    fn range_is_validated() {
        assert_eq!(TemperatureRange::new(10.0, 10.0), Err(RangeError::Empty));
        assert_eq!(TemperatureRange::new(20.0, 10.0), Err(RangeError::Empty));
        assert_eq!(
            TemperatureRange::new(f64::NAN, 10.0),
            Err(RangeError::NotFinite)
        );
        assert_eq!(
            TemperatureRange::new(0.0, f32::INFINITY),
            Err(RangeError::NotFinite)
        );
    }

    #[test]
    fn the_const_range_checks_as_new_does() {
        const R: Option<TemperatureRange<f64>> = TemperatureRange::<f64>::new_const(0.0, 150.0);
        assert_eq!(R, TemperatureRange::new(0.0, 150.0).ok());
        for (a, b) in [
            (1.0, 1.0),
            (2.0, 1.0),
            (f64::NAN, 1.0),
            (0.0, f64::INFINITY),
        ] {
            assert_eq!(TemperatureRange::<f64>::new_const(a, b), None, "{a} {b}");
            assert!(TemperatureRange::new(a, b).is_err());
        }
    }

    #[test]
    fn tau_is_normalized_and_clamped() {
        let r = TemperatureRange::new(0.0_f64, 150.0).unwrap();
        assert_eq!(r.mid(), 75.0);
        assert_eq!(r.half(), 75.0);
        assert_eq!(r.tau(0.0), (-1.0, InRange::Inside));
        assert_eq!(r.tau(150.0), (1.0, InRange::Inside));
        assert_eq!(r.tau(112.5), (0.5, InRange::Inside));
        assert_eq!(r.tau(-5.0), (-1.0, InRange::Below));
        assert_eq!(r.tau(151.0), (1.0, InRange::Above));
        assert_eq!(r.tau(f64::NAN), (0.0, InRange::NotFinite));
        assert_eq!(r.temp_of(-0.2), 60.0);
        // f32 keeps the same figures (exact binary fractions).
        let r = TemperatureRange::new(-5.0_f32, 60.0).unwrap();
        assert_eq!(r.tau(27.5), (0.0, InRange::Inside));
        assert_eq!(r.tau(60.0).0, 1.0);
    }

    #[test]
    fn quadratic_drift_matches_its_closed_form() {
        // y bias 0.01 + 0.002·τ − 0.001·τ², evaluated at 100 °C of 0…150 °C:
        // τ = 1/3, so 0.01 + 0.002/3 − 0.001/9.
        let range = TemperatureRange::new(0.0_f64, 150.0).unwrap();
        let mut m = ThermalTriadModel::constant(&triad());
        m.axes[1].coefficients[0] = [0.01, 0.002, -0.001, 0.0];
        m.misalignment.alpha = [0.4, 0.0, 0.0, 0.03];
        let (at, where_) = m.at(&range, 100.0);
        assert!(where_.is_inside());
        let want = 0.01 + 0.002 / 3.0 - 0.001 / 9.0;
        assert!((at.axes[1].coefficients[0] - want).abs() < 1e-15);
        assert!((at.misalignment.alpha - (0.4 + 0.03 / 27.0)).abs() < 1e-15);
        // Everything else is the constant model's value.
        assert_eq!(at.axes[0], triad().axes[0]);
        assert_eq!(at.non_orthogonality, triad().non_orthogonality);
        // Beyond the range: the value at the bound, flagged.
        let (hot, where_) = m.at(&range, 200.0);
        assert_eq!(where_, InRange::Above);
        assert!((hot.axes[1].coefficients[0] - (0.01 + 0.002 - 0.001)).abs() < 1e-15);
        assert_eq!(m.degree(), 3);
    }

    #[test]
    fn the_constant_model_is_the_plain_model_everywhere() {
        let range = TemperatureRange::new(-5.0_f64, 60.0).unwrap();
        let p = ProbeModel {
            accelerometer: triad(),
            magnetometer: TriadModel::identity(),
        };
        let t = ThermalProbeModel::constant(&p, range);
        assert_eq!(t.accelerometer.degree(), 0);
        for temp in [-50.0, -5.0, 20.0, 60.0, 99.0] {
            assert_eq!(t.at(temp).0, p);
        }
        assert_eq!(t.invalid_field(), None);
        let t32 = t.cast::<f32>().unwrap();
        assert_eq!(t32.at(20.0).0, p.cast::<f32>());
    }

    #[test]
    fn a_model_unusable_at_one_end_is_refused_there() {
        // Scale 1 − 1.5·τ crosses zero at τ = 2/3: not monotonic from τ = 0.75.
        let range = TemperatureRange::new(0.0_f64, 100.0).unwrap();
        let mut p = ThermalProbeModel::constant(
            &ProbeModel {
                accelerometer: triad(),
                magnetometer: triad(),
            },
            range,
        );
        p.magnetometer.axes[2].coefficients[1] = [1.0, -1.5, 0.0, 0.0];
        let f = p.invalid_field().unwrap();
        assert_eq!(f.sensor, Sensor::Magnetometer);
        assert_eq!(f.field, ModelField::Monotonicity(crate::Axis::Z));
        assert_eq!(f.temp, 87.5);
        // A non-finite drift term is named even where it has no effect (τ = 0).
        let mut q = p;
        q.magnetometer = ThermalTriadModel::constant(&triad());
        q.accelerometer.misalignment.gamma[2] = f64::NAN;
        let f = q.invalid_field().unwrap();
        assert_eq!(f.field, ModelField::Misalignment("gamma"));
        assert_eq!(f.temp, 50.0);
    }

    #[cfg(feature = "serde")]
    #[test]
    fn a_serialized_range_is_validated_on_the_way_in() {
        let r: TemperatureRange<f64> =
            serde_json::from_str(r#"{"min_c":0.0,"max_c":150.0}"#).unwrap();
        assert_eq!((r.min(), r.max()), (0.0, 150.0));
        assert_eq!(
            serde_json::to_string(&r).unwrap(),
            r#"{"min_c":0.0,"max_c":150.0}"#
        );
        assert!(
            serde_json::from_str::<TemperatureRange<f64>>(r#"{"min_c":5.0,"max_c":5.0}"#).is_err()
        );
    }
}
