//! The coefficient blob (`*.cal`): a probe's calibration as the firmware loads it.
//!
//! Layout (all little-endian):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `b"MWDC"` |
//! | 4 | 2 | format version (`u16`, currently 1) |
//! | 6 | 2 | payload length `L` (`u16`) |
//! | 8 | L | payload: [`Calibration`] in postcard encoding |
//! | 8+L | 4 | CRC-32/ISO-HDLC (the zlib CRC) of bytes `0..8+L` (`u32`) |
//!
//! postcard is not self-describing, so the version comes before the payload and a
//! new layout gets a new version. Decoding needs no allocation and refuses every
//! malformed input with its own [`BlobError`].

use crate::{ProbeModel, TriadModel};
use serde::{Deserialize, Serialize};

/// The magic tag at offset 0.
pub const MAGIC: [u8; 4] = *b"MWDC";
/// The format version this code writes and reads.
pub const FORMAT_VERSION: u16 = 1;
/// Largest accepted blob, bytes.
pub const MAX_BLOB_LEN: usize = 512;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 8;
/// Bytes of the trailing CRC.
pub const CRC_LEN: usize = 4;
/// Longest probe id, bytes of UTF-8.
pub const PROBE_ID_CAPACITY: usize = 32;

/// CRC-32/ISO-HDLC (zlib's `crc32`) of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    crate::crc32::Crc32::checksum(bytes)
}

pub use crate::sensor::Sensor;

/// Why a blob was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BlobError {
    /// Shorter than its header, or than the length the header declares.
    #[error("blob truncated: {found} bytes, need {needed}")]
    Truncated {
        /// Bytes needed.
        needed: usize,
        /// Bytes present.
        found: usize,
    },
    /// Longer than [`MAX_BLOB_LEN`].
    #[error("blob too large: {found} bytes, at most {max}")]
    Oversized {
        /// Bytes present.
        found: usize,
        /// The limit.
        max: usize,
    },
    /// Bytes after the CRC: the header's length does not match the input.
    #[error("blob length mismatch: header says {expected} bytes, input has {found}")]
    TrailingBytes {
        /// Length the header declares.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
    /// The first four bytes are not [`MAGIC`].
    #[error("not a calibration blob (magic bytes {found:#04x?}, not \"MWDC\")")]
    BadMagic {
        /// The bytes found.
        found: [u8; 4],
    },
    /// A format version this code does not know.
    #[error("unknown blob format version {0} (this build reads version {FORMAT_VERSION})")]
    UnknownVersion(u16),
    /// The CRC does not match the contents.
    #[error("blob CRC mismatch: stored {stored:#010x}, computed {computed:#010x}")]
    BadCrc {
        /// CRC stored in the blob.
        stored: u32,
        /// CRC of the contents.
        computed: u32,
    },
    /// The CRC matches but the payload does not decode, or is not the canonical
    /// encoding of what it decodes to (written by a faulty encoder).
    #[error("blob payload does not decode as a version {FORMAT_VERSION} calibration")]
    Malformed,
    /// A coefficient is unusable (non-finite, non-monotonic, or implausible: see
    /// [`implausible_field`]).
    #[error("blob has an invalid {sensor} coefficient: {field}")]
    InvalidCoefficient {
        /// The triad.
        sensor: Sensor,
        /// The parameter.
        field: crate::ModelField,
    },
    /// The probe id is longer than [`PROBE_ID_CAPACITY`] bytes.
    #[error("probe id longer than {PROBE_ID_CAPACITY} bytes")]
    ProbeIdTooLong,
    /// The output buffer cannot hold the encoded blob.
    #[error("output buffer too small for the blob")]
    BufferTooSmall,
}

/// Bytes of a postcard varint holding `v`.
const fn varint_len(mut v: u64) -> usize {
    let mut n = 1;
    while v >= 0x80 {
        v >>= 7;
        n += 1;
    }
    n
}

/// `f64`s in a probe model: per triad three axes of full scale and c0…c3, three
/// non-orthogonality terms and three angles.
const MODEL_F64S: usize = 2 * (3 * 5 + 3 + 3);

/// The length of the canonical postcard payload of `cal` (docs/DESIGN.md, blob).
fn canonical_payload_len(cal: &Calibration) -> usize {
    let id = cal.probe_id.len();
    varint_len(id as u64) + id + varint_len(cal.fit_time) + MODEL_F64S * 8
}

