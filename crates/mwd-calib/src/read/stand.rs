//! Stand data: the positions of a calibration-stand run (reference angles, averaged raw
//! readings) and the reference field it was made in, as [`crate::fit::fit`] takes them;
//! and the stand CSV (DESIGN.md "Stand CSV") that holds them: one or more rows per
//! stand position, rows sharing a `pos` averaged, `# key = value` lines carrying the
//! reference field. Errors that need a file, line and column are raised while reading.

use crate::read::csv::{CsvError, CsvErrorKind, Row, Table};
use crate::read::input::Location;
use crate::read::profile::Profile;
use mwd_core::blob::Sensor;
use mwd_core::{SensorSet, Vec3};
use std::fmt;
use std::path::Path;

/// The stand CSV's required columns.
pub const STAND_COLUMNS: [&str; 10] = [
    "pos", "inc", "azi", "hs", "gx", "gy", "gz", "bx", "by", "bz",
];

/// One stand position, its samples averaged: what the fit needs of it.
#[derive(Debug, Clone, PartialEq)]
pub struct StandPosition {
    /// The position's id (`pos` column).
    pub id: String,
    /// Reference inclination, degrees.
    pub inc: f64,
    /// Reference magnetic azimuth, degrees.
    pub azi: f64,
    /// Reference high-side toolface, degrees.
    pub hs: f64,
    /// Mean raw accelerometer reading.
    pub g_raw: Vec3<f64>,
    /// Mean raw magnetometer reading.
    pub b_raw: Vec3<f64>,
    /// Number of rows averaged.
    pub samples: usize,
    /// Largest per-channel sample standard deviation of the accelerometer (raw units).
    pub g_scatter: Option<f64>,
    /// Largest per-channel sample standard deviation of the magnetometer (raw units).
    pub b_scatter: Option<f64>,
    /// Mean temperature, °C, when given.
    pub temp: Option<f64>,
}

/// The reference field a stand run was made in: it fixes the magnetometer's scale
/// (Btotal) and the direction the stand angles imply for the field (dip).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldReference {
    /// Total field, nT.
    pub b_total: f64,
    /// Dip, degrees.
    pub dip: f64,
    /// Declination, degrees (for reporting true azimuth).
    pub declination: Option<f64>,
}

/// A parsed stand file: the positions and field for the fit, and where they came from
/// for the report.
#[derive(Debug, Clone)]
pub struct StandData {
    /// The positions, in order of first appearance.
    pub positions: Vec<StandPosition>,
    /// The line of each position's first row (`lines[i]` for `positions[i]`); empty
    /// when the data did not come from a file.
    pub lines: Vec<u64>,
    /// The reference field ([`UNUSED_FIELD`] for data without a magnetometer
    /// whose file names none).
    pub field: FieldReference,
    /// The probe id from `# probe = …`, if any.
    pub probe: Option<String>,
    /// Number of data rows.
    pub rows: usize,
    /// The triads the data hold. A triad not held reads as zeros in every
    /// position (`g_raw` or `b_raw`), which nothing fits or surveys.
    pub sensors: SensorSet,
}

/// Values that override the file's metadata (the CLI's `--field-total`, `--dip`,
/// `--declination`).
#[derive(Debug, Clone, Copy, Default)]
pub struct FieldOverrides {
    /// `--field-total`.
    pub b_total: Option<f64>,
    /// `--dip`.
    pub dip: Option<f64>,
    /// `--declination`.
    pub declination: Option<f64>,
}

/// A stand angle column, for error messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceAngle {
    /// `inc`.
    Inclination,
    /// `azi`.
    Azimuth,
    /// `hs`.
    HighSide,
}

impl ReferenceAngle {
    /// The CSV column.
    pub fn column(self) -> &'static str {
        match self {
            ReferenceAngle::Inclination => "inc",
            ReferenceAngle::Azimuth => "azi",
            ReferenceAngle::HighSide => "hs",
        }
    }
}

impl fmt::Display for ReferenceAngle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.column())
    }
}

