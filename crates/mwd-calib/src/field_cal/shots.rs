//! The shots CSV (DESIGN.md "Field calibration"): a header with `gx,gy,gz,bx,by,bz`
//! (any order, case-insensitive), optional `run`, `id`, `temp`; `# field_total_nt`,
//! `# dip_deg` and `# probe` metadata lines as in the stand CSV. A stand profile
//! names other columns and converts sensor axes and units, as for `survey`.

use super::{Reference, Shot};
use crate::read::csv::{clip, CsvError, CsvErrorKind, Table};
use crate::read::input::Location;
use crate::read::profile::Profile;
use mwd_core::blob::Sensor;
use std::collections::HashMap;
use std::path::Path;

/// A shots file, read and checked.
#[derive(Debug, Clone)]
pub struct ShotFile {
    /// The shots, in file order.
    pub shots: Vec<Shot>,
    /// The reference field its metadata gives.
    pub reference: Reference,
    /// The probe id from `# probe = …`.
    pub probe: Option<String>,
}

/// Why a shots file cannot be used; every variant says where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ShotsError {
    /// The CSV is malformed (missing column, bad number, …).
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// A column the profile names is not in the file.
    #[error("{error} (the columns are named by {profile})")]
    ProfileColumns {
        /// The profile.
        profile: String,
        /// The missing-column error, naming the file.
        error: Box<CsvError>,
    },
    /// A reading is zero, or not finite once converted.
    #[error("{at}: zero or non-finite {sensor} reading")]
    BadReading {
        /// The row.
        at: Location,
        /// The triad.
        sensor: Sensor,
    },
    /// Two rows with one id.
    #[error("{at}: shot id '{id}' is used twice (first on line {first})")]
    DuplicateId {
        /// The second row's cell.
        at: Location,
        /// The id.
        id: String,
        /// The first row's line.
        first: u64,
    },
    /// A reference value in the metadata is out of range.
    #[error("{at}: {what}")]
    Reference {
        /// The metadata line.
        at: Location,
        /// What is wrong.
        what: String,
    },
}

/// Reads and checks a shots file in `profile`'s layout.
pub fn read(path: &Path, profile: &Profile) -> Result<ShotFile, ShotsError> {
    let table = Table::read(path, &profile.raw_columns()).map_err(|e| located(e, profile))?;
    parse(&table, profile)
}

/// Parses shots CSV `bytes` (named `path`) in `profile`'s layout.
pub fn parse_bytes(path: &Path, bytes: &[u8], profile: &Profile) -> Result<ShotFile, ShotsError> {
    let table =
        Table::parse(path, bytes, &profile.raw_columns()).map_err(|e| located(e, profile))?;
    parse(&table, profile)
}

fn located(e: CsvError, profile: &Profile) -> ShotsError {
    if profile.source.is_some() && matches!(e.kind, CsvErrorKind::MissingColumns { .. }) {
        ShotsError::ProfileColumns {
            profile: profile.name(),
            error: Box::new(e),
        }
    } else {
        ShotsError::Csv(e)
    }
}

/// The metadata's reference field, range-checked where it is written.
fn reference(table: &Table) -> Result<Reference, ShotsError> {
    let at = |key: &str| {
        table.metadata.get(key).map_or_else(
            || Location::file(table.path()),
            |(_, l)| Location::line(table.path(), *l),
        )
    };
    let b_total = table.metadata_number("field_total_nt")?;
    if let Some(b) = b_total {
        if b <= 0.0 {
            return Err(ShotsError::Reference {
                at: at("field_total_nt"),
                what: format!("field_total_nt {b} nT must be positive"),
            });
        }
    }
    let dip = table.metadata_number("dip_deg")?;
    if let Some(d) = dip {
        if d.abs() > 90.0 {
            return Err(ShotsError::Reference {
                at: at("dip_deg"),
                what: format!("dip_deg {d}° is outside −90…90°"),
            });
        }
    }
    Ok(Reference { b_total, dip })
}

