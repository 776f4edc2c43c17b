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
//! - [`blob`]: the coefficient blob the firmware loads.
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

pub mod blob;
pub mod crc32;
pub mod filter;
pub mod forward;
pub mod pipeline;
pub mod qc;
mod real;
pub mod sensor;
pub mod survey;
mod vector;

pub use forward::{ideal_vectors, EarthField, Orientation};
pub use qc::{Check, Qc, QcLimits, ReferenceField};
pub use real::{angle_difference, wrap_degrees, Real};
pub use sensor::{
    Axis, AxisPolynomial, Misalignment, ModelField, NonOrthogonality, ProbeCorrection, ProbeModel,
    TriadCorrection, TriadModel,
};
pub use survey::{AzimuthReference, Survey, SurveyError, Toolface, DEFAULT_TOOLFACE_SWITCH_DEG};
pub use vector::{Mat3, Vec3};
