//! The ADS131M06 driver against the datasheet-written device model
//! (`mwd_hal::ads131m06::sim`): recovery from a brown-out, a register upset, a
//! bad frame and a dead interface; gaps; the SYNC/RESET thresholds; the transfer
//! function and the rates. Expected codes and register values are written out
//! from the datasheet (SBAS949A), not taken from the driver.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use core::cell::RefCell;
use mwd_hal::ads131m06::clock::{AdcSetup, Gain, PowerMode};
use mwd_hal::ads131m06::sim::{Ads131m06Sim, SimDelay, SimSpi, SimSyncReset};
use mwd_hal::ads131m06::{reg, Ads131m06, Error, Frame};
use mwd_hal::{ErrorKind, FrontEndError};

type Dev = RefCell<Ads131m06Sim>;

/// Gains: channel 0 ×2, 1 ×4, 2 ×1, 3 ×8, 4 ×1, 5 ×16.
const GAINS: [Gain; 6] = [Gain::X2, Gain::X4, Gain::X1, Gain::X8, Gain::X1, Gain::X16];
/// GAIN1 = PGAGAIN3 << 12 | PGAGAIN2 << 8 | PGAGAIN1 << 4 | PGAGAIN0 (Table 8-12):
/// 011b, 000b, 010b, 001b.
const GAIN1: u16 = 0x3021;
/// GAIN2 = PGAGAIN5 << 4 | PGAGAIN4: 100b, 000b.
const GAIN2: u16 = 0x0040;
/// CLOCK at 1000 SPS from 8.192 MHz: channels on, OSR 4096 (101b), HR (10b).
const CLOCK_1000: u16 = 0x3F16;

/// Inputs, volts, and the codes the transfer function gives with [`GAINS`]:
/// round(V·gain / 1.2 · 2^23), saturating at 7FFFFFh / 800000h (python:
/// `[round(v*g/1.2*2**23) for v, g in ...]`).
const INPUTS: [f64; 6] = [0.3, 0.1, -1.5, -0.05, 0.45, 0.1];
const CODES: [i32; 6] = [
    4_194_304, 2_796_203, -8_388_608, -2_796_203, 3_145_728, 8_388_607,
];

fn setup() -> AdcSetup {
    AdcSetup {
        gains: GAINS,
        ..AdcSetup::NOMINAL
    }
}

/// Reads until a conversion is kept, letting an eighth of a millisecond pass
/// between tries; panics on any fault.
fn next(
    adc: &mut Ads131m06<SimSpi<'_>, impl embedded_hal::digital::OutputPin>,
    dev: &Dev,
) -> Frame {
    for _ in 0..400 {
        match adc.read_frame() {
            Ok(f) => return f,
            Err(e) if e.kind() == ErrorKind::NotReady => dev.borrow_mut().advance_ns(125_000),
            Err(e) => panic!("{e:?}"),
        }
    }
    panic!("no conversion in 50 ms");
}

/// A driver initialized and configured at 1000 SPS with [`GAINS`], streaming.
fn streaming(dev: &Dev) -> Ads131m06<SimSpi<'_>> {
    let mut adc = Ads131m06::new(SimSpi(dev));
    adc.init(&mut SimDelay(dev)).unwrap();
    adc.configure(&setup(), 1_000.0).unwrap();
    dev.borrow_mut().set_inputs(INPUTS);
    for _ in 0..5 {
        next(&mut adc, dev);
    }
    adc
}

