//! The probe ↔ host serial link: versioned messages, postcard-encoded, CRC-checked,
//! COBS-framed with `0x00` as the frame delimiter.
//!
//! Wire format of one frame (before COBS):
//!
//! | bytes | field |
//! |---|---|
//! | 1 | protocol version ([`PROTOCOL_VERSION`]) |
//! | n | postcard encoding of a [`Request`] (host → probe) or [`Response`] (probe → host) |
//! | 4 | CRC-32/ISO-HDLC of the version byte and the payload, little-endian |
//!
//! The COBS encoding of that is followed by a single `0x00`. A receiver
//! ([`FrameDecoder`]) collects bytes up to a delimiter, drops a frame that is too long,
//! does not decode, or fails its CRC, and starts afresh after the next delimiter, so it
//! resynchronizes after garbage or a lost byte. Buffers are fixed-size (no heap).
//!
//! A calibration blob (up to [`mwd_core::blob::MAX_BLOB_LEN`] bytes) travels in
//! chunks of at most [`LINK_CHUNK`] bytes, so that a frame, and the probe's frame
//! buffers, stay small ([`MAX_PAYLOAD_LEN`]): `BeginCalibration` announces its
//! length, `CalibrationChunk`s carry it in order, `CommitCalibration` has the probe
//! verify it whole and swap it in (or refuse it, keeping the old one);
//! `GetCalibration { offset }` reads it back a chunk at a time.
//!
//! ## Variant indices
//!
//! Postcard encodes an enum value as its variant's index (a varint: one byte, as
//! every index is below 128), then the variant's fields in order. The index is the
//! variant's position in its declaration, so reordering, inserting or removing a
//! variant changes the wire format: the indices are fixed here, and a change is a
//! new [`PROTOCOL_VERSION`]. They are the constants in [`variant`]; the fieldless
//! enums are checked against them at compile time (their implicit discriminant is
//! the declaration position), the others by exhaustive `variant_index` methods and
//! a unit test that encodes one value of every variant.
//!
//! | enum | index: variant |
//! |---|---|
//! | [`Request`] | 0 `Ping`, 1 `GetInfo`, 2 `GetCalibration`, 3 `BeginCalibration`, 4 `StartStream`, 5 `StopStream`, 6 `SetOrientation`, 7 `SetReference`, 8 `CalibrationChunk`, 9 `CommitCalibration`, 10 `AbortCalibration`, 11 `SetTemperature`, 12 `GetAudit` |
//! | [`Response`] | 0 `Pong`, 1 `Info`, 2 `Ack`, 3 `Nack`, 4 `Raw`, 5 `Survey`, 6 `Calibration`, 7 `VersionMismatch`, 8 `Audit`, 9 `Log` |
//! | [`Streamed`] | 4 `Raw`, 5 `Survey`, 9 `Log` (encoded as the [`Response`] variants) |
//! | [`Command`] | as [`Request`] |
//! | [`NackReason`] | 0 `BadBlob`, 1 `NoCalibration`, 2 `BadParameter`, 3 `Unsupported`, 4 `ProbeMismatch`, 5 `Upload`, 6 `Unsigned`, 7 `OtherKey`, 8 `BadSignature` |
//! | [`UploadFault`] | 0 `NotStarted`, 1 `Offset`, 2 `Overrun`, 3 `Incomplete`, 4 `TooLarge` |
//! | [`BlobFault`] | 0 `Truncated`, 1 `Oversized`, 2 `Length`, 3 `Magic`, 4 `Version`, 5 `Crc`, 6 `Malformed`, 7 `Coefficient`, 8 `Sensors` |
//! | [`StreamKind`] | 0 `Raw`, 1 `Survey`, 2 `RawAndSurvey` |
//! | [`CalibrationSource`] | 0 `Flash`, 1 `Upload`, 2 `Preloaded` |
//! | [`ResetReason`] | 0 `PowerOn`, 1 `Watchdog`, 2 `HardFault`, 3 `Panic`, 4 `Software`, 5 `Unknown` |
//! | [`StoreFault`] | 0 `Flash`, 1 `Corrupted`, 2 `Full`, 3 `Layout` |
//! | [`StoreRefusal`] | 0 `Blob`, 1 `ProbeMismatch`, 2 `Unsigned`, 3 `OtherKey`, 4 `BadSignature`, 5 `Size` |
//! | [`StoreStatus`] | 0 `NoStore`, 1 `Empty`, 2 `Loaded`, 3 `Refused`, 4 `Unreadable` |
//! | [`LogMsg`] | 0 `Booted`, 1 `StoreCommitted`, 2 `StoreCommitFailed`, 3 `StackHighWater`, 4 `DutyCycle`, 5 `Board` |
//!
//! (`Option` fields, e.g. in [`SurveyMsg`], are postcard's: 0 `None`, 1 `Some`.)

use mwd_core::crc32::Crc32;
use serde::{de::DeserializeOwned, Deserialize, Serialize};

/// The protocol version this code speaks.
///
/// 2: surveys carry QC flags, and `SetReference` sets their reference field.
/// 3: calibrations travel in chunks (blobs up to 1 KiB, frames of at most
/// [`MAX_PAYLOAD_LEN`] bytes); surveys and raw samples carry the probe's
/// temperature and surveys the temperature QC bits; `Info` carries the probe's own
/// serial, the loaded calibration's id, range and commissioning, and the count of
/// frames dropped; a blob for another probe is refused unless commissioned.
/// 4: accelerometer-only calibrations: a survey's |B| and dip are
/// `Option`s (`None`: not measured), the calibration in `Info` says whether it is
/// accelerometer-only, and a blob of triads the probe cannot survey with is
/// refused as [`BlobFault::Sensors`]; and signed calibrations with the audit
/// trail: `Info` ends with the
/// probe's trusted key id, a commit carries the host's time, `GetAudit` answers
/// with `Audit` (the loaded calibration's SHA-256, signer, upload time and
/// counter), surveys end with the calibration digest, and a keyed probe's
/// refusals (`Unsigned`, `OtherKey`, `BadSignature`).
/// 5: a probe that keeps its calibration in flash and runs without a debugger:
/// `Info` says where the calibration came from ([`CalibrationSource`]) and why
/// the probe last reset ([`ResetReason`]); `Audit` adds the stored generation of
/// the running calibration, what the store gave at boot ([`StoreStatus`]) and
/// whether the last commit failed to store ([`StoreFault`]); the probe may send
/// [`Response::Log`] frames ([`LogMsg`]) at any time, as it sends stream frames.
/// 6: conversions are numbered: `Info` ends with the conversions the probe
/// missed and the gaps they made (the filters restart across each); a survey's
/// QC is 16 bits, with [`QcFlags::CLIPPED`], and the survey ends with the count
/// of full-scale conversions in its filters' span; frames of at most
/// [`MAX_PAYLOAD_LEN`] = 176 bytes (the larger `Info`).
pub const PROTOCOL_VERSION: u8 = 6;
/// Calibration bytes in one chunk message.
pub const LINK_CHUNK: usize = 128;
/// Longest frame payload (version + message + CRC), bytes: the largest message,
/// an `Info` with every name and number at its longest (169 bytes), or a chunk, fits.
pub const MAX_PAYLOAD_LEN: usize = 176;
/// Longest encoded frame including the delimiter, bytes.
pub const MAX_FRAME_LEN: usize = crate::cobs::max_encoded_len(MAX_PAYLOAD_LEN) + 1;

