//! The calibration certificate's data: what leaves the shop with a probe. One
//! serde structure ([`Certificate`], `version` [`CERTIFICATE_VERSION`]) holds every
//! number a certificate shows, so the JSON certificate and the HTML one (rendered
//! from this data only, by the CLI) can never disagree.
//!
//! It is built from a fit's [`FitReport`] and what only the caller knows
//! ([`Context`]: stand id, operator, fit time, input files' SHA-256, the blob's
//! SHA-256 and where the reference field came from).
//!
//! # ISCWSA error terms
//!
//! The fit's parameter σ (the refinement's cluster-robust covariance, with the
//! accelerometer's carried into the magnetometer's: docs/DESIGN.md "Parameter
//! uncertainty", checked by a Monte Carlo) is what remains uncertain in the probe's correction:
//! the probe's predicted 1σ *residual* sensor errors. They are given under the
//! ISCWSA MWD model's names (Williamson, SPE-67616), beside that model's standard
//! magnitudes. The model's correction per triad is `true = R·N·p(raw/full_scale)`
//! with `p = c0 + c1·r + c2·r² + c3·r³` on the normalized reading `r`, so:
//!
//! | term | unit | from the fit | standard |
//! |---|---|---|---|
//! | `ABXY` | m/s² | mean of σ(`x.c0`), σ(`y.c0`) of the accelerometer (g) × 9.80665 | 0.004 |
//! | `ABZ` | m/s² | σ(`z.c0`) of the accelerometer (g) × 9.80665 | 0.004 |
//! | `ASXY` | – | mean of σ(`c1`)/\|`c1`\| over x, y of the accelerometer | 5e-4 |
//! | `ASZ` | – | σ(`z.c1`)/\|`z.c1`\| of the accelerometer | 5e-4 |
//! | `MBXY` | nT | mean of σ(`x.c0`), σ(`y.c0`) of the magnetometer | 70 |
//! | `MBZ` | nT | σ(`z.c0`) of the magnetometer | 70 |
//! | `MSXY` | – | mean of σ(`c1`)/\|`c1`\| over x, y of the magnetometer | 1.6e-3 |
//! | `MSZ` | – | σ(`z.c1`)/\|`z.c1`\| of the magnetometer | 1.6e-3 |
//! | `MX` | ° | mean of σ(γ) (about x) of both triads | 0.1 |
//! | `MY` | ° | mean of σ(β) (about y) of both triads | 0.1 |
//!
//! `c0` is the bias in the triad's output unit (g, nT), added before the
//! non-orthogonality `N` and the rotation `R`, both within 1e-3 of the identity for
//! a usable probe, so its σ is the bias σ of the corrected axis. `c1` is the output
//! per full scale of the normalized reading, so σ(`c1`)/`c1` is the relative scale
//! σ. β and γ tilt the triad's z axis off the tool axis (the misalignment the
//! ISCWSA terms describe); α, about the tool axis, is a toolface offset with no
//! effect on inclination or azimuth and has no term. A fit without σ
//! (`--method paper`) has no predicted terms (`predicted` is `null`).

mod thermal;

pub use thermal::build_thermal;

use crate::fit::{Parameter, ProbeFit, TriadFit};
use crate::report::{AngleErrors, FitReport, Stats};
use crate::Sensor;
use mwd_core::Axis;
use serde::{Deserialize, Serialize};

/// The certificate format's version; a changed layout is a new version. Version 2
/// added the temperature model ([`Thermal`]) and each position's temperature and
/// plateau; a version-1 certificate (single temperature) is still read.
pub const CERTIFICATE_VERSION: u32 = 2;

/// The oldest version still read.
pub const OLDEST_READABLE_VERSION: u32 = 1;

/// Standard gravity, m/s² per g: the ISCWSA accelerometer terms are in m/s².
pub const STANDARD_GRAVITY: f64 = 9.80665;

pub use crate::digest::sha256_hex;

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

fn triad(sensor: Sensor, t: &TriadFit) -> Triad {
    Triad {
        sensor: sensor.to_string(),
        full_scale: t.model.axes.map(|a| a.full_scale),
        coefficients: t
            .parameters
            .iter()
            .map(|p| Coefficient {
                name: p.name.to_string(),
                meaning: p.name.meaning().to_string(),
                value: p.value,
                sigma: p.sigma,
                unit: p.name.unit(sensor).to_string(),
            })
            .collect(),
    }
}

