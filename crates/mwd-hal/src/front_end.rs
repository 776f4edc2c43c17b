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

/// The largest code a 24-bit ADC gives (`0x7FFFFF`): an input at or beyond its
/// positive full scale.
pub const FULL_SCALE_POSITIVE: i32 = 0x7F_FFFF;
/// The smallest (`0x800000` sign-extended): at or beyond the negative full scale.
pub const FULL_SCALE_NEGATIVE: i32 = -0x80_0000;

impl RawSample {
    /// A channel is at the ADC's full scale: the input was at or beyond it, so
    /// the reading is the range, not the sensor (codes outside the 24-bit range,
    /// from a front end that scales, count too).
    #[inline]
    pub fn is_clipped(&self) -> bool {
        let [a, b, c] = self.accelerometer;
        let [d, e, f] = self.magnetometer;
        let (hi, lo) = (
            a.max(b).max(c).max(d).max(e).max(f),
            a.min(b).min(c).min(d).min(e).min(f),
        );
        hi >= FULL_SCALE_POSITIVE || lo <= FULL_SCALE_NEGATIVE
    }
}

/// Conversions an ADS131M06 holds for a reader that fell behind: its two-deep
/// data buffer. Older ones are overwritten by the time the reader returns.
pub const ADC_BUFFERED_CONVERSIONS: u32 = 2;

/// What a reader does when it has taken `taken` conversions (a wrapping count)
/// and the ADC has signalled `made` (its DRDY pulses, wrapping): the conversions
/// the ADC has overwritten, which are lost (`missed`), and those it still holds,
/// to be read in order (`buffered`, at most `depth`). The first buffered one is
/// numbered `taken + missed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backlog {
    /// Conversions lost: never to be read.
    pub missed: u32,
    /// Conversions to read now, the oldest first.
    pub buffered: u32,
}

impl Backlog {
    /// The backlog of a reader at `taken` when the ADC is at `made`, with a buffer
    /// of `depth` conversions.
    pub fn of(made: u32, taken: u32, depth: u32) -> Self {
        let pending = made.wrapping_sub(taken);
        let buffered = pending.min(depth);
        Self {
            missed: pending - buffered,
            buffered,
        }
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

    /// Either end of the 24-bit range on any channel is clipped; one count inside
    /// it is not.
    #[test]
    fn full_scale_codes_are_clipped() {
        let inside = RawSample {
            accelerometer: [0x7F_FFFE, -0x7F_FFFF, 0],
            magnetometer: [1, -1, 0x7F_FFFE],
        };
        assert!(!inside.is_clipped());
        for ch in 0..6 {
            for code in [0x7F_FFFF, -0x80_0000, 0x100_0000] {
                let mut s = inside;
                if ch < 3 {
                    s.accelerometer[ch] = code;
                } else {
                    s.magnetometer[ch - 3] = code;
                }
                assert!(s.is_clipped(), "channel {ch} at {code:#x}");
            }
        }
    }

    /// A reader on time reads every conversion; one that fell behind by more
    /// than the buffer reads what it holds and loses the rest; the counts wrap.
    #[test]
    fn a_late_reader_loses_all_but_the_buffered_conversions() {
        assert_eq!(
            Backlog::of(5, 5, 2),
            Backlog {
                missed: 0,
                buffered: 0
            }
        );
        assert_eq!(
            Backlog::of(6, 5, 2),
            Backlog {
                missed: 0,
                buffered: 1
            }
        );
        assert_eq!(
            Backlog::of(7, 5, 2),
            Backlog {
                missed: 0,
                buffered: 2
            }
        );
        assert_eq!(
            Backlog::of(105, 5, 2),
            Backlog {
                missed: 98,
                buffered: 2
            }
        );
        assert_eq!(
            Backlog::of(3, u32::MAX - 1, 2),
            Backlog {
                missed: 3,
                buffered: 2
            }
        );
    }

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
