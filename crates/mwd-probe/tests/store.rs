//! The calibration store on a simulated STM32F4 flash: power cut at every byte of
//! every write and erase a commit does, then a reboot, leaves the old or the new
//! calibration in force (never neither, never a mix, never one that fails its
//! checks), and the store takes the next commit; a thousand commits wear the
//! sectors evenly and within budget; a probe boots calibrated from the store with
//! an upload's checks, and says why it did not.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use embedded_storage::nor_flash::{
    ErrorType, NorFlash, NorFlashError, NorFlashErrorKind, ReadNorFlash,
};
use mwd_core::blob::Calibration;
use mwd_core::pipeline::PipelineState;
use mwd_hal::link::{
    CalibrationSource, Chunk, Command, LogMsg, Request, Response, StoreFault, StoreRefusal,
    StoreStatus, LINK_CHUNK,
};
use mwd_probe::store::{
    self, BlobStore, CalibrationStore, MemoryFlash, STORE_REGION_SIZE, STORE_SECTORS,
    STORE_SECTOR_SIZE, STORE_WRITE_SIZE,
};
use mwd_probe::{BlobBuffers, Fixed, ProbeConfig, ProbeServer, TrustedKey, FIR_CAPACITY};

const SECTOR: usize = STORE_SECTOR_SIZE;
const WORD: usize = STORE_WRITE_SIZE;
const REGION: u32 = STORE_REGION_SIZE as u32;
const SERIAL: &str = "FIXTURE-001";

/// Why the simulated flash refused an operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SimError {
    /// The power is off (cut during this run).
    PowerLost,
    /// A word written since its sector's erase was written again.
    DoubleWrite,
    Misaligned,
    OutOfBounds,
    /// An error the test asked for.
    Injected,
}

impl NorFlashError for SimError {
    fn kind(&self) -> NorFlashErrorKind {
        match self {
            SimError::Misaligned => NorFlashErrorKind::NotAligned,
            SimError::OutOfBounds => NorFlashErrorKind::OutOfBounds,
            _ => NorFlashErrorKind::Other,
        }
    }
}

/// A flash with the STM32F4's rules for the store region (its sectors 1 and 2:
/// two of 16 KiB; 32-bit words): erase sets a sector to `0xFF`; each word is
/// programmed once between erases (a second write is refused and counted, even
/// of the same value); programming only clears bits. A power cut after `budget`
/// more bytes of writing or erasing: a write cut there leaves its first bytes
/// programmed (the word being programmed partly); an erase cut leaves the sector
/// erased up to there and the rest as it was, or with random bits set (an erase
/// only sets bits); everything after fails until [`Self::power_on`].
/// (`W`: the write unit, 4 for the STM32F4; wider for flash with ECC words,
/// e.g. 8 on the STM32L4, 32 on the STM32H7.)
#[derive(Clone)]
struct Stm32f4Flash<const W: usize = WORD> {
    bytes: Vec<u8>,
    /// Per word: programmed since its sector's last erase.
    written: Vec<bool>,
    /// Per sector: erases begun (a cut one wears the sector too).
    erases: Vec<u32>,
    /// Bytes of writing or erasing left before the power goes (`None`: never).
    budget: Option<usize>,
    /// Bytes of writing and erasing done since power-on: the cut points passed.
    done: usize,
    powered: bool,
    /// An erase cut leaves random bits set in the rest of the sector.
    garbage: bool,
    seed: u64,
    double_writes: usize,
    /// Every write and erase fails (a flash controller fault).
    failing: bool,
    /// The cut points (values of `done`) inside erases.
    erase_points: Vec<std::ops::Range<usize>>,
}

impl Stm32f4Flash {
    fn new() -> Self {
        Stm32f4Flash::<WORD>::with_word()
    }
}

impl<const W: usize> Stm32f4Flash<W> {
    fn with_word() -> Self {
        Self {
            bytes: vec![0xFF; STORE_REGION_SIZE],
            written: vec![false; STORE_REGION_SIZE / W],
            erases: vec![0; STORE_SECTORS],
            budget: None,
            done: 0,
            powered: true,
            garbage: false,
            seed: 0x9E37_79B9_7F4A_7C15,
            double_writes: 0,
            failing: false,
            erase_points: Vec::new(),
        }
    }

    fn power_on(&mut self) {
        self.powered = true;
        self.budget = None;
        self.done = 0;
        self.erase_points.clear();
    }

    /// One more byte of programming or erasing: false when the power goes now.
    fn step(&mut self) -> bool {
        if let Some(b) = self.budget.as_mut() {
            if *b == 0 {
                self.powered = false;
                return false;
            }
            *b -= 1;
        }
        self.done += 1;
        true
    }