/// Why a stand file cannot be used; every variant says where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StandError {
    /// The CSV itself is malformed (missing column, bad number, …).
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// A row has no position id.
    #[error("{at}: empty cell, expected a position id")]
    NoPositionId {
        /// The cell.
        at: Location,
    },
    /// An inclination outside 0…180° (as the profile's `[angles]` convert it).
    #[error("{at}: inclination {value}{} is outside 0…180°", converted.map(|c| format!(" (by the profile's inclination_offset and inclination_sign, {c})")).unwrap_or_default())]
    InclinationOutOfRange {
        /// The cell.
        at: Location,
        /// The value, degrees.
        value: f64,
        /// The inclination the profile makes of it, when it converts.
        converted: Option<f64>,
    },
    /// A temperature no probe has: below absolute zero or above the 1000 °C a
    /// blob's calibrated range may reach.
    #[error("{at}: temperature {} °C is not a probe's (−273.15…1000 °C)", readable(*value))]
    TemperatureOutOfRange {
        /// The cell.
        at: Location,
        /// The value, °C.
        value: f64,
    },
    /// An elevation (a profile's `inclination = "elevation"`) outside −90…90°.
    #[error("{at}: elevation {value} is outside −90…90°")]
    ElevationOutOfRange {
        /// The cell.
        at: Location,
        /// The value, degrees.
        value: f64,
    },
    /// A column the profile names is not in the file.
    #[error("{error} (the columns are named by {profile})")]
    ProfileColumns {
        /// The profile.
        profile: String,
        /// The missing-column error, naming the file (boxed: it is large).
        error: Box<CsvError>,
    },
    /// An azimuth or high side outside −360…720°.
    #[error("{at}: angle {value} is outside −360…720°")]
    AngleOutOfRange {
        /// The cell.
        at: Location,
        /// The value, degrees.
        value: f64,
    },
    /// Two rows of one position disagree on a reference angle.
    #[error("{at}: position '{position}' has {angle} {here} here but {there} on line {first_line}: rows of one position must share its reference angles")]
    InconsistentReference {
        /// The later cell.
        at: Location,
        /// The position.
        position: String,
        /// Which angle.
        angle: ReferenceAngle,
        /// Its value in this row, degrees.
        here: f64,
        /// Its value in the position's first row, degrees.
        there: f64,
        /// The line of the position's first row.
        first_line: u64,
    },
    /// A position's samples span more than [`MAX_POSITION_TEMP_SPAN_C`]: the probe
    /// was not held at one temperature, so the position belongs to no plateau.
    #[error(
        "{at}: position '{position}' (from line {first_line}) has samples at {min:.2}…{max:.2} °C, more than {MAX_POSITION_TEMP_SPAN_C} °C apart: its samples straddle temperatures; hold each position at one temperature (let the probe settle), or give it a new name per temperature"
    )]
    StraddlingTemperatures {
        /// The row that widened the span too far.
        at: Location,
        /// The position.
        position: String,
        /// The coldest sample, °C.
        min: f64,
        /// The warmest sample, °C.
        max: f64,
        /// The line of the position's first row.
        first_line: u64,
    },
    /// A position's mean reading is zero or not finite.
    #[error("{at}: position '{position}' has a zero or non-finite mean {sensor} reading")]
    BadReading {
        /// The position's first row.
        at: Location,
        /// The position.
        position: String,
        /// The triad.
        sensor: Sensor,
    },
    /// Neither the file nor the overrides give the field total.
    #[error(
        "{at}: no reference field total: add a '# field_total_nt = …' line or pass --field-total"
    )]
    NoFieldTotal {
        /// The file.
        at: Location,
    },
    /// Neither the file nor the overrides give the dip.
    #[error("{at}: no reference dip: add a '# dip_deg = …' line or pass --dip")]
    NoDip {
        /// The file.
        at: Location,
    },
    /// The field total is not positive.
    #[error("{at}: field total {value} nT must be positive")]
    FieldTotalNotPositive {
        /// The file.
        at: Location,
        /// The value, nT.
        value: f64,
    },
    /// The dip is outside ±90°.
    #[error("{at}: dip {value}° is outside −90…90°")]
    DipOutOfRange {
        /// The file.
        at: Location,
        /// The value, degrees.
        value: f64,
    },
}

/// One row's values.
struct RowValues {
    id: String,
    inc: f64,
    azi: f64,
    hs: f64,
    raw: [f64; 6],
    temp: Option<f64>,
}

