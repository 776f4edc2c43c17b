//! Quality control of a survey against the reference field: a survey whose
//! magnitudes or dip disagree with the local field was taken in magnetic
//! interference, with the probe moving, or with a faulty sensor.

use crate::{GravitySurvey, Real, SensorSurvey, Survey};

/// The field a survey is checked against. Built only by [`ReferenceField::new`] (or
/// [`ReferenceField::gravity_only`]), so every one in use has been checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceField<T> {
    /// Expected `|G|` (1 in g).
    pub(crate) gravity: T,
    /// Expected `|B|`, nT; `None` to skip the Btotal check.
    pub(crate) b_total: Option<T>,
    /// Expected dip, degrees; `None` to skip the dip check.
    pub(crate) dip: Option<T>,
}

/// Industry tolerance on | |G| − 1 g |, g (the one place this number is written).
pub const INDUSTRY_G_TOTAL_G: f64 = 0.0025;
/// Industry tolerance on | |B| − reference |, nT.
pub const INDUSTRY_B_TOTAL_NT: f64 = 300.0;
/// Industry tolerance on | dip − reference |, degrees.
pub const INDUSTRY_DIP_DEG: f64 = 0.45;

/// Allowed deviations from the reference field. Built only by [`QcLimits::new`] or
/// [`QcLimits::industry`], so every one in use is finite and ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QcLimits<T> {
    /// Allowed `| |G| − gravity |`, in the gravity unit.
    pub(crate) g_total: T,
    /// Allowed `| |B| − b_total |`, nT.
    pub(crate) b_total: T,
    /// Allowed `| dip − reference |`, degrees.
    pub(crate) dip: T,
}

/// Why a reference field or a set of QC limits was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum QcError {
    /// The reference gravity is not a finite number above zero.
    #[error("reference gravity must be a finite number above 0")]
    Gravity,
    /// The reference total field is not a finite number above zero.
    #[error("reference total field (field-total) must be a finite number of nT above 0")]
    FieldTotal,
    /// The reference dip is not finite or outside −90…90°.
    #[error("reference dip must be a finite angle within -90…90 degrees")]
    Dip,
    /// A tolerance is not a finite number ≥ 0.
    #[error("the {0} tolerance must be a finite number ≥ 0")]
    Tolerance(QcQuantity),
}

/// Which of the three QC quantities a [`QcError::Tolerance`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QcQuantity {
    /// Gtotal.
    GTotal,
    /// Btotal.
    BTotal,
    /// Dip.
    Dip,
}

impl core::fmt::Display for QcQuantity {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            QcQuantity::GTotal => "Gtotal",
            QcQuantity::BTotal => "Btotal",
            QcQuantity::Dip => "dip",
        })
    }
}

impl<T: Real> ReferenceField<T> {
    /// A checked reference field: `gravity` finite and > 0; `b_total`, when given,
    /// finite and > 0 nT; `dip`, when given, finite and within −90…90°. Every
    /// command that takes a reference builds it here, so all refuse the same.
    pub fn new(gravity: T, b_total: Option<T>, dip: Option<T>) -> Result<Self, QcError> {
        let positive = |v: T| v.is_finite() && v > T::zero();
        if !positive(gravity) {
            return Err(QcError::Gravity);
        }
        if b_total.is_some_and(|b| !positive(b)) {
            return Err(QcError::FieldTotal);
        }
        if dip.is_some_and(|d| !(d.is_finite() && d.abs() <= T::of(90.0))) {
            return Err(QcError::Dip);
        }
        Ok(Self {
            gravity,
            b_total,
            dip,
        })
    }
}

impl<T: Real> ReferenceField<T> {
    /// Gravity `1` (g), and no magnetic reference: only |G| is checked.
    pub fn gravity_only() -> Self {
        Self {
            gravity: T::one(),
            b_total: None,
            dip: None,
        }
    }

    /// Expected `|G|`.
    pub fn gravity(&self) -> T {
        self.gravity
    }

    /// Expected `|B|`, nT, when known.
    pub fn b_total(&self) -> Option<T> {
        self.b_total
    }

