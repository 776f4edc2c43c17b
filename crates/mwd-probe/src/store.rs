//! The calibration store: the committed calibration blob in flash, so a probe
//! that loses power (at every pump-off, on turbine power) boots calibrated.
//!
//! It is sequential-storage's map over any board's `embedded-storage`
//! [`NorFlash`], holding one key: each commit appends a new record (a generation
//! counter, the commissioning flag and the blob) and the newest record whose
//! CRCs hold is the current one. A commit cut by a power loss at any byte leaves
//! the old record current (the new one fails its CRC); when a sector fills, the
//! current record is copied to the next one before the full one is erased, so
//! there is always a whole current record. Sectors are used in turn (wear
//! levelling), and no flash word is written twice between erases (the rule of
//! flash with ECC; the STM32F4 has none, but the store does not rely on it).
//!
//! sequential-storage's API is async; over a blocking flash driver its futures
//! never wait, so [`CalibrationStore`] polls each one once with a no-op waker
//! (no executor, no allocation): a future that did wait would be a driver that
//! is not blocking, reported as [`StoreFault::Flash`].
//!
//! Layout of a record's value (after sequential-storage's item header and the
//! one-byte key [`CALIBRATION_KEY`]): generation (`u32` LE), flags (`u8`, bit 0:
//! committed with the commissioning override), then the blob as uploaded.

use core::future::Future;
use core::ops::Range;
use core::pin::pin;
use core::task::{Context, Poll, Waker};
use embedded_storage::nor_flash::{
    ErrorType, NorFlash, NorFlashError, NorFlashErrorKind, ReadNorFlash,
};
use mwd_hal::link::StoreFault;
use sequential_storage::cache::{Cache, Uncached};
use sequential_storage::map::{MapConfig, MapStorage, SerializationError, Value};

use crate::server::BLOB_CAPACITY;

/// Bytes of the store's smallest erasable unit on the reference board: the
/// STM32F4's 16 KiB sectors 1 and 2 (sector 0 holds the vector table).
pub const STORE_SECTOR_SIZE: usize = 16 * 1024;
/// Sectors the store uses: sequential-storage's map keeps one free for the copy
/// before an erase, so two is the fewest.
pub const STORE_SECTORS: usize = 2;
/// Bytes of the store region: [`STORE_SECTORS`] × [`STORE_SECTOR_SIZE`].
pub const STORE_REGION_SIZE: usize = STORE_SECTORS * STORE_SECTOR_SIZE;
/// The write granularity the store assumes of the reference board, bytes (the
/// STM32F4 programs a 32-bit word at 2.7–3.6 V): each such word is written at
/// most once between erases.
pub const STORE_WRITE_SIZE: usize = 4;

/// The map key the calibration is stored under.
pub const CALIBRATION_KEY: u8 = 0xCA;

/// Bytes before the blob in a record's value: generation and flags.
const VALUE_HEADER: usize = 5;
/// Flag bit: committed with the commissioning override.
const FLAG_COMMISSIONED: u8 = 1;

/// The store's working buffer: key, value header and the largest blob, rounded
/// up to the widest flash word sequential-storage supports (32 bytes).
pub const STORE_BUFFER_LEN: usize = (1 + VALUE_HEADER + BLOB_CAPACITY).next_multiple_of(32);

/// A stored calibration, as read back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stored<'a> {
    /// The commit counter of the record (1 the first commit to an erased store).
    pub generation: u32,
    /// Committed with the commissioning override (its probe id was not the
    /// serial), so boot takes it as the upload was taken.
    pub commissioned: bool,
    /// The blob, as uploaded (signature block included).
    pub blob: &'a [u8],
}

/// What a [`crate::ProbeServer`] needs of a calibration store (object-safe, so
/// the server is not generic over the board's flash type).
pub trait BlobStore {
    /// The newest committed calibration (`None`: nothing committed).
    fn load(&mut self) -> Result<Option<Stored<'_>>, StoreFault>;
    /// Stores `blob` as the new current calibration; returns its generation.
    /// On an error the previous calibration stays current.
    fn commit(&mut self, blob: &[u8], commissioned: bool) -> Result<u32, StoreFault>;
}

/// The record's value as sequential-storage serializes it.
struct Record<'a>(Stored<'a>);

impl<'a> Value<'a> for Record<'a> {
    fn serialize_into(&self, buffer: &mut [u8]) -> Result<usize, SerializationError> {
        let s = &self.0;
        let len = VALUE_HEADER + s.blob.len();
        let out = buffer
            .get_mut(..len)
            .ok_or(SerializationError::BufferTooSmall)?;
        let (head, blob) = out.split_at_mut(VALUE_HEADER);
        let flags = if s.commissioned { FLAG_COMMISSIONED } else { 0 };
        let g = s.generation.to_le_bytes();
        head.copy_from_slice(&[g[0], g[1], g[2], g[3], flags]);
        blob.copy_from_slice(s.blob);
        Ok(len)
    }

    fn deserialize_from(buffer: &'a [u8]) -> Result<(Self, usize), SerializationError> {
        let (head, blob) = buffer
            .split_first_chunk::<VALUE_HEADER>()
            .ok_or(SerializationError::InvalidFormat)?;
        let [a, b, c, d, flags] = *head;
        Ok((
            Record(Stored {
                generation: u32::from_le_bytes([a, b, c, d]),
                commissioned: flags & FLAG_COMMISSIONED != 0,
                blob,
            }),
            buffer.len(),
        ))
    }
}

