//! Time-series stand logs: a rig that logs continuously (10 Hz rows with a time
//! column) and a separate schedule of its positions (id, reference angles, and a
//! centre time or a start and end). Each position is the mean of the log's
//! samples in its window, with their spread and count, so the fit sees the same
//! [`StandData`] a per-position stand file gives.
//!
//! Windows are half-open, `[start, end)`; a centre time `c` gives
//! `[c − w/2, c + w/2)` with `w` the profile's `[schedule] window_s` (default
//! [`DEFAULT_WINDOW_S`](crate::read::profile::DEFAULT_WINDOW_S)). Refused, each naming
//! the file, line and position: a log whose time goes backwards, a window outside
//! the log, windows that overlap, a window with fewer than `min_samples` samples,
//! and motion in a window: a spread (the largest per-channel standard deviation,
//! g or nT) above `motion_factor` × the (lower) median window's spread (that window
//! is taken to be still, its spread the sensor noise, floored at
//! [`NOISE_FLOOR_G`] / [`NOISE_FLOOR_NT`]), or above `max_spread_g` /
//! `max_spread_nt` when the profile gives them.
//!
//! Only the log rows inside a window have their channels read: the rows between
//! positions (the table moving) need only a valid time.

use crate::read::csv::Table;
use crate::read::input::Location;
use crate::read::profile::Profile;
use crate::read::stand::{self, FieldOverrides, StandData, StandError, StandPosition};
use crate::read::workbook::parse_table;
use crate::Sensor;
use mwd_core::Vec3;
use std::path::Path;

/// The accelerometer noise a median window is taken to have at least, g.
pub const NOISE_FLOOR_G: f64 = 1e-4;
/// The magnetometer noise a median window is taken to have at least, nT.
pub const NOISE_FLOOR_NT: f64 = 10.0;

/// One scheduled position's window.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// The position's id.
    pub id: String,
    /// Reference inclination, magnetic azimuth, high side, degrees (converted).
    pub angles: [f64; 3],
    /// Window start, seconds (inclusive).
    pub start: f64,
    /// Window end, seconds (exclusive).
    pub end: f64,
    /// The schedule's row.
    pub line: u64,
}

/// What a schedule read gave, for the fit's summary line.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesSummary {
    /// Log rows read.
    pub log_rows: usize,
    /// First and last log time, seconds.
    pub span: (f64, f64),
    /// Fewest and most samples of a window.
    pub samples: (usize, usize),
    /// The median window's spread, g and nT.
    pub median_spread: (f64, f64),
    /// The motion limits applied, g and nT.
    pub limits: (f64, f64),
}

