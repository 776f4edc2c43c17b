//! # mwd-probe
//!
//! The directional probe's application, `#![no_std]`, no heap, on top of the
//! `mwd-hal` front-end and link abstractions:
//!
//! - [`config`]: [`ProbeConfig`], every setting of the probe in one place (sample
//!   rate and FIR design, limit filters, QC limits, identity) with the probe's
//!   defaults, checked before use;
//! - [`correction`]: a temperature model's correction, built fast enough to
//!   re-evaluate on the probe;
//! - [`server`]: [`ProbeServer`], the probe side of the link protocol: commands,
//!   all-or-nothing calibration swap, the per-sample pipeline streaming raw samples
//!   or surveys with their QC;
//! - [`positioner`]: what moves a simulated probe ([`Positioner`]; [`Fixed`] for a
//!   real one);
//! - [`store`]: the calibration store in flash (a log of CRC-checked records
//!   over any board's `embedded-storage` NOR flash), which a server loads at
//!   boot and writes at every accepted commit;
//! - [`trust`]: the shop key a probe is provisioned with and the Ed25519
//!   verifier (salty) it checks signed calibrations with;
//! - [`sim`]: a simulated front end (orientation + sensor-error truth + noise) for
//!   the emulator, the QEMU firmware and tests.
//!
//! The firmware (`crates/mwd-probe-fw`) and the host emulator (`mwd-probe-sim`) run
//! the same [`ProbeServer`] with the same [`ProbeConfig`] defaults.
#![no_std]
#![cfg_attr(
    test,
    allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)
)]

pub mod blob_buffers;
pub mod config;
pub mod correction;
pub mod positioner;
pub mod server;
pub mod sim;
pub mod store;
pub mod trust;

pub use blob_buffers::{BlobBuffers, BLOB_CAPACITY};
pub use config::{
    ConfigError, DecimatorSource, FirSource, LimitSetting, ProbeConfig, TriadLimits,
    DECIMATOR_ACCUMULATORS, DECIMATOR_TAPS, DEFAULT_ADC_RATE_HZ, FIR_CAPACITY,
};
pub use positioner::{Fixed, Positioner};
pub use server::{centi_to_c, BlockEnd, LoadError, ProbeServer};
pub use trust::TrustedKey;