fn assert_restored(
    adc: &mut Ads131m06<SimSpi<'_>, impl embedded_hal::digital::OutputPin>,
    dev: &Dev,
) {
    assert_eq!(dev.borrow().register(reg::CLOCK), CLOCK_1000);
    assert_eq!(dev.borrow().register(reg::GAIN1), GAIN1);
    assert_eq!(dev.borrow().register(reg::GAIN2), GAIN2);
    assert_eq!(dev.borrow().period_ns(), 1_000_000.0);
    // Read back over SPI as well (the interface is locked: RREG still works).
    assert_eq!(adc.read_register(reg::GAIN1).unwrap(), GAIN1);
    assert_eq!(adc.read_register(reg::CLOCK).unwrap(), CLOCK_1000);
    assert_ne!(dev.borrow().register(reg::STATUS) & 0x8000, 0, "not locked");
    // The rate, counted in DRDY edges over 20 ms.
    let e0 = dev.borrow().drdy_edges();
    dev.borrow_mut().advance_ns(20_000_000);
    assert_eq!(dev.borrow().drdy_edges() - e0, 20);
    adc.resync().unwrap();
    let f = next(adc, dev);
    assert_eq!(f.channels, CODES);
}

#[test]
fn the_model_comes_up_at_the_datasheets_defaults() {
    let s = Ads131m06Sim::default();
    // 4 kSPS at 8.192 MHz (OSR 1024), gain 1: the defaults the driver must undo.
    assert_eq!(s.period_ns(), 250_000.0);
    assert_eq!(s.register(reg::CLOCK), 0x3F0E);
    assert_eq!(s.register(reg::MODE), 0x0510);
    assert_eq!(s.register(reg::GAIN1), 0);
    assert_eq!(s.register(reg::CFG), 0x0600);
    assert_eq!(s.register(reg::STATUS) & 0xFF00, 0x0500);
}

#[test]
fn streaming_codes_follow_the_transfer_function_and_saturate() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    assert_restored(&mut adc, &dev);
    assert_eq!(adc.counters().device_resets, 0);
}

#[test]
fn a_brown_out_mid_stream_is_recovered_with_rate_and_gains_restored() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    dev.borrow_mut().brown_out();
    dev.borrow_mut().advance_ns(1_000_000);
    // The device is back at 4 kSPS and gain 1 until the driver restores it.
    assert_eq!(dev.borrow().period_ns(), 250_000.0);
    let e = adc.poll(&mut SimDelay(&dev)).unwrap_err();
    assert!(matches!(e, Error::DeviceReset { .. }), "{e:?}");
    assert_eq!(adc.counters().device_resets, 1);
    assert_eq!(adc.counters().recoveries, 1);
    assert!(!adc.needs_recovery());
    assert_restored(&mut adc, &dev);
}

#[test]
fn a_reset_seen_later_in_the_stream_is_recovered_by_recover() {
    // Without poll: read_frame reports, recover restores.
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    dev.borrow_mut().brown_out();
    dev.borrow_mut().advance_ns(10_000);
    let mut resets = 0;
    for _ in 0..2 {
        match adc.read_frame() {
            Err(Error::DeviceReset { .. }) => resets += 1,
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(resets, 2, "reported until recovered");
    assert_eq!(adc.counters().device_resets, 1, "counted once");
    adc.recover(&mut SimDelay(&dev)).unwrap();
    assert_restored(&mut adc, &dev);
    assert_eq!(
        adc.recover(&mut SimDelay(&dev)).unwrap_err(),
        Error::NothingToRecover
    );
}

#[test]
fn a_frame_that_fails_its_crc_is_counted_and_the_stream_goes_on() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    dev.borrow_mut().advance_ns(1_000_000);
    dev.borrow_mut().corrupt_next_output();
    let e = adc.read_frame().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Checksum, "{e:?}");
    assert_eq!(adc.counters().crc_errors, 1);
    assert!(!adc.needs_recovery(), "one bad frame is not a dead bus");
    dev.borrow_mut().advance_ns(1_000_000);
    assert_eq!(next(&mut adc, &dev).channels, CODES);
}

