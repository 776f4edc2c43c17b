//! The calibration store: the committed calibration blob in flash, so a probe
//! that loses power (at every pump-off, on turbine power) boots calibrated.
//!
//! A log of records over two or more sectors of any board's `embedded-storage`
//! [`NorFlash`]: a commit appends a record (a generation counter, the
//! commissioning flag and the serial it was given on, and the blob, each part
//! CRC-checked) to the sector holding the current one, or, when that sector is
//! full, erases the next sector in turn, writes it there, and then closes the
//! sector it left (its last word programmed). The current calibration is the
//! valid record of the highest generation. No flash word is written twice
//! between erases (the rule of flash with ECC; the STM32F4 has none, but the
//! store does not rely on it): a record goes only where every byte reads erased,
//! after the last record whose header is intact, and a sector whose next header
//! is torn takes no more.
//!
//! A power cut and later damage leave different marks, and the store tells them
//! apart, because falling back to an older calibration is right after the one
//! but wrong after the other:
//! - A commit cut short at any byte leaves the old record current: the new
//!   record's commit word (written last) still reads erased, or its header write
//!   stopped with every byte after it erased, or the sector being erased holds
//!   no current record.
//! - A record that was committed (its commit word programmed, so its CRC was
//!   written whole before) and no longer verifies, if its generation is above
//!   the best valid one; or a bad header followed by written bytes in the best
//!   record's sector (a blob was written after that header, so the header was
//!   whole); or a closed best sector (its successor was committed, and its newest
//!   record cannot be read); or, with no valid record at all, any flash that is
//!   neither erased nor torn records (zeros, random bytes, another program's
//!   data, and also what a cut-short erase of an uncommitted store leaves): the
//!   store is [`StoreFault::Corrupted`], and the probe boots uncalibrated
//!   instead of running an older calibration than the last one committed.
//!   Damage in a sector the wrap left behind (all its records older than the
//!   best) is not newer and does not count. The next commit writes to a freshly
//!   erased sector (all of them when no record is valid) with a generation above
//!   every committed header, which clears it.
//!
//! A commit whose generation would pass `u32::MAX` is refused as
//! [`StoreFault::Full`]: four billion commits do not happen, so it means a
//! record of that generation was written by something else; erasing the store
//! (recommissioning the probe) clears it. The store does not restart at 1 by
//! itself: that takes erasing the current record's sector, which a power cut
//! could leave with no valid record.
//!
//! Hand-written rather than sequential-storage's map, measured in the QEMU
//! serving image with a store attached: the map (and its async state machines)
//! added 8.9 KB of flash, 1 KB of RAM for its record buffer, about 0.8 KB for a
//! commit's future on the stack, and panic paths (its indexing, and the resumed-
//! after-completion checks of every `async fn`) to an image that has none; this
//! store adds 3.3 KB of flash and no buffer (it reads and CRCs in 32-byte
//! pieces and writes the blob from the caller's buffer), no panic path, and
//! wears the sectors as little (one erase per sector-full of records: 0.031
//! erases a commit of the fixtures' blobs).
//!
//! Record layout (format 2), from a sector's first byte, each field padded with
//! `0xFF` to the record alignment `W` (the flash's write size, at least 4
//! bytes):
//!
//! | bytes | field |
//! |---|---|
//! | 4 | magic `b"MWDC"` (no byte `0xFF`: a header whose write began is never taken for erased) |
//! | 4 | generation, `u32` LE (1 the first commit to an erased store) |
//! | 2 | blob length, `u16` LE (1…[`BLOB_CAPACITY`]) |
//! | 1 | flags: bit 0 committed with the commissioning override |
//! | 1 | record format (2) |
//! | 4 | commissioned on: CRC-32 of the probe serial the override was given on (0 without it) |
//! | 4 | CRC-32 of the 16 bytes above |
//! | n | the blob, then `0xFF` to `W` |
//! | 4 | CRC-32 of the header and the blob |
//! | 4 | commit word, `0x00000000` (written last: the commit point) |
//!
//! A sector's last `W` bytes are its close word: `0x00000000` once the next
//! sector holds a committed record; no record reaches into it.

