//! Format version 1's payload, read for blobs written before temperature models:
//! postcard of the probe id (varint length, UTF-8), the fit time (varint), then the
//! accelerometer and the magnetometer triad, each three axes of `full_scale`,
//! `c0…c3`, then `w_xy`, `w_xz`, `w_yz`, then α, β, γ in degrees, every number an
//! `f64`. Read, never written: a version-1 blob is a single-temperature model.

use super::{validate, BlobError, PROBE_ID_CAPACITY};
use crate::ProbeModel;
use serde::Deserialize;

/// The version-1 payload as postcard lays it out.
#[derive(Deserialize)]
struct Payload {
    probe_id: heapless::String<PROBE_ID_CAPACITY>,
    fit_time: u64,
    model: ProbeModel<f64>,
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

/// A version-1 payload's probe id, fit time and model.
pub(super) type Decoded = (heapless::String<PROBE_ID_CAPACITY>, u64, ProbeModel<f64>);

/// Decodes and checks a version-1 payload. Not inlined, so the probe's stack holds
/// one decoder's locals at a time.
#[inline(never)]
pub(super) fn decode_payload(payload: &[u8]) -> Result<Decoded, BlobError> {
    let (p, left): (Payload, _) =
        postcard::take_from_bytes(payload).map_err(|_| BlobError::Malformed)?;
    if !left.is_empty() {
        return Err(BlobError::Malformed);
    }
    validate(&p.model)?;
    // postcard also reads non-canonical payloads (an overlong varint): refuse them,
    // so one calibration has exactly one blob. Only the two varints can be overlong
    // (the f64s are 8 bytes, the id's bytes are its bytes), so a canonical payload is
    // exactly this long. (A length check, not a re-encoding: the firmware links no
    // encoder, and so no panic path.)
    let id = p.probe_id.len();
    if payload.len() != varint_len(id as u64) + id + varint_len(p.fit_time) + MODEL_F64S * 8 {
        return Err(BlobError::Malformed);
    }
    Ok((p.probe_id, p.fit_time, p.model))
}
