//! The certificate's data, as its JSON holds it: identity and digests, the
//! reference field, coefficients with σ, each position before and after, the
//! verdict, the ISCWSA terms and a temperature model's section.

use crate::fit::Parameter;
use crate::report::AngleErrors;
use mwd_core::Axis;
use serde::{Deserialize, Serialize};

/// The certificate format's version; a changed layout is a new version. Version 2
/// added the temperature model ([`Thermal`]) and each position's temperature and
/// plateau; version 3 the shop's signature ([`CertificateSignature`]) and a
/// single-temperature certificate's position temperatures (the stand's, so its
/// coefficients are compared at their own temperature). Versions 1 and 2 are
/// still read.
pub const CERTIFICATE_VERSION: u32 = 3;

/// The shop's Ed25519 signature of a certificate: over
/// [`crate::sign::certificate_message`], the canonical JSON of the certificate
/// without this field, so any edit of any number breaks it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CertificateSignature {
    /// `ed25519`.
    pub algorithm: String,
    /// The key id: the first 8 bytes of SHA-256 of the raw public key, hex (as a
    /// signed blob's block names its key).
    pub key_id: String,
    /// The 64-byte signature, hex.
    pub value: String,
}

/// The oldest version still read.
pub const OLDEST_READABLE_VERSION: u32 = 1;

/// Where a reference-field value came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// The stand file's `# key = value` metadata.
    File,
    /// A command-line flag.
    Flag,
    /// Neither (only the declination may be absent).
    None,
}

/// A file the certificate covers, with its digest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileDigest {
    /// The name as given.
    pub name: String,
    /// SHA-256, lowercase hex.
    pub sha256: String,
    /// Its length in bytes.
    pub bytes: u64,
}

/// The software that made the certificate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Software {
    /// Program name.
    pub name: String,
    /// Its version.
    pub version: String,
}

impl Software {
    /// mwd-calib, at this version (the tool and the library share it).
    pub fn mwd_calib() -> Self {
        Self {
            name: "mwd-calib".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }
}

/// Who, what and when.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// The probe id (user input: renderers escape it).
    pub probe_id: String,
    /// The calibration stand's id, when given.
    pub stand_id: Option<String>,
    /// The operator, when given.
    pub operator: Option<String>,
    /// The fit time, RFC 3339 UTC.
    pub fit_time: String,
    /// The fit time, Unix seconds (as in the blob).
    pub fit_time_unix: u64,
    /// The software.
    pub software: Software,
    /// The stand files fitted.
    pub inputs: Vec<FileDigest>,
    /// The stand profile the inputs were read through, when one was (absent
    /// otherwise, so a certificate without one is as before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<FileDigest>,
    /// The schedule of a time-series log, when one was used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<FileDigest>,
    /// The coefficient blob.
    pub blob: FileDigest,
    /// Whether the blob was written (a failed fit's is not, without `--force`).
    pub blob_written: bool,
    /// Linearization order.
    pub order: usize,
    /// `refined` or `paper`.
    pub method: String,
}

/// The reference field the probe was calibrated against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceField {
    /// Total field, nT.
    pub total_nt: f64,
    /// Dip, degrees, positive down.
    pub dip_deg: f64,
    /// Declination, degrees (checked, not used: the stand is magnetic).
    pub declination_deg: Option<f64>,
    /// Where the total came from.
    pub total_source: Source,
    /// Where the dip came from.
    pub dip_source: Source,
    /// Where the declination came from.
    pub declination_source: Source,
    /// The local dip the stand data give, degrees.
    pub fitted_dip_deg: f64,
}

/// What the stand positions covered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StandDesign {
    /// Positions (after averaging samples).
    pub positions: usize,
    /// Data rows read.
    pub rows: usize,
    /// Smallest reference inclination, degrees.
    pub inc_min_deg: f64,
    /// Largest reference inclination, degrees.
    pub inc_max_deg: f64,
    /// Toolface (high side) quadrants with at least one position: 0 for
    /// [0°, 90°), 1 for [90°, 180°), 2 for [180°, 270°), 3 for [270°, 360°).
    pub toolface_quadrants: Vec<u8>,
}