use core::ops::Range;
use embedded_storage::nor_flash::{
    ErrorType, NorFlash, NorFlashError, NorFlashErrorKind, ReadNorFlash,
};
use mwd_core::crc32::Crc32;
use mwd_hal::link::StoreFault;

use crate::blob_buffers::BLOB_CAPACITY;

/// Bytes of the store's smallest erasable unit on the reference board: the
/// STM32F4's 16 KiB sectors 1 and 2 (sector 0 holds the vector table).
pub const STORE_SECTOR_SIZE: usize = 16 * 1024;
/// Sectors the store uses on the reference board (two is the fewest: a commit
/// erases a sector other than the current record's).
pub const STORE_SECTORS: usize = 2;
/// Bytes of the store region: [`STORE_SECTORS`] × [`STORE_SECTOR_SIZE`].
pub const STORE_REGION_SIZE: usize = STORE_SECTORS * STORE_SECTOR_SIZE;
/// The write granularity the store assumes of the reference board, bytes (the
/// STM32F4 programs a 32-bit word at 2.7–3.6 V): each such word is written at
/// most once between erases.
pub const STORE_WRITE_SIZE: usize = 4;

/// A record's first word.
pub const RECORD_MAGIC: [u8; 4] = *b"MWDC";
/// The record format [`CalibrationStore`] writes.
const RECORD_FORMAT: u8 = 2;
/// Bytes of a record's header: magic, generation, length, flags, format,
/// commissioned-on serial CRC, header CRC.
const HEADER_LEN: usize = 20;
/// Bytes of the header the header CRC covers.
const HEADER_FIELDS: usize = 16;
/// Bytes of a record's closing CRC.
const CRC_LEN: usize = 4;
/// Bytes of a record's commit word, and of a sector's close word.
const MARK_LEN: usize = 4;
/// Flag bit: committed with the commissioning override.
const FLAG_COMMISSIONED: u8 = 1;
/// The widest record alignment: the largest flash write unit supported.
const MAX_ALIGN: usize = 32;
/// Bytes read at a time (on the stack).
const PIECE: usize = 32;

/// What [`BlobStore::load`] found: the blob itself is in the caller's buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stored {
    /// The commit counter of the record (1 the first commit to an erased store).
    pub generation: u32,
    /// Committed with the commissioning override (its probe id was not the
    /// serial): the CRC-32 of the serial it was given on, so boot takes it as
    /// the upload was taken on that probe only.
    pub commissioned_on: Option<u32>,
    /// The blob's length, bytes.
    pub len: usize,
}

/// The CRC-32 of a probe serial, as [`Stored::commissioned_on`] holds it.
pub fn serial_crc(serial: &str) -> u32 {
    Crc32::checksum(serial.as_bytes())
}

/// What a [`crate::ProbeServer`] needs of a calibration store (object-safe, so
/// the server is not generic over the board's flash type).
pub trait BlobStore {
    /// Reads the newest committed calibration into `into` (`None`: nothing
    /// committed); [`StoreFault::Layout`] if it does not fit,
    /// [`StoreFault::Corrupted`] if a committed record newer than any valid
    /// one is damaged.
    fn load(&mut self, into: &mut [u8]) -> Result<Option<Stored>, StoreFault>;
    /// Stores `blob` as the new current calibration (`commissioned_on`: the
    /// serial of the probe that took it with the commissioning override);
    /// returns its generation. On an error the previous calibration stays
    /// current, or, if the error came after the commit point, the new one.
    fn commit(&mut self, blob: &[u8], commissioned_on: Option<&str>) -> Result<u32, StoreFault>;
}

/// A valid record found by a scan.
#[derive(Debug, Clone, Copy)]
struct Found {
    generation: u32,
    flags: u8,
    owner: u32,
    len: usize,
    /// The blob's flash offset.
    blob_at: u32,
    sector: usize,
}

