//! The mps2-an386 board as the firmware uses it: UART0 (CMSDK APB UART) and its
//! transmit queue, TIMER0 standing in for the ADC's DRDY line, the SysTick timer
//! on the 25 MHz core clock, the stack high-water mark, and stopping QEMU over
//! semihosting.

pub mod drdy;
pub mod stack;
pub mod systick;
pub mod txq;
pub mod uart;

/// Ends the run: QEMU exits with `success` (semihosting); on hardware, sleeps.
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
