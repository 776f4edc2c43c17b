//! Stand profiles: a stand's own CSV layout (column names, sensor axes, units, angle
//! conventions, temperature unit) described in TOML, so `fit` and `survey` read the
//! stand's files as written and still work in DESIGN.md's tool frame and units
//! (g, nT, inclination, high-side toolface, magnetic azimuth, °C). The default
//! profile is today's format, with every conversion the identity. `[input]`,
//! `[time]` and `[schedule]` say how to read a workbook's sheet and a time-series
//! log with its schedule ([`crate::read::workbook`], [`crate::read::schedule`]).
//!
//! See `fixtures/profiles/rotation-table.toml` and
//! `fixtures/profiles/rotation-table-series.toml` for commented examples.

use crate::read::input::Location;
use crate::STANDARD_GRAVITY;
use mwd_core::{Sensor, SensorSet, Vec3};
use serde::Deserialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// Largest profile file read, bytes: a profile is a few hundred bytes, and an endless
/// or huge input is not read to its end.
pub const MAX_PROFILE_BYTES: u64 = 64 * 1024;

/// Why a profile cannot be used; every variant names the file and, where there is
/// one, the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// The file cannot be read, is too large or is not UTF-8.
    #[error("{at}: cannot read the profile: {message}")]
    Read {
        /// The file.
        at: Location,
        /// What went wrong.
        message: String,
    },
    /// Not valid TOML for a profile (syntax, an unknown key or unit, a wrong type).
    #[error("{at}: {message}")]
    Syntax {
        /// The file and line.
        at: Location,
        /// The TOML reader's message (it names the key).
        message: String,
    },
    /// A field's value is unusable.
    #[error("{}: field '{field}': {why}", .file.display())]
    Field {
        /// The profile.
        file: PathBuf,
        /// The field, as `table.key`.
        field: String,
        /// What is wrong.
        why: String,
    },
}

/// A stand profile: how to read one stand's files. [`Profile::default`] is today's
/// format.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// The profile file, `None` for the default.
    pub source: Option<PathBuf>,
    /// The triads the stand's data hold (top-level `sensors`; default both): the
    /// channels of a triad not in the set are not columns of the layout. Without a
    /// profile, a stand file's header decides ([`Profile::for_header`]).
    pub sensors: SensorSet,
    /// Column names, lower-cased (CSV headers are matched case-insensitively).
    pub columns: Columns,
    /// The accelerometer's mapping and unit (to g).
    pub accelerometer: Triad,
    /// The magnetometer's mapping and unit (to nT).
    pub magnetometer: Triad,
    /// Inclination is `inclination_offset + inclination_sign · value`, degrees:
    /// `(0, 1)` for an inclination column, `(90, −1)` for elevation, `(90, 1)` for a
    /// rig that counts from horizontal with −90° pointing down.
    pub inclination_offset: f64,
    /// +1 or −1 (see [`Profile::inclination_offset`]).
    pub inclination_sign: f64,
    /// The inclination column holds elevation (`inclination = "elevation"`): its
    /// values are checked against −90…90° before the conversion.
    pub elevation: bool,
    /// The stand's toolface reading at high side (hs 0), degrees.
    pub toolface_zero: f64,
    /// +1 when the stand's toolface grows in DESIGN.md's sense, −1 otherwise.
    pub toolface_sign: f64,
    /// Added to the stand's azimuth to give magnetic azimuth, degrees.
    pub azimuth_offset: f64,
    /// How the temperature column's values become °C.
    pub temperature: TempScale,
    /// The worksheet a workbook stand file is read from (`[input] sheet`; `None`:
    /// the first).
    pub sheet: Option<String>,
    /// A time-series log's time column and unit (`[time]`).
    pub time: TimeColumn,
    /// How a schedule's windows are read and checked (`[schedule]`).
    pub schedule: ScheduleSettings,
}

/// A time-series log's time column: a time in some unit, or a sample index at a
/// known rate (a rig that writes no time).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeColumn {
    /// The column (lower-cased).
    pub column: String,
    /// Seconds per unit of the column (`1 / rate_hz` for a sample index).
    pub seconds_per_unit: f64,
    /// The column's value at the schedule's time 0 (`[time] origin`; a sample
    /// index's first value, when the schedule counts from it).
    pub origin: f64,
    /// Seconds per unit of the schedule's times: the log's unit, or seconds for a
    /// sample index (a schedule is written in time, not in samples).
    pub schedule_seconds_per_unit: f64,
}

impl TimeColumn {
    /// Seconds, on the schedule's clock, for the column's value `v`.
    pub fn seconds(&self, v: f64) -> f64 {
        (v - self.origin) * self.seconds_per_unit
    }
}

/// A schedule's columns and the window rules (docs/usage.md "Time-series logs").
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleSettings {
    /// The worksheet a workbook schedule is read from (`None`: the first).
    pub sheet: Option<String>,
    /// The centre-time column (lower-cased), in the log's time unit.
    pub time: String,
    /// The window-start column (with `end`, instead of a centre time).
    pub start: String,
    /// The window-end column.
    pub end: String,
    /// The window's width around a centre time, seconds.
    pub window_s: f64,
    /// Fewest samples a window may average.
    pub min_samples: usize,
    /// A window whose spread exceeds this many times the median window's is motion.
    pub motion_factor: f64,
    /// An accelerometer spread limit, g, instead of the median rule.
    pub max_spread_g: Option<f64>,
    /// A magnetometer spread limit, nT, instead of the median rule.
    pub max_spread_nt: Option<f64>,
}

impl Default for ScheduleSettings {
    fn default() -> Self {
        Self {
            sheet: None,
            time: "t".into(),
            start: "start".into(),
            end: "end".into(),
            window_s: DEFAULT_WINDOW_S,
            min_samples: DEFAULT_MIN_SAMPLES,
            motion_factor: DEFAULT_MOTION_FACTOR,
            max_spread_g: None,
            max_spread_nt: None,
        }
    }
}

/// A schedule window's default width, seconds: 100 samples of a 10 Hz log.
pub const DEFAULT_WINDOW_S: f64 = 10.0;
/// The fewest samples a window may average by default.
pub const DEFAULT_MIN_SAMPLES: usize = 5;
/// By default a window whose spread is over 5× the median window's is motion.
pub const DEFAULT_MOTION_FACTOR: f64 = 5.0;

/// The column names a profile gives (lower-cased).
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Position id.
    pub pos: String,
    /// Inclination (or elevation).
    pub inc: String,
    /// Azimuth.
    pub azi: String,
    /// Toolface.
    pub hs: String,
    /// Temperature (optional in the file).
    pub temp: String,
    /// The accelerometer's sensor X, Y, Z channels.
    pub accel: [String; 3],
    /// The magnetometer's sensor X, Y, Z channels.
    pub mag: [String; 3],
}