/// The postcard variant index of every variant on the wire: the module docs'
/// table, as constants. A peer decodes by these numbers, so they change only with
/// [`PROTOCOL_VERSION`].
pub mod variant {
    /// [`super::Request`] variants.
    pub mod request {
        /// `Ping`.
        pub const PING: u32 = 0;
        /// `GetInfo`.
        pub const GET_INFO: u32 = 1;
        /// `GetCalibration`.
        pub const GET_CALIBRATION: u32 = 2;
        /// `BeginCalibration`.
        pub const BEGIN_CALIBRATION: u32 = 3;
        /// `StartStream`.
        pub const START_STREAM: u32 = 4;
        /// `StopStream`.
        pub const STOP_STREAM: u32 = 5;
        /// `SetOrientation`.
        pub const SET_ORIENTATION: u32 = 6;
        /// `SetReference`.
        pub const SET_REFERENCE: u32 = 7;
        /// `CalibrationChunk`.
        pub const CALIBRATION_CHUNK: u32 = 8;
        /// `CommitCalibration`.
        pub const COMMIT_CALIBRATION: u32 = 9;
        /// `AbortCalibration`.
        pub const ABORT_CALIBRATION: u32 = 10;
        /// `SetTemperature`.
        pub const SET_TEMPERATURE: u32 = 11;
        /// `GetAudit`.
        pub const GET_AUDIT: u32 = 12;
    }
    /// [`super::Response`] variants (and [`super::Streamed`]'s, which are two of them).
    pub mod response {
        /// `Pong`.
        pub const PONG: u32 = 0;
        /// `Info`.
        pub const INFO: u32 = 1;
        /// `Ack`.
        pub const ACK: u32 = 2;
        /// `Nack`.
        pub const NACK: u32 = 3;
        /// `Raw`.
        pub const RAW: u32 = 4;
        /// `Survey`.
        pub const SURVEY: u32 = 5;
        /// `Calibration`.
        pub const CALIBRATION: u32 = 6;
        /// `VersionMismatch`.
        pub const VERSION_MISMATCH: u32 = 7;
        /// `Audit`.
        pub const AUDIT: u32 = 8;
        /// `Log`.
        pub const LOG: u32 = 9;
    }
    /// [`super::Command`] variants: the same as the requests they name.
    pub mod command {
        pub use super::request::*;
    }
    /// [`super::NackReason`] variants.
    pub mod nack_reason {
        /// `BadBlob`.
        pub const BAD_BLOB: u32 = 0;
        /// `NoCalibration`.
        pub const NO_CALIBRATION: u32 = 1;
        /// `BadParameter`.
        pub const BAD_PARAMETER: u32 = 2;
        /// `Unsupported`.
        pub const UNSUPPORTED: u32 = 3;
        /// `ProbeMismatch`.
        pub const PROBE_MISMATCH: u32 = 4;
        /// `Upload`.
        pub const UPLOAD: u32 = 5;
        /// `Unsigned`.
        pub const UNSIGNED: u32 = 6;
        /// `OtherKey`.
        pub const OTHER_KEY: u32 = 7;
        /// `BadSignature`.
        pub const BAD_SIGNATURE: u32 = 8;
    }
    /// [`super::UploadFault`] variants.
    pub mod upload_fault {
        /// `NotStarted`.
        pub const NOT_STARTED: u32 = 0;
        /// `Offset`.
        pub const OFFSET: u32 = 1;
        /// `Overrun`.
        pub const OVERRUN: u32 = 2;
        /// `Incomplete`.
        pub const INCOMPLETE: u32 = 3;
        /// `TooLarge`.
        pub const TOO_LARGE: u32 = 4;
    }
    /// [`super::BlobFault`] variants.
    pub mod blob_fault {
        /// `Truncated`.
        pub const TRUNCATED: u32 = 0;
        /// `Oversized`.
        pub const OVERSIZED: u32 = 1;
        /// `Length`.
        pub const LENGTH: u32 = 2;
        /// `Magic`.
        pub const MAGIC: u32 = 3;
        /// `Version`.
        pub const VERSION: u32 = 4;
        /// `Crc`.
        pub const CRC: u32 = 5;
        /// `Malformed`.
        pub const MALFORMED: u32 = 6;
        /// `Coefficient`.
        pub const COEFFICIENT: u32 = 7;
        /// `Sensors`.
        pub const SENSORS: u32 = 8;
    }
    /// [`super::CalibrationSource`] variants.
    pub mod calibration_source {
        /// `Flash`.
        pub const FLASH: u32 = 0;
        /// `Upload`.
        pub const UPLOAD: u32 = 1;
        /// `Preloaded`.
        pub const PRELOADED: u32 = 2;
    }
    /// [`super::ResetReason`] variants.
    pub mod reset_reason {
        /// `PowerOn`.
        pub const POWER_ON: u32 = 0;
        /// `Watchdog`.
        pub const WATCHDOG: u32 = 1;
        /// `HardFault`.
        pub const HARD_FAULT: u32 = 2;
        /// `Panic`.
        pub const PANIC: u32 = 3;
        /// `Software`.
        pub const SOFTWARE: u32 = 4;
        /// `Unknown`.
        pub const UNKNOWN: u32 = 5;
    }
    /// [`super::StoreFault`] variants.
    pub mod store_fault {
        /// `Flash`.
        pub const FLASH: u32 = 0;
        /// `Corrupted`.
        pub const CORRUPTED: u32 = 1;
        /// `Full`.
        pub const FULL: u32 = 2;
        /// `Layout`.
        pub const LAYOUT: u32 = 3;
    }
    /// [`super::StoreRefusal`] variants.
    pub mod store_refusal {
        /// `Blob`.
        pub const BLOB: u32 = 0;
        /// `ProbeMismatch`.
        pub const PROBE_MISMATCH: u32 = 1;
        /// `Unsigned`.
        pub const UNSIGNED: u32 = 2;
        /// `OtherKey`.
        pub const OTHER_KEY: u32 = 3;
        /// `BadSignature`.
        pub const BAD_SIGNATURE: u32 = 4;
        /// `Size`.
        pub const SIZE: u32 = 5;
    }
    /// [`super::StoreStatus`] variants.
    pub mod store_status {
        /// `NoStore`.
        pub const NO_STORE: u32 = 0;
        /// `Empty`.
        pub const EMPTY: u32 = 1;
        /// `Loaded`.
        pub const LOADED: u32 = 2;
        /// `Refused`.
        pub const REFUSED: u32 = 3;
        /// `Unreadable`.
        pub const UNREADABLE: u32 = 4;
    }
    /// [`super::LogMsg`] variants.
    pub mod log {
        /// `Booted`.
        pub const BOOTED: u32 = 0;
        /// `StoreCommitted`.
        pub const STORE_COMMITTED: u32 = 1;
        /// `StoreCommitFailed`.
        pub const STORE_COMMIT_FAILED: u32 = 2;
        /// `StackHighWater`.
        pub const STACK_HIGH_WATER: u32 = 3;
        /// `DutyCycle`.
        pub const DUTY_CYCLE: u32 = 4;
        /// `Board`.
        pub const BOARD: u32 = 5;
    }
    /// [`super::StreamKind`] variants.
    pub mod stream_kind {
        /// `Raw`.
        pub const RAW: u32 = 0;
        /// `Survey`.
        pub const SURVEY: u32 = 1;
        /// `RawAndSurvey`.
        pub const RAW_AND_SURVEY: u32 = 2;
    }
}

// The fieldless enums against the table, at compile time: without explicit
// discriminants, `as` gives the declaration position, which is postcard's index.
const _: () = {
    use variant::{blob_fault as f, command as c, stream_kind as k};
    assert!(StreamKind::Raw as u32 == k::RAW);
    assert!(StreamKind::Survey as u32 == k::SURVEY);
    assert!(StreamKind::RawAndSurvey as u32 == k::RAW_AND_SURVEY);
    assert!(Command::Ping as u32 == c::PING);
    assert!(Command::GetInfo as u32 == c::GET_INFO);
    assert!(Command::GetCalibration as u32 == c::GET_CALIBRATION);
    assert!(Command::BeginCalibration as u32 == c::BEGIN_CALIBRATION);
    assert!(Command::StartStream as u32 == c::START_STREAM);
    assert!(Command::StopStream as u32 == c::STOP_STREAM);
    assert!(Command::SetOrientation as u32 == c::SET_ORIENTATION);
    assert!(Command::SetReference as u32 == c::SET_REFERENCE);
    assert!(Command::CalibrationChunk as u32 == c::CALIBRATION_CHUNK);
    assert!(Command::CommitCalibration as u32 == c::COMMIT_CALIBRATION);
    assert!(Command::AbortCalibration as u32 == c::ABORT_CALIBRATION);
    assert!(Command::SetTemperature as u32 == c::SET_TEMPERATURE);
    assert!(Command::GetAudit as u32 == c::GET_AUDIT);
    assert!(BlobFault::Truncated as u32 == f::TRUNCATED);
    assert!(BlobFault::Oversized as u32 == f::OVERSIZED);
    assert!(BlobFault::Length as u32 == f::LENGTH);
    assert!(BlobFault::Magic as u32 == f::MAGIC);
    assert!(BlobFault::Version as u32 == f::VERSION);
    assert!(BlobFault::Crc as u32 == f::CRC);
    assert!(BlobFault::Malformed as u32 == f::MALFORMED);
    assert!(BlobFault::Coefficient as u32 == f::COEFFICIENT);
    assert!(BlobFault::Sensors as u32 == f::SENSORS);
    {
        use variant::calibration_source as s;
        assert!(CalibrationSource::Flash as u32 == s::FLASH);
        assert!(CalibrationSource::Upload as u32 == s::UPLOAD);
        assert!(CalibrationSource::Preloaded as u32 == s::PRELOADED);
    }
    {
        use variant::reset_reason as r;
        assert!(ResetReason::PowerOn as u32 == r::POWER_ON);
        assert!(ResetReason::Watchdog as u32 == r::WATCHDOG);
        assert!(ResetReason::HardFault as u32 == r::HARD_FAULT);
        assert!(ResetReason::Panic as u32 == r::PANIC);
        assert!(ResetReason::Software as u32 == r::SOFTWARE);
        assert!(ResetReason::Unknown as u32 == r::UNKNOWN);
    }
    {
        use variant::store_fault as s;
        assert!(StoreFault::Flash as u32 == s::FLASH);
        assert!(StoreFault::Corrupted as u32 == s::CORRUPTED);
        assert!(StoreFault::Full as u32 == s::FULL);
        assert!(StoreFault::Layout as u32 == s::LAYOUT);
    }
    // A request's command has the request's index (`Ack` and `Nack` carry it).
    assert!(
        Request::SetTemperature {
            temp_c: 0.0,
            rate_c_per_min: 0.0
        }
        .command() as u32
            == variant::request::SET_TEMPERATURE
    );
    assert!(Request::GetAudit.command() as u32 == variant::request::GET_AUDIT);
    // The largest messages fit a frame: a chunk with its header (variant, offset
    // and length varints of up to 3 bytes each, total) and the version and CRC.
    assert!(1 + 1 + 3 + 3 + 2 + LINK_CHUNK + 4 <= MAX_PAYLOAD_LEN);
    // Every blob fits the chunk offsets (`u16`).
    assert!(mwd_core::blob::MAX_BLOB_LEN <= u16::MAX as usize);
};

