//! QEMU's mps2-an386 (Cortex-M4F): UART0 (CMSDK APB UART) as the link, TIMER0
//! standing in for the ADC's DRDY line, the CMSDK watchdog (which QEMU models,
//! early warning included), the calibration store in a region of the code SSRAM
//! driven with NOR rules, SysTick on the 25 MHz core clock. The front end is
//! the simulated probe (`mwd_probe_fw::ProbeFrontEnd`).

pub mod drdy;
pub mod flash;
pub mod uart;
pub mod watchdog;

use super::reset::Cause;

/// The parts the front end is built of: none (it is simulated).
pub type FrontEndParts = super::Simulated;

/// The board's name, as the boot log gives it.
pub const BOARD: &str = "mps2-an386 (QEMU)";

/// The mps2-an386 core clock, Hz.
pub const CORE_CLOCK_HZ: u32 = 25_000_000;

/// What [`init`] brings up.
pub struct Board {
    /// The link: UART0.
    pub link: uart::Uart,
    /// The parts the front end is built of: none (it is simulated).
    pub front_end: FrontEndParts,
    /// Why the probe reset: the reason kept in RAM (this board has no reset
    /// flags).
    pub cause: Cause,
    /// The board's facts for the boot log ([`super::log_code`]).
    pub facts: [(u16, u32); 2],
}

/// SysTick and UART0, once (`None` on a second call). `kept` is the reason
/// kept in RAM ([`super::reset::take`]).
pub fn init(kept: Cause) -> Option<Board> {
    let mut cp = cortex_m::Peripherals::take()?;
    super::systick::start(&mut cp.SYST);
    // SAFETY: UART0 of mps2-an386, owned by this firmware alone. BAUDDIV 16 is the
    // fastest the CMSDK UART allows (QEMU does not pace it anyway).
    let link = unsafe { uart::Uart::new(uart::UART0, 16) };
    Some(Board {
        link,
        front_end: super::Simulated,
        cause: kept,
        facts: [
            (super::log_code::CORE_CLOCK_HZ, CORE_CLOCK_HZ),
            (super::log_code::ADC_CLOCK_HZ, 0),
        ],
    })
}
