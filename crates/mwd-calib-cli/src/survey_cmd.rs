//! `mwd-calib survey`: surveys from a raw sensor CSV, uncorrected or through a blob.

use crate::input::{InputError, Location};
use mwd_calib::raw_csv::Table;
use mwd_core::filter::{FirCoefficients, LimitConfig};
use mwd_core::pipeline::{PipelineState, ProbePipeline, SurveyCheck};
use mwd_core::{
    AzimuthReference, ProbeCorrection, ProbeModel, QcLimits, ReferenceField, Toolface, Vec3,
};
use serde::Serialize;
use std::path::Path;

/// The raw survey CSV's required columns.
pub const RAW_COLUMNS: [&str; 6] = ["gx", "gy", "gz", "bx", "by", "bz"];

/// How to turn raw rows into surveys.
#[derive(Debug, Clone)]
pub struct SurveySettings {
    /// The probe correction (identity for uncorrected readings in g and nT).
    pub correction: ProbeCorrection<f64>,
    /// What the survey is checked against.
    pub reference: ReferenceField<f64>,
    /// QC tolerances.
    pub limits: QcLimits<f64>,
    /// North for the `azi_true` column, when a declination is known.
    pub azimuth_reference: Option<AzimuthReference<f64>>,
    /// Inclination below which magnetic toolface is reported, degrees.
    pub toolface_switch: f64,
}

impl Default for SurveySettings {
    fn default() -> Self {
        Self {
            correction: ProbeCorrection::new(&ProbeModel::identity()),
            reference: ReferenceField {
                gravity: 1.0,
                b_total: None,
                dip: None,
            },
            limits: QcLimits::industry(),
            azimuth_reference: None,
            toolface_switch: mwd_core::DEFAULT_TOOLFACE_SWITCH_DEG,
        }
    }
}

/// One QC check as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CheckReport {
    /// Measured minus reference.
    pub deviation: f64,
    /// Within tolerance.
    pub pass: bool,
}

/// QC of one row as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QcReport {
    /// Gtotal.
    pub g_total: CheckReport,
    /// Btotal, when a reference is known.
    pub b_total: Option<CheckReport>,
    /// Dip, when a reference is known.
    pub dip: Option<CheckReport>,
    /// Every check made passes.
    pub pass: bool,
}

/// The reported toolface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ToolfaceReport {
    /// `gtf` or `mtf`.
    pub kind: &'static str,
    /// Degrees.
    pub angle: f64,
}

/// One output row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurveyRow {
    /// Line of the input row.
    pub line: u64,
    /// Input `id`, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub id: Option<String>,
    /// Input `t`, seconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t: Option<f64>,
    /// Input `temp`, °C.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temp: Option<f64>,
    /// Inclination, degrees.
    pub inc: f64,
    /// Magnetic azimuth, degrees.
    pub azi: Option<f64>,
    /// True (or grid) azimuth, degrees, when a declination was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub azi_true: Option<f64>,
    /// Gravity toolface, degrees.
    pub gtf: Option<f64>,
    /// Magnetic toolface, degrees.
    pub mtf: Option<f64>,
    /// The toolface the probe reports (near-vertical switch applied).
    pub toolface: Option<ToolfaceReport>,
    /// |G|.
    pub g_total: f64,
    /// |B|.
    pub b_total: f64,
    /// Dip, degrees.
    pub dip: f64,
    /// QC.
    pub qc: QcReport,
    /// The input's `id`, `t`, `temp` cells as written, for the CSV output.
    #[serde(skip)]
    pub passthrough: Vec<String>,
}

/// Input columns carried through to the output, when present.
pub const PASSTHROUGH_COLUMNS: [&str; 3] = ["id", "t", "temp"];

