//! `mwd-calib survey`: surveys from a raw sensor CSV, uncorrected or through a blob.

use crate::input::{InputError, Location};
use mwd_calib::read::csv::{CsvError, CsvErrorKind, Row, RowReader, Table};
use mwd_calib::read::profile::Profile;
use mwd_core::blob::CalibrationModel;
use mwd_core::filter::{FirCoefficients, LimitConfig};
use mwd_core::pipeline::{PipelineState, ProbePipeline, SurveyCheck};
use mwd_core::{
    AzimuthReference, GravitySurvey, InRange, ProbeCorrection, ProbeModel, Qc, QcLimits,
    ReferenceField, SensorSurvey, ThermalProbeModel, Toolface, TriadCorrection,
};
use serde::Serialize;
use std::path::Path;

/// The raw survey CSV's required columns.
pub const RAW_COLUMNS: [&str; 6] = ["gx", "gy", "gz", "bx", "by", "bz"];

/// A temperature-dependent correction: the blob's model, evaluated at each row's
/// temperature.
#[derive(Debug, Clone)]
pub struct ThermalCorrection {
    /// The model.
    pub model: ThermalProbeModel<f64>,
    /// Where it came from, for messages.
    pub source: String,
    /// `--temp`: one temperature for every row, instead of the file's column.
    pub fixed_temp: Option<f64>,
}

/// An accelerometer-only blob's correction (constant or with a temperature
/// model): the rows' accelerometer channels are corrected and surveyed alone;
/// azimuth, magnetic toolface, Btotal and dip are not measured.
#[derive(Debug, Clone)]
pub struct GravityCorrection {
    /// The blob's model (one accelerometer triad).
    pub model: CalibrationModel,
    /// Where it came from, for messages.
    pub source: String,
    /// `--temp`: one temperature for every row.
    pub fixed_temp: Option<f64>,
}

/// How to turn raw rows into surveys.
#[derive(Debug, Clone)]
pub struct SurveySettings {
    /// The probe correction (identity for uncorrected readings in g and nT). With
    /// [`SurveySettings::thermal`], replaced at each row's temperature.
    pub correction: ProbeCorrection<f64>,
    /// A temperature model, when the blob has one.
    pub thermal: Option<ThermalCorrection>,
    /// An accelerometer-only blob: replaces `correction` and `thermal` (the
    /// profile's sensor set is then the accelerometer alone).
    pub gravity: Option<GravityCorrection>,
    /// What the survey is checked against.
    pub reference: ReferenceField<f64>,
    /// QC tolerances.
    pub limits: QcLimits<f64>,
    /// North for the `azi_true` column, when a declination is known.
    pub azimuth_reference: Option<AzimuthReference<f64>>,
    /// Inclination below which magnetic toolface is reported, degrees.
    pub toolface_switch: f64,
    /// The blob's full scales (gx gy gz bx by bz), when readings are raw sensor
    /// output: a reading beyond [`RANGE_LIMIT`] times its full scale is flagged
    /// and fails QC.
    pub full_scale: Option<[f64; 6]>,
    /// The input's layout (columns, axes, units); the default is the raw survey
    /// CSV of DESIGN.md.
    pub profile: Profile,
    /// The blob's calibration digest (hex), written in every row (`cal_digest`)
    /// so a survey file names its calibration.
    pub cal_digest: Option<String>,
}

/// How far beyond its full scale (`|raw| / full_scale`) a reading may be before it
/// is flagged: the blob's linearization is verified monotonic over ±1 full scale
/// only, and a fitted blob's full scale is the largest stand reading.
pub const RANGE_LIMIT: f64 = 1.05;

