//! The simulated front end: the ideal gravity and field at the stand's orientation,
//! plus noise, sensed through a sensor-error truth (its correction run backwards),
//! as ADC counts; and the probe's temperature from its oven's profile. With a
//! drifting truth ([`SimulatedFrontEnd::set_thermal_truth`]) the sensors are those
//! of the truth at that temperature.

use super::noise::Noise;
use super::oven::TemperatureProfile;
use crate::positioner::Positioner;
use mwd_core::{
    ideal_vectors, EarthField, ModelField, Orientation, ProbeCorrection, ProbeModel,
    ThermalProbeModel, Vec3,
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
    rng: Noise,
    failures: u32,
    /// The probe's temperature over time (its oven).
    oven: TemperatureProfile,
    /// Simulated time when the oven's profile started, s.
    oven_start_s: f64,
    /// Simulated time, s: advanced by `sample_period_s` at every sample read.
    time_s: f64,
    sample_period_s: f64,
    /// A truth that drifts with temperature; `truth` is it at `truth_temp_c`.
    thermal_truth: Option<&'static ThermalProbeModel<f64>>,
    truth_temp_c: f64,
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
            rng: Noise::new(seed),
            failures: 0,
            oven: TemperatureProfile::Constant(DEFAULT_TEMPERATURE_C),
            oven_start_s: 0.0,
            time_s: 0.0,
            sample_period_s: 1.0 / 20.0,
            thermal_truth: None,
            truth_temp_c: f64::NAN,
        })
    }

    /// Senses through `truth`, which drifts with temperature (evaluated, like
    /// `mwd-calib simulate --temps`, without clamping: a physical sensor does not
    /// stop drifting at the ends of a calibrated range), at the oven's temperature;
    /// an error when the truth is unusable somewhere in its range.
    pub fn set_thermal_truth(
        &mut self,
        truth: &'static ThermalProbeModel<f64>,
    ) -> Result<(), SimError> {
        if let Some(f) = truth.invalid_field() {
            return Err(SimError::InvalidTruth {
                triad: match f.sensor {
                    mwd_core::Sensor::Accelerometer => "accelerometer",
                    mwd_core::Sensor::Magnetometer => "magnetometer",
                },
                field: f.field,
            });
        }
        self.thermal_truth = Some(truth);
        self.truth_temp_c = f64::NAN;
        self.follow_oven();
        Ok(())
    }

    /// The oven follows `profile` from now on.
    pub fn set_oven(&mut self, profile: TemperatureProfile) {
        self.oven = profile;
        self.oven_start_s = self.time_s;
        self.follow_oven();
    }

    /// Samples are `1 / hz` apart in simulated time (the oven's clock); 20 Hz
    /// unless set. Ignored unless `hz` is a finite number > 0.
    pub fn set_sample_rate(&mut self, hz: f64) {
        if hz.is_finite() && hz > 0.0 {
            self.sample_period_s = 1.0 / hz;
        }
    }

    /// The probe's temperature now, °C.
    pub fn temperature_c(&self) -> f64 {
        self.oven.at(self.time_s - self.oven_start_s)
    }

    /// Simulated time since the front end was made, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Makes `truth` the drifting truth at the oven's temperature, when it moved.
    fn follow_oven(&mut self) {
        let Some(t) = self.thermal_truth else {
            return;
        };
        let temp = self.temperature_c();
        if temp == self.truth_temp_c {
            return;
        }
        let tau = t.range.tau_unclamped(temp);
        self.truth = ProbeCorrection::new(&ProbeModel {
            accelerometer: t.accelerometer.at_tau(tau),
            magnetometer: t.magnetometer.at_tau(tau),
        });
        self.truth_temp_c = temp;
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
        let (g, b) = ideal_vectors(self.orientation, self.field);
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

/// A simulated probe sits on a simulated stand that the link can move, in an oven
/// the link can set.
impl Positioner for SimulatedFrontEnd {
    fn set_orientation(&mut self, inc: f32, azi: f32, hs: f32) -> bool {
        self.orientation = Orientation {
            inclination: f64::from(inc),
            azimuth: f64::from(azi),
            toolface: f64::from(hs),
        };
        true
    }

    /// Holds `temp_c` (rate 0) or moves from it at `rate_c_per_min` towards the
    /// hottest or coldest temperature a profile may have; false (nothing changes)
    /// for a temperature or rate no profile may have.
    fn set_temperature(&mut self, temp_c: f32, rate_c_per_min: f32) -> bool {
        let (t, r) = (f64::from(temp_c), f64::from(rate_c_per_min));
        let profile = if r == 0.0 {
            TemperatureProfile::constant(t)
        } else {
            let to = if r > 0.0 {
                super::oven::MAX_C
            } else {
                super::oven::MIN_C
            };
            TemperatureProfile::ramp(t, to, r.abs())
        };
        match profile {
            Ok(p) => {
                self.set_oven(p);
                true
            }
            Err(_) => false,
        }
    }
}

/// The temperature of a front end made by [`SimulatedFrontEnd::new`], °C.
pub const DEFAULT_TEMPERATURE_C: f64 = 25.0;

impl FrontEnd for SimulatedFrontEnd {
    type Error = SimError;
    fn read_sample(&mut self) -> Result<RawSample, SimError> {
        self.time_s += self.sample_period_s;
        self.follow_oven();
        let (g, b) = self.sample_raw()?;
        let (ka, km) = (self.accel_counts_per_unit, self.mag_counts_per_unit);
        Ok(RawSample {
            accelerometer: [g.x, g.y, g.z].map(|v| to_counts(v * ka)),
            magnetometer: [b.x, b.y, b.z].map(|v| to_counts(v * km)),
        })
    }

    /// The oven's temperature (the simulated sensor reads it without error).
    fn read_temperature(&mut self) -> Result<Option<f32>, SimError> {
        Ok(Some(self.temperature_c() as f32))
    }
}