    fn random(&mut self) -> u8 {
        // xorshift64*
        self.seed ^= self.seed >> 12;
        self.seed ^= self.seed << 25;
        self.seed ^= self.seed >> 27;
        (self.seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 56) as u8
    }
}

impl<const W: usize> ErrorType for Stm32f4Flash<W> {
    type Error = SimError;
}

impl<const W: usize> ReadNorFlash for Stm32f4Flash<W> {
    const READ_SIZE: usize = 1;
    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), SimError> {
        if !self.powered {
            return Err(SimError::PowerLost);
        }
        let at = offset as usize;
        bytes.copy_from_slice(
            self.bytes
                .get(at..at + bytes.len())
                .ok_or(SimError::OutOfBounds)?,
        );
        Ok(())
    }
    fn capacity(&self) -> usize {
        self.bytes.len()
    }
}

impl<const W: usize> NorFlash for Stm32f4Flash<W> {
    const WRITE_SIZE: usize = W;
    const ERASE_SIZE: usize = SECTOR;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), SimError> {
        if !self.powered {
            return Err(SimError::PowerLost);
        }
        if self.failing {
            return Err(SimError::Injected);
        }
        let (from, to) = (from as usize, to as usize);
        if !from.is_multiple_of(SECTOR) || !to.is_multiple_of(SECTOR) || from > to {
            return Err(SimError::Misaligned);
        }
        if to > self.bytes.len() {
            return Err(SimError::OutOfBounds);
        }
        for sector in from / SECTOR..to / SECTOR {
            self.erases[sector] += 1;
            self.erase_points.push(self.done..self.done + SECTOR);
            let start = sector * SECTOR;
            for i in start..start + SECTOR {
                if !self.step() {
                    // Erased up to i; the rest as it was, or partly erased.
                    for j in i..start + SECTOR {
                        if self.garbage {
                            let r = self.random();
                            self.bytes[j] |= r;
                        }
                    }
                    for w in start / W..i / W {
                        self.written[w] = false;
                    }
                    return Err(SimError::PowerLost);
                }
                self.bytes[i] = 0xFF;
            }
            for w in start / W..(start + SECTOR) / W {
                self.written[w] = false;
            }
        }
        Ok(())
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), SimError> {
        if !self.powered {
            return Err(SimError::PowerLost);
        }
        if self.failing {
            return Err(SimError::Injected);
        }
        let at = offset as usize;
        if !at.is_multiple_of(W) || !bytes.len().is_multiple_of(W) {
            return Err(SimError::Misaligned);
        }
        if at + bytes.len() > self.bytes.len() {
            return Err(SimError::OutOfBounds);
        }
        if (at / W..(at + bytes.len()) / W).any(|w| self.written[w]) {
            self.double_writes += 1;
            return Err(SimError::DoubleWrite);
        }
        for (k, b) in bytes.iter().enumerate() {
            if !self.step() {
                return Err(SimError::PowerLost);
            }
            self.written[(at + k) / W] = true;
            self.bytes[at + k] &= *b;
        }
        Ok(())
    }
}

fn fixture(name: &str) -> Vec<u8> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Distinct valid blobs for this probe: the fixtures' single-temperature (381
/// bytes) and temperature-model (589) calibrations in turn, each with its own
/// fit time.
fn blob(i: usize) -> Vec<u8> {
    let name = if i.is_multiple_of(2) {
        "probe.cal"
    } else {
        "probe-thermal.cal"
    };
    let mut cal = Calibration::decode(&fixture(name)).unwrap();
    cal.probe_id = SERIAL.try_into().unwrap();
    cal.fit_time = 1_800_000_000 + i as u64;
    cal.to_bytes().unwrap().to_vec()
}

fn config(key: Option<&'static TrustedKey>) -> ProbeConfig {
    ProbeConfig::new("store-test", false)
        .with_serial(SERIAL)
        .with_trusted_key(key)
}

/// What a probe booted on `flash` runs.
#[derive(Debug, PartialEq)]
struct Boot {
    status: StoreStatus,
    blob: Option<Vec<u8>>,
    source: Option<CalibrationSource>,
    generation: Option<u32>,
}

/// Powers on and boots a probe on `flash` (an unkeyed one unless `key`).
fn boot(flash: &mut Stm32f4Flash, key: Option<&'static TrustedKey>) -> Boot {
    flash.power_on();
    let mut state = PipelineState::new();
    let mut blobs = BlobBuffers::new();
    let mut server: ProbeServer<FIR_CAPACITY> =
        ProbeServer::new(&mut state, &mut blobs, &config(key)).unwrap();
    let mut store = CalibrationStore::new(&mut *flash, 0..REGION).unwrap();
    let status = server.attach_store(&mut store);
    let info = server.calibration_info();
    let audit = server.audit();
    Boot {
        status,
        blob: server.calibration().map(<[u8]>::to_vec),
        source: info.map(|c| c.source),
        generation: audit.calibration.and_then(|c| c.generation),
    }
}