/// A parameter's (value, σ) in a triad's fit.
fn param(t: &TriadFit, name: Parameter) -> Option<(f64, f64)> {
    t.parameters
        .iter()
        .find(|p| p.name == name)
        .and_then(|p| Some((p.value, p.sigma?)))
}

fn coef(axis: Axis, power: u8) -> Parameter {
    Parameter::Coefficient { axis, power }
}

/// The mean of the values, `None` when any is missing.
fn mean(v: &[Option<f64>]) -> Option<f64> {
    let s: Option<Vec<f64>> = v.iter().copied().collect();
    let s = s?;
    if s.is_empty() {
        return None;
    }
    Some(s.iter().sum::<f64>() / s.len() as f64)
}

/// The ISCWSA terms from the fit's σ (the mapping is in the module docs).
pub fn error_terms(fit: &ProbeFit) -> Vec<ErrorTerm> {
    terms_from(|sensor, name| match sensor {
        Sensor::Accelerometer => param(&fit.accelerometer, name),
        Sensor::Magnetometer => param(&fit.magnetometer, name),
    })
}

/// The ISCWSA terms from a lookup of each triad's parameter (value, σ): the one
/// mapping for a fit and for a saved certificate's coefficients.
fn terms_from(p: impl Fn(Sensor, Parameter) -> Option<(f64, f64)>) -> Vec<ErrorTerm> {
    let (a, m) = (Sensor::Accelerometer, Sensor::Magnetometer);
    let bias_sigma = |t, axis| p(t, coef(axis, 0)).map(|(_, s)| s);
    let scale_sigma =
        |t, axis| p(t, coef(axis, 1)).and_then(|(v, s)| (v != 0.0).then(|| s / v.abs()));
    let g = STANDARD_GRAVITY;
    let term =
        |name: &str, description: &str, unit: &str, predicted, standard, derivation: &str| {
            ErrorTerm {
                name: name.into(),
                description: description.into(),
                unit: unit.into(),
                predicted,
                standard,
                derivation: derivation.into(),
            }
        };
    let angle = |q| mean(&[p(a, q).map(|(_, s)| s), p(m, q).map(|(_, s)| s)]);
    vec![
        term(
            "ABXY",
            "accelerometer bias, x and y",
            "m/s²",
            mean(&[bias_sigma(a, Axis::X), bias_sigma(a, Axis::Y)]).map(|s| s * g),
            0.004,
            "mean of σ(x.c0), σ(y.c0) of the accelerometer (g) × 9.80665",
        ),
        term(
            "ABZ",
            "accelerometer bias, z",
            "m/s²",
            bias_sigma(a, Axis::Z).map(|s| s * g),
            0.004,
            "σ(z.c0) of the accelerometer (g) × 9.80665",
        ),
        term(
            "ASXY",
            "accelerometer scale factor, x and y",
            "–",
            mean(&[scale_sigma(a, Axis::X), scale_sigma(a, Axis::Y)]),
            5e-4,
            "mean of σ(c1)/|c1| over x, y of the accelerometer",
        ),
        term(
            "ASZ",
            "accelerometer scale factor, z",
            "–",
            scale_sigma(a, Axis::Z),
            5e-4,
            "σ(z.c1)/|z.c1| of the accelerometer",
        ),
        term(
            "MBXY",
            "magnetometer bias, x and y",
            "nT",
            mean(&[bias_sigma(m, Axis::X), bias_sigma(m, Axis::Y)]),
            70.0,
            "mean of σ(x.c0), σ(y.c0) of the magnetometer (nT)",
        ),
        term(
            "MBZ",
            "magnetometer bias, z",
            "nT",
            bias_sigma(m, Axis::Z),
            70.0,
            "σ(z.c0) of the magnetometer (nT)",
        ),
        term(
            "MSXY",
            "magnetometer scale factor, x and y",
            "–",
            mean(&[scale_sigma(m, Axis::X), scale_sigma(m, Axis::Y)]),
            1.6e-3,
            "mean of σ(c1)/|c1| over x, y of the magnetometer",
        ),
        term(
            "MSZ",
            "magnetometer scale factor, z",
            "–",
            scale_sigma(m, Axis::Z),
            1.6e-3,
            "σ(z.c1)/|z.c1| of the magnetometer",
        ),
        term(
            "MX",
            "sensor misalignment about x",
            "°",
            angle(Parameter::Gamma),
            0.1,
            "mean of σ(gamma_deg) of both triads",
        ),
        term(
            "MY",
            "sensor misalignment about y",
            "°",
            angle(Parameter::Beta),
            0.1,
            "mean of σ(beta_deg) of both triads",
        ),
    ]
}

