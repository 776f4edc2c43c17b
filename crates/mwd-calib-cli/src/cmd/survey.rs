//! `mwd-calib survey`: surveys (INC, AZ, toolface, Gtotal, Btotal, dip, QC) from a
//! raw CSV.

use super::{angle, qc_limits, reference_field};
use crate::atomic::Output;
use crate::calfile::LoadedBlob;
use crate::files::Files;
use crate::survey::{self, GravityCorrection, SurveyRow, SurveySettings, ThermalCorrection};
use anyhow::{bail, Result};
use clap::Args;
use mwd_calib::read::csv::{RowReader, Table};
use mwd_calib::read::stand::{FieldOverrides, StandPosition};
use mwd_calib::read::workbook::{self, Format};
use mwd_calib::run::{ProfileRead, ScheduleSource, StandSource};
use mwd_core::blob::CalibrationModel;
use mwd_core::AzimuthReference;
use std::io::Write;
use std::path::{Path, PathBuf};

/// `mwd-calib survey` arguments.
#[derive(Debug, Args)]
pub struct SurveyArgs {
    /// The raw survey CSV.
    input: PathBuf,
    /// Correct the readings with this coefficient blob; without it the columns are
    /// taken as already in g and nT.
    #[arg(long)]
    cal: Option<PathBuf>,
    /// A public key (SPKI PEM) whose signatures on --cal are trusted; repeat for
    /// several. An unsigned blob, or one signed by another key, is warned about.
    #[arg(long, value_name = "P", requires = "cal")]
    trusted_key: Vec<PathBuf>,
    /// Refuse a --cal blob that is not signed by a --trusted-key.
    #[arg(long, requires = "cal")]
    require_signature: bool,
    /// The probe's temperature, °C, for every row (instead of the file's `temp`
    /// column): for a blob with a temperature model.
    #[arg(long, allow_negative_numbers = true)]
    temp: Option<f64>,
    /// Output file (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// The input's layout (columns, sensor axes, units) as a stand profile TOML
    /// (docs/usage.md "Stand profiles"), the same the fit read the stand data with.
    #[arg(long, value_name = "P.toml")]
    profile: Option<PathBuf>,
    /// The input is a time-series log and this file (CSV or workbook) its
    /// schedule of positions, as `fit --schedule` reads them: one survey per
    /// window (the mean of its samples), named by its position, beside the
    /// schedule's reference angles (inc_ref, d_inc, azi_ref, d_azi).
    #[arg(long, value_name = "FILE")]
    schedule: Option<PathBuf>,
    /// A schedule window's width around its centre time, seconds (overrides the
    /// profile's [schedule] window_s).
    #[arg(
        long,
        value_name = "S",
        allow_negative_numbers = true,
        requires = "schedule"
    )]
    window: Option<f64>,
    /// The input workbook's sheet, by name or 1-based number (default: the
    /// profile's [input] sheet, else the first).
    #[arg(long, value_name = "NAME")]
    sheet: Option<String>,
    /// The schedule workbook's sheet (default: the profile's [schedule] sheet,
    /// else the first).
    #[arg(long, value_name = "NAME", requires = "schedule")]
    schedule_sheet: Option<String>,
    /// Write JSON instead of CSV.
    #[arg(long)]
    json: bool,
    /// Reference gravity in the accelerometer's unit (1 for g, 9.80665 for m/s²).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    gravity: f64,
    /// Reference total field, nT: enables the Btotal check.
    #[arg(long, allow_negative_numbers = true)]
    field_total: Option<f64>,
    /// Reference dip, degrees: enables the dip check.
    #[arg(long, allow_negative_numbers = true)]
    dip: Option<f64>,
    /// Magnetic declination, degrees east: adds the azi_true column.
    #[arg(long, allow_hyphen_values = true)]
    declination: Option<f64>,
    /// Grid convergence, degrees: the column is then azi_grid, grid azimuth (needs --declination).
    #[arg(long, allow_hyphen_values = true, requires = "declination")]
    convergence: Option<f64>,
    /// Gtotal tolerance, mg (thousandths of the reference gravity).
    #[arg(long, default_value_t = mwd_core::qc::INDUSTRY_G_TOTAL_G * 1e3, allow_negative_numbers = true)]
    g_tol_mg: f64,
    /// Btotal tolerance, nT.
    #[arg(long, default_value_t = mwd_core::qc::INDUSTRY_B_TOTAL_NT, allow_negative_numbers = true)]
    b_tol: f64,
    /// Dip tolerance, degrees.
    #[arg(long, default_value_t = mwd_core::qc::INDUSTRY_DIP_DEG, allow_negative_numbers = true)]
    dip_tol: f64,
    /// Inclination below which magnetic toolface is reported, degrees.
    #[arg(long, default_value_t = mwd_core::DEFAULT_TOOLFACE_SWITCH_DEG, allow_negative_numbers = true)]
    toolface_switch: f64,
}

