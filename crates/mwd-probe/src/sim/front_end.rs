//! The simulated front end: the ideal gravity and field at the stand's orientation,
//! plus noise, sensed through a sensor-error truth (its correction run backwards),
//! as ADC counts; and the probe's temperature from its oven's profile. With a
//! drifting truth ([`SimulatedFrontEnd::set_thermal_truth`]) the sensors are those
//! of the truth at that temperature.

use super::noise::Noise;
use super::oven::TemperatureProfile;
use super::vibration::{Disturbance, DisturbanceError};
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
    /// Conversions per second (the time between two reads), Hz.
    adc_rate_hz: f64,
    /// Vibration and pulsation, added to the true vectors before they are sensed.
    disturbance: Disturbance,
    /// Conversions made so far: the time of the next is `conversions / adc_rate_hz`.
    conversions: u64,
    /// The noise-free reading where the probe is, and how it moves with the
    /// true vectors, for as long as orientation and field stay.
    quiet: Option<QuietReading>,
    /// The probe's temperature over time (its oven).
    oven: TemperatureProfile,
    /// Simulated time when the oven's profile started, s.
    oven_start_s: f64,
    /// A truth that drifts with temperature; `truth` is it at `truth_temp_c`.
    thermal_truth: Option<&'static ThermalProbeModel<f64>>,
    truth_temp_c: f64,
}

/// A noise-free reading and its Jacobian (raw units per g or nT) at one
/// orientation and field: without a disturbance, a conversion is this reading
/// plus the Jacobian times the noise. The noise is a 0.1 mg / 20 nT perturbation;
/// what the sensors' nonlinearity makes of it beyond the linear term is about
/// 1e-12 g, far below a count, and sensing it exactly (a Newton solve per axis
/// in software double precision) cost a firmware's simulated probe some 50 000
/// instructions per conversion.
#[derive(Debug, Clone, Copy, PartialEq)]
struct QuietReading {
    orientation: Orientation<f64>,
    field: EarthField<f64>,
    g: Vec3<f64>,
    b: Vec3<f64>,
    /// Columns: the reading's change per unit of each true component.
    dg: [Vec3<f64>; 3],
    db: [Vec3<f64>; 3],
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
            adc_rate_hz: 20.0,
            disturbance: Disturbance::none(),
            conversions: 0,
            quiet: None,
            oven: TemperatureProfile::Constant(DEFAULT_TEMPERATURE_C),
            oven_start_s: 0.0,
            thermal_truth: None,
            truth_temp_c: f64::NAN,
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
        #[cfg(feature = "disturbance")]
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

    /// Conversions made so far (including ones that failed and ones skipped).
    pub fn conversions(&self) -> u64 {
        self.conversions
    }

    /// The ADC's number of the next conversion [`FrontEnd::read_sample`] gives
    /// (its conversions so far, wrapping): what a probe's DRDY count says.
    pub fn next_index(&self) -> u32 {
        self.conversions as u32
    }

    /// A stall of the reader: the ADC makes `n` conversions that nobody reads
    /// (time moves on by `n` conversions, and their noise is drawn, so what
    /// follows is what an unstalled reader would have read there).
    pub fn skip(&mut self, n: u32) {
        for _ in 0..n {
            self.conversions = self.conversions.wrapping_add(1);
            for _ in 0..6 {
                let _ = self.rng.gaussian();
            }
        }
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
        self.oven_start_s = self.time_s();
        self.follow_oven();
    }

    /// The probe's temperature now, °C.
    pub fn temperature_c(&self) -> f64 {
        self.oven.at(self.time_s() - self.oven_start_s)
    }

    /// Simulated time since the front end was made, s: the conversions made so
    /// far at the ADC's rate.
    pub fn time_s(&self) -> f64 {
        self.conversions as f64 / self.adc_rate_hz
    }

