//! The probe's settings in one place: what it reports (firmware name, serial,
//! simulated), how it samples and filters (sampling rate and FIR design, limit
//! filters with and without a calibration), how often a temperature model is
//! re-evaluated (the temperature step) and how it checks its surveys (QC limits).
//!
//! [`ProbeConfig::new`] holds the probe's defaults; the firmware, the emulator and
//! the tests start from it, so those numbers are written down once. A configuration
//! is checked when a [`crate::ProbeServer`] is built from it: a FIR design that does
//! not fit the server's tap capacity, or an unusable limit, is an error, never a
//! silent substitute.

use mwd_core::filter::{
    DecimatorCoefficients, DecimatorError, FirCoefficients, LimitConfig, LimitConfigError,
};
#[cfg(feature = "design")]
use mwd_core::filter::{DecimatorDesignError, DecimatorSpec, DesignError, FirSpec};
use mwd_core::QcLimits;
use mwd_hal::ads131m06::clock::{AdcSetup, ClockSetting, RateError};

/// The probe's FIR tap capacity: the paper's design at the default sampling rate
/// (111 taps at 20 Hz). The filter state is sized by it
/// (`PipelineState<f32, FIR_CAPACITY>`: 3.1 KB), so it is a compile-time constant;
/// a design with fewer taps runs zero-padded, one with more is refused.
pub const FIR_CAPACITY: usize = 111;

/// The probe's default sampling rate, Hz.
pub const DEFAULT_SAMPLE_RATE_HZ: f64 = 20.0;

/// The probe's default ADC data rate, samples per second: an ADS131M06 at
/// OSR 4096 on an 8.192 MHz clock, 50 conversions per 20 Hz sample.
pub const DEFAULT_ADC_RATE_HZ: f64 = 1000.0;

/// The decimator's tap capacity on the host, in polyphase slots (`M·⌈L/M⌉` per
/// stage; every design from 240 to 4000 SPS fits, 2000 SPS needs the most: 200).
/// Firmware sizes its own to its design.
pub const DECIMATOR_TAPS: usize = 200;

/// Partial sums per channel the decimator state holds on the host (1000 SPS
/// needs 20, 4000 SPS 29).
pub const DECIMATOR_ACCUMULATORS: usize = 32;

/// Where the anti-alias decimator's taps come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DecimatorSource {
    /// Designed when a server is built (feature `design`).
    #[cfg(feature = "design")]
    Design(DecimatorSpec),
    /// Designed beforehand (firmware: by its build script, with the same
    /// designer): `(factor, taps)` per stage, ADC side first.
    Taps {
        /// The ADC's data rate the stages take to the pipeline rate, Hz.
        adc_rate_hz: f64,
        /// The stages.
        stages: &'static [(usize, &'static [f32])],
    },
}
/// How far the temperature moves before a temperature model is evaluated again, °C
/// (the default of [`ProbeConfig::temperature_step_c`]). Re-evaluating costs about
/// as much as a whole sample (the plain model, then the correction's rotation
/// matrices); a probe warms or cools by degrees per minute, so at 0.25 °C it happens
/// every few seconds at most, and the model held between steps is off by at most a
/// quarter of a degree's drift (0.002 mg of the thermal truth's 2 mg over 150 °C).
pub const DEFAULT_TEMPERATURE_STEP_C: f32 = 0.25;

/// Longest serial number, bytes (a blob's probe id has the same limit).
pub const SERIAL_CAPACITY: usize = mwd_core::blob::PROBE_ID_CAPACITY;

/// One triad's limit-filter setting (paper §2.2), as configured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LimitSetting {
    /// Every sample passes: for channels in ADC counts, whose scale is unknown.
    Off,
    /// A sample further than `max_step` from the last accepted one is held;
    /// `reacquire_after` consistent rejections in a row are a genuine step.
    On {
        /// Allowed deviation per sample, in the channel's unit (g or nT).
        max_step: f32,
        /// Consistent rejections before a new level is accepted (0: never).
        reacquire_after: u16,
    },
}

impl LimitSetting {
    /// The pipeline's form of this setting; an error for a `max_step` that is not
    /// a positive finite number.
    pub fn build(&self) -> Result<LimitConfig<f32>, LimitConfigError> {
        match *self {
            LimitSetting::Off => Ok(LimitConfig::disabled()),
            LimitSetting::On {
                max_step,
                reacquire_after,
            } => LimitConfig::new(max_step, reacquire_after),
        }
    }
}

/// The limit settings of both triads (they are in different units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriadLimits {
    /// Accelerometer channels.
    pub accelerometer: LimitSetting,
    /// Magnetometer channels.
    pub magnetometer: LimitSetting,
}