/// Checks the blob's signature against the trusted keys: a signature that names a
/// trusted key and fails is always an error; an unsigned blob or an unknown key is
/// a warning, or with `require` an error. Returns the calibration digest.
fn check_trust(
    cal: &Path,
    bytes: &[u8],
    trusted: &[crate::signing::TrustedKey],
    require: bool,
) -> Result<String> {
    use crate::signing::Trust;
    use mwd_calib::digest::hex;
    let report = crate::signing::check(bytes, trusted)?;
    let problem = match &report.trust {
        Trust::Verified { .. } => None,
        Trust::Invalid { key_id, key_file } => bail!(
            "{}: the signature by key {} does NOT verify against {}: the blob or its signature was changed",
            cal.display(),
            hex(key_id),
            key_file.display()
        ),
        Trust::Unsigned => Some("is unsigned".to_string()),
        Trust::UnknownKey { key_id } if trusted.is_empty() => Some(format!(
            "is signed by key {}, but no --trusted-key was given to check it",
            hex(key_id)
        )),
        Trust::UnknownKey { key_id } => Some(format!(
            "is signed by key {}, which is none of the --trusted-key files",
            hex(key_id)
        )),
    };
    if let Some(p) = problem {
        if require {
            bail!(
                "{} {p}; --require-signature needs a blob signed by a --trusted-key",
                cal.display()
            );
        }
        eprintln!(
            "mwd-calib: warning: {} {p} (calibration digest {})",
            cal.display(),
            report.digest
        );
    }
    Ok(report.digest)
}

/// An accelerometer-only blob: no magnetic reference can be checked, and the
/// input's layout must be the accelerometer's alone (a profile that maps
/// magnetometer channels is refused: its readings would be dropped unseen).
fn gravity_only(a: &SurveyArgs, what: &str, s: &mut SurveySettings) -> Result<()> {
    for (given, flag) in [
        (a.field_total.is_some(), "--field-total"),
        (a.dip.is_some(), "--dip"),
        (a.declination.is_some(), "--declination"),
    ] {
        if given {
            bail!(
                "{flag}: {what}: it measures no field, so there is no Btotal, dip or azimuth to check or refer"
            );
        }
    }
    if s.profile.source.is_some() && s.profile.sensors.has(mwd_core::Sensor::Magnetometer) {
        bail!(
            "{}: the profile maps magnetometer channels, but {what}: use a profile with sensors = \"accelerometer\"",
            s.profile
        );
    }
    s.profile.sensors = mwd_core::SensorSet::Accelerometer;
    Ok(())
}

/// Survey input with magnetometer columns against an accelerometer-only blob is
/// refused, not half-used: the log is most likely a full probe's (the wrong blob),
/// and its azimuths would vanish without a word.
fn stray_magnetometer_columns(input: &Path, columns: &[String], s: &SurveySettings) -> Result<()> {
    let stray: Vec<&str> = s
        .profile
        .columns
        .mag
        .iter()
        .filter(|c| columns.contains(c))
        .map(String::as_str)
        .collect();
    if !stray.is_empty() {
        bail!(
            "{}: has magnetometer column(s) {}, but the blob is an accelerometer-only calibration, which cannot correct them: survey a file without them (or read it through a profile with sensors = \"accelerometer\"), or use the probe's two-triad blob",
            input.display(),
            stray.join(", ")
        );
    }
    Ok(())
}