/// What a sector holds.
#[derive(Debug, Clone, Copy, Default)]
struct Scan {
    /// Its newest valid record.
    newest: Option<Found>,
    /// Where the next record may go (`None`: a torn or foreign header ends it).
    free_at: Option<u32>,
    /// The highest generation of a committed record, valid or damaged.
    top: Option<u32>,
    /// The highest generation of a committed record that no longer verifies.
    damaged: Option<u32>,
    /// A bad header followed by written bytes.
    junk: bool,
    /// Its close word is programmed.
    closed: bool,
}

/// What the whole store holds.
#[derive(Debug, Clone, Copy)]
struct State {
    /// The valid record of the highest generation.
    best: Option<Found>,
    /// Where the next record may go in its sector (sector 0 when there is none).
    free: Option<u32>,
    /// The highest generation of a committed record.
    top: Option<u32>,
    /// Damage that may be newer than `best`.
    corrupted: bool,
}

/// The calibration store on `F`'s flash, in a range of whole sectors.
#[derive(Debug)]
pub struct CalibrationStore<F: NorFlash> {
    flash: F,
    start: u32,
    sectors: usize,
}

fn flash_fault<E>(_: E) -> StoreFault {
    StoreFault::Flash
}

fn max(a: Option<u32>, b: Option<u32>) -> Option<u32> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

impl<F: NorFlash> CalibrationStore<F> {
    /// The record alignment: the flash's write unit, at least 4 bytes.
    const ALIGN: usize = if F::WRITE_SIZE > 4 { F::WRITE_SIZE } else { 4 };

    /// The store on `flash` in `range` (byte offsets in the flash, at sector
    /// boundaries, two sectors or more, each able to hold the largest record
    /// and its close word; a write size that is a power of two up to 32 bytes);
    /// [`StoreFault::Layout`] otherwise.
    pub fn new(flash: F, range: Range<u32>) -> Result<Self, StoreFault> {
        let sector = F::ERASE_SIZE;
        let len = range
            .end
            .checked_sub(range.start)
            .ok_or(StoreFault::Layout)? as usize;
        let fits = Self::record_len(BLOB_CAPACITY).is_some_and(|r| r + Self::ALIGN <= sector);
        if sector == 0
            || !fits
            || !F::WRITE_SIZE.is_power_of_two()
            || F::WRITE_SIZE > MAX_ALIGN
            || !(4 % F::READ_SIZE == 0 || F::READ_SIZE.is_multiple_of(4) && F::READ_SIZE <= PIECE)
            || !(range.start as usize).is_multiple_of(sector)
            || !len.is_multiple_of(sector)
            || len / sector < 2
            || range.end as usize > flash.capacity()
        {
            return Err(StoreFault::Layout);
        }
        Ok(Self {
            flash,
            start: range.start,
            sectors: len / sector,
        })
    }

    /// The flash back.
    pub fn into_flash(self) -> F {
        self.flash
    }

    /// Bytes of the record of a blob of `len` bytes.
    fn record_len(len: usize) -> Option<usize> {
        let a = Self::ALIGN;
        Some(
            HEADER_LEN.next_multiple_of(a)
                + len.checked_next_multiple_of(a)?
                + CRC_LEN.next_multiple_of(a)
                + MARK_LEN.next_multiple_of(a),
        )
    }

    fn sector_start(&self, sector: usize) -> u32 {
        self.start + (sector * F::ERASE_SIZE) as u32
    }

    /// Where a sector's close word is: records end before it.
    fn close_at(&self, sector: usize) -> u32 {
        self.sector_start(sector) + (F::ERASE_SIZE - Self::ALIGN) as u32
    }

    /// Erases every sector of the store.
    pub fn erase_all(&mut self) -> Result<(), StoreFault> {
        let end = self.sector_start(self.sectors);
        self.flash.erase(self.start, end).map_err(flash_fault)
    }

    /// Feeds `len` bytes of flash from `at` to `f`, a piece at a time.
    fn read_pieces(
        &mut self,
        mut at: u32,
        len: usize,
        mut f: impl FnMut(&[u8]),
    ) -> Result<(), StoreFault> {
        let mut buf = [0u8; PIECE];
        let mut left = len;
        while left > 0 {
            let n = left.min(PIECE);
            // Whole read units: the tail piece read whole, its extra bytes unused.
            let whole = n.next_multiple_of(F::READ_SIZE).min(PIECE);
            let piece = buf.get_mut(..whole).ok_or(StoreFault::Layout)?;
            self.flash.read(at, piece).map_err(flash_fault)?;
            f(piece.get(..n).unwrap_or(&[]));
            at += n as u32;
            left -= n;
        }
        Ok(())
    }

