//! The sampled sensor front end: a 3-axis accelerometer and a 3-axis fluxgate read
//! simultaneously through a multi-channel ADC.

use mwd_core::{Real, Vec3};

/// One simultaneous reading of all six channels, in ADC counts (sign-extended).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RawSample {
    /// Accelerometer x, y, z.
    pub accelerometer: [i32; 3],
    /// Magnetometer x, y, z.
    pub magnetometer: [i32; 3],
    /// Sensor temperature, centi-degrees Celsius, when the front end measures it.
    pub temperature_centi_c: Option<i16>,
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

/// A sensor front end that delivers six-channel samples.
pub trait FrontEnd {
    /// The driver's error type.
    type Error: FrontEndError;
    /// Reads the most recent complete sample.
    fn read_sample(&mut self) -> Result<RawSample, Self::Error>;
}

impl<F: FrontEnd + ?Sized> FrontEnd for &mut F {
    type Error = F::Error;
    fn read_sample(&mut self) -> Result<RawSample, Self::Error> {
        F::read_sample(self)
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
            temperature_centi_c: None,
        };
        let g: Vec3<f32> = s.gravity_counts();
        assert_eq!(g, Vec3::new(-8_388_608.0, 8_388_607.0, 0.0));
        let b: Vec3<f64> = s.field_counts();
        assert_eq!(b, Vec3::new(1.0, -1.0, 123_456.0));
    }

    /// A pipeline generic over the front end, as the firmware's will be.
    fn first_two<F: FrontEnd>(
        mut fe: F,
    ) -> (Result<RawSample, F::Error>, Result<RawSample, F::Error>) {
        (fe.read_sample(), fe.read_sample())
    }

    /// Bitwise CRC-16-CCITT (poly 0x1021, init 0xFFFF), from the datasheet, not the
    /// driver's `crc` crate.
    fn crc_ccitt(bytes: &[u8]) -> u16 {
        let mut crc = 0xFFFFu16;
        for &b in bytes {
            crc ^= u16::from(b) << 8;
            for _ in 0..8 {
                crc = if crc & 0x8000 != 0 {
                    (crc << 1) ^ 0x1021
                } else {
                    crc << 1
                };
            }
        }
        crc
    }

    /// An ADS131M06 output frame (24-bit words: response, six channels, CRC).
    fn output_frame(channels: [i32; 6], corrupt: bool) -> std::vec::Vec<u8> {
        let mut f = std::vec![0x01, 0x3F, 0]; // every channel's DRDY set
        for c in channels {
            let [_, a, b, d] = c.to_be_bytes();
            f.extend([a, b, d]);
        }
        let [hi, lo] = crc_ccitt(&f).to_be_bytes();
        f.extend([hi, lo, 0]);
        if corrupt {
            f[4] ^= 0x10; // one bit of channel 0, after the CRC was taken
        }
        f
    }

    /// The real driver, lent by `&mut` to the generic pipeline, on a mocked SPI
    /// whose second frame has a bad CRC: the error's kind reaches the pipeline
    /// through the `FrontEnd` for `&mut F`.
    #[test]
    fn a_driver_reports_its_error_kind_through_a_reference() {
        use crate::ads131m06::{Ads131m06, FRAME_BYTES};
        use embedded_hal_mock::eh1::spi::{Mock, Transaction};
        // The NULL command with its input CRC.
        let command = crate::ads131m06::input_frame(0, &[]).to_vec();
        assert_eq!(command.len(), FRAME_BYTES);
        let channels = [1, -2, 3, -4, 5, -6];
        let mut expectations = std::vec::Vec::new();
        // The first read drains the device's two-deep buffer.
        for corrupt in [false, false, false, true] {
            expectations.extend([
                Transaction::transaction_start(),
                Transaction::transfer(command.clone(), output_frame(channels, corrupt)),
                Transaction::transaction_end(),
            ]);
        }
        let mut spi = Mock::new(&expectations);
        let mut adc = Ads131m06::new(spi.clone());
        let (a, b) = first_two(&mut adc);
        let a = a.unwrap();
        assert_eq!(a.accelerometer, [1, -2, 3]);
        assert_eq!(a.magnetometer, [-4, 5, -6]);
        let e = b.unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Checksum, "{e:?}");
        // The driver is still usable by its owner after the loan.
        drop(adc);
        spi.done();
    }
}