    /// Expected dip, degrees, when known.
    pub fn dip(&self) -> Option<T> {
        self.dip
    }
}

impl<T: Real> QcLimits<T> {
    /// Allowed `| |G| − gravity |`, in the gravity unit.
    pub fn g_total(&self) -> T {
        self.g_total
    }

    /// Allowed `| |B| − b_total |`, nT.
    pub fn b_total(&self) -> T {
        self.b_total
    }

    /// Allowed `| dip − reference |`, degrees.
    pub fn dip(&self) -> T {
        self.dip
    }
}

impl<T: Real> QcLimits<T> {
    /// Checked limits: each finite and ≥ 0 (in the gravity unit, nT, degrees).
    pub fn new(g_total: T, b_total: T, dip: T) -> Result<Self, QcError> {
        for (v, q) in [
            (g_total, QcQuantity::GTotal),
            (b_total, QcQuantity::BTotal),
            (dip, QcQuantity::Dip),
        ] {
            if !(v.is_finite() && v >= T::zero()) {
                return Err(QcError::Tolerance(q));
            }
        }
        Ok(Self {
            g_total,
            b_total,
            dip,
        })
    }

    /// Industry tolerances (docs/DESIGN.md, "QC"): 2.5 mg, 300 nT, 0.45°, with
    /// gravity in g.
    pub fn industry() -> Self {
        Self {
            g_total: T::of(INDUSTRY_G_TOTAL_G),
            b_total: T::of(INDUSTRY_B_TOTAL_NT),
            dip: T::of(INDUSTRY_DIP_DEG),
        }
    }
}

/// One QC check: the deviation and whether it is within its limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Check<T> {
    /// Measured minus reference.
    pub deviation: T,
    /// `|deviation| ≤ limit`.
    pub pass: bool,
}

impl<T: Real> Check<T> {
    fn new(measured: T, reference: T, limit: T) -> Self {
        let deviation = measured - reference;
        Self {
            deviation,
            pass: deviation.abs() <= limit,
        }
    }
}

/// The QC verdict of one survey. A check is `None` when its reference is unknown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Qc<T> {
    /// Gtotal check.
    pub g_total: Check<T>,
    /// Btotal check.
    pub b_total: Option<Check<T>>,
    /// Dip check.
    pub dip: Option<Check<T>>,
}

impl<T: Real> Qc<T> {
    /// Checks `survey` against `reference` within `limits`.
    pub fn check(survey: &Survey<T>, reference: &ReferenceField<T>, limits: &QcLimits<T>) -> Self {
        Self {
            g_total: Check::new(survey.g_total, reference.gravity, limits.g_total),
            b_total: reference
                .b_total
                .map(|b| Check::new(survey.b_total, b, limits.b_total)),
            dip: reference.dip.map(|d| Check::new(survey.dip, d, limits.dip)),
        }
    }

    /// Checks an accelerometer-only survey: Gtotal alone (Btotal and dip are not
    /// measured, so their checks are `None` whatever the reference knows).
    pub fn check_gravity(
        survey: &GravitySurvey<T>,
        reference: &ReferenceField<T>,
        limits: &QcLimits<T>,
    ) -> Self {
        Self {
            g_total: Check::new(survey.g_total, reference.gravity, limits.g_total),
            b_total: None,
            dip: None,
        }
    }

    /// Checks a survey of either sensor set ([`Qc::check`], [`Qc::check_gravity`]).
    pub fn check_sensors(
        survey: &SensorSurvey<T>,
        reference: &ReferenceField<T>,
        limits: &QcLimits<T>,
    ) -> Self {
        match survey {
            SensorSurvey::Full(s) => Self::check(s, reference, limits),
            SensorSurvey::Gravity(g) => Self::check_gravity(g, reference, limits),
        }
    }

    /// True when every check that was made passes.
    pub fn pass(&self) -> bool {
        self.g_total.pass && self.b_total.is_none_or(|c| c.pass) && self.dip.is_none_or(|c| c.pass)
    }
}
