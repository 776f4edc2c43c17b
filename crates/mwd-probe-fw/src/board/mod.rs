//! The mps2-an386 board as the firmware uses it: UART0 (CMSDK APB UART) and its
//! transmit queue, TIMER0 standing in for the ADC's DRDY line, the SysTick timer
//! on the 25 MHz core clock, the calibration store's flash, the watchdog, the
//! reset reason and the resets, the time spent asleep, the stack high-water mark,
//! and (the measurement harness only) stopping QEMU over semihosting.

pub mod drdy;
pub mod flash;
pub mod reset;
pub mod sleep;
pub mod stack;
pub mod systick;
pub mod txq;
pub mod uart;
pub mod watchdog;

/// Ends the run: QEMU exits with `success` (semihosting; the measurement harness
/// only: a probe without a debugger attached would fault here).
#[cfg(feature = "semihosting")]
pub fn exit(success: bool) -> ! {
    use cortex_m_semihosting::debug;
    debug::exit(if success {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

/// Stops the firmware for good on a fault it cannot serve through and that a
/// reset would only repeat (a configuration the image was built with): it
/// sleeps, and the watchdog, not started yet, does not reset it.
pub fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}
