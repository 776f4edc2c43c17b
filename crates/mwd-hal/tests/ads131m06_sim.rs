//! The ADS131M06 driver against a simulated device (`sim_adc`): reset timing,
//! the conversion buffer after a pause, STATUS faults and MODE's frame format.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod crc16;
mod sim_adc;

use mwd_hal::ads131m06::{reg, Ads131m06, Error};
use mwd_hal::{ErrorKind, FrontEnd, FrontEndError, RawSample};
use sim_adc::{Clock, SimAdc, SimDelay};

/// Polls until a sample is ready (50 µs between tries).
fn poll(adc: &mut Ads131m06<SimAdc>, clock: &Clock) -> RawSample {
    for _ in 0..100 {
        match adc.read_sample() {
            Ok(s) => return s,
            Err(e) if e.kind() == ErrorKind::NotReady => clock.advance_us(50),
            Err(e) => panic!("{e:?}"),
        }
    }
    panic!("no sample in 5 ms");
}

/// The conversion index the clock has reached (4 kSPS since `t0`).
fn latest(clock: &Clock, t0: u64) -> i32 {
    ((clock.now() - t0) / 250_000) as i32
}

#[test]
fn reset_on_a_fast_bus_succeeds() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim);
    adc.reset(&mut SimDelay(clock.clone())).unwrap();
    assert!(clock.now() >= sim_adc::T_REGACQ_NS);
}

#[test]
fn reset_ignores_the_crc_of_the_reset_frames_own_output() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    sim.corrupt_next_output();
    let mut adc = Ads131m06::new(sim);
    adc.reset(&mut SimDelay(clock.clone())).unwrap();
}

#[test]
fn a_read_after_a_pause_is_not_stale() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    sim.set_register(reg::MODE, 0x0110); // running, reset flag cleared
    let mut adc = Ads131m06::new(sim);
    clock.advance_us(10_000); // 40 conversions, the buffer holds #1 and #2
    let s = poll(&mut adc, &clock);
    let k = s.accelerometer[0];
    assert!(
        k >= latest(&clock, 0) - 1,
        "conversion #{k} read at #{}",
        latest(&clock, 0)
    );
}

#[test]
fn a_brown_out_is_a_device_error() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    sim.set_register(reg::MODE, 0x0110);
    let mut adc = Ads131m06::new(sim.clone());
    poll(&mut adc, &clock);
    sim.brown_out();
    clock.advance_us(1_000);
    let e = adc.read_sample().unwrap_err();
    assert!(matches!(e, Error::DeviceReset { .. }), "{e:?}");
    assert_eq!(e.kind(), ErrorKind::Device);
}

#[test]
fn an_input_crc_error_is_reported() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    sim.set_register(reg::MODE, 0x1110); // input CRC checked
    let mut adc = Ads131m06::new(sim.clone());
    for _ in 0..3 {
        poll(&mut adc, &clock);
        clock.advance_us(250);
    }
    sim.corrupt_next_input();
    let _ = adc.read_sample(); // this frame's command arrives corrupted
    clock.advance_us(250);
    let e = adc.read_sample().unwrap_err();
    assert!(matches!(e, Error::InputCrc { .. }), "{e:?}");
    assert_eq!(e.kind(), ErrorKind::Device);
    // Reported once: the next read is clean.
    clock.advance_us(250);
    poll(&mut adc, &clock);
}

#[test]
fn mode_writes_that_change_the_frame_format_are_refused() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    sim.set_register(reg::MODE, 0x0110);
    let mut adc = Ads131m06::new(sim.clone());
    for mode in [0x0010, 0x0210, 0x0310, 0x0910, 0x0110 & !0x1000] {
        if mode == 0x0110 {
            continue;
        }
        let e = adc.write_register(reg::MODE, mode).unwrap_err();
        assert!(matches!(e, Error::FrameFormat { .. }), "{mode:04x}: {e:?}");
        assert_eq!(sim.register(reg::MODE), 0x0110);
    }
    poll(&mut adc, &clock);
}

#[test]
fn init_then_every_conversion_in_turn() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim.clone());
    adc.init(&mut SimDelay(clock.clone())).unwrap();
    // The reset flag is cleared and the input CRC is on.
    assert_eq!(sim.register(reg::MODE), 0x1110);
    let t0 = clock.now();
    let first = poll(&mut adc, &clock).accelerometer[0];
    assert!(first >= latest(&clock, t0) - 1);
    for k in 1..50 {
        clock.advance_us(250);
        let s = poll(&mut adc, &clock);
        assert_eq!(s.accelerometer[0], first + k);
    }
}

