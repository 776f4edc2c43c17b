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