#[test]
fn a_register_upset_shows_as_reg_map_and_is_recovered() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    // An upset turns channel 0's gain from 2 to 1: a silent scale error without
    // the register-map CRC.
    dev.borrow_mut().upset_register(reg::GAIN1, GAIN1 & !0x0007);
    dev.borrow_mut().advance_ns(1_000_000);
    let e = adc.poll(&mut SimDelay(&dev)).unwrap_err();
    assert!(
        matches!(e, Error::RegisterMap { status } if status & 0x2000 != 0),
        "{e:?}"
    );
    assert_eq!(adc.counters().register_map_changes, 1);
    assert_eq!(adc.counters().recoveries, 1);
    assert_restored(&mut adc, &dev);
}

#[test]
fn a_corrupted_command_is_an_input_crc_error() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    dev.borrow_mut().corrupt_next_input();
    dev.borrow_mut().advance_ns(1_000_000);
    let _ = adc.read_frame(); // this frame's command arrives corrupted
    dev.borrow_mut().advance_ns(1_000_000);
    let e = adc.read_frame().unwrap_err();
    assert!(matches!(e, Error::InputCrc { .. }), "{e:?}");
    assert_eq!(adc.counters().input_crc_errors, 1);
    dev.borrow_mut().advance_ns(1_000_000);
    assert_eq!(next(&mut adc, &dev).channels, CODES);
}

#[test]
fn a_dead_interface_is_recovered_through_the_sync_reset_pin() {
    let dev = Dev::default();
    let mut adc = Ads131m06::new(SimSpi(&dev)).with_sync_reset(SimSyncReset(&dev));
    adc.init(&mut SimDelay(&dev)).unwrap();
    adc.configure(&setup(), 1_000.0).unwrap();
    dev.borrow_mut().set_inputs(INPUTS);
    next(&mut adc, &dev);
    dev.borrow_mut().fault_interface();
    let mut failed = 0;
    while !adc.needs_recovery() {
        dev.borrow_mut().advance_ns(1_000_000);
        assert!(adc.read_frame().is_err());
        failed += 1;
        assert!(failed <= 3);
    }
    assert_eq!(adc.counters().crc_errors, 3);
    adc.recover(&mut SimDelay(&dev)).unwrap();
    assert_eq!(adc.counters().pin_resets, 1);
    assert_restored(&mut adc, &dev);
}

#[test]
fn without_the_pin_a_dead_interface_stays_dead_and_says_so() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    dev.borrow_mut().fault_interface();
    for _ in 0..3 {
        assert!(adc.read_frame().is_err());
    }
    assert!(adc.needs_recovery());
    assert!(adc.recover(&mut SimDelay(&dev)).is_err());
    assert_eq!(adc.counters().failed_recoveries, 1);
    assert_eq!(adc.counters().pin_resets, 0);
}

#[test]
fn bus_failures_count_towards_the_pin_reset() {
    let dev = Dev::default();
    let mut adc = Ads131m06::new(SimSpi(&dev)).with_sync_reset(SimSyncReset(&dev));
    adc.init(&mut SimDelay(&dev)).unwrap();
    adc.configure(&setup(), 1_000.0).unwrap();
    dev.borrow_mut().set_inputs(INPUTS);
    dev.borrow_mut().fail_transfers(3);
    for _ in 0..3 {
        let e = adc.read_frame().unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Bus);
    }
    assert_eq!(adc.counters().bus_errors, 3);
    assert!(adc.needs_recovery());
    adc.recover(&mut SimDelay(&dev)).unwrap();
    assert_eq!(adc.counters().pin_resets, 1);
    assert_restored(&mut adc, &dev);
}

