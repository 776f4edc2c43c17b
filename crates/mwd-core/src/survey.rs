//! Survey angles from a gravity and a magnetic field vector in the tool frame, in the
//! ISCWSA / Williamson (SPE-67616) convention of DESIGN.md. Angles are degrees.

use crate::{wrap_degrees, Real, Vec3};

/// Why a pair of vectors cannot be surveyed at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SurveyError {
    /// A gravity component is NaN or infinite.
    #[error("gravity vector has a non-finite component")]
    NonFiniteGravity,
    /// A magnetic component is NaN or infinite.
    #[error("magnetic field vector has a non-finite component")]
    NonFiniteField,
    /// The gravity vector is zero: no inclination can be defined.
    #[error("gravity vector is zero")]
    NoGravity,
    /// The magnetic vector is zero: no azimuth or dip can be defined.
    #[error("magnetic field vector is zero")]
    NoField,
    /// The gravity vector's magnitude overflows the number type (its components
    /// are finite but their squares are not): far beyond any sensor's range.
    #[error("gravity vector is too large to survey (its magnitude overflows)")]
    GravityOverflow,
    /// The magnetic vector's magnitude overflows the number type.
    #[error("magnetic field vector is too large to survey (its magnitude overflows)")]
    FieldOverflow,
}

/// Which toolface a survey reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Toolface<T> {
    /// Gravity (high-side) toolface, degrees: used above the switch inclination.
    Gravity(T),
    /// Magnetic toolface, degrees: used near vertical, where the high side is lost.
    Magnetic(T),
}

impl<T: Copy> Toolface<T> {
    /// The angle, whichever kind it is.
    pub fn angle(&self) -> T {
        match *self {
            Toolface::Gravity(a) | Toolface::Magnetic(a) => a,
        }
    }
}

/// The north an azimuth is measured from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum AzimuthReference<T> {
    /// Magnetic north: the azimuth as measured.
    #[default]
    Magnetic,
    /// True north: magnetic azimuth plus the declination (degrees, east positive).
    True {
        /// Magnetic declination, degrees, east positive.
        declination: T,
    },
    /// Grid north: true azimuth minus the grid convergence (degrees).
    Grid {
        /// Magnetic declination, degrees, east positive.
        declination: T,
        /// Grid convergence, degrees.
        convergence: T,
    },
}

/// The angles and magnitudes of one survey station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Survey<T> {
    /// `|G|`, in the gravity vector's unit.
    pub g_total: T,
    /// `|B|`, in the field vector's unit.
    pub b_total: T,
    /// Inclination, 0…180°.
    pub inclination: T,
    /// Magnetic azimuth, 0…360°; `None` at vertical (INC ≈ 0 or 180).
    pub azimuth: Option<T>,
    /// Gravity (high-side) toolface, 0…360°; `None` at vertical.
    pub gravity_toolface: Option<T>,
    /// Magnetic toolface, 0…360°; `None` when the field lies along the tool axis.
    pub magnetic_toolface: Option<T>,
    /// Dip of the field below horizontal, −90…90°, positive down.
    pub dip: T,
}

/// The default inclination below which the probe reports magnetic toolface (5°).
pub const DEFAULT_TOOLFACE_SWITCH_DEG: f64 = 5.0;