/// One triad: which signed sensor axis each tool axis is, and the unit conversion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triad {
    /// For tool x, y, z: the sensor axis (0 = X, 1 = Y, 2 = Z) and its sign.
    pub map: [(usize, f64); 3],
    /// Subtracted from the sensor X, Y, Z readings first (ADC counts' zero, one
    /// per channel: each ADC has its own).
    pub offset: [f64; 3],
    /// Multiplies the offset-free reading to give g or nT.
    pub scale: f64,
}

impl Triad {
    const IDENTITY: Triad = Triad {
        map: [(0, 1.0), (1, 1.0), (2, 1.0)],
        offset: [0.0; 3],
        scale: 1.0,
    };

    /// The sensor reading (X, Y, Z channels as written) in the tool frame and
    /// DESIGN.md's unit.
    pub fn to_tool(&self, sensor: [f64; 3]) -> Vec3<f64> {
        let mut u = sensor;
        for (v, o) in u.iter_mut().zip(self.offset) {
            *v = (*v - o) * self.scale;
        }
        let [x, y, z] = self
            .map
            .map(|(axis, sign)| sign * u.get(axis).copied().unwrap_or(f64::NAN));
        Vec3::new(x, y, z)
    }

    /// The inverse of [`Triad::to_tool`]: the sensor channels for a tool-frame
    /// reading (the simulator writing a stand's layout).
    pub fn to_sensor(&self, tool: Vec3<f64>) -> [f64; 3] {
        let mut s = [f64::NAN; 3];
        for ((axis, sign), v) in self.map.iter().zip(tool.to_array()) {
            if let (Some(c), Some(o)) = (s.get_mut(*axis), self.offset.get(*axis)) {
                *c = sign * v / self.scale + o;
            }
        }
        s
    }
}

/// A temperature unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
pub enum TempUnit {
    /// Degrees Celsius.
    #[default]
    #[serde(rename = "C", alias = "°C")]
    Celsius,
    /// Degrees Fahrenheit.
    #[serde(rename = "F", alias = "°F")]
    Fahrenheit,
    /// Kelvin.
    #[serde(rename = "K")]
    Kelvin,
}

/// How a temperature column's values become °C: a unit, counts through an offset
/// and a scale, or counts through a calibration table.
#[derive(Debug, Clone, PartialEq)]
pub enum TempScale {
    /// A temperature unit.
    Unit(TempUnit),
    /// `°C = (counts − offset) / per_degree`.
    Counts {
        /// The counts at 0 °C.
        offset: f64,
        /// Counts per °C (non-zero; negative for a sensor that falls with heat).
        per_degree: f64,
    },
    /// `(counts, °C)` points, counts strictly increasing (at least two):
    /// piecewise linear between them, the end segments extended beyond.
    Table(Vec<(f64, f64)>),
}

impl Default for TempScale {
    fn default() -> Self {
        Self::Unit(TempUnit::Celsius)
    }
}

impl TempScale {
    /// `v` (the column's value) in °C.
    pub fn to_celsius(&self, v: f64) -> f64 {
        match self {
            Self::Unit(u) => u.to_celsius(v),
            Self::Counts { offset, per_degree } => (v - offset) / per_degree,
            Self::Table(points) => {
                // The segment holding v, or the end segment nearest it.
                let seg = points
                    .windows(2)
                    .position(|w| w.get(1).is_some_and(|b| v <= b.0))
                    .unwrap_or(points.len().saturating_sub(2));
                match (points.get(seg), points.get(seg + 1)) {
                    (Some(a), Some(b)) => a.1 + (v - a.0) * (b.1 - a.1) / (b.0 - a.0),
                    _ => f64::NAN,
                }
            }
        }
    }

    /// The column's value for `c` °C (the inverse of [`TempScale::to_celsius`]; the
    /// simulator writing a rig's layout).
    pub fn from_celsius(&self, c: f64) -> f64 {
        match self {
            Self::Unit(TempUnit::Celsius) => c,
            Self::Unit(TempUnit::Fahrenheit) => c * 9.0 / 5.0 + 32.0,
            Self::Unit(TempUnit::Kelvin) => c + 273.15,
            Self::Counts { offset, per_degree } => offset + c * per_degree,
            Self::Table(points) => {
                let inverse: Vec<(f64, f64)> = points.iter().map(|(a, b)| (*b, *a)).collect();
                let mut sorted = inverse;
                sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
                Self::Table(sorted).to_celsius(c)
            }
        }
    }
}

impl TempUnit {
    /// `v` in °C.
    pub fn to_celsius(self, v: f64) -> f64 {
        match self {
            TempUnit::Celsius => v,
            TempUnit::Fahrenheit => (v - 32.0) * 5.0 / 9.0,
            TempUnit::Kelvin => v - 273.15,
        }
    }
}

impl Default for Profile {
    /// Today's format: DESIGN.md's column names, tool frame, g and nT, inclination,
    /// high-side toolface, magnetic azimuth, °C.
    fn default() -> Self {
        let s = |v: &str| v.to_string();
        Self {
            source: None,
            sensors: SensorSet::Both,
            columns: Columns {
                pos: s("pos"),
                inc: s("inc"),
                azi: s("azi"),
                hs: s("hs"),
                temp: s("temp"),
                accel: [s("gx"), s("gy"), s("gz")],
                mag: [s("bx"), s("by"), s("bz")],
            },
            accelerometer: Triad::IDENTITY,
            magnetometer: Triad::IDENTITY,
            inclination_offset: 0.0,
            inclination_sign: 1.0,
            elevation: false,
            toolface_zero: 0.0,
            toolface_sign: 1.0,
            azimuth_offset: 0.0,
            temperature: TempScale::default(),
            sheet: None,
            time: TimeColumn {
                column: s("t"),
                seconds_per_unit: 1.0,
                origin: 0.0,
                schedule_seconds_per_unit: 1.0,
            },
            schedule: ScheduleSettings::default(),
        }
    }
}