/// A number for a message: plain, or in exponent form when plain would run to
/// hundreds of digits.
fn readable(v: f64) -> String {
    if v.abs() < 1e6 {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Largest spread of one position's sample temperatures, °C. Rows of a position
/// name more than this from the position's mean temperature are the same name at
/// another plateau: a new position (a position is its name and its plateau).
pub const MAX_POSITION_TEMP_SPAN_C: f64 = 5.0;

struct Accumulator {
    pos: StandPosition,
    line: u64,
    sum_sq: [f64; 6],
    temp_sum: f64,
    temp_n: usize,
    temp_min: f64,
    temp_max: f64,
}

/// The largest per-channel sample standard deviation of `n` samples from their
/// sums and sums of squares (`None` below two samples).
pub(crate) fn scatter(sum: [f64; 3], sum_sq: [f64; 3], n: usize) -> Option<f64> {
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    sum.iter()
        .zip(sum_sq)
        .map(|(s, q)| ((q - s * s / nf) / (nf - 1.0)).max(0.0).sqrt())
        .reduce(f64::max)
}

/// Reads and checks a stand file.
pub fn read(path: &Path, overrides: FieldOverrides) -> Result<StandData, StandError> {
    read_with(path, overrides, &Profile::default())
}

/// Reads and checks a stand file written in `profile`'s layout, converting it to
/// the tool frame and units of DESIGN.md.
pub fn read_with(
    path: &Path,
    overrides: FieldOverrides,
    profile: &Profile,
) -> Result<StandData, StandError> {
    read_in(path, None, overrides, profile)
}

/// [`read_with`] for a stand file that may be a workbook: its worksheet `sheet`
/// (else the profile's `[input] sheet`, else the first).
pub fn read_in(
    path: &Path,
    sheet: Option<&str>,
    overrides: FieldOverrides,
    profile: &Profile,
) -> Result<StandData, StandError> {
    let table = table_in(path, sheet, &required_columns(profile), profile)?;
    parse_with(&table, overrides, profile)
}

/// Reads `path` as a table with the `required` columns: a CSV file streamed, a
/// workbook's sheet (`sheet`, else the profile's, else the first) read bounded.
pub(crate) fn table_in(
    path: &Path,
    sheet: Option<&str>,
    required: &[&str],
    profile: &Profile,
) -> Result<Table, StandError> {
    let format = crate::read::workbook::Format::of(path)?;
    let table = if format.is_workbook() {
        crate::read::workbook::read_table(path, sheet.or(profile.sheet.as_deref()), required)
            .map(|(_, t)| t)
    } else {
        Table::read(path, required)
    };
    table.map_err(|e| located(e, profile))
}

/// Parses stand file `bytes` (named `path`) in `profile`'s layout: a CSV file, or
/// for a `.xlsx` / `.ods` name the worksheet `sheet` (else the profile's
/// `[input] sheet`, else the first).
pub fn parse_bytes(
    path: &Path,
    bytes: &[u8],
    overrides: FieldOverrides,
    profile: &Profile,
) -> Result<StandData, StandError> {
    parse_bytes_in(path, bytes, None, overrides, profile)
}

/// [`parse_bytes`] with the worksheet named.
pub fn parse_bytes_in(
    path: &Path,
    bytes: &[u8],
    sheet: Option<&str>,
    overrides: FieldOverrides,
    profile: &Profile,
) -> Result<StandData, StandError> {
    let sheet = sheet.or(profile.sheet.as_deref());
    let table = crate::read::workbook::parse_table(path, bytes, sheet, &required_columns(profile))
        .map_err(|e| located(e, profile))?;
    parse_with(&table, overrides, profile)
}

/// The columns a stand table is read with: a profile file's layout, or for the
/// default layout the position and angle columns (the header then decides the
/// sensor set, [`resolve_sensors`]).
fn required_columns(profile: &Profile) -> Vec<&str> {
    if profile.source.is_some() {
        profile.stand_columns()
    } else {
        let c = &profile.columns;
        vec![
            c.pos.as_str(),
            c.inc.as_str(),
            c.azi.as_str(),
            c.hs.as_str(),
        ]
    }
}

/// `profile` for `table`'s header ([`Profile::for_header`]), its channel columns
/// checked present.
pub(crate) fn resolve_sensors(table: &Table, profile: &Profile) -> Result<Profile, StandError> {
    let p = profile.for_header(table.columns());
    let expected: Vec<String> = p.stand_columns().into_iter().map(str::to_string).collect();
    let missing: Vec<String> = expected.iter().filter(|c| !table.has(c)).cloned().collect();
    if !missing.is_empty() {
        let e = CsvError::new(
            table.header_location(),
            CsvErrorKind::MissingColumns {
                missing,
                header: table.columns().into(),
                sheet: table.sheet().map(|o| Box::new(o.note(&expected))),
            },
        );
        return Err(located(e, profile));
    }
    Ok(p)
}

/// A missing column named by a profile file says which profile named it.
pub(crate) fn located(e: CsvError, profile: &Profile) -> StandError {
    if profile.source.is_some() && matches!(e.kind, CsvErrorKind::MissingColumns { .. }) {
        StandError::ProfileColumns {
            profile: profile.name(),
            error: Box::new(e),
        }
    } else {
        StandError::Csv(e)
    }
}

/// Checks and averages a parsed stand table.
pub fn parse(table: &Table, overrides: FieldOverrides) -> Result<StandData, StandError> {
    parse_with(table, overrides, &Profile::default())
}

/// Checks and averages a parsed stand table in `profile`'s layout.
pub fn parse_with(
    table: &Table,
    overrides: FieldOverrides,
    profile: &Profile,
) -> Result<StandData, StandError> {
    let profile = &resolve_sensors(table, profile)?;
    let mut acc: Vec<Accumulator> = Vec::new();
    for row in table.rows() {
        let v = row_values(&row, profile)?;
        match acc.iter_mut().find(|a| a.takes(&v.id, v.temp)) {
            Some(a) => a.add(&row, v, &profile.columns.temp)?,
            None => {
                // The same name again at another plateau must be clear of the
                // earlier one: within twice the span it is one position whose
                // samples drift (−4.9, 0, 4.9 °C would otherwise split in
                // two), not two plateaus.
                let mean = |a: &Accumulator| a.temp_sum / a.temp_n as f64;
                let nearest = v.temp.and_then(|t| {
                    acc.iter()
                        .filter(|a| a.pos.id == v.id && a.temp_n > 0)
                        .min_by(|a, b| (t - mean(a)).abs().total_cmp(&(t - mean(b)).abs()))
                        .map(|a| (t, a))
                });
                if let Some((t, a)) = nearest {
                    if (t - mean(a)).abs() <= 2.0 * MAX_POSITION_TEMP_SPAN_C {
                        return Err(StandError::StraddlingTemperatures {
                            at: row.location(&profile.columns.temp),
                            position: v.id.clone(),
                            min: a.temp_min.min(t),
                            max: a.temp_max.max(t),
                            first_line: a.line,
                        });
                    }
                }
                acc.push(Accumulator::new(row.line(), v));
            }
        }
    }
    let mut positions = Vec::with_capacity(acc.len());
    let mut lines = Vec::with_capacity(acc.len());
    for a in acc {
        let line = a.line;
        let p = a.finish(profile.sensors);
        check_readings(table, line, &p, profile.sensors)?;
        positions.push(p);
        lines.push(line);
    }
    Ok(StandData {
        positions,
        lines,
        field: field_for(&[table], overrides, profile.sensors)?,
        probe: table.metadata_text("probe").map(str::to_string),
        rows: table.len(),
        sensors: profile.sensors,
    })
}

/// The values of one row, range-checked, in the tool frame and units.
fn row_values(row: &Row<'_>, profile: &Profile) -> Result<RowValues, StandError> {
    let (id, inc, azi, hs) = reference(row, profile)?;
    let (raw, temp) = channels(row, profile)?;
    Ok(RowValues {
        id,
        inc,
        azi,
        hs,
        raw,
        temp,
    })
}

/// A row's position id and reference angles (inclination, magnetic azimuth, high
/// side, degrees), range-checked and converted by `profile`'s conventions.
pub(crate) fn reference(
    row: &Row<'_>,
    profile: &Profile,
) -> Result<(String, f64, f64, f64), StandError> {
    let c = &profile.columns;
    let id = row
        .text(&c.pos)
        .ok_or_else(|| StandError::NoPositionId {
            at: row.location(&c.pos),
        })?
        .to_string();
    let inc = row.number(&c.inc)?;
    if profile.elevation {
        if !(-90.0..=90.0).contains(&inc) {
            return Err(StandError::ElevationOutOfRange {
                at: row.location(&c.inc),
                value: inc,
            });
        }
    } else if !(0.0..=180.0).contains(&profile.inclination(inc)) {
        return Err(StandError::InclinationOutOfRange {
            at: row.location(&c.inc),
            value: inc,
            converted: (profile.inclination_offset != 0.0 || profile.inclination_sign != 1.0)
                .then(|| profile.inclination(inc)),
        });
    }
    let inc = profile.inclination(inc);
    let angle = |c: &str| -> Result<f64, StandError> {
        let v = row.number(c)?;
        if !(-360.0..=720.0).contains(&v) {
            return Err(StandError::AngleOutOfRange {
                at: row.location(c),
                value: v,
            });
        }
        Ok(v)
    };
    let (azi, hs) = (
        profile.azimuth(angle(&c.azi)?),
        profile.high_side(angle(&c.hs)?),
    );
    Ok((id, inc, azi, hs))
}

/// A row's six channels in the tool frame and units (gx, gy, gz in g, bx, by, bz
/// in nT) and its temperature (°C) when the file has the column.
pub(crate) fn channels(
    row: &Row<'_>,
    profile: &Profile,
) -> Result<([f64; 6], Option<f64>), StandError> {
    let c = &profile.columns;
    // A triad the layout leaves out is not read: zeros, never fitted.
    let mut g = [0.0; 3];
    let mut b = [0.0; 3];
    if profile.sensors.has(Sensor::Accelerometer) {
        for (v, col) in g.iter_mut().zip(&c.accel) {
            *v = row.number(col)?;
        }
        g = profile.accelerometer.to_tool(g).to_array();
    }
    if profile.sensors.has(Sensor::Magnetometer) {
        for (v, col) in b.iter_mut().zip(&c.mag) {
            *v = row.number(col)?;
        }
        b = profile.magnetometer.to_tool(b).to_array();
    }
    let [gx, gy, gz] = g;
    let [bx, by, bz] = b;
    let raw = [gx, gy, gz, bx, by, bz];
    // A file with a temp column gives every row's temperature: a row without one
    // would silently move its position's mean (and plateau).
    let temp = if row.has_column(&c.temp) {
        let t = profile.temperature.to_celsius(row.number(&c.temp)?);
        // Otherwise 1e300 or −300 °C would be read, and the fit then fail naming
        // no line.
        if !(-273.15..=mwd_core::blob::MAX_TEMPERATURE_C).contains(&t) {
            return Err(StandError::TemperatureOutOfRange {
                at: row.location(&c.temp),
                value: t,
            });
        }
        Some(t)
    } else {
        None
    };
    Ok((raw, temp))
}

impl Accumulator {
    fn new(line: u64, v: RowValues) -> Self {
        let [gx, gy, gz, bx, by, bz] = v.raw;
        Accumulator {
            pos: StandPosition {
                id: v.id,
                inc: v.inc,
                azi: v.azi,
                hs: v.hs,
                g_raw: Vec3::new(gx, gy, gz),
                b_raw: Vec3::new(bx, by, bz),
                samples: 1,
                g_scatter: None,
                b_scatter: None,
                temp: None,
            },
            line,
            sum_sq: v.raw.map(|v| v * v),
            temp_sum: v.temp.unwrap_or(0.0),
            temp_n: usize::from(v.temp.is_some()),
            temp_min: v.temp.unwrap_or(f64::INFINITY),
            temp_max: v.temp.unwrap_or(f64::NEG_INFINITY),
        }
    }

    /// True when a row of this position's name at `temp` belongs to this position
    /// (the same plateau), not to the same name at another plateau.
    fn takes(&self, id: &str, temp: Option<f64>) -> bool {
        self.pos.id == id
            && match (temp, self.temp_n) {
                (Some(t), n) if n > 0 => {
                    (t - self.temp_sum / n as f64).abs() <= MAX_POSITION_TEMP_SPAN_C
                }
                _ => true,
            }
    }

    /// Adds a further row of the same position.
    fn add(&mut self, row: &Row<'_>, v: RowValues, temp_column: &str) -> Result<(), StandError> {
        for (angle, mine, theirs) in [
            (ReferenceAngle::Inclination, v.inc, self.pos.inc),
            (ReferenceAngle::Azimuth, v.azi, self.pos.azi),
            (ReferenceAngle::HighSide, v.hs, self.pos.hs),
        ] {
            if mwd_core::angle_difference(mine, theirs).abs() > 1e-9 {
                return Err(StandError::InconsistentReference {
                    at: row.location(angle.column()),
                    position: v.id,
                    angle,
                    here: mine,
                    there: theirs,
                    first_line: self.line,
                });
            }
        }
        let [gx, gy, gz, bx, by, bz] = v.raw;
        self.pos.g_raw = self.pos.g_raw + Vec3::new(gx, gy, gz);
        self.pos.b_raw = self.pos.b_raw + Vec3::new(bx, by, bz);
        self.pos.samples += 1;
        for (s, v) in self.sum_sq.iter_mut().zip(v.raw) {
            *s += v * v;
        }
        if let Some(t) = v.temp {
            self.temp_sum += t;
            self.temp_n += 1;
            self.temp_min = self.temp_min.min(t);
            self.temp_max = self.temp_max.max(t);
            if self.temp_max - self.temp_min > MAX_POSITION_TEMP_SPAN_C {
                return Err(StandError::StraddlingTemperatures {
                    at: row.location(temp_column),
                    position: self.pos.id.clone(),
                    min: self.temp_min,
                    max: self.temp_max,
                    first_line: self.line,
                });
            }
        }
        Ok(())
    }

    /// The position with its samples averaged.
    fn finish(self, sensors: SensorSet) -> StandPosition {
        let mut p = self.pos;
        let n = p.samples;
        let [q0, q1, q2, q3, q4, q5] = self.sum_sq;
        p.g_scatter = scatter(p.g_raw.to_array(), [q0, q1, q2], n)
            .filter(|_| sensors.has(Sensor::Accelerometer));
        p.b_scatter = scatter(p.b_raw.to_array(), [q3, q4, q5], n)
            .filter(|_| sensors.has(Sensor::Magnetometer));
        let inv = 1.0 / n as f64;
        p.g_raw = p.g_raw * inv;
        p.b_raw = p.b_raw * inv;
        p.temp = (self.temp_n > 0).then(|| self.temp_sum / self.temp_n as f64);
        p
    }
}

/// A zero mean reading (or one that overflowed) cannot be fitted.
pub(crate) fn check_readings(
    table: &Table,
    line: u64,
    p: &StandPosition,
    sensors: SensorSet,
) -> Result<(), StandError> {
    for (sensor, v) in [
        (Sensor::Accelerometer, p.g_raw),
        (Sensor::Magnetometer, p.b_raw),
    ] {
        if sensors.has(sensor) && (!v.is_finite() || v.norm() == 0.0) {
            return Err(StandError::BadReading {
                at: table.line_location(line),
                position: p.id.clone(),
                sensor,
            });
        }
    }
    Ok(())
}

/// The first of `tables` (a log, then its schedule) whose metadata has `key`, as a
/// number.
fn metadata_number(tables: &[&Table], key: &str) -> Result<Option<f64>, StandError> {
    for t in tables {
        if let Some(v) = t.metadata_number(key)? {
            return Ok(Some(v));
        }
    }
    Ok(None)
}

/// The field recorded for data without a magnetometer whose file names none: no
/// accelerometer fit, report or survey reads it (they need no field).
pub const UNUSED_FIELD: FieldReference = FieldReference {
    b_total: 50_000.0,
    dip: 60.0,
    declination: None,
};

/// [`field_reference`], which data without a magnetometer may lack
/// ([`UNUSED_FIELD`] then).
pub(crate) fn field_for(
    tables: &[&Table],
    overrides: FieldOverrides,
    sensors: SensorSet,
) -> Result<FieldReference, StandError> {
    match field_reference(tables, overrides) {
        Err(StandError::NoFieldTotal { .. } | StandError::NoDip { .. })
            if !sensors.has(Sensor::Magnetometer) =>
        {
            Ok(UNUSED_FIELD)
        }
        r => r,
    }
}

/// The reference field from the overrides, else the first of `tables` with the
/// metadata line.
pub(crate) fn field_reference(
    tables: &[&Table],
    overrides: FieldOverrides,
) -> Result<FieldReference, StandError> {
    let at = || match tables.first() {
        Some(t) => t.file_location(),
        None => Location::file(Path::new("")),
    };
    let b_total = match overrides.b_total {
        Some(v) => v,
        None => metadata_number(tables, "field_total_nt")?
            .ok_or_else(|| StandError::NoFieldTotal { at: at() })?,
    };
    let dip = match overrides.dip {
        Some(v) => v,
        None => {
            metadata_number(tables, "dip_deg")?.ok_or_else(|| StandError::NoDip { at: at() })?
        }
    };
    // The one validation of a reference field (mwd_core::ReferenceField::new).
    match mwd_core::ReferenceField::new(1.0, Some(b_total), Some(dip)) {
        Ok(_) => {}
        Err(mwd_core::QcError::Dip) => {
            return Err(StandError::DipOutOfRange {
                at: at(),
                value: dip,
            })
        }
        Err(_) => {
            return Err(StandError::FieldTotalNotPositive {
                at: at(),
                value: b_total,
            })
        }
    }
    let declination = match overrides.declination {
        Some(d) => Some(d),
        None => metadata_number(tables, "declination_deg")?,
    };
    Ok(FieldReference {
        b_total,
        dip,
        declination,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_text(text: &str) -> Result<StandData, StandError> {
        let t = Table::parse(Path::new("s.csv"), text.as_bytes(), &STAND_COLUMNS)?;
        parse(&t, FieldOverrides::default())
    }

    const HEAD: &str =
        "# field_total_nt = 50000\n# dip_deg = 60\npos,inc,azi,hs,gx,gy,gz,bx,by,bz\n";

    #[test]
    fn rows_of_a_position_are_averaged_and_keep_their_first_line() {
        let d = parse_text(&format!(
            "{HEAD}A,10,20,30,1,0,0,0,1,0\nB,50,20,30,0,1,0,1,0,0\nA,10,20,30,3,0,0,0,3,0\n"
        ))
        .unwrap();
        assert_eq!(d.positions.len(), 2);
        assert_eq!(d.lines, vec![4, 5]);
        assert_eq!(d.positions[0].samples, 2);
        assert_eq!(d.positions[0].g_raw, Vec3::new(2.0, 0.0, 0.0));
        assert_eq!(d.rows, 3);
        assert_eq!(d.field.b_total, 50_000.0);
    }

    #[test]
    fn a_zero_reading_names_the_sensor_and_line() {
        let e = parse_text(&format!(
            "{HEAD}A,10,20,30,1,0,0,0,1,0\nB,50,20,30,0,1,0,0,0,0\n"
        ))
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.csv:5: position 'B' has a zero or non-finite mean magnetometer reading"
        );
        assert!(matches!(
            e,
            StandError::BadReading {
                sensor: Sensor::Magnetometer,
                ..
            }
        ));
    }

    #[test]
    fn overrides_replace_the_metadata() {
        let t = Table::parse(
            Path::new("s.csv"),
            b"pos,inc,azi,hs,gx,gy,gz,bx,by,bz\nA,10,20,30,1,0,0,0,1,0\n",
            &STAND_COLUMNS,
        )
        .unwrap();
        assert!(matches!(
            parse(&t, FieldOverrides::default()),
            Err(StandError::NoFieldTotal { .. })
        ));
        let d = parse(
            &t,
            FieldOverrides {
                b_total: Some(48_000.0),
                dip: Some(-30.0),
                declination: Some(2.0),
            },
        )
        .unwrap();
        assert_eq!(
            d.field,
            FieldReference {
                b_total: 48_000.0,
                dip: -30.0,
                declination: Some(2.0)
            }
        );
    }
}
