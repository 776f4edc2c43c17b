//! The paper's §2.2 filters, per sensor channel at 20 Hz: a limit filter that drops
//! spikes, then a window-method FIR low-pass; and in front of them the anti-alias
//! decimator that brings each channel from the ADC's rate to 20 Hz
//! ([`DecimatorCoefficients`], [`DecimatorState`], designed by [`DecimatorSpec`]).
//!
//! Following idsp, coefficients and state are separate types: one
//! [`FirCoefficients`] is shared by the six channels, each of which has its own
//! [`FirState`] and [`LimitFilter`].

mod decimate;
#[cfg(feature = "design")]
mod decimate_design;
#[cfg(feature = "design")]
mod design;
mod fir;
mod limit;
#[cfg(feature = "design")]
mod window;

pub use decimate::{DecimatorCoefficients, DecimatorError, DecimatorState, MAX_DECIMATION_STAGES};
#[cfg(feature = "design")]
pub use decimate_design::{
    DecimatorDesignError, DecimatorPlan, DecimatorSpec, MAX_DECIMATION_RATIO,
};
#[cfg(feature = "design")]
pub use design::{
    magnitude_response, BandEdges, DesignError, FirPlan, FirSpec, WindowFamily, MAX_DESIGN_TAPS,
    MAX_KAISER_BETA,
};
pub use fir::{FirCoefficients, FirHistories, FirState, TooManyTaps, HISTORY_CHANNELS};
pub use limit::{LimitConfig, LimitConfigError, LimitFilter, LimitOutcome};
#[cfg(feature = "design")]
pub use window::{kaiser_attenuation, kaiser_beta, Window};