/// Calibration bytes of one chunk.
pub type Chunk = heapless::Vec<u8, LINK_CHUNK>;

/// A name on the link (firmware, serial, probe id): at most 32 bytes of UTF-8.
pub type Name = heapless::String<32>;

/// What a stream carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StreamKind {
    /// Raw ADC counts of every sample (for stand capture).
    Raw,
    /// Filtered, corrected surveys.
    Survey,
    /// Each sample's raw counts followed by its survey (for parity checks: the host
    /// can recompute the survey from the same counts).
    RawAndSurvey,
}

/// Host → probe. One message lives on the stack at a time; the largest is a chunk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Request {
    /// Are you there? Answered with [`Response::Pong`].
    Ping {
        /// Echoed back.
        nonce: u32,
    },
    /// Answered with [`Response::Info`].
    GetInfo,
    /// Answered with the loaded blob's bytes from `offset`, at most [`LINK_CHUNK`]
    /// of them ([`Response::Calibration`]), or a Nack when none is loaded or
    /// `offset` is beyond its end.
    GetCalibration {
        /// First byte wanted.
        offset: u16,
    },
    /// Starts receiving a calibration of `total` bytes (forgetting any upload
    /// under way); the one in force stays until a commit succeeds.
    BeginCalibration {
        /// The blob's length, bytes.
        total: u16,
    },
    /// Start streaming samples or surveys, one message per `decimation` samples.
    StartStream {
        /// What to stream.
        kind: StreamKind,
        /// Send one of every `decimation` samples (≥ 1).
        decimation: u16,
    },
    /// Stop streaming.
    StopStream,
    /// Simulated probes only: put the simulated stand at this orientation.
    SetOrientation {
        /// Inclination, degrees.
        inc: f32,
        /// Magnetic azimuth, degrees.
        azi: f32,
        /// High-side toolface, degrees.
        hs: f32,
    },
    /// The local field surveys are QC'd against (|B| and dip; |G| is always
    /// checked against 1 g). Until set, only |G| is checked.
    SetReference {
        /// Expected |B|, nT (> 0).
        b_total: f32,
        /// Expected dip, degrees (−90 to 90).
        dip: f32,
    },
    /// The next bytes of the upload: `offset` must be the count received so far
    /// (no gap, no overlap) and the chunk must end within the announced total.
    CalibrationChunk {
        /// Where these bytes go in the blob.
        offset: u16,
        /// The bytes.
        bytes: Chunk,
    },
    /// Verifies the received blob whole and, if it is good, fitted for this
    /// probe (its probe id is this probe's serial) and, on a probe with a trusted
    /// key, signed by that key, makes it the calibration.
    CommitCalibration {
        /// Commissioning: take a blob fitted under another id (a new probe's
        /// first calibration, a renamed serial). Recorded, and reported in `Info`.
        commission: bool,
        /// The host's clock, Unix seconds (0: unknown): the probe has no clock of
        /// its own, so its audit trail records the upload's time as the host's.
        upload_time: u64,
    },
    /// Forgets the upload under way; the calibration in force stays.
    AbortCalibration,
    /// Simulated probes only: the simulated oven goes to `temp_c` and holds it, at
    /// once (`rate_c_per_min` 0) or from its temperature now at `|rate_c_per_min|`.
    SetTemperature {
        /// Target temperature, °C.
        temp_c: f32,
        /// How fast to get there, °C per minute (0: at once).
        rate_c_per_min: f32,
    },
    /// Answered with [`Response::Audit`]: the loaded calibration's audit trail
    /// (its own message, as `Info` has no room for a SHA-256).
    GetAudit,
}

impl Request {
    /// The postcard variant index of this request ([`variant::request`]).
    pub const fn variant_index(&self) -> u32 {
        self.command() as u32
    }

    /// The command this request is, for Acks and Nacks.
    pub const fn command(&self) -> Command {
        match self {
            Request::Ping { .. } => Command::Ping,
            Request::GetInfo => Command::GetInfo,
            Request::GetCalibration { .. } => Command::GetCalibration,
            Request::BeginCalibration { .. } => Command::BeginCalibration,
            Request::StartStream { .. } => Command::StartStream,
            Request::StopStream => Command::StopStream,
            Request::SetOrientation { .. } => Command::SetOrientation,
            Request::SetReference { .. } => Command::SetReference,
            Request::CalibrationChunk { .. } => Command::CalibrationChunk,
            Request::CommitCalibration { .. } => Command::CommitCalibration,
            Request::AbortCalibration => Command::AbortCalibration,
            Request::SetTemperature { .. } => Command::SetTemperature,
            Request::GetAudit => Command::GetAudit,
        }
    }
}

/// A request's kind, without its data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Command {
    /// [`Request::Ping`].
    Ping,
    /// [`Request::GetInfo`].
    GetInfo,
    /// [`Request::GetCalibration`].
    GetCalibration,
    /// [`Request::BeginCalibration`].
    BeginCalibration,
    /// [`Request::StartStream`].
    StartStream,
    /// [`Request::StopStream`].
    StopStream,
    /// [`Request::SetOrientation`].
    SetOrientation,
    /// [`Request::SetReference`].
    SetReference,
    /// [`Request::CalibrationChunk`].
    CalibrationChunk,
    /// [`Request::CommitCalibration`].
    CommitCalibration,
    /// [`Request::AbortCalibration`].
    AbortCalibration,
    /// [`Request::SetTemperature`].
    SetTemperature,
    /// [`Request::GetAudit`].
    GetAudit,
}

/// Why a request was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum NackReason {
    /// The blob did not verify (its [`mwd_core::blob::BlobError`], in words).
    BadBlob(BlobFault),
    /// No calibration is loaded.
    NoCalibration,
    /// A parameter is out of range.
    BadParameter,
    /// This probe does not support the request (e.g. a real probe asked to move).
    Unsupported,
    /// The blob was fitted for another probe: its probe id is not this probe's
    /// serial (`Info` has the serial). Commit with `commission` to take it anyway.
    ProbeMismatch,
    /// The chunked upload went wrong; the calibration in force stays.
    Upload(UploadFault),
    /// The probe has a trusted key and the blob carries no signature.
    Unsigned {
        /// The probe's trusted key id.
        probe: KeyId,
    },
    /// The blob is signed by another key than the probe's trusted one.
    OtherKey {
        /// The key id in the blob's signature block.
        blob: KeyId,
        /// The probe's trusted key id.
        probe: KeyId,
    },
    /// The blob names the probe's key but its signature does not verify: the
    /// blob (or its signature) was changed after signing.
    BadSignature,
}

/// A key id on the link: the first 8 bytes of SHA-256 of an Ed25519 public key
/// (`mwd_core::blob::signature::key_id`).
pub type KeyId = [u8; 8];

/// A key id or digest as 16 lower-case hex digits (as `inspect` prints them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Hex8(pub [u8; 8]);

impl core::fmt::Display for Hex8 {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

impl NackReason {
    /// The postcard variant index of this reason ([`variant::nack_reason`]).
    pub const fn variant_index(&self) -> u32 {
        use variant::nack_reason as v;
        match self {
            NackReason::BadBlob(_) => v::BAD_BLOB,
            NackReason::NoCalibration => v::NO_CALIBRATION,
            NackReason::BadParameter => v::BAD_PARAMETER,
            NackReason::Unsupported => v::UNSUPPORTED,
            NackReason::ProbeMismatch => v::PROBE_MISMATCH,
            NackReason::Upload(_) => v::UPLOAD,
            NackReason::Unsigned { .. } => v::UNSIGNED,
            NackReason::OtherKey { .. } => v::OTHER_KEY,
            NackReason::BadSignature => v::BAD_SIGNATURE,
        }
    }
}

/// What went wrong in a chunked upload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum UploadFault {
    /// A chunk or commit without a `BeginCalibration` (or after it was committed
    /// or aborted).
    NotStarted,
    /// A chunk not at the next offset: a gap or an overlap.
    Offset {
        /// The offset the probe expects next (bytes received so far).
        expected: u16,
    },
    /// A chunk running past the announced total.
    Overrun {
        /// The announced total.
        total: u16,
    },
    /// A commit before every byte arrived.
    Incomplete {
        /// Bytes received.
        received: u16,
        /// Bytes announced.
        total: u16,
    },
    /// The announced total is more than the probe holds (or zero).
    TooLarge {
        /// The largest blob the probe holds, bytes.
        capacity: u16,
    },
}

impl UploadFault {
    /// The postcard variant index of this fault ([`variant::upload_fault`]).
    pub const fn variant_index(&self) -> u32 {
        use variant::upload_fault as v;
        match self {
            UploadFault::NotStarted => v::NOT_STARTED,
            UploadFault::Offset { .. } => v::OFFSET,
            UploadFault::Overrun { .. } => v::OVERRUN,
            UploadFault::Incomplete { .. } => v::INCOMPLETE,
            UploadFault::TooLarge { .. } => v::TOO_LARGE,
        }
    }
}

