//! The independent watchdog (IWDG, on the 32 kHz LSI): the serve loop feeds it,
//! so a loop that stalls resets the probe, and the RCC's reset flag says so at
//! the next boot. Once started it cannot be stopped (nor by a fault: it runs on
//! its own clock).
//!
//! Driven on its four registers rather than through stm32f4xx-hal's
//! `IndependentWatchdog`, which would have to live in a static for the serve
//! loop to feed: KR takes the keys (0x5555 unlocks PR and RLR, 0xCCCC starts,
//! 0xAAAA reloads), PR the prescaler, RLR the 12-bit reload.

use stm32f4xx_hal::pac::IWDG;

/// The timeout, ms: well over the longest pass of the serve loop (a calibration
/// verified, 3.8 M instructions by measure.sh, 46 ms at 84 MHz, and committed:
/// a 16 KiB sector erase takes up to 0.5 s by the STM32F405 datasheet).
pub const TIMEOUT_MS: u32 = 2000;

/// LSI / 64 (PR = 4): 500 Hz nominal at 32 kHz, so RLR = 1000 is 2 s (the LSI
/// is 17–47 kHz over temperature: 1.4–3.8 s).
const PRESCALER_CODE: u8 = 4;
const TICKS_PER_S: u32 = 32_000 / 64;

fn regs() -> &'static stm32f4xx_hal::pac::iwdg::RegisterBlock {
    // SAFETY: the IWDG's registers, which this module alone drives.
    unsafe { &*IWDG::ptr() }
}

/// Starts the watchdog: a reset after [`TIMEOUT_MS`] without a [`feed`].
pub fn start() {
    let reload = (TICKS_PER_S * TIMEOUT_MS / 1000).min(0xFFF) as u16;
    let r = regs();
    r.kr().write(|w| unsafe { w.key().bits(0x5555) });
    r.pr().write(|w| unsafe { w.pr().bits(PRESCALER_CODE) });
    r.rlr().write(|w| unsafe { w.rl().bits(reload) });
    r.kr().write(|w| unsafe { w.key().bits(0xCCCC) });
    feed();
}

/// Restarts the countdown.
pub fn feed() {
    regs().kr().write(|w| unsafe { w.key().bits(0xAAAA) });
}
