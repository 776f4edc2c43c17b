//! Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999): a frame without zero
//! bytes, so `0x00` can delimit frames. Written here with checked indexing only, so
//! the firmware image carries no panic path for it (the `cobs` crate indexes).

/// Longest encoding of `n` bytes (one code byte per 254 data bytes, plus one).
pub const fn max_encoded_len(n: usize) -> usize {
    n + n / 254 + 1
}

/// Encodes `src` into `dst` (no delimiter); `None` if `dst` is too small.
pub fn encode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    let from = overhead(src.len());
    dst.get_mut(from..from + src.len())?.copy_from_slice(src);
    encode_in_place(dst, from, src.len())
}

/// Most code bytes an encoding of `len` bytes adds.
const fn overhead(len: usize) -> usize {
    len / 254 + 1
}

/// Encodes `buf[from..from + len]` into the front of `buf`, in place (no
/// delimiter); returns the encoded length. The encoding is longer than its input by
/// at most `len / 254 + 1` bytes, so with `from` at least that no byte is
/// overwritten before it is read. `None` if `from` is smaller or `buf` too short.
///
/// A block of 254 non-zero bytes that ends the input is not followed by an empty
/// block (as in the COBS paper and the `cobs` crate).
pub fn encode_in_place(buf: &mut [u8], from: usize, len: usize) -> Option<usize> {
    let end = from.checked_add(len)?;
    if from < overhead(len) || end > buf.len() {
        return None;
    }
    let mut code_at = 0;
    let mut out = 1;
    let mut code: u8 = 1;
    for read in from..end {
        let b = *buf.get(read)?;
        // A full block is closed only when more bytes follow: its code (0xFF) implies
        // no zero. A zero closes the current block, whose code implies it.
        if code == 0xFF {
            *buf.get_mut(code_at)? = code;
            code_at = out;
            out += 1;
            code = 1;
        }
        if b == 0 {
            *buf.get_mut(code_at)? = code;
            code_at = out;
            out += 1;
            code = 1;
        } else {
            // out ≤ read, as code bytes so far ≤ from.
            *buf.get_mut(out)? = b;
            out += 1;
            code += 1;
        }
    }
    *buf.get_mut(code_at)? = code;
    Some(out)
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
