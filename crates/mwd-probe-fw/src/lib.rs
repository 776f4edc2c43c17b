//! What the two firmware images share: the board ([`board`]), the simulated
//! probe's built-in sensor-error truth, which drifts with temperature, its serial
//! and its oven's temperature at boot ([`truth`]), the probe's configuration and
//! its filter state.
//!
//! - `src/main.rs`, the **serving image** (`mwd-probe-fw`): the probe on the
//!   board's link, reading one ADC conversion per DRDY pulse (a timer stands in
//!   for DRDY in QEMU), its calibration in the store region of flash
//!   ([`board::flash`]), fed watchdog
//!   ([`board::watchdog`]), resets that keep their reason ([`board::reset`]),
//!   asleep between conversions ([`board::sleep`]), no semihosting.
//! - `src/bin/measure.rs`, the **measurement harness** (`measure`, built with the
//!   feature `semihosting`, which only it may use): SysTick ticks of each
//!   pipeline stage, for `measure.sh`, then exits.
//!
//! Neither image has a panic handler here: the serving image's resets the probe
//! (recording why, [`board::reset`]), the harness's prints over semihosting.
//!
//! Features: `semihosting` (the harness only), `application-size` (measure.sh's
//! build without the simulated sensors), `fault-on-ping` (test images only: a
//! `Ping` stalls the loop, panics or faults, by its nonce, for the reset tests).
#![no_std]

pub mod board;

use mwd_core::pipeline::PipelineState;
#[cfg(not(feature = "stm32f4"))]
use mwd_probe::sim::SimError;
use mwd_probe::sim::{SimulatedFrontEnd, TemperatureProfile};
use mwd_probe::{BlobBuffers, DecimatorSource, FirSource, ProbeConfig, ProbeServer, FIR_CAPACITY};
use static_cell::ConstStaticCell;

/// The sensor-error truth the simulated front end senses through (in flash), the
/// probe's serial (`MWD_PROBE_SERIAL` when the image is built; `QEMU-1` by
/// default) and the oven's temperature at boot (`MWD_PROBE_TEMP_C`, 25 °C by
/// default; the host moves it with `SetTemperature`, `mwd-calib probe oven`).
pub mod truth {
    use mwd_core::{
        EarthField, Misalignment, NonOrthogonality, TemperatureRange, ThermalAxis,
        ThermalProbeModel, ThermalTriadModel,
    };
    include!(concat!(env!("OUT_DIR"), "/truth.rs"));
    /// [`TRUTH`] as the probe's temperature-model blob for its counts (made by
    /// build.rs with `mwd_core::blob`, probe id [`SERIAL`]).
    pub const TRUTH_BLOB: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/truth.blob"));
    /// [`TRUTH`] at [`BOOT_TEMPERATURE_C`] as a single-temperature blob (the
    /// harness compares a sample without temperature compensation).
    pub const TRUTH_CONSTANT_BLOB: &[u8] =
        include_bytes!(concat!(env!("OUT_DIR"), "/truth-constant.blob"));
}

/// The firmware's name and version, as `Info` reports it.
pub const FIRMWARE: &str = concat!("mwd-probe-fw ", env!("CARGO_PKG_VERSION"));

/// The probe's FIR, designed at build time by build.rs with mwd-core's designer
/// (the paper's design), so the image carries no designer.
pub mod fir {
    include!(concat!(env!("OUT_DIR"), "/fir.rs"));
}

/// The anti-alias decimator, designed at build time by build.rs with mwd-core's
/// designer, for the ADC's rate.
pub mod decimator {
    include!(concat!(env!("OUT_DIR"), "/decimator.rs"));
}

/// The probe as both images run it on filter state borrowed for `'s`: the
/// paper's FIR behind a decimator sized exactly to its build-time design.
pub type ServerOn<'s> = ProbeServer<
    's,
    FIR_CAPACITY,
    { decimator::DECIMATOR_TAPS },
    { decimator::DECIMATOR_ACCUMULATORS },
>;

/// [`ServerOn`] the `static` filter state.
pub type Server = ServerOn<'static>;

/// The probe's configuration: `mwd-probe`'s defaults, as a simulated probe with
/// the build-time serial and taps.
pub fn config() -> ProbeConfig {
    ProbeConfig::with_fir(
        FIRMWARE,
        true,
        FirSource::Taps {
            sample_rate_hz: fir::SAMPLE_RATE_HZ,
            taps: &fir::FIR_TAPS,
        },
        DecimatorSource::Taps {
            adc_rate_hz: decimator::ADC_RATE_HZ,
            stages: &decimator::DECIMATOR_STAGES,
        },
    )
    .with_serial(truth::SERIAL)
    .with_trusted_key(trusted_key())
}

/// The build-time trusted key (`MWD_PROBE_TRUSTED_KEY`), or none, in flash.
/// build.rs checked it (a curve point, not of small order) and computed its id,
/// so the probe does no curve arithmetic at boot.
static TRUSTED_KEY: Option<mwd_probe::TrustedKey> = match truth::TRUSTED_KEY {
    Some((key, id)) => Some(mwd_probe::TrustedKey::from_checked(key, id)),
    None => None,
};

fn trusted_key() -> Option<&'static mwd_probe::TrustedKey> {
    TRUSTED_KEY.as_ref()
}