/// Why a log and its schedule cannot be used; every variant names the file and
/// line, and the position where there is one.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScheduleError {
    /// A stand-level error (a bad cell, a missing column, an angle out of range…;
    /// boxed: it is large).
    #[error(transparent)]
    Stand(Box<StandError>),
    /// The schedule's header gives neither a centre time nor start and end, or
    /// both.
    #[error("{at}: {why}")]
    Columns {
        /// The schedule's header row.
        at: Box<Location>,
        /// What is wrong.
        why: String,
    },
    /// Two schedule rows name one position.
    #[error("{at}: position '{position}' is scheduled twice (first on line {first_line}): give each position one window")]
    DuplicatePosition {
        /// The later row.
        at: Box<Location>,
        /// The position.
        position: String,
        /// The first row.
        first_line: u64,
    },
    /// A window that ends before it starts.
    #[error("{at}: position '{position}': window {start}…{end} s ends before it starts")]
    EmptyWindow {
        /// The row.
        at: Box<Location>,
        /// The position.
        position: String,
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
    },
    /// The log's time column decreases.
    #[error("{at}: time {here} s is before the previous row's {previous} s (line {previous_line}): the log must be in time order")]
    TimeBackwards {
        /// The cell.
        at: Box<Location>,
        /// This row's time, s.
        here: f64,
        /// The previous row's, s.
        previous: f64,
        /// The previous row.
        previous_line: u64,
    },
    /// A window not inside the log's time span.
    #[error("{at}: position '{position}': window {start}…{end} s is outside the log {log} ({first}…{last} s)")]
    OutsideLog {
        /// The schedule row.
        at: Box<Location>,
        /// The position.
        position: String,
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
        /// The log (file, and sheet for a workbook).
        log: String,
        /// The log's first time, s.
        first: f64,
        /// Its last, s.
        last: f64,
    },
    /// Two windows overlap.
    #[error("{at}: position '{position}': window {start}…{end} s overlaps position '{other}' (line {other_line}, {other_start}…{other_end} s): a sample belongs to one position")]
    Overlap {
        /// The later-starting window's row.
        at: Box<Location>,
        /// Its position.
        position: String,
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
        /// The other position.
        other: String,
        /// Its row.
        other_line: u64,
        /// Its start, s.
        other_start: f64,
        /// Its end, s.
        other_end: f64,
    },
    /// A window with too few samples.
    #[error("{at}: position '{position}': window {start}…{end} s holds {samples} sample{} of {log}, fewer than {min} ([schedule] min_samples)", if *.samples == 1 { "" } else { "s" })]
    TooFewSamples {
        /// The schedule row.
        at: Box<Location>,
        /// The position.
        position: String,
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
        /// Samples found.
        samples: usize,
        /// The minimum.
        min: usize,
        /// The log (file, and sheet for a workbook).
        log: String,
    },
    /// A window whose readings move.
    #[error("{at}: position '{position}': the {sensor} moves in window {start}…{end} s: spread {spread:.3e} {unit} is above the limit {limit:.3e} {unit} ({why}); narrow the window ([schedule] window_s, --window) or move it clear of the motion")]
    Motion {
        /// The schedule row.
        at: Box<Location>,
        /// The position.
        position: String,
        /// The triad.
        sensor: Sensor,
        /// Start, s.
        start: f64,
        /// End, s.
        end: f64,
        /// The window's spread (largest channel 1σ).
        spread: f64,
        /// The limit.
        limit: f64,
        /// `g` or `nT`.
        unit: &'static str,
        /// Where the limit came from.
        why: String,
    },
}

