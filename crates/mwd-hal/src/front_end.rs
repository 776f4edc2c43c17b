//! The sampled sensor front end: a 3-axis accelerometer and a 3-axis fluxgate read
//! simultaneously through a multi-channel ADC, and the probe's temperature sensor.
//!
//! The temperature is its own reading ([`FrontEnd::read_temperature`]), not a field
//! of every sample: a probe reads it from another channel (an RTD or thermistor on
//! an auxiliary ADC input) and far less often than it converts the sensors.

use mwd_core::{Real, Vec3};

/// One simultaneous reading of all six channels, in ADC counts (sign-extended).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RawSample {
    /// Accelerometer x, y, z.
    pub accelerometer: [i32; 3],
    /// Magnetometer x, y, z.
    pub magnetometer: [i32; 3],
}

impl RawSample {
    /// The accelerometer counts as a vector (the input of `TriadCorrection::correct`).
    pub fn gravity_counts<T: Real>(&self) -> Vec3<T> {
        counts(self.accelerometer)
    }
    /// The magnetometer counts as a vector.
    pub fn field_counts<T: Real>(&self) -> Vec3<T> {
        counts(self.magnetometer)
    }
}

fn counts<T: Real>(c: [i32; 3]) -> Vec3<T> {
    let [x, y, z] = c.map(|v| T::of(f64::from(v)));
    Vec3::new(x, y, z)
}

/// What went wrong reading the front end, in terms a pipeline can act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// No new conversion is ready yet: try again later.
    NotReady,
    /// A frame arrived with a bad checksum: drop the sample.
    Checksum,
    /// The bus transfer itself failed.
    Bus,
    /// The device reports a fault (reset, overrange, misconfiguration).
    Device,
    /// Anything else.
    Other,
}

/// A front-end error that can say what kind it is (the embedded-hal pattern).
pub trait FrontEndError: core::fmt::Debug {
    /// The kind of failure.
    fn kind(&self) -> ErrorKind;
}

impl FrontEndError for core::convert::Infallible {
    fn kind(&self) -> ErrorKind {
        match *self {}
    }
}

/// A sensor front end that delivers six-channel samples and, when it has a
/// temperature sensor, the probe's temperature.
pub trait FrontEnd {
    /// The driver's error type.
    type Error: FrontEndError;
    /// Reads the most recent complete sample.
    fn read_sample(&mut self) -> Result<RawSample, Self::Error>;
    /// Reads the probe's temperature, °C: `Ok(None)` for a front end without a
    /// temperature sensor (the default), an error when the sensor fails. A
    /// temperature-compensated calibration needs it; a reading that is not a
    /// finite number is passed on as it is (the probe flags it, see
    /// `mwd_probe::ProbeServer::set_temperature`).
    fn read_temperature(&mut self) -> Result<Option<f32>, Self::Error> {
        Ok(None)
    }
}

impl<F: FrontEnd + ?Sized> FrontEnd for &mut F {
    type Error = F::Error;
    fn read_sample(&mut self) -> Result<RawSample, Self::Error> {
        F::read_sample(self)
    }
    fn read_temperature(&mut self) -> Result<Option<f32>, Self::Error> {
        F::read_temperature(self)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    #[test]
    fn counts_keep_sign_and_full_24_bit_range() {
        let s = RawSample {
            accelerometer: [-8_388_608, 8_388_607, 0],
            magnetometer: [1, -1, 123_456],
        };
        let g: Vec3<f32> = s.gravity_counts();
        assert_eq!(g, Vec3::new(-8_388_608.0, 8_388_607.0, 0.0));
        let b: Vec3<f64> = s.field_counts();
        assert_eq!(b, Vec3::new(1.0, -1.0, 123_456.0));
    }

    /// A front end without a sensor says so; one with a sensor is read through a
    /// `&mut` as well (the forwarding impl must not fall back to the default).
    #[test]
    fn temperature_is_read_through_the_trait_and_its_references() {
        struct Bare;
        impl FrontEnd for Bare {
            type Error = core::convert::Infallible;
            fn read_sample(&mut self) -> Result<RawSample, Self::Error> {
                Ok(RawSample::default())
            }
        }
        struct Warm(f32);
        impl FrontEnd for Warm {
            type Error = core::convert::Infallible;
            fn read_sample(&mut self) -> Result<RawSample, Self::Error> {
                Ok(RawSample::default())
            }
            fn read_temperature(&mut self) -> Result<Option<f32>, Self::Error> {
                Ok(Some(self.0))
            }
        }
        assert_eq!(Bare.read_temperature(), Ok(None));
        let mut w = Warm(61.5);
        let mut r = &mut w;
        assert_eq!(FrontEnd::read_temperature(&mut r), Ok(Some(61.5)));
    }
}