impl core::fmt::Display for UploadFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            UploadFault::NotStarted => f.write_str("no upload under way"),
            UploadFault::Offset { expected } => {
                write!(
                    f,
                    "chunk out of sequence (the probe expected offset {expected})"
                )
            }
            UploadFault::Overrun { total } => {
                write!(f, "chunk runs past the announced {total} bytes")
            }
            UploadFault::Incomplete { received, total } => {
                write!(f, "commit after {received} of {total} bytes")
            }
            UploadFault::TooLarge { capacity } => {
                write!(
                    f,
                    "blob length not 1…{capacity} bytes (the probe's capacity)"
                )
            }
        }
    }
}

impl core::fmt::Display for NackReason {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            NackReason::BadBlob(b) => write!(f, "the blob does not verify ({b:?})"),
            NackReason::NoCalibration => f.write_str("no calibration is loaded"),
            NackReason::BadParameter => f.write_str("a parameter is out of range"),
            NackReason::Unsupported => f.write_str("this probe does not support it"),
            NackReason::ProbeMismatch => f.write_str(
                "the blob was fitted for another probe (its id is not this probe's serial)",
            ),
            NackReason::Upload(u) => write!(f, "upload: {u}"),
            NackReason::Unsigned { probe } => write!(
                f,
                "the blob is unsigned; this probe accepts only blobs signed by key {}",
                Hex8(*probe)
            ),
            NackReason::OtherKey { blob, probe } => write!(
                f,
                "the blob is signed by key {}; this probe accepts only key {}",
                Hex8(*blob),
                Hex8(*probe)
            ),
            NackReason::BadSignature => f.write_str(
                "the blob's signature does not verify with this probe's key: the blob or its signature was changed",
            ),
        }
    }
}

/// A blob fault, as carried over the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BlobFault {
    /// Too short.
    Truncated,
    /// Too long.
    Oversized,
    /// Length field disagrees.
    Length,
    /// Not a blob.
    Magic,
    /// Unknown format version.
    Version,
    /// CRC mismatch.
    Crc,
    /// Undecodable payload.
    Malformed,
    /// Unusable coefficient.
    Coefficient,
    /// Triads the probe cannot survey with (a magnetometer alone, or none).
    Sensors,
}

impl From<mwd_core::blob::BlobError> for BlobFault {
    fn from(e: mwd_core::blob::BlobError) -> Self {
        use mwd_core::blob::BlobError as E;
        match e {
            E::Truncated { .. } => BlobFault::Truncated,
            E::Oversized { .. } | E::BufferTooSmall => BlobFault::Oversized,
            E::TrailingBytes { .. } => BlobFault::Length,
            E::BadMagic { .. } => BlobFault::Magic,
            E::UnknownVersion(_) => BlobFault::Version,
            E::BadCrc { .. } => BlobFault::Crc,
            E::InvalidCoefficient { .. } | E::InvalidAtTemperature { .. } => BlobFault::Coefficient,
            E::MissingTriad(_) | E::NoTriad => BlobFault::Sensors,
            _ => BlobFault::Malformed,
        }
    }
}

/// A calibrated temperature range on the link, °C.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TemperatureSpan {
    /// Lowest calibrated temperature, °C.
    pub min_c: f32,
    /// Highest calibrated temperature, °C.
    pub max_c: f32,
}

/// The calibration a probe runs, as `Info` reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationInfo {
    /// The probe id the blob was fitted for.
    pub probe_id: Name,
    /// When it was fitted, Unix seconds.
    pub fit_time: u64,
    /// The blob's length, bytes.
    pub bytes: u16,
    /// The calibrated range of a temperature model; `None` for a
    /// single-temperature calibration.
    pub range: Option<TemperatureSpan>,
    /// Loaded with the commissioning override although its probe id is not the
    /// probe's serial.
    pub commissioned: bool,
    /// The calibration holds the accelerometer alone: surveys carry no azimuth,
    /// magnetic toolface, |B| or dip.
    pub accelerometer_only: bool,
    /// Where it came from this boot: the store, an upload, or the application.
    /// (Its stored generation is in [`CalibrationAudit`]: `Info` has no room.)
    pub source: CalibrationSource,
}

/// Where the running calibration came from since the probe booted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CalibrationSource {
    /// Read from the probe's calibration store at boot and checked again as an
    /// upload is.
    Flash,
    /// Uploaded over the link since boot.
    Upload,
    /// Handed to the probe by the program that runs it, at start (the emulator's
    /// `--cal` file, the measurement harness), neither stored nor uploaded.
    Preloaded,
}

/// Why the probe last reset, as the firmware found it at boot. New reasons go
/// at the end; a host matches with a fallback arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ResetReason {
    /// Power came on (or the reset pin): no earlier run left a reason.
    PowerOn,
    /// The watchdog expired: the serve loop stopped feeding it.
    Watchdog,
    /// A HardFault handler reset the probe.
    HardFault,
    /// The panic handler reset the probe.
    Panic,
    /// A reset the firmware asked for (a system reset request).
    Software,
    /// The board cannot tell (or the application did not say).
    Unknown,
}

impl core::fmt::Display for ResetReason {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ResetReason::PowerOn => "power-on",
            ResetReason::Watchdog => "watchdog (the serve loop stalled)",
            ResetReason::HardFault => "hard fault",
            ResetReason::Panic => "panic",
            ResetReason::Software => "software reset",
            ResetReason::Unknown => "unknown",
        })
    }
}

/// Why a calibration store operation failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum StoreFault {
    /// The flash driver reported an error (read, write or erase).
    Flash,
    /// The store's records are inconsistent in a way an interrupted write cannot
    /// leave them (flash damaged, or written by something else).
    Corrupted,
    /// No room for the blob, even after erasing superseded ones.
    Full,
    /// The store region does not suit the store (too small, misaligned, a sector
    /// too small for a blob).
    Layout,
}

impl core::fmt::Display for StoreFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            StoreFault::Flash => "the flash reported an error",
            StoreFault::Corrupted => "the store's records are corrupted",
            StoreFault::Full => "the store has no room for the blob",
            StoreFault::Layout => "the store region does not suit the store",
        })
    }
}

/// Why the newest stored blob was not loaded at boot: it failed the checks an
/// upload gets (as [`NackReason`] says for an upload).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum StoreRefusal {
    /// The blob does not verify (container, CRC, payload).
    Blob(BlobFault),
    /// It was fitted for another probe and not commissioned.
    ProbeMismatch,
    /// The probe has a trusted key and the blob is unsigned.
    Unsigned,
    /// The blob is signed by another key.
    OtherKey {
        /// The key id in the blob's signature block.
        blob: KeyId,
    },
    /// The signature names the probe's key but does not verify.
    BadSignature,
    /// Empty, or larger than the probe holds.
    Size,
}

impl StoreRefusal {
    /// The postcard variant index of this refusal ([`variant::store_refusal`]).
    pub const fn variant_index(&self) -> u32 {
        use variant::store_refusal as v;
        match self {
            StoreRefusal::Blob(_) => v::BLOB,
            StoreRefusal::ProbeMismatch => v::PROBE_MISMATCH,
            StoreRefusal::Unsigned => v::UNSIGNED,
            StoreRefusal::OtherKey { .. } => v::OTHER_KEY,
            StoreRefusal::BadSignature => v::BAD_SIGNATURE,
            StoreRefusal::Size => v::SIZE,
        }
    }
}

impl core::fmt::Display for StoreRefusal {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StoreRefusal::Blob(b) => write!(f, "the stored blob does not verify ({b:?})"),
            StoreRefusal::ProbeMismatch => {
                f.write_str("the stored blob was fitted for another probe")
            }
            StoreRefusal::Unsigned => {
                f.write_str("the stored blob is unsigned and this probe has a trusted key")
            }
            StoreRefusal::OtherKey { blob } => write!(
                f,
                "the stored blob is signed by key {}, not this probe's",
                Hex8(*blob)
            ),
            StoreRefusal::BadSignature => {
                f.write_str("the stored blob's signature does not verify")
            }
            StoreRefusal::Size => f.write_str("the stored blob's size is not one the probe holds"),
        }
    }
}

/// What the calibration store gave at boot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum StoreStatus {
    /// The board has no calibration store.
    NoStore,
    /// The store holds no committed blob: the probe booted uncalibrated.
    Empty,
    /// The newest committed blob passed its checks and runs.
    Loaded {
        /// Its generation (the store's commit counter).
        generation: u32,
    },
    /// The newest committed blob failed its checks: the probe booted
    /// uncalibrated (an older blob is never used in its place).
    Refused {
        /// Its generation.
        generation: u32,
        /// Why.
        reason: StoreRefusal,
    },
    /// The store could not be read: the probe booted uncalibrated.
    Unreadable(StoreFault),
}

impl StoreStatus {
    /// The postcard variant index of this status ([`variant::store_status`]).
    pub const fn variant_index(&self) -> u32 {
        use variant::store_status as v;
        match self {
            StoreStatus::NoStore => v::NO_STORE,
            StoreStatus::Empty => v::EMPTY,
            StoreStatus::Loaded { .. } => v::LOADED,
            StoreStatus::Refused { .. } => v::REFUSED,
            StoreStatus::Unreadable(_) => v::UNREADABLE,
        }
    }
}

