//! The count of the ADC's conversions (DRDY pulses), which the serve loop reads
//! one conversion per count of, in order, as a driver reads each frame after
//! DRDY (it never skips one: a late loop catches up, and the largest backlog is
//! reported).
//!
//! A board with the ADC's DRDY line on an interrupt counts one per edge
//! ([`count_one`]). A board where a timer stands in for DRDY (QEMU's) counts the
//! conversions that the core clock (SysTick) says have completed since the
//! last interrupt ([`count_elapsed`]): an ADC converts on its own clock whether
//! or not the processor looks, and QEMU delivers a timer's interrupts late when
//! its host is busy (625 of 1000 a second on a loaded 2-core machine, measured on
//! mps2-an386), so a late interrupt counts all the conversions made meanwhile.

use core::sync::atomic::{AtomicU32, Ordering};

/// Conversions since start (wrapping).
static PULSES: AtomicU32 = AtomicU32::new(0);
/// Core-clock ticks per conversion.
static PERIOD: AtomicU32 = AtomicU32::new(0);
/// The SysTick reading at the last counted conversion, and the ticks since then
/// that are not yet a whole conversion.
static LAST: AtomicU32 = AtomicU32::new(0);
static SPARE: AtomicU32 = AtomicU32::new(0);

/// Starts counting conversions at `rate_hz` by the core clock (SysTick must be
/// running: [`super::systick::start`]); a board whose DRDY is a real line needs
/// no start. Returns the core-clock ticks per conversion.
pub fn start_elapsed(rate_hz: f64) -> u32 {
    let period = super::systick::ticks_per_sample(rate_hz).max(1);
    PERIOD.store(period, Ordering::Relaxed);
    LAST.store(super::systick::now(), Ordering::Relaxed);
    period
}

/// Counts the conversions completed since the last call (from the stand-in
/// timer's interrupt only: the one writer of its state; it does not nest).
pub fn count_elapsed() {
    let now = super::systick::now();
    let ticks =
        super::systick::elapsed(LAST.load(Ordering::Relaxed), now) + SPARE.load(Ordering::Relaxed);
    let period = PERIOD.load(Ordering::Relaxed).max(1);
    LAST.store(now, Ordering::Relaxed);
    SPARE.store(ticks % period, Ordering::Relaxed);
    PULSES.fetch_add(ticks / period, Ordering::Release);
}

/// Counts one conversion (a DRDY edge).
pub fn count_one() {
    PULSES.fetch_add(1, Ordering::Release);
}

/// DRDY pulses so far (wrapping).
pub fn pulses() -> u32 {
    PULSES.load(Ordering::Acquire)
}
