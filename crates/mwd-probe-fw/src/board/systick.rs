//! SysTick as a free-running 24-bit down-counter on the core clock: the sample
//! clock of the serve loop and the measurement harness's stopwatch. Under QEMU
//! `-icount shift=S` one instruction is 2^S ns of virtual time, so ticks become
//! instructions: `instructions = ticks · 40 / 2^S` (40 ns per tick at 25 MHz).

use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// The board's core clock, Hz (SysTick counts it).
pub use super::CORE_CLOCK_HZ;

/// The reload in force: the largest (a free-running 24-bit counter) unless a
/// board makes SysTick its DRDY stand-in ([`set_period`]).
static RELOAD: AtomicU32 = AtomicU32::new(0x00FF_FFFF);

/// Starts SysTick counting down from its largest reload, on the core clock.
pub fn start(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD.load(Ordering::Relaxed));
    syst.clear_current();
    syst.enable_counter();
}

/// The counter now.
pub fn now() -> u32 {
    SYST::get_current()
}

/// Makes SysTick wrap every `ticks` core-clock ticks (1 to 2^24) and interrupt
/// at each wrap: a board whose only working periodic timer is SysTick
/// (netduinoplus2 in QEMU 7.2) uses it as its DRDY stand-in. Elapsed times are
/// then those within one period ([`elapsed`]).
pub fn set_period(ticks: u32) {
    let reload = ticks.clamp(1, 1 << 24) - 1;
    RELOAD.store(reload, Ordering::Relaxed);
    // SAFETY: SysTick's registers; this firmware's only other user is
    // `start`, which ran before, and the readers of the current value.
    unsafe {
        let syst = &*SYST::PTR;
        syst.rvr.write(reload);
        syst.cvr.write(0);
        syst.csr.modify(|c| c | 0b10);
    }
}

/// Elapsed ticks between two readings of the down-counter (less than one
/// period: 2^24 ticks when free-running).
pub fn elapsed(from: u32, to: u32) -> u32 {
    if to <= from {
        from - to
    } else {
        from.wrapping_add(RELOAD.load(Ordering::Relaxed).wrapping_add(1))
            .wrapping_sub(to)
    }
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
