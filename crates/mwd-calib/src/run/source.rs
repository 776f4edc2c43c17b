//! A stand read from whatever the stand wrote: a CSV file, a workbook sheet, or a
//! time-series log with its schedule of positions, in the stand's own layout (a
//! profile), with the digests of every file read when a certificate will cover
//! them. Several plateau files of one probe combine into one stand.

use crate::certificate::FileDigest;
use crate::digest::file_digest;
use crate::read::csv::CsvError;
use crate::read::profile::{Profile, ProfileError};
use crate::read::schedule::{self, ScheduleError, SeriesInput, SeriesSummary};
use crate::read::stand::{self, FieldOverrides, StandData, StandError, StandPosition};
use crate::read::workbook::{self, Format};
use std::path::{Path, PathBuf};

/// A stand profile and, when it came from a file, that file's digest.
#[derive(Debug, Clone, Default)]
pub struct ProfileRead {
    /// The layout (the default: DESIGN.md's stand format).
    pub profile: Profile,
    /// The profile file's digest (`None` for the default layout).
    pub digest: Option<FileDigest>,
}

impl ProfileRead {
    /// Reads a profile TOML, once: what is parsed is what is hashed.
    pub fn read(path: &Path) -> Result<Self, ProfileError> {
        let bytes = Profile::read_bytes(path)?;
        Ok(Self {
            profile: Profile::from_bytes(path, &bytes)?,
            digest: Some(file_digest(path, &bytes)),
        })
    }
}

/// A time-series log's schedule of positions.
#[derive(Debug, Clone, Copy)]
pub struct ScheduleSource<'a> {
    /// The schedule (CSV or workbook).
    pub path: &'a Path,
    /// Its sheet, for a workbook (`None`: the profile's, else the first).
    pub sheet: Option<&'a str>,
    /// A window's width around its centre time, seconds (`None`: the profile's).
    pub window_s: Option<f64>,
}

/// Where a stand's data is and how to read it.
#[derive(Debug, Clone, Copy)]
pub struct StandSource<'a> {
    /// The stand file, or with a schedule the time-series log.
    pub input: &'a Path,
    /// Its sheet, for a workbook (`None`: the profile's, else the first).
    pub sheet: Option<&'a str>,
    /// The schedule, when `input` is a time-series log.
    pub schedule: Option<ScheduleSource<'a>>,
    /// The layout the files are written in.
    pub profile: &'a ProfileRead,
    /// Reference values that override the file's metadata.
    pub overrides: FieldOverrides,
    /// Hash every file read (a certificate covers them). Without it a CSV file is
    /// streamed rather than read whole.
    pub digests: bool,
}

/// A stand as read, with the digests of the files it came from.
#[derive(Debug, Clone)]
pub struct StandRead {
    /// The positions and reference field.
    pub data: StandData,
    /// The stand files read, first to last (empty unless digests were asked for).
    pub inputs: Vec<FileDigest>,
    /// The profile's digest, when a profile file was used.
    pub profile: Option<FileDigest>,
    /// The schedule's digest (asked for digests and a schedule given).
    pub schedule: Option<FileDigest>,
    /// What the schedule's windows gave, for a time-series log.
    pub series: Option<SeriesSummary>,
    /// Whether the files were hashed.
    digests: bool,
}

/// Why a stand cannot be read; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// A file cannot be read, or its format is not one read.
    #[error(transparent)]
    Read(CsvError),
    /// A stand file's contents (boxed: it is large).
    #[error(transparent)]
    Stand(Box<StandError>),
    /// A time-series log or its schedule.
    #[error(transparent)]
    Schedule(ScheduleError),
    /// A plateau file given twice.
    #[error("{}: the same file as {earlier}, given twice: each plateau's stand file once", .path.display())]
    SameFile {
        /// The repeated file.
        path: PathBuf,
        /// The earlier name of it.
        earlier: String,
    },
    /// A plateau file made in another reference field.
    #[error(
        "{}: reference field {b_total} nT, dip {dip}° differs from {first}'s {first_b_total} nT, dip {first_dip}°: every plateau of a thermal fit must be made in one field (or give --field-total and --dip)",
        .path.display()
    )]
    FieldDiffers {
        /// The plateau file.
        path: PathBuf,
        /// Its total field, nT.
        b_total: f64,
        /// Its dip, degrees.
        dip: f64,
        /// The first file.
        first: String,
        /// The first file's total field, nT.
        first_b_total: f64,
        /// The first file's dip, degrees.
        first_dip: f64,
    },
    /// A plateau file holding other triads than the first.
    #[error("{}: holds the {sensors}, but {first} holds the {first_sensors}: every plateau of a thermal fit must hold the same sensors", .path.display())]
    SensorsDiffer {
        /// The plateau file.
        path: PathBuf,
        /// Its triads.
        sensors: mwd_core::SensorSet,
        /// The first file.
        first: String,
        /// The first file's triads.
        first_sensors: mwd_core::SensorSet,
    },
    /// A plateau file of another probe.
    #[error("{}: `# probe = {probe}`, but {first} is of probe {first_probe}: every plateau of a thermal fit must be of one probe", .path.display())]
    ProbeDiffers {
        /// The plateau file.
        path: PathBuf,
        /// The probe it names.
        probe: String,
        /// The first file.
        first: String,
        /// The probe the first names.
        first_probe: String,
    },
}

