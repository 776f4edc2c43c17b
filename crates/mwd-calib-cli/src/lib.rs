//! # mwd-calib-cli
//!
//! The `mwd-calib` host tool for MWD directional probes, over the calibration
//! library [`mwd_calib`]: the command line (one module per subcommand in [`cmd`]),
//! rendering of the fit report as text and SVG ([`render`]), surveys of raw logs
//! (`survey`), coefficient blobs on disk (`inspect`, `pack`), the probe's filters
//! (`filter design`, `filter apply`), and the serial link to a probe (`probe …`).
//! The binaries are thin shells over this library so acceptance tests can call the
//! same code.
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
pub mod cmd;
pub mod deliver;
pub mod filter_cmd;
pub mod input;
pub mod probe_cmd;
pub mod probe_link;
pub mod render;
pub mod serial;
pub mod signing;
pub mod survey_cmd;
