//! The simulated ADS131M06 read by the driver gives back, code for code, the
//! codes whose voltages (the inverse of the datasheet's transfer function,
//! V = code · V_REF / (gain · 2^23)) drive its inputs, over a long stream: what
//! the firmware's QEMU build relies on to feed the simulated probe's counts
//! through the driver unchanged.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]
use core::cell::RefCell;
use mwd_hal::ads131m06::clock::AdcSetup;
use mwd_hal::ads131m06::sim::{Ads131m06Sim, SimDelay, SimSpi, SimSyncReset, V_REF};
use mwd_hal::ads131m06::Ads131m06;
use mwd_hal::FrontEnd;

#[test]
fn codes_come_back_through_the_driver_over_a_long_stream() {
    let dev = RefCell::new(Ads131m06Sim::default());
    let mut adc = Ads131m06::new(SimSpi(&dev)).with_sync_reset(SimSyncReset(&dev));
    adc.init(&mut SimDelay(&dev)).unwrap();
    adc.configure(&AdcSetup::NOMINAL, 1000.0).unwrap();
    let p = dev.borrow().period_ns() as u64;
    assert_eq!(p, 1_000_000);
    // Past the settling conversions; then the ticks half a period off them.
    for _ in 0..4 {
        dev.borrow_mut().advance_ns(p);
        if adc.read_sample().is_ok() {
            break;
        }
    }
    let e0 = dev.borrow().drdy_edges();
    while dev.borrow().drdy_edges() == e0 {
        dev.borrow_mut().advance_ns(p / 8);
    }
    let mut tick = dev.borrow().now_ns() + p / 2;
    adc.read_sample().unwrap();
    let lost_at_boot = dev.borrow().overflowed();
    let volts_per_count = V_REF / 8_388_608.0;
    // A 64-bit LCG's top 24 bits: codes over the whole range, full scale included.
    let mut x: u64 = 12345;
    let mut wrong = 0;
    for i in 0..20_000 {
        let mut codes = [0i32; 6];
        for c in codes.iter_mut() {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            *c = ((x >> 40) as i32) - (1 << 23);
        }
        if i == 7 {
            codes = [0x7F_FFFF, -0x80_0000, 0, 1, -1, 0x7F_FFFE];
        }
        dev.borrow_mut()
            .set_inputs(codes.map(|c| f64::from(c) * volts_per_count));
        tick += p;
        let now = dev.borrow().now_ns();
        dev.borrow_mut().advance_ns(tick - now);
        let r = adc.read_sample().unwrap();
        let [a, b, c] = r.accelerometer;
        let [d, e, f] = r.magnetometer;
        if [a, b, c, d, e, f] != codes {
            wrong += 1;
        }
    }
    assert_eq!(wrong, 0, "conversions whose codes did not come back");
    // One conversion per tick, each read: none lost while streaming.
    assert_eq!(dev.borrow().overflowed(), lost_at_boot);
}