/// A time for a message: rounded to the microsecond, so `6.05 − 4` reads 2.05.
fn secs(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

impl From<StandError> for ScheduleError {
    fn from(e: StandError) -> Self {
        ScheduleError::Stand(Box::new(e))
    }
}

/// The log columns a profile requires: its time column, the six channels, and
/// the temperature column when the profile expects one
/// ([`Profile::expects_temperature`]).
pub fn log_columns(profile: &Profile) -> Vec<&str> {
    std::iter::once(profile.time.column.as_str())
        .chain(profile.raw_columns())
        .chain(
            profile
                .expects_temperature()
                .then_some(profile.columns.temp.as_str()),
        )
        .collect()
}

/// The schedule columns always required: position id and the three angles.
pub fn schedule_columns(profile: &Profile) -> Vec<&str> {
    let c = &profile.columns;
    vec![&c.pos, &c.inc, &c.azi, &c.hs]
        .into_iter()
        .map(String::as_str)
        .collect()
}

/// The schedule's windows, in its order; `window_s` overrides the profile's.
pub fn windows(
    schedule: &Table,
    profile: &Profile,
    window_s: Option<f64>,
) -> Result<Vec<Window>, ScheduleError> {
    let s = &profile.schedule;
    let has_time = schedule.has(&s.time);
    let (has_start, has_end) = (schedule.has(&s.start), schedule.has(&s.end));
    let header = || {
        let first = schedule
            .rows()
            .next()
            .map_or(1, |r| r.line().saturating_sub(1));
        schedule.line_location(first.max(1))
    };
    let columns = |why: String| ScheduleError::Columns {
        at: Box::new(header()),
        why,
    };
    match (has_time, has_start, has_end) {
        (true, false, false) | (false, true, true) => {}
        (true, _, _) => {
            return Err(columns(format!(
                "the schedule has a centre time column '{}' and a start or end column: give one or the other",
                s.time
            )))
        }
        (false, false, false) => {
            return Err(columns(format!(
                "the schedule needs a centre time column '{}' or columns '{}' and '{}' ([schedule] time, start, end) (header has: {})",
                s.time,
                s.start,
                s.end,
                schedule.columns().join(",")
            )))
        }
        (false, _, _) => {
            return Err(columns(format!(
                "the schedule has only one of '{}' and '{}': a window needs both",
                s.start, s.end
            )))
        }
    }
    let unit = profile.time.schedule_seconds_per_unit;
    let half = window_s.unwrap_or(s.window_s) / 2.0;
    let mut out: Vec<Window> = Vec::with_capacity(schedule.len());
    for row in schedule.rows() {
        let (id, inc, azi, hs) = stand::reference(&row, profile)?;
        if let Some(first) = out.iter().find(|w| w.id == id) {
            return Err(ScheduleError::DuplicatePosition {
                at: Box::new(row.location(&profile.columns.pos)),
                position: id,
                first_line: first.line,
            });
        }
        let number = |c: &str| row.number(c).map_err(StandError::from);
        let (start, end) = if has_time {
            let c = number(&s.time)? * unit;
            (c - half, c + half)
        } else {
            (number(&s.start)? * unit, number(&s.end)? * unit)
        };
        if !(start.is_finite() && end.is_finite()) || end <= start {
            return Err(ScheduleError::EmptyWindow {
                at: Box::new(row.row_location()),
                position: id,
                start: secs(start),
                end: secs(end),
            });
        }
        out.push(Window {
            id,
            angles: [inc, azi, hs],
            start,
            end,
            line: row.line(),
        });
    }
    let mut order: Vec<&Window> = out.iter().collect();
    order.sort_by(|a, b| a.start.total_cmp(&b.start));
    for pair in order.windows(2) {
        if let [a, b] = pair {
            if b.start < a.end {
                return Err(ScheduleError::Overlap {
                    at: Box::new(schedule.line_location(b.line)),
                    position: b.id.clone(),
                    start: secs(b.start),
                    end: secs(b.end),
                    other: a.id.clone(),
                    other_line: a.line,
                    other_start: secs(a.start),
                    other_end: secs(a.end),
                });
            }
        }
    }
    Ok(out)
}

/// The log's times, seconds, checked to be in order.
fn times(log: &Table, profile: &Profile) -> Result<Vec<f64>, ScheduleError> {
    let col = &profile.time.column;
    let mut out: Vec<f64> = Vec::with_capacity(log.len());
    let mut prev: Option<(f64, u64)> = None;
    for row in log.rows() {
        let t = profile
            .time
            .seconds(row.number(col).map_err(StandError::from)?);
        if let Some((p, line)) = prev {
            if t < p {
                return Err(ScheduleError::TimeBackwards {
                    at: Box::new(row.location(col)),
                    here: secs(t),
                    previous: secs(p),
                    previous_line: line,
                });
            }
        }
        prev = Some((t, row.line()));
        out.push(t);
    }
    Ok(out)
}

/// The stand positions of a time-series `log` and its `schedule` (both in
/// `profile`'s layout): each the mean of its window. The reference field comes
/// from the overrides, else the log's metadata, else the schedule's.
pub fn positions(
    log: &Table,
    schedule: &Table,
    overrides: FieldOverrides,
    profile: &Profile,
    window_s: Option<f64>,
) -> Result<(StandData, SeriesSummary), ScheduleError> {
    let windows = windows(schedule, profile, window_s)?;
    let t = times(log, profile)?;
    let (Some(&first), Some(&last)) = (t.first(), t.last()) else {
        return Err(StandError::Csv(crate::read::csv::CsvError::new(
            log.file_location(),
            crate::read::csv::CsvErrorKind::NoDataRows,
        ))
        .into());
    };
    // A window may end up to one sample interval after the last sample.
    let dt = if t.len() > 1 {
        (last - first) / (t.len() - 1) as f64
    } else {
        0.0
    };
    let rows: Vec<_> = log.rows().collect();
    let settings = &profile.schedule;
    let mut positions = Vec::with_capacity(windows.len());
    let mut lines = Vec::with_capacity(windows.len());
    for w in &windows {
        let at = || schedule.line_location(w.line);
        if w.start < first || w.end > last + dt {
            return Err(ScheduleError::OutsideLog {
                at: Box::new(at()),
                position: w.id.clone(),
                start: secs(w.start),
                end: secs(w.end),
                log: log.file_location().to_string(),
                first: secs(first),
                last: secs(last),
            });
        }
        let lo = t.partition_point(|&x| x < w.start);
        let hi = t.partition_point(|&x| x < w.end);
        let n = hi.saturating_sub(lo);
        if n < settings.min_samples {
            return Err(ScheduleError::TooFewSamples {
                at: Box::new(at()),
                position: w.id.clone(),
                start: secs(w.start),
                end: secs(w.end),
                samples: n,
                min: settings.min_samples,
                log: log.file_location().to_string(),
            });
        }
        let mut sum = [0.0; 6];
        let mut sum_sq = [0.0; 6];
        let (mut temp_sum, mut temp_n) = (0.0, 0_usize);
        for row in rows.get(lo..hi).unwrap_or_default() {
            let (raw, temp) = stand::channels(row, profile)?;
            for ((s, q), v) in sum.iter_mut().zip(sum_sq.iter_mut()).zip(raw) {
                *s += v;
                *q += v * v;
            }
            if let Some(c) = temp {
                temp_sum += c;
                temp_n += 1;
            }
        }
        let [g0, g1, g2, b0, b1, b2] = sum;
        let [q0, q1, q2, q3, q4, q5] = sum_sq;
        let inv = 1.0 / n as f64;
        let [inc, azi, hs] = w.angles;
        let p = StandPosition {
            id: w.id.clone(),
            inc,
            azi,
            hs,
            g_raw: Vec3::new(g0, g1, g2) * inv,
            b_raw: Vec3::new(b0, b1, b2) * inv,
            samples: n,
            g_scatter: stand::scatter([g0, g1, g2], [q0, q1, q2], n)
                .filter(|_| profile.sensors.has(mwd_core::Sensor::Accelerometer)),
            b_scatter: stand::scatter([b0, b1, b2], [q3, q4, q5], n)
                .filter(|_| profile.sensors.has(mwd_core::Sensor::Magnetometer)),
            temp: (temp_n > 0).then(|| temp_sum / temp_n as f64),
        };
        stand::check_readings(schedule, w.line, &p, profile.sensors)?;
        positions.push(p);
        lines.push(w.line);
    }
    let (median_spread, limits) = check_motion(schedule, &windows, &positions, profile)?;
    let samples = positions.iter().map(|p| p.samples);
    let summary = SeriesSummary {
        log_rows: log.len(),
        span: (first, last),
        samples: (
            samples.clone().min().unwrap_or(0),
            samples.max().unwrap_or(0),
        ),
        median_spread,
        limits,
    };
    let data = StandData {
        positions,
        lines,
        field: stand::field_for(&[log, schedule], overrides, profile.sensors)?,
        probe: log
            .metadata_text("probe")
            .or_else(|| schedule.metadata_text("probe"))
            .map(str::to_string),
        rows: log.len(),
        sensors: profile.sensors,
    };
    Ok((data, summary))
}

/// Where a time-series log and its schedule are, and which sheets (`None`: the
/// profile's `[input] sheet` / `[schedule] sheet`, else the first).
#[derive(Debug, Clone, Copy)]
pub struct SeriesInput<'a> {
    /// The log file.
    pub log: &'a Path,
    /// Its bytes.
    pub log_bytes: &'a [u8],
    /// Its sheet, for a workbook.
    pub log_sheet: Option<&'a str>,
    /// The schedule file.
    pub schedule: &'a Path,
    /// Its bytes.
    pub schedule_bytes: &'a [u8],
    /// Its sheet, for a workbook.
    pub schedule_sheet: Option<&'a str>,
}