/// Commits `blob` to the store on `flash` directly (what an accepted upload does).
fn commit(flash: &mut Stm32f4Flash, blob: &[u8]) -> Result<u32, StoreFault> {
    let mut store = CalibrationStore::new(&mut *flash, 0..REGION)?;
    store.commit(blob, None)
}

/// The old calibration (`None`: an empty store) or the new one, whole, and in
/// force as the probe booted from flash.
fn assert_old_or_new(got: &Boot, old: Option<(u32, &[u8])>, new: (u32, &[u8]), what: &str) -> bool {
    let is = |(g, b): (u32, &[u8])| {
        got.status == StoreStatus::Loaded { generation: g }
            && got.blob.as_deref() == Some(b)
            && got.source == Some(CalibrationSource::Flash)
            && got.generation == Some(g)
    };
    if is(new) {
        return true;
    }
    match old {
        Some(o) => assert!(is(o), "{what}: neither old nor new: {got:?}"),
        None => assert_eq!(
            (got.status, got.blob.as_ref()),
            (StoreStatus::Empty, None),
            "{what}: an empty store gave something"
        ),
    }
    false
}

/// Every cut point of every commit, from an erased store until each sector was
/// erased once (a sector filled, the current record copied on, the full one
/// erased): after the cut and a reboot the old or the new calibration runs,
/// and the store then takes the next commit (no word written twice, nothing
/// corrupted). The erase cuts again with random bits left set, at every 61st
/// byte and the first and last 8 of the sector.
#[test]
fn a_power_cut_at_any_byte_of_a_commit_leaves_the_old_or_the_new_calibration() {
    let mut flash = Stm32f4Flash::new();
    let mut old: Option<(u32, Vec<u8>)> = None;
    let (mut cut_points, mut erase_points, mut commits_with_erase) = (0usize, 0usize, 0);
    let mut i = 0;
    while flash.erases.iter().any(|&e| e < 1) {
        i += 1;
        let new_blob = blob(i);
        let generation = i as u32;
        // The commit uncut: how many cut points it has, and whether it erases.
        let mut dry = flash.clone();
        dry.power_on();
        assert_eq!(commit(&mut dry, &new_blob), Ok(generation));
        let points = dry.done;
        let erased = dry.erases != flash.erases;
        commits_with_erase += usize::from(erased);
        // Every cut point; then the erases' again, leaving random bits set.
        let every: Vec<usize> = (0..points).collect();
        let garbage_points: Vec<usize> = dry
            .erase_points
            .iter()
            .flat_map(|r| {
                r.clone()
                    .filter(move |c| (c - r.start) % 61 == 0 || c - r.start < 8 || r.end - c <= 8)
            })
            .collect();
        for (garbage, cuts) in [(false, &every), (true, &garbage_points)] {
            for &cut in cuts {
                let mut f = flash.clone();
                f.power_on();
                f.budget = Some(cut);
                f.garbage = garbage;
                let r = commit(&mut f, &new_blob);
                assert!(r.is_err(), "commit {i} cut at {cut} of {points} succeeded");
                let what = format!("commit {i}, cut at byte {cut} of {points} (garbage {garbage})");
                let got = boot(&mut f, None);
                let took_new = assert_old_or_new(
                    &got,
                    old.as_ref().map(|(g, b)| (*g, b.as_slice())),
                    (generation, &new_blob),
                    &what,
                );
                // The store goes on: the next commit lands whole (checked after
                // every write cut and every 16th byte of an erase: the erase
                // cuts leave fewer kinds of state).
                let in_erase = dry.erase_points.iter().any(|r| r.contains(&cut));
                if in_erase && cut % 16 != 0 {
                    assert_eq!(f.double_writes, 0, "{what}: a word written twice");
                    if garbage {
                        erase_points += 1;
                    } else {
                        cut_points += 1;
                    }
                    continue;
                }
                let next = blob(i + 1000);
                let next_gen = if took_new { generation + 1 } else { generation };
                f.power_on();
                assert_eq!(commit(&mut f, &next), Ok(next_gen), "{what}: recommit");
                let again = boot(&mut f, None);
                assert_eq!(
                    (again.status, again.blob.as_deref()),
                    (
                        StoreStatus::Loaded {
                            generation: next_gen
                        },
                        Some(next.as_slice())
                    ),
                    "{what}: after recommit"
                );
                assert_eq!(f.double_writes, 0, "{what}: a word written twice");
                if garbage {
                    erase_points += 1;
                } else {
                    cut_points += 1;
                }
            }
        }
        flash.power_on();
        assert_eq!(commit(&mut flash, &new_blob), Ok(generation));
        assert_eq!(flash.double_writes, 0);
        old = Some((generation, new_blob));
    }
    println!(
        "{i} commits, {cut_points} cut points, {erase_points} more erase cuts with random bits, {commits_with_erase} commits erased a sector"
    );
    assert!(commits_with_erase >= 2, "both sectors erased");
    // Every byte of each commit's writes and erases: a sector per erasing
    // commit, and at least the blob of each.
    assert!(cut_points >= commits_with_erase * SECTOR + i * 381);
    assert!(erase_points >= commits_with_erase * (SECTOR / 61 + 16));
}

