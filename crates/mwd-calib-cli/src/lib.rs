//! # mwd-calib-cli
//!
//! The `mwd-calib` host tool for MWD directional probes, over the calibration
//! library [`mwd_calib`], one layer per folder:
//!
//! - [`cli`] and [`cmd`]: the command line; one module per subcommand holding its
//!   arguments and the calls it makes.
//! - [`deliver`]: a calibration run's outputs (report, certificate files, record,
//!   blob) in one order for every fit; [`atomic`] writes each output whole,
//!   [`files`] keeps a command's outputs off its inputs and off each other.
//! - [`render`]: every renderer: the fit reports as text, the error plot, the
//!   certificate as HTML and PDF, a probe's trend.
//! - [`survey`], [`filter`]: surveys of raw logs and the probe's filters on the
//!   host; [`calfile`]: coefficient blobs on disk; [`signing`]: key files;
//!   [`records`]: the checks a certificate and blob pass before they are recorded;
//!   [`simulate`]: stand simulation.
//! - [`probe`]: the serial link to a probe (or `mwd-probe-sim`) and what is done
//!   over it.
//!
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
pub mod files;
pub mod filter;
pub mod input;
pub mod probe;
pub mod records;
pub mod render;
pub mod signing;
pub mod simulate;
pub mod survey;
