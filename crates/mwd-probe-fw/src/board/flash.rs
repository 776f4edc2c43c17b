//! The calibration store's flash: a region of mps2-an386's code SSRAM (memory.x's
//! `STORE`, outside every section the image loads) driven with the rules of the
//! STM32F4's NOR flash, so that the store code a real probe runs is what runs
//! here: an erased word reads 0xFF, a word is written once between erases (a
//! write into a word that is not erased is refused, and nothing of it is written),
//! and erasing goes by whole sectors.
//!
//! QEMU loads nothing into the region, so it survives a system reset (QEMU copies
//! the image and every `-device loader` blob again at a reset, and only those).
//! A loader blob at [`BASE`] stands for a flash programmed before the probe was
//! powered (a calibration committed in the shop); QEMU's RAM starts at zero, which
//! an erased NOR part never reads, so a region that is zero throughout at boot
//! is taken for the factory's erased state and erased ([`StoreFlash::take`]).

use core::sync::atomic::{AtomicBool, Ordering};
use embedded_storage::nor_flash::{
    check_erase, check_read, check_write, ErrorType, NorFlash, NorFlashError, NorFlashErrorKind,
    ReadNorFlash,
};

extern "C" {
    /// memory.x: the first byte of the store region, and one past its last.
    static __store_start: u8;
    static __store_end: u8;
}

/// The erase sector: the STM32F4's small sectors (16 KiB).
pub const SECTOR_BYTES: usize = 16 * 1024;
/// The programming unit: a word (the STM32F4 at 2.7–3.6 V programs 32 bits at
/// a time).
pub const WORD_BYTES: usize = 4;
/// Where the region starts (memory.x's `STORE`); a `-device loader` image of the
/// store goes here.
pub const BASE: usize = 0x0020_0000;
/// The region's size: four sectors.
pub const BYTES: usize = 4 * SECTOR_BYTES;

/// Why the flash refused an operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlashError {
    /// The offset or length is not a multiple of the unit the operation needs.
    NotAligned,
    /// Past the region's end.
    OutOfBounds,
    /// A write into a word that is not erased (NOR flash clears bits only).
    NotErased {
        /// The word's offset in the region.
        offset: u32,
    },
}

impl NorFlashError for FlashError {
    fn kind(&self) -> NorFlashErrorKind {
        match self {
            FlashError::NotAligned => NorFlashErrorKind::NotAligned,
            FlashError::OutOfBounds => NorFlashErrorKind::OutOfBounds,
            FlashError::NotErased { .. } => NorFlashErrorKind::Other,
        }
    }
}

impl From<NorFlashErrorKind> for FlashError {
    fn from(kind: NorFlashErrorKind) -> Self {
        match kind {
            NorFlashErrorKind::NotAligned => FlashError::NotAligned,
            _ => FlashError::OutOfBounds,
        }
    }
}

/// The store region, owned (one per image: [`StoreFlash::take`]).
pub struct StoreFlash {
    base: *mut u8,
}

static TAKEN: AtomicBool = AtomicBool::new(false);

impl StoreFlash {
    /// The region, the first time only; a region that is zero throughout (QEMU's
    /// RAM never programmed) is erased first.
    pub fn take() -> Option<Self> {
        if TAKEN.swap(true, Ordering::AcqRel) {
            return None;
        }
        // Linker symbols, used for their addresses only.
        let (start, end) = (
            core::ptr::addr_of!(__store_start) as usize,
            core::ptr::addr_of!(__store_end) as usize,
        );
        // memory.x and this module agree on where the region is (a loader image
        // made for BASE must land in it).
        if start != BASE || end.wrapping_sub(start) != BYTES {
            return None;
        }
        let mut flash = Self {
            base: start as *mut u8,
        };
        if (0..BYTES / WORD_BYTES).all(|w| flash.word(w) == 0) {
            flash.fill(0, BYTES, 0xFF);
        }
        Some(flash)
    }

    fn word(&self, index: usize) -> u32 {
        // SAFETY: `index` < BYTES / WORD_BYTES: a word of the region, which this
        // driver alone touches (aligned: BASE is).
        unsafe { (self.base as *const u32).add(index).read_volatile() }
    }

    fn fill(&mut self, from: usize, to: usize, value: u8) {
        for i in from..to {
            // SAFETY: from ≤ i < to ≤ BYTES, checked by the callers.
            unsafe { self.base.add(i).write_volatile(value) };
        }
    }
}

impl ErrorType for StoreFlash {
    type Error = FlashError;
}

impl ReadNorFlash for StoreFlash {
    const READ_SIZE: usize = 1;

    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), FlashError> {
        check_read(self, offset, bytes.len())?;
        for (i, b) in bytes.iter_mut().enumerate() {
            // SAFETY: check_read: offset + len ≤ BYTES.
            *b = unsafe { self.base.add(offset as usize + i).read_volatile() };
        }
        Ok(())
    }

    fn capacity(&self) -> usize {
        BYTES
    }
}

impl NorFlash for StoreFlash {
    const WRITE_SIZE: usize = WORD_BYTES;
    const ERASE_SIZE: usize = SECTOR_BYTES;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), FlashError> {
        check_erase(self, from, to)?;
        self.fill(from as usize, to as usize, 0xFF);
        Ok(())
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), FlashError> {
        check_write(self, offset, bytes.len())?;
        let first = offset as usize / WORD_BYTES;
        // Every word erased, or nothing written.
        for w in first..first + bytes.len() / WORD_BYTES {
            if self.word(w) != u32::MAX {
                return Err(FlashError::NotErased {
                    offset: (w * WORD_BYTES) as u32,
                });
            }
        }
        for (i, b) in bytes.iter().enumerate() {
            // SAFETY: check_write: offset + len ≤ BYTES.
            unsafe { self.base.add(offset as usize + i).write_volatile(*b) };
        }
        Ok(())
    }
}