/// The position with the largest |error| picked by `f`, if any.
fn argmax(r: &FitReport, f: impl Fn(&AngleErrors) -> Option<f64>) -> Option<String> {
    r.positions
        .iter()
        .filter_map(|p| p.after.as_ref().and_then(&f).map(|v| (v.abs(), &p.pos)))
        .max_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(_, p)| p.clone())
}

fn stand_design(r: &FitReport) -> StandDesign {
    let incs = r.positions.iter().map(|p| p.inc_ref);
    let inc_min = incs.clone().fold(f64::INFINITY, f64::min);
    let inc_max = incs.fold(f64::NEG_INFINITY, f64::max);
    let mut quadrants: Vec<u8> = r
        .positions
        .iter()
        .filter(|p| p.hs_ref.is_finite())
        .map(|p| (p.hs_ref.rem_euclid(360.0) / 90.0).floor().clamp(0.0, 3.0) as u8)
        .collect();
    quadrants.sort_unstable();
    quadrants.dedup();
    StandDesign {
        positions: r.positions.len(),
        rows: r.rows,
        inc_min_deg: if inc_min.is_finite() { inc_min } else { 0.0 },
        inc_max_deg: if inc_max.is_finite() { inc_max } else { 0.0 },
        toolface_quadrants: quadrants,
    }
}

fn verdict(r: &FitReport) -> Verdict {
    let s = &r.summary;
    let (inc, azi): (Stats, Stats) = (s.inc_after, s.azi_after);
    Verdict {
        pass: s.pass,
        spec_inc_deg: s.spec.inc_deg,
        spec_azi_deg: s.spec.azi_deg,
        max_inc_deg: inc.max_abs,
        max_inc_position: argmax(r, |e| Some(e.inc)),
        max_azi_deg: azi.max_abs,
        max_azi_position: argmax(r, |e| e.azi),
        rms_inc_deg: inc.rms,
        rms_azi_deg: azi.rms,
        qc_failures: s.qc_failures,
        field_failures: s.field_failures.clone(),
    }
}

