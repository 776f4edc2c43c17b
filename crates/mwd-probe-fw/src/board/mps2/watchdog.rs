//! The CMSDK APB watchdog of mps2-an386 (0x4000_8000, clocked at the 25 MHz
//! core clock), which QEMU models: the serve loop feeds it, so a loop that
//! stalls resets the probe.
//!
//! The counter counts down from LOAD; at zero it raises its interrupt, which the
//! board wires to the NMI, and reloads; at zero again with the interrupt still
//! raised and RESEN set it requests a system reset. The NMI handler
//! ([`crate::board::reset`]) records the watchdog as the reset's reason and waits for that
//! reset, so a stall (however deep, even with interrupts masked) ends in a
//! reset after two timeouts.
//!
//! Registers: LOAD +0x0, CONTROL +0x8 (bit 0 INTEN, bit 1 RESEN), INTCLR +0xC
//! (a write clears the interrupt and reloads the counter), LOCK +0xC00 (writes
//! are ignored until 0x1ACCE551 is written there).

use core::ptr::write_volatile;

const WATCHDOG: usize = 0x4000_8000;
const LOAD: usize = 0x0;
const CONTROL: usize = 0x8;
const INTCLR: usize = 0xC;
const LOCK: usize = 0xC00;
const UNLOCK: u32 = 0x1ACC_E551;
const INTEN: u32 = 1 << 0;
const RESEN: u32 = 1 << 1;

/// Time to the NMI, ms: well over the longest pass of the serve loop (a
/// calibration verified, 3.8 M instructions by measure.sh, 0.15 s at 25 MHz, and
/// committed to this RAM-backed flash; a real STM32F4's 16 KiB sector erase, up to
/// 0.5 s by its datasheet, fits too); the reset follows after as long again.
pub const TIMEOUT_MS: u32 = 1000;

fn write(off: usize, v: u32) {
    // SAFETY: a register of the watchdog, which this module alone drives.
    unsafe { write_volatile((WATCHDOG + off) as *mut u32, v) }
}

fn unlocked(f: impl FnOnce()) {
    write(LOCK, UNLOCK);
    f();
    write(LOCK, 0);
}

/// Starts the watchdog: NMI after [`TIMEOUT_MS`] without a [`feed`], reset after
/// twice that.
pub fn start() {
    let ticks = (super::CORE_CLOCK_HZ / 1000).saturating_mul(TIMEOUT_MS);
    unlocked(|| {
        write(LOAD, ticks);
        write(CONTROL, INTEN | RESEN);
    });
}

/// Restarts the countdown (and clears a pending early warning).
pub fn feed() {
    unlocked(|| write(INTCLR, 1));
}

/// The watchdog's early warning: the serve loop has not fed it for a timeout.
/// Recorded, then the watchdog's second timeout resets the probe (the NMI is not
/// masked by anything the stalled code may have done).
#[cortex_m_rt::exception]
unsafe fn NonMaskableInt() {
    crate::board::reset::store(crate::board::reset::Cause::Watchdog);
    loop {
        cortex_m::asm::nop();
    }
}
