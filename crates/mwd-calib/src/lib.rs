//! # mwd-calib
//!
//! The calibration engine for MWD directional probes, without a command line, so any
//! program (the `mwd-calib` tool, a stand's own software, tests) can fit a probe:
//!
//! - [`run`]: a calibration run, from the stand's files (any source, with their
//!   digests) to one outcome whatever the fit: report, blob, certificate, verdict.
//! - [`stand`]: stand positions and the reference field; reading the stand CSV.
//! - [`fit`]: the paper's Q1/Q2 fit per triad, with a least-squares start and an
//!   optional Levenberg–Marquardt refinement that gives uncertainties.
//! - [`report`]: the fit report's data (before/after per position, pass/fail).
//! - [`certificate`]: the calibration certificate's data (identity, digests,
//!   coefficients, verdict, ISCWSA error terms); [`records`]: a fleet's
//!   certificates in one SQLite file.
//! - [`sign`]: a blob signed with the shop's key; [`digest`]: SHA-256 and hex.
//! - [`simulate`] and [`truth`]: stand runs from a sensor-error truth, and the
//!   stand designs.
//! - [`thermal_truth`]: a truth that drifts with temperature, and multi-plateau
//!   stand runs simulated from it.
//! - [`field_cal`]: field (roll) calibration from shots at unknown orientations,
//!   and shot sets simulated from a truth.
//! - [`msa`]: multi-station analysis of downhole surveys (and short collar);
//!   [`well_sim`] simulates a well to test it.
//! - [`raw_csv`] and [`input`]: CSV input whose errors name file, line and column;
//!   [`spreadsheet`]: `.xlsx` / `.ods` worksheets read as the same tables, their
//!   errors naming `sheet!A1`.
//! - [`schedule`]: a time-series stand log and its schedule of positions, each
//!   position the mean of its window.
//!
//! ```no_run
//! use mwd_calib::{fit, report, stand};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let data = stand::read("stand.csv".as_ref(), stand::FieldOverrides::default())?;
//! let opts = fit::FitOptions::default();
//! let fitted = fit::fit(&data.positions, &data.field, &opts)?;
//! let r = report::build("stand.csv", "P-1", &data, &fitted, &opts, report::Spec::default());
//! println!("pass: {}", r.summary.pass);
//! # Ok(())
//! # }
//! ```
#![cfg_attr(
    test,
    allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]

pub mod certificate;
pub mod digest;
pub mod field_cal;
pub mod fit;
pub mod input;
pub mod msa;
pub mod profile;
pub mod raw_csv;
pub mod records;
pub mod report;
pub mod run;
pub mod schedule;
pub mod sign;
pub mod simulate;
pub mod spreadsheet;
pub mod stand;
pub mod thermal_truth;
pub mod truth;
pub mod well_sim;

/// Standard gravity, m/s² per g (the ISCWSA accelerometer terms are in m/s²; an
/// accelerometer may write m/s²).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Which triad an error or a parameter concerns (mwd-core's, re-exported).
pub use mwd_core::blob::Sensor;