/// A thousand commits: the sectors are erased in turn, evenly, and within the
/// budget of one erase per sector-full of records (26 of the larger fixture
/// blob: 20 erases a sector for 1000 commits), so the STM32F4's 10 000 cycles
/// last half a million such commits (and 340 000 of the largest blob, 17 a
/// sector).
#[test]
fn a_thousand_commits_wear_the_sectors_evenly_and_within_budget() {
    let mut flash = Stm32f4Flash::new();
    for i in 1..=1000u32 {
        assert_eq!(commit(&mut flash, &blob(i as usize)), Ok(i), "commit {i}");
    }
    assert_eq!(flash.double_writes, 0);
    let got = boot(&mut flash, None);
    assert_eq!(got.status, StoreStatus::Loaded { generation: 1000 });
    assert_eq!(got.blob.as_deref(), Some(blob(1000).as_slice()));
    // A record is its header (16 bytes), the blob (381 or 589) in words, and
    // its CRC (4): 404 or 612 bytes. A sector of 16 384 holds 40 or 26 of them
    // between erases.
    let total: u32 = flash.erases.iter().sum();
    let per_fill = (SECTOR / (16 + 592 + 4)) as u32; // records a sector takes at least
    let budget = 1000 / per_fill / STORE_SECTORS as u32 + 1;
    println!(
        "erases per sector {:?} ({total} in all, {:.3} per commit), budget {budget} each",
        flash.erases,
        f64::from(total) / 1000.0
    );
    for (s, &e) in flash.erases.iter().enumerate() {
        assert!(e <= budget, "sector {s} erased {e} times, budget {budget}");
        assert!(e >= budget / 2, "sector {s} erased {e} times: unused");
    }
    let (lo, hi) = (
        *flash.erases.iter().min().unwrap(),
        *flash.erases.iter().max().unwrap(),
    );
    assert!(hi - lo <= 1, "uneven wear {:?}", flash.erases);
}

/// Uploads `bytes` over the link to `server`: the commit's answer.
fn upload(server: &mut ProbeServer<'_, FIR_CAPACITY>, bytes: &[u8], commission: bool) -> Response {
    let total = bytes.len() as u16;
    assert_eq!(
        server.handle(Request::BeginCalibration { total }, &mut Fixed),
        Response::Ack(Command::BeginCalibration)
    );
    for (k, c) in bytes.chunks(LINK_CHUNK).enumerate() {
        assert_eq!(
            server.handle(
                Request::CalibrationChunk {
                    offset: (k * LINK_CHUNK) as u16,
                    bytes: Chunk::from_slice(c).unwrap(),
                },
                &mut Fixed,
            ),
            Response::Ack(Command::CalibrationChunk)
        );
    }
    server.handle(
        Request::CommitCalibration {
            commission,
            upload_time: 1_800_000_123,
        },
        &mut Fixed,
    )
}

/// An upload is stored; after a reboot the probe runs it from flash with no
/// upload, and says so.
#[test]
fn an_accepted_upload_survives_a_reboot() {
    let mut flash = Stm32f4Flash::new();
    assert_eq!(boot(&mut flash, None).status, StoreStatus::Empty);
    {
        let mut state = PipelineState::new();
        let mut blobs = BlobBuffers::new();
        let mut server: ProbeServer<FIR_CAPACITY> =
            ProbeServer::new(&mut state, &mut blobs, &config(None)).unwrap();
        let mut store = CalibrationStore::new(&mut flash, 0..REGION).unwrap();
        assert_eq!(server.attach_store(&mut store), StoreStatus::Empty);
        assert_eq!(
            upload(&mut server, &blob(1), false),
            Response::Ack(Command::CommitCalibration)
        );
        assert_eq!(
            server.take_log(),
            Some(LogMsg::StoreCommitted { generation: 1 })
        );
        let a = server.audit();
        let c = a.calibration.unwrap();
        assert_eq!(
            (c.source, c.generation, a.commit_fault),
            (CalibrationSource::Upload, Some(1), None)
        );
        // A refused upload is not stored.
        let mut bad = blob(2);
        bad[20] ^= 1;
        assert!(matches!(
            upload(&mut server, &bad, false),
            Response::Nack { .. }
        ));
        assert_eq!(server.take_log(), None);
    }
    let got = boot(&mut flash, None);
    assert_eq!(
        got,
        Boot {
            status: StoreStatus::Loaded { generation: 1 },
            blob: Some(blob(1)),
            source: Some(CalibrationSource::Flash),
            generation: Some(1),
        }
    );
}