#[test]
fn a_stall_longer_than_two_conversions_shows_as_a_counted_gap() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    // Read every conversion in turn for 10 ms: no gap.
    let (e0, c0) = (dev.borrow().drdy_edges(), adc.counters().conversions);
    for _ in 0..10 {
        dev.borrow_mut().advance_ns(1_000_000);
        adc.read_frame().unwrap();
    }
    let (e1, c1) = (dev.borrow().drdy_edges(), adc.counters().conversions);
    assert_eq!(e1 - e0, 10);
    assert_eq!(u64::from(c1 - c0), e1 - e0);
    // A 10 ms stall: ten conversions, the buffer keeps two, eight are lost.
    let lost0 = dev.borrow().overflowed();
    dev.borrow_mut().advance_ns(10_000_000);
    adc.resync().unwrap();
    let (e2, c2) = (dev.borrow().drdy_edges(), adc.counters().conversions);
    let missed = (e2 - e1) - u64::from(c2 - c1);
    assert_eq!(e2 - e1, 10);
    assert_eq!(missed, 10 - 2);
    assert_eq!(dev.borrow().overflowed() - lost0, missed);
}

#[test]
fn a_conversion_completing_mid_frame_comes_in_the_next_frame() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    // 1 MHz SCLK: a 24-byte frame takes 192 µs.
    dev.borrow_mut().set_sclk_hz(1_000_000);
    let lost0 = dev.borrow().overflowed();
    let a = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0];
    let b = [0.2, 0.0, 0.0, 0.0, 0.0, 0.0];
    // Align just after a conversion, read it (input a).
    dev.borrow_mut().set_inputs(a);
    let t = dev.borrow().drdy_edges();
    while dev.borrow().drdy_edges() == t {
        dev.borrow_mut().advance_ns(1_000);
    }
    next(&mut adc, &dev);
    // The next conversion (input b) completes 100 µs into the following frame.
    let since = 1_000_000 - 100_000 - 192_000;
    dev.borrow_mut().advance_ns(since);
    dev.borrow_mut().set_inputs(b);
    let edges = dev.borrow().drdy_edges();
    let e = adc.read_frame().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotReady, "{e:?}");
    assert_eq!(dev.borrow().drdy_edges(), edges + 1, "DRDY came mid-frame");
    // Not lost: the next frame carries it (round(0.2·2/1.2·2^23)).
    let f = adc.read_frame().unwrap();
    assert_eq!(f.channels[0], 2_796_203);
    assert_eq!(dev.borrow().overflowed(), lost0);
}

#[test]
fn a_short_sync_pulse_resynchronizes_and_a_long_one_resets() {
    // tw(SYL) 1–2047 CLKIN periods, tw(RSL) ≥ 2048 (§6.6): at 8.192 MHz 2047
    // periods are 249.88 µs, 2048 are 250 µs.
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    {
        let mut d = dev.borrow_mut();
        d.set_sync_reset(false);
        d.advance_ns(249_900);
        d.set_sync_reset(true);
    }
    assert_eq!(dev.borrow().register(reg::GAIN1), GAIN1, "not a reset");
    dev.borrow_mut().advance_ns(1_500_000);
    let e = adc.read_frame().unwrap_err();
    assert!(matches!(e, Error::Resynchronized { .. }), "{e:?}");
    assert_eq!(adc.counters().resyncs, 1);
    // The settling conversions are dropped; the first kept one is settled.
    assert_eq!(next(&mut adc, &dev).channels, CODES);
    {
        let mut d = dev.borrow_mut();
        d.set_sync_reset(false);
        d.advance_ns(250_000);
        d.set_sync_reset(true);
    }
    assert_eq!(dev.borrow().register(reg::GAIN1), 0, "a reset");
    assert_eq!(dev.borrow().register(reg::CLOCK), 0x3F0E);
    dev.borrow_mut().advance_ns(10_000);
    let e = adc.poll(&mut SimDelay(&dev)).unwrap_err();
    assert!(matches!(e, Error::DeviceReset { .. }), "{e:?}");
    assert_restored(&mut adc, &dev);
}

