//! Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999): a frame without zero
//! bytes, so `0x00` can delimit frames. Written here with checked indexing only, so
//! the firmware image carries no panic path for it (the `cobs` crate indexes).

/// Longest encoding of `n` bytes (one code byte per 254 data bytes, plus one).
pub const fn max_encoded_len(n: usize) -> usize {
    n + overhead(n)
}

/// Encodes `src` into `dst` (no delimiter); `None` if `dst` is too small.
pub fn encode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    let from = overhead(src.len());
    dst.get_mut(from..from + src.len())?.copy_from_slice(src);
    encode_in_place(dst, from, src.len())
}

/// Most code bytes an encoding of `len` bytes adds.
pub const fn overhead(len: usize) -> usize {
    len / 254 + 1
}

/// Encodes `buf[from..from + len]` into the front of `buf`, in place (no
/// delimiter); returns the encoded length. `None` if `from` is less than
/// [`overhead`]`(len)` or `buf` is too short: see [`InPlaceEncoder`].
pub fn encode_in_place(buf: &mut [u8], from: usize, len: usize) -> Option<usize> {
    if from < overhead(len) {
        return None;
    }
    let mut e = InPlaceEncoder::new();
    e.encode(buf, from, len, |_| ())?;
    e.finish(buf)
}

/// A COBS encoder that moves bytes from later in a buffer to its front, in parts
/// (so a caller can append bytes, such as a checksum of those already encoded).
///
/// The encoding grows by at most one code byte per 254 input bytes, plus one, so
/// when the input starts at least that far in, no byte is overwritten before it is
/// read. A block of 254 non-zero bytes that ends the input is not followed by an
/// empty block (as in the COBS paper and the `cobs` crate).
#[derive(Debug, Clone, Copy)]
pub struct InPlaceEncoder {
    /// Where the open block's code byte goes.
    code_at: usize,
    /// Where the next data byte goes.
    out: usize,
    /// The open block's code: 1 + its data bytes.
    code: u8,
}

impl Default for InPlaceEncoder {
    fn default() -> Self {
        Self::new()
    }
}

impl InPlaceEncoder {
    /// An encoder at the front of its buffer.
    pub const fn new() -> Self {
        Self {
            code_at: 0,
            out: 1,
            code: 1,
        }
    }

    /// Encodes `buf[from..from + len]`, handing each byte to `each` as it is read;
    /// `None` if the range is outside `buf`.
    #[inline]
    pub fn encode(
        &mut self,
        buf: &mut [u8],
        from: usize,
        len: usize,
        mut each: impl FnMut(u8),
    ) -> Option<()> {
        let end = from.checked_add(len)?;
        if end > buf.len() {
            return None;
        }
        let Self {
            mut code_at,
            mut out,
            mut code,
        } = *self;
        let mut read = from;
        while read < end {
            if code == 0xFF {
                // A full block is closed only now that more bytes follow: its code
                // implies no zero.
                close_block(buf, &mut code_at, &mut out, &mut code)?;
            }
            // The rest of this block's run of non-zero bytes.
            while read < end && code < 0xFF {
                let b = *buf.get(read)?;
                read += 1;
                each(b);
                if b == 0 {
                    // The zero ends the block; its code implies it.
                    close_block(buf, &mut code_at, &mut out, &mut code)?;
                } else {
                    // out ≤ read: code bytes so far ≤ the input's start offset.
                    *buf.get_mut(out)? = b;
                    out += 1;
                    code += 1;
                }
            }
        }
        *self = Self { code_at, out, code };
        Some(())
    }

    /// Writes the last code byte; returns the encoded length.
    pub fn finish(self, buf: &mut [u8]) -> Option<usize> {
        *buf.get_mut(self.code_at)? = self.code;
        Some(self.out)
    }
}

/// Writes the open block's code and opens the next block at `out`.
#[inline(always)]
fn close_block(buf: &mut [u8], code_at: &mut usize, out: &mut usize, code: &mut u8) -> Option<()> {
    *buf.get_mut(*code_at)? = *code;
    *code_at = *out;
    *out += 1;
    *code = 1;
    Some(())
}

/// Decodes `buf` in place (no delimiter); returns the decoded length, or `None` for
/// an invalid encoding (a zero byte, or a code that runs past the end).
pub fn decode_in_place(buf: &mut [u8]) -> Option<usize> {
    let (mut read, mut write) = (0, 0);
    while read < buf.len() {
        let code = *buf.get(read)?;
        if code == 0 {
            return None;
        }
        read += 1;
        for _ in 1..code {
            let b = *buf.get(read)?;
            if b == 0 {
                return None;
            }
            *buf.get_mut(write)? = b;
            write += 1;
            read += 1;
        }
        if code != 0xFF && read < buf.len() {
            *buf.get_mut(write)? = 0;
            write += 1;
        }
    }
    Some(write)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_vectors() {
        // From the COBS paper / Wikipedia's examples.
        let cases: [(&[u8], &[u8]); 5] = [
            (&[0x00], &[0x01, 0x01]),
            (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
            (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
            (&[0x11, 0x22, 0x33, 0x44], &[0x05, 0x11, 0x22, 0x33, 0x44]),
            (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
        ];
        for (raw, enc) in cases {
            let mut out = [0u8; 16];
            let n = encode(raw, &mut out).unwrap();
            assert_eq!(&out[..n], enc);
            let mut buf = [0u8; 16];
            buf[..n].copy_from_slice(enc);
            let m = decode_in_place(&mut buf[..n]).unwrap();
            assert_eq!(&buf[..m], raw);
        }
    }

    #[test]
    fn long_runs_and_bad_input() {
        let raw = [0x42u8; 600];
        let mut out = [0u8; 700];
        let n = encode(&raw, &mut out).unwrap();
        assert!(n <= max_encoded_len(raw.len()) && !out[..n].contains(&0));
        let m = decode_in_place(&mut out[..n]).unwrap();
        assert_eq!(&out[..m], &raw[..]);
        assert_eq!(
            decode_in_place(&mut [0x05, 0x11]),
            None,
            "code past the end"
        );
        assert_eq!(
            decode_in_place(&mut [0x03, 0x00, 0x11]),
            None,
            "zero inside"
        );
        assert_eq!(encode(&raw, &mut [0u8; 10]), None, "too small");
    }
}