impl<T: Real> Survey<T> {
    /// Computes a survey from gravity `g` and field `b` in the tool frame.
    ///
    /// An angle whose defining components vanish (relative size below
    /// [`Real::vanishing`]) is `None`; NaN never comes out.
    pub fn from_vectors(g: Vec3<T>, b: Vec3<T>) -> Result<Self, SurveyError> {
        // The checks in a fixed order (finite, overflow, zero; gravity first), so
        // two faults give one error.
        if !g.is_finite() {
            return Err(SurveyError::NonFiniteGravity);
        }
        if !b.is_finite() {
            return Err(SurveyError::NonFiniteField);
        }
        let b_total = b.norm();
        if !g.norm().is_finite() {
            return Err(SurveyError::GravityOverflow);
        }
        if !b_total.is_finite() {
            return Err(SurveyError::FieldOverflow);
        }
        let gravity = GravitySurvey::from_gravity(g)?;
        if b_total <= T::zero() {
            return Err(SurveyError::NoField);
        }
        let GravitySurvey {
            g_total,
            inclination,
            gravity_toolface,
        } = gravity;
        let g_xy = g.cross_axial();
        let b_xy = b.cross_axial();
        let azimuth = if gravity_toolface.is_none() {
            None
        } else {
            let num = (g.x * b.y - g.y * b.x) * g_total;
            let den = b.z * g_xy * g_xy - g.z * (g.x * b.x + g.y * b.y);
            // Both vanish only when B is parallel to the tool axis projected on the
            // vertical plane, i.e. the field is degenerate relative to gravity.
            // |num|, |den| ≤ |G|³·|B|: compare squares (no hypot, see `cross_axial`).
            let scale = T::vanishing() * g_xy * g_total * b_total;
            if num * num + den * den <= scale * scale {
                None
            } else {
                Some(wrap_degrees(num.arctan2(den).to_degrees()))
            }
        };
        let magnetic_toolface = if b_xy <= T::vanishing() * b_total {
            None
        } else {
            Some(wrap_degrees(b.x.arctan2(b.y).to_degrees()))
        };
        // atan2(G·B, |G×B|), not asin(G·B / |G||B|): the same angle, well
        // conditioned near ±90° and without libm's `asinf`, which works in
        // software double precision on a single-precision FPU.
        // Of the unit vectors, so no product can overflow.
        let (gu, bu) = (g * g_total.recip(), b * b_total.recip());
        let dip = gu.dot(bu).arctan2(gu.cross(bu).norm()).to_degrees();
        Ok(Self {
            g_total,
            b_total,
            inclination,
            azimuth,
            gravity_toolface,
            magnetic_toolface,
            dip,
        })
    }

    /// The toolface the probe reports: magnetic below `switch_inclination` degrees
    /// (or when the high side is undefined), gravity otherwise.
    pub fn toolface(&self, switch_inclination: T) -> Option<Toolface<T>> {
        let near_vertical = self.inclination < switch_inclination
            || self.inclination > T::of(180.0) - switch_inclination;
        match (near_vertical, self.gravity_toolface, self.magnetic_toolface) {
            (false, Some(gtf), _) => Some(Toolface::Gravity(gtf)),
            (_, _, Some(mtf)) => Some(Toolface::Magnetic(mtf)),
            (true, Some(gtf), None) => Some(Toolface::Gravity(gtf)),
            (_, None, None) => None,
        }
    }

    /// The azimuth relative to the given north, 0…360°; `None` where undefined.
    pub fn azimuth_from(&self, reference: AzimuthReference<T>) -> Option<T> {
        let az = self.azimuth?;
        Some(wrap_degrees(match reference {
            AzimuthReference::Magnetic => az,
            AzimuthReference::True { declination } => az + declination,
            AzimuthReference::Grid {
                declination,
                convergence,
            } => az + declination - convergence,
        }))
    }
}

/// What the accelerometer alone gives: the gravity half of a [`Survey`], computed
/// by the same expressions (a two-triad survey's INC, GTF and Gtotal are these).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravitySurvey<T> {
    /// `|G|`, in the gravity vector's unit.
    pub g_total: T,
    /// Inclination, 0…180°.
    pub inclination: T,
    /// Gravity (high-side) toolface, 0…360°; `None` at vertical.
    pub gravity_toolface: Option<T>,
}

impl<T: Real> GravitySurvey<T> {
    /// Inclination, toolface and magnitude of gravity `g` in the tool frame.
    pub fn from_gravity(g: Vec3<T>) -> Result<Self, SurveyError> {
        if !g.is_finite() {
            return Err(SurveyError::NonFiniteGravity);
        }
        let g_total = g.norm();
        if !g_total.is_finite() {
            return Err(SurveyError::GravityOverflow);
        }
        if g_total <= T::zero() {
            return Err(SurveyError::NoGravity);
        }
        let g_xy = g.cross_axial();
        let vertical = g_xy <= T::vanishing() * g_total;
        Ok(Self {
            g_total,
            inclination: g_xy.arctan2(g.z).to_degrees(),
            gravity_toolface: (!vertical).then(|| wrap_degrees((-g.x).arctan2(-g.y).to_degrees())),
        })
    }
}

