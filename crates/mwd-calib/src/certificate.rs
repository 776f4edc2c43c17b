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

use crate::fit::{Parameter, ProbeFit, TriadFit};
use crate::report::{AngleErrors, FitReport, Stats};
use crate::Sensor;
use mwd_core::Axis;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The certificate format's version; a changed layout is a new version.
pub const CERTIFICATE_VERSION: u32 = 1;

/// Standard gravity, m/s² per g: the ISCWSA accelerometer terms are in m/s².
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The SHA-256 of `bytes`, lowercase hex (as `sha256sum` prints it).
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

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
            })
            .collect(),
        verdict: verdict(r),
        error_terms: error_terms(&r.fit),
        warnings: r.warnings.clone(),
    }
}

/// Every parameter name a certificate's coefficient can have.
fn parameter_named(name: &str) -> Option<Parameter> {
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
    if c.version != CERTIFICATE_VERSION {
        return Err(format!(
            "version {}, expected {CERTIFICATE_VERSION}",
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