/// A probe's calibration: what `mwd-calib fit` writes and the firmware loads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The probe's serial or id, UTF-8.
    pub probe_id: heapless::String<PROBE_ID_CAPACITY>,
    /// When the fit was made, seconds since 1970-01-01T00:00:00Z.
    pub fit_time: u64,
    /// The correction parameters, in `f64` (the firmware narrows them to `f32`).
    pub model: ProbeModel<f64>,
}

/// Largest misalignment angle a blob may carry, degrees. A probe's sensors are
/// mounted to a fraction of a degree; the Table 1 truth needs 3.9°.
pub const MAX_MISALIGNMENT_DEG: f64 = 10.0;
/// Largest non-orthogonality entry `|w|` a blob may carry (Table 1 truth: 0.05).
pub const MAX_NON_ORTHOGONALITY: f64 = 0.2;
/// Range of a full scale and of the scale coefficient `c1` (in the raw and the
/// output unit: counts, volts, g, m/s², nT).
pub const SCALE_RANGE: (f64, f64) = (1e-6, 1e9);
/// Largest bias relative to the scale, `|c0| ≤ MAX_BIAS_RATIO · c1`.
pub const MAX_BIAS_RATIO: f64 = 10.0;

/// The first coefficient of `triad` that is finite but physically implausible
/// (see the constants above), or `None`.
pub fn implausible_field(triad: &TriadModel<f64>) -> Option<crate::ModelField> {
    use crate::{Axis, ModelField};
    let (lo, hi) = SCALE_RANGE;
    let in_range = |v: f64| (lo..=hi).contains(&v);
    for (axis, p) in [Axis::X, Axis::Y, Axis::Z]
        .into_iter()
        .zip(triad.axes.iter())
    {
        if !in_range(p.full_scale) {
            return Some(ModelField::FullScale(axis));
        }
        let [c0, c1, c2, c3] = p.coefficients;
        if !in_range(c1) {
            return Some(ModelField::Coefficient(axis, 1));
        }
        if c0.abs() > MAX_BIAS_RATIO * c1 {
            return Some(ModelField::Coefficient(axis, 0));
        }
        if c2.abs() > c1 {
            return Some(ModelField::Coefficient(axis, 2));
        }
        if c3.abs() > c1 {
            return Some(ModelField::Coefficient(axis, 3));
        }
    }
    let n = &triad.non_orthogonality;
    let m = &triad.misalignment;
    let w = [
        (n.w_xy, ModelField::NonOrthogonality("w_xy")),
        (n.w_xz, ModelField::NonOrthogonality("w_xz")),
        (n.w_yz, ModelField::NonOrthogonality("w_yz")),
    ];
    let angles = [
        (m.alpha, ModelField::Misalignment("alpha")),
        (m.beta, ModelField::Misalignment("beta")),
        (m.gamma, ModelField::Misalignment("gamma")),
    ];
    w.into_iter()
        .find(|(v, _)| v.abs() > MAX_NON_ORTHOGONALITY)
        .or_else(|| {
            angles
                .into_iter()
                .find(|(v, _)| v.abs() > MAX_MISALIGNMENT_DEG)
        })
        .map(|(_, field)| field)
}

/// Checks a model as the blob carries it: every coefficient finite, each axis
/// monotonic, and every value plausible ([`implausible_field`]).
pub fn validate(model: &ProbeModel<f64>) -> Result<(), BlobError> {
    for (sensor, triad) in model.triads() {
        if let Some(field) = triad.invalid_field().or_else(|| implausible_field(triad)) {
            return Err(BlobError::InvalidCoefficient { sensor, field });
        }
    }
    Ok(())
}

impl Calibration {
    /// A calibration for probe `probe_id`.
    pub fn new(probe_id: &str, fit_time: u64, model: ProbeModel<f64>) -> Result<Self, BlobError> {
        let mut id = heapless::String::new();
        id.push_str(probe_id)
            .map_err(|_| BlobError::ProbeIdTooLong)?;
        validate(&model)?;
        Ok(Self {
            probe_id: id,
            fit_time,
            model,
        })
    }

