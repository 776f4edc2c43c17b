//! Sensor classes: what a field calibration expects of an instrument's noise
//! and how well its model must be determined and must explain the shots.
//!
//! An MWD probe's fluxgates and quartz accelerometers are held to the industry
//! survey QC (2.5 mg, 300 nT, 0.45°) and the ISCWSA error model's σ; a hand-held
//! instrument with consumer MEMS parts scatters several mg in |G| and percents in
//! |B| after any calibration, so the same limits refuse every real shot set of
//! one. A class names the limits the verdict applies, and the report states it.

use super::{FieldCalOptions, SigmaLimits};
use serde::Serialize;

/// The field total the magnetometer figures of a class in relative units are
/// stated at, nT.
pub const NOMINAL_FIELD_NT: f64 = 50_000.0;

/// What kind of instrument the shots come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SensorClass {
    /// An MWD probe: fluxgates in nT, the industry QC tolerances.
    #[default]
    Mwd,
    /// A hand-held instrument with consumer MEMS parts (a cave or mine survey
    /// tool): magnetometer in any unit, its figures relative to the field total.
    ConsumerMems,
}

impl SensorClass {
    /// Its name, as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            SensorClass::Mwd => "mwd",
            SensorClass::ConsumerMems => "consumer-mems",
        }
    }

    /// The factor taking the class's magnetometer figures (noise, bias σ limit,
    /// |B| tolerance) into the shots' units at field total `b_total`: 1 for an
    /// MWD probe (nT); for consumer MEMS the figures are stated at a
    /// [`NOMINAL_FIELD_NT`] total and scale with the field, because such a
    /// magnetometer's unit is unknown until it is calibrated.
    pub fn mag_unit(self, b_total: f64) -> f64 {
        match self {
            SensorClass::Mwd => 1.0,
            SensorClass::ConsumerMems => b_total / NOMINAL_FIELD_NT,
        }
    }

    /// The class's options (order 1, 200 iterations).
    pub fn options(self) -> FieldCalOptions {
        match self {
            SensorClass::Mwd => FieldCalOptions::default(),
            SensorClass::ConsumerMems => FieldCalOptions {
                class: self,
                accel_sigma_g: CONSUMER.accel_sigma_g,
                mag_sigma_nt: CONSUMER.mag_sigma_nt,
                max_spread_deg: CONSUMER.max_spread_deg,
                limits: CONSUMER.limits,
                qc: CONSUMER.qc,
                ..FieldCalOptions::default()
            },
        }
    }
}

/// Largest deviation of a corrected shot from the reference field: beyond it
/// the model cannot explain the shot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QcTolerances {
    /// |G| from 1 g, g.
    pub g_total_g: f64,
    /// |B| from the field total, nT (for a relative class, at [`NOMINAL_FIELD_NT`]).
    pub b_total_nt: f64,
    /// Dip from the fitted dip, degrees.
    pub dip_deg: f64,
}

impl QcTolerances {
    /// The industry survey QC tolerances.
    pub const INDUSTRY: QcTolerances = QcTolerances {
        g_total_g: mwd_core::qc::INDUSTRY_G_TOTAL_G,
        b_total_nt: mwd_core::qc::INDUSTRY_B_TOTAL_NT,
        dip_deg: mwd_core::qc::INDUSTRY_DIP_DEG,
    };
}

struct ClassFigures {
    accel_sigma_g: f64,
    mag_sigma_nt: f64,
    max_spread_deg: f64,
    limits: SigmaLimits,
    qc: QcTolerances,
}

/// Consumer MEMS figures (DESIGN.md "Field calibration", sensor classes).
const CONSUMER: ClassFigures = ClassFigures {
    accel_sigma_g: 2e-3,
    mag_sigma_nt: 150.0,
    max_spread_deg: 2.0,
    limits: SigmaLimits {
        angle_deg: 0.5,
        non_orthogonality: 1e-2,
        accel_relative_scale: 5e-3,
        mag_relative_scale: 1e-2,
        accel_bias_g: 5e-3,
        mag_bias_nt: 500.0,
        dip_deg: 0.5,
    },
    qc: QcTolerances {
        g_total_g: 0.015,
        b_total_nt: 500.0,
        dip_deg: 1.0,
    },
};