/// The certificate of the fit `r` reports, with what the caller knows.
pub fn build(r: &FitReport, ctx: Context) -> Certificate {
    let [total_source, dip_source, declination_source] = ctx.sources;
    Certificate {
        version: CERTIFICATE_VERSION,
        identity: Identity {
            probe_id: r.probe_id.clone(),
            stand_id: ctx.stand_id,
            operator: ctx.operator,
            fit_time: ctx.fit_time,
            fit_time_unix: ctx.fit_time_unix,
            software: ctx.software,
            inputs: ctx.inputs,
            profile: ctx.profile,
            schedule: ctx.schedule,
            blob: ctx.blob,
            blob_written: ctx.blob_written,
            order: r.order,
            method: r.method.to_string(),
        },
        reference_field: ReferenceField {
            total_nt: r.field_total_nt,
            dip_deg: r.dip_deg,
            declination_deg: ctx.declination_deg,
            total_source,
            dip_source,
            declination_source,
            fitted_dip_deg: r.fit.fitted_dip_deg,
        },
        stand_design: stand_design(r),
        triads: vec![
            triad(Sensor::Accelerometer, &r.fit.accelerometer),
            triad(Sensor::Magnetometer, &r.fit.magnetometer),
        ],
        positions: r
            .positions
            .iter()
            .map(|p| Position {
                pos: p.pos.clone(),
                inc_ref_deg: p.inc_ref,
                azi_ref_deg: p.azi_ref,
                hs_ref_deg: p.hs_ref,
                before: p.before.map(Deltas::from),
                after: p.after.map(Deltas::from),
                dg_mg: p.g_total_dev_mg,
                db_nt: p.b_total_dev_nt,
                ddip_deg: p.dip_dev_deg,
                qc_pass: p.qc_pass,
                temp_c: None,
                plateau: None,
            })
            .collect(),
        verdict: verdict(r),
        error_terms: error_terms(&r.fit),
        warnings: r.warnings.clone(),
        thermal: None,
    }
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

fn is_digest(s: &str) -> bool {
    s.len() == 64
        && s.bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// Equal within rounding: a saved certificate's derived numbers are recomputed
/// here in the same `f64` arithmetic, so only a printing round trip may differ.
fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
}

/// Why a saved certificate cannot be one `fit` wrote: its derived numbers (the
/// ISCWSA terms from the coefficients' σ, the verdict's maxima, RMS and pass from
/// the positions) are recomputed and must agree, digests must be SHA-256 hex and
/// every number plausible. A hand-edited coefficient σ, error or verdict shows up
/// here. `Err` names the field.
pub fn check(c: &Certificate) -> Result<(), String> {
    if !(OLDEST_READABLE_VERSION..=CERTIFICATE_VERSION).contains(&c.version) {
        return Err(format!(
            "version {}, expected {OLDEST_READABLE_VERSION}…{CERTIFICATE_VERSION}",
            c.version
        ));
    }
    if c.version < 2 && c.thermal.is_some() {
        return Err(format!(
            "version {} has no thermal section (temperature models are version 2)",
            c.version
        ));
    }
    let id = &c.identity;
    if id.probe_id.trim().is_empty() {
        return Err("identity.probe_id is empty".into());
    }
    for (field, f) in id
        .inputs
        .iter()
        .map(|f| ("identity.inputs[].sha256", f))
        .chain([("identity.blob.sha256", &id.blob)])
    {
        if !is_digest(&f.sha256) {
            return Err(format!(
                "{field} of {:?} is not a SHA-256 (64 lowercase hex digits): {:?}",
                f.name, f.sha256
            ));
        }
    }
    if id.inputs.is_empty() {
        return Err("identity.inputs is empty: the certificate covers no stand file".into());
    }
    let rf = &c.reference_field;
    if !(rf.total_nt.is_finite() && rf.total_nt > 0.0) {
        return Err(format!(
            "reference_field.total_nt {} is not a field",
            rf.total_nt
        ));
    }
    for (field, v) in [
        ("reference_field.dip_deg", rf.dip_deg),
        ("reference_field.fitted_dip_deg", rf.fitted_dip_deg),
    ] {
        if !(v.is_finite() && v.abs() <= 90.0) {
            return Err(format!("{field} {v} is not a dip"));
        }
    }
    // The triads: accelerometer then magnetometer, known unique names, finite
    // values and non-negative σ.
    let sensors = ["accelerometer", "magnetometer"];
    if c.triads.len() != 2 || c.triads.iter().zip(sensors).any(|(t, s)| t.sensor != s) {
        return Err("triads must be the accelerometer, then the magnetometer".into());
    }
    for t in &c.triads {
        let mut seen = std::collections::HashSet::new();
        if t.full_scale.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(format!(
                "triads[{}].full_scale {:?} is not positive",
                t.sensor, t.full_scale
            ));
        }
        for k in &t.coefficients {
            if parameter_named(&k.name).is_none() {
                return Err(format!(
                    "{} coefficient {:?} is not a parameter of the model",
                    t.sensor, k.name
                ));
            }
            if !seen.insert(k.name.as_str()) {
                return Err(format!("{} coefficient {} appears twice", t.sensor, k.name));
            }
            if !k.value.is_finite() || k.sigma.is_some_and(|s| !(s.is_finite() && s >= 0.0)) {
                return Err(format!(
                    "{} {}: value {} σ {:?} is not a finite number",
                    t.sensor, k.name, k.value, k.sigma
                ));
            }
        }
    }
    // The ISCWSA terms follow from the coefficients' σ.
    let lookup = |sensor: Sensor, name: Parameter| {
        let t = c.triads.get(usize::from(sensor == Sensor::Magnetometer))?;
        let k = t.coefficients.iter().find(|k| k.name == name.to_string())?;
        Some((k.value, k.sigma?))
    };
    let expected = terms_from(lookup);
    if c.error_terms.len() != expected.len() {
        return Err(format!(
            "error_terms has {} terms, the ISCWSA set has {}",
            c.error_terms.len(),
            expected.len()
        ));
    }
    for (t, e) in c.error_terms.iter().zip(&expected) {
        let agree = match (t.predicted, e.predicted) {
            (Some(a), Some(b)) => same(a, b),
            (None, None) => true,
            _ => false,
        };
        if t.name != e.name || !agree || !same(t.standard, e.standard) {
            return Err(format!(
                "error term {}: predicted {:?} (standard {}) is not what the coefficients' σ give ({:?}, standard {})",
                t.name, t.predicted, t.standard, e.predicted, e.standard
            ));
        }
    }
    // The verdict follows from the positions.
    let v = &c.verdict;
    if c.positions.is_empty() || c.stand_design.positions != c.positions.len() {
        return Err(format!(
            "stand_design.positions is {} but the certificate lists {} positions",
            c.stand_design.positions,
            c.positions.len()
        ));
    }
    let stat = |f: &dyn Fn(&Position) -> Option<f64>| {
        let v: Vec<(f64, &str)> = c
            .positions
            .iter()
            .filter_map(|p| f(p).map(|x| (x, p.pos.as_str())))
            .collect();
        let max = v.iter().map(|(x, _)| x.abs()).fold(0.0, f64::max);
        let rms = if v.is_empty() {
            0.0
        } else {
            (v.iter().map(|(x, _)| x * x).sum::<f64>() / v.len() as f64).sqrt()
        };
        let at = v
            .iter()
            .max_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
            .map(|(_, p)| p.to_string());
        (max, rms, at)
    };
    let (inc_max, inc_rms, inc_at) = stat(&|p| p.after.map(|d| d.inc_deg));
    let (azi_max, azi_rms, azi_at) = stat(&|p| p.after.and_then(|d| d.azi_deg));
    for (field, stated, computed) in [
        ("verdict.max_inc_deg", v.max_inc_deg, inc_max),
        ("verdict.rms_inc_deg", v.rms_inc_deg, inc_rms),
        ("verdict.max_azi_deg", v.max_azi_deg, azi_max),
        ("verdict.rms_azi_deg", v.rms_azi_deg, azi_rms),
    ] {
        if !same(stated, computed) {
            return Err(format!(
                "{field} is {stated} but the positions' errors after correction give {computed}"
            ));
        }
    }
    if v.max_inc_position != inc_at || v.max_azi_position != azi_at {
        return Err(
            "verdict: the positions of the largest errors are not the positions' own".into(),
        );
    }
    let qc = c.positions.iter().filter(|p| !p.qc_pass).count();
    if v.qc_failures != qc {
        return Err(format!(
            "verdict.qc_failures is {} but {qc} positions fail QC",
            v.qc_failures
        ));
    }
    let pass = c.positions.iter().all(|p| p.after.is_some())
        && inc_max <= v.spec_inc_deg
        && azi_max <= v.spec_azi_deg
        && v.field_failures.is_empty();
    if v.pass != pass {
        return Err(format!(
            "verdict.pass is {} but the errors after correction against the spec (|ΔINC| ≤ {}°, |ΔAZ| ≤ {}°) give {}",
            v.pass, v.spec_inc_deg, v.spec_azi_deg, pass
        ));
    }
    match &c.thermal {
        Some(t) => check_thermal(c, t),
        None => match c
            .positions
            .iter()
            .find(|p| p.temp_c.is_some() || p.plateau.is_some())
        {
            Some(p) => Err(format!(
                "position {}: a temperature or plateau, but the certificate has no thermal section",
                p.pos
            )),
            None => Ok(()),
        },
    }
}