    /// Writes the blob into `out`, returning its length. Refuses an invalid model,
    /// so a blob that cannot be loaded is never written.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, BlobError> {
        validate(&self.model)?;
        let (header, rest) = out
            .split_at_mut_checked(HEADER_LEN)
            .ok_or(BlobError::BufferTooSmall)?;
        let payload_len = postcard::to_slice(self, rest)
            .map_err(|_| BlobError::BufferTooSmall)?
            .len();
        let total = HEADER_LEN + payload_len + CRC_LEN;
        if total > MAX_BLOB_LEN {
            return Err(BlobError::Oversized {
                found: total,
                max: MAX_BLOB_LEN,
            });
        }
        let len16 = u16::try_from(payload_len).map_err(|_| BlobError::Oversized {
            found: total,
            max: MAX_BLOB_LEN,
        })?;
        let mut h = [0u8; HEADER_LEN];
        let (m, vl) = h.split_at_mut(4);
        m.copy_from_slice(&MAGIC);
        let (v, l) = vl.split_at_mut(2);
        v.copy_from_slice(&FORMAT_VERSION.to_le_bytes());
        l.copy_from_slice(&len16.to_le_bytes());
        header.copy_from_slice(&h);
        let body = out
            .get(..HEADER_LEN + payload_len)
            .ok_or(BlobError::BufferTooSmall)?;
        let crc = crc32(body).to_le_bytes();
        out.get_mut(HEADER_LEN + payload_len..total)
            .ok_or(BlobError::BufferTooSmall)?
            .copy_from_slice(&crc);
        Ok(total)
    }

    /// The blob as a fixed-capacity byte vector.
    pub fn to_bytes(&self) -> Result<heapless::Vec<u8, MAX_BLOB_LEN>, BlobError> {
        let mut buf = [0u8; MAX_BLOB_LEN];
        let n = self.encode(&mut buf)?;
        let mut v = heapless::Vec::new();
        v.extend_from_slice(buf.get(..n).ok_or(BlobError::BufferTooSmall)?)
            .map_err(|_| BlobError::BufferTooSmall)?;
        Ok(v)
    }

    /// Reads and verifies a blob. Checks run in a fixed order (size, magic, version,
    /// length, CRC, payload, coefficients), so each corruption has one error.
    pub fn decode(bytes: &[u8]) -> Result<Self, BlobError> {
        let found = bytes.len();
        if found > MAX_BLOB_LEN {
            return Err(BlobError::Oversized {
                found,
                max: MAX_BLOB_LEN,
            });
        }
        let truncated = |needed| BlobError::Truncated { needed, found };
        let (header, rest) = bytes
            .split_first_chunk::<HEADER_LEN>()
            .ok_or(truncated(HEADER_LEN + CRC_LEN))?;
        if found < HEADER_LEN + CRC_LEN {
            return Err(truncated(HEADER_LEN + CRC_LEN));
        }
        let [m0, m1, m2, m3, v0, v1, l0, l1] = *header;
        if [m0, m1, m2, m3] != MAGIC {
            return Err(BlobError::BadMagic {
                found: [m0, m1, m2, m3],
            });
        }
        let version = u16::from_le_bytes([v0, v1]);
        if version != FORMAT_VERSION {
            return Err(BlobError::UnknownVersion(version));
        }
        let payload_len = usize::from(u16::from_le_bytes([l0, l1]));
        let expected = HEADER_LEN + payload_len + CRC_LEN;
        if expected > found {
            return Err(truncated(expected));
        }
        if expected < found {
            return Err(BlobError::TrailingBytes { expected, found });
        }
        let (payload, crc_bytes) = rest
            .split_at_checked(payload_len)
            .ok_or(truncated(expected))?;
        let stored = crc_bytes
            .first_chunk::<CRC_LEN>()
            .map(|c| u32::from_le_bytes(*c))
            .ok_or(truncated(expected))?;
        let computed = crc32(
            bytes
                .get(..HEADER_LEN + payload_len)
                .ok_or(truncated(expected))?,
        );
        if stored != computed {
            return Err(BlobError::BadCrc { stored, computed });
        }
        let (cal, left): (Self, _) =
            postcard::take_from_bytes(payload).map_err(|_| BlobError::Malformed)?;
        if !left.is_empty() {
            return Err(BlobError::Malformed);
        }
        validate(&cal.model)?;
        // postcard also reads non-canonical payloads (an overlong varint): refuse
        // them, so one calibration has exactly one blob. Only the two varints can
        // be overlong (the f64s are 8 bytes, the id's bytes are its bytes), so a
        // canonical payload is exactly as long as this. (A length check, not a
        // re-encoding: the firmware links no encoder, and so no panic path.)
        if payload.len() != canonical_payload_len(&cal) {
            return Err(BlobError::Malformed);
        }
        Ok(cal)
    }
}
