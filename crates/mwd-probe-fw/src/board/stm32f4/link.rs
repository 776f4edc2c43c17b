//! The probe's serial link on USART1 (PA9 TX, PA10 RX, 115 200 baud 8N1),
//! configured by stm32f4xx-hal and driven without waiting: the serve loop
//! moves bytes while the USART has room or has one, and sleeps otherwise.
//!
//! Received bytes are moved by the USART1 interrupt into a ring buffer
//! ([`RX_BYTES`]), which the loop reads: the USART holds one byte, and the
//! loop's longest pass (a calibration verified, about 46 ms at 84 MHz) lasts
//! some 530 byte times at 115 200 baud, so without it an upload would overrun.
//! A byte that finds the ring full is dropped and counted (the link's CRC then
//! refuses its frame, and the host retries). Room to send (TXE) only wakes the
//! loop: the handler masks it, and the loop arms it again each time it hands
//! the transmitter a byte. (The handler must read DR: RXNE stays raised until
//! DR is read, and QEMU's model keeps its interrupt line high until then.)

use core::sync::atomic::{AtomicU32, AtomicU8, Ordering};
use stm32f4xx_hal::gpio::{PA10, PA9};
use stm32f4xx_hal::pac::{self, interrupt, USART1};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Rcc;
use stm32f4xx_hal::serial::{Config, Serial};

/// The link's baud rate.
pub const BAUD: u32 = 115_200;

/// Bytes the receive ring holds (a power of two): two blob chunks' frames.
pub const RX_BYTES: usize = 512;

/// The receive ring: written by the interrupt at `RX_HEAD`, read by the loop
/// at `RX_TAIL` (free-running indices, one writer each).
static RX_RING: [AtomicU8; RX_BYTES] = [const { AtomicU8::new(0) }; RX_BYTES];
static RX_HEAD: AtomicU32 = AtomicU32::new(0);
static RX_TAIL: AtomicU32 = AtomicU32::new(0);
/// Bytes dropped because the ring was full, or lost to an overrun (saturating).
static RX_DROPPED: AtomicU32 = AtomicU32::new(0);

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

    /// A received byte, if one is waiting.
    pub fn try_read_byte(&mut self) -> Option<u8> {
        let tail = RX_TAIL.load(Ordering::Relaxed);
        if RX_HEAD.load(Ordering::Acquire) == tail {
            return None;
        }
        let b = RX_RING
            .get(tail as usize % RX_BYTES)
            .map_or(0, |c| c.load(Ordering::Relaxed));
        RX_TAIL.store(tail.wrapping_add(1), Ordering::Release);
        Some(b)
    }

    /// Whether a received byte is waiting.
    pub fn rx_ready(&self) -> bool {
        RX_HEAD.load(Ordering::Acquire) != RX_TAIL.load(Ordering::Relaxed)
    }

    /// Received bytes dropped so far (the ring full, or an overrun).
    pub fn rx_dropped(&self) -> u32 {
        RX_DROPPED.load(Ordering::Relaxed)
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

/// Moves received bytes into the ring; masks TXE (the loop does the sending).
#[interrupt]
fn USART1() {
    let r = regs();
    loop {
        let sr = r.sr().read();
        if sr.ore().bit_is_set() {
            RX_DROPPED.fetch_add(1, Ordering::Relaxed);
        }
        if !(sr.rxne().bit_is_set() || sr.ore().bit_is_set()) {
            break;
        }
        // The SR-then-DR read clears RXNE and an overrun.
        let b = (r.dr().read().dr().bits() & 0xFF) as u8;
        let head = RX_HEAD.load(Ordering::Relaxed);
        if head.wrapping_sub(RX_TAIL.load(Ordering::Acquire)) as usize >= RX_BYTES {
            RX_DROPPED.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        if let Some(c) = RX_RING.get(head as usize % RX_BYTES) {
            c.store(b, Ordering::Relaxed);
        }
        RX_HEAD.store(head.wrapping_add(1), Ordering::Release);
    }
    if r.sr().read().txe().bit_is_set() {
        r.cr1().modify(|_, w| w.txeie().clear_bit());
    }
}
