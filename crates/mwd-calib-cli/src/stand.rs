//! The calibration-stand CSV (DESIGN.md "Stand CSV"): one or more rows per stand
//! position with the stand's reference angles and the probe's raw readings; rows
//! sharing a `pos` are averaged. `# key = value` lines carry the reference field.

use crate::input::{InputError, Location};
use crate::raw_csv::Table;
use mwd_core::Vec3;
use std::path::Path;

/// The stand CSV's required columns.
pub const STAND_COLUMNS: [&str; 10] = [
    "pos", "inc", "azi", "hs", "gx", "gy", "gz", "bx", "by", "bz",
];

/// One stand position, its samples averaged.
#[derive(Debug, Clone, PartialEq)]
pub struct StandPosition {
    /// The position's id (`pos` column).
    pub id: String,
    /// Line of its first row.
    pub line: u64,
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

/// The reference field a stand run was made in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandField {
    /// Total field, nT.
    pub b_total: f64,
    /// Dip, degrees.
    pub dip: f64,
    /// Declination, degrees (for reporting true azimuth).
    pub declination: Option<f64>,
}

/// A parsed stand file.
#[derive(Debug, Clone)]
pub struct StandData {
    /// The positions, in order of first appearance.
    pub positions: Vec<StandPosition>,
    /// The reference field.
    pub field: StandField,
    /// The probe id from `# probe = …`, if any.
    pub probe: Option<String>,
    /// Number of data rows.
    pub rows: usize,
}

/// Command-line values that override the file's metadata.
#[derive(Debug, Clone, Copy, Default)]
pub struct FieldOverrides {
    /// `--field-total`.
    pub b_total: Option<f64>,
    /// `--dip`.
    pub dip: Option<f64>,
    /// `--declination`.
    pub declination: Option<f64>,
}

struct Accumulator {
    pos: StandPosition,
    sum_sq: [f64; 6],
    temp_sum: f64,
    temp_n: usize,
}

fn scatter(sum: [f64; 3], sum_sq: [f64; 3], n: usize) -> Option<f64> {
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
pub fn read(path: &Path, overrides: FieldOverrides) -> Result<StandData, InputError> {
    let table = Table::read(path, &STAND_COLUMNS)?;
    parse(&table, overrides)
}

/// Checks and averages a parsed stand table.
pub fn parse(table: &Table, overrides: FieldOverrides) -> Result<StandData, InputError> {
    let path = table.path();
    let mut acc: Vec<Accumulator> = Vec::new();
    for row in table.rows() {
        let id = row
            .text("pos")
            .ok_or_else(|| {
                InputError::new(
                    Location::cell(path, row.line(), "pos"),
                    "empty cell, expected a position id",
                )
            })?
            .to_string();
        let inc = row.number("inc")?;
        if !(0.0..=180.0).contains(&inc) {
            return Err(InputError::new(
                Location::cell(path, row.line(), "inc"),
                format!("inclination {inc} is outside 0…180°"),
            ));
        }
        let angle = |c: &str| -> Result<f64, InputError> {
            let v = row.number(c)?;
            if !(-360.0..=720.0).contains(&v) {
                return Err(InputError::new(
                    Location::cell(path, row.line(), c),
                    format!("angle {v} is outside −360…720°"),
                ));
            }
            Ok(mwd_core::wrap_degrees(v))
        };
        let (azi, hs) = (angle("azi")?, angle("hs")?);
        let mut raw = [0.0; 6];
        for (v, c) in raw.iter_mut().zip(["gx", "gy", "gz", "bx", "by", "bz"]) {
            *v = row.number(c)?;
        }
        let temp = row.optional_number("temp")?;
        let [gx, gy, gz, bx, by, bz] = raw;
        match acc.iter_mut().find(|a| a.pos.id == id) {
            Some(a) => {
                for (name, mine, theirs) in [
                    ("inc", inc, a.pos.inc),
                    ("azi", azi, a.pos.azi),
                    ("hs", hs, a.pos.hs),
                ] {
                    if mwd_core::angle_difference(mine, theirs).abs() > 1e-9 {
                        return Err(InputError::new(
                            Location::cell(path, row.line(), name),
                            format!(
                                "position '{id}' has {name} {mine} here but {theirs} on line {}: rows of one position must share its reference angles",
                                a.pos.line
                            ),
                        ));
                    }
                }
                a.pos.g_raw = a.pos.g_raw + Vec3::new(gx, gy, gz);
                a.pos.b_raw = a.pos.b_raw + Vec3::new(bx, by, bz);
                a.pos.samples += 1;
                for (s, v) in a.sum_sq.iter_mut().zip(raw) {
                    *s += v * v;
                }
                if let Some(t) = temp {
                    a.temp_sum += t;
                    a.temp_n += 1;
                }
            }
            None => acc.push(Accumulator {
                pos: StandPosition {
                    id,
                    line: row.line(),
                    inc,
                    azi,
                    hs,
                    g_raw: Vec3::new(gx, gy, gz),
                    b_raw: Vec3::new(bx, by, bz),
                    samples: 1,
                    g_scatter: None,
                    b_scatter: None,
                    temp: None,
                },
                sum_sq: raw.map(|v| v * v),
                temp_sum: temp.unwrap_or(0.0),
                temp_n: usize::from(temp.is_some()),
            }),
        }
    }
    let positions: Vec<StandPosition> = acc
        .into_iter()
        .map(|a| {
            let mut p = a.pos;
            let n = p.samples;
            let [q0, q1, q2, q3, q4, q5] = a.sum_sq;
            p.g_scatter = scatter(p.g_raw.to_array(), [q0, q1, q2], n);
            p.b_scatter = scatter(p.b_raw.to_array(), [q3, q4, q5], n);
            let inv = 1.0 / n as f64;
            p.g_raw = p.g_raw * inv;
            p.b_raw = p.b_raw * inv;
            p.temp = (a.temp_n > 0).then(|| a.temp_sum / a.temp_n as f64);
            p
        })
        .collect();

    let meta = |key: &str| table.metadata_number(key);
    let b_total =
        match overrides
            .b_total
            .map(Ok)
            .or_else(|| meta("field_total_nt").transpose())
        {
            Some(v) => v?,
            None => return Err(InputError::new(
                Location::file(path),
                "no reference field total: add a '# field_total_nt = …' line or pass --field-total",
            )),
        };
    let dip = match overrides
        .dip
        .map(Ok)
        .or_else(|| meta("dip_deg").transpose())
    {
        Some(v) => v?,
        None => {
            return Err(InputError::new(
                Location::file(path),
                "no reference dip: add a '# dip_deg = …' line or pass --dip",
            ))
        }
    };
    if b_total.is_nan() || b_total <= 0.0 {
        return Err(InputError::new(
            Location::file(path),
            format!("field total {b_total} nT must be positive"),
        ));
    }
    if !(-90.0..=90.0).contains(&dip) {
        return Err(InputError::new(
            Location::file(path),
            format!("dip {dip}° is outside −90…90°"),
        ));
    }
    let declination = match overrides.declination {
        Some(d) => Some(d),
        None => meta("declination_deg")?,
    };
    Ok(StandData {
        positions,
        field: StandField {
            b_total,
            dip,
            declination,
        },
        probe: table.metadata.get("probe").map(|(v, _)| v.clone()),
        rows: table.len(),
    })
}
