//! The ADC's data-ready line, stood in for by CMSDK APB TIMER0 (0x4000_0000,
//! IRQ 8 on mps2-an386) interrupting at the ADC's data rate: the interrupt counts
//! conversions, and the serve loop reads one conversion per count, in order, as
//! a driver reads each frame after DRDY (it never skips one: a late loop catches
//! up, and the largest backlog is reported).
//!
//! An ADC converts on its own clock whether or not the processor looks. QEMU
//! delivers the timer's interrupts late when its host is busy (625 of 1000 a
//! second on a loaded 2-core machine, measured), so the handler counts the
//! conversions that the core clock (SysTick, 25 MHz) says have completed since
//! the last one: normally exactly one; after a late interrupt, all of them.
//!
//! Registers: CTRL +0x0 (bit 0 enable, bit 3 interrupt enable), VALUE +0x4,
//! RELOAD +0x8, INTSTATUS/INTCLEAR +0xC; the timer counts the 25 MHz core clock.

use core::ptr::write_volatile;
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::interrupt::InterruptNumber;
use cortex_m_rt::exception;

/// TIMER0's base address.
const TIMER0: usize = 0x4000_0000;
const CTRL: usize = 0x0;
const RELOAD: usize = 0x8;
const INTCLEAR: usize = 0xC;

/// TIMER0's interrupt.
#[derive(Clone, Copy)]
struct Timer0Irq;

// SAFETY: 8 is TIMER0's interrupt number on mps2-an386.
unsafe impl InterruptNumber for Timer0Irq {
    fn number(self) -> u16 {
        8
    }
}

/// Conversions since start (wrapping).
static PULSES: AtomicU32 = AtomicU32::new(0);
/// Core-clock ticks per conversion.
static PERIOD: AtomicU32 = AtomicU32::new(0);
/// The SysTick reading at the last counted conversion, and the ticks since then
/// that are not yet a whole conversion.
static LAST: AtomicU32 = AtomicU32::new(0);
static SPARE: AtomicU32 = AtomicU32::new(0);

/// Starts TIMER0 interrupting `rate_hz` times per second on the 25 MHz clock
/// (SysTick must be running: [`super::systick::start`]).
pub fn start(rate_hz: f64) {
    let period = super::systick::ticks_per_sample(rate_hz);
    PERIOD.store(period.max(1), Ordering::Relaxed);
    LAST.store(super::systick::now(), Ordering::Relaxed);
    let reload = period.saturating_sub(1);
    // SAFETY: TIMER0's registers, used by nothing else in this firmware.
    unsafe {
        write_volatile((TIMER0 + CTRL) as *mut u32, 0);
        write_volatile((TIMER0 + RELOAD) as *mut u32, reload);
        write_volatile((TIMER0 + 0x4) as *mut u32, reload);
        write_volatile((TIMER0 + INTCLEAR) as *mut u32, 1);
        write_volatile((TIMER0 + CTRL) as *mut u32, 0b1001);
        cortex_m::peripheral::NVIC::unmask(Timer0Irq);
    }
}

/// DRDY pulses so far (wrapping).
pub fn pulses() -> u32 {
    PULSES.load(Ordering::Acquire)
}

/// Every device interrupt lands here (no device crate): TIMER0's counts a pulse,
/// UART0's only wake the serve loop.
#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    if super::uart::acknowledge(irqn) {
        return;
    }
    if irqn == 8 {
        // SAFETY: TIMER0's interrupt-clear register.
        unsafe { write_volatile((TIMER0 + INTCLEAR) as *mut u32, 1) };
        // The only writer of LAST and SPARE (this handler does not nest).
        let now = super::systick::now();
        let ticks = super::systick::elapsed(LAST.load(Ordering::Relaxed), now)
            + SPARE.load(Ordering::Relaxed);
        let period = PERIOD.load(Ordering::Relaxed).max(1);
        LAST.store(now, Ordering::Relaxed);
        SPARE.store(ticks % period, Ordering::Relaxed);
        PULSES.fetch_add(ticks / period, Ordering::Release);
    }
}
