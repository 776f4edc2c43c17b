//! Signing a coefficient blob with a calibration shop's Ed25519 key (docs/DESIGN.md
//! "Signed calibrations"). Key files are the tool's concern; the signature itself is
//! part of a calibration run, so a program fitting without the tool signs the same.

use crate::digest::hex;
use ed25519_dalek::{Signer, SigningKey};
use mwd_core::blob::signature::{self, verify, PublicKey, SignatureBlock};
use mwd_core::blob::{split_signature, BlobError, MAX_BLOB_LEN};

/// Why a blob could not be signed.
#[derive(Debug, thiserror::Error)]
pub enum SignError {
    /// Not a blob (its container does not check).
    #[error("{0}")]
    Blob(BlobError),
    /// Signed already, and not to be replaced.
    #[error("already signed (by key {}); --replace to sign it anew", hex(.key_id))]
    AlreadySigned {
        /// The existing block's key id.
        key_id: [u8; signature::KEY_ID_LEN],
    },
    /// The signed blob would not fit a probe.
    #[error("a signed blob would be {len} bytes, more than {MAX_BLOB_LEN}")]
    TooLong {
        /// Its length, bytes.
        len: usize,
    },
    /// The key's public half is not a valid Ed25519 point.
    #[error("the signing key: {0}")]
    Key(String),
    /// The probe's own verifier refuses the new signature.
    #[error("the new signature: {0}")]
    Verify(String),
}

/// The key id of a signing key.
pub fn signing_key_id(key: &SigningKey) -> [u8; signature::KEY_ID_LEN] {
    signature::key_id(&key.verifying_key().to_bytes())
}

/// `blob` signed by `key`. An already-signed blob is refused unless `replace`
/// (then its block is replaced). The blob's container must check (CRC and all),
/// so nothing that is not a blob is signed.
pub fn sign_blob(blob: &[u8], key: &SigningKey, replace: bool) -> Result<Vec<u8>, SignError> {
    let (unsigned, existing) = split_signature(blob).map_err(SignError::Blob)?;
    if let Some(b) = existing {
        if !replace {
            return Err(SignError::AlreadySigned { key_id: b.key_id });
        }
    }
    let block = SignatureBlock {
        key_id: signing_key_id(key),
        signature: key.sign(unsigned).to_bytes(),
    };
    let mut out = unsigned.to_vec();
    out.extend_from_slice(&block.to_bytes());
    if out.len() > MAX_BLOB_LEN {
        return Err(SignError::TooLong { len: out.len() });
    }
    // The verifier the probe would run accepts it (a check of the signer).
    let pk = PublicKey::from_bytes(&key.verifying_key().to_bytes())
        .map_err(|e| SignError::Key(e.to_string()))?;
    verify(unsigned, &block, &pk).map_err(|e| SignError::Verify(e.to_string()))?;
    Ok(out)
}