/// A blocking [`NorFlash`] as sequential-storage's async one: every call
/// completes before it returns, so its future is ready at the first poll.
///
/// It reads in whole write words: sequential-storage decides whether a sector
/// is open or closed from the first and last `READ_SIZE` bytes of its state
/// words, and a state word whose write a power cut tore holds its marker in its
/// first bytes only. Read a byte at a time, the last byte of such a word is
/// still erased, so the store would take the word for unwritten and write it a
/// second time; read whole, it is marked (the power-cut test finds the word
/// written twice otherwise).
struct Blocking<F>(F);

impl<F: ErrorType> embedded_storage_async::nor_flash::ErrorType for Blocking<F> {
    type Error = F::Error;
}

impl<F: NorFlash> embedded_storage_async::nor_flash::ReadNorFlash for Blocking<F> {
    const READ_SIZE: usize = F::WRITE_SIZE;
    async fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        self.0.read(offset, bytes)
    }
    fn capacity(&self) -> usize {
        self.0.capacity()
    }
}

impl<F: NorFlash> embedded_storage_async::nor_flash::NorFlash for Blocking<F> {
    const WRITE_SIZE: usize = F::WRITE_SIZE;
    const ERASE_SIZE: usize = F::ERASE_SIZE;
    async fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        self.0.erase(from, to)
    }
    async fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        self.0.write(offset, bytes)
    }
}

/// Runs `f` to completion without an executor: polled once, it must be ready
/// (it is, over [`Blocking`]); `None` if it was not.
fn run<F: Future>(f: F) -> Option<F::Output> {
    let mut f = pin!(f);
    match f.as_mut().poll(&mut Context::from_waker(Waker::noop())) {
        Poll::Ready(v) => Some(v),
        Poll::Pending => None,
    }
}

fn fault<E>(e: sequential_storage::Error<E>) -> StoreFault {
    use sequential_storage::Error as E;
    match e {
        E::Storage { .. } => StoreFault::Flash,
        E::FullStorage => StoreFault::Full,
        E::BufferTooBig | E::BufferTooSmall(_) | E::ItemTooBig => StoreFault::Layout,
        // Corrupted, a logic bug, a record that does not decode.
        _ => StoreFault::Corrupted,
    }
}

/// No RAM cache: the store is read once at boot and written rarely.
type NoCache = Cache<Uncached, Uncached, Uncached, u8>;

/// The calibration store on `F`'s flash, in a range of whole sectors.
pub struct CalibrationStore<F: NorFlash> {
    map: MapStorage<u8, Blocking<F>, NoCache>,
    buffer: Buffer,
}

/// The working buffer, word-aligned for drivers that need it.
#[repr(align(32))]
struct Buffer([u8; STORE_BUFFER_LEN]);

impl<F: NorFlash> core::fmt::Debug for CalibrationStore<F> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("CalibrationStore")
    }
}

impl<F: NorFlash> CalibrationStore<F> {
    /// The store on `flash` in `range` (byte offsets in the flash, at sector
    /// boundaries, two sectors or more, each sector able to hold the largest
    /// record); [`StoreFault::Layout`] otherwise.
    pub fn new(flash: F, range: Range<u32>) -> Result<Self, StoreFault> {
        let config = MapConfig::try_new(range.clone()).map_err(|_| StoreFault::Layout)?;
        let overhead = MapStorage::<u8, Blocking<F>, NoCache>::item_overhead_size() as usize;
        // A sector's two state words, and the largest record rounded to words.
        let record = (overhead + 1 + VALUE_HEADER + BLOB_CAPACITY).next_multiple_of(F::WRITE_SIZE);
        if F::ERASE_SIZE < record + 2 * F::WRITE_SIZE
            || F::WRITE_SIZE > 32
            || !F::WRITE_SIZE.is_multiple_of(F::READ_SIZE)
            || usize::try_from(range.end).map_or(true, |end| end > flash.capacity())
        {
            return Err(StoreFault::Layout);
        }
        Ok(Self {
            map: MapStorage::new(Blocking(flash), config, Cache::new_uncached()),
            buffer: Buffer([0; STORE_BUFFER_LEN]),
        })
    }

    /// The flash back (the store holds no state of its own besides it).
    pub fn into_flash(self) -> F {
        self.map.destroy().0 .0
    }

    /// Erases the whole store (every record).
    pub fn erase_all(&mut self) -> Result<(), StoreFault> {
        run(self.map.erase_all())
            .ok_or(StoreFault::Flash)?
            .map_err(fault)
    }

