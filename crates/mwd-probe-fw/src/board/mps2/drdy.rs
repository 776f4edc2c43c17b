//! The ADC's data-ready line, stood in for by CMSDK APB TIMER0 (0x4000_0000,
//! IRQ 8 on mps2-an386) interrupting at the ADC's data rate: the interrupt counts
//! conversions, and the serve loop reads one conversion per count, in order, as
//! a driver reads each frame after DRDY (it never skips one: a late loop catches
//! up, and the largest backlog is reported).
//!
//! The handler counts the conversions that the core clock (SysTick, 25 MHz) says
//! have completed since the last one ([`pulses::count_elapsed`]): normally
//! exactly one; after a late interrupt, all of them.
//!
//! Registers: CTRL +0x0 (bit 0 enable, bit 3 interrupt enable), VALUE +0x4,
//! RELOAD +0x8, INTSTATUS/INTCLEAR +0xC; the timer counts the 25 MHz core clock.

use crate::board::pulses;
use core::ptr::write_volatile;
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

/// Starts TIMER0 interrupting `rate_hz` times per second on the 25 MHz clock
/// (SysTick must be running: [`crate::board::systick::start`]).
pub fn start(rate_hz: f64) {
    let period = pulses::start_elapsed(rate_hz);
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

pub use pulses::pulses;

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
        pulses::count_elapsed();
    }
}