impl TriadLimits {
    /// Both settings in the pipeline's form (accelerometer, magnetometer); `which`
    /// names this pair in the error.
    pub fn build(
        &self,
        which: &'static str,
    ) -> Result<(LimitConfig<f32>, LimitConfig<f32>), ConfigError> {
        let one = |s: &LimitSetting, triad| {
            s.build().map_err(|error| ConfigError::Limit {
                which,
                triad,
                error,
            })
        };
        Ok((
            one(&self.accelerometer, "accelerometer")?,
            one(&self.magnetometer, "magnetometer")?,
        ))
    }
}

/// Everything that sets how a probe behaves, so that it is stated once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeConfig {
    /// Firmware name and version, reported by `Info` (its first 32 bytes).
    pub firmware: &'static str,
    /// The probe's own serial number (at most [`SERIAL_CAPACITY`] bytes), set at
    /// build or provisioning time: a blob whose probe id differs is refused unless
    /// it is committed as commissioning. Empty: not provisioned, no check.
    pub serial: &'static str,
    /// The shop's public key the probe is provisioned with (at build or
    /// provisioning time): a keyed probe loads only blobs signed by it. `None`: it
    /// loads unsigned and signed blobs alike, without checking signatures.
    /// Borrowed for good, as `serial` is (firmware: a `static`), so the server
    /// keeps a pointer, not a copy (RAM).
    pub trusted_key: Option<&'static crate::trust::TrustedKey>,
    /// A simulator: it accepts `SetOrientation` and `SetTemperature` (and says so
    /// in `Info`).
    pub simulated: bool,
    /// How far the temperature moves before a temperature model is evaluated
    /// again, °C (finite, ≥ 0; 0 re-evaluates at every new reading).
    pub temperature_step_c: f32,
    /// The FIR low-pass design. Its sampling rate is the probe's (one number, so
    /// the two cannot disagree).
    pub fir: FirSource,
    /// Limit filters once a calibration is loaded (linearized units: g, nT).
    pub calibrated_limits: TriadLimits,
    /// Limit filters without a calibration (the channels are counts).
    pub uncalibrated_limits: TriadLimits,
    /// QC tolerances of the streamed surveys.
    pub qc_limits: QcLimits<f32>,
    /// The anti-alias decimator from the ADC's rate to the pipeline's (every
    /// conversion goes through it, [`crate::ProbeServer::on_conversion`]).
    pub decimator: DecimatorSource,
    /// The ADC's master clock (default the datasheet's 8.192 MHz), power mode and
    /// PGA gains: the ADC rate must be one of its OSRs' (`f_CLKIN / (2·OSR)`,
    /// [`ProbeConfig::adc_clock`]).
    pub adc: AdcSetup,
}

/// Where the probe's FIR taps come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FirSource {
    /// Designed when a server is built (feature `design`: the f64 designer).
    #[cfg(feature = "design")]
    Design(FirSpec),
    /// Designed beforehand (firmware: by its build script, with the same designer),
    /// for this sample rate.
    Taps {
        /// The rate the taps were designed for, Hz.
        sample_rate_hz: f64,
        /// The taps, in order.
        taps: &'static [f32],
    },
}

#[cfg(feature = "design")]
impl Default for ProbeConfig {
    /// The probe's defaults for a real probe named `mwd-probe`.
    fn default() -> Self {
        Self::new("mwd-probe", false)
    }
}

impl ProbeConfig {
    /// The probe's defaults: 20 Hz; the paper's FIR (f0 0.5 Hz, n 0.5, Ct 0.8,
    /// Hamming: 111 taps); limit filters of 0.2 g and 5000 nT per sample,
    /// re-acquiring after 5 consistent samples, once calibrated, and off before;
    /// DESIGN.md's QC tolerances ([`QcLimits::industry`]: 2.5 mg, 300 nT, 0.45°);
    /// a temperature model re-evaluated every [`DEFAULT_TEMPERATURE_STEP_C`]; no
    /// serial (see [`Self::with_serial`]).
    #[cfg(feature = "design")]
    pub fn new(firmware: &'static str, simulated: bool) -> Self {
        Self::with_fir(
            firmware,
            simulated,
            FirSource::Design(FirSpec::paper_example(DEFAULT_SAMPLE_RATE_HZ)),
            DecimatorSource::Design(DecimatorSpec::probe(DEFAULT_ADC_RATE_HZ)),
        )
    }

