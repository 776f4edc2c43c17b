//! The probe's serial link on USART1 (PA9 TX, PA10 RX, 115 200 baud 8N1),
//! configured by stm32f4xx-hal and driven without waiting: the serve loop
//! moves bytes while the USART has room or has one, and sleeps otherwise.
//!
//! The USART1 interrupt only wakes the loop: a byte received (RXNE) or room to
//! send (TXE). Both are level conditions that stay raised until the loop reads
//! or writes DR, so the handler masks the one that fired, and the loop arms
//! them again: RXNE once it has read every byte waiting, TXE each time it hands
//! the transmitter a byte.

use stm32f4xx_hal::gpio::{PA10, PA9};
use stm32f4xx_hal::pac::{self, interrupt, USART1};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Rcc;
use stm32f4xx_hal::serial::{Config, Serial};

/// The link's baud rate.
pub const BAUD: u32 = 115_200;

/// USART1 as the link.
pub struct Link {
    /// Kept so that the pins stay the USART's.
    _serial: Serial<USART1>,
}

fn regs() -> &'static pac::usart1::RegisterBlock {
    // SAFETY: USART1's registers; the `Link` (one, built once) and its
    // interrupt handler, which only masks interrupts, are their only users.
    unsafe { &*USART1::ptr() }
}

impl Link {
    /// USART1 at [`BAUD`] on PA9/PA10 (`None` if the HAL refuses the
    /// configuration).
    pub fn new(usart: USART1, tx: PA9, rx: PA10, rcc: &mut Rcc) -> Option<Self> {
        let serial =
            Serial::new(usart, (tx, rx), Config::default().baudrate(BAUD.bps()), rcc).ok()?;
        Some(Self { _serial: serial })
    }

    /// Wakes the loop from sleep for every byte received and every byte sent.
    pub fn wake_on_traffic(&mut self) {
        regs().cr1().modify(|_, w| w.rxneie().set_bit());
        // SAFETY: the handler only masks USART1's interrupt sources; unmasking
        // it breaks no critical section (none runs here).
        unsafe { cortex_m::peripheral::NVIC::unmask(pac::Interrupt::USART1) };
    }

    /// A received byte, if one is waiting; with none, the wake on receive is
    /// armed again. An overrun (a byte lost while the loop was busy) is
    /// cleared by the same SR-then-DR read; the link's CRC catches the frame.
    pub fn try_read_byte(&mut self) -> Option<u8> {
        let sr = regs().sr().read();
        if sr.rxne().bit_is_set() || sr.ore().bit_is_set() {
            Some((regs().dr().read().dr().bits() & 0xFF) as u8)
        } else {
            regs().cr1().modify(|_, w| w.rxneie().set_bit());
            None
        }
    }

    /// Whether a received byte is waiting.
    pub fn rx_ready(&self) -> bool {
        regs().sr().read().rxne().bit_is_set()
    }

    /// Whether the transmitter can take a byte now.
    pub fn tx_ready(&self) -> bool {
        regs().sr().read().txe().bit_is_set()
    }

    /// Hands a byte to the transmitter (call after [`Link::tx_ready`]), and arms
    /// the wake for when it has room again.
    pub fn send_now(&mut self, b: u8) {
        regs().dr().write(|w| w.dr().set(u16::from(b)));
        regs().cr1().modify(|_, w| w.txeie().set_bit());
    }
}

/// Masks what fired (see the module's doc): the loop does the work.
#[interrupt]
fn USART1() {
    let r = regs();
    let sr = r.sr().read();
    r.cr1().modify(|c, w| {
        let mut w = w;
        if sr.txe().bit_is_set() && c.txeie().bit_is_set() {
            w = w.txeie().clear_bit();
        }
        if (sr.rxne().bit_is_set() || sr.ore().bit_is_set()) && c.rxneie().bit_is_set() {
            w = w.rxneie().clear_bit();
        }
        w
    });
}