    /// Every byte of `len` from `at` reads erased.
    fn erased(&mut self, at: u32, len: usize) -> Result<bool, StoreFault> {
        let mut all = true;
        self.read_pieces(at, len, |p| all &= p.iter().all(|&b| b == 0xFF))?;
        Ok(all)
    }

    /// The records of one sector, in order.
    fn scan(&mut self, sector: usize) -> Result<Scan, StoreFault> {
        let base = self.sector_start(sector);
        let end = self.close_at(sector);
        let mut scan = Scan {
            closed: !self.erased(end, Self::ALIGN)?,
            ..Scan::default()
        };
        let mut at = base;
        let header_room = HEADER_LEN.next_multiple_of(Self::ALIGN) as u32;
        loop {
            if at + header_room > end {
                return Ok(scan);
            }
            let mut h = [0u8; HEADER_LEN];
            self.read_pieces(at, HEADER_LEN, |p| {
                if let Some(d) = h.get_mut(..p.len()) {
                    d.copy_from_slice(p);
                }
            })?;
            if h.iter().all(|&b| b == 0xFF) {
                // The end of the log: a commit writes nothing past its record.
                scan.free_at = Some(at);
                scan.junk = !self.erased(at, (end - at) as usize)?;
                return Ok(scan);
            }
            let [m0, m1, m2, m3, g0, g1, g2, g3, l0, l1, flags, format, o0, o1, o2, o3, c0, c1, c2, c3] =
                h;
            let len = usize::from(u16::from_le_bytes([l0, l1]));
            let header_ok = [m0, m1, m2, m3] == RECORD_MAGIC
                && format == RECORD_FORMAT
                && Crc32::checksum(h.get(..HEADER_FIELDS).unwrap_or(&[]))
                    == u32::from_le_bytes([c0, c1, c2, c3]);
            let record = Self::record_len(len)
                .map(|r| r as u32)
                .filter(|r| at + r <= end);
            let (true, Some(record)) = (header_ok && (1..=BLOB_CAPACITY).contains(&len), record)
            else {
                // Torn (every byte after its written part erased) or damaged
                // (a blob was written after it): nothing after it can be
                // trusted, nor written.
                let after = at + header_room;
                scan.junk = !self.erased(after, (end - after) as usize)?;
                return Ok(scan);
            };
            let blob_at = at + header_room;
            let generation = u32::from_le_bytes([g0, g1, g2, g3]);
            match self.record_state(&h, blob_at, len)? {
                Record::Torn => {}
                Record::Damaged => {
                    scan.top = max(scan.top, Some(generation));
                    scan.damaged = max(scan.damaged, Some(generation));
                }
                Record::Valid => {
                    scan.top = max(scan.top, Some(generation));
                    if scan.newest.is_none_or(|n| generation > n.generation) {
                        scan.newest = Some(Found {
                            generation,
                            flags,
                            owner: u32::from_le_bytes([o0, o1, o2, o3]),
                            len,
                            blob_at,
                            sector,
                        });
                    }
                }
            }
            at += record;
        }
    }

    /// Whether the record whose header is `h` was committed, and verifies.
    fn record_state(
        &mut self,
        h: &[u8; HEADER_LEN],
        blob_at: u32,
        len: usize,
    ) -> Result<Record, StoreFault> {
        let crc_at = blob_at + len.next_multiple_of(Self::ALIGN) as u32;
        let commit_at = crc_at + CRC_LEN.next_multiple_of(Self::ALIGN) as u32;
        if self.erased(commit_at, Self::ALIGN)? {
            return Ok(Record::Torn);
        }
        let mut crc = Crc32::new();
        crc.update_slice(h);
        self.read_pieces(blob_at, len, |p| crc.update_slice(p))?;
        let mut stored = [0u8; CRC_LEN];
        self.read_pieces(crc_at, CRC_LEN, |p| {
            if let Some(d) = stored.get_mut(..p.len()) {
                d.copy_from_slice(p);
            }
        })?;
        Ok(if crc.finish() == u32::from_le_bytes(stored) {
            Record::Valid
        } else {
            Record::Damaged
        })
    }

