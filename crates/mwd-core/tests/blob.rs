//! The coefficient blob: round trip, every single-bit flip and every truncation
//! refused with the right error, random bytes never panic.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::blob::{crc32, BlobError, Calibration, Sensor, CRC_LEN, HEADER_LEN, MAX_BLOB_LEN};
use mwd_core::{
    AxisPolynomial, Misalignment, ModelField, NonOrthogonality, ProbeModel, TriadModel,
};
use proptest::prelude::*;

fn sample() -> Calibration {
    let axis = |b: f64, s: f64| AxisPolynomial {
        full_scale: 8_388_608.0,
        coefficients: [b, s, 0.001 * s, -0.002 * s],
    };
    let acc = TriadModel {
        axes: [axis(0.01, 2.0), axis(-0.02, 2.01), axis(0.005, 1.99)],
        non_orthogonality: NonOrthogonality {
            w_xy: 1e-3,
            w_xz: -2e-3,
            w_yz: 5e-4,
        },
        misalignment: Misalignment {
            alpha: 0.1,
            beta: -0.2,
            gamma: 0.3,
        },
    };
    let mag = TriadModel {
        axes: [
            axis(120.0, 100_000.0),
            axis(-80.0, 99_000.0),
            axis(40.0, 101_000.0),
        ],
        non_orthogonality: NonOrthogonality {
            w_xy: -1e-3,
            w_xz: 3e-3,
            w_yz: -4e-4,
        },
        misalignment: Misalignment {
            alpha: -0.4,
            beta: 0.25,
            gamma: -0.15,
        },
    };
    Calibration::new(
        "MWD-0042",
        1_765_584_000,
        ProbeModel {
            accelerometer: acc,
            magnetometer: mag,
        },
    )
    .unwrap()
}

#[test]
fn crc_is_the_standard_crc32() {
    // The catalogue check value of CRC-32/ISO-HDLC (zlib.crc32(b"123456789")).
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

#[test]
fn round_trip() {
    let cal = sample();
    let bytes = cal.to_bytes().unwrap();
    assert_eq!(&bytes[..4], b"MWDC");
    assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), 1);
    assert!(bytes.len() <= MAX_BLOB_LEN);
    let back = Calibration::decode(&bytes).unwrap();
    assert_eq!(back, cal);
    // Bit-exact coefficients (f64 stored as f64).
    assert_eq!(
        back.model.magnetometer.axes[1].coefficients,
        cal.model.magnetometer.axes[1].coefficients
    );
}

/// The error a single-bit flip at `byte` must produce.
fn expected_flip_error(bytes: &[u8], byte: usize, flipped: &[u8]) -> fn(&BlobError) -> bool {
    let len_field = u16::from_le_bytes([bytes[6], bytes[7]]);
    let new_len = u16::from_le_bytes([flipped[6], flipped[7]]);
    match byte {
        0..=3 => |e| matches!(e, BlobError::BadMagic { .. }),
        4..=5 => |e| matches!(e, BlobError::UnknownVersion(_)),
        6..=7 if new_len > len_field => |e| matches!(e, BlobError::Truncated { .. }),
        6..=7 => |e| matches!(e, BlobError::TrailingBytes { .. }),
        _ => |e| matches!(e, BlobError::BadCrc { .. }),
    }
}

#[test]
fn every_single_bit_flip_is_refused_with_the_right_error() {
    let bytes = sample().to_bytes().unwrap();
    let mut count = 0;
    for byte in 0..bytes.len() {
        for bit in 0..8 {
            let mut b = bytes.clone();
            b[byte] ^= 1 << bit;
            let err = Calibration::decode(&b).expect_err("a flipped blob must be refused");
            assert!(
                expected_flip_error(&bytes, byte, &b)(&err),
                "flip of byte {byte} bit {bit} gave {err:?}"
            );
            count += 1;
        }
    }
    assert_eq!(count, bytes.len() * 8);
}

