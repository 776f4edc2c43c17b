//! Digests as the tools print them: lowercase hex, and the SHA-256 of a file's
//! bytes with its name and length (what a certificate names each file by).

use crate::certificate::FileDigest;
use sha2::{Digest, Sha256};
use std::path::Path;

/// Hex of bytes, lower case.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The SHA-256 of `bytes`, lowercase hex (as `sha256sum` prints it).
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// The digest of a file read as `bytes`, named as the path was given.
pub fn file_digest(path: &Path, bytes: &[u8]) -> FileDigest {
    FileDigest {
        name: path.display().to_string(),
        sha256: sha256_hex(bytes),
        bytes: bytes.len() as u64,
    }
}
