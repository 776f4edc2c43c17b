//! # mwd-calib
//!
//! The calibration engine for MWD directional probes, without a command line, so any
//! program (the `mwd-calib` tool, a stand's own software, tests) can fit a probe:
//!
//! - [`run`]: a calibration run, from the stand's files (any source, with their
//!   digests) to one outcome whatever the fit: report, blob, certificate, verdict.
//! - [`read`]: what a stand writes: CSV and workbook tables whose errors name file,
//!   line and column (or `sheet!A1`), stand profiles, stand files, time-series
//!   logs with their schedule of positions.
//! - [`fit`]: the paper's Q1/Q2 fit per triad, with a least-squares start and an
//!   optional Levenberg–Marquardt refinement that gives uncertainties; over
//!   temperature plateaus, a temperature model.
//! - [`field_cal`]: field (roll) calibration from shots at unknown orientations.
//! - [`msa`]: multi-station analysis of downhole surveys (and short collar).
//! - [`solve`]: the optimizers, parameter layout and uncertainty these three share.
//! - [`report`]: the fit report's data (before/after per position, pass/fail).
//! - [`certificate`]: the calibration certificate's data (identity, digests,
//!   coefficients, verdict, ISCWSA error terms); [`records`]: a fleet's
//!   certificates in one SQLite file.
//! - [`sign`]: a blob signed with the shop's key; [`digest`]: SHA-256 and hex.
//! - [`sim`]: sensor-error truths (constant or drifting with temperature), stand
//!   runs and a well simulated from them.
//!
//! ```no_run
//! use mwd_calib::{fit, read::stand, report};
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
pub mod msa;
pub mod read;
pub mod records;
pub mod report;
pub mod run;
pub mod sign;
pub mod sim;
pub mod solve;

/// Standard gravity, m/s² per g (the ISCWSA accelerometer terms are in m/s²; an
/// accelerometer may write m/s²).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Which triad an error or a parameter concerns (mwd-core's, re-exported).
pub use mwd_core::blob::Sensor;