    /// The newest valid record of all sectors, where the next record may go,
    /// and whether damage may hide a newer one.
    fn state(&mut self) -> Result<State, StoreFault> {
        let mut best: Option<Found> = None;
        let mut free = None;
        let (mut top, mut damaged, mut any_junk) = (None, None, false);
        let (mut best_junk, mut best_closed) = (false, false);
        for s in 0..self.sectors {
            let scan = self.scan(s)?;
            if s == 0 {
                free = scan.free_at;
            }
            top = max(top, scan.top);
            damaged = max(damaged, scan.damaged);
            any_junk |= scan.junk;
            if let Some(n) = scan.newest {
                if best.is_none_or(|c| n.generation > c.generation) {
                    best = Some(n);
                    free = scan.free_at;
                    best_junk = scan.junk;
                    best_closed = scan.closed;
                }
            }
        }
        let corrupted = match best {
            None => damaged.is_some() || any_junk,
            Some(b) => damaged.is_some_and(|d| d > b.generation) || best_junk || best_closed,
        };
        Ok(State {
            best,
            free,
            top,
            corrupted,
        })
    }

    /// Writes `bytes` at `at` padded with `0xFF` to whole write units.
    fn write_padded(&mut self, at: u32, bytes: &[u8]) -> Result<(), StoreFault> {
        let a = Self::ALIGN;
        let body = bytes.len() - bytes.len() % a;
        let (whole, rest) = bytes.split_at_checked(body).ok_or(StoreFault::Layout)?;
        if !whole.is_empty() {
            self.flash.write(at, whole).map_err(flash_fault)?;
        }
        if !rest.is_empty() {
            let mut unit = [0xFFu8; MAX_ALIGN];
            let piece = unit.get_mut(..a).ok_or(StoreFault::Layout)?;
            if let Some(d) = piece.get_mut(..rest.len()) {
                d.copy_from_slice(rest);
            }
            self.flash
                .write(at + body as u32, piece)
                .map_err(flash_fault)?;
        }
        Ok(())
    }

    /// Writes a record of `blob` at `at` (every byte of it reads erased): the
    /// header, the blob, the closing CRC, then the commit word.
    fn write_record(
        &mut self,
        at: u32,
        generation: u32,
        owner: Option<u32>,
        blob: &[u8],
    ) -> Result<(), StoreFault> {
        let a = Self::ALIGN;
        let len = u16::try_from(blob.len()).map_err(|_| StoreFault::Layout)?;
        let g = generation.to_le_bytes();
        let l = len.to_le_bytes();
        let flags = if owner.is_some() {
            FLAG_COMMISSIONED
        } else {
            0
        };
        let o = owner.unwrap_or(0).to_le_bytes();
        let fields = [
            RECORD_MAGIC[0],
            RECORD_MAGIC[1],
            RECORD_MAGIC[2],
            RECORD_MAGIC[3],
            g[0],
            g[1],
            g[2],
            g[3],
            l[0],
            l[1],
            flags,
            RECORD_FORMAT,
            o[0],
            o[1],
            o[2],
            o[3],
        ];
        let hcrc = Crc32::checksum(&fields).to_le_bytes();
        let mut header = [0u8; HEADER_LEN];
        for (d, s) in header.iter_mut().zip(fields.iter().chain(hcrc.iter())) {
            *d = *s;
        }
        self.write_padded(at, &header)?;
        let blob_at = at + HEADER_LEN.next_multiple_of(a) as u32;
        // The blob's whole units straight from the caller's buffer, its tail padded.
        self.write_padded(blob_at, blob)?;
        let mut crc = Crc32::new();
        crc.update_slice(&header);
        crc.update_slice(blob);
        let crc_at = blob_at + blob.len().next_multiple_of(a) as u32;
        self.write_padded(crc_at, &crc.finish().to_le_bytes())?;
        let commit_at = crc_at + CRC_LEN.next_multiple_of(a) as u32;
        self.write_padded(commit_at, &[0; MARK_LEN])
    }
}

