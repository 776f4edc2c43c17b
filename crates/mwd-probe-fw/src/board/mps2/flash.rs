//! The calibration store's flash: a region of mps2-an386's code SSRAM (memory.x's
//! `STORE`, outside every section the image loads), driven with the rules of the
//! STM32F4's NOR flash by `mwd_probe::store::MemoryFlash` (an erased word reads
//! 0xFF, a word is written once between erases: a write into a word that is not
//! erased is refused and writes nothing; erasing goes by whole 16 KiB sectors),
//! so the store code a real probe runs over its flash driver is what runs here.
//!
//! QEMU loads nothing into the region, so it keeps what the store wrote across a
//! system reset (QEMU copies the image and every `-device loader` blob in again
//! at a reset, and only those). A loader blob at [`BASE`] stands for a flash
//! programmed before the probe was powered (a calibration committed in the
//! shop). QEMU's RAM starts at zero, which an erased NOR part never reads, so a
//! region that is zero throughout at boot is taken for the factory's erased
//! state and erased ([`take`]).

use core::sync::atomic::{AtomicBool, Ordering};
use mwd_probe::store::MemoryFlash;

extern "C" {
    /// memory.x: the first byte of the store region, and one past its last.
    static mut __store_start: u8;
    static __store_end: u8;
}

/// The erase sector: the STM32F4's small sectors (16 KiB), as the store assumes
/// (`mwd_probe::store::STORE_SECTOR_SIZE`).
pub const SECTOR_BYTES: usize = mwd_probe::store::STORE_SECTOR_SIZE;
/// Where the region starts (memory.x's `STORE`); a `-device loader` image of the
/// store goes here.
pub const BASE: usize = 0x0020_0000;
/// The region's size: four sectors (the store needs two; four halve the wear).
pub const BYTES: usize = 4 * SECTOR_BYTES;

/// The store region's flash.
pub type StoreFlash = MemoryFlash<'static, SECTOR_BYTES>;

static TAKEN: AtomicBool = AtomicBool::new(false);

/// The region as flash, the first time only (`None` after, or when memory.x and
/// [`BASE`]/[`BYTES`] disagree: a loader image made for BASE must land in it).
/// A region that is zero throughout (QEMU's RAM never programmed) is erased
/// first.
pub fn take() -> Option<StoreFlash> {
    if TAKEN.swap(true, Ordering::AcqRel) {
        return None;
    }
    let start = core::ptr::addr_of_mut!(__store_start);
    let end = core::ptr::addr_of!(__store_end) as usize;
    if start as usize != BASE || end.wrapping_sub(BASE) != BYTES {
        return None;
    }
    // SAFETY: memory.x reserves [BASE, BASE + BYTES) for the store: no section
    // and no other code touches it, and `TAKEN` hands it out once.
    let region: &'static mut [u8] = unsafe { core::slice::from_raw_parts_mut(start, BYTES) };
    if region.iter().all(|b| *b == 0) {
        region.fill(0xFF);
    }
    MemoryFlash::new(region)
}
