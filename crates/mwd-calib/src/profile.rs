//! Stand profiles: a stand's own CSV layout (column names, sensor axes, units, angle
//! conventions, temperature unit) described in TOML, so `fit` and `survey` read the
//! stand's files as written and still work in DESIGN.md's tool frame and units
//! (g, nT, inclination, high-side toolface, magnetic azimuth, °C). The default
//! profile is today's format, with every conversion the identity.
//!
//! See `fixtures/profiles/rotation-table.toml` for a commented example.

use crate::input::Location;
use mwd_core::Vec3;
use serde::Deserialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// Largest profile file read, bytes: a profile is a few hundred bytes, and an endless
/// or huge input is not read to its end.
pub const MAX_PROFILE_BYTES: u64 = 64 * 1024;

/// Standard gravity, m/s² per g (for accelerometers writing m/s²).
pub const STANDARD_GRAVITY: f64 = 9.80665;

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
    /// Column names, lower-cased (CSV headers are matched case-insensitively).
    pub columns: Columns,
    /// The accelerometer's mapping and unit (to g).
    pub accelerometer: Triad,
    /// The magnetometer's mapping and unit (to nT).
    pub magnetometer: Triad,
    /// The inclination column holds elevation (`inc = 90 − elevation`).
    pub elevation: bool,
    /// The stand's toolface reading at high side (hs 0), degrees.
    pub toolface_zero: f64,
    /// +1 when the stand's toolface grows in DESIGN.md's sense, −1 otherwise.
    pub toolface_sign: f64,
    /// Added to the stand's azimuth to give magnetic azimuth, degrees.
    pub azimuth_offset: f64,
    /// The temperature column's unit.
    pub temp_unit: TempUnit,
}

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
    /// Subtracted from every reading first (ADC counts' zero).
    pub offset: f64,
    /// Multiplies the offset-free reading to give g or nT.
    pub scale: f64,
}

impl Triad {
    const IDENTITY: Triad = Triad {
        map: [(0, 1.0), (1, 1.0), (2, 1.0)],
        offset: 0.0,
        scale: 1.0,
    };

    /// The sensor reading (X, Y, Z channels as written) in the tool frame and
    /// DESIGN.md's unit.
    pub fn to_tool(&self, sensor: [f64; 3]) -> Vec3<f64> {
        let u = sensor.map(|v| (v - self.offset) * self.scale);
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
            if let Some(c) = s.get_mut(*axis) {
                *c = sign * v / self.scale + self.offset;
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
            elevation: false,
            toolface_zero: 0.0,
            toolface_sign: 1.0,
            azimuth_offset: 0.0,
            temp_unit: TempUnit::Celsius,
        }
    }
}

// ---- the TOML form ----

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileProfile {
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
    offset: Option<f64>,
    per_unit: Option<f64>,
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
    toolface_zero: Option<f64>,
    toolface_direction: Option<Direction>,
    azimuth_offset: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileTemperature {
    unit: Option<TempUnit>,
}

impl Profile {
    /// Reads and checks a profile file (at most [`MAX_PROFILE_BYTES`]).
    pub fn read(path: &Path) -> Result<Self, ProfileError> {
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
        let text =
            String::from_utf8(bytes).map_err(|_| read_error("not valid UTF-8 text".into()))?;
        Self::parse(path, &text)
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
        .chain(["gx", "gy", "gz"].into_iter().zip(columns.accel.iter()))
        .chain(["bx", "by", "bz"].into_iter().zip(columns.mag.iter()))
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
        let toolface_zero = finite("angles.toolface_zero", a.toolface_zero, 0.0)?;
        let azimuth_offset = finite("angles.azimuth_offset", a.azimuth_offset, 0.0)?;
        for (n, v) in [
            ("angles.toolface_zero", toolface_zero),
            ("angles.azimuth_offset", azimuth_offset),
        ] {
            if v.abs() > 360.0 {
                return Err(field(n, format!("{v}° is outside −360…360°")));
            }
        }
        Ok(Profile {
            source: Some(path.to_path_buf()),
            columns,
            accelerometer: triad(path, "accelerometer", f.accelerometer, "g")?,
            magnetometer: triad(path, "magnetometer", f.magnetometer, "nT")?,
            elevation: a.inclination == Some(IncConvention::Elevation),
            toolface_zero,
            toolface_sign: match a.toolface_direction.unwrap_or_default() {
                Direction::Cw => 1.0,
                Direction::Ccw => -1.0,
            },
            azimuth_offset,
            temp_unit: f.temperature.unit.unwrap_or_default(),
        })
    }

    /// The stand CSV columns this profile requires (`pos, inc, azi, hs`, then the six
    /// channels), lower-cased.
    pub fn stand_columns(&self) -> Vec<&str> {
        let c = &self.columns;
        [&c.pos, &c.inc, &c.azi, &c.hs]
            .into_iter()
            .chain(c.accel.iter())
            .chain(c.mag.iter())
            .map(String::as_str)
            .collect()
    }

    /// The raw survey CSV columns this profile requires (the six channels).
    pub fn raw_columns(&self) -> Vec<&str> {
        self.columns
            .accel
            .iter()
            .chain(self.columns.mag.iter())
            .map(String::as_str)
            .collect()
    }

    /// The inclination, degrees, for the stand's inclination column value.
    pub fn inclination(&self, v: f64) -> f64 {
        if self.elevation {
            90.0 - v
        } else {
            v
        }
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
        if self.elevation {
            90.0 - inc
        } else {
            inc
        }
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
                        crate::raw_csv::clip(text)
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
    let offset = finite("offset", t.offset)?;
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
            (0.0, t.unit.and_then(Unit::factor).unwrap_or(1.0))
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
            (offset.unwrap_or(0.0), 1.0 / per)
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
