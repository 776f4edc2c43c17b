//! The ADC's data-ready line, stood in for by CMSDK APB TIMER0 (0x4000_0000,
//! IRQ 8 on mps2-an386) interrupting at the ADC's data rate: the interrupt counts
//! DRDY pulses, and the serve loop reads one conversion per pulse, in order, as
//! a driver reads each frame after DRDY (it never skips one: a late loop catches
//! up, and the largest backlog is reported).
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

/// DRDY pulses since start (wrapping).
static PULSES: AtomicU32 = AtomicU32::new(0);

/// Starts TIMER0 interrupting `rate_hz` times per second on the 25 MHz clock.
pub fn start(rate_hz: f64) {
    let reload = super::systick::ticks_per_sample(rate_hz).saturating_sub(1);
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

/// Every device interrupt lands here (no device crate): TIMER0's counts a pulse.
#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    if irqn == 8 {
        // SAFETY: TIMER0's interrupt-clear register.
        unsafe { write_volatile((TIMER0 + INTCLEAR) as *mut u32, 1) };
        PULSES.fetch_add(1, Ordering::Release);
    }
}
