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
use embedded_hal::digital::OutputPin;
use embedded_hal::spi::SpiDevice;
use mwd_hal::ads131m06::{clock::AdcSetup, Ads131m06, Error as AdcError};
use mwd_hal::{FrontEnd, RawSample};
use mwd_probe::Positioner;

#[cfg(feature = "stm32f4")]
pub use board_parts::*;

/// The probe board's SPI1, pins and delay for [`AdcFrontEnd`].
#[cfg(feature = "stm32f4")]
mod board_parts {
    use super::AdcFrontEnd;
    use embedded_hal::delay::DelayNs;
    use embedded_hal_bus::spi::ExclusiveDevice;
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
        super::super::HSE_HZ
    }

    /// The ADC's bus and pins, as [`super::super::init`] brought them up.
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
            let cycles = u64::from(ns) * u64::from(super::super::CORE_CLOCK_HZ) / 1_000_000_000;
            cortex_m::asm::delay(u32::try_from(cycles).unwrap_or(u32::MAX).max(1));
        }
    }

    /// The front end on the probe board: the driver on SPI1 with SYNC/RESET on PB1.
    pub type BoardAdc = AdcFrontEnd<AdcSpi, PB1<Output>, CoreDelay>;

    /// The driver on the board's SPI1, brought up on the HSE's CLKIN.
    pub fn board_adc(parts: AdcParts) -> BoardAdc {
        AdcFrontEnd::new(parts.spi, parts.sync_reset, CoreDelay, super::super::HSE_HZ)
    }
}

/// The ADS131M06 as the probe's front end, over any SPI device, SYNC/RESET
/// pin and delay: the probe board's SPI1, PB1 and core clock, or in QEMU the
/// simulated ADS131M06 (`super::sim_adc`), so both run this same code. A
/// conversion the driver cannot read is counted ([`AdcFrontEnd::failures`])
/// and the ADC brought up again before the next: by the driver over SPI
/// first, and if that fails too, by a reset on the SYNC/RESET pin (which needs
/// no working SPI framing).
pub struct AdcFrontEnd<SPI, PIN, D> {
    adc: Ads131m06<SPI, PIN>,
    delay: D,
    clkin_hz: u32,
    up: bool,
    failures: u32,
}

impl<SPI: SpiDevice, PIN: OutputPin, D: DelayNs> AdcFrontEnd<SPI, PIN, D> {
    /// The driver on `spi` with its SYNC/RESET `pin`, on a CLKIN of
    /// `clkin_hz`, brought up (init, the probe's data rate); a failure is
    /// counted and retried at the first conversion.
    pub fn new(spi: SPI, pin: PIN, delay: D, clkin_hz: u32) -> Self {
        let mut fe = Self {
            adc: Ads131m06::new(spi).with_sync_reset(pin),
            delay,
            clkin_hz,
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

    /// The PGA gain of each channel (accelerometer x, y, z, magnetometer x, y,
    /// z) the ADC is set to.
    pub fn gains(&self) -> [u16; 6] {
        AdcSetup::NOMINAL.gains.map(|g| g.factor())
    }

    fn configure(&mut self) -> Result<(), AdcError<SPI::Error>> {
        self.adc.init(&mut self.delay)?;
        let setup = AdcSetup {
            clkin_hz: self.clkin_hz,
            ..AdcSetup::NOMINAL
        };
        self.adc
            .configure(&setup, crate::decimator::ADC_RATE_HZ)
            .map(|_| ())
    }

    /// Brings the ADC up over SPI; failing that, resets it on SYNC/RESET
    /// (low for twice the 2048 CLKIN periods that reset it) and tries once more.
    fn bring_up(&mut self) {
        self.up = self.configure().is_ok();
        if !self.up {
            let _ = self.adc.pin_reset(&mut self.delay);
            self.up = self.configure().is_ok();
        }
    }
}

impl<SPI: SpiDevice, PIN: OutputPin, D: DelayNs> FrontEnd for AdcFrontEnd<SPI, PIN, D> {
    type Error = AdcError<SPI::Error>;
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
impl<SPI: SpiDevice, PIN: OutputPin, D: DelayNs> Positioner for AdcFrontEnd<SPI, PIN, D> {
    fn set_orientation(&mut self, _inc: f32, _azi: f32, _hs: f32) -> bool {
        false
    }
}