    /// The generation of the newest record (0: none).
    fn current_generation(&mut self) -> Result<u32, StoreFault> {
        let got = run(self
            .map
            .fetch_item::<Record<'_>>(&mut self.buffer.0, &CALIBRATION_KEY))
        .ok_or(StoreFault::Flash)?
        .map_err(fault)?;
        Ok(got.map_or(0, |r| r.0.generation))
    }
}

impl<F: NorFlash> BlobStore for CalibrationStore<F> {
    fn load(&mut self) -> Result<Option<Stored<'_>>, StoreFault> {
        let got = run(self
            .map
            .fetch_item::<Record<'_>>(&mut self.buffer.0, &CALIBRATION_KEY))
        .ok_or(StoreFault::Flash)?
        .map_err(fault)?;
        Ok(got.map(|r| r.0))
    }

    fn commit(&mut self, blob: &[u8], commissioned: bool) -> Result<u32, StoreFault> {
        if blob.is_empty() || blob.len() > BLOB_CAPACITY {
            return Err(StoreFault::Layout);
        }
        let generation = self.current_generation()?.saturating_add(1);
        let record = Record(Stored {
            generation,
            commissioned,
            blob,
        });
        run(self
            .map
            .store_item(&mut self.buffer.0, &CALIBRATION_KEY, &record))
        .ok_or(StoreFault::Flash)?
        .map_err(fault)?;
        Ok(generation)
    }
}

/// A flash error of [`MemoryFlash`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemoryFlashError {
    /// Misaligned or out of bounds.
    Bounds,
    /// A write to a word that is not erased (the word was written since its
    /// sector's last erase).
    NotErased,
}

impl NorFlashError for MemoryFlashError {
    fn kind(&self) -> NorFlashErrorKind {
        match self {
            MemoryFlashError::Bounds => NorFlashErrorKind::OutOfBounds,
            MemoryFlashError::NotErased => NorFlashErrorKind::Other,
        }
    }
}

/// NOR flash rules over bytes in memory, with sectors of `SECTOR` bytes and
/// words of [`STORE_WRITE_SIZE`]: erase sets a sector to `0xFF`, and a write to a
/// word that is not all `0xFF` is refused. For a flash image made on the host
/// ([`image`]) and for boards whose store region is memory-mapped RAM (QEMU's).
#[derive(Debug)]
pub struct MemoryFlash<'a, const SECTOR: usize> {
    bytes: &'a mut [u8],
}

impl<'a, const SECTOR: usize> MemoryFlash<'a, SECTOR> {
    /// Flash over `bytes` (its length a whole number of sectors, or it is
    /// `None`).
    pub fn new(bytes: &'a mut [u8]) -> Option<Self> {
        (SECTOR > 0 && bytes.len().is_multiple_of(SECTOR)).then_some(Self { bytes })
    }
}

impl<const SECTOR: usize> ErrorType for MemoryFlash<'_, SECTOR> {
    type Error = MemoryFlashError;
}

impl<const SECTOR: usize> ReadNorFlash for MemoryFlash<'_, SECTOR> {
    const READ_SIZE: usize = 1;
    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        let from = offset as usize;
        let src = self
            .bytes
            .get(from..from + bytes.len())
            .ok_or(MemoryFlashError::Bounds)?;
        bytes.copy_from_slice(src);
        Ok(())
    }
    fn capacity(&self) -> usize {
        self.bytes.len()
    }
}

impl<const SECTOR: usize> NorFlash for MemoryFlash<'_, SECTOR> {
    const WRITE_SIZE: usize = STORE_WRITE_SIZE;
    const ERASE_SIZE: usize = SECTOR;
    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        let (from, to) = (from as usize, to as usize);
        if !(from.is_multiple_of(SECTOR) && to.is_multiple_of(SECTOR)) {
            return Err(MemoryFlashError::Bounds);
        }
        self.bytes
            .get_mut(from..to)
            .ok_or(MemoryFlashError::Bounds)?
            .fill(0xFF);
        Ok(())
    }
    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        let from = offset as usize;
        if !(from.is_multiple_of(STORE_WRITE_SIZE) && bytes.len().is_multiple_of(STORE_WRITE_SIZE))
        {
            return Err(MemoryFlashError::Bounds);
        }
        let dst = self
            .bytes
            .get_mut(from..from + bytes.len())
            .ok_or(MemoryFlashError::Bounds)?;
        if dst.iter().any(|b| *b != 0xFF) {
            return Err(MemoryFlashError::NotErased);
        }
        dst.copy_from_slice(bytes);
        Ok(())
    }
}

/// Writes the bytes of a store region of `region.len()` bytes (whole sectors of
/// `SECTOR` bytes, words of [`STORE_WRITE_SIZE`]) holding one committed blob,
/// generation 1: an image to preload a board's flash with (QEMU's
/// `-device loader`). Returns the generation.
pub fn image<const SECTOR: usize>(
    region: &mut [u8],
    blob: &[u8],
    commissioned: bool,
) -> Result<u32, StoreFault> {
    region.fill(0xFF);
    let len = u32::try_from(region.len()).map_err(|_| StoreFault::Layout)?;
    let flash = MemoryFlash::<SECTOR>::new(region).ok_or(StoreFault::Layout)?;
    let mut store = CalibrationStore::new(flash, 0..len)?;
    store.commit(blob, commissioned)
}