/// Runs `mwd-calib survey`: validates every flag, checks the output, then reads,
/// surveys and writes one row at a time (bounded memory), into the atomic
/// temporary file that replaces the output only when every row surveyed.
pub fn run(a: &SurveyArgs) -> Result<()> {
    Files::new()
        .input("the input file", &a.input)
        .input_opt("--cal", a.cal.as_deref())
        .inputs("--trusted-key", &a.trusted_key)
        .input_opt("--profile", a.profile.as_deref())
        .input_opt("--schedule", a.schedule.as_deref())
        .output_opt("--output", a.output.as_deref())
        .check()?;
    let reference = reference_field(a.gravity, a.field_total, a.dip)?;
    let g_tol = a.g_tol_mg * 1e-3 * a.gravity;
    let limits = qc_limits(
        (
            "g-tol-mg",
            if a.g_tol_mg.is_finite() {
                g_tol
            } else {
                a.g_tol_mg
            },
        ),
        ("b-tol", a.b_tol),
        ("dip-tol", a.dip_tol),
    )
    .map_err(|e| {
        // --g-tol-mg is named by its own value, not the converted one.
        if e.to_string().starts_with("--g-tol-mg") {
            anyhow::anyhow!(
                "--g-tol-mg {}: the Gtotal tolerance must be a finite number ≥ 0",
                a.g_tol_mg
            )
        } else {
            e
        }
    })?;
    angle("toolface-switch", a.toolface_switch, 90.0)?;
    if a.toolface_switch < 0.0 {
        bail!(
            "--toolface-switch must be within 0…90 degrees, got {}",
            a.toolface_switch
        );
    }
    if let Some(d) = a.declination {
        angle("declination", d, 180.0)?;
    }
    if let Some(c) = a.convergence {
        angle("convergence", c, 180.0)?;
    }
    let mut s = SurveySettings {
        reference,
        limits,
        azimuth_reference: a.declination.map(|declination| match a.convergence {
            Some(convergence) => AzimuthReference::Grid {
                declination,
                convergence,
            },
            None => AzimuthReference::True { declination },
        }),
        toolface_switch: a.toolface_switch,
        ..SurveySettings::default()
    };
    if let Some(p) = &a.profile {
        s.profile = mwd_calib::read::profile::Profile::read(p)?;
    }
    if let Some(t) = a.temp {
        if !t.is_finite() || !(-273.15..=1000.0).contains(&t) {
            bail!("--temp {}: the probe's temperature must be a finite number of °C above absolute zero (and below 1000)", super::shown(t));
        }
    }
    let trusted = crate::signing::read_public_keys(&a.trusted_key)?;
    match &a.cal {
        Some(cal) => {
            let blob = LoadedBlob::read(cal)?;
            s.cal_digest = Some(check_trust(
                cal,
                &blob.bytes,
                &trusted,
                a.require_signature,
            )?);
            let model = &blob.calibration.model;
            let fs = |t: &mwd_core::ThermalTriadModel<f64>| t.axes.map(|p| p.full_scale);
            let triads = model.triads();
            let [g0, g1, g2] = triads.accelerometer().map(fs).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: a magnetometer-only calibration: survey needs an accelerometer (inclination, toolface and azimuth all need gravity)",
                    cal.display()
                )
            })?;
            // An accelerometer-only blob's survey has no magnetometer channels; the
            // full scales of those are never compared.
            let [b0, b1, b2] = triads.magnetometer().map_or([f64::INFINITY; 3], fs);
            s.full_scale = Some([g0, g1, g2, b0, b1, b2]);
            if a.temp.is_some() && model.range().is_none() {
                bail!(
                    "--temp: {} is a single-temperature calibration; it has no temperature model to evaluate",
                    cal.display()
                );
            }
            match model {
                CalibrationModel::Constant(m) => {
                    s.correction = mwd_core::ProbeCorrection::new(m);
                }
                CalibrationModel::Thermal(t) => {
                    s.thermal = Some(ThermalCorrection {
                        model: *t,
                        source: cal.display().to_string(),
                        fixed_temp: a.temp,
                    });
                }
                CalibrationModel::ConstantTriad { .. } | CalibrationModel::ThermalTriad { .. } => {
                    let what = format!("{} is an accelerometer-only calibration", cal.display());
                    gravity_only(a, &what, &mut s)?;
                    s.gravity = Some(GravityCorrection {
                        model: model.clone(),
                        source: cal.display().to_string(),
                        fixed_temp: a.temp,
                    });
                }
            }
        }
        None if a.temp.is_some() => {
            bail!("--temp needs --cal with a temperature-compensated blob");
        }
        None => {}
    }
    if s.gravity.is_none() && s.profile.sensors != mwd_core::SensorSet::Both {
        // A profile that reads one triad: the accelerometer alone, uncorrected
        // (no blob), or refused against a blob that corrects both.
        if s.profile.sensors == mwd_core::SensorSet::Magnetometer {
            bail!(
                "{}: reads the magnetometer alone; survey needs an accelerometer (inclination, toolface and azimuth all need gravity)",
                s.profile
            );
        }
        if let Some(cal) = &a.cal {
            bail!(
                "{}: reads the accelerometer alone, but {} holds both triads: survey with a profile that maps the magnetometer too, or with an accelerometer-only blob",
                s.profile,
                cal.display()
            );
        }
        let what = format!("{} reads the accelerometer alone", s.profile);
        gravity_only(a, &what, &mut s)?;
        s.gravity = Some(GravityCorrection {
            model: mwd_core::blob::CalibrationModel::ConstantTriad {
                sensor: mwd_core::Sensor::Accelerometer,
                model: mwd_core::TriadModel::identity(),
            },
            source: "the uncorrected survey".into(),
            fixed_temp: None,
        });
    }
    if let Some(w) = a.window {
        super::positive_finite("window", w)?;
    }
    let input = read_input(a, &mut s)?;
    if s.gravity.is_some() && s.profile.source.is_none() && a.schedule.is_none() {
        stray_magnetometer_columns(&a.input, input.columns(), &s)?;
    }
    if a.temp.is_some() && input.columns().contains(&s.profile.columns.temp) {
        bail!(
            "--temp: {} has a '{}' column; --temp is for a file without one (the rows' own temperatures are used)",
            a.input.display(),
            s.profile.columns.temp
        );
    }
    let mut out = Output::open(a.output.as_deref())?;
    let to_stdout = a.output.as_deref().is_none_or(|o| o == Path::new("-"));
    let io = |e: std::io::Error| {
        if to_stdout {
            anyhow::Error::new(e).context("cannot write to standard output")
        } else {
            anyhow::Error::new(e).context("cannot write the output")
        }
    };
    let mut input = input;
    let references = match &input {
        Input::Windows(_, p) => Some(p.clone()),
        _ => None,
    };
    // The schedule's reference angles and the survey's differences from them.
    let reference_of = |i: usize, r: &SurveyRow| {
        references
            .as_ref()
            .and_then(|p| p.get(i))
            .map(|p| WindowReference {
                inc_ref: p.inc,
                d_inc: r.inc - p.inc,
                // One triad has no azimuth to compare.
                azi_ref: s.gravity.is_none().then_some(p.azi),
                d_azi: r.azi.map(|a| mwd_core::angle_difference(a, p.azi)),
            })
    };
    if a.json {
        let mut first = true;
        let mut i = 0;
        input.survey(&s, |r| -> Result<()> {
            let sep = if first { "[\n" } else { ",\n" };
            first = false;
            out.write_all(sep.as_bytes()).map_err(io)?;
            let j = match reference_of(i, r) {
                Some(reference) => serde_json::to_string_pretty(&WindowRow {
                    survey: r,
                    reference,
                })?,
                None => serde_json::to_string_pretty(r)?,
            };
            i += 1;
            for (i, l) in j.lines().enumerate() {
                if i > 0 {
                    out.write_all(b"\n").map_err(io)?;
                }
                out.write_all(b"  ").map_err(io)?;
                out.write_all(l.as_bytes()).map_err(io)?;
            }
            Ok(())
        })?;
        out.write_all(b"\n]\n").map_err(io)?;
    } else {
        let mut w = csv::Writer::from_writer(&mut out);
        let mut header = survey::csv_header(input.columns(), &s);
        if references.is_some() {
            header.extend(["inc_ref", "d_inc", "azi_ref", "d_azi"]);
        }
        w.write_record(header).map_err(|e| io(e.into()))?;
        let mut i = 0;
        input.survey(&s, |r| -> Result<()> {
            // The csv writer quotes an id that needs it.
            let mut fields = survey::csv_fields(r, &s);
            if let Some(c) = reference_of(i, r) {
                fields.extend([
                    format!("{:.6}", c.inc_ref),
                    format!("{:.6}", c.d_inc),
                    c.azi_ref.map(|a| format!("{a:.6}")).unwrap_or_default(),
                    c.d_azi.map(|d| format!("{d:.6}")).unwrap_or_default(),
                ]);
            }
            i += 1;
            w.write_record(fields).map_err(|e| io(e.into()))?;
            Ok(())
        })?;
        w.flush().map_err(io)?;
    }
    out.finish()
}

