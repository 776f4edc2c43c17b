//! Quality control of a survey against the reference field: a survey whose
//! magnitudes or dip disagree with the local field was taken in magnetic
//! interference, with the probe moving, or with a faulty sensor.

use crate::{Real, Survey};

/// The field a survey is checked against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceField<T> {
    /// Expected `|G|` (1 in g).
    pub gravity: T,
    /// Expected `|B|`, nT; `None` to skip the Btotal check.
    pub b_total: Option<T>,
    /// Expected dip, degrees; `None` to skip the dip check.
    pub dip: Option<T>,
}

/// Allowed deviations from the reference field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QcLimits<T> {
    /// Allowed `| |G| − gravity |`, in the gravity unit.
    pub g_total: T,
    /// Allowed `| |B| − b_total |`, nT.
    pub b_total: T,
    /// Allowed `| dip − reference |`, degrees.
    pub dip: T,
}

impl<T: Real> QcLimits<T> {
    /// Industry tolerances (DESIGN.md): 2.5 mg, 300 nT, 0.45°, with gravity in g.
    pub fn industry() -> Self {
        Self {
            g_total: T::of(0.0025),
            b_total: T::of(300.0),
            dip: T::of(0.45),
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

    /// True when every check that was made passes.
    pub fn pass(&self) -> bool {
        self.g_total.pass && self.b_total.is_none_or(|c| c.pass) && self.dip.is_none_or(|c| c.pass)
    }
}