/// CLOCK (03h) as the datasheet lays it out (Table 8-12, CLOCK field
/// descriptions): bits 13–8 CH5_EN…CH0_EN, bits 4–2 OSR[2:0] (000b = 128 …
/// 111b = 16256), bits 1–0 PWR[1:0]; f_DATA = f_CLKIN / (2·OSR).
/// (clkin Hz, power, rate SPS, CLOCK, period ns)
const CLOCK_TABLE: [(u32, PowerMode, f64, u16, f64); 8] = [
    (
        8_192_000,
        PowerMode::HighResolution,
        32_000.0,
        0x3F02,
        31_250.0,
    ),
    (
        8_192_000,
        PowerMode::HighResolution,
        8_000.0,
        0x3F0A,
        125_000.0,
    ),
    (
        8_192_000,
        PowerMode::HighResolution,
        4_000.0,
        0x3F0E,
        250_000.0,
    ),
    (
        8_192_000,
        PowerMode::HighResolution,
        2_000.0,
        0x3F12,
        500_000.0,
    ),
    (
        8_192_000,
        PowerMode::HighResolution,
        1_000.0,
        0x3F16,
        1_000_000.0,
    ),
    (
        8_192_000,
        PowerMode::HighResolution,
        500.0,
        0x3F1A,
        2_000_000.0,
    ),
    (4_096_000, PowerMode::LowPower, 1_000.0, 0x3F11, 1_000_000.0),
    (
        2_048_000,
        PowerMode::VeryLowPower,
        250.0,
        0x3F14,
        4_000_000.0,
    ),
];

#[test]
fn every_rate_sets_the_datasheets_clock_and_keeps_only_settled_conversions() {
    for (clkin, power, rate, clock, period) in CLOCK_TABLE {
        for worst in [true, false] {
            let dev = RefCell::new(Ads131m06Sim::new(clkin));
            dev.borrow_mut().set_inputs(INPUTS);
            let mut adc = Ads131m06::new(SimSpi(&dev));
            adc.init(&mut SimDelay(&dev)).unwrap();
            if worst {
                // The first conversion one modulator clock after the restart:
                // the most conversions whose window reaches back before it.
                dev.borrow_mut().set_restart_phase(1);
            }
            let s = AdcSetup {
                clkin_hz: clkin,
                power,
                gains: GAINS,
            };
            adc.configure(&s, rate).unwrap();
            assert_eq!(dev.borrow().register(reg::CLOCK), clock, "{rate} SPS");
            assert_eq!(dev.borrow().period_ns(), period, "{rate} SPS");
            for k in 0..4 {
                let f = loop {
                    match adc.read_frame() {
                        Ok(f) => break f,
                        Err(e) if e.kind() == ErrorKind::NotReady => {
                            dev.borrow_mut().advance_ns(period as u64 / 8)
                        }
                        Err(e) => panic!("{e:?}"),
                    }
                };
                assert_eq!(f.channels, CODES, "{rate} SPS worst {worst} #{k}");
            }
        }
    }
}

#[test]
fn without_the_settling_drop_an_unsettled_conversion_would_be_read() {
    // The model's own check: right after a restart (phase one modulator clock),
    // the first conversion carries a fraction of the input.
    let dev = Dev::default();
    dev.borrow_mut().set_inputs(INPUTS);
    let mut adc = Ads131m06::new(SimSpi(&dev));
    adc.init(&mut SimDelay(&dev)).unwrap();
    dev.borrow_mut().set_restart_phase(1);
    adc.configure(&setup(), 4_000.0).unwrap();
    dev.borrow_mut().advance_ns(300_000);
    let mut spi = adc.release();
    let mut rx = [0u8; 24];
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &[0u8; 24]).unwrap();
    let ch0 = mwd_hal::ads131m06::sign_extend_24([rx[3], rx[4], rx[5]]);
    assert!(ch0 < CODES[0] / 2, "{ch0}");
}

// ---- The model's own datasheet behaviour, over raw frames ----

mod crc16;

/// A 24-bit-word input frame: `words` MSB-aligned, then (with `crc`) their
/// CRC-16-CCITT, zero padding to 24 bytes.
fn raw_frame(words: &[u16], crc: bool) -> [u8; 24] {
    let mut f = [0u8; 24];
    for (k, w) in words.iter().enumerate() {
        f[3 * k..3 * k + 2].copy_from_slice(&w.to_be_bytes());
    }
    if crc {
        let n = 3 * words.len();
        let c = crc16::crc_ccitt(&f[..n]);
        f[n..n + 2].copy_from_slice(&c.to_be_bytes());
    }
    f
}

