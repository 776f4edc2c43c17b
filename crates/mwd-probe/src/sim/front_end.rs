//! The simulated front end: the ideal gravity and field at the stand's orientation,
//! plus noise, sensed through a sensor-error truth (its correction run backwards),
//! as ADC counts.

use super::noise::Noise;
use super::vibration::{Disturbance, DisturbanceError};
use crate::positioner::Positioner;
use mwd_core::{
    ideal_vectors, EarthField, ModelField, Orientation, ProbeCorrection, ProbeModel, Vec3,
};
use mwd_hal::front_end::{ErrorKind, FrontEnd, FrontEndError, RawSample};

/// Counts per g of the simulated accelerometer channels (±2 g in 24 bits).
pub const COUNTS_PER_G: f64 = 4_194_304.0;
/// Counts per nT of the simulated magnetometer channels (±100 µT in 24 bits).
pub const COUNTS_PER_NT: f64 = 8_388_608.0 / 100_000.0;

/// Why the simulated front end cannot produce a reading.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// The truth is not a usable sensor model (non-finite, full scale ≤ 0, or a
    /// linearization that is not monotonic over ±full scale).
    InvalidTruth {
        /// `"accelerometer"` or `"magnetometer"`.
        triad: &'static str,
        /// The offending parameter.
        field: ModelField,
    },
    /// The truth's linearization cannot be inverted for the vectors at this
    /// orientation: there is no raw reading that it would correct to them.
    NotInvertible {
        /// Where the probe was.
        orientation: Orientation<f64>,
    },
}

impl core::fmt::Display for SimError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SimError::InvalidTruth { triad, field } => {
                write!(f, "the sensor-error truth is unusable: {triad}.{field}")
            }
            SimError::NotInvertible { orientation: o } => write!(
                f,
                "the sensor-error truth cannot produce a reading at inc {:.2}°, azi {:.2}°, hs {:.2}° (its linearization does not invert there)",
                o.inclination, o.azimuth, o.toolface
            ),
        }
    }
}

impl core::error::Error for SimError {}

impl FrontEndError for SimError {
    /// A truth that cannot be sensed is a misconfigured (simulated) device.
    fn kind(&self) -> ErrorKind {
        ErrorKind::Device
    }
}

/// The simulated front end.
#[derive(Debug, Clone)]
pub struct SimulatedFrontEnd {
    /// The sensors' errors, as their ideal correction (sensing runs it backwards).
    truth: ProbeCorrection<f64>,
    /// The field.
    pub field: EarthField<f64>,
    /// Where the probe is.
    pub orientation: Orientation<f64>,
    /// Accelerometer noise per axis, g (1σ).
    pub accel_noise_g: f64,
    /// Magnetometer noise per axis, nT (1σ).
    pub mag_noise_nt: f64,
    /// Counts per raw unit of the accelerometer (raw units: the truth's).
    pub accel_counts_per_unit: f64,
    /// Counts per raw unit of the magnetometer.
    pub mag_counts_per_unit: f64,
    /// Temperature reported, centi-°C.
    pub temperature_centi_c: Option<i16>,
    rng: Noise,
    failures: u32,
    /// Conversions per second (the time between two reads), Hz.
    adc_rate_hz: f64,
    /// Vibration and pulsation, added to the true vectors before they are sensed.
    disturbance: Disturbance,
    /// Conversions made so far: the time of the next is `conversions / adc_rate_hz`.
    conversions: u64,
}

fn to_counts(v: f64) -> i32 {
    let c = libm::round(v);
    // Saturate like an ADC at full scale.
    if c >= 8_388_607.0 {
        8_388_607
    } else if c <= -8_388_608.0 {
        -8_388_608
    } else {
        c as i32
    }
}

impl SimulatedFrontEnd {
    /// A front end for the sensor-error `truth` in `field` with the given noise,
    /// raw units in g and nT, at inclination 0; an error when `truth` is not a
    /// usable model (see [`SimError::InvalidTruth`]).
    pub fn new(
        truth: &ProbeModel<f64>,
        field: EarthField<f64>,
        accel_noise_g: f64,
        mag_noise_nt: f64,
        seed: u64,
    ) -> Result<Self, SimError> {
        for (triad, model) in [
            ("accelerometer", &truth.accelerometer),
            ("magnetometer", &truth.magnetometer),
        ] {
            if let Some(field) = model.invalid_field() {
                return Err(SimError::InvalidTruth { triad, field });
            }
        }
        Ok(Self {
            truth: ProbeCorrection::new(truth),
            field,
            orientation: Orientation {
                inclination: 0.0,
                azimuth: 0.0,
                toolface: 0.0,
            },
            accel_noise_g,
            mag_noise_nt,
            accel_counts_per_unit: COUNTS_PER_G,
            mag_counts_per_unit: COUNTS_PER_NT,
            temperature_centi_c: Some(2500),
            rng: Noise::new(seed),
            failures: 0,
            adc_rate_hz: 20.0,
            disturbance: Disturbance::none(),
            conversions: 0,
        })
    }

