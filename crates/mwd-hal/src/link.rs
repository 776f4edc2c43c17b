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
//! | [`Request`] | 0 `Ping`, 1 `GetInfo`, 2 `GetCalibration`, 3 `SetCalibration`, 4 `StartStream`, 5 `StopStream`, 6 `SetOrientation`, 7 `SetReference` |
//! | [`Response`] | 0 `Pong`, 1 `Info`, 2 `Ack`, 3 `Nack`, 4 `Raw`, 5 `Survey`, 6 `Calibration` |
//! | [`Streamed`] | 4 `Raw`, 5 `Survey` (encoded as the [`Response`] variants) |
//! | [`Command`] | as [`Request`]: 0 `Ping`, 1 `GetInfo`, 2 `GetCalibration`, 3 `SetCalibration`, 4 `StartStream`, 5 `StopStream`, 6 `SetOrientation`, 7 `SetReference` |
//! | [`NackReason`] | 0 `BadBlob`, 1 `NoCalibration`, 2 `BadParameter`, 3 `Unsupported` |
//! | [`BlobFault`] | 0 `Truncated`, 1 `Oversized`, 2 `Length`, 3 `Magic`, 4 `Version`, 5 `Crc`, 6 `Malformed`, 7 `Coefficient` |
//! | [`StreamKind`] | 0 `Raw`, 1 `Survey`, 2 `RawAndSurvey` |
//!
//! (`Option` fields, e.g. in [`SurveyMsg`], are postcard's: 0 `None`, 1 `Some`.)

use mwd_core::crc32::Crc32;
use serde::{de::DeserializeOwned, Deserialize, Serialize};

/// The protocol version this code speaks.
///
/// 2: surveys carry QC flags, and `SetReference` sets their reference field.
pub const PROTOCOL_VERSION: u8 = 2;
/// Longest frame payload (version + message + CRC), bytes.
pub const MAX_PAYLOAD_LEN: usize = 600;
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
        /// `SetCalibration`.
        pub const SET_CALIBRATION: u32 = 3;
        /// `StartStream`.
        pub const START_STREAM: u32 = 4;
        /// `StopStream`.
        pub const STOP_STREAM: u32 = 5;
        /// `SetOrientation`.
        pub const SET_ORIENTATION: u32 = 6;
        /// `SetReference`.
        pub const SET_REFERENCE: u32 = 7;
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
    assert!(Command::SetCalibration as u32 == c::SET_CALIBRATION);
    assert!(Command::StartStream as u32 == c::START_STREAM);
    assert!(Command::StopStream as u32 == c::STOP_STREAM);
    assert!(Command::SetOrientation as u32 == c::SET_ORIENTATION);
    assert!(Command::SetReference as u32 == c::SET_REFERENCE);
    assert!(BlobFault::Truncated as u32 == f::TRUNCATED);
    assert!(BlobFault::Oversized as u32 == f::OVERSIZED);
    assert!(BlobFault::Length as u32 == f::LENGTH);
    assert!(BlobFault::Magic as u32 == f::MAGIC);
    assert!(BlobFault::Version as u32 == f::VERSION);
    assert!(BlobFault::Crc as u32 == f::CRC);
    assert!(BlobFault::Malformed as u32 == f::MALFORMED);
    assert!(BlobFault::Coefficient as u32 == f::COEFFICIENT);
    // A request's command has the request's index (`Ack` and `Nack` carry it).
    assert!(
        Request::SetReference {
            b_total: 0.0,
            dip: 0.0
        }
        .command() as u32
            == variant::request::SET_REFERENCE
    );
};

/// Largest blob one `SetCalibration` or `Calibration` message carries, bytes. A
/// single-temperature blob is 370 bytes; a temperature model can be larger than a
/// frame, and protocol 2 cannot carry it.
pub const LINK_BLOB_CAPACITY: usize = 512;

/// A blob carried by the link.
pub type BlobBytes = heapless::Vec<u8, LINK_BLOB_CAPACITY>;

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