#[test]
fn every_truncation_is_refused_as_truncated() {
    let bytes = sample().to_bytes().unwrap();
    for n in 0..bytes.len() {
        match Calibration::decode(&bytes[..n]) {
            Err(BlobError::Truncated { found, needed }) => {
                assert_eq!(found, n);
                assert!(needed > n);
            }
            other => panic!("prefix of {n} bytes gave {other:?}"),
        }
    }
}

#[test]
fn extra_and_oversized_input_is_refused() {
    let mut bytes = sample().to_bytes().unwrap().to_vec();
    bytes.push(0);
    assert!(matches!(
        Calibration::decode(&bytes),
        Err(BlobError::TrailingBytes { .. })
    ));
    let big = vec![0u8; MAX_BLOB_LEN + 1];
    assert_eq!(
        Calibration::decode(&big),
        Err(BlobError::Oversized {
            found: MAX_BLOB_LEN + 1,
            max: MAX_BLOB_LEN
        })
    );
}

/// Re-seals a tampered payload with a valid CRC, to reach the checks behind it.
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    let n = bytes.len() - CRC_LEN;
    let crc = crc32(&bytes[..n]).to_le_bytes();
    bytes[n..].copy_from_slice(&crc);
    bytes
}

#[test]
fn a_valid_crc_over_bad_contents_is_still_refused() {
    let cal = sample();
    let bytes = cal.to_bytes().unwrap().to_vec();
    // The last 8 payload bytes are the magnetometer's gamma (an f64): make it NaN.
    let mut b = bytes.clone();
    let end = b.len() - CRC_LEN;
    b[end - 8..end].copy_from_slice(&f64::NAN.to_le_bytes());
    assert_eq!(
        Calibration::decode(&reseal(b)),
        Err(BlobError::InvalidCoefficient {
            sensor: Sensor::Magnetometer,
            field: ModelField::Misalignment("gamma")
        })
    );
    // A probe-id length prefix past its capacity does not decode.
    let mut b = bytes.clone();
    b[HEADER_LEN] = 200;
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
    // Writing a model that could never be loaded is refused up front.
    let mut bad = cal.clone();
    bad.model.accelerometer.axes[0].full_scale = -1.0;
    assert!(matches!(
        bad.to_bytes(),
        Err(BlobError::InvalidCoefficient {
            sensor: Sensor::Accelerometer,
            ..
        })
    ));
    assert_eq!(
        Calibration::new(&"x".repeat(33), 0, cal.model).unwrap_err(),
        BlobError::ProbeIdTooLong
    );
    let mut small = [0u8; 40];
    assert_eq!(cal.encode(&mut small), Err(BlobError::BufferTooSmall));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = Calibration::decode(&bytes);
    }

    /// Random payloads behind a valid header and CRC reach the postcard decoder and
    /// the coefficient checks: they must be refused or decode to a valid model.
    #[test]
    fn random_sealed_payloads_never_panic(payload in proptest::collection::vec(any::<u8>(), 0..400)) {
        let mut b = b"MWDC\x01\x00".to_vec();
        b.extend_from_slice(&(payload.len() as u16).to_le_bytes());
        b.extend_from_slice(&payload);
        b.extend_from_slice(&[0; 4]);
        if let Ok(cal) = Calibration::decode(&reseal(b)) {
            prop_assert!(cal.model.accelerometer.invalid_field().is_none());
            prop_assert!(cal.model.magnetometer.invalid_field().is_none());
        }
    }
}

proptest! {
    /// The core's byte-wise CRC-32 against the `crc` crate, whole and in pieces.
    #[test]
    fn crc32_matches_the_crc_crate(
        data in proptest::collection::vec(any::<u8>(), 0..2000),
        cut in 0usize..2000,
    ) {
        let reference = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&data);
        prop_assert_eq!(mwd_core::crc32::Crc32::checksum(&data), reference);
        let (a, b) = data.split_at(cut.min(data.len()));
        let mut c = mwd_core::crc32::Crc32::new();
        c.update_slice(a);
        for &x in b {
            c.update(x);
        }
        prop_assert_eq!(c.finish(), reference);
    }
}