/// A flash that fails to write: the upload is taken and runs from RAM, and the
/// probe says it is not stored (the answer's log, `Audit`).
#[test]
fn a_commit_the_flash_cannot_store_runs_from_ram_and_says_so() {
    let mut flash = Stm32f4Flash::new();
    let mut state = PipelineState::new();
    let mut blobs = BlobBuffers::new();
    let mut server: ProbeServer<FIR_CAPACITY> =
        ProbeServer::new(&mut state, &mut blobs, &config(None)).unwrap();
    flash.failing = true;
    let mut store = CalibrationStore::new(&mut flash, 0..REGION).unwrap();
    server.attach_store(&mut store);
    assert_eq!(
        upload(&mut server, &blob(1), false),
        Response::Ack(Command::CommitCalibration)
    );
    assert_eq!(
        server.take_log(),
        Some(LogMsg::StoreCommitFailed {
            fault: StoreFault::Flash
        })
    );
    let a = server.audit();
    assert_eq!(a.commit_fault, Some(StoreFault::Flash));
    assert_eq!(a.calibration.unwrap().generation, None);
    assert_eq!(server.calibration(), Some(blob(1).as_slice()));
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

/// fixtures/test-shop.pub's raw key, which signed fixtures/probe-signed.cal.
fn test_shop() -> &'static TrustedKey {
    let key = hex("d8920a9cbfcc71532cfce572e2e171b3ffa3bff0828b843948600a8205eb81b8");
    Box::leak(Box::new(
        TrustedKey::from_bytes(&key.try_into().unwrap()).unwrap(),
    ))
}

/// Boot checks a stored blob as an upload is checked: a keyed probe refuses an
/// unsigned or tampered one, a probe refuses another probe's unless it was
/// committed as commissioning; it then boots uncalibrated and says why.
#[test]
fn boot_checks_the_stored_blob_as_an_upload_is_checked() {
    let signed = fixture("probe-signed.cal");
    let key = test_shop();
    // Signed by the probe's key: loaded.
    let mut flash = Stm32f4Flash::new();
    assert_eq!(commit(&mut flash, &signed), Ok(1));
    let got = boot(&mut flash, Some(key));
    assert_eq!(got.status, StoreStatus::Loaded { generation: 1 });
    assert_eq!(got.blob.as_deref(), Some(signed.as_slice()));
    // Unsigned, on a keyed probe: refused (an unkeyed one takes it).
    let mut flash = Stm32f4Flash::new();
    commit(&mut flash, &fixture("probe.cal")).unwrap();
    let got = boot(&mut flash, Some(key));
    assert_eq!(
        (got.status, got.blob),
        (
            StoreStatus::Refused {
                generation: 1,
                reason: StoreRefusal::Unsigned
            },
            None
        )
    );
    assert_eq!(
        boot(&mut flash, None).status,
        StoreStatus::Loaded { generation: 1 }
    );
    // A newer refused blob is not replaced by the older good one.
    commit(&mut flash, &fixture("probe.cal")).unwrap();
    let mut tampered = signed.clone();
    tampered[30] ^= 0x01;
    let mut flash = Stm32f4Flash::new();
    commit(&mut flash, &signed).unwrap();
    commit(&mut flash, &tampered).unwrap();
    let got = boot(&mut flash, Some(key));
    assert!(
        matches!(
            got.status,
            StoreStatus::Refused {
                generation: 2,
                reason: StoreRefusal::Blob(_) | StoreRefusal::BadSignature
            }
        ),
        "{got:?}"
    );
    assert_eq!(got.blob, None);
    // Another probe's: refused, unless committed as commissioning.
    let mut other = Calibration::decode(&fixture("probe.cal")).unwrap();
    other.probe_id = "SN-OTHER".try_into().unwrap();
    let other = other.to_bytes().unwrap().to_vec();
    let mut flash = Stm32f4Flash::new();
    commit(&mut flash, &other).unwrap();
    assert_eq!(
        boot(&mut flash, None).status,
        StoreStatus::Refused {
            generation: 1,
            reason: StoreRefusal::ProbeMismatch
        }
    );
    let mut flash = Stm32f4Flash::new();
    assert_eq!(
        CalibrationStore::new(&mut flash, 0..REGION)
            .unwrap()
            .commit(&other, Some(SERIAL)),
        Ok(1)
    );
    let got = boot(&mut flash, None);
    assert_eq!(got.status, StoreStatus::Loaded { generation: 1 });
    // A store the flash cannot read.
    let mut flash = Stm32f4Flash::new();
    commit(&mut flash, &signed).unwrap();
    flash.power_on();
    let mut state = PipelineState::new();
    let mut blobs = BlobBuffers::new();
    let mut server: ProbeServer<FIR_CAPACITY> =
        ProbeServer::new(&mut state, &mut blobs, &config(None)).unwrap();
    struct Unreadable;
    impl BlobStore for Unreadable {
        fn load(&mut self, _: &mut [u8]) -> Result<Option<store::Stored>, StoreFault> {
            Err(StoreFault::Flash)
        }
        fn commit(&mut self, _: &[u8], _: Option<&str>) -> Result<u32, StoreFault> {
            Err(StoreFault::Flash)
        }
    }
    let mut unreadable = Unreadable;
    assert_eq!(
        server.attach_store(&mut unreadable),
        StoreStatus::Unreadable(StoreFault::Flash)
    );
    assert_eq!(server.calibration(), None);
}

