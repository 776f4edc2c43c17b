//! Signed calibrations on the host: key files, signing a blob, and
//! checking a blob's signature against trusted public keys.
//!
//! Key files are the standard PEM forms, so OpenSSL and Python's `cryptography`
//! read and write the same files: a private key is PKCS#8 (`-----BEGIN PRIVATE
//! KEY-----`, unencrypted, RFC 8410), a public key SubjectPublicKeyInfo
//! (`-----BEGIN PUBLIC KEY-----`). A private key file is created with mode 0600
//! and never overwritten.

use crate::input::{read_bounded, InputError, Location};
use anyhow::{anyhow, bail, Context, Result};
use ed25519_dalek::pkcs8::spki::der::pem::LineEnding;
use ed25519_dalek::pkcs8::{DecodePrivateKey, DecodePublicKey, EncodePrivateKey, EncodePublicKey};
use ed25519_dalek::{SigningKey, VerifyingKey};
use mwd_core::blob::signature::{self, calibration_digest, verify, PublicKey, SignatureError};
use mwd_core::blob::split_signature;
use std::io::Write;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

/// Largest key file read, bytes (a PEM key is ~120).
pub const MAX_KEY_FILE: u64 = 4096;

use mwd_calib::digest::hex;

fn pem_text(path: &Path) -> Result<String, InputError> {
    let bytes = read_bounded(path, MAX_KEY_FILE)?;
    String::from_utf8(bytes)
        .map_err(|_| InputError::new(Location::file(path), "not a PEM key file (not UTF-8 text)"))
}

/// Reads a PKCS#8 PEM Ed25519 private key.
pub fn read_signing_key(path: &Path) -> Result<SigningKey, InputError> {
    let text = pem_text(path)?;
    if text.contains("BEGIN PUBLIC KEY") {
        return Err(InputError::new(
            Location::file(path),
            "is a public key; signing needs the private key (PKCS#8 PEM, BEGIN PRIVATE KEY)",
        ));
    }
    if text.contains("BEGIN ENCRYPTED PRIVATE KEY") {
        return Err(InputError::new(
            Location::file(path),
            "an encrypted PKCS#8 key; mwd-calib reads an unencrypted one (BEGIN PRIVATE KEY): \
             decrypt it to a file of mode 0600 (`openssl pkey -in KEY -out PLAIN`)",
        ));
    }
    let key = SigningKey::from_pkcs8_pem(&text).map_err(|e| {
        let why = match private_key_oid(&text) {
            Some(oid) if oid != ED25519_OID => not_ed25519(&oid),
            _ => e.to_string(),
        };
        InputError::new(
            Location::file(path),
            format!("not an Ed25519 private key (PKCS#8 PEM, BEGIN PRIVATE KEY): {why}"),
        )
    })?;
    // The key signs what probes trust: others must not read it.
    if let Ok(m) = std::fs::metadata(path) {
        let mode = m.permissions().mode() & 0o777;
        if mode & 0o077 != 0 {
            eprintln!(
                "mwd-calib: warning: {}: the private key's mode is {mode:04o}, readable by others; \
                 `chmod 600` it",
                path.display()
            );
        }
    }
    Ok(key)
}

/// Ed25519's algorithm OID (RFC 8410).
const ED25519_OID: &str = "1.3.101.112";

/// Why a key of algorithm `oid` is not used, naming the algorithm found (the
/// PKCS#8 decoder names only the one it expected).
fn not_ed25519(oid: &str) -> String {
    let name = match oid {
        "1.2.840.10045.2.1" => "an elliptic-curve (ECDSA, e.g. P-256) key",
        "1.2.840.113549.1.1.1" => "an RSA key",
        "1.3.101.113" => "an Ed448 key",
        "1.3.101.110" | "1.3.101.111" => "an X25519/X448 key",
        _ => "another algorithm's key",
    };
    format!(
        "{name} (algorithm OID {oid}); calibrations are signed with Ed25519 (OID {ED25519_OID})"
    )
}

/// The algorithm OID of a PKCS#8 PEM private key, when it decodes that far.
fn private_key_oid(text: &str) -> Option<String> {
    use ed25519_dalek::pkcs8::{PrivateKeyInfo, SecretDocument};
    let (_, doc) = SecretDocument::from_pem(text).ok()?;
    let info = PrivateKeyInfo::try_from(doc.as_bytes()).ok()?;
    Some(info.algorithm.oid.to_string())
}

/// The algorithm OID of an SPKI PEM public key, when it decodes that far.
fn public_key_oid(text: &str) -> Option<String> {
    use ed25519_dalek::pkcs8::spki::SubjectPublicKeyInfoRef;
    use ed25519_dalek::pkcs8::Document;
    let (_, doc) = Document::from_pem(text).ok()?;
    let info = SubjectPublicKeyInfoRef::try_from(doc.as_bytes()).ok()?;
    Some(info.algorithm.oid.to_string())
}

/// A trusted public key and the file it came from.
#[derive(Debug, Clone)]
pub struct TrustedKey {
    /// The key.
    pub key: PublicKey,
    /// Its file.
    pub path: PathBuf,
}