/// Parses a time-series log and its schedule (CSV files or workbook sheets) and
/// averages each window, as [`positions`] does.
pub fn parse_series(
    input: SeriesInput<'_>,
    overrides: FieldOverrides,
    profile: &Profile,
    window_s: Option<f64>,
) -> Result<(StandData, SeriesSummary), ScheduleError> {
    // The default layout's sensor set is the log header's (Profile::for_header):
    // read with the time column, then its channels checked.
    let required = if profile.source.is_some() {
        log_columns(profile)
    } else {
        vec![profile.time.column.as_str()]
    };
    let log = parse_table(
        input.log,
        input.log_bytes,
        input.log_sheet.or(profile.sheet.as_deref()),
        &required,
    )
    .map_err(|e| stand::located(e, profile))?;
    let profile = &profile.for_header(log.columns());
    let expected: Vec<String> = log_columns(profile)
        .into_iter()
        .map(str::to_string)
        .collect();
    let missing: Vec<String> = expected.iter().filter(|c| !log.has(c)).cloned().collect();
    if !missing.is_empty() {
        let e = crate::read::csv::CsvError::new(
            log.header_location(),
            crate::read::csv::CsvErrorKind::MissingColumns {
                missing,
                header: log.columns().into(),
                sheet: log.sheet().map(|o| Box::new(o.note(&expected))),
            },
        );
        return Err(stand::located(e, profile).into());
    }
    let schedule = parse_table(
        input.schedule,
        input.schedule_bytes,
        input.schedule_sheet.or(profile.schedule.sheet.as_deref()),
        &schedule_columns(profile),
    )
    .map_err(|e| stand::located(e, profile))?;
    positions(&log, &schedule, overrides, profile, window_s)
}