/// Sends one frame, returns the 16-bit response word of the frame after it.
fn send(dev: &Dev, words: &[u16], crc: bool) -> u16 {
    let mut spi = SimSpi(dev);
    let mut rx = [0u8; 24];
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(words, crc)).unwrap();
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(&[0], crc)).unwrap();
    u16::from_be_bytes([rx[0], rx[1]])
}

#[test]
fn a_stray_write_is_ignored_while_locked_and_caught_by_reg_map_when_not() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    // WREG GAIN1 (0x6000 | 04h << 7) while the driver holds the lock: ignored,
    // answered as NULL (STATUS, LOCK set).
    let r = send(&dev, &[0x6200, 0x0000], true);
    assert_ne!(r & 0x8000, 0, "{r:04x}");
    assert_eq!(dev.borrow().register(reg::GAIN1), GAIN1);
    // Unlocked (0655h answered 0655h), the same write takes (4200h) and the
    // register-map CRC shows it.
    assert_eq!(send(&dev, &[0x0655], true), 0x0655);
    assert_eq!(send(&dev, &[0x6200, 0x0000], true), 0x4200);
    assert_eq!(dev.borrow().register(reg::GAIN1), 0);
    dev.borrow_mut().advance_ns(1_000_000);
    let e = adc.poll(&mut SimDelay(&dev)).unwrap_err();
    assert!(matches!(e, Error::RegisterMap { .. }), "{e:?}");
    assert_restored(&mut adc, &dev);
}

#[test]
fn wreg_writes_even_when_its_input_crc_fails_and_other_commands_do_not_run() {
    // §8.3.12: "A WREG command always executes even when the CRC check fails";
    // other commands are not executed; CRC_ERR is set and cleared once output.
    let dev = Dev::default();
    assert_eq!(send(&dev, &[0x0000], false), 0xFF26); // power-up response
                                                      // MODE: RX_CRC_EN on, the reset flag cleared (its CRC ignored while off).
    send(&dev, &[0x6100, 0x1110], true);
    assert_eq!(dev.borrow().register(reg::MODE), 0x1110);
    let mut bad = raw_frame(&[0x6200, 0x0001], true);
    bad[6] ^= 0x01; // the CRC word
    let mut spi = SimSpi(&dev);
    let mut rx = [0u8; 24];
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &bad).unwrap();
    assert_eq!(dev.borrow().register(reg::GAIN1), 0x0001, "written anyway");
    // STANDBY with a bad CRC is not executed: the next response is STATUS.
    let mut bad = raw_frame(&[0x0022], true);
    bad[3] ^= 0x80;
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &bad).unwrap();
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(&[0], true)).unwrap();
    let status = u16::from_be_bytes([rx[0], rx[1]]);
    assert_ne!(status & 0x1000, 0, "CRC_ERR {status:04x}");
    assert_eq!(status & 0x0400, 0, "the reset flag was cleared");
    // Reported once.
    let status = send(&dev, &[0x0000], true);
    assert_eq!(status & 0x1000, 0, "{status:04x}");
    // Still converting (STANDBY did not run): conversions arrive.
    let e0 = dev.borrow().drdy_edges();
    dev.borrow_mut().advance_ns(1_000_000);
    assert_eq!(dev.borrow().drdy_edges() - e0, 4);
}

