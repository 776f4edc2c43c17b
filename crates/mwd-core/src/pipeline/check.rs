//! The last stage: survey angles from the corrected vectors, and their QC against
//! the reference field. The one place survey and QC are put together, for the
//! probe, the firmware, `mwd-calib survey` and the fit report alike.

use crate::{Qc, QcLimits, Real, ReferenceField, Survey, SurveyError, Vec3};

/// What surveys are checked against: the reference field and the tolerances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurveyCheck<T> {
    /// The expected field (|G|; |B| and dip when known).
    pub reference: ReferenceField<T>,
    /// The allowed deviations.
    pub limits: QcLimits<T>,
}

impl<T: Real> SurveyCheck<T> {
    /// Gravity 1 g, no magnetic reference yet, industry tolerances: what a probe
    /// checks before it is told its field.
    pub fn gravity_only() -> Self {
        Self {
            reference: ReferenceField::gravity_only(),
            limits: QcLimits::industry(),
        }
    }

    /// The survey of corrected `gravity` and `field`, and its QC.
    pub fn survey(&self, gravity: Vec3<T>, field: Vec3<T>) -> Result<Checked<T>, SurveyError> {
        let survey = Survey::from_vectors(gravity, field)?;
        Ok(Checked {
            qc: self.qc(&survey),
            survey,
        })
    }

    /// The QC of a survey made from this stage's vectors (for a caller that keeps
    /// the survey where it is: the firmware, where a copy of [`Checked`] per sample
    /// costs a hundred instructions).
    #[inline]
    pub fn qc(&self, survey: &Survey<T>) -> Qc<T> {
        Qc::check(survey, &self.reference, &self.limits)
    }
}

/// A survey with its QC verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checked<T> {
    /// The angles and magnitudes.
    pub survey: Survey<T>,
    /// Its checks against the reference field.
    pub qc: Qc<T>,
}