    /// The probe's defaults with the FIR from `fir` and the decimator from
    /// `decimator`: firmware passes taps designed at build time
    /// ([`FirSource::Taps`], [`DecimatorSource::Taps`]) and needs no designer in
    /// its image.
    pub fn with_fir(
        firmware: &'static str,
        simulated: bool,
        fir: FirSource,
        decimator: DecimatorSource,
    ) -> Self {
        Self {
            firmware,
            serial: "",
            trusted_key: None,
            simulated,
            temperature_step_c: DEFAULT_TEMPERATURE_STEP_C,
            fir,
            decimator,
            calibrated_limits: TriadLimits {
                accelerometer: LimitSetting::On {
                    max_step: 0.2,
                    reacquire_after: 5,
                },
                magnetometer: LimitSetting::On {
                    max_step: 5000.0,
                    reacquire_after: 5,
                },
            },
            uncalibrated_limits: TriadLimits {
                accelerometer: LimitSetting::Off,
                magnetometer: LimitSetting::Off,
            },
            qc_limits: QcLimits::industry(),
            adc: AdcSetup::NOMINAL,
        }
    }

    /// The same configuration for the probe with serial number `serial`.
    pub fn with_serial(mut self, serial: &'static str) -> Self {
        self.serial = serial;
        self
    }

    /// The same configuration for a probe that trusts `key` (see
    /// [`Self::trusted_key`]).
    pub fn with_trusted_key(mut self, key: Option<&'static crate::trust::TrustedKey>) -> Self {
        self.trusted_key = key;
        self
    }

    /// The serial and the temperature step, checked.
    pub fn check_identity(&self) -> Result<(), ConfigError> {
        if self.serial.len() > SERIAL_CAPACITY {
            return Err(ConfigError::Serial {
                len: self.serial.len(),
            });
        }
        let step = self.temperature_step_c;
        if !(step.is_finite() && step >= 0.0) {
            return Err(ConfigError::TemperatureStep(step));
        }
        Ok(())
    }

    /// The same configuration with its pipeline at `hz` (the FIR is designed
    /// for it; the decimator then takes an ADC at the same number of conversions
    /// per sample to `hz`, protecting up to `hz / 2`).
    #[cfg(feature = "design")]
    pub fn with_sample_rate(mut self, hz: f64) -> Self {
        if let FirSource::Design(spec) = self.fir {
            self.fir = FirSource::Design(spec.with_sample_rate(hz));
        }
        if let DecimatorSource::Design(mut spec) = self.decimator {
            spec.adc_rate = hz * libm::round(spec.adc_rate / spec.output_rate);
            spec.output_rate = hz;
            spec.protect_hz = hz / 2.0;
            self.decimator = DecimatorSource::Design(spec);
        }
        self
    }

    /// The same configuration with its ADC at `hz` samples per second (a whole
    /// multiple of the pipeline rate; the pipeline rate itself is a pass-through:
    /// one conversion per sample, as a probe that polls its ADC).
    #[cfg(feature = "design")]
    pub fn with_adc_rate(mut self, hz: f64) -> Self {
        if let DecimatorSource::Design(mut spec) = self.decimator {
            spec.adc_rate = hz;
            self.decimator = DecimatorSource::Design(spec);
        }
        self
    }

    /// The ADC's data rate, samples per second.
    pub fn adc_rate_hz(&self) -> f64 {
        match self.decimator {
            #[cfg(feature = "design")]
            DecimatorSource::Design(spec) => spec.adc_rate,
            DecimatorSource::Taps { adc_rate_hz, .. } => adc_rate_hz,
        }
    }

    /// The ADC's CLOCK setting (its OSR) for the ADC rate on [`ProbeConfig::adc`]'s
    /// clock: an error naming the achievable rates when no OSR gives it exactly.
    pub fn adc_clock(&self) -> Result<ClockSetting, ConfigError> {
        self.adc
            .clock_for(self.adc_rate_hz())
            .map_err(ConfigError::AdcRate)
    }

    /// The decimator for a cascade of tap capacity `D` whose channel states hold
    /// `A` partial sums: an error when it cannot be designed, does not fit, or
    /// does not end at the pipeline's rate, or when the ADC cannot convert at its
    /// rate ([`ProbeConfig::adc_clock`], feature `adc-clock`; not checked for a
    /// pass-through, whose "ADC rate" is the rate a polling probe reads a
    /// free-running ADC at).
    pub fn decimator_coefficients<const D: usize, const A: usize>(
        &self,
    ) -> Result<DecimatorCoefficients<f32, D>, ConfigError> {
        let c: DecimatorCoefficients<f32, D> = match self.decimator {
            #[cfg(feature = "design")]
            DecimatorSource::Design(spec) => {
                let plan = spec.plan().map_err(ConfigError::DecimatorDesign)?;
                if plan.slots() > D {
                    return Err(ConfigError::Decimator(DecimatorError::TooManyTaps {
                        needed: plan.slots(),
                        capacity: D,
                    }));
                }
                plan.coefficients().map_err(ConfigError::DecimatorDesign)?
            }
            DecimatorSource::Taps { stages, .. } => {
                DecimatorCoefficients::new(stages).map_err(ConfigError::Decimator)?
            }
        };
        if c.accumulators() > A {
            return Err(ConfigError::DecimatorState {
                needed: c.accumulators(),
                capacity: A,
            });
        }
        let (adc, rate) = (self.adc_rate_hz(), self.sample_rate_hz());
        let ratio = adc / rate;
        if !(ratio.is_finite() && libm::fabs(ratio - c.factor() as f64) <= 1e-9 * ratio) {
            return Err(ConfigError::DecimatorRate {
                adc_rate_hz: adc,
                factor: c.factor(),
                sample_rate_hz: rate,
            });
        }
        #[cfg(feature = "adc-clock")]
        if c.factor() > 1 {
            self.adc_clock()?;
        }
        Ok(c)
    }

