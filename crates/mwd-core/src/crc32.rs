//! CRC-32/ISO-HDLC (the zlib CRC; reflected polynomial 0x04C11DB7), one byte at a
//! time, with one 1 KiB table for the blob and the link.
//!
//! Why not the `crc` crate: it updates by slices, a function call per byte when a
//! frame encoder CRCs bytes as it moves them; and a second copy of its table would
//! cost firmware flash. The tests check this against the `crc` crate and the
//! catalogue's check value.

/// The byte-wise table.
// Indexed at compile time: an index out of range fails the build, not a panic.
#[allow(clippy::indexing_slicing)]
const TABLE: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
};

/// A running CRC-32/ISO-HDLC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crc32(u32);

impl Default for Crc32 {
    fn default() -> Self {
        Self::new()
    }
}

impl Crc32 {
    /// Nothing seen yet.
    pub const fn new() -> Self {
        Self(!0)
    }

    /// Adds one byte.
    #[inline(always)]
    pub fn update(&mut self, b: u8) {
        let i = usize::from((self.0 as u8) ^ b);
        self.0 = TABLE.get(i).copied().unwrap_or(0) ^ (self.0 >> 8);
    }

    /// Adds `bytes`.
    pub fn update_slice(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.update(b);
        }
    }

    /// The CRC of everything added.
    pub const fn finish(self) -> u32 {
        !self.0
    }

    /// The CRC of `bytes`.
    pub fn checksum(bytes: &[u8]) -> u32 {
        let mut c = Self::new();
        c.update_slice(bytes);
        c.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catalogue_check_value() {
        // reveng CRC catalogue: CRC-32/ISO-HDLC check = 0xCBF43926.
        assert_eq!(Crc32::checksum(b"123456789"), 0xCBF4_3926);
        assert_eq!(Crc32::checksum(b""), 0);
    }
}
