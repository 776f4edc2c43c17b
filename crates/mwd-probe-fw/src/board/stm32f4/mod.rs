//! The STM32F405/F407 probe board on stm32f4xx-hal, and the same board code in
//! QEMU's `netduinoplus2` (feature `netduinoplus2`).
//!
//! | function | probe board (`stm32f4`) | netduinoplus2 (QEMU) |
//! |---|---|---|
//! | core clock | HSE 8.192 MHz crystal, PLL to 83.968 MHz | HSI (QEMU runs the core at its fixed 168 MHz) |
//! | ADC CLKIN | MCO1 on PA8 = HSE, 8.192 MHz | the simulated ADS131M06's nominal 8.192 MHz |
//! | ADC SPI | SPI1, mode 1: PA5 SCK, PA6 MISO, PA7 MOSI, PA4 CS (GPIO), 5.248 MHz | the simulated ADS131M06 behind `SpiDevice` (`sim_adc`), the same driver and front end |
//! | DRDY | PB0, EXTI0 falling edge | SysTick's interrupt at the ADC's rate (QEMU 7.2's TIM2–5 make no periodic interrupt) |
//! | SYNC/RESET | PB1 output (high: run) | the simulated device's pin |
//! | link | USART1, PA9 TX, PA10 RX, 115 200 8N1 | USART1 on QEMU's serial 0 |
//! | calibration store | flash sectors 1 and 2 (0x0800_4000, 2 × 16 KiB) | the same, read-only (preloaded with `-device loader`) |
//! | watchdog | IWDG, 2 s | not modelled by QEMU (its writes are ignored) |
//! | brown-out | option bytes BOR level 3 (2.7 V), set once if not | QEMU's option bytes read 0: level 3 |
//!
//! Why the probe reset comes from the RCC's reset flags (the IWDG's) and the
//! reason kept in RAM (a panic's, a fault's).

pub mod drdy;
pub mod flash;
pub mod link;
pub mod watchdog;

pub mod adc;
#[cfg(feature = "netduinoplus2")]
pub mod sim_adc;

use super::reset::Cause;
use stm32f4xx_hal::pac;
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config;

/// The board's name.
#[cfg(feature = "stm32f4")]
pub const BOARD: &str = "STM32F405 probe board";
/// The board's name.
#[cfg(feature = "netduinoplus2")]
pub const BOARD: &str = "netduinoplus2 (QEMU)";

/// The HSE crystal, Hz: the ADS131M06's nominal CLKIN, so the same oscillator
/// clocks the ADC (through MCO1) and the core, and DRDY keeps step with SysTick.
#[cfg(feature = "stm32f4")]
pub const HSE_HZ: u32 = 8_192_000;

/// The core clock, Hz: HSE / 8 · 164 / 2 (the PLL's VCO at 167.936 MHz), half
/// the part's maximum: 1000 SPS needs about 1 M instructions a second, and a
/// slower core draws less of the probe's battery or turbine power.
#[cfg(feature = "stm32f4")]
pub const CORE_CLOCK_HZ: u32 = 83_968_000;

/// The core clock, Hz: QEMU's netduinoplus2 runs the core and SysTick at a
/// fixed 168 MHz whatever the RCC is set to (it models no RCC; the firmware
/// sets up the HSI, the clock a real chip would run on).
#[cfg(feature = "netduinoplus2")]
pub const CORE_CLOCK_HZ: u32 = 168_000_000;

/// The parts the front end is built of.
#[cfg(feature = "stm32f4")]
pub type FrontEndParts = adc::AdcParts;
/// The parts the front end is built of: the simulated ADS131M06.
#[cfg(feature = "netduinoplus2")]
pub type FrontEndParts = sim_adc::SimAdcParts;

/// What [`init`] brings up.
pub struct Board {
    /// The link: USART1.
    pub link: link::Link,
    /// The parts the front end is built of.
    pub front_end: FrontEndParts,
    /// Why the probe reset.
    pub cause: Cause,
    /// The board's facts for the boot log ([`super::log_code`]).
    pub facts: [(u16, u32); 3],
}

/// The clocks, SysTick, the link and the front end's parts, once (`None` on a
/// second call). `kept` is the reason kept in RAM ([`super::reset::take`]).
pub fn init(kept: Cause) -> Option<Board> {
    let mut cp = cortex_m::Peripherals::take()?;
    let dp = pac::Peripherals::take()?;
    let cause = reset_cause(&dp.RCC, kept);
    #[cfg(feature = "stm32f4")]
    let mut rcc = dp
        .RCC
        .freeze(Config::hse(HSE_HZ.Hz()).sysclk(CORE_CLOCK_HZ.Hz()));
    #[cfg(feature = "netduinoplus2")]
    let mut rcc = dp.RCC.freeze(Config::hsi());
    super::systick::start(&mut cp.SYST);
    let gpioa = dp.GPIOA.split(&mut rcc);
    let link = link::Link::new(dp.USART1, gpioa.pa9, gpioa.pa10, &mut rcc)?;
    let brown_out_mv = flash::brown_out_level();
    #[cfg(feature = "stm32f4")]
    {
        let gpiob = dp.GPIOB.split(&mut rcc);
        let mut syscfg = dp.SYSCFG.constrain(&mut rcc);
        let mut exti = dp.EXTI;
        let adc_clock_hz = adc::clock_out(gpioa.pa8);
        drdy::configure(gpiob.pb0, &mut syscfg, &mut exti);
        let front_end = adc::AdcParts::new(
            dp.SPI1,
            (gpioa.pa5, gpioa.pa6, gpioa.pa7),
            gpioa.pa4,
            gpiob.pb1,
            &mut rcc,
        )?;
        Some(Board {
            link,
            front_end,
            cause,
            facts: [
                (super::log_code::CORE_CLOCK_HZ, rcc.clocks.sysclk().raw()),
                (super::log_code::BROWN_OUT_MV, brown_out_mv),
                (super::log_code::ADC_CLOCK_HZ, adc_clock_hz),
            ],
        })
    }
    #[cfg(feature = "netduinoplus2")]
    {
        drdy::configure();
        Some(Board {
            link,
            front_end: sim_adc::SimAdcParts::new()?,
            cause,
            facts: [
                (super::log_code::CORE_CLOCK_HZ, CORE_CLOCK_HZ),
                (super::log_code::BROWN_OUT_MV, brown_out_mv),
                (
                    super::log_code::ADC_CLOCK_HZ,
                    mwd_hal::ads131m06::sim::CLKIN_HZ,
                ),
            ],
        })
    }
}

/// The reason for this boot: the IWDG's reset flag, else the reason kept in
/// RAM (a panic, a fault, unknown; power-on when RAM held none). The flags are
/// cleared, so the next reset shows only its own.
fn reset_cause(rcc: &pac::RCC, kept: Cause) -> Cause {
    let csr = rcc.csr().read();
    let watchdog = csr.wdgrstf().bit_is_set();
    let power = csr.porrstf().bit_is_set() || csr.borrstf().bit_is_set();
    rcc.csr().modify(|_, w| w.rmvf().set_bit());
    if watchdog {
        Cause::Watchdog
    } else if power {
        Cause::PowerOn
    } else {
        kept
    }
}