// ---- the TOML form ----

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileProfile {
    sensors: Option<FileSensors>,
    #[serde(default)]
    columns: FileColumns,
    #[serde(default)]
    accelerometer: FileTriad<AccelUnit>,
    #[serde(default)]
    magnetometer: FileTriad<MagUnit>,
    #[serde(default)]
    angles: FileAngles,
    #[serde(default)]
    temperature: FileTemperature,
    #[serde(default)]
    input: FileInput,
    #[serde(default)]
    time: FileTime,
    #[serde(default)]
    schedule: FileSchedule,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
enum FileSensors {
    Both,
    Accelerometer,
    Magnetometer,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileInput {
    sheet: Option<String>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
enum TimeUnit {
    #[serde(rename = "s")]
    Seconds,
    #[serde(rename = "ms")]
    Milliseconds,
    #[serde(rename = "min")]
    Minutes,
    #[serde(rename = "h")]
    Hours,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileTime {
    column: Option<String>,
    unit: Option<TimeUnit>,
    rate_hz: Option<f64>,
    origin: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileSchedule {
    sheet: Option<String>,
    time: Option<String>,
    start: Option<String>,
    end: Option<String>,
    window_s: Option<f64>,
    min_samples: Option<i64>,
    motion_factor: Option<f64>,
    max_spread_g: Option<f64>,
    max_spread_nt: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileColumns {
    pos: Option<String>,
    inc: Option<String>,
    azi: Option<String>,
    hs: Option<String>,
    temp: Option<String>,
    gx: Option<String>,
    gy: Option<String>,
    gz: Option<String>,
    bx: Option<String>,
    by: Option<String>,
    bz: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileTriad<U> {
    tool_x: Option<String>,
    tool_y: Option<String>,
    tool_z: Option<String>,
    unit: Option<U>,
    /// A number, or `[x, y, z]` per sensor channel (checked in [`triad`]).
    offset: Option<toml::Value>,
    per_unit: Option<f64>,
}

impl<U> FileTriad<U> {
    /// True when the profile wrote any of the table's keys.
    fn is_given(&self) -> bool {
        self.tool_x.is_some()
            || self.tool_y.is_some()
            || self.tool_z.is_some()
            || self.unit.is_some()
            || self.offset.is_some()
            || self.per_unit.is_some()
    }
}

/// The profile's word for a triad.
fn sensor_name(s: Sensor) -> &'static str {
    match s {
        Sensor::Accelerometer => "accelerometer",
        Sensor::Magnetometer => "magnetometer",
    }
}

impl<U> Default for FileTriad<U> {
    fn default() -> Self {
        Self {
            tool_x: None,
            tool_y: None,
            tool_z: None,
            unit: None,
            offset: None,
            per_unit: None,
        }
    }
}

#[derive(Debug, Clone, Copy, Deserialize)]
enum AccelUnit {
    #[serde(rename = "g")]
    G,
    #[serde(rename = "m/s2", alias = "m/s²")]
    MetresPerSecond2,
    #[serde(rename = "mg")]
    MilliG,
    #[serde(rename = "counts")]
    Counts,
}

#[derive(Debug, Clone, Copy, Deserialize)]
enum MagUnit {
    #[serde(rename = "nT")]
    NanoTesla,
    #[serde(rename = "uT", alias = "µT")]
    MicroTesla,
    #[serde(rename = "mG")]
    MilliGauss,
    #[serde(rename = "G")]
    Gauss,
    #[serde(rename = "counts")]
    Counts,
}

/// A unit's factor to g or nT, `None` for counts (which need `per_unit`).
trait Unit: Copy {
    fn factor(self) -> Option<f64>;
}

impl Unit for AccelUnit {
    fn factor(self) -> Option<f64> {
        match self {
            AccelUnit::G => Some(1.0),
            AccelUnit::MetresPerSecond2 => Some(1.0 / STANDARD_GRAVITY),
            AccelUnit::MilliG => Some(1e-3),
            AccelUnit::Counts => None,
        }
    }
}

impl Unit for MagUnit {
    fn factor(self) -> Option<f64> {
        match self {
            MagUnit::NanoTesla => Some(1.0),
            MagUnit::MicroTesla => Some(1e3),
            MagUnit::MilliGauss => Some(100.0),
            MagUnit::Gauss => Some(1e5),
            MagUnit::Counts => None,
        }
    }
}

#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum IncConvention {
    #[default]
    Inclination,
    Elevation,
}

#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum Direction {
    #[default]
    Cw,
    Ccw,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileAngles {
    inclination: Option<IncConvention>,
    inclination_offset: Option<f64>,
    inclination_sign: Option<f64>,
    toolface_zero: Option<f64>,
    toolface_direction: Option<Direction>,
    toolface_offset: Option<f64>,
    toolface_sign: Option<f64>,
    azimuth_offset: Option<f64>,
}

/// `[temperature] unit`: a temperature unit, or `"counts"`.
#[derive(Debug, Clone, Copy, Deserialize)]
enum FileTempUnit {
    #[serde(rename = "C", alias = "°C")]
    Celsius,
    #[serde(rename = "F", alias = "°F")]
    Fahrenheit,
    #[serde(rename = "K")]
    Kelvin,
    #[serde(rename = "counts")]
    Counts,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileTemperature {
    unit: Option<FileTempUnit>,
    offset: Option<f64>,
    per_degree: Option<f64>,
    table: Option<Vec<Vec<f64>>>,
}

impl Profile {
    /// Reads and checks a profile file (at most [`MAX_PROFILE_BYTES`]).
    pub fn read(path: &Path) -> Result<Self, ProfileError> {
        let bytes = Self::read_bytes(path)?;
        Self::from_bytes(path, &bytes)
    }

    /// Checks a profile's `bytes` (read from `path`): UTF-8, then [`Profile::parse`].
    /// With [`Profile::read_bytes`], what a certificate hashing the profile uses.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self, ProfileError> {
        let text = std::str::from_utf8(bytes).map_err(|_| ProfileError::Read {
            at: Location::file(path),
            message: "not valid UTF-8 text".into(),
        })?;
        Self::parse(path, text)
    }

    /// A profile file's bytes, at most [`MAX_PROFILE_BYTES`].
    pub fn read_bytes(path: &Path) -> Result<Vec<u8>, ProfileError> {
        let read_error = |message: String| ProfileError::Read {
            at: Location::file(path),
            message,
        };
        let file = std::fs::File::open(path).map_err(|e| read_error(e.to_string()))?;
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(
            &mut std::io::Read::take(file, MAX_PROFILE_BYTES + 1),
            &mut bytes,
        )
        .map_err(|e| read_error(e.to_string()))?;
        if bytes.len() as u64 > MAX_PROFILE_BYTES {
            return Err(read_error(format!(
                "too large: more than {MAX_PROFILE_BYTES} bytes (a profile is a few hundred)"
            )));
        }
        Ok(bytes)
    }

    /// Parses and checks profile `text` as if read from `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Self, ProfileError> {
        let f: FileProfile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text.get(..s.start).unwrap_or("").matches('\n').count() as u64 + 1);
            ProfileError::Syntax {
                at: match line {
                    Some(l) => Location::line(path, l),
                    None => Location::file(path),
                },
                message: e.message().trim().to_string(),
            }
        })?;
        let field = |field: &str, why: String| ProfileError::Field {
            file: path.to_path_buf(),
            field: field.to_string(),
            why,
        };
        let d = Profile::default();
        let col = |v: Option<String>, name: &str, default: &str| -> Result<String, ProfileError> {
            match v {
                None => Ok(default.to_string()),
                Some(s) if s.trim().is_empty() => Err(field(
                    &format!("columns.{name}"),
                    "empty column name".into(),
                )),
                Some(s) => Ok(s.trim().to_lowercase()),
            }
        };
        let sensors = match f.sensors {
            None | Some(FileSensors::Both) => SensorSet::Both,
            Some(FileSensors::Accelerometer) => SensorSet::Accelerometer,
            Some(FileSensors::Magnetometer) => SensorSet::Magnetometer,
        };
        // A triad left out must not be described: a profile that says
        // "accelerometer" and maps magnetometer columns contradicts itself.
        let c = &f.columns;
        for (sensor, keys, given, table) in [
            (
                Sensor::Accelerometer,
                "gx, gy, gz",
                c.gx.is_some() || c.gy.is_some() || c.gz.is_some(),
                f.accelerometer.is_given(),
            ),
            (
                Sensor::Magnetometer,
                "bx, by, bz",
                c.bx.is_some() || c.by.is_some() || c.bz.is_some(),
                f.magnetometer.is_given(),
            ),
        ] {
            if !sensors.has(sensor) && (given || table) {
                return Err(field(
                    if table { sensor_name(sensor) } else { "columns" },
                    format!(
                        "sensors = \"{}\" leaves the {sensor} out, but the profile describes it ({}): remove them, or say sensors = \"both\"",
                        match sensors {
                            SensorSet::Magnetometer => "magnetometer",
                            _ => "accelerometer",
                        },
                        if table { format!("an [{sensor}] table") } else { format!("columns {keys}") }
                    ),
                ));
            }
        }
        let c = f.columns;
        let columns = Columns {
            pos: col(c.pos, "pos", &d.columns.pos)?,
            inc: col(c.inc, "inc", &d.columns.inc)?,
            azi: col(c.azi, "azi", &d.columns.azi)?,
            hs: col(c.hs, "hs", &d.columns.hs)?,
            temp: col(c.temp, "temp", &d.columns.temp)?,
            accel: [
                col(c.gx, "gx", "gx")?,
                col(c.gy, "gy", "gy")?,
                col(c.gz, "gz", "gz")?,
            ],
            mag: [
                col(c.bx, "bx", "bx")?,
                col(c.by, "by", "by")?,
                col(c.bz, "bz", "bz")?,
            ],
        };
        let names: Vec<(&str, &String)> = [
            ("pos", &columns.pos),
            ("inc", &columns.inc),
            ("azi", &columns.azi),
            ("hs", &columns.hs),
            ("temp", &columns.temp),
        ]
        .into_iter()
        .chain(
            ["gx", "gy", "gz"]
                .into_iter()
                .zip(columns.accel.iter())
                .filter(|_| sensors.has(Sensor::Accelerometer)),
        )
        .chain(
            ["bx", "by", "bz"]
                .into_iter()
                .zip(columns.mag.iter())
                .filter(|_| sensors.has(Sensor::Magnetometer)),
        )
        .collect();
        for (i, (k, v)) in names.iter().enumerate() {
            if let Some((k2, _)) = names.iter().skip(i + 1).find(|(_, v2)| v2 == v) {
                return Err(field(
                    &format!("columns.{k2}"),
                    format!("column '{v}' is also columns.{k}: each channel needs its own column"),
                ));
            }
        }
        let finite = |name: &str, v: Option<f64>, default: f64| -> Result<f64, ProfileError> {
            match v {
                Some(x) if !x.is_finite() => {
                    Err(field(name, format!("{x} is not a finite number")))
                }
                Some(x) => Ok(x),
                None => Ok(default),
            }
        };
        let a = f.angles;
        // Two ways to say one convention: one of them, not both.
        for (given, old, new) in [
            (
                a.inclination.is_some(),
                "inclination",
                a.inclination_offset.is_some() || a.inclination_sign.is_some(),
            ),
            (
                a.toolface_zero.is_some() || a.toolface_direction.is_some(),
                "toolface_zero",
                a.toolface_offset.is_some() || a.toolface_sign.is_some(),
            ),
        ] {
            if given && new {
                let key = if old == "inclination" {
                    "inclination_offset"
                } else {
                    "toolface_offset"
                };
                return Err(field(
                    &format!("angles.{key}"),
                    format!(
                        "angles.{old} says the same thing another way: give {key} and {} or {old}{}, not both",
                        key.replace("offset", "sign"),
                        if old == "toolface_zero" { " and toolface_direction" } else { "" }
                    ),
                ));
            }
        }
        let toolface_zero = finite("angles.toolface_zero", a.toolface_zero, 0.0)?;
        let toolface_offset = finite("angles.toolface_offset", a.toolface_offset, 0.0)?;
        let inclination_offset = finite("angles.inclination_offset", a.inclination_offset, 0.0)?;
        let azimuth_offset = finite("angles.azimuth_offset", a.azimuth_offset, 0.0)?;
        for (n, v) in [
            ("angles.toolface_zero", toolface_zero),
            ("angles.toolface_offset", toolface_offset),
            ("angles.inclination_offset", inclination_offset),
            ("angles.azimuth_offset", azimuth_offset),
        ] {
            if v.abs() > 360.0 {
                return Err(field(n, format!("{v}° is outside −360…360°")));
            }
        }
        let sign = |name: &str, v: Option<f64>| -> Result<f64, ProfileError> {
            match v {
                None => Ok(1.0),
                Some(x) if x == 1.0 || x == -1.0 => Ok(x),
                Some(x) => Err(field(
                    name,
                    format!("{x}: a sign is 1 or -1 (the rig's angle grows with DESIGN.md's, or against it)"),
                )),
            }
        };
        let elevation = a.inclination == Some(IncConvention::Elevation);
        let (inclination_offset, inclination_sign) = if elevation {
            (90.0, -1.0)
        } else {
            (
                inclination_offset,
                sign("angles.inclination_sign", a.inclination_sign)?,
            )
        };
        let (toolface_zero, toolface_sign) =
            if a.toolface_offset.is_some() || a.toolface_sign.is_some() {
                // hs = offset + sign·v is sign·(v − zero) with zero = −sign·offset.
                let s = sign("angles.toolface_sign", a.toolface_sign)?;
                (-s * toolface_offset, s)
            } else {
                (
                    toolface_zero,
                    match a.toolface_direction.unwrap_or_default() {
                        Direction::Cw => 1.0,
                        Direction::Ccw => -1.0,
                    },
                )
            };
        Ok(Profile {
            source: Some(path.to_path_buf()),
            sensors,
            columns,
            accelerometer: triad(path, "accelerometer", f.accelerometer, "g")?,
            magnetometer: triad(path, "magnetometer", f.magnetometer, "nT")?,
            inclination_offset,
            inclination_sign,
            elevation,
            toolface_zero,
            toolface_sign,
            azimuth_offset,
            temperature: temperature(path, f.temperature)?,
            sheet: sheet_name(path, "input.sheet", f.input.sheet)?,
            time: TimeColumn {
                column: col(f.time.column.clone(), "time.column", "t")
                    .map_err(|e| rename_field(e, "time.column"))?,
                seconds_per_unit: seconds_per_unit(path, &f.time)?,
                origin: finite("time.origin", f.time.origin, 0.0)?,
                schedule_seconds_per_unit: if f.time.rate_hz.is_some() {
                    1.0
                } else {
                    seconds_per_unit(path, &f.time)?
                },
            },
            schedule: schedule_settings(path, f.schedule)?,
        })
    }

    /// The stand CSV columns this profile requires (`pos, inc, azi, hs`, then the six
    /// channels), lower-cased.
    pub fn stand_columns(&self) -> Vec<&str> {
        let c = &self.columns;
        [&c.pos, &c.inc, &c.azi, &c.hs]
            .into_iter()
            .map(String::as_str)
            .chain(self.raw_columns())
            .chain(self.expects_temperature().then_some(c.temp.as_str()))
            .collect()
    }

    /// A profile file that converts temperature counts expects the file to have
    /// the temperature column: without it a fit would silently lose its
    /// temperatures (a thermal stand read as one without). A column in degrees
    /// stays optional, as in the default layout.
    pub fn expects_temperature(&self) -> bool {
        self.source.is_some() && !matches!(self.temperature, TempScale::Unit(_))
    }

    /// The raw survey CSV columns this profile requires (the channels of its
    /// sensor set: six for both triads, three for one).
    pub fn raw_columns(&self) -> Vec<&str> {
        self.channel_columns(self.sensors)
    }

    /// The channel columns of the triads in `sensors`, accelerometer first.
    pub fn channel_columns(&self, sensors: SensorSet) -> Vec<&str> {
        let c = &self.columns;
        let acc = c
            .accel
            .iter()
            .filter(|_| sensors.has(Sensor::Accelerometer));
        let mag = c.mag.iter().filter(|_| sensors.has(Sensor::Magnetometer));
        acc.chain(mag).map(String::as_str).collect()
    }

    /// This layout for a file with `header` (lower-cased): a profile file's sensor
    /// set is what it says; the default layout's is what the header holds, both
    /// triads unless one triad's three channels are all absent (a header with some
    /// of a triad's channels keeps both, and the reader names the missing ones).
    pub fn for_header(&self, header: &[String]) -> Profile {
        let mut p = self.clone();
        if self.source.is_none() {
            let none_of = |cols: &[String; 3]| cols.iter().all(|c| !header.contains(c));
            p.sensors = match (none_of(&self.columns.accel), none_of(&self.columns.mag)) {
                (false, true) => SensorSet::Accelerometer,
                (true, false) => SensorSet::Magnetometer,
                _ => SensorSet::Both,
            };
        }
        p
    }

    /// The inclination, degrees, for the stand's inclination column value.
    pub fn inclination(&self, v: f64) -> f64 {
        self.inclination_offset + self.inclination_sign * v
    }

    /// The high-side toolface, degrees (0…360), for the stand's toolface value.
    pub fn high_side(&self, v: f64) -> f64 {
        mwd_core::wrap_degrees(self.toolface_sign * (v - self.toolface_zero))
    }

    /// The magnetic azimuth, degrees (0…360), for the stand's azimuth value.
    pub fn azimuth(&self, v: f64) -> f64 {
        mwd_core::wrap_degrees(v + self.azimuth_offset)
    }

    /// The stand's inclination column value for an inclination (the inverse of
    /// [`Profile::inclination`]).
    pub fn stand_inclination(&self, inc: f64) -> f64 {
        (inc - self.inclination_offset) * self.inclination_sign
    }

    /// The stand's toolface value for a high-side toolface (0…360).
    pub fn stand_toolface(&self, hs: f64) -> f64 {
        mwd_core::wrap_degrees(self.toolface_zero + self.toolface_sign * hs)
    }

    /// The stand's azimuth value for a magnetic azimuth (0…360).
    pub fn stand_azimuth(&self, azi: f64) -> f64 {
        mwd_core::wrap_degrees(azi - self.azimuth_offset)
    }

    /// What names this profile in messages.
    pub fn name(&self) -> String {
        match &self.source {
            Some(p) => format!("profile {}", p.display()),
            None => "the default layout".into(),
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// `[time]`: seconds per unit of the time column, from its `unit` or, for a sample
/// index, its `rate_hz` (one of them).
fn seconds_per_unit(path: &Path, t: &FileTime) -> Result<f64, ProfileError> {
    let field = |key: &str, why: String| ProfileError::Field {
        file: path.to_path_buf(),
        field: format!("time.{key}"),
        why,
    };
    match (t.unit, t.rate_hz) {
        (Some(_), Some(_)) => Err(field(
            "rate_hz",
            "a time column has a unit or is a sample index at a rate, not both: give unit or rate_hz".into(),
        )),
        (_, Some(r)) if !(r.is_finite() && r > 0.0) => Err(field(
            "rate_hz",
            format!("{r} must be a positive finite number of samples per second"),
        )),
        (_, Some(r)) => Ok(1.0 / r),
        (u, None) => Ok(match u.unwrap_or(TimeUnit::Seconds) {
            TimeUnit::Seconds => 1.0,
            TimeUnit::Milliseconds => 1e-3,
            TimeUnit::Minutes => 60.0,
            TimeUnit::Hours => 3600.0,
        }),
    }
}

/// Checks `[temperature]`: a unit; or `unit = "counts"` with `offset` and a non-zero
/// `per_degree`, or with a `table` of at least two `[counts, °C]` points, counts
/// strictly increasing.
fn temperature(path: &Path, t: FileTemperature) -> Result<TempScale, ProfileError> {
    let field = |key: &str, why: String| ProfileError::Field {
        file: path.to_path_buf(),
        field: format!("temperature.{key}"),
        why,
    };
    let finite = |key: &str, v: f64| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(field(key, format!("{v} is not a finite number")))
        }
    };
    let unit = match t.unit {
        None | Some(FileTempUnit::Celsius) => Some(TempUnit::Celsius),
        Some(FileTempUnit::Fahrenheit) => Some(TempUnit::Fahrenheit),
        Some(FileTempUnit::Kelvin) => Some(TempUnit::Kelvin),
        Some(FileTempUnit::Counts) => None,
    };
    if let Some(u) = unit {
        let key = match (&t.offset, &t.per_degree, &t.table) {
            (Some(_), _, _) => Some("offset"),
            (_, Some(_), _) => Some("per_degree"),
            (_, _, Some(_)) => Some("table"),
            _ => None,
        };
        if let Some(key) = key {
            return Err(field(
                key,
                "only a unit of \"counts\" takes offset, per_degree or table".into(),
            ));
        }
        return Ok(TempScale::Unit(u));
    }
    match (t.offset, t.per_degree, t.table) {
        (_, _, Some(_)) if t.offset.is_some() || t.per_degree.is_some() => Err(field(
            "table",
            "counts convert through offset and per_degree or through a table, not both".into(),
        )),
        (_, _, Some(table)) => {
            let mut points = Vec::with_capacity(table.len());
            for (i, p) in table.iter().enumerate() {
                let [c, d] = p.as_slice() else {
                    return Err(field(
                        "table",
                        format!("point {}: {} values: each point is [counts, °C]", i + 1, p.len()),
                    ));
                };
                points.push((finite("table", *c)?, finite("table", *d)?));
            }
            if points.len() < 2 {
                return Err(field(
                    "table",
                    format!("{} point(s): a table needs at least two [counts, °C] points", points.len()),
                ));
            }
            if let Some(i) = points.windows(2).position(|w| match w {
                [a, b] => b.0 <= a.0 || b.1 == a.1,
                _ => false,
            }) {
                return Err(field(
                    "table",
                    format!(
                        "points {} and {}: counts must increase strictly from point to point, and °C must change",
                        i + 1,
                        i + 2
                    ),
                ));
            }
            Ok(TempScale::Table(points))
        }
        (offset, Some(per), None) => {
            let per = finite("per_degree", per)?;
            if per == 0.0 {
                return Err(field("per_degree", "0 counts per °C cannot be converted".into()));
            }
            Ok(TempScale::Counts {
                offset: finite("offset", offset.unwrap_or(0.0))?,
                per_degree: per,
            })
        }
        (_, None, None) => Err(field(
            "per_degree",
            "unit \"counts\" needs per_degree (counts per °C, with offset the counts at 0 °C) or a table of [counts, °C] points".into(),
        )),
    }
}

/// An empty-name error from `col` for a key outside `[columns]`.
fn rename_field(e: ProfileError, field: &str) -> ProfileError {
    match e {
        ProfileError::Field { file, why, .. } => ProfileError::Field {
            file,
            field: field.to_string(),
            why,
        },
        e => e,
    }
}

/// A sheet name: not blank.
fn sheet_name(path: &Path, field: &str, v: Option<String>) -> Result<Option<String>, ProfileError> {
    match v {
        Some(s) if s.trim().is_empty() => Err(ProfileError::Field {
            file: path.to_path_buf(),
            field: field.to_string(),
            why: "empty sheet name".into(),
        }),
        v => Ok(v),
    }
}

/// Checks `[schedule]`: column names, a positive finite window and limits, at
/// least 2 samples (a spread needs two).
fn schedule_settings(path: &Path, s: FileSchedule) -> Result<ScheduleSettings, ProfileError> {
    let field = |key: &str, why: String| ProfileError::Field {
        file: path.to_path_buf(),
        field: format!("schedule.{key}"),
        why,
    };
    let d = ScheduleSettings::default();
    let name = |v: Option<String>, key: &str, default: &str| match v {
        None => Ok(default.to_string()),
        Some(s) if s.trim().is_empty() => Err(field(key, "empty column name".into())),
        Some(s) => Ok(s.trim().to_lowercase()),
    };
    let positive = |key: &str, v: Option<f64>| match v {
        Some(x) if !(x.is_finite() && x > 0.0) => {
            Err(field(key, format!("{x} must be a positive finite number")))
        }
        v => Ok(v),
    };
    let min_samples = match s.min_samples {
        None => d.min_samples,
        Some(n) if n >= 2 => usize::try_from(n).unwrap_or(usize::MAX),
        Some(n) => {
            return Err(field(
                "min_samples",
                format!("{n}: a window needs at least 2 samples (its spread needs two)"),
            ))
        }
    };
    let out = ScheduleSettings {
        sheet: sheet_name(path, "schedule.sheet", s.sheet)?,
        time: name(s.time, "time", &d.time)?,
        start: name(s.start, "start", &d.start)?,
        end: name(s.end, "end", &d.end)?,
        window_s: positive("window_s", s.window_s)?.unwrap_or(d.window_s),
        min_samples,
        motion_factor: positive("motion_factor", s.motion_factor)?.unwrap_or(d.motion_factor),
        max_spread_g: positive("max_spread_g", s.max_spread_g)?,
        max_spread_nt: positive("max_spread_nt", s.max_spread_nt)?,
    };
    if out.start == out.end || out.time == out.start || out.time == out.end {
        return Err(field(
            "end",
            "the schedule's time, start and end columns must differ".into(),
        ));
    }
    Ok(out)
}

/// The offset: one number for all three channels, or `[x, y, z]`.
fn offsets(
    v: Option<&toml::Value>,
    field: &dyn Fn(&str, String) -> ProfileError,
) -> Result<Option<[f64; 3]>, ProfileError> {
    let number = |v: &toml::Value| match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(x) => Some(*x),
        _ => None,
    };
    let expected = || {
        field(
            "offset",
            "expected a number or [x, y, z] (the zero of the sensor X, Y, Z channels)".into(),
        )
    };
    let finite = |x: f64| {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(field("offset", format!("{x} is not a finite number")))
        }
    };
    match v {
        None => Ok(None),
        Some(toml::Value::Array(a)) => match a.as_slice() {
            [x, y, z] => {
                let mut out = [0.0; 3];
                for (o, v) in out.iter_mut().zip([x, y, z]) {
                    *o = finite(number(v).ok_or_else(expected)?)?;
                }
                Ok(Some(out))
            }
            _ => Err(field(
                "offset",
                format!(
                    "{} values: expected one number or three, [x, y, z]",
                    a.len()
                ),
            )),
        },
        Some(v) => {
            let x = finite(number(v).ok_or_else(expected)?)?;
            Ok(Some([x; 3]))
        }
    }
}