#[test]
fn resync_after_a_pause_drops_the_kept_conversions() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim.clone());
    adc.init(&mut SimDelay(clock.clone())).unwrap();
    let t0 = clock.now();
    poll(&mut adc, &clock);
    clock.advance_us(20_000); // a pause: 80 conversions, two kept
    adc.resync().unwrap();
    let k = poll(&mut adc, &clock).accelerometer[0];
    assert!(
        k >= latest(&clock, t0) - 1,
        "#{k} at #{}",
        latest(&clock, t0)
    );
}

#[test]
fn init_recovers_from_a_brown_out() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim.clone());
    let mut delay = SimDelay(clock.clone());
    adc.init(&mut delay).unwrap();
    poll(&mut adc, &clock);
    sim.brown_out();
    clock.advance_us(500);
    let e = adc.read_sample().unwrap_err();
    assert!(
        matches!(e, Error::DeviceReset { status } if status & 0x0400 != 0),
        "{e:?}"
    );
    // Still reported until the driver re-initializes the device.
    assert!(matches!(adc.read_sample(), Err(Error::DeviceReset { .. })));
    adc.init(&mut delay).unwrap();
    let t0 = clock.now();
    clock.advance_us(3_000);
    let k = poll(&mut adc, &clock).accelerometer[0];
    assert!(k >= latest(&clock, t0) - 1);
}

#[test]
fn a_corrupted_command_in_operation_is_an_input_crc_error() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim.clone());
    adc.init(&mut SimDelay(clock.clone())).unwrap();
    poll(&mut adc, &clock);
    sim.corrupt_next_input();
    clock.advance_us(250);
    let _ = adc.read_sample();
    let e = adc.read_sample().unwrap_err();
    assert!(matches!(e, Error::InputCrc { .. }), "{e:?}");
    assert!(e.to_string().contains("input CRC"), "{e}");
}

#[test]
fn allowed_mode_writes_pass() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim.clone());
    adc.init(&mut SimDelay(clock.clone())).unwrap();
    // DRDY_SEL and the register-map CRC do not change the frame format.
    adc.write_register(reg::MODE, 0x1110 | 0x0004).unwrap();
    assert_eq!(sim.register(reg::MODE), 0x1114);
    let e = adc.write_register(reg::MODE, 0x0110).unwrap_err();
    assert_eq!(e, Error::FrameFormat { mode: 0x0110 });
    assert_eq!(e.kind(), ErrorKind::Device);
    clock.advance_us(250);
    poll(&mut adc, &clock);
}

// ---- Rate changes and filter settling ----

use mwd_hal::ads131m06::clock::AdcSetup;
use sim_adc::UNSETTLED;

/// The rates an 8.192 MHz clock gives and the conversions whose sinc window can
/// reach back before a restart: a sinc3 of decimation N spans 3N − 2 modulator
/// clocks (three periods: 3 conversions when the first comes early in its
/// period); from 2048 on a sinc3 at 1024 (1016) averaged by a sinc1 spans
/// N + 2·1024 − 2 (two conversions).
const RATES: [(f64, u64, usize); 8] = [
    (32_000.0, 31_250, 3),
    (16_000.0, 62_500, 3),
    (8_000.0, 125_000, 3),
    (4_000.0, 250_000, 3),
    (2_000.0, 500_000, 2),
    (1_000.0, 1_000_000, 2),
    (500.0, 2_000_000, 2),
    (8_192_000.0 / 32_512.0, 3_968_750, 2),
];

/// Reads until a conversion is kept, stepping an eighth of `period_ns`.
fn next_kept(adc: &mut Ads131m06<SimAdc>, clock: &Clock, period_ns: u64) -> (RawSample, usize) {
    let mut dropped = 0;
    for _ in 0..200 {
        match adc.read_sample() {
            Ok(s) => return (s, dropped),
            Err(Error::Settling { .. }) => dropped += 1,
            Err(e) if e.kind() == ErrorKind::NotReady => clock.advance_ns(period_ns / 8),
            Err(e) => panic!("{e:?}"),
        }
    }
    panic!("nothing kept in 25 periods");
}

