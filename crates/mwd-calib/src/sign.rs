//! Signing a coefficient blob with a calibration shop's Ed25519 key (docs/DESIGN.md
//! "Signed calibrations"). Key files are the tool's concern; the signature itself is
//! part of a calibration run, so a program fitting without the tool signs the same.
//! The certificate of a signed fit is signed with the same key, so a certificate
//! is as trustworthy as its blob.

use crate::certificate::{Certificate, CertificateSignature};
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

/// What a certificate's signature is over: this domain tag, then the canonical
/// JSON of the certificate without its `signature` (serde's compact JSON in the
/// structure's field order, the form records digest it by), so a blob signature
/// can never be passed off as a certificate's.
pub const CERTIFICATE_SIGNATURE_DOMAIN: &[u8] = b"mwd-calib certificate v3\n";

/// The bytes a certificate's signature covers (see
/// [`CERTIFICATE_SIGNATURE_DOMAIN`]).
pub fn certificate_message(c: &Certificate) -> Result<Vec<u8>, serde_json::Error> {
    let unsigned = Certificate {
        signature: None,
        ..c.clone()
    };
    let mut m = CERTIFICATE_SIGNATURE_DOMAIN.to_vec();
    m.extend_from_slice(serde_json::to_string(&unsigned)?.as_bytes());
    Ok(m)
}

/// Signs `c` with `key` (its `signature` replaced).
pub fn sign_certificate(c: &mut Certificate, key: &SigningKey) -> Result<(), SignError> {
    let m = certificate_message(c).map_err(|e| SignError::Key(e.to_string()))?;
    c.signature = Some(CertificateSignature {
        algorithm: "ed25519".into(),
        key_id: hex(&signing_key_id(key)),
        value: hex(&key.sign(&m).to_bytes()),
    });
    Ok(())
}

/// What a certificate's signature says against the trusted keys (raw 32-byte
/// Ed25519 public keys).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CertificateTrust {
    /// No signature.
    Unsigned,
    /// Signed by a key that is not trusted (or none were given): key id, hex.
    UnknownKey(String),
    /// Signed by the trusted key at this index, and the signature verifies.
    Verified(usize),
    /// Names a trusted key (its index) but does not verify: edited after signing.
    Invalid(usize),
    /// The signature block is not one this code writes (why).
    Malformed(String),
}

/// Checks `c`'s signature against `trusted`.
pub fn check_certificate(c: &Certificate, trusted: &[[u8; 32]]) -> CertificateTrust {
    use ed25519_dalek::{Signature, VerifyingKey};
    let Some(s) = &c.signature else {
        return CertificateTrust::Unsigned;
    };
    if s.algorithm != "ed25519" {
        return CertificateTrust::Malformed(format!("algorithm {:?}, not ed25519", s.algorithm));
    }
    let Some(sig) = unhex(&s.value).and_then(|b| <[u8; 64]>::try_from(b).ok()) else {
        return CertificateTrust::Malformed("the value is not 64 bytes of hex".into());
    };
    let Some(i) = trusted
        .iter()
        .position(|k| hex(&signature::key_id(k)) == s.key_id)
    else {
        return CertificateTrust::UnknownKey(s.key_id.clone());
    };
    let (Some(key), Ok(m)) = (
        trusted
            .get(i)
            .and_then(|k| VerifyingKey::from_bytes(k).ok()),
        certificate_message(c),
    ) else {
        return CertificateTrust::Invalid(i);
    };
    match key.verify_strict(&m, &Signature::from_bytes(&sig)) {
        Ok(()) => CertificateTrust::Verified(i),
        Err(_) => CertificateTrust::Invalid(i),
    }
}

fn unhex(s: &str) -> Option<Vec<u8>> {
    if !s.len().is_multiple_of(2) {
        return None;
    }
    (0..s.len())
        .step_by(2)
        .map(|i| s.get(i..i + 2).and_then(|b| u8::from_str_radix(b, 16).ok()))
        .collect()
}
