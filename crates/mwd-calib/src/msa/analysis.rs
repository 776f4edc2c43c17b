//! A station file's whole analysis as one call: the request's checks, the raw
//! survey CSV read, the MSA fit or short-collar solve, and the surveys and QC
//! before and after the correction, so a program gets the report `mwd-calib msa`
//! renders without going through the command line.

use super::{
    fit, short_collar, MsaError, MsaField, MsaFit, MsaOptions, MsaParams, ShortCollar, Station,
};
use crate::read::csv::{clip, CsvError, Table};
use crate::read::input::Location;
use mwd_core::{wrap_degrees, Qc, QcError, QcLimits, ReferenceField, Survey, SurveyError, Vec3};
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The raw survey CSV's required columns: gx,gy,gz in g, bx,by,bz in nT.
pub const STATION_COLUMNS: [&str; 6] = ["gx", "gy", "gz", "bx", "by", "bz"];

/// Which correction to make.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MsaMethod {
    /// Fit biases and scale factors to all stations at once.
    Msa,
    /// Solve each station's Bz from |B| and dip.
    ShortCollar,
}

/// What to analyse a station file with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsaRequest {
    /// Reference total field, nT (overrides the file's `# field_total_nt`).
    pub field_total: Option<f64>,
    /// Reference dip, degrees (overrides the file's `# dip_deg`).
    pub dip: Option<f64>,
    /// Magnetic declination, degrees east: adds true azimuths.
    pub declination: Option<f64>,
    /// Parameters MSA fits.
    pub params: MsaParams,
    /// Correction method.
    pub method: MsaMethod,
    /// |B| residual weight, nT (1σ).
    pub sigma_b: f64,
    /// Dip residual weight, degrees (1σ).
    pub sigma_dip: f64,
}

/// Why a station file could not be analysed. The messages name the request's
/// values by the command's flags, since that is where a user set them.
#[derive(Debug, thiserror::Error)]
pub enum MsaRunError {
    /// The reference field is not one (`flag` is the value's flag name).
    #[error("--{flag}{}: {error}", value.map(|v| format!(" {v}")).unwrap_or_default())]
    Reference {
        /// The flag of the offending value.
        flag: &'static str,
        /// The offending value, when there is one.
        value: Option<f64>,
        /// What is wrong with it.
        error: QcError,
    },
    /// The declination is not an angle within ±180°.
    #[error("--declination must be an angle within -180…180 degrees, got {0}")]
    Declination(f64),
    /// A residual weight is not positive and finite.
    #[error("--{flag} must be a positive finite number, got {value}")]
    Weight {
        /// `sigma-b` or `sigma-dip`.
        flag: &'static str,
        /// The value given.
        value: f64,
    },
    /// The station file cannot be read, or a cell is not a number (file, line, column).
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// Neither the request nor the file's metadata gives a reference value.
    #[error("{}: no reference {what}: give --{flag} or a `# {key} = …` line in the file", path.display())]
    NoReference {
        /// The station file.
        path: PathBuf,
        /// What is missing.
        what: &'static str,
        /// Its flag.
        flag: &'static str,
        /// Its metadata key.
        key: &'static str,
    },
    /// A metadata reference value is out of range.
    #[error("{at}: {error}")]
    MetadataReference {
        /// The metadata line.
        at: Location,
        /// What is wrong.
        error: QcError,
    },
    /// Two stations with one id.
    #[error("{at}: station id '{id}' is used twice (first on line {first})")]
    DuplicateId {
        /// The second row's cell.
        at: Location,
        /// The id.
        id: String,
        /// The first row's line.
        first: u64,
    },
    /// The file has a header but no stations.
    #[error("{}: no stations", path.display())]
    NoStations {
        /// The station file.
        path: PathBuf,
    },
    /// The MSA fit refused the stations.
    #[error("{}: {error}", path.display())]
    Fit {
        /// The station file.
        path: PathBuf,
        /// Why.
        error: MsaError,
    },
    /// A station (1-based position in the file) cannot be surveyed.
    #[error("station {station}: {error}")]
    Survey {
        /// The station's position, from 1.
        station: usize,
        /// Why.
        error: SurveyError,
    },
    /// The short-collar solve failed at a station (by its id).
    #[error("station {id}: {error}")]
    ShortCollar {
        /// The station's id (the `id` column, or its line).
        id: String,
        /// Why.
        error: MsaError,
    },
}

