//! The ADC's data-ready line. On the probe board: the ADS131M06's DRDY on PB0,
//! EXTI0 on its falling edge (DRDY goes low when a conversion is ready), one
//! count per edge. In QEMU's netduinoplus2 (no GPIO modelled): SysTick's
//! interrupt at the ADC's data rate stands in for it, one count per wrap (a
//! wrap QEMU delivers late, on a busy host, is a conversion missed: the
//! simulated front end then converts at a lower rate, never out of order).

use crate::board::pulses;
pub use pulses::pulses;
#[cfg(feature = "stm32f4")]
use stm32f4xx_hal::pac::{self, interrupt};

#[cfg(feature = "stm32f4")]
mod line {
    use super::*;
    use stm32f4xx_hal::gpio::{Edge, ExtiPin, PB0};
    use stm32f4xx_hal::syscfg::SysCfg;

    /// PB0 as DRDY: an input with a pull-up (DRDY idles high), EXTI0 on its
    /// falling edge (the interrupt stays masked in the NVIC until [`start`]).
    pub fn configure(pin: PB0, syscfg: &mut SysCfg, exti: &mut pac::EXTI) {
        let mut drdy = pin.into_pull_up_input();
        drdy.make_interrupt_source(syscfg);
        drdy.trigger_on_edge(exti, Edge::Falling);
        drdy.enable_interrupt(exti);
    }

    /// Counts DRDY edges from now on (the rate is the ADC's own: its CLKIN and
    /// OSR, set by its driver).
    pub fn start(_rate_hz: f64) {
        // SAFETY: the handler below only counts; no critical section runs here.
        unsafe { cortex_m::peripheral::NVIC::unmask(pac::Interrupt::EXTI0) };
    }

    #[interrupt]
    fn EXTI0() {
        // SAFETY: EXTI's pending register, write-1-to-clear for line 0 only.
        unsafe { (*pac::EXTI::ptr()).pr().write(|w| w.bits(1)) };
        pulses::count_one();
    }
}

#[cfg(feature = "netduinoplus2")]
mod line {
    use super::*;

    /// Nothing to configure: SysTick stands in for DRDY (QEMU 7.2's STM32
    /// timers do not make periodic interrupts: their model schedules each
    /// update at the current virtual time plus the period, measured from
    /// boot, so the gaps grow without end).
    pub fn configure() {}

    /// Makes SysTick wrap and interrupt `rate_hz` times a second (one
    /// conversion per wrap).
    pub fn start(rate_hz: f64) {
        crate::board::systick::set_period(crate::board::systick::ticks_per_sample(rate_hz));
    }

    #[cortex_m_rt::exception]
    fn SysTick() {
        pulses::count_one();
    }
}

pub use line::{configure, start};
