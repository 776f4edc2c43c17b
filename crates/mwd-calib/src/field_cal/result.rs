//! What a field calibration gives: the model with σ per parameter, the fitted
//! field, and the shots before and after.

use super::class::{QcTolerances, SensorClass};
use super::quality::{Anomaly, RunQuality, ShotQuality, Uniformity};
use crate::fit::Parameter;
use mwd_core::blob::Sensor;
use mwd_core::ProbeModel;
use serde::{Serialize, Serializer};
use std::fmt;

/// A parameter of the field calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldParameter {
    /// A triad's model parameter.
    Triad {
        /// The triad.
        sensor: Sensor,
        /// The parameter, named as in the stand fit.
        parameter: Parameter,
    },
    /// The local dip, degrees.
    Dip,
}

impl fmt::Display for FieldParameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FieldParameter::Triad { sensor, parameter } => write!(f, "{sensor} {parameter}"),
            FieldParameter::Dip => f.write_str("dip_deg"),
        }
    }
}

impl Serialize for FieldParameter {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl FieldParameter {
    /// The unit of its value.
    pub fn unit(self) -> &'static str {
        match self {
            FieldParameter::Triad { sensor, parameter } => parameter.unit(sensor),
            FieldParameter::Dip => "°",
        }
    }

    /// What shots would determine it better.
    pub fn advice(self) -> &'static str {
        use Parameter as P;
        match self {
            FieldParameter::Triad {
                sensor: Sensor::Accelerometer,
                parameter: P::Beta | P::Gamma,
            } => {
                "the tilt of the tool axis comes from roll runs: add a run of 8 shots at one pointing \
                 direction away from vertical, rolled through a full turn (same `run` value)"
            }
            FieldParameter::Triad {
                sensor: Sensor::Magnetometer,
                parameter: P::Alpha | P::Beta | P::Gamma,
            } => {
                "the magnetometer's alignment comes from dip constancy and roll runs: add shots in \
                 pointing directions of other azimuths and inclinations, or a roll run"
            }
            FieldParameter::Triad { .. } => {
                "bias, scale and non-orthogonality come from magnitude constancy: add shots in more \
                 pointing directions (up and down, several azimuths) at several toolfaces"
            }
            FieldParameter::Dip => {
                "the dip comes from shots whose gravity and field differ in direction: add shots in \
                 other pointing directions"
            }
        }
    }
}

/// One estimated parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FieldEstimate {
    /// Which.
    pub name: FieldParameter,
    /// Value, in [`FieldParameter::unit`].
    pub value: f64,
    /// One standard deviation from the Jacobian.
    pub sigma: f64,
}

/// The field the shots were fitted in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FittedField {
    /// Total field, nT: the reference, or (no reference) the total in the
    /// magnetometer's nominal scale, its mean axis gain taken as 1; as good as that
    /// scale, which no shot set can check.
    pub b_total: f64,
    /// Whether `b_total` was estimated (no reference given).
    pub b_total_estimated: bool,
    /// The local dip the shots give, degrees.
    pub dip: f64,
    /// Its σ, degrees.
    pub dip_sigma: f64,
    /// The reference dip, if given, degrees.
    pub dip_reference: Option<f64>,
}

/// The instrument class a field calibration was judged by, with its figures in
/// the shots' units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClassApplied {
    /// The class.
    pub class: SensorClass,
    /// Accelerometer noise, g.
    pub accel_sigma_g: f64,
    /// Magnetometer noise, in the shots' units.
    pub mag_sigma_nt: f64,
    /// QC tolerances, the |B| one in the shots' units.
    pub qc: QcTolerances,
    /// Largest RMS pointing spread of a run, degrees.
    pub max_spread_deg: f64,
    /// The factor from the class's magnetometer figures to the shots' units.
    pub mag_unit: f64,
}

/// A field calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldCal {
    /// The instrument class and its figures as applied.
    pub class: ClassApplied,
    /// The fitted sensor model (accelerometer α = 0: toolface is read from its x axis).
    pub model: ProbeModel<f64>,
    /// Every fitted model parameter with σ, the dip last.
    pub parameters: Vec<FieldEstimate>,
    /// The field.
    pub field: FittedField,
    /// Per roll run: direction and pointing spread before and after.
    pub runs: Vec<RunQuality>,
    /// Per shot, after correction.
    pub shots: Vec<ShotQuality>,
    /// |G|, |B| and dip over all shots, uncorrected (raw read as g and nT).
    pub before: Uniformity,
    /// The same, corrected.
    pub after: Uniformity,
    /// Shots that look anomalous after correction, with the reasons.
    pub anomalous: Vec<Anomaly>,
    /// Condition number of the model parameters' (column-scaled) information.
    pub condition: f64,
    /// RMS of the weighted residuals (≈ 1 when the noise weights are right).
    pub rms_weighted: f64,
    /// Residual degrees of freedom.
    pub degrees_of_freedom: usize,
    /// Levenberg–Marquardt iterations.
    pub iterations: u64,
    /// Why the blob should not be written (empty when the fit is plausible).
    pub implausible: Vec<String>,
    /// Concerns that did not stop the fit.
    pub warnings: Vec<String>,
}

impl FieldCal {
    /// Whether the fit is plausible enough to write.
    pub fn plausible(&self) -> bool {
        self.implausible.is_empty()
    }
}