impl StandSource<'_> {
    /// Reads the stand: a time-series log and its schedule, a workbook sheet, or
    /// a CSV file. A file is read once; with digests it is hashed and parsed from
    /// the same bytes (a FIFO cannot be read twice).
    pub fn read(&self) -> Result<StandRead, SourceError> {
        let profile = &self.profile.profile;
        let read = |data, inputs, schedule, series| StandRead {
            data,
            inputs,
            profile: self.profile.digest.clone(),
            schedule,
            series,
            digests: self.digests,
        };
        if let Some(sched) = &self.schedule {
            let log_bytes = workbook::read_bytes(self.input).map_err(SourceError::Read)?;
            let sched_bytes = workbook::read_bytes(sched.path).map_err(SourceError::Read)?;
            let input = SeriesInput {
                log: self.input,
                log_bytes: &log_bytes,
                log_sheet: self.sheet,
                schedule: sched.path,
                schedule_bytes: &sched_bytes,
                schedule_sheet: sched.sheet,
            };
            let (data, summary) =
                schedule::parse_series(input, self.overrides, profile, sched.window_s)
                    .map_err(SourceError::Schedule)?;
            let (inputs, schedule) = if self.digests {
                (
                    vec![file_digest(self.input, &log_bytes)],
                    Some(file_digest(sched.path, &sched_bytes)),
                )
            } else {
                (Vec::new(), None)
            };
            return Ok(read(data, inputs, schedule, Some(summary)));
        }
        if self.digests
            || Format::of(self.input)
                .map_err(SourceError::Read)?
                .is_workbook()
        {
            let bytes = workbook::read_bytes(self.input).map_err(SourceError::Read)?;
            let data =
                stand::parse_bytes_in(self.input, &bytes, self.sheet, self.overrides, profile)
                    .map_err(|e| SourceError::Stand(Box::new(e)))?;
            let inputs = if self.digests {
                vec![file_digest(self.input, &bytes)]
            } else {
                Vec::new()
            };
            return Ok(read(data, inputs, None, None));
        }
        let data = stand::read_with(self.input, self.overrides, profile)
            .map_err(|e| SourceError::Stand(Box::new(e)))?;
        Ok(read(data, Vec::new(), None, None))
    }
}

impl StandRead {
    /// This stand (read from `first`) and the plateau files `more` of the same
    /// probe at other temperatures, each read as its source says (its layout, its
    /// schedule), as one stand. With several files each position id gets its
    /// file's stem (each plateau's file usually reuses the same names); the files
    /// must be distinct, of one probe and made in one reference field.
    pub fn with_plateaus(
        self,
        first: &Path,
        more: &[StandSource<'_>],
    ) -> Result<StandRead, SourceError> {
        if more.is_empty() {
            return Ok(self);
        }
        let stem = |p: &Path| {
            p.file_stem()
                .map_or_else(|| p.display().to_string(), |s| s.to_string_lossy().into())
        };
        let tag = |p: &Path, v: Vec<StandPosition>| -> Vec<StandPosition> {
            v.into_iter()
                .map(|mut x| {
                    x.id = format!("{}:{}", stem(p), x.id);
                    x
                })
                .collect()
        };
        let StandRead {
            data: stand,
            mut inputs,
            profile,
            schedule,
            series,
            digests,
        } = self;
        let mut all = stand.clone();
        all.positions = tag(first, stand.positions);
        all.lines.clear();
        // The same file twice would count its positions twice (σ too small, and
        // one plateau passed off as a temperature model).
        let mut seen = vec![std::fs::canonicalize(first).unwrap_or_else(|_| first.to_path_buf())];
        for source in more {
            let path = source.input;
            let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
            if let Some(earlier) = seen.iter().position(|p| *p == canonical) {
                let earlier = if earlier == 0 {
                    first.display().to_string()
                } else {
                    more.get(earlier - 1)
                        .map_or_else(String::new, |p| p.input.display().to_string())
                };
                return Err(SourceError::SameFile {
                    path: path.to_path_buf(),
                    earlier,
                });
            }
            seen.push(canonical);
        }
        if let Some(d) = &schedule {
            inputs.push(d.clone());
        }
        for source in more {
            let path = source.input;
            let read = source.read()?;
            // A schedule shared by several logs is one input.
            for d in read.inputs.into_iter().chain(read.schedule) {
                if !inputs.contains(&d) {
                    inputs.push(d);
                }
            }
            let s = read.data;
            if s.sensors != all.sensors {
                return Err(SourceError::SensorsDiffer {
                    path: path.to_path_buf(),
                    sensors: s.sensors,
                    first: first.display().to_string(),
                    first_sensors: all.sensors,
                });
            }
            let (f, g) = (s.field, all.field);
            if (f.b_total - g.b_total).abs() > 1e-9 * g.b_total || (f.dip - g.dip).abs() > 1e-9 {
                return Err(SourceError::FieldDiffers {
                    path: path.to_path_buf(),
                    b_total: f.b_total,
                    dip: f.dip,
                    first: first.display().to_string(),
                    first_b_total: g.b_total,
                    first_dip: g.dip,
                });
            }
            // One probe's calibration: a file whose `# probe` names another is
            // refused (a file that names none is taken as the others').
            if let (Some(p), Some(q)) = (&s.probe, &all.probe) {
                if p != q {
                    return Err(SourceError::ProbeDiffers {
                        path: path.to_path_buf(),
                        probe: p.clone(),
                        first: first.display().to_string(),
                        first_probe: q.clone(),
                    });
                }
            }
            if all.probe.is_none() {
                all.probe.clone_from(&s.probe);
            }
            all.rows += s.rows;
            all.positions.extend(tag(path, s.positions));
        }
        Ok(StandRead {
            data: all,
            inputs,
            profile,
            schedule,
            series,
            digests,
        })
    }
}