/// Flash with every byte random except a valid record: never a panic, and
/// either nothing or a blob that passes its checks.
#[test]
fn flash_garbage_never_boots_a_bad_calibration() {
    for seed in 1..200u64 {
        let mut flash = Stm32f4Flash::new();
        flash.seed = seed.wrapping_mul(0x1234_5678_9ABC_DEF1);
        if seed % 2 == 0 {
            commit(&mut flash, &blob(seed as usize)).unwrap();
        }
        // Flip a run of bytes somewhere in the region.
        let at = (flash.random() as usize * 131 + seed as usize * 977) % (STORE_REGION_SIZE - 64);
        for k in 0..(1 + seed as usize % 48) {
            let r = flash.random();
            flash.bytes[at + k] ^= r | 1;
        }
        let got = boot(&mut flash, None);
        match got.status {
            StoreStatus::Loaded { generation } => {
                assert_eq!(generation, 1);
                assert_eq!(got.blob.as_deref(), Some(blob(seed as usize).as_slice()));
            }
            s => assert_eq!(got.blob, None, "{s:?}"),
        }
    }
}

/// The host-made image of a committed blob is what the store reads: a probe
/// booted on it runs that blob from flash.
#[test]
fn an_image_boots_calibrated() {
    let blob = fixture("probe-signed.cal");
    let mut region = vec![0u8; STORE_REGION_SIZE];
    assert_eq!(store::image::<SECTOR>(&mut region, &blob, None), Ok(1));
    // Erased but for the record: the first sector's state word, the record.
    assert!(region[SECTOR..].iter().all(|&b| b == 0xFF));
    assert!(region.windows(blob.len()).any(|w| w == blob.as_slice()));
    let mut flash = Stm32f4Flash::new();
    flash.bytes.copy_from_slice(&region);
    for (w, c) in region.chunks(WORD).enumerate() {
        flash.written[w] = c != [0xFF; WORD];
    }
    let got = boot(&mut flash, Some(test_shop()));
    assert_eq!(got.status, StoreStatus::Loaded { generation: 1 });
    assert_eq!(got.blob.as_deref(), Some(blob.as_slice()));
    // And MemoryFlash over it reads the same.
    let flash = MemoryFlash::<SECTOR>::new(&mut region).unwrap();
    let mut s = CalibrationStore::new(flash, 0..REGION).unwrap();
    let mut back = [0u8; mwd_probe::BLOB_CAPACITY];
    let stored = s.load(&mut back).unwrap().unwrap();
    assert_eq!(
        (stored.generation, &back[..stored.len]),
        (1, blob.as_slice())
    );
    // A region that is not whole sectors, or too small.
    assert_eq!(
        store::image::<SECTOR>(&mut vec![0; SECTOR], &blob, None),
        Err(StoreFault::Layout)
    );
    assert_eq!(
        store::image::<SECTOR>(&mut vec![0; SECTOR * 2 + 4], &blob, None),
        Err(StoreFault::Layout)
    );
}

