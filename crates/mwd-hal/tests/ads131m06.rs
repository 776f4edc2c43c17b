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
fn status_faults_are_device_errors() {
    for (status, want) in [
        (0x0500 | 0x3F, Error::DeviceReset { status: 0x053F }),
        (0x1100 | 0x3F, Error::InputCrc { status: 0x113F }),
        // STATUS bit 13 REG_MAP, bit 14 F_RESYNC (Table 8-12).
        (0x2100 | 0x3F, Error::RegisterMap { status: 0x213F }),
        (0x4100 | 0x3F, Error::Resynchronized { status: 0x413F }),
        // The reset answer where STATUS was due: the first frame after power-up.
        (0xFF26, Error::DeviceReset { status: 0xFF26 }),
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

// ---- Clock, oversampling and gains ----

use mwd_hal::ads131m06::clock::{AdcSetup, ClockSetting, Gain, Osr, PowerMode, RateError};

/// WREG/RREG of CLOCK (03h), GAIN1 (04h), GAIN2 (05h): `0x6000 | a << 7`,
/// `0xA000 | a << 7`, acknowledged with `0x4000 | a << 7`.
const CLOCK_REG: (u16, u16, u16) = (0x6180, 0xA180, 0x4180);
const GAIN1_REG: (u16, u16, u16) = (0x6200, 0xA200, 0x4200);

/// A register write, its acknowledgement, and a read-back answering `read`.
fn verified_write(
    t: &mut Vec<Transaction<u8>>,
    (w, r, ack): (u16, u16, u16),
    value: u16,
    read: u16,
) {
    t.extend(frame(&[w, value], output_frame(IDLE, [0; 6])));
    t.extend(frame(&[0x0000], output_frame(ack, [0; 6])));
    t.extend(frame(&[r], output_frame(IDLE, [0; 6])));
    t.extend(frame(&[0x0000], output_frame(read, [0; 6])));
}

#[test]
fn a_readback_that_differs_is_its_own_error() {
    // CLOCK reads back with OSR 1024 instead of 4096 (0x0016 written).
    let mut t = Vec::new();
    verified_write(&mut t, CLOCK_REG, 0x0016, 0x000E);
    let mut spi = Mock::new(&t);
    let mut adc = Ads131m06::new(spi.clone());
    let e = adc.configure(&AdcSetup::NOMINAL, 1000.0).unwrap_err();
    assert_eq!(
        e,
        Error::Readback {
            register: 0x03,
            written: 0x0016,
            read: 0x000E
        }
    );
    assert_eq!(e.kind(), ErrorKind::Device);
    assert!(e.to_string().contains("reads back 0x000e"), "{e}");
    spi.done();

    // A gain register that drops a field.
    let mut t = Vec::new();
    verified_write(&mut t, CLOCK_REG, 0x0016, 0x0016);
    verified_write(&mut t, GAIN1_REG, 0x0700, 0x0000);
    let mut spi = Mock::new(&t);
    let mut adc = Ads131m06::new(spi.clone());
    let setup = AdcSetup {
        gains: [Gain::X1, Gain::X1, Gain::X128, Gain::X1, Gain::X1, Gain::X1],
        ..AdcSetup::NOMINAL
    };
    assert_eq!(
        adc.configure(&setup, 1000.0),
        Err(Error::Readback {
            register: 0x04,
            written: 0x0700,
            read: 0x0000
        })
    );
    spi.done();
}

#[test]
fn a_rate_no_osr_gives_is_refused_before_anything_is_sent() {
    let mut spi = Mock::new(&[]);
    let mut adc = Ads131m06::new(spi.clone());
    let e = adc.configure(&AdcSetup::NOMINAL, 1250.0).unwrap_err();
    assert_eq!(
        e,
        Error::Rate(RateError::Unachievable {
            rate_hz: 1250.0,
            clkin_hz: 8_192_000,
            below: Some(Osr::X4096),
            above: Some(Osr::X2048)
        })
    );
    let msg = e.to_string();
    for part in [
        "1250 SPS",
        "on a master clock of 8192000 Hz",
        "the nearest are 1000 and 2000 SPS",
        "achievable: 251.969, 500, 1000, 2000, 4000, 8000, 16000, 32000 SPS",
    ] {
        assert!(msg.contains(part), "{part:?} not in {msg:?}");
    }
    // Beyond either end there is one nearest rate.
    for (rate, below, above) in [
        (100.0, None, Some(Osr::X16256)),
        (64_000.0, Some(Osr::X128), None),
    ] {
        match ClockSetting::for_rate(8_192_000, rate, PowerMode::HighResolution) {
            Err(RateError::Unachievable {
                below: b, above: a, ..
            }) => {
                assert_eq!((b, a), (below, above))
            }
            r => panic!("{rate}: {r:?}"),
        }
    }
    for rate in [f64::NAN, f64::INFINITY, -1000.0, 0.0] {
        assert!(matches!(
            ClockSetting::for_rate(8_192_000, rate, PowerMode::HighResolution),
            Err(RateError::Unachievable { .. })
        ));
    }
    // Within 1e-9 of an OSR's rate is that rate; 1e-6 off is not.
    for (rate, ok) in [
        (1000.0 * (1.0 + 1e-12), true),
        (1000.0 * (1.0 + 1e-6), false),
    ] {
        let r = ClockSetting::for_rate(8_192_000, rate, PowerMode::HighResolution);
        assert_eq!(r.is_ok(), ok, "{rate}: {r:?}");
    }
    // A clock outside the power mode's range (§6.3).
    for (clkin, power) in [
        (9_000_000, PowerMode::HighResolution),
        (8_192_000, PowerMode::LowPower),
        (4_096_000, PowerMode::VeryLowPower),
        (200_000, PowerMode::HighResolution),
    ] {
        let setup = AdcSetup {
            clkin_hz: clkin,
            power,
            ..AdcSetup::NOMINAL
        };
        let e = adc.configure(&setup, 1000.0).unwrap_err();
        assert_eq!(
            e,
            Error::Rate(RateError::ClockOutOfRange {
                clkin_hz: clkin,
                power
            })
        );
        assert_eq!(e.kind(), ErrorKind::Other);
    }
    spi.done();
    // The OSR list itself, as the datasheet numbers it.
    let ratios: Vec<u32> = Osr::ALL.iter().map(|o| o.ratio()).collect();
    assert_eq!(ratios, [128, 256, 512, 1024, 2048, 4096, 8192, 16256]);
}

/// A delay that counts what it was asked to wait.
#[derive(Default)]
struct Waited(u64);
impl embedded_hal::delay::DelayNs for Waited {
    fn delay_ns(&mut self, ns: u32) {
        self.0 += u64::from(ns);
    }
}

/// UNLOCK (a locked device ignores RESET), RESET, and the frame that carries
/// RESET's answer; the first two frames' outputs answer earlier commands and
/// are not checked (garbled here).
fn reset_frames(answer: u16) -> Vec<Transaction<u8>> {
    let mut garbage = output_frame(ALL_READY, [0; 6]);
    garbage[4] ^= 0x10;
    let mut t = Vec::new();
    t.extend(frame(&[0x0655], garbage.clone()));
    t.extend(frame(&[0x0011], garbage));
    t.extend(frame(&[0x0000], output_frame(answer, [0; 6])));
    t
}

#[test]
fn reset_waits_tregacq_and_ignores_the_crc_of_the_frames_before_its_answer() {
    let mut spi = Mock::new(&reset_frames(0xFF26));
    let mut adc = Ads131m06::new(spi.clone());
    let mut waited = Waited::default();
    adc.reset(&mut waited).unwrap();
    // tREGACQ is 5 µs minimum (SBAS949A §6.6).
    assert!(waited.0 >= 5_000, "{}", waited.0);
    spi.done();
}

#[test]
fn a_wrong_reset_answer_or_device_is_an_error() {
    let mut spi = Mock::new(&reset_frames(0xFF24)); // a four-channel part
    let mut adc = Ads131m06::new(spi.clone());
    assert_eq!(
        adc.reset(&mut Waited::default()),
        Err(Error::UnexpectedResponse {
            expected: 0xFF26,
            received: 0xFF24
        })
    );
    spi.done();

    let mut expectations = reset_frames(0xFF26);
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
