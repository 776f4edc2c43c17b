//! The probe's trust in calibrations: the shop key it was provisioned
//! with, and the Ed25519 verifier it checks uploads with.
//!
//! The verifier is salty (no_std, no allocation; on Cortex-M4 its field arithmetic
//! is assembly with `UMAAL`): of the three measured on this firmware (docs/DESIGN.md
//! "Signed calibrations"), ed25519-dalek does not fit the 64 KiB flash, and salty
//! adds the least flash (11 KB) and the least stack (2.5 KiB; RAM is the tighter
//! budget), at about 4 M instructions once per upload. The host signs and checks
//! with ed25519-dalek; both are tested against RFC 8032 and the Python fixtures.
//!
//! salty's `verify` is the cofactorless RFC 8032 equation compared on encodings
//! (a non-canonical `R` never matches), but it takes `S` as it comes: this module
//! refuses `S ≥ ℓ` first, as `verify_strict` does, so one blob has one valid
//! signature per key. Small-order keys are refused when the key is provisioned.

use mwd_core::blob::signature::{SignatureBlock, SignatureError, KEY_ID_LEN, PUBLIC_KEY_LEN};

/// ℓ, the order of the Ed25519 base point, little-endian (RFC 8032 §5.1).
const ELL: [u8; 32] = [
    0xed, 0xd3, 0xf5, 0x5c, 0x1a, 0x63, 0x12, 0x58, 0xd6, 0x9c, 0xf7, 0xa2, 0xde, 0xf9, 0xde, 0x14,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x10,
];

/// The public key a keyed probe accepts signatures of, with its key id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrustedKey {
    bytes: [u8; PUBLIC_KEY_LEN],
    id: [u8; KEY_ID_LEN],
}

impl TrustedKey {
    /// The key from its 32 bytes (RFC 8032 encoding): refused when they are no
    /// curve point or a point of small order (for which anyone can forge).
    pub fn from_bytes(bytes: &[u8; PUBLIC_KEY_LEN]) -> Result<Self, SignatureError> {
        let point = salty::CompressedY(*bytes)
            .decompressed()
            .map_err(|_| SignatureError::BadPublicKey)?;
        // [8]A is the neutral element exactly for the points of small order.
        let p2 = &point + &point;
        let p4 = &p2 + &p2;
        let p8 = &p4 + &p4;
        if p8 == salty::EdwardsPoint::neutral_element() {
            return Err(SignatureError::BadPublicKey);
        }
        Ok(Self {
            bytes: *bytes,
            id: mwd_core::blob::signature::key_id(bytes),
        })
    }

    /// A key already checked as [`Self::from_bytes`] checks it (or as the host's
    /// `mwd_core::blob::signature::PublicKey::from_bytes` does), with its id:
    /// firmware whose build script checked its provisioned key, so booting does
    /// no curve arithmetic (its stack, at set-up, was the image's deepest).
    /// Bytes that are no curve point make every verification fail.
    pub const fn from_checked(bytes: [u8; PUBLIC_KEY_LEN], id: [u8; KEY_ID_LEN]) -> Self {
        Self { bytes, id }
    }

    /// The key's 32 bytes.
    pub fn to_bytes(&self) -> [u8; PUBLIC_KEY_LEN] {
        self.bytes
    }

    /// Its key id (the first 8 bytes of SHA-256 of the key).
    pub fn key_id(&self) -> [u8; KEY_ID_LEN] {
        self.id
    }
}

/// `S < ℓ`: the signature's scalar half (bytes 32..64, little-endian) is canonical.
fn canonical_s(signature: &[u8; 64]) -> bool {
    let Some(s) = signature.last_chunk::<32>() else {
        return false;
    };
    // Most significant byte first: the first difference decides.
    for (a, l) in s.iter().rev().zip(ELL.iter().rev()) {
        if a != l {
            return a < l;
        }
    }
    false
}

/// Checks that `block` is `key`'s signature of `unsigned` (the bytes before the
/// block): the block must name the key, `S` must be canonical, then the equation.
/// Not inlined: its 2.5 KiB of stack are used only while it runs, in the frame of
/// the commit, not in the serve loop's.
#[inline(never)]
pub fn verify(
    unsigned: &[u8],
    block: &SignatureBlock,
    key: &TrustedKey,
) -> Result<(), SignatureError> {
    if block.key_id != key.id {
        return Err(SignatureError::OtherKey {
            block: block.key_id,
            key: key.id,
        });
    }
    if !canonical_s(&block.signature) {
        return Err(SignatureError::Invalid);
    }
    let public =
        salty::PublicKey::try_from(&key.bytes).map_err(|_| SignatureError::BadPublicKey)?;
    public
        .verify(unsigned, &salty::Signature::from(&block.signature))
        .map_err(|_| SignatureError::Invalid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn s_is_canonical_below_ell_only() {
        let mut sig = [0u8; 64];
        sig[32..].copy_from_slice(&ELL);
        assert!(!canonical_s(&sig), "S = ℓ");
        sig[32] -= 1;
        assert!(canonical_s(&sig), "S = ℓ − 1");
        sig[32..].copy_from_slice(&ELL);
        sig[63] = 0xFF;
        assert!(!canonical_s(&sig), "S ≫ ℓ");
        assert!(canonical_s(&[0u8; 64]), "S = 0");
    }
}
