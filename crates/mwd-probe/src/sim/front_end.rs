//! A simulated front end: six channels of counts synthesized from an orientation, a
//! sensor-error truth and noise (the model `mwd-calib simulate` uses), for the probe
//! emulator and tests.

use crate::front_end::{FrontEnd, RawSample};
use mwd_core::{ideal_vectors, EarthField, Orientation, ProbeCorrection, Vec3};

/// Counts per g of the simulated accelerometer channels (±2 g in 24 bits).
pub const COUNTS_PER_G: f64 = 4_194_304.0;
/// Counts per nT of the simulated magnetometer channels (±100 µT in 24 bits).
pub const COUNTS_PER_NT: f64 = 8_388_608.0 / 100_000.0;

/// A small, fast, seedable generator (SplitMix64) with Gaussian samples by
/// Box–Muller: enough for sensor noise, and no allocation or `std`.
#[derive(Debug, Clone)]
pub struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn gaussian(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let r = libm::sqrt(-2.0 * libm::log(self.uniform()));
        let (s, c) = libm::sincos(2.0 * core::f64::consts::PI * self.uniform());
        self.spare = Some(r * s);
        r * c
    }
}

/// The simulated front end.
#[derive(Debug, Clone)]
pub struct SimulatedFrontEnd {
    /// The sensors' errors, as their ideal correction (sensing runs it backwards).
    pub truth: ProbeCorrection<f64>,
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
    /// A front end for `truth` in `field` with the given noise, raw units in g and nT.
    pub fn new(
        truth: ProbeCorrection<f64>,
        field: EarthField<f64>,
        accel_noise_g: f64,
        mag_noise_nt: f64,
        seed: u64,
    ) -> Self {
        Self {
            truth,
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
        }
    }

    /// One noisy sample at the current orientation, in the truth's raw units.
    pub fn sample_raw(&mut self) -> (Vec3<f64>, Vec3<f64>) {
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
        self.truth.sense(gn, bn).unwrap_or((gn, bn))
    }
}

/// A simulated probe sits on a simulated stand that the link can move.
impl crate::probe::Positioner for SimulatedFrontEnd {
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
    type Error = core::convert::Infallible;
    fn read_sample(&mut self) -> Result<RawSample, Self::Error> {
        let (g, b) = self.sample_raw();
        let (ka, km) = (self.accel_counts_per_unit, self.mag_counts_per_unit);
        Ok(RawSample {
            accelerometer: [g.x, g.y, g.z].map(|v| to_counts(v * ka)),
            magnetometer: [b.x, b.y, b.z].map(|v| to_counts(v * km)),
            temperature_centi_c: self.temperature_centi_c,
        })
    }
}
