//! # mwd-hal
//!
//! Hardware abstraction for the directional probe, `#![no_std]`, no heap: the ADC
//! and the serial link, nothing of the probe application (that is `mwd-probe`).
//!
//! - [`front_end`]: the sensor front end (six channels of ADC counts) as a small
//!   trait in the embedded-hal style, so the pipeline runs unchanged on a real ADC, a
//!   simulated one or a test double;
//! - [`ads131m06`]: a driver for the TI ADS131M06 six-channel 24-bit ADC over
//!   embedded-hal 1.0 `SpiDevice`;
//! - [`link`]: the probe ↔ host protocol (postcard + CRC-32 + COBS over embedded-io);
//! - [`wire`]: the postcard format's encoder without a panic path, for the probe;
//! - [`cobs`]: COBS framing, including in place.
#![no_std]
#![cfg_attr(
    test,
    allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)
)]

pub mod ads131m06;
pub mod cobs;
pub mod front_end;
pub mod link;
pub mod wire;

pub use front_end::{ErrorKind, FrontEnd, FrontEndError, RawSample};
