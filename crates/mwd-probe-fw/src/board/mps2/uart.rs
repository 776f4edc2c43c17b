//! The CMSDK APB UART of the MPS2 boards (UART0 at 0x4000_4000), as embedded-io:
//! the probe's serial link.
//!
//! Registers: DATA +0x0, STATE +0x4 (bit 0 TX full, bit 1 RX full), CTRL +0x8
//! (bit 0 TX enable, bit 1 RX enable, bit 2 TX interrupt, bit 3 RX interrupt),
//! INTSTATUS +0xC (bit 0 TX, bit 1 RX; a 1 written clears it), BAUDDIV +0x10
//! (≥ 16). On mps2-an386 UART0's RX interrupt is IRQ 0 and its TX interrupt IRQ 1.
//!
//! With [`Uart::wake_on_traffic`] the serve loop sleeps between conversions
//! and wakes for every byte received and every byte the transmitter took: the
//! interrupts only wake it ([`acknowledge`] clears them), the loop does the work.

use core::ptr::{read_volatile, write_volatile};

/// UART0's base address on mps2-an386.
pub const UART0: usize = 0x4000_4000;

const DATA: usize = 0x0;
const STATE: usize = 0x4;
const CTRL: usize = 0x8;
const INTSTATUS: usize = 0xC;
const BAUDDIV: usize = 0x10;
const TX_INTERRUPT: u32 = 1 << 2;
const RX_INTERRUPT: u32 = 1 << 3;

/// UART0's RX and TX interrupts (IRQ 0 and 1).
#[derive(Clone, Copy)]
struct Uart0Irq(u16);

// SAFETY: 0 and 1 are UART0's interrupt numbers on mps2-an386.
unsafe impl cortex_m::interrupt::InterruptNumber for Uart0Irq {
    fn number(self) -> u16 {
        self.0
    }
}

/// Whether `irqn` is one of UART0's interrupts; if so it is cleared (they are
/// level interrupts: raised until cleared).
pub fn acknowledge(irqn: i16) -> bool {
    if irqn == 0 || irqn == 1 {
        // SAFETY: UART0's interrupt status register; clearing is all the
        // handler does, the serve loop owns the rest of the UART.
        unsafe { write_volatile((UART0 + INTSTATUS) as *mut u32, 0b11) };
        true
    } else {
        false
    }
}
const TX_FULL: u32 = 1 << 0;
const RX_FULL: u32 = 1 << 1;

/// A CMSDK UART.
pub struct Uart {
    base: usize,
}

impl Uart {
    /// Enables TX and RX at `base` with the given baud divider.
    ///
    /// # Safety
    /// `base` must be a CMSDK UART's register block, used by nothing else.
    pub unsafe fn new(base: usize, bauddiv: u32) -> Self {
        let u = Self { base };
        u.write(BAUDDIV, bauddiv.max(16));
        u.write(CTRL, 0b11);
        u
    }

    /// Interrupts for each byte received and each byte sent, so that a sleeping
    /// loop wakes for the link (only for UART0, whose interrupts [`acknowledge`]
    /// clears).
    pub fn wake_on_traffic(&mut self) {
        if self.base == UART0 {
            self.write(CTRL, 0b11 | TX_INTERRUPT | RX_INTERRUPT);
            // SAFETY: UART0's interrupts, cleared by `acknowledge`; unmasking them
            // breaks no critical section (none runs here).
            unsafe {
                cortex_m::peripheral::NVIC::unmask(Uart0Irq(0));
                cortex_m::peripheral::NVIC::unmask(Uart0Irq(1));
            }
        }
    }

    fn read(&self, off: usize) -> u32 {
        // SAFETY: `new`'s contract: `base + off` is one of this UART's registers.
        unsafe { read_volatile((self.base + off) as *const u32) }
    }

    fn write(&self, off: usize, v: u32) {
        // SAFETY: as in `read`.
        unsafe { write_volatile((self.base + off) as *mut u32, v) }
    }

    /// A received byte, if one is waiting.
    pub fn try_read_byte(&mut self) -> Option<u8> {
        if self.read(STATE) & RX_FULL != 0 {
            Some((self.read(DATA) & 0xFF) as u8)
        } else {
            None
        }
    }

    /// Whether a received byte is waiting.
    pub fn rx_ready(&self) -> bool {
        self.read(STATE) & RX_FULL != 0
    }

    /// Whether the transmitter can take a byte now.
    pub fn tx_ready(&self) -> bool {
        self.read(STATE) & TX_FULL == 0
    }

    /// Hands a byte to the transmitter without looking: call after
    /// [`Uart::tx_ready`] (a byte written while it is full is lost).
    pub fn send_now(&mut self, b: u8) {
        self.write(DATA, u32::from(b));
    }

    /// Sends a byte, waiting while the transmitter is full (not used by the
    /// serving image, which queues: `board::txq`).
    pub fn write_byte(&mut self, b: u8) {
        while self.read(STATE) & TX_FULL != 0 {}
        self.write(DATA, u32::from(b));
    }
}

impl embedded_io::ErrorType for Uart {
    type Error = core::convert::Infallible;
}

impl embedded_io::Write for Uart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        for b in buf {
            self.write_byte(*b);
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

impl embedded_io::Read for Uart {
    /// Returns at least one byte, waiting for the first.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let mut n = 0;
        for slot in buf.iter_mut() {
            match self.try_read_byte() {
                Some(b) => {
                    *slot = b;
                    n += 1;
                }
                None if n > 0 => break,
                None => loop {
                    if let Some(b) = self.try_read_byte() {
                        *slot = b;
                        n = 1;
                        break;
                    }
                },
            }
        }
        Ok(n)
    }
}

/// The link of this board.
pub type Link = Uart;