/// Flash with wider write units (8 bytes: STM32L4/G4 double words; 32: the
/// STM32H7's flash word): records align to them, and a power cut at any byte
/// written by the first commits and by those that erase a sector (at every 64th
/// byte of the erase) leaves the old or the new record, no word written twice.
#[test]
fn wider_flash_words_are_written_once_and_cut_safely() {
    fn run<const W: usize>() {
        fn store<const W: usize>(
            f: &mut Stm32f4Flash<W>,
        ) -> CalibrationStore<&mut Stm32f4Flash<W>> {
            CalibrationStore::new(f, 0..REGION).unwrap()
        }
        let mut flash = Stm32f4Flash::<W>::with_word();
        let mut old: Option<(u32, Vec<u8>)> = None;
        let mut cuts = 0;
        for i in 1..=70usize {
            let new_blob = blob(i);
            let mut dry = flash.clone();
            dry.power_on();
            assert_eq!(store(&mut dry).commit(&new_blob, None), Ok(i as u32));
            let erases = dry.erases != flash.erases;
            // The first two commits, and those that erase, at every byte they
            // write and every 64th they erase (erasing does not depend on the
            // word: the main test cuts it at every byte).
            if i <= 2 || erases {
                let sampled = |c: &usize| {
                    dry.erase_points
                        .iter()
                        .all(|r| !r.contains(c) || (c - r.start).is_multiple_of(64))
                };
                for cut in (0..dry.done).filter(sampled) {
                    let mut f = flash.clone();
                    f.power_on();
                    f.budget = Some(cut);
                    assert!(store(&mut f).commit(&new_blob, None).is_err());
                    f.power_on();
                    let mut back = [0u8; mwd_probe::BLOB_CAPACITY];
                    let got = store(&mut f).load(&mut back).unwrap();
                    let got = got.map(|s| (s.generation, back[..s.len].to_vec()));
                    assert!(
                        got == old || got == Some((i as u32, new_blob.clone())),
                        "W {W}, commit {i}, cut {cut}: {:?}",
                        got.map(|g| g.0)
                    );
                    let g = got.map_or(0, |g| g.0);
                    assert_eq!(store(&mut f).commit(&blob(0), None), Ok(g + 1));
                    assert_eq!(f.double_writes, 0, "W {W}, commit {i}, cut {cut}");
                    cuts += 1;
                }
            }
            flash.power_on();
            assert_eq!(store(&mut flash).commit(&new_blob, None), Ok(i as u32));
            old = Some((i as u32, new_blob));
        }
        assert!(
            flash.erases.iter().all(|&e| e >= 1),
            "W {W}: {:?}",
            flash.erases
        );
        assert!(cuts > 2 * (SECTOR / 64 + 381), "W {W}: {cuts} cuts");
        assert_eq!(flash.double_writes, 0);
    }
    run::<8>();
    run::<32>();
}

/// Bytes of a format-2 record of a blob of `len` bytes on 4-byte words, as the
/// module docs lay it out: a 20-byte header, the blob padded to the word, the
/// closing CRC and the commit word.
fn record_len(len: usize) -> usize {
    20 + len.next_multiple_of(WORD) + 4 + 4
}

/// Flips one bit of `flash` at `at`.
fn flip(flash: &mut Stm32f4Flash, at: usize) {
    flash.bytes[at] ^= 0x10;
}

fn corrupted() -> StoreStatus {
    StoreStatus::Unreadable(StoreFault::Corrupted)
}

/// A committed record damaged since (a bit flipped in its header or its blob)
/// is reported, and the probe boots uncalibrated rather than on the record it
/// replaced; damage to an older record changes nothing; the next commit
/// clears it.
#[test]
fn a_damaged_newest_record_is_reported_not_replaced_by_the_older_one() {
    let (one, two) = (blob(1), blob(2));
    let second = record_len(one.len());
    let spots = [
        ("header generation", second + 5),
        ("header CRC", second + 17),
        ("blob", second + 20 + 100),
        (
            "closing CRC",
            second + 20 + two.len().next_multiple_of(WORD) + 1,
        ),
    ];
    for (what, at) in spots {
        let mut flash = Stm32f4Flash::new();
        commit(&mut flash, &one).unwrap();
        commit(&mut flash, &two).unwrap();
        flip(&mut flash, at);
        let got = boot(&mut flash, None);
        assert_eq!((got.status, got.blob), (corrupted(), None), "{what}");
        // A new upload's commit is the newest again, above the damaged one
        // (whose generation is unknown when its header is the damage).
        flash.power_on();
        let g = commit(&mut flash, &blob(3)).unwrap();
        assert!(g >= 2, "{what}: generation {g}");
        let got = boot(&mut flash, None);
        assert_eq!(got.status, StoreStatus::Loaded { generation: g }, "{what}");
        assert_eq!(got.blob, Some(blob(3)), "{what}");
    }
    // The older record damaged: the newest still runs.
    let mut flash = Stm32f4Flash::new();
    commit(&mut flash, &one).unwrap();
    commit(&mut flash, &two).unwrap();
    flip(&mut flash, 20 + 50);
    let got = boot(&mut flash, None);
    assert_eq!(got.status, StoreStatus::Loaded { generation: 2 });
    assert_eq!(got.blob.as_deref(), Some(two.as_slice()));
}

