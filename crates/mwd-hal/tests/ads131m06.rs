//! The ADS131M06 driver against mocked SPI transactions built from the datasheet's
//! frame layout (24-bit words: response, six channels, CRC-16-CCITT).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use embedded_hal_mock::eh1::spi::{Mock, Transaction};
use mwd_hal::ads131m06::{Ads131m06, Error, FRAME_BYTES};
use mwd_hal::{ErrorKind, FrontEnd, FrontEndError, RawSample};

mod crc16;
use crc16::crc_ccitt;

fn word16(v: u16) -> [u8; 3] {
    let [a, b] = v.to_be_bytes();
    [a, b, 0]
}

fn word24(v: i32) -> [u8; 3] {
    let b = v.to_be_bytes();
    [b[1], b[2], b[3]]
}

/// A device → host frame: response word, six channel words, CRC word.
fn output_frame(response: u16, channels: [i32; 6]) -> Vec<u8> {
    let mut f = Vec::with_capacity(FRAME_BYTES);
    f.extend(word16(response));
    for c in channels {
        f.extend(word24(c));
    }
    let crc = crc_ccitt(&f);
    f.extend(word16(crc));
    f
}

/// A host → device frame: command word (+ data words), their input CRC, zero
/// padding.
fn input_frame(words: &[u16]) -> Vec<u8> {
    let mut f: Vec<u8> = words.iter().flat_map(|w| word16(*w)).collect();
    let crc = crc_ccitt(&f);
    f.extend(word16(crc));
    f.resize(FRAME_BYTES, 0);
    f
}

fn frame(write: &[u16], read: Vec<u8>) -> [Transaction<u8>; 3] {
    [
        Transaction::transaction_start(),
        Transaction::transfer(input_frame(write), read),
        Transaction::transaction_end(),
    ]
}

/// STATUS: 24-bit words, every channel's DRDY (the reset flag cleared).
const ALL_READY: u16 = 0x0100 | 0x003F;
/// STATUS with nothing new.
const IDLE: u16 = 0x0100;

/// The first read drains the device's two-deep buffer.
fn drain() -> Vec<Transaction<u8>> {
    let mut t = Vec::new();
    for _ in 0..2 {
        t.extend(frame(&[0x0000], output_frame(ALL_READY, [9; 6])));
    }
    t
}

/// A delay that counts what it was asked to wait.
#[derive(Default)]
struct Waited(u64);
impl embedded_hal::delay::DelayNs for Waited {
    fn delay_ns(&mut self, ns: u32) {
        self.0 += u64::from(ns);
    }
}

#[test]
fn reads_six_sign_extended_channels() {
    let channels = [-1, 8_388_607, -8_388_608, 12_345, -4_194_304, 0];
    let mut expectations = drain();
    expectations.extend(frame(&[0x0000], output_frame(ALL_READY, channels)));
    let mut spi = Mock::new(&expectations);
    let mut adc = Ads131m06::new(spi.clone());
    let s = adc.read_sample().unwrap();
    assert_eq!(s.accelerometer, [-1, 8_388_607, -8_388_608]);
    assert_eq!(s.magnetometer, [12_345, -4_194_304, 0]);
    spi.done();
}

#[test]
fn a_bad_crc_is_refused() {
    let mut bad = output_frame(ALL_READY, [1, 2, 3, 4, 5, 6]);
    bad[7] ^= 0x01; // one bit of channel 1
    let mut expectations = drain();
    expectations.extend(frame(&[0x0000], bad));
    let mut spi = Mock::new(&expectations);
    let mut adc = Ads131m06::new(spi.clone());
    let e = adc.read_sample().unwrap_err();
    assert!(matches!(e, Error::Crc { .. }), "{e:?}");
    assert_eq!(e.kind(), ErrorKind::Checksum);
    spi.done();
}

/// A pipeline generic over the front end, as the firmware's will be.
fn first_two<F: FrontEnd>(mut fe: F) -> (Result<RawSample, F::Error>, Result<RawSample, F::Error>) {
    (fe.read_sample(), fe.read_sample())
}