impl Default for SurveySettings {
    fn default() -> Self {
        Self {
            correction: ProbeCorrection::new(&ProbeModel::identity()),
            thermal: None,
            gravity: None,
            reference: ReferenceField::gravity_only(),
            limits: QcLimits::industry(),
            azimuth_reference: None,
            toolface_switch: mwd_core::DEFAULT_TOOLFACE_SWITCH_DEG,
            full_scale: None,
            profile: Profile::default(),
            cal_digest: None,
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
    /// Where the row's temperature lay in the calibrated range (`None` without a
    /// temperature model); outside it the model was clamped and QC fails.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temp_range: Option<&'static str>,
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
    /// Input `pos` (the profile's position column), if any: as the CSV carries
    /// it, so a stand file's rows can be traced in JSON too.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pos: Option<String>,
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
    /// |B| (`None`: not measured, an accelerometer-only blob).
    pub b_total: Option<f64>,
    /// Dip, degrees (`None`: not measured).
    pub dip: Option<f64>,
    /// Channels read beyond [`RANGE_LIMIT`] full scales (`None` without a blob);
    /// a row with any fails QC.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub over_range: Option<Vec<&'static str>>,
    /// QC.
    pub qc: QcReport,
    /// The calibration digest of the blob that corrected the row.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cal_digest: Option<String>,
    /// The input's `id`, `t`, `temp` cells as written, for the CSV output.
    #[serde(skip)]
    pub passthrough: Vec<String>,
}

/// Input columns carried through to the output, when present.
pub const PASSTHROUGH_COLUMNS: [&str; 4] = ["id", "pos", "t", "temp"];

/// Surveys the rows of a raw CSV one at a time, handing each to `emit`; the
/// number of rows. Memory does not grow with the file.
///
/// Each row runs through the probe's own pipeline (`mwd_core::pipeline`) with its
/// filters off (a one-tap pass-through FIR, no limit filter): the rows of a log are
/// independent readings, and the correction, survey and QC are the probe's.
pub fn survey_rows<R: std::io::BufRead, E: From<InputError>>(
    reader: &mut RowReader<R>,
    s: &SurveySettings,
    mut emit: impl FnMut(&SurveyRow) -> Result<(), E>,
) -> Result<u64, E> {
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
    let mut record = csv::StringRecord::new();
    let mut n = 0;
    while let Some(line) = reader
        .next_record(&mut record)
        .map_err(|e| E::from(e.into()))?
    {
        let row = reader.row(line, &record);
        let out = survey_row(&mut pipeline, &row, s, reader.columns())?;
        if n == 0 && s.full_scale.is_none() {
            warn_if_raw(reader.path(), line, out.g_total, s.reference.gravity());
        }
        emit(&out)?;
        n += 1;
    }
    if n == 0 {
        return Err(E::from(InputError::new(
            Location::file(reader.path()),
            "no data rows after the header",
        )));
    }
    Ok(n)
}

/// Surveys the rows of a table read whole (a workbook's sheet, or a schedule's
/// windows), handing each to `emit`, as [`survey_rows`] does for a CSV stream.
pub fn survey_table<E: From<InputError>>(
    table: &Table,
    s: &SurveySettings,
    mut emit: impl FnMut(&SurveyRow) -> Result<(), E>,
) -> Result<u64, E> {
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
    let mut n = 0;
    for row in table.rows() {
        let out = survey_row(&mut pipeline, &row, s, table.columns())?;
        if n == 0 && s.full_scale.is_none() {
            warn_if_raw(table.path(), row.line(), out.g_total, s.reference.gravity());
        }
        emit(&out)?;
        n += 1;
    }
    if n == 0 {
        return Err(E::from(InputError::new(
            table.file_location(),
            "no data rows after the header",
        )));
    }
    Ok(n)
}

/// Without a blob the readings are taken as g and nT; a |G| nowhere near the
/// reference gravity means they are something else (ADC counts, m/s²).
fn warn_if_raw(path: &Path, line: u64, g_total: f64, gravity: f64) {
    let ratio = g_total / gravity;
    if !(0.5..=2.0).contains(&ratio) {
        eprintln!(
            "mwd-calib: warning: {}:{line}: |G| is {g_total:.6} where {gravity} is expected: \
             these look like raw sensor readings; pass --cal with the probe's blob \
             (or --gravity for readings in m/s²)",
            path.display()
        );
    }
}

fn survey_row(
    pipeline: &mut ProbePipeline<'_, f64, 1>,
    row: &Row<'_>,
    s: &SurveySettings,
    columns: &[String],
) -> Result<SurveyRow, InputError> {
    let c = &s.profile.columns;
    let gravity_only = s.gravity.is_some();
    let [gx, gy, gz] = c.accel.each_ref().map(|c| row.number(c));
    // In the tool frame and units (the identity without a profile). An
    // accelerometer-only blob reads no magnetometer columns.
    let g_raw = s.profile.accelerometer.to_tool([gx?, gy?, gz?]);
    let b_raw = if gravity_only {
        mwd_core::Vec3::default()
    } else {
        let [bx, by, bz] = c.mag.each_ref().map(|c| row.number(c));
        s.profile.magnetometer.to_tool([bx?, by?, bz?])
    };
    let [gx, gy, gz] = g_raw.to_array();
    let [bx, by, bz] = b_raw.to_array();
    let raw = [gx, gy, gz, bx, by, bz];
    let channels = if gravity_only { 3 } else { 6 };
    let over_range = s.full_scale.map(|fs| {
        RAW_COLUMNS
            .iter()
            .zip(raw.iter().zip(fs))
            .take(channels)
            .filter(|(_, (v, fs))| v.is_nan() || v.abs() > RANGE_LIMIT * fs)
            .map(|(c, _)| *c)
            .collect::<Vec<_>>()
    });
    let fail =
        |why: String| InputError::new(row.row_location(), format!("cannot survey this row: {why}"));
    let temp = row_temperature(row, s)?;
    let no_temp = |source: &str, r: &mwd_core::TemperatureRange<f64>| {
        InputError::new(
            row.row_location(),
            format!(
                "no temperature for this row (column '{}' absent or empty), and {} is a temperature model (calibrated {:.2}…{:.2} °C): give the probe's temperature in that column, or --temp for every row",
                s.profile.columns.temp,
                source,
                r.min(),
                r.max()
            ),
        )
    };
    let (survey, qc, temp_range) = if let Some(gc) = &s.gravity {
        let t = match gc.model.range() {
            Some(r) => Some(
                gc.fixed_temp
                    .or(temp)
                    .ok_or_else(|| no_temp(&gc.source, r))?,
            ),
            None => None,
        };
        let (triads, where_) = gc.model.triads_at(t).map_err(|e| fail(e.to_string()))?;
        let acc = triads
            .accelerometer()
            .ok_or_else(|| fail(format!("{} holds no accelerometer", gc.source)))?;
        let g = TriadCorrection::new(acc).correct(g_raw);
        if !g.is_finite() {
            return Err(fail(
                "its corrected reading is not a finite number (far beyond the sensor's range?)"
                    .into(),
            ));
        }
        let gs = GravitySurvey::from_gravity(g).map_err(|e| fail(e.to_string()))?;
        let qc = Qc::check_gravity(&gs, &s.reference, &s.limits);
        (
            SensorSurvey::Gravity(gs),
            qc,
            gc.model.range().map(|_| where_),
        )
    } else {
        let temp_range = match &s.thermal {
            None => None,
            Some(th) => {
                let t = th
                    .fixed_temp
                    .or(temp)
                    .ok_or_else(|| no_temp(&th.source, &th.model.range))?;
                let (model, where_) = th.model.at(t);
                pipeline.set_correction(ProbeCorrection::new(&model));
                Some(where_)
            }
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
        (SensorSurvey::Full(checked.survey), checked.qc, temp_range)
    };
    let check = |c: mwd_core::Check<f64>| CheckReport {
        deviation: c.deviation,
        pass: c.pass,
    };
    let in_range = over_range.as_ref().is_none_or(Vec::is_empty);
    let temp_inside = temp_range.is_none_or(InRange::is_inside);
    let has = |c: &str| columns.iter().any(|h| h.eq_ignore_ascii_case(c));
    Ok(SurveyRow {
        line: row.line(),
        id: row.text("id").map(str::to_string),
        pos: row.text(&s.profile.columns.pos).map(str::to_string),
        t: row.optional_number("t")?,
        temp,
        inc: survey.inclination(),
        azi: survey.azimuth().value().flatten(),
        azi_true: s
            .azimuth_reference
            .and_then(|r| survey.azimuth_from(r).value().flatten()),
        gtf: survey.gravity_toolface(),
        mtf: survey.magnetic_toolface().value().flatten(),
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
        g_total: survey.g_total(),
        b_total: survey.b_total().value(),
        dip: survey.dip().value(),
        over_range,
        qc: QcReport {
            g_total: check(qc.g_total),
            b_total: qc.b_total.map(check),
            dip: qc.dip.map(check),
            temp_range: temp_range.map(temp_range_name),
            pass: qc.pass() && in_range && temp_inside,
        },
        cal_digest: s.cal_digest.clone(),
        passthrough: PASSTHROUGH_COLUMNS
            .iter()
            .filter(|c| has(&source_column(c, s)))
            .map(|c| match (*c, temp) {
                // Through a profile the column may be °F or K: the output's `temp`
                // is the °C the model used.
                ("temp", Some(t)) if s.profile.source.is_some() => format!("{t}"),
                _ => row
                    .text(&source_column(c, s))
                    .unwrap_or_default()
                    .to_string(),
            })
            .collect(),
    })
}

/// The input column a passthrough column comes from: the profile names `pos` and
/// `temp` (a rig's `Station`, `TempF`); `id` and `t` are as named.
fn source_column(name: &str, s: &SurveySettings) -> String {
    match name {
        "pos" => s.profile.columns.pos.to_ascii_lowercase(),
        "temp" => s.profile.columns.temp.to_ascii_lowercase(),
        other => other.to_string(),
    }
}

/// The row's temperature in °C (the profile's column and unit), if it has one.
fn row_temperature(row: &Row<'_>, s: &SurveySettings) -> Result<Option<f64>, InputError> {
    let t = row.optional_number(&s.profile.columns.temp)?;
    Ok(t.map(|v| s.profile.temperature.to_celsius(v)))
}

/// The `qc_temp` cell: `pass` inside the calibrated range, else where it was.
fn temp_range_name(r: InRange) -> &'static str {
    match r {
        InRange::Inside => "pass",
        InRange::Below => "below",
        InRange::Above => "above",
        InRange::NotFinite => "not-finite",
    }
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

/// The CSV header for a file with `columns` (input `id`, `pos`, `t`, `temp` columns
/// are carried through when present; `pos` so a stand file's rows can be traced).
pub fn csv_header(columns: &[String], s: &SurveySettings) -> Vec<&'static str> {
    let mut header: Vec<&'static str> = PASSTHROUGH_COLUMNS
        .into_iter()
        .filter(|c| {
            let src = source_column(c, s);
            columns.iter().any(|h| h.eq_ignore_ascii_case(&src))
        })
        .collect();
    header.extend(["inc", "azi"]);
    match s.azimuth_reference {
        Some(AzimuthReference::Grid { .. }) => header.push("azi_grid"),
        Some(_) => header.push("azi_true"),
        None => {}
    }
    header.extend([
        "gtf",
        "mtf",
        "toolface",
        "toolface_kind",
        "g_total",
        "b_total",
        "dip",
    ]);
    if s.full_scale.is_some() {
        header.push("range");
    }
    header.extend(["qc_g_total", "qc_b_total", "qc_dip"]);
    if s.thermal.is_some()
        || s.gravity
            .as_ref()
            .is_some_and(|g| g.model.range().is_some())
    {
        header.push("qc_temp");
    }
    header.push("qc");
    if s.cal_digest.is_some() {
        header.push("cal_digest");
    }
    header
}

/// One output row's CSV fields, in [`csv_header`] order.
pub fn csv_fields(r: &SurveyRow, s: &SurveySettings) -> Vec<String> {
    let mut f: Vec<String> = r.passthrough.clone();
    f.push(format!("{:.6}", r.inc));
    f.push(cell(r.azi, 6));
    if s.azimuth_reference.is_some() {
        f.push(cell(r.azi_true, 6));
    }
    f.push(cell(r.gtf, 6));
    f.push(cell(r.mtf, 6));
    f.push(cell(r.toolface.map(|t| t.angle), 6));
    f.push(r.toolface.map(|t| t.kind.to_string()).unwrap_or_default());
    f.push(format!("{:.7}", r.g_total));
    f.push(cell(r.b_total, 3));
    f.push(cell(r.dip, 6));
    if s.full_scale.is_some() {
        f.push(match &r.over_range {
            Some(o) if !o.is_empty() => format!("over {}", o.join(" ")),
            _ => "ok".into(),
        });
    }
    f.push(verdict(Some(r.qc.g_total)).into());
    f.push(verdict(r.qc.b_total).into());
    f.push(verdict(r.qc.dip).into());
    if s.thermal.is_some()
        || s.gravity
            .as_ref()
            .is_some_and(|g| g.model.range().is_some())
    {
        f.push(r.qc.temp_range.unwrap_or_default().into());
    }
    f.push(if r.qc.pass { "pass" } else { "fail" }.into());
    if let Some(d) = &s.cal_digest {
        f.push(d.clone());
    }
    f
}

/// Reads `path` and surveys it, holding every row (for tests and small logs; the
/// command streams with [`survey_rows`]). Returns the header's columns and the rows.
pub fn run(path: &Path, s: &SurveySettings) -> Result<(Vec<String>, Vec<SurveyRow>), InputError> {
    let mut reader = open(path, &s.profile)?;
    let mut rows = Vec::new();
    survey_rows(&mut reader, s, |r| {
        rows.push(r.clone());
        Ok::<(), InputError>(())
    })?;
    Ok((reader.columns().to_vec(), rows))
}

/// Opens a raw survey CSV in `profile`'s layout; a column the profile names but the
/// file lacks is reported naming both.
pub fn open(
    path: &Path,
    profile: &Profile,
) -> Result<RowReader<std::io::BufReader<std::fs::File>>, InputError> {
    RowReader::open(path, &profile.raw_columns()).map_err(|e| profile_columns(e, profile))
}

/// A read error; missing columns name the profile that named them.
pub fn profile_columns(e: CsvError, profile: &Profile) -> InputError {
    if profile.source.is_some() && matches!(e.kind, CsvErrorKind::MissingColumns { .. }) {
        InputError::new(
            e.location.clone(),
            format!("{} (the columns are named by {profile})", e.kind),
        )
    } else {
        e.into()
    }
}
