//! # mwd-hal
//!
//! Hardware abstraction for the directional probe, `#![no_std]`: the sensor front
//! end (six channels of ADC counts) as a small trait in the embedded-hal style, so
//! the firmware pipeline runs unchanged on a real ADC, a simulated one or a test
//! double.
#![no_std]
#![cfg_attr(
    test,
    allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)
)]

pub mod front_end;

pub use front_end::{ErrorKind, FrontEnd, FrontEndError, RawSample};
