//! The ADS131M0x's CRC-16s, written bitwise from the datasheet's definition,
//! independent of the `crc` crate the driver uses: the tests' oracle.

/// CRC-16 with polynomial `poly`, init 0xFFFF, MSB first, no final XOR.
pub fn crc16(bytes: &[u8], poly: u16) -> u16 {
    let mut crc = 0xFFFFu16;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ poly
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// CRC-16-CCITT (0x1021), the device's default.
pub fn crc_ccitt(bytes: &[u8]) -> u16 {
    crc16(bytes, 0x1021)
}

/// CRC-16-ANSI (0x8005), what MODE.CRC_TYPE = 1 selects.
#[allow(dead_code)] // used by the simulated ADC only
pub fn crc_ansi(bytes: &[u8]) -> u16 {
    crc16(bytes, 0x8005)
}