/// Checks a parsed shots table in `profile`'s layout.
pub fn parse(table: &Table, profile: &Profile) -> Result<ShotFile, ShotsError> {
    let c = &profile.columns;
    let mut shots = Vec::with_capacity(table.len());
    let mut ids: HashMap<String, u64> = HashMap::new();
    for row in table.rows() {
        let mut g = [0.0; 3];
        for (v, col) in g.iter_mut().zip(&c.accel) {
            *v = row.number(col)?;
        }
        let mut b = [0.0; 3];
        for (v, col) in b.iter_mut().zip(&c.mag) {
            *v = row.number(col)?;
        }
        let g_raw = profile.accelerometer.to_tool(g);
        let b_raw = profile.magnetometer.to_tool(b);
        for (sensor, v) in [
            (Sensor::Accelerometer, g_raw),
            (Sensor::Magnetometer, b_raw),
        ] {
            if !v.is_finite() || v.norm() == 0.0 {
                return Err(ShotsError::BadReading {
                    at: Location::line(table.path(), row.line()),
                    sensor,
                });
            }
        }
        let id = row
            .text("id")
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty());
        if let Some(id) = &id {
            if let Some(first) = ids.insert(id.clone(), row.line()) {
                return Err(ShotsError::DuplicateId {
                    at: row.location("id"),
                    id: clip(id),
                    first,
                });
            }
        }
        let run = row
            .text("run")
            .map(|s| clip(s.trim()))
            .filter(|s| !s.is_empty());
        let temp = row
            .optional_number(&c.temp)?
            .map(|t| profile.temperature.to_celsius(t));
        shots.push(Shot {
            id: id.map(|s| clip(&s)),
            run,
            g_raw,
            b_raw,
            temp,
            line: Some(row.line()),
        });
    }
    Ok(ShotFile {
        shots,
        reference: reference(table)?,
        probe: table.metadata_text("probe").map(str::to_string),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_text(text: &str) -> Result<ShotFile, ShotsError> {
        parse_bytes(Path::new("s.csv"), text.as_bytes(), &Profile::default())
    }

    #[test]
    fn runs_ids_and_metadata() {
        let f = parse_text(
            "# field_total_nt = 50000\n# dip_deg = 60\nid,run,gx,gy,gz,bx,by,bz\n\
             a,,0,0,1,1,0,0\nb,R1,0,1,0,1,0,0\nc, R1 ,1,0,0,0,1,0\n",
        )
        .unwrap();
        assert_eq!(f.shots.len(), 3);
        assert_eq!(f.shots[0].run, None);
        assert_eq!(f.shots[2].run.as_deref(), Some("R1"));
        assert_eq!(f.shots[1].line, Some(5));
        assert_eq!(
            f.reference,
            Reference {
                b_total: Some(50_000.0),
                dip: Some(60.0)
            }
        );
    }

    #[test]
    fn a_profile_names_columns_maps_axes_and_converts_units() {
        let profile = Profile::parse(
            Path::new("p.toml"),
            "[columns]\ngx = \"AccX\"\ngy = \"AccY\"\ngz = \"AccZ\"\nbx = \"MagX\"\nby = \"MagY\"\n\
             bz = \"MagZ\"\ntemp = \"TempF\"\n[accelerometer]\ntool_x = \"-Y\"\ntool_y = \"Z\"\n\
             tool_z = \"-X\"\nunit = \"mg\"\n[magnetometer]\nunit = \"uT\"\n[temperature]\nunit = \"F\"\n",
        )
        .unwrap();
        let f = parse_bytes(
            Path::new("s.csv"),
            b"run,AccX,AccY,AccZ,MagX,MagY,MagZ,TempF\nR1,-1000,20,30,20,-5,45,212\n",
            &profile,
        )
        .unwrap();
        let s = &f.shots[0];
        // tool x = −sensor Y, y = sensor Z, z = −sensor X, in g from mg.
        assert_eq!(s.g_raw, mwd_core::Vec3::new(-0.02, 0.03, 1.0));
        assert_eq!(s.b_raw, mwd_core::Vec3::new(20_000.0, -5_000.0, 45_000.0));
        assert_eq!(s.temp, Some(100.0));
        assert_eq!(s.run.as_deref(), Some("R1"));
        let e = parse_bytes(
            Path::new("s.csv"),
            b"gx,gy,gz,bx,by,bz\n0,0,1,1,0,0\n",
            &profile,
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("(the columns are named by profile p.toml)"),
            "{e}"
        );
    }

    #[test]
    fn refusals_name_the_line() {
        let e = parse_text("id,gx,gy,gz,bx,by,bz\na,0,0,1,0,0,0\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.csv:2: zero or non-finite magnetometer reading"
        );
        let e = parse_text("id,gx,gy,gz,bx,by,bz\na,0,0,1,1,0,0\na,0,1,0,1,0,0\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.csv:3: column 'id': shot id 'a' is used twice (first on line 2)"
        );
        let e = parse_text("# dip_deg = 95\ngx,gy,gz,bx,by,bz\n0,0,1,1,0,0\n").unwrap_err();
        assert_eq!(e.to_string(), "s.csv:1: dip_deg 95° is outside −90…90°");
    }
}