/// A value per triad: accelerometer (g), magnetometer (nT).
type PerTriad = (f64, f64);

/// The lower median of `v` (of an even count the smaller middle value, so one
/// moving window of two does not set the noise), 0 for none.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len().saturating_sub(1) / 2).copied().unwrap_or(0.0)
}

/// Refuses the first window (in schedule order) whose spread is motion; the
/// median spreads and the limits applied, (g, nT).
fn check_motion(
    schedule: &Table,
    windows: &[Window],
    positions: &[StandPosition],
    profile: &Profile,
) -> Result<(PerTriad, PerTriad), ScheduleError> {
    let s = &profile.schedule;
    let spread = |f: fn(&StandPosition) -> Option<f64>| -> Vec<f64> {
        positions.iter().map(|p| f(p).unwrap_or(0.0)).collect()
    };
    let (g, b) = (spread(|p| p.g_scatter), spread(|p| p.b_scatter));
    let (mg, mb) = (median(g.clone()), median(b.clone()));
    let limit = |fixed: Option<f64>, med: f64, floor: f64, unit: &str| match fixed {
        Some(l) => (l, format!("the profile's max_spread_{unit}")),
        None => (
            s.motion_factor * med.max(floor),
            format!(
                "{} × the median window's {:.3e} {unit}, [schedule] motion_factor",
                s.motion_factor,
                med.max(floor)
            ),
        ),
    };
    let (lg, why_g) = limit(s.max_spread_g, mg, NOISE_FLOOR_G, "g");
    let (lb, why_b) = limit(s.max_spread_nt, mb, NOISE_FLOOR_NT, "nT");
    for ((w, sg), sb) in windows.iter().zip(&g).zip(&b) {
        for (sensor, spread, lim, unit, why) in [
            (Sensor::Accelerometer, *sg, lg, "g", &why_g),
            (Sensor::Magnetometer, *sb, lb, "nT", &why_b),
        ] {
            if spread.is_nan() || spread > lim {
                return Err(ScheduleError::Motion {
                    at: Box::new(schedule.line_location(w.line)),
                    position: w.id.clone(),
                    sensor,
                    start: secs(w.start),
                    end: secs(w.end),
                    spread,
                    limit: lim,
                    unit,
                    why: why.replace("_nT", "_nt"),
                });
            }
        }
    }
    Ok(((mg, mb), (lg, lb)))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCHEDULE_HEAD: &str = "# field_total_nt = 50000\n# dip_deg = 60\npos,inc,azi,hs,t\n";

    /// A 10 Hz log: still at A (x = 1 g) for 0…3 s, B (y = 1 g) 4…7 s, moving between.
    fn log_text(glitch: Option<(usize, &str)>) -> String {
        let mut s = String::from("t,gx,gy,gz,bx,by,bz\n");
        for i in 0..=80 {
            let t = i as f64 / 10.0;
            let (gx, gy) = if t < 3.5 {
                (1.0, 0.0)
            } else if t < 4.0 {
                (0.5, 0.5)
            } else {
                (0.0, 1.0)
            };
            // ±1e-4 g alternating noise: every still window's spread is the same.
            let n = if i % 2 == 0 { 1e-4 } else { -1e-4 };
            let line = format!("{t},{},{gy},0,0,{},30000\n", gx + n, 20000.0 + 1e4 * n);
            match glitch {
                Some((k, text)) if k == i => s.push_str(text),
                _ => s.push_str(&line),
            }
        }
        s
    }

    fn run(log: &str, schedule: &str) -> Result<(StandData, SeriesSummary), ScheduleError> {
        let p = Profile::default();
        let l = Table::parse(Path::new("log.csv"), log.as_bytes(), &log_columns(&p)).unwrap();
        let s = Table::parse(
            Path::new("s.csv"),
            schedule.as_bytes(),
            &schedule_columns(&p),
        )
        .unwrap();
        positions(&l, &s, FieldOverrides::default(), &p, Some(2.0))
    }

    #[test]
    fn each_position_is_the_mean_of_its_window() {
        let (d, sum) = run(
            &log_text(None),
            &format!("{SCHEDULE_HEAD}A,90,0,90,1.5\nB,90,0,0,5.5\n"),
        )
        .unwrap();
        // [0.5, 2.5): samples 5…24, 20 of them, half +1e-4 and half −1e-4.
        let a = &d.positions[0];
        assert_eq!(a.samples, 20);
        assert!((a.g_raw.x - 1.0).abs() < 1e-15, "{:?}", a.g_raw);
        // The sample standard deviation of ±1e-4 over 20: 1e-4·√(20/19).
        let sd = 1e-4 * (20.0_f64 / 19.0).sqrt();
        assert!((a.g_scatter.unwrap() - sd).abs() < 1e-12);
        assert_eq!(d.positions[1].g_raw.y, 1.0);
        assert_eq!(d.lines, vec![4, 5]);
        assert_eq!(sum.samples, (20, 20));
        assert_eq!(d.field.b_total, 50_000.0);
    }

    #[test]
    fn a_default_layout_log_without_magnetometer_columns_is_accelerometer_only() {
        // The log above without bx, by, bz, and no field metadata: none is needed.
        let log: String = log_text(None)
            .lines()
            .map(|l| format!("{}\n", l.split(',').take(4).collect::<Vec<_>>().join(",")))
            .collect();
        let sched = "pos,inc,azi,hs,t\nA,90,0,90,1.5\nB,90,0,0,5.5\n";
        let input = SeriesInput {
            log: Path::new("log.csv"),
            log_bytes: log.as_bytes(),
            log_sheet: None,
            schedule: Path::new("s.csv"),
            schedule_bytes: sched.as_bytes(),
            schedule_sheet: None,
        };
        let (d, _) = parse_series(
            input,
            FieldOverrides::default(),
            &Profile::default(),
            Some(2.0),
        )
        .unwrap();
        assert_eq!(d.sensors, mwd_core::SensorSet::Accelerometer);
        assert!((d.positions[0].g_raw.x - 1.0).abs() < 1e-15);
        assert_eq!(d.positions[0].b_raw, mwd_core::Vec3::default());
        assert_eq!(d.positions[0].b_scatter, None);
        assert_eq!(d.field, stand::UNUSED_FIELD);
        // Two of the magnetometer's three columns: the third is missing, by name.
        let partial: String = log_text(None)
            .lines()
            .map(|l| format!("{}\n", l.split(',').take(6).collect::<Vec<_>>().join(",")))
            .collect();
        let input = SeriesInput {
            log_bytes: partial.as_bytes(),
            ..input
        };
        let e = parse_series(
            input,
            FieldOverrides::default(),
            &Profile::default(),
            Some(2.0),
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("log.csv:1: missing column bz"), "{e}");
    }

    #[test]
    fn each_schedule_error_names_the_file_line_and_position() {
        let msg = |log: &str, sched: &str| {
            run(log, &format!("{SCHEDULE_HEAD}{sched}"))
                .unwrap_err()
                .to_string()
        };
        let ok = log_text(None);
        assert_eq!(
            msg(&ok, "A,90,0,90,1.5\nB,90,0,0,2.5\n"),
            "s.csv:5: position 'B': window 1.5…3.5 s overlaps position 'A' (line 4, 0.5…2.5 s): a sample belongs to one position"
        );
        assert!(msg(&ok, "A,90,0,90,7.5\n").starts_with(
            "s.csv:4: position 'A': window 6.5…8.5 s is outside the log log.csv (0…8 s)"
        ));
        assert!(msg(&ok, "A,90,0,90,-1\n").contains("is outside the log"));
        assert!(msg(&ok, "A,90,0,90,1\nA,90,0,90,5\n").starts_with(
            "s.csv:5: column 'pos': position 'A' is scheduled twice (first on line 4)"
        ));
        let e = msg(&ok, "A,90,0,90,1.5\nB,90,0,0,3.75\n");
        assert!(
            e.starts_with("s.csv:5: position 'B': the accelerometer moves in window 2.75…4.75 s"),
            "{e}"
        );
        let back = log_text(Some((30, "2.85,1,0,0,0,20000,30000\n")));
        assert_eq!(
            msg(&back, "A,90,0,90,1.5\n"),
            "log.csv:32: column 't': time 2.85 s is before the previous row's 2.9 s (line 31): the log must be in time order"
        );
        // A gap in the log: a window inside its span with no sample.
        let mut gap = String::from("t,gx,gy,gz,bx,by,bz\n");
        for t in [0.0, 0.1, 0.2, 9.8, 9.9, 10.0] {
            gap.push_str(&format!("{t},1,0,0,0,20000,30000\n"));
        }
        assert_eq!(
            msg(&gap, "A,90,0,90,5\n"),
            "s.csv:4: position 'A': window 4…6 s holds 0 samples of log.csv, fewer than 5 ([schedule] min_samples)"
        );
        let bad = log_text(Some((12, "1.2,1,abc,0,0,20000,30000\n")));
        assert_eq!(
            msg(&bad, "A,90,0,90,1.5\n"),
            "log.csv:14: column 'gy': 'abc' is not a number"
        );
        // Outside every window, a bad channel is not read.
        assert!(run(&bad, &format!("{SCHEDULE_HEAD}B,90,0,0,5.5\n")).is_ok());
    }

    #[test]
    fn times_in_the_profile_unit_are_seconds() {
        // The 10 Hz log and a schedule written in milliseconds.
        let ms: String = log_text(None)
            .lines()
            .enumerate()
            .map(|(i, l)| match (i, l.split_once(',')) {
                (0, _) | (_, None) => format!("{l}\n"),
                (_, Some((t, rest))) => format!("{},{rest}\n", t.parse::<f64>().unwrap() * 1000.0),
            })
            .collect();
        let p = Profile::parse(Path::new("p.toml"), "[time]\nunit = \"ms\"\n").unwrap();
        let l = Table::parse(Path::new("log.csv"), ms.as_bytes(), &log_columns(&p)).unwrap();
        let text = format!("{SCHEDULE_HEAD}A,90,0,90,1500\n");
        let s = Table::parse(Path::new("s.csv"), text.as_bytes(), &schedule_columns(&p)).unwrap();
        let (d, sum) = positions(&l, &s, FieldOverrides::default(), &p, Some(2.0)).unwrap();
        assert_eq!(d.positions[0].samples, 20);
        assert_eq!(sum.span, (0.0, 8.0));
    }

    #[test]
    fn start_and_end_columns_or_a_centre_but_not_both() {
        let d = run(
            &log_text(None),
            "pos,inc,azi,hs,start,end\nA,90,0,90,0.5,2.5\n# field_total_nt = 5e4\n# dip_deg = 1\n",
        )
        .unwrap()
        .0;
        assert_eq!(d.positions[0].samples, 20);
        let e = run(&log_text(None), "pos,inc,azi,hs,t,end\nA,90,0,90,1,2\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a centre time column 't' and a start or end column"),
            "{e}"
        );
        let e = run(&log_text(None), "pos,inc,azi,hs\nA,90,0,90\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "s.csv:1: the schedule needs a centre time column 't' or columns 'start' and 'end'"
            ),
            "{e}"
        );
        let e = run(&log_text(None), "pos,inc,azi,hs,start,end\nA,90,0,90,2,1\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "s.csv:2: position 'A': window 2…1 s ends before it starts"
        );
    }
}