/// The thermal section against itself and the rest (see [`check`]): degrees the
/// plateaus can determine, τ⁰ terms that are `triads`, positions inside their
/// plateau and the range, plateau maxima and the verdict's plateaus recomputed.
fn check_thermal(c: &Certificate, t: &Thermal) -> Result<(), String> {
    let [lo, hi] = t.range_c;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(format!(
            "thermal.range_c {:?} is not a temperature range",
            t.range_c
        ));
    }
    if !same(t.reference_temp_c, 0.5 * (lo + hi)) || !same(t.half_range_c, 0.5 * (hi - lo)) {
        return Err(format!(
            "thermal.reference_temp_c {} and half_range_c {} are not the middle and half of the range {lo}…{hi} °C",
            t.reference_temp_c, t.half_range_c
        ));
    }
    let n = t.plateaus.len();
    if n < 2 {
        return Err(format!(
            "thermal.plateaus has {n}: a temperature model needs at least 2 plateaus"
        ));
    }
    let d = &t.degrees;
    for (group, degree) in [
        ("offsets", d.offsets),
        ("scales", d.scales),
        ("higher", d.higher),
        ("non_orthogonality", d.non_orthogonality),
        ("misalignment", d.misalignment),
    ] {
        if degree > mwd_core::thermal::MAX_DRIFT_DEGREE {
            return Err(format!(
                "thermal.degrees.{group} {degree} is beyond the largest degree, {}",
                mwd_core::thermal::MAX_DRIFT_DEGREE
            ));
        }
    }
    // The triads: the same parameters as `triads`, τ⁰ their value and σ.
    if t.triads.len() != c.triads.len()
        || t.triads
            .iter()
            .zip(&c.triads)
            .any(|(a, b)| a.sensor != b.sensor)
    {
        return Err("thermal.triads must be the accelerometer, then the magnetometer".into());
    }
    for (tt, plain) in t.triads.iter().zip(&c.triads) {
        if tt.full_scale != plain.full_scale {
            return Err(format!(
                "thermal {} full_scale {:?} is not the triad's {:?}",
                tt.sensor, tt.full_scale, plain.full_scale
            ));
        }
        if tt.coefficients.len() != plain.coefficients.len() {
            return Err(format!(
                "thermal {} has {} drifts for {} coefficients",
                tt.sensor,
                tt.coefficients.len(),
                plain.coefficients.len()
            ));
        }
        for (k, p) in tt.coefficients.iter().zip(&plain.coefficients) {
            let at = format!("thermal {} {}", tt.sensor, k.name);
            if k.name != p.name {
                return Err(format!("{at}: the triad's coefficient here is {}", p.name));
            }
            let degree = d
                .of(&k.name)
                .ok_or_else(|| format!("{at}: no drift group"))?;
            if k.degree != degree {
                return Err(format!(
                    "{at}: degree {} but its group's is {degree}",
                    k.degree
                ));
            }
            if degree + 1 > n {
                return Err(format!(
                    "{at}: a degree-{degree} drift needs at least {} temperature plateaus, the certificate has {n}",
                    degree + 1
                ));
            }
            if k.terms.len() != degree + 1 || k.sigmas.len() != degree + 1 {
                return Err(format!(
                    "{at}: {} terms and {} σ for degree {degree} (expected {} each)",
                    k.terms.len(),
                    k.sigmas.len(),
                    degree + 1
                ));
            }
            if k.terms.iter().any(|v| !v.is_finite())
                || k.sigmas.iter().any(|s| !(s.is_finite() && *s >= 0.0))
            {
                return Err(format!(
                    "{at}: terms {:?} σ {:?} are not finite numbers",
                    k.terms, k.sigmas
                ));
            }
            if k.terms.first() != Some(&p.value) || k.sigmas.first().copied() != p.sigma {
                return Err(format!(
                    "{at}: τ⁰ term {:?} ± {:?} is not the triad's coefficient {} ± {:?}",
                    k.terms.first(),
                    k.sigmas.first(),
                    p.value,
                    p.sigma
                ));
            }
        }
    }
    for p in &c.positions {
        let Some((temp, k)) = p.temp_c.zip(p.plateau) else {
            return Err(format!(
                "position {}: a thermal certificate's position needs temp_c and plateau",
                p.pos
            ));
        };
        let Some(pl) = t.plateaus.get(k) else {
            return Err(format!(
                "position {}: plateau {k}, the certificate has {n}",
                p.pos
            ));
        };
        if !(temp.is_finite() && pl.min_c <= temp && temp <= pl.max_c) {
            return Err(format!(
                "position {}: {temp} °C is outside its plateau's {}…{} °C",
                p.pos, pl.min_c, pl.max_c
            ));
        }
    }
    // Plateaus: coldest first, inside the range, holding the positions.
    let mut last = f64::NEG_INFINITY;
    for (i, p) in t.plateaus.iter().enumerate() {
        let ok = [p.temp_c, p.min_c, p.max_c].iter().all(|v| v.is_finite())
            && p.min_c <= p.temp_c
            && p.temp_c <= p.max_c
            && lo <= p.min_c
            && p.max_c <= hi
            && p.temp_c > last;
        if !ok {
            return Err(format!(
                "thermal.plateaus[{i}]: {}…{} °C (mean {}) is not a plateau after the last, inside the range {lo}…{hi} °C",
                p.min_c, p.max_c, p.temp_c
            ));
        }
        last = p.temp_c;
        let count = c.positions.iter().filter(|x| x.plateau == Some(i)).count();
        if count != p.positions {
            return Err(format!(
                "thermal.plateaus[{i}].positions is {} but {count} positions name it",
                p.positions
            ));
        }
        let mine = || c.positions.iter().filter(move |x| x.plateau == Some(i));
        let (bi, ba) = thermal::maxima(mine(), |x| x.before);
        let (ai, aa) = thermal::maxima(mine(), |x| x.after);
        for (field, stated, computed) in [
            ("before_max_inc_deg", p.before_max_inc_deg, bi),
            ("before_max_azi_deg", p.before_max_azi_deg, ba),
            ("max_inc_deg", p.max_inc_deg, ai),
            ("max_azi_deg", p.max_azi_deg, aa),
        ] {
            if !same(stated, computed) {
                return Err(format!(
                    "thermal.plateaus[{i}].{field} is {stated} but its positions give {computed}"
                ));
            }
        }
        for (field, v) in [
            ("own_max_inc_deg", p.own_max_inc_deg),
            ("own_max_azi_deg", p.own_max_azi_deg),
        ] {
            if !(v.is_finite() && (0.0..=180.0).contains(&v)) {
                return Err(format!(
                    "thermal.plateaus[{i}].{field} {v} is not an angle error"
                ));
            }
        }
        for k in &p.coefficients {
            if parameter_named(&k.name).is_none()
                || !k.value.is_finite()
                || k.sigma.is_some_and(|s| !(s.is_finite() && s >= 0.0))
            {
                return Err(format!(
                    "thermal.plateaus[{i}] {} {}: value {} σ {:?} is not a coefficient",
                    k.sensor, k.name, k.value, k.sigma
                ));
            }
        }
    }
    let plateau_at = |i: Option<usize>| i.and_then(|i| c.positions.get(i)).and_then(|p| p.plateau);
    let inc_at = plateau_at(thermal::argmax_index(&c.positions, |p| {
        p.after.map(|d| d.inc_deg)
    }));
    let azi_at = plateau_at(thermal::argmax_index(&c.positions, |p| {
        p.after.and_then(|d| d.azi_deg)
    }));
    if t.max_inc_plateau != inc_at || t.max_azi_plateau != azi_at {
        return Err(format!(
            "thermal.max_inc_plateau {:?} / max_azi_plateau {:?} are not the plateaus of the largest errors ({inc_at:?}, {azi_at:?})",
            t.max_inc_plateau, t.max_azi_plateau
        ));
    }
    for cv in &t.cross_validation {
        if cv.degree > mwd_core::thermal::MAX_DRIFT_DEGREE || cv.degree + 2 > n {
            return Err(format!(
                "thermal.cross_validation: degree {} cannot be tested by {n} plateaus (it needs {})",
                cv.degree,
                cv.degree + 2
            ));
        }
        if cv.held_out.len() != n {
            return Err(format!(
                "thermal.cross_validation degree {}: {} plateaus held out, the certificate has {n}",
                cv.degree,
                cv.held_out.len()
            ));
        }
        for (h, p) in cv.held_out.iter().zip(&t.plateaus) {
            let numbers = [h.max_inc_deg, h.max_azi_deg, h.rms_pointing_deg];
            if !same(h.temp_c, p.temp_c)
                || numbers.iter().any(|v| !(v.is_finite() && *v >= 0.0))
                || cv.score_deg.is_some_and(|s| !(s.is_finite() && s >= 0.0))
            {
                return Err(format!(
                    "thermal.cross_validation degree {}: the plateau held out at {} °C is not a plateau or its errors are not finite",
                    cv.degree, h.temp_c
                ));
            }
        }
    }
    Ok(())
}