/// The newest record first in the sector a commit moved on to, damaged: the
/// sector it left was closed, so the older record there is not taken; and
/// once the store wrapped, damage in the sector left behind does not count.
#[test]
fn a_damaged_first_record_of_a_fresh_sector_is_reported() {
    let mut flash = Stm32f4Flash::new();
    let mut i = 0;
    while flash.erases[1] == 0 {
        i += 1;
        commit(&mut flash, &blob(i)).unwrap();
    }
    let newest = i as u32;
    assert_eq!(
        boot(&mut flash, None).status,
        StoreStatus::Loaded { generation: newest }
    );
    for at in [SECTOR + 2, SECTOR + 9, SECTOR + 40] {
        let mut f = flash.clone();
        flip(&mut f, at);
        assert_eq!(boot(&mut f, None).status, corrupted(), "flipped at {at}");
        f.power_on();
        let g = commit(&mut f, &blob(0)).unwrap();
        assert!(g >= newest, "generation {g}");
        let got = boot(&mut f, None);
        assert_eq!(got.status, StoreStatus::Loaded { generation: g });
        assert_eq!(got.blob, Some(blob(0)));
        assert_eq!(f.double_writes, 0);
    }
    // Sector 0 now holds only older records: damage to its first header is old.
    flip(&mut flash, 2);
    assert_eq!(
        boot(&mut flash, None).status,
        StoreStatus::Loaded { generation: newest }
    );
}

/// Flash that is neither erased nor records is corrupted, not empty.
#[test]
fn garbage_zeros_or_random_flash_is_corrupted_not_empty() {
    let mut flash = Stm32f4Flash::new();
    assert_eq!(boot(&mut flash, None).status, StoreStatus::Empty);
    flash.bytes.fill(0);
    assert_eq!(boot(&mut flash, None).status, corrupted());
    let mut flash = Stm32f4Flash::new();
    for k in 0..STORE_REGION_SIZE {
        let r = flash.random();
        flash.bytes[k] = r;
    }
    assert_eq!(boot(&mut flash, None).status, corrupted());
    // A few foreign bytes past the end of the newest record.
    let mut flash = Stm32f4Flash::new();
    commit(&mut flash, &blob(1)).unwrap();
    let end = record_len(blob(1).len());
    flash.bytes[end + 30] = 0x00;
    assert_eq!(boot(&mut flash, None).status, corrupted());
    // An upload then commits on erased flash.
    flash.power_on();
    assert_eq!(commit(&mut flash, &blob(2)), Ok(2));
    assert_eq!(
        boot(&mut flash, None).status,
        StoreStatus::Loaded { generation: 2 }
    );
}

/// A commissioning override holds on the probe it was given on only: the same
/// record booted on another serial is refused as another probe's.
#[test]
fn a_commissioned_record_loads_only_on_the_serial_it_was_commissioned_on() {
    let mut other = Calibration::decode(&fixture("probe.cal")).unwrap();
    other.probe_id = "SN-OTHER".try_into().unwrap();
    let other = other.to_bytes().unwrap().to_vec();
    for (on, loads) in [(SERIAL, true), ("FIXTURE-002", false)] {
        let mut flash = Stm32f4Flash::new();
        CalibrationStore::new(&mut flash, 0..REGION)
            .unwrap()
            .commit(&other, Some(on))
            .unwrap();
        let want = if loads {
            StoreStatus::Loaded { generation: 1 }
        } else {
            StoreStatus::Refused {
                generation: 1,
                reason: StoreRefusal::ProbeMismatch,
            }
        };
        assert_eq!(boot(&mut flash, None).status, want, "commissioned on {on}");
    }
}

/// A record of generation `u32::MAX` (written by hand to the documented
/// layout): it loads, and a commit is refused as `Full` without touching it.
#[test]
fn the_last_generation_refuses_a_commit_and_keeps_the_record() {
    let b = blob(1);
    let mut header = Vec::new();
    header.extend_from_slice(b"MWDC");
    header.extend_from_slice(&u32::MAX.to_le_bytes());
    header.extend_from_slice(&(b.len() as u16).to_le_bytes());
    header.extend_from_slice(&[0, 2, 0, 0, 0, 0]);
    let hcrc = mwd_core::crc32::Crc32::checksum(&header);
    header.extend_from_slice(&hcrc.to_le_bytes());
    let mut record = header.clone();
    record.extend_from_slice(&b);
    record.resize(20 + b.len().next_multiple_of(WORD), 0xFF);
    let mut crc = mwd_core::crc32::Crc32::new();
    crc.update_slice(&header);
    crc.update_slice(&b);
    record.extend_from_slice(&crc.finish().to_le_bytes());
    record.extend_from_slice(&[0; 4]);
    let mut flash = Stm32f4Flash::new();
    flash.bytes[..record.len()].copy_from_slice(&record);
    for w in 0..record.len() / WORD {
        flash.written[w] = true;
    }
    let before = flash.bytes.clone();
    assert_eq!(
        boot(&mut flash, None).status,
        StoreStatus::Loaded {
            generation: u32::MAX
        }
    );
    assert_eq!(commit(&mut flash, &blob(2)), Err(StoreFault::Full));
    assert!(flash.bytes == before, "the refused commit wrote");
}