impl core::fmt::Display for StoreStatus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StoreStatus::NoStore => f.write_str("no calibration store on this probe"),
            StoreStatus::Empty => f.write_str("empty (no calibration committed)"),
            StoreStatus::Loaded { generation } => {
                write!(f, "generation {generation} loaded at boot")
            }
            StoreStatus::Refused { generation, reason } => write!(
                f,
                "generation {generation} refused at boot: {reason} (booted uncalibrated)"
            ),
            StoreStatus::Unreadable(e) => {
                write!(f, "unreadable at boot: {e} (booted uncalibrated)")
            }
        }
    }
}

/// Something the probe reports on its own, unasked: numbers and codes, no text,
/// so a probe without a debugger says what a debugger console would have shown.
/// Sent as [`Response::Log`] between any other frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum LogMsg {
    /// The probe booted.
    Booted {
        /// Why it reset.
        reset_reason: ResetReason,
        /// What its calibration store gave.
        store: StoreStatus,
    },
    /// A committed upload was written to the store.
    StoreCommitted {
        /// Its generation.
        generation: u32,
    },
    /// A committed upload could not be written to the store: it runs from RAM
    /// and is lost at the next reset.
    StoreCommitFailed {
        /// Why.
        fault: StoreFault,
    },
    /// The deepest the stack has been since boot.
    StackHighWater {
        /// Bytes of stack used.
        bytes: u32,
    },
    /// The share of time the serve loop was busy (not asleep) over the last
    /// reporting period.
    DutyCycle {
        /// Busy time, per mille.
        busy_per_mille: u16,
    },
    /// A board-specific event: its firmware's documentation names the codes.
    Board {
        /// What happened.
        code: u16,
        /// A number that goes with it.
        value: u32,
    },
}

impl LogMsg {
    /// The postcard variant index of this message ([`variant::log`]).
    pub const fn variant_index(&self) -> u32 {
        use variant::log as v;
        match self {
            LogMsg::Booted { .. } => v::BOOTED,
            LogMsg::StoreCommitted { .. } => v::STORE_COMMITTED,
            LogMsg::StoreCommitFailed { .. } => v::STORE_COMMIT_FAILED,
            LogMsg::StackHighWater { .. } => v::STACK_HIGH_WATER,
            LogMsg::DutyCycle { .. } => v::DUTY_CYCLE,
            LogMsg::Board { .. } => v::BOARD,
        }
    }
}

impl core::fmt::Display for LogMsg {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LogMsg::Booted {
                reset_reason,
                store,
            } => write!(f, "booted (reset: {reset_reason}; store: {store})"),
            LogMsg::StoreCommitted { generation } => {
                write!(f, "calibration stored as generation {generation}")
            }
            LogMsg::StoreCommitFailed { fault } => write!(
                f,
                "calibration NOT stored ({fault}): it runs from RAM until the next reset"
            ),
            LogMsg::StackHighWater { bytes } => write!(f, "stack high water {bytes} bytes"),
            LogMsg::DutyCycle { busy_per_mille } => write!(
                f,
                "busy {}.{} % of the time",
                busy_per_mille / 10,
                busy_per_mille % 10
            ),
            LogMsg::Board { code, value } => write!(f, "board event {code} ({value})"),
        }
    }
}

/// What a probe is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeInfo {
    /// Firmware name and version.
    pub firmware: Name,
    /// Protocol version.
    pub protocol: u8,
    /// The probe's own serial number (empty: not provisioned, blobs are not
    /// checked against it).
    pub serial: Name,
    /// Sampling rate, Hz.
    pub sample_rate_hz: f32,
    /// FIR taps in the pipeline.
    pub fir_taps: u16,
    /// This is a simulator (accepts [`Request::SetOrientation`] and
    /// [`Request::SetTemperature`]).
    pub simulated: bool,
    /// The loaded calibration, if any.
    pub calibration: Option<CalibrationInfo>,
    /// The probe's latest temperature reading, centi-°C.
    pub temperature_centi_c: Option<i16>,
    /// Frames the probe dropped because its transmit queue was full (since it
    /// started; saturating).
    pub dropped_frames: u32,
    /// The key id of the shop key the probe was provisioned with: it loads only
    /// blobs signed by it. `None`: no key, signatures are not checked.
    pub trusted_key: Option<KeyId>,
    /// Why the probe last reset.
    pub reset_reason: ResetReason,
    /// Conversions the ADC made that the probe never read (it fell behind by
    /// more than the ADC buffers), since it started; saturating.
    pub missed_conversions: u32,
    /// Gaps those made in the conversion sequence: the filters restarted (and
    /// surveys were unsettled) after each; saturating.
    pub gaps: u32,
}

/// The audit trail of the loaded calibration (`GetAudit`), kept since it was
/// committed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CalibrationAudit {
    /// SHA-256 of the unsigned blob (header to CRC): its first 8 bytes are the
    /// calibration digest surveys carry.
    pub sha256: [u8; 32],
    /// When it was fitted, Unix seconds (the blob's fit time).
    pub fit_time: u64,
    /// The key id in its signature block (`None`: unsigned).
    pub signer: Option<KeyId>,
    /// Its signature was verified with the probe's trusted key (false on a probe
    /// without one, which does not check signatures).
    pub verified: bool,
    /// The host's clock at the commit, Unix seconds (0: unknown, or loaded at
    /// boot rather than over the link).
    pub upload_time: u64,
    /// The probe's sample counter (the `seq` of streamed messages) at the commit:
    /// surveys with a later `seq` were corrected by it.
    pub upload_seq: u32,
    /// Which committed upload since boot it was (1 the first; 0: loaded at boot).
    pub upload_number: u32,
    /// Where it came from this boot.
    pub source: CalibrationSource,
    /// Its generation in the calibration store (`None`: not stored, because the
    /// probe has no store, storing it failed, or it was preloaded).
    pub generation: Option<u32>,
}

/// Answer to [`Request::GetAudit`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct AuditInfo {
    /// Uploads committed (accepted) over the link since boot.
    pub uploads: u32,
    /// Commits refused since boot (a bad blob, another probe, a signature).
    pub refused: u32,
    /// The loaded calibration's trail (`None`: none loaded).
    pub calibration: Option<CalibrationAudit>,
    /// What the calibration store gave at boot.
    pub store: StoreStatus,
    /// Why the last accepted commit could not be stored (`None`: it was, or
    /// none since boot): that calibration runs from RAM and is lost at a reset.
    pub commit_fault: Option<StoreFault>,
}

/// One raw sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RawSampleMsg {
    /// Sample counter.
    pub seq: u32,
    /// Accelerometer x, y, z, then magnetometer x, y, z, ADC counts.
    pub counts: [i32; 6],
    /// The probe's temperature reading, centi-degrees Celsius.
    pub temperature_centi_c: Option<i16>,
}

/// One survey, computed by the probe.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurveyMsg {
    /// Sample counter.
    pub seq: u32,
    /// Inclination, degrees.
    pub inc: f32,
    /// Magnetic azimuth, degrees (`None` at vertical).
    pub azi: Option<f32>,
    /// Gravity toolface, degrees.
    pub gtf: Option<f32>,
    /// Magnetic toolface, degrees.
    pub mtf: Option<f32>,
    /// |G|, g.
    pub g_total: f32,
    /// |B|, nT (`None`: not measured, an accelerometer-only calibration).
    pub b_total: Option<f32>,
    /// Dip, degrees (`None`: not measured).
    pub dip: Option<f32>,
    /// The filters have settled (N samples since start or recalibration).
    pub settled: bool,
    /// Computed with a calibration (otherwise raw counts were taken as g and nT).
    pub calibrated: bool,
    /// The probe's QC of this survey against its reference field and, with a
    /// temperature model, of its temperature against the calibrated range.
    pub qc: QcFlags,
    /// The probe's temperature reading for this sample, centi-°C.
    pub temperature_centi_c: Option<i16>,
    /// The calibration digest (first 8 bytes of SHA-256 of the unsigned blob) of
    /// the calibration that corrected it; all zeros without a calibration (see
    /// [`SurveyMsg::digest`]). On the wire the 8 bytes as they are (postcard's
    /// `[u8; 8]`), written in one piece ([`digest_in_one_piece`]).
    #[serde(serialize_with = "digest_in_one_piece")]
    pub cal_digest: [u8; 8],
    /// Conversions at the ADC's full scale (a clipped reading) in the span of
    /// conversions this survey's filters hold; saturating. Non-zero sets
    /// [`QcFlags::CLIPPED`].
    pub clipped: u16,
}

impl SurveyMsg {
    /// The calibration digest, `None` without a calibration (all zeros).
    pub fn digest(&self) -> Option<[u8; 8]> {
        (self.cal_digest != [0; 8]).then_some(self.cal_digest)
    }
}

/// Writes 8 bytes as postcard writes a `[u8; 8]` (the bytes, in order, no
/// length), but as one `f64`'s bits (postcard: its 8 little-endian bytes), so
/// the probe's encoder copies them at once instead of byte by byte: 100
/// instructions of every 20 Hz survey frame (measure.sh). `f64::from_bits` and
/// `to_le_bytes` move bits and never touch them (no arithmetic, so a NaN pattern
/// is not canonicalized); a unit test checks the bytes against postcard's.
pub fn digest_in_one_piece<S: serde::Serializer>(d: &[u8; 8], s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(f64::from_bits(u64::from_le_bytes(*d)))
}