/// One fitted coefficient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coefficient {
    /// Its name (`x.c0`, `w_xy`, `alpha_deg` …).
    pub name: String,
    /// What it does.
    pub meaning: String,
    /// Value.
    pub value: f64,
    /// 1σ, when the fit gives one.
    pub sigma: Option<f64>,
    /// Unit of value and σ.
    pub unit: String,
}

/// One triad's coefficients.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Triad {
    /// `accelerometer` or `magnetometer`.
    pub sensor: String,
    /// Full scale per axis x, y, z (raw units), the normalization of `r`.
    pub full_scale: [f64; 3],
    /// The coefficients.
    pub coefficients: Vec<Coefficient>,
}

/// Angle errors of a position, degrees (measured − reference).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Deltas {
    /// ΔINC.
    pub inc_deg: f64,
    /// ΔAZ (`null` near vertical).
    pub azi_deg: Option<f64>,
    /// ΔGTF (`null` near vertical).
    pub gtf_deg: Option<f64>,
}

impl From<AngleErrors> for Deltas {
    fn from(e: AngleErrors) -> Self {
        Self {
            inc_deg: e.inc,
            azi_deg: e.azi,
            gtf_deg: e.hs,
        }
    }
}

/// One stand position, before and after the correction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Position {
    /// Position id.
    pub pos: String,
    /// Reference inclination, degrees.
    pub inc_ref_deg: f64,
    /// Reference azimuth (magnetic), degrees.
    pub azi_ref_deg: f64,
    /// Reference high side, degrees.
    pub hs_ref_deg: f64,
    /// Errors uncorrected.
    pub before: Option<Deltas>,
    /// Errors corrected.
    pub after: Option<Deltas>,
    /// Corrected Gtotal − 1 g, mg.
    pub dg_mg: Option<f64>,
    /// Corrected Btotal − reference, nT.
    pub db_nt: Option<f64>,
    /// Corrected dip − reference, degrees.
    pub ddip_deg: Option<f64>,
    /// QC of the corrected survey.
    pub qc_pass: bool,
    /// The position's temperature, °C, at which the thermal model corrected it
    /// (thermal certificates only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temp_c: Option<f64>,
    /// Its plateau, an index into [`Thermal::plateaus`] (thermal certificates only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau: Option<usize>,
}

/// The verdict and what set it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// Pass or fail.
    pub pass: bool,
    /// Allowed |ΔINC|, degrees.
    pub spec_inc_deg: f64,
    /// Allowed |ΔAZ|, degrees.
    pub spec_azi_deg: f64,
    /// Max |ΔINC| after, degrees.
    pub max_inc_deg: f64,
    /// The position of that maximum.
    pub max_inc_position: Option<String>,
    /// Max |ΔAZ| after, degrees.
    pub max_azi_deg: f64,
    /// The position of that maximum.
    pub max_azi_position: Option<String>,
    /// RMS ΔINC after, degrees.
    pub rms_inc_deg: f64,
    /// RMS ΔAZ after, degrees.
    pub rms_azi_deg: f64,
    /// Positions failing QC after correction.
    pub qc_failures: usize,
    /// Why the stand data disagree with the reference field (empty: they agree).
    pub field_failures: Vec<String>,
}

/// One ISCWSA error term: the probe's predicted 1σ beside the model's standard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorTerm {
    /// The ISCWSA MWD name (`ABXY` …).
    pub name: String,
    /// What it is.
    pub description: String,
    /// Unit of both magnitudes.
    pub unit: String,
    /// Predicted from the fit's σ (`null` without σ).
    pub predicted: Option<f64>,
    /// The ISCWSA MWD model's standard magnitude.
    pub standard: f64,
    /// How `predicted` was derived, one line.
    pub derivation: String,
}

