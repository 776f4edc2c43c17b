//! The ADS131M06 on the probe board: its CLKIN from MCO1, SPI1 in mode 1 with
//! CS on a GPIO, SYNC/RESET on PB1, and the front end the serving image samples
//! ([`AdcFrontEnd`]: the `mwd-hal` driver, brought up at boot and again after
//! any fault it reports).
//!
//! | pin | function |
//! |---|---|
//! | PA8 (MCO1, AF0) | CLKIN: the HSE, 8.192 MHz |
//! | PA5 / PA6 / PA7 (SPI1, AF5) | SCLK / DOUT (MISO) / DIN (MOSI) |
//! | PA4 | CS, active low (GPIO) |
//! | PB0 (EXTI0) | DRDY, active low (`super::drdy`) |
//! | PB1 | SYNC/RESET, active low: held low ≥ 2048 CLKIN periods resets the ADC |

use embedded_hal::delay::DelayNs;
use embedded_hal_bus::spi::ExclusiveDevice;
use mwd_hal::ads131m06::{clock::AdcSetup, Ads131m06, Error as AdcError};
use mwd_hal::{FrontEnd, RawSample};
use mwd_probe::Positioner;
use stm32f4xx_hal::gpio::{Output, Speed, PA4, PA5, PA6, PA7, PA8, PB1};
use stm32f4xx_hal::pac::{self, SPI1};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Rcc;
use stm32f4xx_hal::spi::{Mode, Phase, Polarity, Spi};

/// SPI mode 1 (CPOL 0, CPHA 1: data out on SCLK's rising edge, in on its
/// falling edge; SBAS949A §8.5.1).
pub const MODE_1: Mode = Mode {
    polarity: Polarity::IdleLow,
    phase: Phase::CaptureOnSecondTransition,
};

/// SCLK asked of the HAL: APB2 (83.968 MHz) / 16 = 5.248 MHz, the fastest
/// divider at or below it (the ADS131M06 takes up to 25 MHz; a 24-byte frame
/// takes 37 µs, 4 % of a conversion period at 1000 SPS).
const SCLK_HZ: u32 = 6_000_000;

/// The SPI device the driver talks to.
/// (A real delay, not `NoDelay`, whose delay operation panics: the driver
/// issues none, but the image then carries no panic path.)
pub type AdcSpi = ExclusiveDevice<Spi<SPI1>, PA4<Output>, CoreDelay>;

/// MCO1 on PA8 outputs the HSE undivided: the ADC's CLKIN. Returns its
/// frequency.
pub fn clock_out(pin: PA8) -> u32 {
    let _mco = pin.into_alternate::<0>().speed(Speed::VeryHigh);
    // SAFETY: the RCC's CFGR, after the HAL's clock set-up (which leaves MCO1
    // at its reset value); nothing else writes it afterwards.
    let rcc = unsafe { &*pac::RCC::ptr() };
    rcc.cfgr().modify(|_, w| w.mco1().hse().mco1pre().div1());
    super::HSE_HZ
}

/// The ADC's bus and pins, as [`super::init`] brought them up.
pub struct AdcParts {
    spi: AdcSpi,
    sync_reset: PB1<Output>,
}

impl AdcParts {
    /// SPI1 in mode 1 with CS on PA4 (idle high) and SYNC/RESET on PB1 (high:
    /// running); `None` if the CS pin cannot be driven.
    pub fn new(
        spi: SPI1,
        (sck, miso, mosi): (PA5, PA6, PA7),
        cs: PA4,
        sync_reset: PB1,
        rcc: &mut Rcc,
    ) -> Option<Self> {
        let bus = Spi::new(
            spi,
            (
                Some(sck.into_alternate().speed(Speed::VeryHigh)),
                Some(miso.into_alternate().speed(Speed::VeryHigh)),
                Some(mosi.into_alternate().speed(Speed::VeryHigh)),
            ),
            MODE_1,
            SCLK_HZ.Hz(),
            rcc,
        );
        let cs = cs.into_push_pull_output_in_state(stm32f4xx_hal::gpio::PinState::High);
        let spi = ExclusiveDevice::new(bus, cs, CoreDelay).ok()?;
        let sync_reset =
            sync_reset.into_push_pull_output_in_state(stm32f4xx_hal::gpio::PinState::High);
        Some(Self { spi, sync_reset })
    }
}

/// A busy-wait delay on the core clock (SysTick runs free as the sample
/// clock, so it cannot be a delay timer).
pub struct CoreDelay;

impl DelayNs for CoreDelay {
    fn delay_ns(&mut self, ns: u32) {
        let cycles = u64::from(ns) * u64::from(super::CORE_CLOCK_HZ) / 1_000_000_000;
        cortex_m::asm::delay(u32::try_from(cycles).unwrap_or(u32::MAX).max(1));
    }
}

/// The ADS131M06 as the probe's front end. A conversion the driver cannot
/// read is counted ([`AdcFrontEnd::failures`]) and the ADC brought up again
/// before the next: by the driver over SPI first, and if that fails too, by a
/// reset on the SYNC/RESET pin (which needs no working SPI framing).
pub struct AdcFrontEnd {
    adc: Ads131m06<AdcSpi>,
    sync_reset: PB1<Output>,
    up: bool,
    failures: u32,
}

impl AdcFrontEnd {
    /// The driver on the board's SPI1, brought up (init, the probe's data rate
    /// on the nominal 8.192 MHz CLKIN); a failure is counted and retried at
    /// the first conversion.
    pub fn new(parts: AdcParts) -> Self {
        let mut fe = Self {
            adc: Ads131m06::new(parts.spi),
            sync_reset: parts.sync_reset,
            up: false,
            failures: 0,
        };
        fe.bring_up();
        fe
    }

    /// Conversions that could not be read, so far (saturating).
    pub fn failures(&self) -> u32 {
        self.failures
    }

    fn configure(
        &mut self,
    ) -> Result<(), AdcError<<AdcSpi as embedded_hal::spi::ErrorType>::Error>> {
        self.adc.init(&mut CoreDelay)?;
        let setup = AdcSetup {
            clkin_hz: super::HSE_HZ,
            ..AdcSetup::NOMINAL
        };
        self.adc
            .configure(&setup, crate::decimator::ADC_RATE_HZ)
            .map(|_| ())
    }

    /// Brings the ADC up over SPI; failing that, resets it on SYNC/RESET
    /// (low for 2048 CLKIN periods and more: 250 µs at 8.192 MHz; 1 ms here)
    /// and tries once more.
    fn bring_up(&mut self) {
        self.up = self.configure().is_ok();
        if !self.up {
            self.sync_reset.set_low();
            CoreDelay.delay_us(1000);
            self.sync_reset.set_high();
            CoreDelay.delay_us(100);
            self.up = self.configure().is_ok();
        }
    }
}

impl FrontEnd for AdcFrontEnd {
    type Error = AdcError<<AdcSpi as embedded_hal::spi::ErrorType>::Error>;
    fn read_sample(&mut self) -> Result<RawSample, Self::Error> {
        if !self.up {
            self.bring_up();
        }
        let r = self.adc.read_sample();
        if let Err(e) = &r {
            self.failures = self.failures.saturating_add(1);
            // Settling after a restart is expected, and not a fault to recover.
            if !matches!(e, AdcError::Settling { .. } | AdcError::NotReady { .. }) {
                self.up = false;
            }
        }
        r
    }
}

/// A probe in the string: it cannot be moved or heated by command.
impl Positioner for AdcFrontEnd {
    fn set_orientation(&mut self, _inc: f32, _azi: f32, _hs: f32) -> bool {
        false
    }
}