/// The real driver, lent by `&mut` to the generic pipeline, on a mocked SPI
/// whose second frame has a bad CRC: the error's kind reaches the pipeline
/// through the `FrontEnd` for `&mut F`.
#[test]
fn a_driver_reports_its_error_kind_through_a_reference() {
    let channels = [1, -2, 3, -4, 5, -6];
    let mut bad = output_frame(ALL_READY, channels);
    bad[4] ^= 0x10; // one bit of channel 0, after the CRC was taken
    let mut expectations = drain();
    expectations.extend(frame(&[0x0000], output_frame(ALL_READY, channels)));
    expectations.extend(frame(&[0x0000], bad));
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

#[test]
fn a_not_ready_status_is_reported() {
    // Channels 4 and 5 have no new data.
    let mut expectations = drain();
    expectations.extend(frame(&[0x0000], output_frame(0x0100 | 0x000F, [0; 6])));
    let mut spi = Mock::new(&expectations);
    let mut adc = Ads131m06::new(spi.clone());
    let e = adc.read_sample().unwrap_err();
    assert_eq!(e, Error::NotReady { status: 0x010F });
    assert_eq!(e.kind(), ErrorKind::NotReady);
    spi.done();
}

#[test]
fn reset_and_identify() {
    let mut expectations = Vec::new();
    // RESET, then a NULL frame whose response acknowledges it (0xFF26).
    expectations.extend(frame(&[0x0011], output_frame(ALL_READY, [0; 6])));
    expectations.extend(frame(&[0x0000], output_frame(0xFF26, [0; 6])));
    // RREG ID (address 0): 0xA000; the value comes back in the next frame.
    expectations.extend(frame(&[0xA000], output_frame(ALL_READY, [0; 6])));
    expectations.extend(frame(&[0x0000], output_frame(0x2601, [0; 6])));
    // WREG MODE = 0x1110 (reset flag cleared, input CRC on), acknowledged.
    expectations.extend(frame(&[0x6100, 0x1110], output_frame(IDLE, [0; 6])));
    expectations.extend(frame(&[0x0000], output_frame(0x4100, [0; 6])));
    let mut spi = Mock::new(&expectations);
    let mut adc = Ads131m06::new(spi.clone());
    let mut delay = Waited::default();
    adc.init(&mut delay).unwrap();
    assert!(delay.0 >= 5_000, "waited {} ns after RESET", delay.0);
    spi.done();
}

#[test]
fn a_wrong_reset_answer_or_device_is_an_error() {
    let mut expectations = Vec::new();
    expectations.extend(frame(&[0x0011], output_frame(ALL_READY, [0; 6])));
    expectations.extend(frame(&[0x0000], output_frame(0xFF24, [0; 6]))); // a 4-channel part
    let mut spi = Mock::new(&expectations);
    let mut adc = Ads131m06::new(spi.clone());
    assert_eq!(
        adc.reset(&mut Waited::default()),
        Err(Error::UnexpectedResponse {
            expected: 0xFF26,
            received: 0xFF24
        })
    );
    spi.done();

    let mut expectations = Vec::new();
    expectations.extend(frame(&[0x0011], output_frame(ALL_READY, [0; 6])));
    expectations.extend(frame(&[0x0000], output_frame(0xFF26, [0; 6])));
    expectations.extend(frame(&[0xA000], output_frame(ALL_READY, [0; 6])));
    expectations.extend(frame(&[0x0000], output_frame(0x2401, [0; 6])));
    let mut spi = Mock::new(&expectations);
    let mut adc = Ads131m06::new(spi.clone());
    assert_eq!(
        adc.init(&mut Waited::default()),
        Err(Error::WrongDevice { id: 0x2401 })
    );
    spi.done();
}

#[test]
fn register_write_is_acknowledged() {
    // WREG GAIN1 (0x04) = 0x1111: command 0x6000 | 4 << 7 = 0x6200 with one data
    // word; the next frame's response must be 0x4000 | 4 << 7 = 0x4200.
    let mut expectations = Vec::new();
    expectations.extend(frame(&[0x6200, 0x1111], output_frame(ALL_READY, [0; 6])));
    expectations.extend(frame(&[0x0000], output_frame(0x4200, [0; 6])));
    // RREG MODE (0x02) = 0xA100.
    expectations.extend(frame(&[0xA100], output_frame(ALL_READY, [0; 6])));
    expectations.extend(frame(&[0x0000], output_frame(0x1110, [0; 6])));
    let mut spi = Mock::new(&expectations);
    let mut adc = Ads131m06::new(spi.clone());
    adc.write_register(0x04, 0x1111).unwrap();
    assert_eq!(adc.read_register(0x02).unwrap(), 0x1110);
    // A MODE write that changes the word length is refused without a frame.
    assert_eq!(
        adc.write_register(0x02, 0x1210),
        Err(Error::FrameFormat { mode: 0x1210 })
    );
    spi.done();
}

#[test]
fn the_reset_frames_own_crc_is_ignored() {
    let mut expectations = Vec::new();
    let mut garbage = output_frame(ALL_READY, [0; 6]);
    garbage[4] ^= 0x10;
    expectations.extend(frame(&[0x0011], garbage));
    expectations.extend(frame(&[0x0000], output_frame(0xFF26, [0; 6])));
    let mut spi = Mock::new(&expectations);
    let mut adc = Ads131m06::new(spi.clone());
    adc.reset(&mut Waited::default()).unwrap();
    spi.done();
}

#[test]
fn status_faults_are_device_errors() {
    for (status, want) in [
        (0x0500 | 0x3F, Error::DeviceReset { status: 0x053F }),
        (0x1100 | 0x3F, Error::InputCrc { status: 0x113F }),
    ] {
        let mut expectations = drain();
        expectations.extend(frame(&[0x0000], output_frame(status, [0; 6])));
        let mut spi = Mock::new(&expectations);
        let mut adc = Ads131m06::new(spi.clone());
        let e = adc.read_sample().unwrap_err();
        assert_eq!(e, want);
        assert_eq!(e.kind(), ErrorKind::Device);
        spi.done();
    }
}

#[test]
fn driver_crc_matches_the_independent_one() {
    for data in [&b"123456789"[..], &[0u8; 21][..], &[0xFF; 21][..]] {
        assert_eq!(mwd_hal::ads131m06::crc16(data), crc_ccitt(data));
    }
    // The CRC-16/CCITT-FALSE catalogue check value.
    assert_eq!(crc_ccitt(b"123456789"), 0x29B1);
}