/// A survey quantity a probe's sensor set may not measure at all: distinct from an
/// angle that is undefined at this orientation (an `Option` inside), and never a
/// zero or a NaN standing in for a number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measured<V> {
    /// The sensors measure it.
    Value(V),
    /// The probe has no triad to measure it with (an accelerometer-only probe's
    /// azimuth, Btotal, dip and magnetic toolface).
    NotMeasured,
}

impl<V> Measured<V> {
    /// The value, `None` when not measured.
    pub fn value(self) -> Option<V> {
        match self {
            Measured::Value(v) => Some(v),
            Measured::NotMeasured => None,
        }
    }

    /// True when measured.
    pub fn is_measured(&self) -> bool {
        matches!(self, Measured::Value(_))
    }
}

/// A survey station of a probe with either sensor set that surveys: both triads
/// (a [`Survey`]) or the accelerometer alone (a [`GravitySurvey`]; the magnetic
/// quantities [`Measured::NotMeasured`]). A magnetometer alone gives no
/// inclination, so there is no survey without an accelerometer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorSurvey<T> {
    /// Both triads.
    Full(Survey<T>),
    /// The accelerometer alone.
    Gravity(GravitySurvey<T>),
}

impl<T: Real> SensorSurvey<T> {
    /// The gravity half, which every sensor set that surveys has.
    pub fn gravity(&self) -> GravitySurvey<T> {
        match self {
            SensorSurvey::Full(s) => GravitySurvey {
                g_total: s.g_total,
                inclination: s.inclination,
                gravity_toolface: s.gravity_toolface,
            },
            SensorSurvey::Gravity(g) => *g,
        }
    }

    /// `|G|`.
    pub fn g_total(&self) -> T {
        self.gravity().g_total
    }

    /// Inclination, degrees.
    pub fn inclination(&self) -> T {
        self.gravity().inclination
    }

    /// Gravity toolface, degrees (`None` at vertical).
    pub fn gravity_toolface(&self) -> Option<T> {
        self.gravity().gravity_toolface
    }

    fn magnetic<V>(&self, f: impl FnOnce(&Survey<T>) -> V) -> Measured<V> {
        match self {
            SensorSurvey::Full(s) => Measured::Value(f(s)),
            SensorSurvey::Gravity(_) => Measured::NotMeasured,
        }
    }

    /// `|B|`.
    pub fn b_total(&self) -> Measured<T> {
        self.magnetic(|s| s.b_total)
    }

    /// Magnetic azimuth, degrees (`Value(None)` at vertical).
    pub fn azimuth(&self) -> Measured<Option<T>> {
        self.magnetic(|s| s.azimuth)
    }

    /// The azimuth from `reference`'s north.
    pub fn azimuth_from(&self, reference: AzimuthReference<T>) -> Measured<Option<T>> {
        self.magnetic(|s| s.azimuth_from(reference))
    }

    /// Magnetic toolface, degrees.
    pub fn magnetic_toolface(&self) -> Measured<Option<T>> {
        self.magnetic(|s| s.magnetic_toolface)
    }

    /// Dip, degrees.
    pub fn dip(&self) -> Measured<T> {
        self.magnetic(|s| s.dip)
    }

    /// The toolface reported: [`Survey::toolface`] with both triads; the gravity
    /// toolface alone for an accelerometer (none at vertical, where it has no
    /// magnetic toolface to switch to).
    pub fn toolface(&self, switch_inclination: T) -> Option<Toolface<T>> {
        match self {
            SensorSurvey::Full(s) => s.toolface(switch_inclination),
            SensorSurvey::Gravity(g) => g.gravity_toolface.map(Toolface::Gravity),
        }
    }
}