/// Surveys every row of a raw CSV table.
///
/// Each row runs through the probe's own pipeline (`mwd_core::pipeline`) with its
/// filters off (a one-tap pass-through FIR, no limit filter): the rows of a log are
/// independent readings, and the correction, survey and QC are the probe's.
pub fn survey_table(table: &Table, s: &SurveySettings) -> Result<Vec<SurveyRow>, InputError> {
    let mut state = PipelineState::<f64, 1>::new();
    let mut pipeline = ProbePipeline::new(
        &mut state,
        s.correction,
        FirCoefficients::passthrough(),
        LimitConfig::disabled(),
        LimitConfig::disabled(),
    );
    pipeline.set_check(SurveyCheck {
        reference: s.reference,
        limits: s.limits,
    });
    table
        .rows()
        .map(|row| {
            let [gx, gy, gz, bx, by, bz] = RAW_COLUMNS.map(|c| row.number(c));
            let g_raw = Vec3::new(gx?, gy?, gz?);
            let b_raw = Vec3::new(bx?, by?, bz?);
            let fail = |why: String| {
                InputError::new(
                    Location::line(table.path(), row.line()),
                    format!("cannot survey this row: {why}"),
                )
            };
            let out = pipeline
                .push_survey(g_raw, b_raw)
                .ok_or_else(|| fail("its corrected reading is not a finite number".into()))?;
            if out.vectors.held != 0 {
                // With the limit filter off, only a non-finite corrected value is
                // held: the blob's polynomial overflowed on this reading.
                return Err(fail(
                    "its corrected reading is not a finite number (far beyond the sensor's range?)"
                        .into(),
                ));
            }
            let checked = out.checked.map_err(|e| fail(e.to_string()))?;
            let (survey, qc) = (checked.survey, checked.qc);
            let check = |c: mwd_core::Check<f64>| CheckReport {
                deviation: c.deviation,
                pass: c.pass,
            };
            Ok(SurveyRow {
                line: row.line(),
                id: row.text("id").map(str::to_string),
                t: row.optional_number("t")?,
                temp: row.optional_number("temp")?,
                inc: survey.inclination,
                azi: survey.azimuth,
                azi_true: s.azimuth_reference.and_then(|r| survey.azimuth_from(r)),
                gtf: survey.gravity_toolface,
                mtf: survey.magnetic_toolface,
                toolface: survey.toolface(s.toolface_switch).map(|t| match t {
                    Toolface::Gravity(a) => ToolfaceReport {
                        kind: "gtf",
                        angle: a,
                    },
                    Toolface::Magnetic(a) => ToolfaceReport {
                        kind: "mtf",
                        angle: a,
                    },
                }),
                g_total: survey.g_total,
                b_total: survey.b_total,
                dip: survey.dip,
                qc: QcReport {
                    g_total: check(qc.g_total),
                    b_total: qc.b_total.map(check),
                    dip: qc.dip.map(check),
                    pass: qc.pass(),
                },
                passthrough: PASSTHROUGH_COLUMNS
                    .iter()
                    .filter(|c| table.has(c))
                    .map(|c| row.text(c).unwrap_or_default().to_string())
                    .collect(),
            })
        })
        .collect()
}

fn cell(v: Option<f64>, decimals: usize) -> String {
    v.map(|x| format!("{x:.decimals$}")).unwrap_or_default()
}

fn verdict(c: Option<CheckReport>) -> &'static str {
    match c {
        Some(CheckReport { pass: true, .. }) => "pass",
        Some(_) => "fail",
        None => "",
    }
}

/// The rows as CSV. Input `id`, `t`, `temp` columns are carried through when present.
pub fn to_csv(table: &Table, rows: &[SurveyRow], with_true_azimuth: bool) -> String {
    let mut header: Vec<&str> = PASSTHROUGH_COLUMNS
        .into_iter()
        .filter(|c| table.has(c))
        .collect();
    header.extend(["inc", "azi"]);
    if with_true_azimuth {
        header.push("azi_true");
    }
    header.extend([
        "gtf",
        "mtf",
        "toolface",
        "toolface_kind",
        "g_total",
        "b_total",
        "dip",
        "qc_g_total",
        "qc_b_total",
        "qc_dip",
        "qc",
    ]);
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record(&header);
    for r in rows {
        let mut f: Vec<String> = r.passthrough.clone();
        f.push(format!("{:.6}", r.inc));
        f.push(cell(r.azi, 6));
        if with_true_azimuth {
            f.push(cell(r.azi_true, 6));
        }
        f.push(cell(r.gtf, 6));
        f.push(cell(r.mtf, 6));
        f.push(cell(r.toolface.map(|t| t.angle), 6));
        f.push(r.toolface.map(|t| t.kind.to_string()).unwrap_or_default());
        f.push(format!("{:.7}", r.g_total));
        f.push(format!("{:.3}", r.b_total));
        f.push(format!("{:.6}", r.dip));
        f.push(verdict(Some(r.qc.g_total)).into());
        f.push(verdict(r.qc.b_total).into());
        f.push(verdict(r.qc.dip).into());
        f.push(if r.qc.pass { "pass" } else { "fail" }.into());
        // The csv writer quotes an id that needs it.
        let _ = w.write_record(&f);
    }
    let _ = w.flush();
    w.into_inner()
        .map(|body| String::from_utf8_lossy(&body).into_owned())
        .unwrap_or_default()
}

/// Reads `path` and surveys it.
pub fn run(path: &Path, s: &SurveySettings) -> Result<(Table, Vec<SurveyRow>), InputError> {
    let table = Table::read(path, &RAW_COLUMNS)?;
    let rows = survey_table(&table, s)?;
    Ok((table, rows))
}