/// The whole certificate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// Format version, [`CERTIFICATE_VERSION`].
    pub version: u32,
    /// Identity.
    pub identity: Identity,
    /// The reference field.
    pub reference_field: ReferenceField,
    /// The stand design.
    pub stand_design: StandDesign,
    /// Accelerometer, then magnetometer.
    pub triads: Vec<Triad>,
    /// Before/after per position.
    pub positions: Vec<Position>,
    /// The verdict.
    pub verdict: Verdict,
    /// ISCWSA error terms.
    pub error_terms: Vec<ErrorTerm>,
    /// The fit's warnings.
    pub warnings: Vec<String>,
    /// The temperature model, for a fit over temperature plateaus (absent for a
    /// single-temperature fit). `triads` then holds its τ⁰ coefficients, the model
    /// at the reference temperature, and `error_terms` follow from their σ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<Thermal>,
    /// The shop's signature (version 3; absent when unsigned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signature: Option<CertificateSignature>,
}

/// The degree in τ of each parameter group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ThermalDegrees {
    /// Offsets `c0`.
    pub offsets: usize,
    /// Scales `c1`.
    pub scales: usize,
    /// Higher terms `c2`, `c3`.
    pub higher: usize,
    /// Non-orthogonality.
    pub non_orthogonality: usize,
    /// Misalignment.
    pub misalignment: usize,
}

impl ThermalDegrees {
    /// The degree of the group a coefficient named `name` belongs to.
    pub fn of(&self, name: &str) -> Option<usize> {
        Some(match parameter_named(name)? {
            Parameter::Coefficient { power: 0, .. } => self.offsets,
            Parameter::Coefficient { power: 1, .. } => self.scales,
            Parameter::Coefficient { .. } => self.higher,
            Parameter::WXy | Parameter::WXz | Parameter::WYz => self.non_orthogonality,
            Parameter::Alpha | Parameter::Beta | Parameter::Gamma => self.misalignment,
            Parameter::LocalDip => return None,
        })
    }
}

/// One parameter's drift: `value(T) = Σ terms[k]·τ^k`, `τ = (T − reference) / half`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriftCoefficient {
    /// The parameter (`x.c0` …, as in [`Coefficient::name`]).
    pub name: String,
    /// What it does.
    pub meaning: String,
    /// Unit of every term and σ (per τ^k).
    pub unit: String,
    /// Its group's degree.
    pub degree: usize,
    /// The terms τ⁰…τ^degree, as the blob stores them (τ¹ and up rounded to `f32`).
    pub terms: Vec<f64>,
    /// Their 1σ.
    pub sigmas: Vec<f64>,
}

/// One triad's temperature model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThermalTriad {
    /// `accelerometer` or `magnetometer`.
    pub sensor: String,
    /// Full scale per axis (as in [`Triad::full_scale`]).
    pub full_scale: [f64; 3],
    /// Every parameter's drift.
    pub coefficients: Vec<DriftCoefficient>,
}

/// A plateau's own (single-temperature) fit of one parameter, at the thermal
/// model's full scale: the drift picture's points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateauCoefficient {
    /// `accelerometer` or `magnetometer`.
    pub sensor: String,
    /// The parameter.
    pub name: String,
    /// Value.
    pub value: f64,
    /// 1σ.
    pub sigma: Option<f64>,
}

/// One temperature plateau: before and after, and its own fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plateau {
    /// Mean temperature of its positions, °C.
    pub temp_c: f64,
    /// Coldest position, °C.
    pub min_c: f64,
    /// Warmest position, °C.
    pub max_c: f64,
    /// Its positions.
    pub positions: usize,
    /// Max |ΔINC| uncorrected, degrees.
    pub before_max_inc_deg: f64,
    /// Max |ΔAZ| uncorrected, degrees.
    pub before_max_azi_deg: f64,
    /// Max |ΔINC| of the plateau's own fit at its positions, degrees.
    pub own_max_inc_deg: f64,
    /// Max |ΔAZ| of the plateau's own fit, degrees.
    pub own_max_azi_deg: f64,
    /// Max |ΔINC| of the temperature model, degrees.
    pub max_inc_deg: f64,
    /// Max |ΔAZ| of the temperature model, degrees.
    pub max_azi_deg: f64,
    /// Its own fit's coefficients.
    pub coefficients: Vec<PlateauCoefficient>,
}

