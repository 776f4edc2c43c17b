//! # mwd-calib
//!
//! The host tool for MWD directional probes: compute surveys from raw sensor logs
//! (`survey`), read and write coefficient blobs (`inspect`, `pack`), design and run
//! the probe's filters (`filter design`, `filter apply`). The binary is a
//! thin shell over this library so acceptance tests can call the same code.
#![cfg_attr(
    test,
    allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]

pub mod atomic;
pub mod calfile;
pub mod cli;
pub mod filter_cmd;
pub mod fit;
pub mod fit_report;
pub mod input;
pub mod probe_cmd;
pub mod probe_link;
pub mod raw_csv;
pub mod serial;
pub mod simulate;
pub mod stand;
pub mod survey_cmd;
pub mod truth;