/// A schedule window's reference angles beside its survey.
#[derive(Debug, Clone, Copy, serde::Serialize)]
struct WindowReference {
    /// The schedule's inclination, degrees.
    inc_ref: f64,
    /// Surveyed minus reference inclination, degrees.
    d_inc: f64,
    /// The schedule's magnetic azimuth, degrees (none for an accelerometer alone).
    azi_ref: Option<f64>,
    /// Surveyed minus reference azimuth, degrees (none without one).
    d_azi: Option<f64>,
}

/// A window's survey and its reference, as one JSON object.
#[derive(serde::Serialize)]
struct WindowRow<'a> {
    #[serde(flatten)]
    survey: &'a SurveyRow,
    #[serde(flatten)]
    reference: WindowReference,
}

/// What `survey` reads: a CSV streamed row by row, a workbook's sheet, or a
/// log's schedule windows (each the mean of its samples, in the tool frame).
enum Input {
    Stream(Box<RowReader<std::io::BufReader<std::fs::File>>>),
    Sheet(Table),
    Windows(Table, Vec<StandPosition>),
}

impl Input {
    fn columns(&self) -> &[String] {
        match self {
            Input::Stream(r) => r.columns(),
            Input::Sheet(t) | Input::Windows(t, _) => t.columns(),
        }
    }