    /// The sampling rate, Hz.
    pub fn sample_rate_hz(&self) -> f64 {
        match self.fir {
            #[cfg(feature = "design")]
            FirSource::Design(spec) => spec.sample_rate(),
            FirSource::Taps { sample_rate_hz, .. } => sample_rate_hz,
        }
    }

    /// How many taps the FIR design has (whatever the capacity).
    pub fn fir_taps(&self) -> Result<usize, ConfigError> {
        match self.fir {
            #[cfg(feature = "design")]
            FirSource::Design(spec) => Ok(spec.plan().map_err(ConfigError::FirDesign)?.taps),
            FirSource::Taps { taps, .. } => Ok(taps.len()),
        }
    }

    /// The FIR coefficients for a filter of capacity `N`: an error when the
    /// design cannot be made or needs more than `N` taps.
    pub fn fir_coefficients<const N: usize>(&self) -> Result<FirCoefficients<f32, N>, ConfigError> {
        let capacity = |e: mwd_core::filter::TooManyTaps| ConfigError::FirCapacity {
            needed: e.taps,
            capacity: e.capacity,
        };
        match self.fir {
            #[cfg(feature = "design")]
            FirSource::Design(spec) => {
                let plan = spec.plan().map_err(ConfigError::FirDesign)?;
                if plan.taps > N {
                    return Err(ConfigError::FirCapacity {
                        needed: plan.taps,
                        capacity: N,
                    });
                }
                let mut taps = [0.0_f32; N];
                let designed = plan.taps_into(&mut taps).map_err(ConfigError::FirDesign)?;
                FirCoefficients::new(designed).map_err(capacity)
            }
            FirSource::Taps { taps, .. } => FirCoefficients::new(taps).map_err(capacity),
        }
    }
}

/// Why a [`ProbeConfig`] cannot run.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The FIR design has more taps than the filter can hold.
    #[error("the FIR design needs {needed} taps, but the probe's FIR capacity is {capacity}")]
    FirCapacity {
        /// Taps the design needs.
        needed: usize,
        /// The capacity `N`.
        capacity: usize,
    },
    /// The FIR cannot be designed at all (its parameters or sampling rate).
    #[error("the FIR cannot be designed: {0}")]
    #[cfg(feature = "design")]
    FirDesign(DesignError),
    /// The decimator cannot be designed (its rates or bands).
    #[error("the anti-alias decimator cannot be designed: {0}")]
    #[cfg(feature = "design")]
    DecimatorDesign(DecimatorDesignError),
    /// The decimator's stages are unusable or do not fit.
    #[error("the anti-alias decimator: {0}")]
    Decimator(DecimatorError),
    /// The decimator needs more partial sums per channel than the state holds.
    #[error("the anti-alias decimator needs {needed} partial sums per channel, but the probe's state holds {capacity}")]
    DecimatorState {
        /// Needed.
        needed: usize,
        /// The capacity `A`.
        capacity: usize,
    },
    /// The decimator does not take the ADC's rate to the pipeline's.
    #[error("the decimator divides the ADC rate {adc_rate_hz} SPS by {factor}, which is not the pipeline rate {sample_rate_hz} Hz")]
    DecimatorRate {
        /// ADC rate, SPS.
        adc_rate_hz: f64,
        /// The cascade's factor.
        factor: usize,
        /// Pipeline rate, Hz.
        sample_rate_hz: f64,
    },
    /// The serial number is longer than a blob's probe id can be.
    #[error("the serial number is {len} bytes, at most {SERIAL_CAPACITY}")]
    Serial {
        /// Its length, bytes.
        len: usize,
    },
    /// The temperature step is not a finite number ≥ 0 °C.
    #[error("the temperature step must be a finite number ≥ 0 °C, got {0}")]
    TemperatureStep(f32),
    /// The ADC cannot convert at the configured rate from its master clock.
    #[error("{0}")]
    AdcRate(RateError),
    /// A limit filter's setting is unusable.
    #[error("{which} {triad} limit: {error}")]
    Limit {
        /// Which pair: `"calibrated"` or `"uncalibrated"`.
        which: &'static str,
        /// `"accelerometer"` or `"magnetometer"`.
        triad: &'static str,
        /// What is wrong with it.
        error: LimitConfigError,
    },
}