/// A survey's QC against the probe's QC limits (`mwd-probe`'s `ProbeConfig`; by
/// default DESIGN.md's: |G| within 2.5 mg of 1 g, |B| within 300 nT and dip within
/// 0.45° of the reference set by [`Request::SetReference`]) and, with a
/// temperature model, of the temperature it was corrected at; one bit per outcome
/// so it costs one byte on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct QcFlags(pub u16);

impl QcFlags {
    /// |G| is off.
    pub const G_TOTAL_FAILED: u16 = 1;
    /// |B| is off (only when checked).
    pub const B_TOTAL_FAILED: u16 = 2;
    /// Dip is off (only when checked).
    pub const DIP_FAILED: u16 = 4;
    /// |B| was checked (a reference was set).
    pub const B_TOTAL_CHECKED: u16 = 8;
    /// Dip was checked (a reference was set).
    pub const DIP_CHECKED: u16 = 16;
    /// A temperature model corrected this survey: its temperature was checked
    /// against the calibrated range.
    pub const TEMP_CHECKED: u16 = 32;
    /// `temp-range`: the temperature is outside the calibrated range, so the
    /// model was evaluated at the nearer end of it (clamped, not extrapolated).
    pub const TEMP_RANGE: u16 = 64;
    /// `temp-unknown`: no usable temperature reading (none, or not a finite
    /// number in range), so the model is that of the last good reading (the
    /// middle of the range before any).
    pub const TEMP_UNKNOWN: u16 = 128;
    /// `clipped`: conversions in the survey's span were at the ADC's full scale,
    /// so the survey averages readings that are not the sensor's (vibration
    /// beyond the range is then rectified into a bias): it never passes.
    pub const CLIPPED: u16 = 256;

    /// The flags of a [`mwd_core::Qc`] verdict.
    pub fn from_qc<T: mwd_core::Real>(qc: &mwd_core::Qc<T>) -> Self {
        let mut f = 0;
        if !qc.g_total.pass {
            f |= Self::G_TOTAL_FAILED;
        }
        if let Some(c) = qc.b_total {
            f |= Self::B_TOTAL_CHECKED | if c.pass { 0 } else { Self::B_TOTAL_FAILED };
        }
        if let Some(c) = qc.dip {
            f |= Self::DIP_CHECKED | if c.pass { 0 } else { Self::DIP_FAILED };
        }
        Self(f)
    }

    /// The temperature bits of a survey corrected by a temperature model whose
    /// range check gave `r` (`NotFinite`: no usable reading).
    pub fn temperature(r: mwd_core::InRange) -> u16 {
        use mwd_core::InRange;
        Self::TEMP_CHECKED
            | match r {
                InRange::Inside => 0,
                InRange::Below | InRange::Above => Self::TEMP_RANGE,
                InRange::NotFinite => Self::TEMP_UNKNOWN,
            }
    }

    /// Every check made passed.
    pub fn pass(self) -> bool {
        const FAILED: u16 = QcFlags::G_TOTAL_FAILED
            | QcFlags::B_TOTAL_FAILED
            | QcFlags::DIP_FAILED
            | QcFlags::TEMP_RANGE
            | QcFlags::TEMP_UNKNOWN
            | QcFlags::CLIPPED;
        self.0 & FAILED == 0
    }

    /// The failed checks in words (`""` when none): `"Gtotal"`, `"Btotal"`, `"dip"`,
    /// `"temp-range"`, `"temp-unknown"`, `"clipped"`, space-separated.
    pub fn failures(self) -> heapless::String<64> {
        let mut s = heapless::String::new();
        for (bit, name) in [
            (Self::G_TOTAL_FAILED, "Gtotal"),
            (Self::B_TOTAL_FAILED, "Btotal"),
            (Self::DIP_FAILED, "dip"),
            (Self::TEMP_RANGE, "temp-range"),
            (Self::TEMP_UNKNOWN, "temp-unknown"),
            (Self::CLIPPED, "clipped"),
        ] {
            if self.0 & bit != 0 {
                if !s.is_empty() {
                    let _ = s.push(' ');
                }
                let _ = s.push_str(name);
            }
        }
        s
    }
}

/// Probe → host.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Response {
    /// Answer to a ping.
    Pong {
        /// The ping's nonce.
        nonce: u32,
    },
    /// Answer to GetInfo.
    Info(ProbeInfo),
    /// A request was carried out.
    Ack(Command),
    /// A request was refused; nothing changed.
    Nack {
        /// The request.
        command: Command,
        /// Why.
        reason: NackReason,
    },
    /// A streamed raw sample.
    Raw(RawSampleMsg),
    /// A streamed survey.
    Survey(SurveyMsg),
    /// Answer to GetCalibration: the loaded blob's bytes from `offset`.
    Calibration {
        /// The blob's length, bytes.
        total: u16,
        /// Where these bytes are in it.
        offset: u16,
        /// The bytes (at most [`LINK_CHUNK`]; fewer at the end).
        bytes: Chunk,
    },
    /// Answer to a frame of another protocol version (its CRC was good): this
    /// probe speaks [`PROTOCOL_VERSION`].
    VersionMismatch {
        /// The version the frame carried.
        received: u8,
    },
    /// Answer to GetAudit.
    Audit(AuditInfo),
    /// Unasked, at any time (between a request and its answer too): something
    /// the probe reports. A host that does not know the message drops the frame.
    Log(LogMsg),
}

impl Response {
    /// The postcard variant index of this response ([`variant::response`]).
    pub const fn variant_index(&self) -> u32 {
        use variant::response as v;
        match self {
            Response::Pong { .. } => v::PONG,
            Response::Info(_) => v::INFO,
            Response::Ack(_) => v::ACK,
            Response::Nack { .. } => v::NACK,
            Response::Raw(_) => v::RAW,
            Response::Survey(_) => v::SURVEY,
            Response::Calibration { .. } => v::CALIBRATION,
            Response::VersionMismatch { .. } => v::VERSION_MISMATCH,
            Response::Audit(_) => v::AUDIT,
            Response::Log(_) => v::LOG,
        }
    }
}

/// A streamed (unasked) message. It encodes exactly as the matching [`Response`]
/// variant (a host decodes it as a `Response`), but is a third of the size: a
/// `Response` has room for an `Info` or a chunk, which a probe would copy for
/// every sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Streamed {
    /// As [`Response::Raw`].
    Raw(RawSampleMsg),
    /// As [`Response::Survey`].
    Survey(SurveyMsg),
    /// As [`Response::Log`].
    Log(LogMsg),
}

impl Streamed {
    /// The postcard variant index of this message: its [`Response`] variant's.
    pub const fn variant_index(&self) -> u32 {
        match self {
            Streamed::Raw(_) => variant::response::RAW,
            Streamed::Survey(_) => variant::response::SURVEY,
            Streamed::Log(_) => variant::response::LOG,
        }
    }
}

impl Serialize for Streamed {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let index = self.variant_index();
        match self {
            Streamed::Raw(m) => s.serialize_newtype_variant("Response", index, "Raw", m),
            Streamed::Survey(m) => s.serialize_newtype_variant("Response", index, "Survey", m),
            Streamed::Log(m) => s.serialize_newtype_variant("Response", index, "Log", m),
        }
    }
}

impl From<Streamed> for Response {
    fn from(m: Streamed) -> Self {
        match m {
            Streamed::Raw(r) => Response::Raw(r),
            Streamed::Survey(s) => Response::Survey(s),
            Streamed::Log(l) => Response::Log(l),
        }
    }
}

/// Why a frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// Longer than [`MAX_FRAME_LEN`] before its delimiter.
    #[error("frame longer than {MAX_FRAME_LEN} bytes")]
    Oversized,
    /// Not valid COBS.
    #[error("frame is not valid COBS")]
    Cobs,
    /// Too short to hold version and CRC.
    #[error("frame too short")]
    Short,
    /// CRC mismatch.
    #[error("frame CRC mismatch")]
    Crc,
    /// Another protocol version.
    #[error("frame has protocol version {0}, this side speaks {PROTOCOL_VERSION}")]
    Version(u8),
    /// CRC fine, but the message does not decode.
    #[error("frame payload does not decode")]
    Payload,
    /// The output buffer is too small (sender side).
    #[error("message too large for a frame")]
    TooLarge,
}

