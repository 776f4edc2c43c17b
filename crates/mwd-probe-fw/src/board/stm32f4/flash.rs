//! The calibration store's flash: sectors 1 and 2 of the STM32F4's flash
//! (0x0800_4000–0x0800_BFFF, two 16 KiB sectors), which memory.x keeps out of
//! the image (the vector table is in sector 0, the code starts at sector 3),
//! as an embedded-storage `NorFlash` over the flash controller; and the
//! brown-out reset level in the option bytes.
//!
//! Driven on the flash controller's registers (stm32f4xx-hal's PAC) rather than
//! through stm32f4xx-hal's `NorFlash`, which declares one 128 KiB erase size for
//! the whole chip (so the store's 16 KiB sectors would be erased together with
//! sector 4, the image's code), programs bytes at ×8 parallelism (four times the
//! program operations of words at ×32, which a 2.7–3.6 V supply allows), and
//! panics on an offset out of range and on a failed unlock. Here an erase and a
//! write are read back (an erased sector must read `0xFF`, a written word what
//! was written), so a flash that does not take a write, as QEMU's, whose flash
//! controller is not modelled and whose flash is read-only, gives an error
//! instead of a commit that did not happen.

use core::sync::atomic::{AtomicBool, Ordering};
use embedded_storage::nor_flash::{
    ErrorType, NorFlash, NorFlashError, NorFlashErrorKind, ReadNorFlash,
};
use stm32f4xx_hal::pac::FLASH;

/// The erase sector the store uses: sectors 1 and 2 are 16 KiB
/// (`mwd_probe::store::STORE_SECTOR_SIZE`).
pub const SECTOR_BYTES: usize = mwd_probe::store::STORE_SECTOR_SIZE;
/// Where the store starts: sector 1. A `-device loader` image of the store goes
/// here in QEMU (memory.x's `STORE`, checked at [`take`]).
pub const BASE: usize = 0x0800_4000;
/// The store's size: sectors 1 and 2.
pub const BYTES: usize = 2 * SECTOR_BYTES;
/// The number of the store's first sector.
const FIRST_SECTOR: u8 = 1;

const KEY1: u32 = 0x4567_0123;
const KEY2: u32 = 0xCDEF_89AB;
const OPTKEY1: u32 = 0x0819_2A3B;
const OPTKEY2: u32 = 0x4C5D_6E7F;

extern "C" {
    /// memory.x: the first byte of the store region, and one past its last.
    static __store_start: u8;
    static __store_end: u8;
}

/// A flash operation that failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlashError {
    /// Misaligned, or outside the store's sectors.
    Bounds,
    /// The controller stayed locked after the unlock keys.
    Locked,
    /// The controller reported an error (its status register's error bits).
    Controller(u32),
    /// Read back differently from what was erased or written.
    Verify,
}

impl NorFlashError for FlashError {
    fn kind(&self) -> NorFlashErrorKind {
        match self {
            FlashError::Bounds => NorFlashErrorKind::OutOfBounds,
            _ => NorFlashErrorKind::Other,
        }
    }
}

/// The store's two sectors, by offset from [`BASE`].
#[derive(Debug)]
pub struct StoreFlash {
    _owned: (),
}

static TAKEN: AtomicBool = AtomicBool::new(false);

/// The store's flash, the first time only (`None` after, or when memory.x and
/// [`BASE`]/[`BYTES`] disagree).
pub fn take() -> Option<StoreFlash> {
    if TAKEN.swap(true, Ordering::AcqRel) {
        return None;
    }
    let start = core::ptr::addr_of!(__store_start) as usize;
    let end = core::ptr::addr_of!(__store_end) as usize;
    (start == BASE && end.wrapping_sub(BASE) == BYTES).then_some(StoreFlash { _owned: () })
}

fn regs() -> &'static stm32f4xx_hal::pac::flash::RegisterBlock {
    // SAFETY: the flash controller's registers: the store (one `StoreFlash`)
    // and the brown-out check at boot, before it, are their only users.
    unsafe { &*FLASH::ptr() }
}

/// The status register's error bits: PGSERR, PGPERR, PGAERR, WRPERR, OPERR.
const SR_ERRORS: u32 = 0b1111_0010;

fn wait_idle() {
    while regs().sr().read().bsy().bit_is_set() {}
}

/// Runs `f` with the controller unlocked, then locks it again; its error bits
/// cleared before and checked after.
fn unlocked(f: impl FnOnce()) -> Result<(), FlashError> {
    let r = regs();
    wait_idle();
    r.sr().write(|w| unsafe { w.bits(SR_ERRORS) });
    if r.cr().read().lock().bit_is_set() {
        r.keyr().write(|w| unsafe { w.key().bits(KEY1) });
        r.keyr().write(|w| unsafe { w.key().bits(KEY2) });
        if r.cr().read().lock().bit_is_set() {
            return Err(FlashError::Locked);
        }
    }
    f();
    wait_idle();
    let errors = r.sr().read().bits() & SR_ERRORS;
    r.cr()
        .modify(|_, w| w.pg().clear_bit().ser().clear_bit().lock().set_bit());
    flush_data_cache();
    if errors != 0 {
        return Err(FlashError::Controller(errors));
    }
    Ok(())
}

/// The ART data cache may hold flash words from before an erase or a write
/// (RM0090 §3.5.2: reset it after changing flash): off, reset, on.
fn flush_data_cache() {
    let acr = regs().acr();
    let on = acr.read().dcen().bit_is_set();
    acr.modify(|_, w| w.dcen().clear_bit());
    acr.modify(|_, w| w.dcrst().set_bit());
    acr.modify(|_, w| w.dcrst().clear_bit());
    if on {
        acr.modify(|_, w| w.dcen().set_bit());
    }
}