    /// Samples at `adc_rate_hz` (one read per conversion; the noise is per
    /// conversion) with `disturbance` on the sensors: an error when a frequency
    /// is not below half that rate, or a size is not a finite number ≥ 0.
    pub fn set_acquisition(
        &mut self,
        adc_rate_hz: f64,
        disturbance: Disturbance,
    ) -> Result<(), DisturbanceError> {
        disturbance.check(adc_rate_hz)?;
        #[cfg(not(feature = "disturbance"))]
        if !disturbance.is_none() {
            return Err(DisturbanceError::NotBuiltIn);
        }
        self.adc_rate_hz = adc_rate_hz;
        self.disturbance = disturbance;
        Ok(())
    }

    /// Conversions per second.
    pub fn adc_rate_hz(&self) -> f64 {
        self.adc_rate_hz
    }

    /// Conversions made so far (including ones that failed).
    pub fn conversions(&self) -> u64 {
        self.conversions
    }

    /// Checks, without noise, that the truth produces a reading at every
    /// orientation of a grid (inclination every 15°, azimuth every 45°, toolface
    /// every 30°): an emulator calls it at start-up to refuse a truth it could
    /// not simulate, rather than fail sample by sample later.
    pub fn check_orientations(&self) -> Result<(), SimError> {
        for i in 0..=12_u8 {
            for a in 0..8_u8 {
                for t in 0..12_u8 {
                    let orientation = Orientation {
                        inclination: 15.0 * f64::from(i),
                        azimuth: 45.0 * f64::from(a),
                        toolface: 30.0 * f64::from(t),
                    };
                    let (g, b) = ideal_vectors(orientation, self.field);
                    if self.truth.sense(g, b).is_none() {
                        return Err(SimError::NotInvertible { orientation });
                    }
                }
            }
        }
        Ok(())
    }

    /// Samples that failed so far ([`SimError::NotInvertible`]), for reporting.
    pub fn failures(&self) -> u32 {
        self.failures
    }

    /// One noisy sample at the current orientation, in the truth's raw units; an
    /// error (and one more [`Self::failures`]) when the truth cannot produce it.
    pub fn sample_raw(&mut self) -> Result<(Vec3<f64>, Vec3<f64>), SimError> {
        #[allow(unused_mut)]
        let (mut g, mut b) = ideal_vectors(self.orientation, self.field);
        #[cfg(feature = "disturbance")]
        if !self.disturbance.is_none() {
            let t = self.conversions as f64 / self.adc_rate_hz;
            let ([ax, ay, az], [mx, my, mz]) = self.disturbance.at(t);
            g = g + Vec3::new(ax, ay, az);
            b = b + Vec3::new(mx, my, mz);
        }
        self.conversions = self.conversions.wrapping_add(1);
        let mut n = |s: f64| s * self.rng.gaussian();
        let gn = g + Vec3::new(
            n(self.accel_noise_g),
            n(self.accel_noise_g),
            n(self.accel_noise_g),
        );
        let bn = b + Vec3::new(
            n(self.mag_noise_nt),
            n(self.mag_noise_nt),
            n(self.mag_noise_nt),
        );
        match self.truth.sense(gn, bn) {
            Some(raw) => Ok(raw),
            None => {
                self.failures = self.failures.saturating_add(1);
                Err(SimError::NotInvertible {
                    orientation: self.orientation,
                })
            }
        }
    }
}

/// A simulated probe sits on a simulated stand that the link can move.
impl Positioner for SimulatedFrontEnd {
    fn set_orientation(&mut self, inc: f32, azi: f32, hs: f32) -> bool {
        self.orientation = Orientation {
            inclination: f64::from(inc),
            azimuth: f64::from(azi),
            toolface: f64::from(hs),
        };
        true
    }
}

impl FrontEnd for SimulatedFrontEnd {
    type Error = SimError;
    fn read_sample(&mut self) -> Result<RawSample, SimError> {
        let (g, b) = self.sample_raw()?;
        let (ka, km) = (self.accel_counts_per_unit, self.mag_counts_per_unit);
        Ok(RawSample {
            accelerometer: [g.x, g.y, g.z].map(|v| to_counts(v * ka)),
            magnetometer: [b.x, b.y, b.z].map(|v| to_counts(v * km)),
            temperature_centi_c: self.temperature_centi_c,
        })
    }
}