/// Encodes `msg` as one frame (delimiter included) into `out`; returns its length.
///
/// In place, without a scratch buffer to clear: the payload is serialized a few
/// bytes into `out`, then COBS-encoded forward to the front while it is CRC'd (see
/// [`crate::cobs::InPlaceEncoder`]).
pub fn encode_frame<T: Serialize + ?Sized>(msg: &T, out: &mut [u8]) -> Result<usize, FrameError> {
    const FROM: usize = crate::cobs::overhead(MAX_PAYLOAD_LEN);
    let room = out.len().saturating_sub(FROM + 1).min(MAX_PAYLOAD_LEN);
    let payload = out.get_mut(FROM..FROM + room).ok_or(FrameError::TooLarge)?;
    let (version, body) = payload.split_first_mut().ok_or(FrameError::TooLarge)?;
    *version = PROTOCOL_VERSION;
    let body_room = body.len().saturating_sub(4);
    let n = crate::wire::to_slice(msg, body.get_mut(..body_room).unwrap_or(&mut []))
        .map_err(|_| FrameError::TooLarge)?;
    // One pass: COBS-encode version and message, CRC-ing each byte as it is read;
    // then append the CRC (at or after the read position: nothing is overwritten)
    // and encode it too.
    let mut cobs = crate::cobs::InPlaceEncoder::new();
    let mut crc = Crc32::new();
    cobs.encode(out, FROM, 1 + n, |b| crc.update(b))
        .ok_or(FrameError::TooLarge)?;
    *out.get_mut(FROM + 1 + n..)
        .and_then(|tail| tail.first_chunk_mut::<4>())
        .ok_or(FrameError::TooLarge)? = crc.finish().to_le_bytes();
    cobs.encode(out, FROM + 1 + n, 4, |_| ())
        .ok_or(FrameError::TooLarge)?;
    let enc = cobs.finish(out).ok_or(FrameError::TooLarge)?;
    *out.get_mut(enc).ok_or(FrameError::TooLarge)? = 0;
    Ok(enc + 1)
}

/// Decodes one frame's COBS bytes (without the delimiter), in place.
#[inline(never)]
pub fn decode_frame<T: DeserializeOwned>(cobs_bytes: &mut [u8]) -> Result<T, FrameError> {
    let n = crate::cobs::decode_in_place(cobs_bytes).ok_or(FrameError::Cobs)?;
    let frame = cobs_bytes.get(..n).ok_or(FrameError::Cobs)?;
    if n < 5 {
        return Err(FrameError::Short);
    }
    let (body, crc) = frame.split_at_checked(n - 4).ok_or(FrameError::Short)?;
    let stored = crc
        .first_chunk::<4>()
        .map(|c| u32::from_le_bytes(*c))
        .ok_or(FrameError::Short)?;
    if Crc32::checksum(body) != stored {
        return Err(FrameError::Crc);
    }
    let (version, payload) = body.split_first().ok_or(FrameError::Short)?;
    if *version != PROTOCOL_VERSION {
        return Err(FrameError::Version(*version));
    }
    match postcard::take_from_bytes::<T>(payload) {
        Ok((msg, [])) => Ok(msg),
        _ => Err(FrameError::Payload),
    }
}

/// Collects bytes into frames and decodes them; fixed buffer, no heap.
#[derive(Debug)]
pub struct FrameDecoder {
    buf: heapless::Vec<u8, MAX_FRAME_LEN>,
    overflow: bool,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        Self {
            buf: heapless::Vec::new(),
            overflow: false,
        }
    }

    /// Feeds one byte. At a delimiter, returns the frame's message or why it was
    /// dropped; otherwise `None`. Empty frames (repeated delimiters) are skipped.
    pub fn feed<T: DeserializeOwned>(&mut self, byte: u8) -> Option<Result<T, FrameError>> {
        if byte != 0 {
            if self.buf.push(byte).is_err() {
                self.overflow = true;
            }
            return None;
        }
        let result = if self.overflow {
            Some(Err(FrameError::Oversized))
        } else if self.buf.is_empty() {
            None
        } else {
            Some(decode_frame(&mut self.buf))
        };
        self.buf.clear();
        self.overflow = false;
        result
    }
}

/// Room for a frame on the wire: [`MAX_FRAME_LEN`] plus the leading delimiter.
pub const MAX_WIRE_FRAME_LEN: usize = MAX_FRAME_LEN + 1;

/// Encodes `msg` as sent on the wire: a leading `0x00`, which closes whatever partial
/// frame a broken earlier transfer left in the receiver (so this frame is not lost
/// with it), then the frame. Returns the length written to `out`.
pub fn encode_wire_frame<T: Serialize + ?Sized>(
    msg: &T,
    out: &mut [u8],
) -> Result<usize, FrameError> {
    let (lead, rest) = out.split_first_mut().ok_or(FrameError::TooLarge)?;
    *lead = 0;
    Ok(1 + encode_frame(msg, rest)?)
}

/// Writes one message to `w` as [`encode_wire_frame`] lays it out.
pub fn write_message<W: embedded_io::Write, T: Serialize + ?Sized>(
    w: &mut W,
    msg: &T,
) -> Result<(), LinkError<W::Error>> {
    MessageWriter::new().write(w, msg)
}

/// Writes messages as [`write_message`] does, through one frame buffer kept from
/// message to message (a probe's main loop then does not clear a frame buffer
/// for every sample it sends).
#[derive(Debug, Clone)]
pub struct MessageWriter {
    frame: [u8; MAX_WIRE_FRAME_LEN],
}

impl Default for MessageWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl MessageWriter {
    /// A writer with its buffer.
    pub const fn new() -> Self {
        Self {
            frame: [0; MAX_WIRE_FRAME_LEN],
        }
    }

    /// Writes one message to `w` and flushes it.
    pub fn write<W: embedded_io::Write, T: Serialize + ?Sized>(
        &mut self,
        w: &mut W,
        msg: &T,
    ) -> Result<(), LinkError<W::Error>> {
        let n = encode_wire_frame(msg, &mut self.frame).map_err(LinkError::Frame)?;
        w.write_all(self.frame.get(..n).unwrap_or(&[]))
            .map_err(LinkError::Io)?;
        w.flush().map_err(LinkError::Io)
    }
}

/// A link error: the transport's, or a frame's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkError<E> {
    /// The transport failed.
    Io(E),
    /// A frame could not be made.
    Frame(FrameError),
}

impl<E: core::fmt::Debug> core::fmt::Display for LinkError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LinkError::Io(e) => write!(f, "link transport failed: {e:?}"),
            LinkError::Frame(e) => write!(f, "link frame: {e}"),
        }
    }
}