/// Host → probe.
///
/// The calibration variant is large, and without a heap it cannot be boxed; one
/// message lives on the stack at a time.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Request {
    /// Are you there? Answered with [`Response::Pong`].
    Ping {
        /// Echoed back.
        nonce: u32,
    },
    /// Answered with [`Response::Info`].
    GetInfo,
    /// Answered with [`Response::Calibration`] (or a Nack when none is loaded).
    GetCalibration,
    /// Replace the calibration: verified whole, then swapped in, or refused.
    SetCalibration(BlobBytes),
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
}

impl Request {
    /// The postcard variant index of this request ([`variant::request`]).
    pub const fn variant_index(&self) -> u32 {
        use variant::request as v;
        match self {
            Request::Ping { .. } => v::PING,
            Request::GetInfo => v::GET_INFO,
            Request::GetCalibration => v::GET_CALIBRATION,
            Request::SetCalibration(_) => v::SET_CALIBRATION,
            Request::StartStream { .. } => v::START_STREAM,
            Request::StopStream => v::STOP_STREAM,
            Request::SetOrientation { .. } => v::SET_ORIENTATION,
            Request::SetReference { .. } => v::SET_REFERENCE,
        }
    }

    /// The command this request is, for Acks and Nacks.
    pub const fn command(&self) -> Command {
        match self {
            Request::Ping { .. } => Command::Ping,
            Request::GetInfo => Command::GetInfo,
            Request::GetCalibration => Command::GetCalibration,
            Request::SetCalibration(_) => Command::SetCalibration,
            Request::StartStream { .. } => Command::StartStream,
            Request::StopStream => Command::StopStream,
            Request::SetOrientation { .. } => Command::SetOrientation,
            Request::SetReference { .. } => Command::SetReference,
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
    /// [`Request::SetCalibration`].
    SetCalibration,
    /// [`Request::StartStream`].
    StartStream,
    /// [`Request::StopStream`].
    StopStream,
    /// [`Request::SetOrientation`].
    SetOrientation,
    /// [`Request::SetReference`].
    SetReference,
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
            _ => BlobFault::Malformed,
        }
    }
}

/// What a probe is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeInfo {
    /// Firmware name and version.
    pub firmware: heapless::String<32>,
    /// Protocol version.
    pub protocol: u8,
    /// Probe id of the loaded calibration (empty when none).
    pub probe_id: heapless::String<32>,
    /// Sampling rate, Hz.
    pub sample_rate_hz: f32,
    /// FIR taps in the pipeline.
    pub fir_taps: u16,
    /// A calibration is loaded.
    pub calibrated: bool,
    /// This is a simulator (accepts [`Request::SetOrientation`]).
    pub simulated: bool,
}

/// One raw sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RawSampleMsg {
    /// Sample counter.
    pub seq: u32,
    /// Accelerometer x, y, z, then magnetometer x, y, z, ADC counts.
    pub counts: [i32; 6],
    /// Temperature, centi-degrees Celsius.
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
    /// |B|, nT.
    pub b_total: f32,
    /// Dip, degrees.
    pub dip: f32,
    /// The filters have settled (N samples since start or recalibration).
    pub settled: bool,
    /// Computed with a calibration (otherwise raw counts were taken as g and nT).
    pub calibrated: bool,
    /// The probe's QC of this survey against its reference field.
    pub qc: QcFlags,
}

/// A survey's QC against the probe's QC limits (`mwd-probe`'s `ProbeConfig`; by
/// default DESIGN.md's: |G| within 2.5 mg of 1 g, |B| within 300 nT and dip within
/// 0.45° of the reference set by [`Request::SetReference`]), one bit per outcome
/// so it costs one byte on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct QcFlags(pub u8);

impl QcFlags {
    /// |G| is off.
    pub const G_TOTAL_FAILED: u8 = 1;
    /// |B| is off (only when checked).
    pub const B_TOTAL_FAILED: u8 = 2;
    /// Dip is off (only when checked).
    pub const DIP_FAILED: u8 = 4;
    /// |B| was checked (a reference was set).
    pub const B_TOTAL_CHECKED: u8 = 8;
    /// Dip was checked (a reference was set).
    pub const DIP_CHECKED: u8 = 16;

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