#[test]
fn commands_answer_as_the_datasheet_lists() {
    let dev = Dev::default();
    send(&dev, &[0x0000], false);
    // STANDBY → 0022h, and conversions stop; WAKEUP → 0033h, they resume.
    assert_eq!(send(&dev, &[0x0022], false), 0x0022);
    let e0 = dev.borrow().drdy_edges();
    dev.borrow_mut().advance_ns(2_000_000);
    assert_eq!(dev.borrow().drdy_edges(), e0);
    assert_eq!(send(&dev, &[0x0033], false), 0x0033);
    dev.borrow_mut().advance_ns(2_000_000);
    assert!(dev.borrow().drdy_edges() >= e0 + 7);
    // LOCK → 0555h, STATUS.LOCK set; UNLOCK → 0655h.
    assert_eq!(send(&dev, &[0x0555], false), 0x0555);
    assert_ne!(dev.borrow().register(reg::STATUS) & 0x8000, 0);
    assert_eq!(send(&dev, &[0x0655], false), 0x0655);
    // RREG of one register answers its value: ID 26xxh, CLOCK 3F0Eh.
    assert_eq!(send(&dev, &[0xA000], false) & 0xFF00, 0x2600);
    assert_eq!(send(&dev, &[0xA180], false), 0x3F0E);
    // RREG of three from MODE (0xA000 | 02h << 7 | 2): E102h, then MODE, CLOCK, GAIN1.
    let mut spi = SimSpi(&dev);
    let mut rx = [0u8; 24];
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(&[0xA102], false))
        .unwrap();
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(&[0], false)).unwrap();
    let w = |k: usize| u16::from_be_bytes([rx[3 * k], rx[3 * k + 1]]);
    assert_eq!([w(0), w(1), w(2), w(3)], [0xE102, 0x0510, 0x3F0E, 0x0000]);
    // The output CRC covers the words before it.
    assert_eq!(w(4), crc16::crc_ccitt(&rx[..12]));
    // WREG of two (GAIN1, GAIN2) answers 4201h: two written.
    assert_eq!(send(&dev, &[0x6201, 0x0011, 0x0022], false), 0x4201);
    assert_eq!(dev.borrow().register(reg::GAIN2), 0x0022);
    // RESET → FF26h once tREGACQ (5 µs) has passed; the registers are back at
    // their defaults.
    let mut rx = [0u8; 24];
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(&[0x0011], false))
        .unwrap();
    dev.borrow_mut().advance_ns(5_000);
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(&[0], false)).unwrap();
    assert_eq!(u16::from_be_bytes([rx[0], rx[1]]), 0xFF26);
    assert_eq!(dev.borrow().register(reg::GAIN1), 0);
}

#[test]
fn a_frame_within_tregacq_of_a_reset_reads_all_ones_and_is_ignored() {
    let dev = Dev::default();
    send(&dev, &[0x0000], false);
    let mut spi = SimSpi(&dev);
    let mut rx = [0u8; 24];
    // A slow frame takes its time; make the bus fast so the next one starts
    // within 5 µs.
    dev.borrow_mut().set_sclk_hz(50_000_000);
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(&[0x0011], false))
        .unwrap();
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &raw_frame(&[0x6201, 1, 1], false))
        .unwrap();
    assert_eq!(rx, [0xFF; 24]);
    assert_eq!(dev.borrow().register(reg::GAIN1), 0, "ignored");
}

#[test]
fn init_refuses_a_register_that_does_not_read_back() {
    let dev = Dev::default();
    let mut adc = streaming(&dev);
    // GAIN1 is damaged: after a brown-out it stays at its reset value 0000h.
    dev.borrow_mut().stick_register(reg::GAIN1);
    dev.borrow_mut().brown_out();
    dev.borrow_mut().advance_ns(1_000_000);
    let _ = adc.read_frame();
    let e = adc.recover(&mut SimDelay(&dev)).unwrap_err();
    assert_eq!(
        e,
        Error::Readback {
            register: reg::GAIN1,
            written: GAIN1,
            read: 0
        }
    );
    assert_eq!(e.kind(), ErrorKind::Device);
    assert_eq!(adc.counters().failed_recoveries, 1);
    assert!(adc.needs_recovery(), "still due");
}