impl<E: core::fmt::Debug> core::error::Error for LinkError<E> {}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first byte postcard writes for `value`: its variant index.
    fn index<T: Serialize>(value: &T) -> u32 {
        let mut buf = [0u8; 700];
        let bytes = postcard::to_slice(value, &mut buf).unwrap();
        let ours = &mut [0u8; 700];
        let n = crate::wire::to_slice(value, ours).unwrap();
        assert_eq!(&ours[..n], &bytes[..], "wire and postcard agree");
        u32::from(bytes[0])
    }

    /// One value of each variant, so each index in the table is checked against
    /// what serde's derive actually writes.
    fn covers<T: Serialize>(values: &[T], variant_index: impl Fn(&T) -> u32) {
        for (i, v) in values.iter().enumerate() {
            assert_eq!(index(v), variant_index(v), "declared position {i}");
            assert_eq!(variant_index(v), i as u32, "the table lists them in order");
        }
    }

    fn name(s: &str) -> Name {
        let mut n = Name::new();
        n.push_str(s).unwrap();
        n
    }

    /// The largest `Info` there can be: every name 32 bytes, every number at the
    /// top of its varint.
    pub(crate) fn largest_info() -> ProbeInfo {
        let long = "x".repeat(32);
        ProbeInfo {
            firmware: name(&long),
            protocol: PROTOCOL_VERSION,
            serial: name(&long),
            sample_rate_hz: 20.0,
            fir_taps: u16::MAX,
            simulated: true,
            calibration: Some(CalibrationInfo {
                probe_id: name(&long),
                fit_time: u64::MAX,
                bytes: u16::MAX,
                range: Some(TemperatureSpan {
                    min_c: -40.0,
                    max_c: 175.0,
                }),
                commissioned: true,
                accelerometer_only: true,
                source: CalibrationSource::Preloaded,
            }),
            temperature_centi_c: Some(i16::MIN),
            dropped_frames: u32::MAX,
            trusted_key: Some([0xFF; 8]),
            reset_reason: ResetReason::Unknown,
            missed_conversions: u32::MAX,
            gaps: u32::MAX,
        }
    }

    /// The largest `Audit`: every number at the top of its varint.
    pub(crate) fn largest_audit() -> AuditInfo {
        AuditInfo {
            uploads: u32::MAX,
            refused: u32::MAX,
            calibration: Some(CalibrationAudit {
                sha256: [0xFF; 32],
                fit_time: u64::MAX,
                signer: Some([0xFF; 8]),
                verified: true,
                upload_time: u64::MAX,
                upload_seq: u32::MAX,
                upload_number: u32::MAX,
                source: CalibrationSource::Preloaded,
                generation: Some(u32::MAX),
            }),
            store: StoreStatus::Refused {
                generation: u32::MAX,
                reason: StoreRefusal::OtherKey { blob: [0xFF; 8] },
            },
            commit_fault: Some(StoreFault::Layout),
        }
    }

    /// The largest `Log`.
    pub(crate) fn largest_log() -> LogMsg {
        LogMsg::Booted {
            reset_reason: ResetReason::Unknown,
            store: largest_audit().store,
        }
    }

    #[test]
    fn the_variant_table_is_what_postcard_writes() {
        let chunk = Chunk::new();
        covers(
            &[
                Request::Ping { nonce: 1 },
                Request::GetInfo,
                Request::GetCalibration { offset: 0 },
                Request::BeginCalibration { total: 1 },
                Request::StartStream {
                    kind: StreamKind::Raw,
                    decimation: 1,
                },
                Request::StopStream,
                Request::SetOrientation {
                    inc: 0.0,
                    azi: 0.0,
                    hs: 0.0,
                },
                Request::SetReference {
                    b_total: 1.0,
                    dip: 0.0,
                },
                Request::CalibrationChunk {
                    offset: 0,
                    bytes: chunk.clone(),
                },
                Request::CommitCalibration {
                    commission: false,
                    upload_time: 1,
                },
                Request::AbortCalibration,
                Request::SetTemperature {
                    temp_c: 25.0,
                    rate_c_per_min: 0.0,
                },
                Request::GetAudit,
            ],
            Request::variant_index,
        );
        let raw = RawSampleMsg {
            seq: 1,
            counts: [0; 6],
            temperature_centi_c: None,
        };
        let survey = SurveyMsg {
            seq: 1,
            inc: 0.0,
            azi: None,
            gtf: None,
            mtf: None,
            g_total: 1.0,
            b_total: Some(1.0),
            dip: Some(0.0),
            settled: false,
            calibrated: false,
            qc: QcFlags(0),
            temperature_centi_c: Some(2500),
            cal_digest: [7; 8],
            clipped: 3,
        };
        covers(
            &[
                Response::Pong { nonce: 1 },
                Response::Info(largest_info()),
                Response::Ack(Command::Ping),
                Response::Nack {
                    command: Command::Ping,
                    reason: NackReason::Unsupported,
                },
                Response::Raw(raw),
                Response::Survey(survey),
                Response::Calibration {
                    total: 1,
                    offset: 0,
                    bytes: chunk,
                },
                Response::VersionMismatch { received: 2 },
                Response::Audit(largest_audit()),
                Response::Log(largest_log()),
            ],
            Response::variant_index,
        );
        covers(
            &[
                StoreRefusal::Blob(BlobFault::Crc),
                StoreRefusal::ProbeMismatch,
                StoreRefusal::Unsigned,
                StoreRefusal::OtherKey { blob: [1; 8] },
                StoreRefusal::BadSignature,
                StoreRefusal::Size,
            ],
            StoreRefusal::variant_index,
        );
        covers(
            &[
                StoreStatus::NoStore,
                StoreStatus::Empty,
                StoreStatus::Loaded { generation: 1 },
                StoreStatus::Refused {
                    generation: 1,
                    reason: StoreRefusal::Size,
                },
                StoreStatus::Unreadable(StoreFault::Flash),
            ],
            StoreStatus::variant_index,
        );
        covers(
            &[
                largest_log(),
                LogMsg::StoreCommitted { generation: 1 },
                LogMsg::StoreCommitFailed {
                    fault: StoreFault::Full,
                },
                LogMsg::StackHighWater { bytes: 1 },
                LogMsg::DutyCycle { busy_per_mille: 1 },
                LogMsg::Board { code: 1, value: 1 },
            ],
            LogMsg::variant_index,
        );
        covers(
            &[
                NackReason::BadBlob(BlobFault::Crc),
                NackReason::NoCalibration,
                NackReason::BadParameter,
                NackReason::Unsupported,
                NackReason::ProbeMismatch,
                NackReason::Upload(UploadFault::NotStarted),
                NackReason::Unsigned { probe: [1; 8] },
                NackReason::OtherKey {
                    blob: [1; 8],
                    probe: [2; 8],
                },
                NackReason::BadSignature,
            ],
            NackReason::variant_index,
        );
        covers(
            &[
                UploadFault::NotStarted,
                UploadFault::Offset { expected: 1 },
                UploadFault::Overrun { total: 1 },
                UploadFault::Incomplete {
                    received: 0,
                    total: 1,
                },
                UploadFault::TooLarge { capacity: 1 },
            ],
            UploadFault::variant_index,
        );
        for m in [
            Streamed::Raw(raw),
            Streamed::Survey(survey),
            Streamed::Log(largest_log()),
        ] {
            assert_eq!(index(&m), index(&Response::from(m)));
            assert_eq!(m.variant_index(), Response::from(m).variant_index());
        }
        // The fieldless ones, which the compile-time check covers, as a cross-check
        // of that check's premise (discriminant = postcard index).
        assert_eq!(index(&StreamKind::RawAndSurvey), 2);
        assert_eq!(index(&Command::SetTemperature), 11);
        assert_eq!(index(&BlobFault::Coefficient), 7);
        assert_eq!(index(&BlobFault::Sensors), 8);
        assert_eq!(index(&CalibrationSource::Preloaded), 2);
        assert_eq!(index(&ResetReason::Unknown), 5);
        assert_eq!(index(&StoreFault::Layout), 3);
    }

    /// The frame size is set by the largest messages: they fit, with little to
    /// spare (the probe holds a few frame buffers).
    #[test]
    fn the_largest_messages_fit_a_frame() {
        let full = {
            let mut c = Chunk::new();
            c.extend_from_slice(&[0xFF; LINK_CHUNK]).unwrap();
            c
        };
        let payload = |m: &dyn erased::Message| 1 + m.encoded_len() + 4;
        let info = payload(&Response::Info(largest_info()));
        let audit = payload(&Response::Audit(largest_audit()));
        let log = payload(&Response::Log(largest_log()));
        let down = payload(&Response::Calibration {
            total: u16::MAX,
            offset: u16::MAX,
            bytes: full.clone(),
        });
        let up = payload(&Request::CalibrationChunk {
            offset: u16::MAX,
            bytes: full,
        });
        for (what, n) in [
            ("Info", info),
            ("Audit", audit),
            ("Log", log),
            ("Calibration", down),
            ("CalibrationChunk", up),
        ] {
            assert!(n <= MAX_PAYLOAD_LEN, "{what}: {n} bytes");
        }
        let largest = info.max(down).max(up).max(audit);
        assert!(
            largest + 24 > MAX_PAYLOAD_LEN,
            "the largest message is {largest} bytes: the frame could shrink"
        );
        let mut buf = [0u8; MAX_FRAME_LEN];
        assert!(encode_frame(&Response::Info(largest_info()), &mut buf).is_ok());
    }

    /// Object-safe encoded length, for the table above.
    mod erased {
        pub trait Message {
            fn encoded_len(&self) -> usize;
        }
        impl<T: serde::Serialize> Message for T {
            fn encoded_len(&self) -> usize {
                let mut buf = [0u8; 700];
                crate::wire::to_slice(self, &mut buf).unwrap()
            }
        }
    }

    /// The digest's bytes go on the wire as they are, exactly as postcard writes a
    /// `[u8; 8]` (so a host decodes them with serde's array), whatever their bit
    /// pattern (NaN payloads, signalling or not, infinities, zeros).
    #[test]
    fn the_digest_is_its_eight_bytes_on_the_wire() {
        for d in [
            [0u8; 8],
            [0xFF; 8],
            [1, 0, 0, 0, 0, 0, 0xF0, 0x7F],
            [1, 0, 0, 0, 0, 0, 0xF8, 0xFF],
            [0, 0, 0, 0, 0, 0, 0xF0, 0x7F],
            [0xf4, 0xe8, 0x0d, 0xec, 0x0d, 0xa6, 0x9d, 0x99],
        ] {
            let mut ours = [0u8; 16];
            let n = crate::wire::to_slice(&Wrapped(d), &mut ours).unwrap();
            let plain = postcard::to_allocvec(&d).unwrap();
            assert_eq!(&ours[..n], plain.as_slice(), "{d:02x?}");
            let mut buf = [0u8; 16];
            let theirs = postcard::to_slice(&Wrapped(d), &mut buf).unwrap();
            assert_eq!(
                &*theirs,
                plain.as_slice(),
                "postcard through serialize_with"
            );
            let back: [u8; 8] = postcard::from_bytes(&ours[..8]).unwrap();
            assert_eq!(back, d);
        }
        #[derive(Serialize)]
        struct Wrapped(#[serde(serialize_with = "digest_in_one_piece")] [u8; 8]);
    }

    #[test]
    fn temperature_bits_fail_qc_and_are_named() {
        use mwd_core::InRange;
        assert_eq!(QcFlags(QcFlags::temperature(InRange::Inside)), QcFlags(32));
        assert!(QcFlags(QcFlags::temperature(InRange::Inside)).pass());
        for (r, word) in [
            (InRange::Below, "temp-range"),
            (InRange::Above, "temp-range"),
            (InRange::NotFinite, "temp-unknown"),
        ] {
            let q = QcFlags(QcFlags::temperature(r));
            assert!(!q.pass(), "{r:?}");
            assert_eq!(q.failures().as_str(), word);
        }
        let all = QcFlags(0x1FF);
        assert_eq!(
            all.failures().as_str(),
            "Gtotal Btotal dip temp-range temp-unknown clipped"
        );
    }

    /// A clipped survey fails QC whatever else passed, and says so.
    #[test]
    fn a_clipped_survey_never_passes() {
        let checked = QcFlags::B_TOTAL_CHECKED | QcFlags::DIP_CHECKED | QcFlags::TEMP_CHECKED;
        assert!(QcFlags(checked).pass());
        let q = QcFlags(checked | QcFlags::CLIPPED);
        assert!(!q.pass());
        assert_eq!(q.failures().as_str(), "clipped");
    }
}