/// Whether a thermal certificate's drift terms are the blob's temperature model,
/// exactly, and its range the blob's: `Err` names the first that differs.
pub fn check_against_thermal_model(
    c: &Certificate,
    model: &mwd_core::thermal::ThermalProbeModel<f64>,
) -> Result<(), String> {
    let t = c
        .thermal
        .as_ref()
        .ok_or("the blob is temperature-compensated but the certificate has no thermal section")?;
    if t.range_c != [model.range.min(), model.range.max()] {
        return Err(format!(
            "calibrated range {:?} °C, the blob has {}…{} °C",
            t.range_c,
            model.range.min(),
            model.range.max()
        ));
    }
    for (tt, m) in t
        .triads
        .iter()
        .zip([&model.accelerometer, &model.magnetometer])
    {
        let fs = m.axes.map(|a| a.full_scale);
        if tt.full_scale != fs {
            return Err(format!(
                "{} full_scale {:?}, the blob has {:?}",
                tt.sensor, tt.full_scale, fs
            ));
        }
        for k in &tt.coefficients {
            let blob = thermal::drift_of(m, &k.name)
                .ok_or_else(|| format!("{} {} is not in the blob", tt.sensor, k.name))?;
            for (power, b) in blob.iter().enumerate() {
                let cert = k.terms.get(power).copied().unwrap_or(0.0);
                if cert != *b {
                    return Err(format!(
                        "{} {} τ^{power} is {cert} in the certificate, {b} in the blob",
                        tt.sensor, k.name
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Whether the certificate's coefficients are the blob's `model`, exactly (the
/// blob and the certificate both carry the fit's `f64`s): `Err` names the first
/// coefficient that differs.
pub fn check_against_model(
    c: &Certificate,
    model: &mwd_core::ProbeModel<f64>,
) -> Result<(), String> {
    for (t, m) in c
        .triads
        .iter()
        .zip([&model.accelerometer, &model.magnetometer])
    {
        let fs = m.axes.map(|a| a.full_scale);
        if t.full_scale != fs {
            return Err(format!(
                "{} full_scale {:?}, the blob has {:?}",
                t.sensor, t.full_scale, fs
            ));
        }
        for k in &t.coefficients {
            let blob = match parameter_named(&k.name) {
                Some(Parameter::Coefficient { axis, power }) => m
                    .axes
                    .get(axis as usize)
                    .and_then(|a| a.coefficients.get(usize::from(power)))
                    .copied(),
                Some(Parameter::WXy) => Some(m.non_orthogonality.w_xy),
                Some(Parameter::WXz) => Some(m.non_orthogonality.w_xz),
                Some(Parameter::WYz) => Some(m.non_orthogonality.w_yz),
                Some(Parameter::Alpha) => Some(m.misalignment.alpha),
                Some(Parameter::Beta) => Some(m.misalignment.beta),
                Some(Parameter::Gamma) => Some(m.misalignment.gamma),
                // The local dip is the stand's, not the probe's: not in the blob.
                Some(Parameter::LocalDip) | None => None,
            };
            if let Some(b) = blob {
                if b != k.value {
                    return Err(format!(
                        "{} {} is {} in the certificate, {b} in the blob",
                        t.sensor, k.name, k.value
                    ));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_abc_is_the_fips_180_example() {
        // FIPS 180-2, appendix B.1.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn a_mean_with_a_missing_value_is_missing() {
        assert_eq!(mean(&[Some(1.0), Some(3.0)]), Some(2.0));
        assert_eq!(mean(&[Some(1.0), None]), None);
    }
}
