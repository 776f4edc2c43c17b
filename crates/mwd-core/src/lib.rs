//! # mwd-core
//!
//! The signal-processing core of an MWD directional probe, `#![no_std]` and
//! allocation-free, so the same code runs in the probe firmware (`f32`) and in the
//! host tool (`f64`):
//!
//! - [`survey`]: inclination, azimuth, toolfaces, magnitudes and dip from the
//!   gravity and field vectors, in the ISCWSA / Williamson convention (tool frame:
//!   `z` downhole along the tool axis; earth frame north, east, down; degrees).
//! - [`qc`]: checks of a survey against the reference field.
//! - [`forward`]: the ideal readings for an orientation (the truth for simulation).
//! - [`sensor`]: the per-triad error model and its correction, both directions.
//! - [`filter`]: the limit filter and the window-method FIR low-pass.
//! - [`pipeline`]: the per-sample probe pipeline (linearize → limit → FIR → align).
//! - [`thermal`]: the temperature-dependent sensor model (each parameter a
//!   polynomial in normalized temperature over the calibrated range).
//! - `blob` (feature `blob`): the coefficient blob the firmware loads.
//!
//! Features: `blob` (the blob; postcard, serde, heapless), `serde` (derives on the
//! model types), `design` (the f64 FIR designer and window functions). All are on by
//! default for the host; firmware builds with `default-features = false` and
//! `features = ["blob"]`, and gets its FIR taps at build time.
#![no_std]
#![cfg_attr(
    test,
    allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]

#[cfg(feature = "blob")]
pub mod blob;
pub mod crc32;
pub mod filter;
pub mod forward;
pub mod pipeline;
pub mod qc;
mod real;
pub mod sensor;
pub mod survey;
pub mod thermal;
mod vector;

pub use forward::{ideal_vectors, EarthField, Orientation};
pub use qc::{Check, Qc, QcError, QcLimits, QcQuantity, ReferenceField};
pub use real::{angle_difference, atan2_f32, wrap_degrees, Real};
pub use sensor::{
    Axis, AxisPolynomial, Misalignment, ModelField, NonOrthogonality, ProbeCorrection, ProbeModel,
    Sensor, SensorSet, TriadCorrection, TriadModel, Triads,
};
pub use survey::{
    AzimuthReference, GravitySurvey, Measured, SensorSurvey, Survey, SurveyError, Toolface,
    DEFAULT_TOOLFACE_SWITCH_DEG,
};
pub use thermal::{
    Drift, InRange, RangeError, TemperatureRange, ThermalAxis, ThermalFault, ThermalProbeModel,
    ThermalTriadModel,
};
pub use vector::{Mat3, Vec3};
