//! The optional signature block after a blob's CRC, and its verifier.
//!
//! A signed blob is the unsigned blob, byte for byte (its header, payload and CRC
//! unchanged), followed by one block:
//!
//! | offset in the block | size | field |
//! |---|---|---|
//! | 0 | 4 | tag `b"MWDS"` |
//! | 4 | 2 | algorithm (`u16`, little-endian): 1 = Ed25519 (RFC 8032, pure) |
//! | 6 | 8 | key id: the first 8 bytes of SHA-256 of the 32-byte public key |
//! | 14 | 64 | the Ed25519 signature of every byte before the block (the unsigned blob) |
//!
//! The block is [`BLOCK_LEN`] = 78 bytes; a signed blob stays within
//! [`MAX_BLOB_LEN`]. Signing covers the whole unsigned blob (CRC included), so the
//! CRC still catches accidents before any key is consulted, and stripping the block
//! gives back the exact unsigned blob. The key id only names the key (a file name, a
//! lookup); trust comes from [`verify`] with a key the verifier already holds.
//!
//! Parsing needs nothing but the bytes (feature `blob`); the calibration digest
//! needs SHA-256 (feature `digest`); [`verify`] needs Ed25519 (feature
//! `signature`: ed25519-dalek without its default features, no allocation).

use super::{BlobError, CRC_LEN, HEADER_LEN, MAGIC, MAX_BLOB_LEN, READ_VERSIONS};

/// The tag at the start of a signature block.
pub const TAG: [u8; 4] = *b"MWDS";
/// Algorithm number of Ed25519 (RFC 8032, pure Ed25519 over the unsigned blob).
pub const ALGORITHM_ED25519: u16 = 1;
/// Bytes of a key id.
pub const KEY_ID_LEN: usize = 8;
/// Bytes of an Ed25519 signature.
pub const SIGNATURE_LEN: usize = 64;
/// Bytes of an Ed25519 public key.
pub const PUBLIC_KEY_LEN: usize = 32;
/// Bytes of a signature block.
pub const BLOCK_LEN: usize = 4 + 2 + KEY_ID_LEN + SIGNATURE_LEN;
/// Bytes of a calibration digest.
pub const DIGEST_LEN: usize = 8;

/// A parsed signature block: who signed (the key id) and the signature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SignatureBlock {
    /// First 8 bytes of SHA-256 of the signer's public key.
    pub key_id: [u8; KEY_ID_LEN],
    /// Ed25519 signature of the unsigned blob.
    pub signature: [u8; SIGNATURE_LEN],
}

impl SignatureBlock {
    /// The block's bytes, as appended after the CRC.
    pub fn to_bytes(&self) -> [u8; BLOCK_LEN] {
        let mut b = [0u8; BLOCK_LEN];
        let (tag, rest) = b.split_at_mut(4);
        tag.copy_from_slice(&TAG);
        let (alg, rest) = rest.split_at_mut(2);
        alg.copy_from_slice(&ALGORITHM_ED25519.to_le_bytes());
        let (id, sig) = rest.split_at_mut(KEY_ID_LEN);
        id.copy_from_slice(&self.key_id);
        sig.copy_from_slice(&self.signature);
        b
    }

    /// Parses exactly one block (`bytes` starts with [`TAG`]).
    fn parse(bytes: &[u8]) -> Result<Self, BlobError> {
        let found = bytes.len();
        let Some((block, _)) = bytes.split_first_chunk::<BLOCK_LEN>() else {
            return Err(BlobError::SignatureTruncated {
                needed: BLOCK_LEN,
                found,
            });
        };
        let (_, rest) = block.split_at(4);
        let (alg, rest) = rest.split_at(2);
        let algorithm = u16::from_le_bytes([
            *alg.first().ok_or(BlobError::Malformed)?,
            *alg.get(1).ok_or(BlobError::Malformed)?,
        ]);
        if algorithm != ALGORITHM_ED25519 {
            return Err(BlobError::UnknownSignatureAlgorithm(algorithm));
        }
        let (id, sig) = rest.split_at(KEY_ID_LEN);
        Ok(Self {
            key_id: id.try_into().map_err(|_| BlobError::Malformed)?,
            signature: sig.try_into().map_err(|_| BlobError::Malformed)?,
        })
    }
}

