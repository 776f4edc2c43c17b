//! SysTick as a free-running 24-bit down-counter on the core clock: the sample
//! clock of the serve loop and the measurement harness's stopwatch. Under QEMU
//! `-icount shift=S` one instruction is 2^S ns of virtual time, so ticks become
//! instructions: `instructions = ticks · 40 / 2^S` (40 ns per tick at 25 MHz).

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// The mps2-an386 core clock, Hz.
pub const CORE_CLOCK_HZ: u32 = 25_000_000;

/// Starts SysTick counting down from its largest reload, on the core clock.
pub fn start(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00FF_FFFF);
    syst.clear_current();
    syst.enable_counter();
}

/// The counter now.
pub fn now() -> u32 {
    SYST::get_current()
}

/// Elapsed ticks between two readings of the down-counter (less than 2^24).
pub fn elapsed(from: u32, to: u32) -> u32 {
    from.wrapping_sub(to) & 0x00FF_FFFF
}

/// Ticks `f` takes (it must take less than 2^24 ticks, 0.67 s).
pub fn ticks(mut f: impl FnMut()) -> u32 {
    let a = now();
    f();
    elapsed(a, now())
}

/// Core-clock ticks per sample at `rate_hz` (at least 1).
pub fn ticks_per_sample(rate_hz: f64) -> u32 {
    let t = f64::from(CORE_CLOCK_HZ) / rate_hz;
    if t >= 1.0 && t < f64::from(u32::MAX) {
        t as u32
    } else {
        1
    }
}