/// One plateau left out of the fit and surveyed by the model of the others.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeldOut {
    /// Its temperature, °C.
    pub temp_c: f64,
    /// Positions surveyed.
    pub positions: usize,
    /// Between the others (an end plateau is outside their range: clamped).
    pub interior: bool,
    /// Max |ΔINC|, degrees.
    pub max_inc_deg: f64,
    /// Max |ΔAZ| over INC 5…175°, degrees.
    pub max_azi_deg: f64,
    /// RMS pointing error √(ΔINC² + (sin INC·ΔAZ)²), degrees.
    pub rms_pointing_deg: f64,
}

/// The leave-one-plateau-out check of one degree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossValidation {
    /// The degree (every group).
    pub degree: usize,
    /// Each plateau left out, coldest first.
    pub held_out: Vec<HeldOut>,
    /// RMS pointing error over the interior plateaus, degrees.
    pub score_deg: Option<f64>,
}

/// The temperature model of a fit over plateaus.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Thermal {
    /// The calibrated range, °C: the model is clamped outside it.
    pub range_c: [f64; 2],
    /// τ = 0, the middle of the range, °C: `triads` holds the model here.
    pub reference_temp_c: f64,
    /// Half the range, °C (τ = ±1 at its ends).
    pub half_range_c: f64,
    /// Degrees per group.
    pub degrees: ThermalDegrees,
    /// How they were chosen, in words.
    pub degree_choice: String,
    /// The leave-one-plateau-out cross-validation (empty when it was skipped or
    /// the plateaus cannot test a degree).
    pub cross_validation: Vec<CrossValidation>,
    /// Accelerometer, then magnetometer.
    pub triads: Vec<ThermalTriad>,
    /// The plateaus, coldest first.
    pub plateaus: Vec<Plateau>,
    /// The plateau of the verdict's largest |ΔINC|.
    pub max_inc_plateau: Option<usize>,
    /// The plateau of the verdict's largest |ΔAZ|.
    pub max_azi_plateau: Option<usize>,
}

/// What the caller knows that the report does not.
#[derive(Debug, Clone)]
pub struct Context {
    /// Stand id.
    pub stand_id: Option<String>,
    /// Operator.
    pub operator: Option<String>,
    /// Fit time, RFC 3339.
    pub fit_time: String,
    /// Fit time, Unix seconds.
    pub fit_time_unix: u64,
    /// The software.
    pub software: Software,
    /// The input files.
    pub inputs: Vec<FileDigest>,
    /// The profile, when one was used.
    pub profile: Option<FileDigest>,
    /// The schedule, when one was used.
    pub schedule: Option<FileDigest>,
    /// The blob.
    pub blob: FileDigest,
    /// Whether it was written.
    pub blob_written: bool,
    /// Sources of total, dip, declination.
    pub sources: [Source; 3],
    /// Declination, degrees.
    pub declination_deg: Option<f64>,
}

/// Every parameter name a certificate's coefficient can have.
pub(crate) fn parameter_named(name: &str) -> Option<Parameter> {
    let mut all = vec![
        Parameter::WXy,
        Parameter::WXz,
        Parameter::WYz,
        Parameter::Alpha,
        Parameter::Beta,
        Parameter::Gamma,
        Parameter::LocalDip,
    ];
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        for power in 0..4 {
            all.push(coef(axis, power));
        }
    }
    all.into_iter().find(|p| p.to_string() == name)
}

/// A linearization coefficient's parameter.
pub(super) fn coef(axis: Axis, power: u8) -> Parameter {
    Parameter::Coefficient { axis, power }
}