/// One survey as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MsaAngles {
    /// Inclination, degrees.
    pub inc: f64,
    /// Magnetic azimuth, degrees (none when vertical).
    pub az: Option<f64>,
    /// True azimuth, degrees, when a declination was given.
    pub az_true: Option<f64>,
    /// Gravity toolface, degrees.
    pub toolface: Option<f64>,
    /// |B|, nT.
    pub b_total: f64,
    /// Dip, degrees.
    pub dip: f64,
    /// Whether the survey passes industry QC against the reference.
    pub qc_pass: bool,
}

/// One station as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MsaStationReport {
    /// The `id` column, or the station's line in the file.
    pub id: String,
    /// Every cell of the station's input row, in the file's column order
    /// ([`MsaReport::input_columns`]), so `md` and whatever else the file
    /// carried stay with the station.
    pub input: Vec<String>,
    /// The survey from the raw field.
    pub before: MsaAngles,
    /// The survey from the corrected field.
    pub after: MsaAngles,
    /// Short collar only: σ of the azimuth and the ill-conditioned flag.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub short_collar: Option<ShortCollar>,
}

/// A station file's analysis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MsaReport {
    /// `msa` or `short-collar`.
    pub method: &'static str,
    /// The reference field.
    pub field: MsaField,
    /// Where the total field came from: `flag` or `file`.
    pub field_total_source: &'static str,
    /// Where the dip came from: `flag` or `file`.
    pub dip_source: &'static str,
    /// The input file's columns, in order.
    pub input_columns: Vec<String>,
    /// MSA only: why the reference field is refused (inconsistent with the
    /// stations), with the likely size of its error; `None` when it fits.
    pub reference_problem: Option<String>,
    /// MSA only: the fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<MsaFit>,
    /// Every station, in file order.
    pub stations: Vec<MsaStationReport>,
}

impl MsaRequest {
    /// Checks the reference field, declination and weights (the checks [`run`]
    /// makes first), so a caller can refuse a bad request before touching files.
    pub fn check(&self) -> Result<(), MsaRunError> {
        self.reference()?;
        if let Some(d) = self.declination {
            if !(d.is_finite() && d.abs() <= 180.0) {
                return Err(MsaRunError::Declination(d));
            }
        }
        for (flag, value) in [("sigma-b", self.sigma_b), ("sigma-dip", self.sigma_dip)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(MsaRunError::Weight { flag, value });
            }
        }
        Ok(())
    }

    fn reference(&self) -> Result<ReferenceField<f64>, MsaRunError> {
        ReferenceField::new(1.0, self.field_total, self.dip).map_err(|error| {
            let (flag, value) = match error {
                QcError::Gravity => ("gravity", Some(1.0)),
                QcError::FieldTotal => ("field-total", self.field_total),
                QcError::Dip => ("dip", self.dip),
                _ => ("reference", None),
            };
            MsaRunError::Reference { flag, value, error }
        })
    }

    fn angles(
        &self,
        reference: &ReferenceField<f64>,
        g: Vec3<f64>,
        b: Vec3<f64>,
        station: usize,
    ) -> Result<MsaAngles, MsaRunError> {
        let s =
            Survey::from_vectors(g, b).map_err(|error| MsaRunError::Survey { station, error })?;
        let qc = Qc::check(&s, reference, &QcLimits::industry());
        Ok(MsaAngles {
            inc: s.inclination,
            az: s.azimuth,
            az_true: self
                .declination
                .and_then(|d| s.azimuth.map(|z| wrap_degrees(z + d))),
            toolface: s.gravity_toolface,
            b_total: s.b_total,
            dip: s.dip,
            qc_pass: qc.pass(),
        })
    }
}

/// The reference field: each value from the request's flag, else the file's
/// `# field_total_nt` / `# dip_deg` (as `fit` reads them), with where it came from.
fn file_field(
    path: &Path,
    table: &Table,
    request: &MsaRequest,
) -> Result<(MsaField, &'static str, &'static str), MsaRunError> {
    let from_file = |key: &'static str, what: &'static str, flag: &'static str| {
        table
            .metadata_number(key)?
            .ok_or_else(|| MsaRunError::NoReference {
                path: path.to_owned(),
                what,
                flag,
                key,
            })
    };
    let (b_total, b_src) = match request.field_total {
        Some(b) => (b, "flag"),
        None => (
            from_file("field_total_nt", "total field", "field-total")?,
            "file",
        ),
    };
    let (dip, d_src) = match request.dip {
        Some(d) => (d, "flag"),
        None => (from_file("dip_deg", "dip", "dip")?, "file"),
    };
    let at = |key: &str| {
        table
            .metadata
            .get(key)
            .map_or_else(|| Location::file(path), |(_, l)| Location::line(path, *l))
    };
    if let Err(error) = ReferenceField::new(1.0, Some(b_total), Some(dip)) {
        let key = if matches!(error, QcError::Dip) {
            "dip_deg"
        } else {
            "field_total_nt"
        };
        return Err(MsaRunError::MetadataReference { at: at(key), error });
    }
    Ok((MsaField { b_total, dip }, b_src, d_src))
}