/// Reads a SubjectPublicKeyInfo PEM Ed25519 public key.
pub fn read_public_key(path: &Path) -> Result<TrustedKey, InputError> {
    let text = pem_text(path)?;
    let at = |m: String| InputError::new(Location::file(path), m);
    if text.contains("BEGIN PRIVATE KEY") {
        return Err(at(
            "is a private key; give the public key (BEGIN PUBLIC KEY, `key generate --public`)"
                .into(),
        ));
    }
    let vk = VerifyingKey::from_public_key_pem(&text).map_err(|e| {
        let why = match public_key_oid(&text) {
            Some(oid) if oid != ED25519_OID => not_ed25519(&oid),
            _ => e.to_string(),
        };
        at(format!(
            "not an Ed25519 public key (SubjectPublicKeyInfo PEM, BEGIN PUBLIC KEY): {why}"
        ))
    })?;
    let key = PublicKey::from_bytes(&vk.to_bytes()).map_err(|e| at(e.to_string()))?;
    Ok(TrustedKey {
        key,
        path: path.to_path_buf(),
    })
}

/// Reads every trusted key file.
pub fn read_public_keys(paths: &[PathBuf]) -> Result<Vec<TrustedKey>, InputError> {
    paths.iter().map(|p| read_public_key(p)).collect()
}

/// What a blob's signature says, checked against the trusted keys.
#[derive(Debug, Clone, PartialEq)]
pub enum Trust {
    /// No signature block.
    Unsigned,
    /// Signed by a key that is not among the trusted ones (or none were given).
    UnknownKey {
        /// The block's key id.
        key_id: [u8; signature::KEY_ID_LEN],
    },
    /// Signed by a trusted key, and the signature verifies.
    Verified {
        /// The key id.
        key_id: [u8; signature::KEY_ID_LEN],
        /// The trusted key's file.
        key_file: PathBuf,
    },
    /// Names a trusted key but does not verify: the blob or its block was changed.
    Invalid {
        /// The key id.
        key_id: [u8; signature::KEY_ID_LEN],
        /// The trusted key's file.
        key_file: PathBuf,
    },
}

/// Facts about a blob's signature and identity.
#[derive(Debug, Clone, PartialEq)]
pub struct SignatureReport {
    /// The calibration digest, hex (DESIGN.md "Signed calibrations").
    pub digest: String,
    /// The signature's standing.
    pub trust: Trust,
}

/// Checks `blob`'s signature against `trusted` and computes its digest.
pub fn check(blob: &[u8], trusted: &[TrustedKey]) -> Result<SignatureReport> {
    let (unsigned, block) = split_signature(blob)?;
    let digest = hex(&calibration_digest(unsigned));
    let trust = match block {
        None => Trust::Unsigned,
        Some(b) => match trusted.iter().find(|k| k.key.key_id() == b.key_id) {
            None => Trust::UnknownKey { key_id: b.key_id },
            Some(k) => match verify(unsigned, &b, &k.key) {
                Ok(()) => Trust::Verified {
                    key_id: b.key_id,
                    key_file: k.path.clone(),
                },
                Err(SignatureError::Invalid) => Trust::Invalid {
                    key_id: b.key_id,
                    key_file: k.path.clone(),
                },
                Err(e) => return Err(e.into()),
            },
        },
    };
    Ok(SignatureReport { digest, trust })
}

/// A new signing key from the operating system's random generator.
pub fn generate() -> Result<SigningKey> {
    let mut seed = [0u8; 32];
    getrandom::fill(&mut seed).map_err(|e| anyhow!("no random bytes from the system: {e}"))?;
    Ok(SigningKey::from_bytes(&seed))
}

/// The PKCS#8 PEM of a private key: version 1 (RFC 8410's form, the private key
/// alone), which OpenSSL and Python's `cryptography` read; ed25519-dalek's own
/// encoding is version 2 with the public key, which `cryptography` refuses.
pub fn private_pem(key: &SigningKey) -> Result<String> {
    let bytes = ed25519_dalek::pkcs8::KeypairBytes {
        secret_key: key.to_bytes(),
        public_key: None,
    };
    Ok(bytes
        .to_pkcs8_pem(LineEnding::LF)
        .map_err(|e| anyhow!("cannot encode the private key: {e}"))?
        .to_string())
}

/// The SubjectPublicKeyInfo PEM of a key's public half.
pub fn public_pem(key: &SigningKey) -> Result<String> {
    key.verifying_key()
        .to_public_key_pem(LineEnding::LF)
        .map_err(|e| anyhow!("cannot encode the public key: {e}"))
}

/// Writes `bytes` to a new file `path` with mode `mode`, atomically (a temporary
/// file beside it, then a link that fails if the name exists): an existing file is
/// never replaced, and nothing is left half-written.
pub fn write_new(path: &Path, bytes: &[u8], mode: u32) -> Result<()> {
    if std::fs::symlink_metadata(path).is_ok() {
        bail!(
            "{}: exists; a key file is never overwritten (remove it first, or choose another name)",
            path.display()
        );
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!(
            "{}: the directory {} does not exist",
            path.display(),
            dir.display()
        );
    }
    let mut tmp = tempfile::Builder::new()
        .prefix(".mwd-calib-key.")
        .suffix(".tmp")
        .permissions(std::fs::Permissions::from_mode(mode))
        .tempfile_in(dir)
        .with_context(|| {
            format!(
                "{}: cannot create a file in {}",
                path.display(),
                dir.display()
            )
        })?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.as_file().sync_all())
        .with_context(|| format!("{}: cannot write", path.display()))?;
    tmp.persist_noclobber(path)
        .map_err(|e| anyhow!("{}: cannot create it: {}", path.display(), e.error))?;
    Ok(())
}