#[test]
fn a_rate_change_restarts_the_filter_and_drops_exactly_its_settling_conversions() {
    for (rate, period_ns, drop) in RATES {
        // phase: the first conversion one modulator clock after the restart (the
        // worst case: exactly `drop` are unsettled) or a full period later.
        for worst in [true, false] {
            let clock = Clock::default();
            let sim = SimAdc::new(clock.clone());
            let mut adc = Ads131m06::new(sim.clone());
            adc.init(&mut SimDelay(clock.clone())).unwrap();
            poll(&mut adc, &clock);
            clock.advance_us(700);
            if worst {
                sim.set_restart_phase(1);
            }
            let s = adc.configure(&AdcSetup::NOMINAL, rate).unwrap();
            assert_eq!(s.data_rate_hz(), rate);
            let (kept, dropped) = next_kept(&mut adc, &clock, period_ns);
            let made = sim.made_since_restart();
            let ch0 = kept.accelerometer[0];
            assert_ne!(ch0, UNSETTLED, "{rate} SPS: an unsettled conversion kept");
            // The conversion kept is the one after the `drop` dropped, and it
            // is settled.
            let (k, settled) = made[drop];
            assert!(settled, "{rate} SPS: #{k} {made:?}");
            assert_eq!(ch0 as u64, k, "{rate} SPS worst {worst}: {made:?}");
            assert_eq!(dropped, drop);
            let unsettled = made.iter().filter(|(_, s)| !s).count();
            if worst {
                // Exactly the unsettled ones dropped, no settled one lost.
                assert_eq!(unsettled, drop, "{rate} SPS: {made:?}");
            } else {
                assert_eq!(unsettled, drop - 1, "{rate} SPS: {made:?}");
            }
            // From then on every conversion in turn, one period apart.
            for n in 1..5 {
                clock.advance_ns(period_ns);
                let s = adc.read_sample().unwrap();
                assert_eq!(s.accelerometer[0], ch0 + n, "{rate} SPS");
                assert_eq!(
                    sim.time_of(k + n as u64) - sim.time_of(k),
                    n as u64 * period_ns
                );
            }
        }
    }
}

#[test]
fn the_old_rates_conversions_are_not_counted_as_the_new_ones() {
    // A pause before the change: the buffer holds two conversions of the old
    // rate; they leave it while the channels are off (in the register frames and
    // the drain), so the count starts with the new rate's first.
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim.clone());
    adc.init(&mut SimDelay(clock.clone())).unwrap();
    poll(&mut adc, &clock);
    clock.advance_us(5_000);
    sim.set_restart_phase(1);
    adc.configure(&AdcSetup::NOMINAL, 1_000.0).unwrap();
    let (kept, dropped) = next_kept(&mut adc, &clock, 1_000_000);
    let made = sim.made_since_restart();
    assert_eq!(dropped, 2);
    assert_eq!(kept.accelerometer[0] as u64, made[2].0, "{made:?}");
}

#[test]
fn a_restart_over_spi_drops_the_settling_conversions_again() {
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim.clone());
    adc.init(&mut SimDelay(clock.clone())).unwrap();
    adc.configure(&AdcSetup::NOMINAL, 8_000.0).unwrap();
    next_kept(&mut adc, &clock, 125_000);
    clock.advance_us(300);
    sim.set_restart_phase(1);
    adc.restart().unwrap();
    let (kept, dropped) = next_kept(&mut adc, &clock, 125_000);
    let made = sim.made_since_restart();
    assert_eq!(dropped, 3);
    assert!(made[..3].iter().all(|(_, s)| !s), "{made:?}");
    assert_eq!(kept.accelerometer[0] as u64, made[3].0);
    assert_eq!(sim.register(reg::CLOCK), 0x3F0A);
}

#[test]
fn without_the_settling_drop_an_unsettled_conversion_would_be_read() {
    // The model's own check: reading the raw frames after a restart (no
    // driver bookkeeping) does show unsettled conversions.
    let clock = Clock::default();
    let sim = SimAdc::new(clock.clone());
    let mut adc = Ads131m06::new(sim.clone());
    adc.init(&mut SimDelay(clock.clone())).unwrap();
    sim.set_restart_phase(1);
    adc.configure(&AdcSetup::NOMINAL, 4_000.0).unwrap();
    clock.advance_us(10);
    let f = adc.read_register(reg::ID); // two frames, the first carries #1
    assert!(f.is_ok());
    clock.advance_us(250);
    let mut spi = adc.release();
    let mut rx = [0u8; 24];
    embedded_hal::spi::SpiDevice::transfer(&mut spi, &mut rx, &[0u8; 24]).unwrap();
    let ch0 = mwd_hal::ads131m06::sign_extend_24([rx[3], rx[4], rx[5]]);
    assert_eq!(ch0, UNSETTLED);
}