/// Splits a blob into the unsigned blob and its signature block, if it has one,
/// after checking the container: size, magic, version, length, what follows the
/// CRC (nothing, or exactly one well-formed block), then the CRC. The payload is
/// not decoded (that is [`super::Calibration::decode`]'s job).
pub fn split_signature(bytes: &[u8]) -> Result<(&[u8], Option<SignatureBlock>), BlobError> {
    let found = bytes.len();
    if found > MAX_BLOB_LEN {
        return Err(BlobError::Oversized {
            found,
            max: MAX_BLOB_LEN,
        });
    }
    let truncated = |needed| BlobError::Truncated { needed, found };
    let (header, _) = bytes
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
    if !READ_VERSIONS.contains(&version) {
        return Err(BlobError::UnknownVersion(version));
    }
    let payload_len = usize::from(u16::from_le_bytes([l0, l1]));
    let expected = HEADER_LEN + payload_len + CRC_LEN;
    let (unsigned, tail) = bytes
        .split_at_checked(expected)
        .ok_or(truncated(expected))?;
    let block = if tail.is_empty() {
        None
    } else if tail.starts_with(&TAG) {
        let block = SignatureBlock::parse(tail)?;
        let after = tail.get(BLOCK_LEN..).unwrap_or_default();
        if after.starts_with(&TAG) {
            return Err(BlobError::MultipleSignatures);
        }
        if !after.is_empty() {
            return Err(BlobError::TrailingBytes {
                expected: expected + BLOCK_LEN,
                found,
            });
        }
        Some(block)
    } else {
        return Err(BlobError::TrailingBytes { expected, found });
    };
    let (body, crc_bytes) = unsigned
        .split_at_checked(HEADER_LEN + payload_len)
        .ok_or(truncated(expected))?;
    let stored = crc_bytes
        .first_chunk::<CRC_LEN>()
        .map(|c| u32::from_le_bytes(*c))
        .ok_or(truncated(expected))?;
    let computed = super::crc32(body);
    if stored != computed {
        return Err(BlobError::BadCrc { stored, computed });
    }
    Ok((unsigned, block))
}

/// Appends a signature block to the unsigned blob of `len` bytes at the start of
/// `buf`, returning the signed length. Refuses a blob that already has one, or
/// no room.
pub fn append_signature(
    buf: &mut [u8],
    len: usize,
    block: &SignatureBlock,
) -> Result<usize, BlobError> {
    let (unsigned, existing) = split_signature(buf.get(..len).ok_or(BlobError::BufferTooSmall)?)?;
    if existing.is_some() {
        return Err(BlobError::MultipleSignatures);
    }
    let start = unsigned.len();
    let total = start + BLOCK_LEN;
    if total > MAX_BLOB_LEN {
        return Err(BlobError::Oversized {
            found: total,
            max: MAX_BLOB_LEN,
        });
    }
    buf.get_mut(start..total)
        .ok_or(BlobError::BufferTooSmall)?
        .copy_from_slice(&block.to_bytes());
    Ok(total)
}

/// The calibration digest: the first 8 bytes of SHA-256 of the unsigned blob
/// (header to CRC, without any signature block), so signing a blob does not change
/// which calibration it names. Surveys carry it (`cal_digest`, 16 hex digits).
#[cfg(feature = "digest")]
pub fn calibration_digest(unsigned: &[u8]) -> [u8; DIGEST_LEN] {
    digest_of(&sha256(unsigned))
}