/// Analyses the raw survey CSV at `path` (columns [`STATION_COLUMNS`], optional
/// `id`): checks the request, reads every station, corrects them by `request.method`
/// and reports each station's survey and QC before and after.
pub fn run(path: &Path, request: &MsaRequest) -> Result<MsaReport, MsaRunError> {
    request.check()?;
    let table = Table::read(path, &STATION_COLUMNS)?;
    let (field, field_total_source, dip_source) = file_field(path, &table, request)?;
    let reference = MsaRequest {
        field_total: Some(field.b_total),
        dip: Some(field.dip),
        ..*request
    }
    .reference()?;
    let mut ids = Vec::new();
    let mut inputs = Vec::new();
    let mut seen: HashMap<String, u64> = HashMap::new();
    let mut stations = Vec::new();
    for row in table.rows() {
        let n = |c: &str| row.number(c);
        let g = Vec3::new(n("gx")?, n("gy")?, n("gz")?);
        let b = Vec3::new(n("bx")?, n("by")?, n("bz")?);
        let id = row.text("id").map(|s| s.trim().to_owned());
        if let Some(id) = id.as_ref().filter(|s| !s.is_empty()) {
            if let Some(first) = seen.insert(id.clone(), row.line()) {
                return Err(MsaRunError::DuplicateId {
                    at: row.location("id"),
                    id: clip(id),
                    first,
                });
            }
        }
        ids.push(
            id.filter(|s| !s.is_empty())
                .unwrap_or_else(|| row.line().to_string()),
        );
        inputs.push(row.cells().map(str::to_owned).collect::<Vec<_>>());
        stations.push(Station { g, b });
    }
    if stations.is_empty() {
        return Err(MsaRunError::NoStations {
            path: path.to_owned(),
        });
    }
    let o = MsaOptions {
        params: request.params,
        sigma_b_nt: request.sigma_b,
        sigma_dip_deg: request.sigma_dip,
        ..MsaOptions::default()
    };
    let mut reports = Vec::with_capacity(stations.len());
    let (method, fitted) = match request.method {
        MsaMethod::Msa => {
            let f = fit(&stations, &field, &o).map_err(|error| MsaRunError::Fit {
                path: path.to_owned(),
                error,
            })?;
            for (i, ((s, id), input)) in stations.iter().zip(&ids).zip(&inputs).enumerate() {
                reports.push(MsaStationReport {
                    id: id.clone(),
                    input: input.clone(),
                    before: request.angles(&reference, s.g, s.b, i + 1)?,
                    after: request.angles(&reference, s.g, f.correction.apply(s.b), i + 1)?,
                    short_collar: None,
                });
            }
            ("msa", Some(f))
        }
        MsaMethod::ShortCollar => {
            for (i, ((s, id), input)) in stations.iter().zip(&ids).zip(&inputs).enumerate() {
                let sc =
                    short_collar(s, &field, &o, 0.5).map_err(|error| MsaRunError::ShortCollar {
                        id: id.clone(),
                        error,
                    })?;
                reports.push(MsaStationReport {
                    id: id.clone(),
                    input: input.clone(),
                    before: request.angles(&reference, s.g, s.b, i + 1)?,
                    after: request.angles(
                        &reference,
                        s.g,
                        Vec3::new(s.b.x, s.b.y, sc.bz),
                        i + 1,
                    )?,
                    short_collar: Some(sc),
                });
            }
            ("short-collar", None)
        }
    };
    Ok(MsaReport {
        method,
        field,
        field_total_source,
        dip_source,
        input_columns: table.columns().to_vec(),
        reference_problem: fitted
            .as_ref()
            .and_then(|f| f.reference.problem(&field, &o)),
        fit: fitted,
        stations: reports,
    })
}