/// A record whose header verifies.
enum Record {
    /// Its commit word reads erased: the commit never finished.
    Torn,
    /// Committed, and its CRC no longer matches: damaged since.
    Damaged,
    /// Committed and verifies.
    Valid,
}

impl<F: NorFlash> BlobStore for CalibrationStore<F> {
    fn load(&mut self, into: &mut [u8]) -> Result<Option<Stored>, StoreFault> {
        let state = self.state()?;
        if state.corrupted {
            return Err(StoreFault::Corrupted);
        }
        let Some(n) = state.best else {
            return Ok(None);
        };
        let dst = into.get_mut(..n.len).ok_or(StoreFault::Layout)?;
        let mut filled = 0;
        self.read_pieces(n.blob_at, n.len, |p| {
            if let Some(d) = dst.get_mut(filled..filled + p.len()) {
                d.copy_from_slice(p);
            }
            filled += p.len();
        })?;
        Ok(Some(Stored {
            generation: n.generation,
            commissioned_on: (n.flags & FLAG_COMMISSIONED != 0).then_some(n.owner),
            len: n.len,
        }))
    }

    fn commit(&mut self, blob: &[u8], commissioned_on: Option<&str>) -> Result<u32, StoreFault> {
        if blob.is_empty() || blob.len() > BLOB_CAPACITY {
            return Err(StoreFault::Layout);
        }
        let record = Self::record_len(blob.len()).ok_or(StoreFault::Layout)?;
        let state = self.state()?;
        // Above every committed record, damaged ones too, so it is the newest.
        let generation = state
            .top
            .map_or(Some(1), |t| t.checked_add(1))
            .ok_or(StoreFault::Full)?;
        let owner = commissioned_on.map(serial_crc);
        let best = state.best;
        // Append to the current record's sector (sector 0 for an empty store)
        // where it fits on erased flash, unless damage may hide a newer record
        // there.
        let sector = best.map_or(0, |n| n.sector);
        if let (Some(at), false) = (state.free, state.corrupted) {
            let end = self.close_at(sector);
            if at as usize + record <= end as usize && self.erased(at, record)? {
                self.write_record(at, generation, owner, blob)?;
                return Ok(generation);
            }
        }
        let Some(b) = best else {
            // Nothing valid to keep: start over on erased flash.
            if state.corrupted {
                self.erase_all()?;
            } else {
                let end = self.sector_start(1);
                self.flash.erase(self.start, end).map_err(flash_fault)?;
            }
            if !self.erased(self.start, record)? {
                return Err(StoreFault::Flash);
            }
            self.write_record(self.start, generation, owner, blob)?;
            return Ok(generation);
        };
        // The next sector in turn, erased (it never holds the current record:
        // that is in `b.sector`), then the sector left behind closed, so a
        // damaged newest record there is not taken for a commit cut short.
        let next = if b.sector + 1 < self.sectors {
            b.sector + 1
        } else {
            0
        };
        let at = self.sector_start(next);
        self.flash
            .erase(at, at + F::ERASE_SIZE as u32)
            .map_err(flash_fault)?;
        if !self.erased(at, record)? {
            return Err(StoreFault::Flash);
        }
        self.write_record(at, generation, owner, blob)?;
        let close = self.close_at(b.sector);
        if self.erased(close, Self::ALIGN)? {
            self.write_padded(close, &[0; MARK_LEN])?;
        }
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
    commissioned_on: Option<&str>,
) -> Result<u32, StoreFault> {
    region.fill(0xFF);
    let len = u32::try_from(region.len()).map_err(|_| StoreFault::Layout)?;
    let flash = MemoryFlash::<SECTOR>::new(region).ok_or(StoreFault::Layout)?;
    let mut store = CalibrationStore::new(flash, 0..len)?;
    store.commit(blob, commissioned_on)
}
