//! The probe's blob buffers and their size: what the server receives uploads
//! into and the store loads a committed calibration into.

use mwd_core::blob::signature::BLOCK_LEN;
use mwd_core::blob::{CRC_LEN, HEADER_LEN, MAX_BLOB_LEN, PROBE_ID_CAPACITY};

/// The largest blob the probe holds, bytes: the largest a format-version-2
/// calibration can be (a 32-byte probe id, a range, both triads with cubic drift in
/// every group: `8 + 1 + 32 + 8 + 1 + 16 + 2·390 + 4`) with its signature block
/// (78), below the format's [`MAX_BLOB_LEN`]. The probe holds two (the loaded
/// blob and an upload), so this is RAM.
pub const BLOB_CAPACITY: usize =
    HEADER_LEN + 1 + PROBE_ID_CAPACITY + 8 + 1 + 16 + 2 * V2_TRIAD_MAX + CRC_LEN + BLOCK_LEN;

/// Bytes of a version-2 triad with cubic drift in all six groups
/// (`mwd_core::blob::v2::triad_len(&[3; 6])`, checked by a test).
const V2_TRIAD_MAX: usize = (3 + 18) * 8 + 6 + 4 * 3 * 3 * 6;

const _: () = assert!(BLOB_CAPACITY <= MAX_BLOB_LEN);

/// The probe's two blob buffers (2 × [`BLOB_CAPACITY`] bytes), lent to a
/// [`crate::ProbeServer`] as [`mwd_core::pipeline::PipelineState`] is and for the same reason: a `const`,
/// all-zero value that firmware keeps in a `static` (`.bss`), so building the
/// server never copies 1.7 KB through its stack.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BlobBuffers(pub(crate) [[u8; BLOB_CAPACITY]; 2]);

impl BlobBuffers {
    /// Two empty buffers.
    pub const fn new() -> Self {
        Self([[0; BLOB_CAPACITY]; 2])
    }
}

impl Default for BlobBuffers {
    fn default() -> Self {
        Self::new()
    }
}