fn in_store(offset: u32, len: usize) -> Option<usize> {
    let from = offset as usize;
    (from.checked_add(len)? <= BYTES).then_some(BASE + from)
}

impl ErrorType for StoreFlash {
    type Error = FlashError;
}

impl ReadNorFlash for StoreFlash {
    const READ_SIZE: usize = 1;
    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), FlashError> {
        let at = in_store(offset, bytes.len()).ok_or(FlashError::Bounds)?;
        for (i, b) in bytes.iter_mut().enumerate() {
            // SAFETY: within the store's sectors (checked), memory-mapped flash.
            *b = unsafe { core::ptr::read_volatile((at + i) as *const u8) };
        }
        Ok(())
    }
    fn capacity(&self) -> usize {
        BYTES
    }
}

/// Whether every word of `[at, at + len)` (flash addresses, in the store) reads
/// as `expect(word index)`.
fn reads(at: usize, len: usize, expect: impl Fn(usize) -> u32) -> bool {
    (0..len / 4).all(|i| {
        // SAFETY: within the store's sectors (the callers check), aligned.
        unsafe { core::ptr::read_volatile((at + 4 * i) as *const u32) == expect(i) }
    })
}

impl NorFlash for StoreFlash {
    const WRITE_SIZE: usize = 4;
    const ERASE_SIZE: usize = SECTOR_BYTES;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), FlashError> {
        let (f, t) = (from as usize, to as usize);
        if !(f.is_multiple_of(SECTOR_BYTES)
            && t.is_multiple_of(SECTOR_BYTES)
            && f <= t
            && t <= BYTES)
        {
            return Err(FlashError::Bounds);
        }
        for k in f / SECTOR_BYTES..t / SECTOR_BYTES {
            // Below 2 sectors: fits the 4-bit sector number.
            let sector = FIRST_SECTOR + k as u8;
            unlocked(|| {
                regs().cr().modify(|_, w| unsafe {
                    w.psize().psize32().ser().set_bit().snb().bits(sector)
                });
                regs().cr().modify(|_, w| w.strt().set_bit());
            })?;
            if !reads(BASE + k * SECTOR_BYTES, SECTOR_BYTES, |_| u32::MAX) {
                return Err(FlashError::Verify);
            }
        }
        Ok(())
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), FlashError> {
        let at = in_store(offset, bytes.len()).ok_or(FlashError::Bounds)?;
        if !(at.is_multiple_of(4) && bytes.len().is_multiple_of(4)) {
            return Err(FlashError::Bounds);
        }
        let word = |i: usize| {
            let mut w = [0u8; 4];
            if let Some(b) = bytes.get(4 * i..4 * i + 4) {
                w.copy_from_slice(b);
            }
            u32::from_le_bytes(w)
        };
        unlocked(|| {
            regs()
                .cr()
                .modify(|_, w| w.psize().psize32().pg().set_bit());
            for i in 0..bytes.len() / 4 {
                // SAFETY: a word of the store's sectors (checked above), with
                // PG set: the controller programs it.
                unsafe { core::ptr::write_volatile((at + 4 * i) as *mut u32, word(i)) };
                wait_idle();
            }
        })?;
        if !reads(at, bytes.len(), word) {
            return Err(FlashError::Verify);
        }
        Ok(())
    }
}

/// OPTCR's BOR_LEV field (bits 3:2) by RM0090 §3.9.10: 00 level 3, 01 level 2,
/// 10 level 1, 11 off (the factory setting). Read and written as bits: the
/// PAC's enumeration of the field (from its SVD) names them the other way round.
const BOR_LEV_SHIFT: u32 = 2;
const BOR_LEVEL_3: u32 = 0b00;

/// The brown-out reset threshold in force, mV: the low end of the supply range
/// of the option bytes' BOR level (RM0090: level 3 2.70–3.60 V, level 2
/// 2.40–2.70 V, level 1 2.10–2.40 V; 0: off, only the power-down reset near
/// 1.8 V). On the probe board a level other than 3 is programmed to 3 first:
/// below 2.7 V the flash may not be programmed at ×32, so the probe must stop
/// (held in reset) before the store can be written out of its range.
pub fn brown_out_level() -> u32 {
    let level = || (regs().optcr().read().bits() >> BOR_LEV_SHIFT) & 0b11;
    #[cfg(feature = "stm32f4")]
    if level() != BOR_LEVEL_3 {
        let r = regs();
        wait_idle();
        r.optkeyr().write(|w| unsafe { w.optkeyr().bits(OPTKEY1) });
        r.optkeyr().write(|w| unsafe { w.optkeyr().bits(OPTKEY2) });
        if r.optcr().read().optlock().bit_is_clear() {
            r.optcr().modify(|o, w| unsafe {
                w.bits((o.bits() & !(0b11 << BOR_LEV_SHIFT)) | (BOR_LEVEL_3 << BOR_LEV_SHIFT))
            });
            r.optcr().modify(|_, w| w.optstrt().set_bit());
            wait_idle();
            r.optcr().modify(|_, w| w.optlock().set_bit());
        }
    }
    #[cfg(not(feature = "stm32f4"))]
    let _ = (OPTKEY1, OPTKEY2);
    match level() {
        BOR_LEVEL_3 => 2700,
        0b01 => 2400,
        0b10 => 2100,
        _ => 0,
    }
}