/// Parses `tool_x`-style text: an optional sign and `X`, `Y` or `Z`.
fn axis(text: &str) -> Option<(usize, f64)> {
    let t = text.trim();
    let (sign, rest) = match t.strip_prefix('-') {
        Some(r) => (-1.0, r),
        None => (1.0, t.strip_prefix('+').unwrap_or(t)),
    };
    let i = match rest.trim().to_ascii_uppercase().as_str() {
        "X" => 0,
        "Y" => 1,
        "Z" => 2,
        _ => return None,
    };
    Some((i, sign))
}

/// Checks one triad table: a signed permutation, a known unit, counts with a finite
/// offset and a non-zero finite `per_unit`.
fn triad<U: Unit>(
    path: &Path,
    name: &str,
    t: FileTriad<U>,
    default_unit: &str,
) -> Result<Triad, ProfileError> {
    let field = |key: &str, why: String| ProfileError::Field {
        file: path.to_path_buf(),
        field: format!("{name}.{key}"),
        why,
    };
    let mut map = Triad::IDENTITY.map;
    for (i, (key, v)) in [
        ("tool_x", &t.tool_x),
        ("tool_y", &t.tool_y),
        ("tool_z", &t.tool_z),
    ]
    .into_iter()
    .enumerate()
    {
        if let (Some(text), Some(slot)) = (v, map.get_mut(i)) {
            *slot = axis(text).ok_or_else(|| {
                field(
                    key,
                    format!(
                        "'{}' is not a sensor axis: expected X, Y or Z, optionally signed (\"-Y\")",
                        crate::read::csv::clip(text)
                    ),
                )
            })?;
        }
    }
    for i in 0..3 {
        for j in (i + 1)..3 {
            if let (Some(a), Some(b)) = (map.get(i), map.get(j)) {
                if a.0 == b.0 {
                    let keys = ["tool_x", "tool_y", "tool_z"];
                    let axis = ["X", "Y", "Z"].get(a.0).copied().unwrap_or("?");
                    return Err(field(
                        keys.get(j).copied().unwrap_or("tool_?"),
                        format!(
                            "sensor axis {axis} is also {}: the mapping must be a signed \
                             permutation (each sensor axis used once)",
                            keys.get(i).copied().unwrap_or("tool_?")
                        ),
                    ));
                }
            }
        }
    }
    let finite = |key: &str, v: Option<f64>| -> Result<Option<f64>, ProfileError> {
        match v {
            Some(x) if !x.is_finite() => Err(field(key, format!("{x} is not a finite number"))),
            v => Ok(v),
        }
    };
    let offset = offsets(t.offset.as_ref(), &field)?;
    let per_unit = finite("per_unit", t.per_unit)?;
    let (offset, scale) = match t.unit.map(Unit::factor) {
        None | Some(Some(_)) => {
            if offset.is_some() || per_unit.is_some() {
                let key = if offset.is_some() {
                    "offset"
                } else {
                    "per_unit"
                };
                return Err(field(
                    key,
                    "only a unit of \"counts\" takes offset and per_unit".into(),
                ));
            }
            ([0.0; 3], t.unit.and_then(Unit::factor).unwrap_or(1.0))
        }
        Some(None) => {
            let per = per_unit.ok_or_else(|| {
                field(
                    "per_unit",
                    format!("unit \"counts\" needs per_unit (counts per {default_unit})"),
                )
            })?;
            if per == 0.0 {
                return Err(field(
                    "per_unit",
                    format!("0 counts per {default_unit} cannot be converted"),
                ));
            }
            (offset.unwrap_or([0.0; 3]), 1.0 / per)
        }
    };
    Ok(Triad { map, offset, scale })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(t: &str) -> Result<Profile, ProfileError> {
        Profile::parse(Path::new("p.toml"), t)
    }

    #[test]
    fn a_sensor_set_decides_the_channel_columns() {
        let p = parse("sensors = \"accelerometer\"\n[columns]\ngx = \"AX\"\n").unwrap();
        assert_eq!(p.sensors, SensorSet::Accelerometer);
        assert_eq!(p.raw_columns(), ["ax", "gy", "gz"]);
        assert_eq!(
            p.stand_columns(),
            ["pos", "inc", "azi", "hs", "ax", "gy", "gz"]
        );
        let m = parse("sensors = \"magnetometer\"").unwrap();
        assert_eq!(m.raw_columns(), ["bx", "by", "bz"]);
        // A profile file keeps its set whatever the header; the default layout
        // takes it from the header (both unless a triad's three are all absent).
        let h = |c: &str| c.split(',').map(str::to_string).collect::<Vec<_>>();
        assert_eq!(
            p.for_header(&h("bx,by,bz")).sensors,
            SensorSet::Accelerometer
        );
        let d = Profile::default();
        assert_eq!(
            d.for_header(&h("pos,gx,gy,gz")).sensors,
            SensorSet::Accelerometer
        );
        assert_eq!(
            d.for_header(&h("pos,bx,by,bz")).sensors,
            SensorSet::Magnetometer
        );
        assert_eq!(d.for_header(&h("pos,gx,gy,gz,bx")).sensors, SensorSet::Both);
        assert_eq!(d.for_header(&h("pos")).sensors, SensorSet::Both);
    }

    #[test]
    fn an_empty_profile_is_the_default_layout() {
        let p = parse("").unwrap();
        assert_eq!(
            Profile {
                source: None,
                ..p.clone()
            },
            Profile::default()
        );
        assert_eq!(
            p.accelerometer.to_tool([1.0, -2.0, 3.0]),
            Vec3::new(1.0, -2.0, 3.0)
        );
    }

    #[test]
    fn counts_and_a_signed_permutation_convert_by_hand() {
        let p = parse(
            "[accelerometer]\ntool_x = \"Y\"\ntool_y = \"-Z\"\ntool_z = \"-X\"\nunit = \"counts\"\noffset = 32768\nper_unit = 8000\n",
        )
        .unwrap();
        // Sensor X = 32768 − 8000 (−1 g), Y = 32768 + 4000 (+0.5 g), Z = 32768.
        let t = p.accelerometer.to_tool([24768.0, 36768.0, 32768.0]);
        assert_eq!(t, Vec3::new(0.5, -0.0, 1.0));
        assert_eq!(p.accelerometer.to_sensor(t), [24768.0, 36768.0, 32768.0]);
    }

    #[test]
    fn two_tool_axes_on_one_sensor_axis_are_refused_naming_the_field() {
        let e = parse("[magnetometer]\ntool_x = \"Y\"\ntool_y = \"-Y\"\n").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("p.toml: field 'magnetometer.tool_y': sensor axis Y is also tool_x"),
            "{e}"
        );
    }

    #[test]
    fn a_per_channel_offset_is_subtracted_before_the_mapping() {
        let p = parse(
            "[accelerometer]\ntool_x = \"Y\"\ntool_y = \"-Z\"\ntool_z = \"-X\"\nunit = \"counts\"\noffset = [32000, 33000.5, 32768]\nper_unit = 8000\n",
        )
        .unwrap();
        assert_eq!(p.accelerometer.offset, [32000.0, 33000.5, 32768.0]);
        // X = 32000 − 8000 (−1 g), Y = 33000.5 + 4000 (+0.5 g), Z at its zero.
        let sensor = [24000.0, 37000.5, 32768.0];
        let t = p.accelerometer.to_tool(sensor);
        assert_eq!(t, Vec3::new(0.5, -0.0, 1.0));
        assert_eq!(p.accelerometer.to_sensor(t), sensor);
        // The scalar form is all three.
        let q = parse("[magnetometer]\nunit = \"counts\"\noffset = 7\nper_unit = 2\n").unwrap();
        assert_eq!(q.magnetometer.offset, [7.0; 3]);
        for (bad, says) in [
            ("[1, 2]", "2 values: expected one number or three"),
            ("[1, \"x\", 3]", "expected a number or [x, y, z]"),
            ("[1, nan, 3]", "NaN is not a finite number"),
        ] {
            let e = parse(&format!(
                "[accelerometer]\nunit = \"counts\"\nper_unit = 1\noffset = {bad}\n"
            ))
            .unwrap_err()
            .to_string();
            assert!(
                e.contains("field 'accelerometer.offset'") && e.contains(says),
                "{e}"
            );
        }
    }

    #[test]
    fn schedule_and_time_settings_are_checked_at_load() {
        let p = parse("[time]\ncolumn = \"Time\"\nunit = \"ms\"\n[schedule]\nwindow_s = 4\nmin_samples = 20\n").unwrap();
        assert_eq!(p.time.column, "time");
        assert_eq!(p.time.seconds_per_unit, 1e-3);
        assert_eq!(p.schedule.window_s, 4.0);
        assert_eq!(p.schedule.min_samples, 20);
        assert_eq!(parse("").unwrap().schedule.window_s, DEFAULT_WINDOW_S);
        for (text, says) in [
            (
                "[schedule]\nwindow_s = 0\n",
                "field 'schedule.window_s': 0 must be a positive",
            ),
            (
                "[schedule]\nwindow_s = -inf\n",
                "field 'schedule.window_s': -inf must be",
            ),
            (
                "[schedule]\nmin_samples = 1\n",
                "field 'schedule.min_samples': 1: a window needs at least 2",
            ),
            ("[schedule]\nstart = \"t\"\n", "columns must differ"),
            (
                "[time]\nunit = \"fortnight\"\n",
                "unknown variant `fortnight`",
            ),
            (
                "[input]\nsheet = \" \"\n",
                "field 'input.sheet': empty sheet name",
            ),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn rig_conventions_as_offset_and_sign() {
        // A rig counting from horizontal, −90° pointing down: inc = 90 + rig.
        let p = parse("[angles]\ninclination_offset = 90\ninclination_sign = 1\ntoolface_offset = 180\ntoolface_sign = -1\n").unwrap();
        assert_eq!(p.inclination(-90.0), 0.0);
        assert_eq!(p.inclination(0.0), 90.0);
        assert_eq!(p.inclination(45.0), 135.0);
        assert_eq!(p.stand_inclination(135.0), 45.0);
        // hs = 180 − rig.
        assert_eq!(p.high_side(30.0), 150.0);
        assert_eq!(p.high_side(190.0), 350.0);
        assert_eq!(p.stand_toolface(150.0), 30.0);
        // Elevation is the (90, −1) case.
        let e = parse("[angles]\ninclination = \"elevation\"\n").unwrap();
        let q = parse("[angles]\ninclination_offset = 90\ninclination_sign = -1\n").unwrap();
        for v in [-90.0, -12.5, 0.0, 60.0] {
            assert_eq!(e.inclination(v), q.inclination(v));
            assert_eq!(e.inclination(v), 90.0 - v);
        }
        for (text, says) in [
            (
                "[angles]\ninclination_sign = 2\n",
                "field 'angles.inclination_sign': 2: a sign is 1 or -1",
            ),
            (
                "[angles]\ninclination_offset = nan\n",
                "field 'angles.inclination_offset': NaN is not a finite",
            ),
            (
                "[angles]\ninclination_offset = 400\n",
                "field 'angles.inclination_offset': 400° is outside",
            ),
            (
                "[angles]\ninclination = \"elevation\"\ninclination_offset = 90\n",
                "field 'angles.inclination_offset': angles.inclination says the same thing",
            ),
            (
                "[angles]\ntoolface_zero = 90\ntoolface_sign = -1\n",
                "field 'angles.toolface_offset': angles.toolface_zero says the same thing",
            ),
            (
                "[angles]\ntoolface_sign = 0\n",
                "field 'angles.toolface_sign': 0: a sign is 1 or -1",
            ),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn a_sample_index_and_temperature_counts() {
        let p = parse("[time]\ncolumn = \"Sample\"\nrate_hz = 10\norigin = 1\n[temperature]\nunit = \"counts\"\noffset = 1000\nper_degree = 20\n").unwrap();
        // Sample 1 is the schedule's 0 s, sample 101 is 10 s; the schedule is in s.
        assert_eq!(p.time.seconds(1.0), 0.0);
        assert!((p.time.seconds(101.0) - 10.0).abs() < 1e-12);
        assert_eq!(p.time.schedule_seconds_per_unit, 1.0);
        // 1560 counts: (1560 − 1000) / 20 = 28 °C.
        assert_eq!(p.temperature.to_celsius(1560.0), 28.0);
        assert_eq!(p.temperature.from_celsius(-5.0), 900.0);
        // A table: piecewise linear, the end segments extended.
        let t = parse(
            "[temperature]\nunit = \"counts\"\ntable = [[900, -5], [1560, 28], [2200, 60]]\n",
        )
        .unwrap();
        for (c, d) in [
            (900.0, -5.0),
            (1230.0, 11.5),
            (1560.0, 28.0),
            (1880.0, 44.0),
            (2520.0, 76.0),
            (570.0, -21.5),
        ] {
            assert!((t.temperature.to_celsius(c) - d).abs() < 1e-12, "{c}");
            assert!((t.temperature.from_celsius(d) - c).abs() < 1e-9, "{d}");
        }
        // A time column in minutes keeps its schedule in minutes.
        let m = parse("[time]\nunit = \"min\"\n").unwrap();
        assert_eq!(m.time.schedule_seconds_per_unit, 60.0);
        for (text, says) in [
            (
                "[time]\nrate_hz = 0\n",
                "field 'time.rate_hz': 0 must be a positive finite",
            ),
            (
                "[time]\nrate_hz = 10\nunit = \"s\"\n",
                "field 'time.rate_hz': a time column has a unit or is a sample index",
            ),
            (
                "[time]\norigin = inf\n",
                "field 'time.origin': inf is not a finite",
            ),
            (
                "[temperature]\nunit = \"counts\"\n",
                "field 'temperature.per_degree': unit \"counts\" needs per_degree",
            ),
            (
                "[temperature]\nunit = \"counts\"\nper_degree = 0\n",
                "field 'temperature.per_degree': 0 counts per °C",
            ),
            (
                "[temperature]\nunit = \"F\"\noffset = 3\n",
                "field 'temperature.offset': only a unit of \"counts\"",
            ),
            (
                "[temperature]\nunit = \"counts\"\ntable = [[1, 2]]\n",
                "field 'temperature.table': 1 point(s)",
            ),
            (
                "[temperature]\nunit = \"counts\"\ntable = [[1, 2], [1, 3]]\n",
                "field 'temperature.table': points 1 and 2: counts must increase",
            ),
            (
                "[temperature]\nunit = \"counts\"\ntable = [[1, 2, 3], [4, 5]]\n",
                "field 'temperature.table': point 1: 3 values",
            ),
            (
                "[temperature]\nunit = \"counts\"\ntable = [[1, 2], [4, 5]]\nper_degree = 2\n",
                "field 'temperature.table': counts convert through offset",
            ),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn elevation_toolface_and_azimuth_conventions() {
        let p = parse(
            "[angles]\ninclination = \"elevation\"\ntoolface_zero = 90\ntoolface_direction = \"ccw\"\nazimuth_offset = -10\n",
        )
        .unwrap();
        assert_eq!(p.inclination(30.0), 60.0);
        assert_eq!(p.inclination(-90.0), 180.0);
        assert_eq!(p.high_side(60.0), 30.0);
        assert_eq!(p.azimuth(5.0), 355.0);
        assert_eq!(p.stand_toolface(30.0), 60.0);
    }
}