/// The front end the serving image samples, one type per board, chosen here:
/// - mps2-an386 (QEMU): the simulated probe ([`SimulatedFrontEnd`]), or in
///   the application-size build `fixed_counts::FixedCounts`
///   (src/fixed_counts.rs);
/// - the STM32F4 probe board: the ADS131M06 driver on SPI1
///   (`board::stm32f4::adc::AdcFrontEnd`);
/// - netduinoplus2 (QEMU): the same `AdcFrontEnd` over the simulated
///   ADS131M06, its inputs driven by the simulated probe's sensors
///   (`board::stm32f4::sim_adc::SimulatedAdc`).
///
/// Each is built by [`probe_front_end`] from the parts the board's `init`
/// brought up (`Board::front_end`: nothing for a simulation, the SPI bus and
/// pins for the ADC).
#[cfg(not(any(
    feature = "stm32f4",
    feature = "netduinoplus2",
    feature = "application-size"
)))]
pub type ProbeFrontEnd = SimulatedFrontEnd;
/// The front end the serving image samples (application-size build).
#[cfg(all(not(feature = "stm32f4-family"), feature = "application-size"))]
pub type ProbeFrontEnd = fixed_counts::FixedCounts;
/// The front end the serving image samples (the STM32F4 probe board).
#[cfg(feature = "stm32f4")]
pub type ProbeFrontEnd = board::stm32f4::adc::BoardAdc;
/// The front end the serving image samples (netduinoplus2: the driver over the
/// simulated ADS131M06).
#[cfg(feature = "netduinoplus2")]
pub type ProbeFrontEnd = board::stm32f4::sim_adc::SimulatedAdc;

#[cfg(all(feature = "stm32f4", feature = "netduinoplus2"))]
compile_error!("features `stm32f4` and `netduinoplus2` are two boards: build one");

/// Why the front end could not be built (the simulated sensors refused).
#[cfg(not(feature = "stm32f4"))]
pub type FrontEndFault = SimError;
/// Why the front end could not be built (never: the ADC's own faults are
/// counted and recovered at each conversion).
#[cfg(feature = "stm32f4")]
pub type FrontEndFault = core::convert::Infallible;

#[cfg(all(not(feature = "stm32f4-family"), feature = "application-size"))]
pub mod fixed_counts;

/// The serving image's front end, built from the board's parts.
#[cfg(not(any(
    feature = "stm32f4",
    feature = "netduinoplus2",
    feature = "application-size"
)))]
pub fn probe_front_end(_parts: board::Simulated) -> Result<ProbeFrontEnd, FrontEndFault> {
    front_end()
}

/// The serving image's front end, built (application-size build).
#[cfg(all(not(feature = "stm32f4-family"), feature = "application-size"))]
pub fn probe_front_end(_parts: board::Simulated) -> Result<ProbeFrontEnd, FrontEndFault> {
    Ok(fixed_counts::FixedCounts::new())
}

/// The serving image's front end, built: the ADS131M06 on the board's SPI1.
#[cfg(feature = "stm32f4")]
pub fn probe_front_end(
    parts: board::stm32f4::adc::AdcParts,
) -> Result<ProbeFrontEnd, FrontEndFault> {
    Ok(board::stm32f4::adc::board_adc(parts))
}

/// The serving image's front end, built: the simulated probe's sensors on the
/// simulated ADS131M06, read by the probe board's driver and front end.
#[cfg(feature = "netduinoplus2")]
pub fn probe_front_end(
    parts: board::stm32f4::sim_adc::SimAdcParts,
) -> Result<ProbeFrontEnd, FrontEndFault> {
    Ok(board::stm32f4::sim_adc::SimulatedAdc::new(
        parts,
        front_end()?,
    ))
}

/// The simulated front end the QEMU boards' images sample: the built-in drifting truth at the
/// oven's temperature, with 0.1 mg and 20 nT of noise per conversion (seed 7),
/// converting at the ADC's rate.
pub fn front_end() -> Result<SimulatedFrontEnd, mwd_probe::sim::SimError> {
    let mid = truth::TRUTH.at(truth::TRUTH.range.mid()).0;
    let mut fe = SimulatedFrontEnd::new(&mid, truth::FIELD, 1e-4, 20.0, 7)?;
    // Quiet (no disturbance): nothing to refuse.
    let _ = fe.set_acquisition(decimator::ADC_RATE_HZ, mwd_probe::sim::Disturbance::none());
    fe.set_thermal_truth(&truth::TRUTH)?;
    // Checked by build.rs: a boot temperature no profile may have fails the build.
    if let Ok(oven) = TemperatureProfile::constant(truth::BOOT_TEMPERATURE_C) {
        fe.set_oven(oven);
    }
    Ok(fe)
}

/// The six channels' filter state (3.1 KB): a zero-initialized static in `.bss`,
/// lent to one `ProbeServer` at a time, so it is never copied through the stack.
static PIPELINE_STATE: ConstStaticCell<PipelineState<f32, FIR_CAPACITY>> =
    ConstStaticCell::new(PipelineState::new());

/// The filter state, once (`None` on a second call).
pub fn pipeline_state() -> Option<&'static mut PipelineState<f32, FIR_CAPACITY>> {
    PIPELINE_STATE.try_take()
}

/// The probe's two blob buffers (1.7 KB), kept like the filter state.
static BLOB_BUFFERS: ConstStaticCell<BlobBuffers> = ConstStaticCell::new(BlobBuffers::new());

/// The blob buffers, once (`None` on a second call).
pub fn blob_buffers() -> Option<&'static mut BlobBuffers> {
    BLOB_BUFFERS.try_take()
}
