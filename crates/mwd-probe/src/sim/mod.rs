//! A simulated probe: six channels of counts synthesized from an orientation, a
//! sensor-error truth and noise (the model `mwd-calib simulate` uses), for the
//! emulator, the QEMU firmware and tests.
//!
//! - [`front_end`]: the [`SimulatedFrontEnd`], a `mwd_hal::FrontEnd` that is also
//!   a [`crate::Positioner`] (its stand moves on `SetOrientation`);
//! - [`noise`]: the seedable Gaussian sensor noise it adds;
//! - [`oven`]: the probe's temperature over time (constant, ramp, logged series).
//! - [`vibration`]: vibration and pump pulsation at the ADC's rate
//!   ([`Disturbance`]: tones and random vibration per triad).

pub mod front_end;
pub mod noise;
pub mod oven;
pub mod vibration;

pub use vibration::{Disturbance, DisturbanceError, RandomBand, Tone, TriadDisturbance};

pub use front_end::{SimError, SimulatedFrontEnd, COUNTS_PER_G, COUNTS_PER_NT};
pub use noise::Noise;
pub use oven::{ProfileError, TemperatureProfile};
