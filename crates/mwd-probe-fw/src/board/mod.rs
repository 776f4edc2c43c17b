//! The board: everything the firmware does with the hardware, one module per
//! target, kept apart from the application (`mwd-probe`, driven from
//! `src/main.rs`), so that a new board is a new module and not an edit of the
//! probe. A build is for one board, chosen by a cargo feature:
//!
//! - none: QEMU's `mps2-an386` ([`mps2`]: the CMSDK UART, TIMER0 standing in
//!   for DRDY, the CMSDK watchdog, the store in a region of the code SSRAM);
//! - `stm32f4`: the probe board, an STM32F405/F407 on stm32f4xx-hal
//!   (`stm32f4`: the ADS131M06 on SPI1 with DRDY on EXTI0 and SYNC/RESET on a
//!   pin, its CLKIN from MCO1, the link on USART1, the store in flash sectors 1
//!   and 2, the IWDG, the brown-out level);
//! - `netduinoplus2`: the same STM32F4 board code in QEMU's `netduinoplus2`
//!   (HSI, SysTick standing in for DRDY, the ADC front end over the simulated
//!   ADS131M06; the store is
//!   read-only there, as QEMU models no flash controller).
//!
//! Every board gives the same things under the same names: [`init`] (the clocks,
//! SysTick and the link, and the parts of the front end), `link::Link` (the
//! serial link, non-blocking), `drdy` (`start`, `pulses`), `flash` (the
//! calibration store's `embedded-storage` flash: `take`, `BYTES`), `watchdog`
//! (`start`, `feed`) and [`CORE_CLOCK_HZ`]. Shared by all: the transmit queue,
//! the reset reason kept in RAM, sleeping and its duty cycle, SysTick, the
//! DRDY count and the stack high-water mark.

pub mod pulses;
pub mod reset;
pub mod sleep;
pub mod stack;
pub mod systick;
pub mod txq;

#[cfg(not(feature = "stm32f4-family"))]
pub mod mps2;
#[cfg(not(feature = "stm32f4-family"))]
pub use mps2::{
    drdy, flash, init, uart as link, watchdog, Board, FrontEndParts, BOARD, CORE_CLOCK_HZ,
};

#[cfg(feature = "stm32f4-family")]
pub mod stm32f4;
#[cfg(feature = "stm32f4-family")]
pub use stm32f4::{drdy, flash, init, link, watchdog, Board, FrontEndParts, BOARD, CORE_CLOCK_HZ};

/// The board's own `Log` codes ([`mwd_hal::link::LogMsg::Board`]): the serve
/// loop's every 200 samples, and the board's facts once at boot.
pub mod log_code {
    /// SysTick ticks (the core clock) awake since the last report.
    pub const AWAKE_TICKS: u16 = 1;
    /// SysTick ticks since the last report.
    pub const PERIOD_TICKS: u16 = 2;
    /// The largest DRDY backlog so far (conversions that waited for the loop).
    pub const DRDY_BACKLOG: u16 = 3;
    /// Conversions the front end could not make, so far.
    pub const CONVERSION_FAILURES: u16 = 4;
    /// At boot: the core clock, Hz (what SysTick and the duty cycle count).
    pub const CORE_CLOCK_HZ: u16 = 5;
    /// At boot: the brown-out reset threshold in force, mV (falling supply; 0:
    /// brown-out reset off, only the power-down reset near 1.8 V).
    pub const BROWN_OUT_MV: u16 = 6;
    /// At boot: the ADC's CLKIN, Hz (0: no ADC on this board, a simulated front end).
    pub const ADC_CLOCK_HZ: u16 = 7;
}

/// The front end's parts on a board whose front end is simulated: none.
#[derive(Debug, Clone, Copy)]
pub struct Simulated;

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