    /// Makes `truth` the drifting truth at the oven's temperature, when it moved
    /// by more than [`TRUTH_STEP_C`] (the noise-free reading is then sensed anew).
    fn follow_oven(&mut self) {
        let Some(t) = self.thermal_truth else {
            return;
        };
        let temp = self.temperature_c();
        if (temp - self.truth_temp_c).abs() < TRUTH_STEP_C {
            return;
        }
        let tau = t.range.tau_unclamped(temp);
        self.truth = ProbeCorrection::new(&ProbeModel {
            accelerometer: t.accelerometer.at_tau(tau),
            magnetometer: t.magnetometer.at_tau(tau),
        });
        self.truth_temp_c = temp;
        self.quiet = None;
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

    /// The noise-free reading here and its Jacobian (central differences of
    /// the exact sensing, 1e-3 of each vector's size apart), computed again when
    /// the orientation or the field has changed.
    fn quiet_reading(&mut self) -> Option<QuietReading> {
        if let Some(q) = self.quiet {
            if q.orientation == self.orientation && q.field == self.field {
                return Some(q);
            }
        }
        let (g, b) = ideal_vectors(self.orientation, self.field);
        let (hg, hb) = (1e-3 * self.field.gravity, 1e-3 * self.field.b_total);
        // Step 0 is the reading itself; steps 1…6 move one component of g by ±hg,
        // 7…12 one of b by ±hb (one call site of the sensing: a firmware's flash).
        let mut at = [(Vec3::default(), Vec3::default()); 13];
        for (i, slot) in at.iter_mut().enumerate() {
            let (k, sign) = (
                (i.saturating_sub(1) / 2) % 3,
                if i % 2 == 1 { 1.0 } else { -1.0 },
            );
            let e = |h: f64| match k {
                0 => Vec3::new(h, 0.0, 0.0),
                1 => Vec3::new(0.0, h, 0.0),
                _ => Vec3::new(0.0, 0.0, h),
            };
            let (dg, db) = match i {
                0 => (Vec3::default(), Vec3::default()),
                1..=6 => (e(sign * hg), Vec3::default()),
                _ => (Vec3::default(), e(sign * hb)),
            };
            *slot = self.truth.sense(g + dg, b + db)?;
        }
        let [(g0, b0), rest @ ..] = at;
        let mut dg = [Vec3::default(); 3];
        let mut db = [Vec3::default(); 3];
        for (k, (cg, cb)) in dg.iter_mut().zip(db.iter_mut()).enumerate() {
            let step = |i: usize| rest.get(i - 1).copied().unwrap_or_default();
            let (gp, gm) = (step(2 * k + 1).0, step(2 * k + 2).0);
            let (bp, bm) = (step(2 * k + 7).1, step(2 * k + 8).1);
            *cg = (gp - gm) * (0.5 / hg);
            *cb = (bp - bm) * (0.5 / hb);
        }
        let q = QuietReading {
            orientation: self.orientation,
            field: self.field,
            g: g0,
            b: b0,
            dg,
            db,
        };
        self.quiet = Some(q);
        Some(q)
    }

    /// One noisy sample at the current orientation, in the truth's raw units; an
    /// error (and one more [`Self::failures`]) when the truth cannot produce it.
    /// With a disturbance, the disturbed vectors are sensed exactly (their
    /// tenths of a g meet the sensors' nonlinearity); without one, the noise
    /// enters through the noise-free reading's Jacobian (its nonlinear part is
    /// about 1e-12 g, below a count).
    pub fn sample_raw(&mut self) -> Result<(Vec3<f64>, Vec3<f64>), SimError> {
        let t = self.conversions as f64 / self.adc_rate_hz;
        self.conversions = self.conversions.wrapping_add(1);
        let mut n = |s: f64| s * self.rng.gaussian();
        let (ng, nb) = (
            Vec3::new(
                n(self.accel_noise_g),
                n(self.accel_noise_g),
                n(self.accel_noise_g),
            ),
            Vec3::new(
                n(self.mag_noise_nt),
                n(self.mag_noise_nt),
                n(self.mag_noise_nt),
            ),
        );
        #[cfg(feature = "disturbance")]
        if !self.disturbance.is_none() {
            let (g, b) = ideal_vectors(self.orientation, self.field);
            let ([ax, ay, az], [mx, my, mz]) = self.disturbance.at(t);
            let gd = g + Vec3::new(ax, ay, az) + ng;
            let bd = b + Vec3::new(mx, my, mz) + nb;
            return match self.truth.sense(gd, bd) {
                Some(raw) => Ok(raw),
                None => Err(self.failed()),
            };
        }
        let _ = t;
        let Some(q) = self.quiet_reading() else {
            return Err(self.failed());
        };
        let along = |c: &[Vec3<f64>; 3], v: Vec3<f64>| {
            let [a, b, d] = c;
            *a * v.x + *b * v.y + *d * v.z
        };
        Ok((q.g + along(&q.dg, ng), q.b + along(&q.db, nb)))
    }

    fn failed(&mut self) -> SimError {
        self.failures = self.failures.saturating_add(1);
        SimError::NotInvertible {
            orientation: self.orientation,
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

    /// Goes to `temp_c` and holds it: at once (rate 0), or from the oven's
    /// temperature now at `|rate_c_per_min|` (what a technician means by "to 100 °C
    /// at 2 °C a minute"; "start at T and keep moving" would run the oven off to its
    /// limit). False (nothing changes)
    /// for a temperature or rate no profile may have.
    fn set_temperature(&mut self, temp_c: f32, rate_c_per_min: f32) -> bool {
        // The server took `temp_c` within its f32 bounds; the same bounds in f64
        // are a rounding apart (327.67_f32 is 327.670013 °C), which the clamp
        // removes (without it 327.67 would be answered "unsupported").
        let t = f64::from(temp_c).clamp(super::oven::MIN_C, super::oven::MAX_C);
        let r = f64::from(rate_c_per_min);
        let profile = if r == 0.0 {
            TemperatureProfile::constant(t)
        } else {
            TemperatureProfile::ramp(self.temperature_c(), t, r.abs())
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

/// How far the oven moves before a drifting truth is evaluated again, °C: the
/// thermal truth drifts some 2 mg over 150 °C, so 0.01 °C is 0.1 µg, far below a
/// count, and a ramp re-senses the noise-free reading every few hundred conversions
/// instead of at every one.
pub const TRUTH_STEP_C: f64 = 0.01;

/// The temperature of a front end made by [`SimulatedFrontEnd::new`], °C.
pub const DEFAULT_TEMPERATURE_C: f64 = 25.0;

impl FrontEnd for SimulatedFrontEnd {
    type Error = SimError;
    fn read_sample(&mut self) -> Result<RawSample, SimError> {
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