/// SHA-256 of `bytes` (the probe's audit trail keeps the whole hash of the
/// unsigned blob; its first [`DIGEST_LEN`] bytes are the calibration digest).
#[cfg(feature = "digest")]
pub fn sha256(bytes: &[u8]) -> [u8; 32] {
    sha2::Digest::finalize(sha2::Digest::chain_update(
        <sha2::Sha256 as sha2::Digest>::new(),
        bytes,
    ))
    .into()
}

/// The calibration digest within a full SHA-256 of the unsigned blob.
pub fn digest_of(sha256: &[u8; 32]) -> [u8; DIGEST_LEN] {
    let mut out = [0u8; DIGEST_LEN];
    for (o, b) in out.iter_mut().zip(sha256.iter()) {
        *o = *b;
    }
    out
}

#[cfg(feature = "digest")]
fn first8(h: sha2::digest::Output<sha2::Sha256>) -> [u8; 8] {
    let mut out = [0u8; 8];
    for (o, b) in out.iter_mut().zip(h.iter()) {
        *o = *b;
    }
    out
}

/// The key id of a 32-byte Ed25519 public key: the first 8 bytes of its SHA-256.
#[cfg(feature = "digest")]
pub fn key_id(public_key: &[u8; PUBLIC_KEY_LEN]) -> [u8; KEY_ID_LEN] {
    first8(sha2::Digest::finalize(sha2::Digest::chain_update(
        <sha2::Sha256 as sha2::Digest>::new(),
        public_key,
    )))
}

/// Why a signature did not verify.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SignatureError {
    /// The 32 bytes are not a usable Ed25519 public key (not a curve point, or one
    /// of small order).
    #[error("not a usable Ed25519 public key")]
    BadPublicKey,
    /// The block names another key than the one it was checked against.
    #[error("signed by key {block:02x?}, not by the given key {key:02x?}")]
    OtherKey {
        /// The block's key id.
        block: [u8; KEY_ID_LEN],
        /// The given key's id.
        key: [u8; KEY_ID_LEN],
    },
    /// The signature is not the given key's signature of these bytes.
    #[error("the signature does not verify: the blob or its signature was changed")]
    Invalid,
}

/// An Ed25519 public key a verifier trusts, with its key id.
#[cfg(feature = "signature")]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PublicKey {
    key: ed25519_dalek::VerifyingKey,
    id: [u8; KEY_ID_LEN],
}

#[cfg(feature = "signature")]
impl PublicKey {
    /// The key from its 32 bytes (RFC 8032 encoding). Refuses bytes that are no
    /// curve point and keys of small order (anyone can forge for those).
    pub fn from_bytes(bytes: &[u8; PUBLIC_KEY_LEN]) -> Result<Self, SignatureError> {
        let key = ed25519_dalek::VerifyingKey::from_bytes(bytes)
            .map_err(|_| SignatureError::BadPublicKey)?;
        if key.is_weak() {
            return Err(SignatureError::BadPublicKey);
        }
        Ok(Self {
            key,
            id: key_id(bytes),
        })
    }

    /// The key's 32 bytes.
    pub fn to_bytes(&self) -> [u8; PUBLIC_KEY_LEN] {
        self.key.to_bytes()
    }

    /// The key id a block signed by this key carries.
    pub fn key_id(&self) -> [u8; KEY_ID_LEN] {
        self.id
    }
}

/// Checks that `block` is `key`'s signature of `unsigned` (the bytes
/// [`split_signature`] returns). Strict RFC 8032 verification
/// (`verify_strict`: no small-order components, canonical `S`), so one blob has
/// one valid signature per key.
#[cfg(feature = "signature")]
pub fn verify(
    unsigned: &[u8],
    block: &SignatureBlock,
    key: &PublicKey,
) -> Result<(), SignatureError> {
    if block.key_id != key.id {
        return Err(SignatureError::OtherKey {
            block: block.key_id,
            key: key.id,
        });
    }
    let signature = ed25519_dalek::Signature::from_bytes(&block.signature);
    key.key
        .verify_strict(unsigned, &signature)
        .map_err(|_| SignatureError::Invalid)
}