    fn survey(
        &mut self,
        s: &SurveySettings,
        emit: impl FnMut(&SurveyRow) -> Result<()>,
    ) -> Result<u64> {
        match self {
            Input::Stream(r) => survey::survey_rows(r, s, emit),
            Input::Sheet(t) | Input::Windows(t, _) => survey::survey_table(t, s, emit),
        }
    }
}

/// Reads the input as `fit` would: a log with its schedule (through the
/// profile, averaged per window), a workbook's sheet, or a CSV file.
fn read_input(a: &SurveyArgs, s: &mut SurveySettings) -> Result<Input> {
    if let Some(sched) = &a.schedule {
        let profile = ProfileRead {
            profile: s.profile.clone(),
            digest: None,
        };
        let source = StandSource {
            input: &a.input,
            sheet: a.sheet.as_deref(),
            schedule: Some(ScheduleSource {
                path: sched,
                sheet: a.schedule_sheet.as_deref(),
                window_s: a.window,
            }),
            profile: &profile,
            overrides: FieldOverrides {
                b_total: a.field_total,
                dip: a.dip,
                declination: a.declination,
            },
            digests: false,
        };
        let stand = source
            .read()
            .map_err(|e| super::fit::source_error(e, a.profile.is_some(), true))?;
        // The windows are in the tool frame, g, nT and °C: surveyed in the default
        // layout, the profile's sensor set kept.
        let sensors = stand.data.sensors;
        let gravity_only = sensors == mwd_core::SensorSet::Accelerometer;
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["pos", "temp", "gx", "gy", "gz"];
        if !gravity_only {
            header.extend(["bx", "by", "bz"]);
        }
        w.write_record(&header)?;
        for p in &stand.data.positions {
            let mut f = vec![
                p.id.clone(),
                p.temp.map(|t| t.to_string()).unwrap_or_default(),
            ];
            f.extend(p.g_raw.to_array().map(|v| v.to_string()));
            if !gravity_only {
                f.extend(p.b_raw.to_array().map(|v| v.to_string()));
            }
            w.write_record(&f)?;
        }
        let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
        s.profile = mwd_calib::read::profile::Profile {
            sensors,
            ..Default::default()
        };
        let table = Table::parse(sched, &bytes, &s.profile.raw_columns())?;
        return Ok(Input::Windows(table, stand.data.positions));
    }
    if Format::of(&a.input)?.is_workbook() {
        let sheet = a.sheet.as_deref().or(s.profile.sheet.as_deref());
        let mut columns = s.profile.raw_columns();
        if s.profile.expects_temperature() {
            columns.push(s.profile.columns.temp.as_str());
        }
        let (_, table) = workbook::read_table(&a.input, sheet, &columns)
            .map_err(|e| survey::profile_columns(e, &s.profile))?;
        return Ok(Input::Sheet(table));
    }
    if a.sheet.is_some() {
        bail!(
            "--sheet: {} is not a workbook (.xlsx, .ods): a CSV file has no sheets",
            a.input.display()
        );
    }
    Ok(Input::Stream(Box::new(survey::open(&a.input, &s.profile)?)))
}