    /// Every check made passed.
    pub fn pass(self) -> bool {
        self.0 & (Self::G_TOTAL_FAILED | Self::B_TOTAL_FAILED | Self::DIP_FAILED) == 0
    }

    /// The failed checks in words (`""` when none): `"Gtotal"`, `"Btotal"`, `"dip"`,
    /// space-separated.
    pub fn failures(self) -> heapless::String<20> {
        let mut s = heapless::String::new();
        for (bit, name) in [
            (Self::G_TOTAL_FAILED, "Gtotal"),
            (Self::B_TOTAL_FAILED, "Btotal"),
            (Self::DIP_FAILED, "dip"),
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

/// Probe → host (large calibration variant: see [`Request`]).
#[allow(clippy::large_enum_variant)]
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
    /// Answer to GetCalibration: the loaded blob, byte for byte.
    Calibration(BlobBytes),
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
            Response::Calibration(_) => v::CALIBRATION,
        }
    }
}

/// A streamed message. It encodes exactly as the matching [`Response`] variant
/// (a host decodes it as a `Response`), but is a tenth of the size: a `Response`
/// has room for a 512-byte blob, which a probe would copy for every sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Streamed {
    /// As [`Response::Raw`].
    Raw(RawSampleMsg),
    /// As [`Response::Survey`].
    Survey(SurveyMsg),
}

impl Streamed {
    /// The postcard variant index of this message: its [`Response`] variant's.
    pub const fn variant_index(&self) -> u32 {
        match self {
            Streamed::Raw(_) => variant::response::RAW,
            Streamed::Survey(_) => variant::response::SURVEY,
        }
    }
}

impl Serialize for Streamed {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let index = self.variant_index();
        match self {
            Streamed::Raw(m) => s.serialize_newtype_variant("Response", index, "Raw", m),
            Streamed::Survey(m) => s.serialize_newtype_variant("Response", index, "Survey", m),
        }
    }
}

impl From<Streamed> for Response {
    fn from(m: Streamed) -> Self {
        match m {
            Streamed::Raw(r) => Response::Raw(r),
            Streamed::Survey(s) => Response::Survey(s),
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
/// message to message (a probe's main loop then does not clear a 600-byte buffer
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

    #[test]
    fn the_variant_table_is_what_postcard_writes() {
        let blob = BlobBytes::new();
        covers(
            &[
                Request::Ping { nonce: 1 },
                Request::GetInfo,
                Request::GetCalibration,
                Request::SetCalibration(blob.clone()),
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
            b_total: 1.0,
            dip: 0.0,
            settled: false,
            calibrated: false,
            qc: QcFlags(0),
        };
        covers(
            &[
                Response::Pong { nonce: 1 },
                Response::Info(ProbeInfo {
                    firmware: heapless::String::new(),
                    protocol: PROTOCOL_VERSION,
                    probe_id: heapless::String::new(),
                    sample_rate_hz: 20.0,
                    fir_taps: 111,
                    calibrated: false,
                    simulated: false,
                }),
                Response::Ack(Command::Ping),
                Response::Nack {
                    command: Command::Ping,
                    reason: NackReason::Unsupported,
                },
                Response::Raw(raw),
                Response::Survey(survey),
                Response::Calibration(blob),
            ],
            Response::variant_index,
        );
        covers(
            &[
                NackReason::BadBlob(BlobFault::Crc),
                NackReason::NoCalibration,
                NackReason::BadParameter,
                NackReason::Unsupported,
            ],
            NackReason::variant_index,
        );
        for m in [Streamed::Raw(raw), Streamed::Survey(survey)] {
            assert_eq!(index(&m), index(&Response::from(m)));
            assert_eq!(m.variant_index(), Response::from(m).variant_index());
        }
        // The fieldless ones, which the compile-time check covers, as a cross-check
        // of that check's premise (discriminant = postcard index).
        assert_eq!(index(&StreamKind::RawAndSurvey), 2);
        assert_eq!(index(&Command::SetReference), 7);
        assert_eq!(index(&BlobFault::Coefficient), 7);
    }
}
