//! The coefficient blob: round trip, every single-bit flip and every truncation
//! refused with the right error, random bytes and sealed
//! payloads refused with the error their layout predicts, valid payloads decoded exactly.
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

/// The error random bytes must get, worked out from the layout alone (not from the
/// decoder): size, magic, version, length, then the CRC, in that order.
fn expected_random_error(b: &[u8]) -> fn(&BlobError) -> bool {
    if b.len() > MAX_BLOB_LEN {
        return |e| matches!(e, BlobError::Oversized { .. });
    }
    if b.len() < HEADER_LEN + CRC_LEN {
        return |e| matches!(e, BlobError::Truncated { .. });
    }
    if b[..4] != *b"MWDC" {
        return |e| matches!(e, BlobError::BadMagic { .. });
    }
    if b[4..6] != [1, 0] {
        return |e| matches!(e, BlobError::UnknownVersion(_));
    }
    let want = HEADER_LEN + usize::from(u16::from_le_bytes([b[6], b[7]])) + CRC_LEN;
    match want.cmp(&b.len()) {
        std::cmp::Ordering::Greater => |e| matches!(e, BlobError::Truncated { .. }),
        std::cmp::Ordering::Less => |e| matches!(e, BlobError::TrailingBytes { .. }),
        // A random CRC matches with probability 2⁻³²; anything behind it is refused.
        std::cmp::Ordering::Equal => |e| {
            matches!(
                e,
                BlobError::BadCrc { .. }
                    | BlobError::Malformed
                    | BlobError::InvalidCoefficient { .. }
            )
        },
    }
}

/// Random bytes, some behind a good magic and version and some with a matching
/// length too, so every early check is reached.
fn random_blob() -> impl Strategy<Value = Vec<u8>> {
    (proptest::collection::vec(any::<u8>(), 0..600), 0u8..4).prop_map(|(mut b, prefix)| {
        if prefix >= 1 && b.len() >= 6 {
            b[..6].copy_from_slice(b"MWDC\x01\x00");
        }
        if prefix >= 2 && b.len() >= HEADER_LEN + CRC_LEN {
            let len = (b.len() - HEADER_LEN - CRC_LEN) as u16;
            b[6..8].copy_from_slice(&len.to_le_bytes());
        }
        b
    })
}

fn axis_strategy() -> impl Strategy<Value = AxisPolynomial<f64>> {
    // |c2|, |c3| ≤ 0.1·c1 keeps the slope ≥ 0.5·c1 over ±full scale: monotonic.
    (
        1e-3f64..1e7,
        1e-3f64..1e6,
        -1.0f64..1.0,
        -0.1f64..0.1,
        -0.1f64..0.1,
    )
        .prop_map(|(full_scale, c1, b, q2, q3)| AxisPolynomial {
            full_scale,
            coefficients: [b * c1, c1, q2 * c1, q3 * c1],
        })
}

fn triad_strategy() -> impl Strategy<Value = TriadModel<f64>> {
    (
        [axis_strategy(), axis_strategy(), axis_strategy()],
        [-0.2f64..0.2, -0.2f64..0.2, -0.2f64..0.2],
        [-10.0f64..10.0, -10.0f64..10.0, -10.0f64..10.0],
    )
        .prop_map(
            |(axes, [w_xy, w_xz, w_yz], [alpha, beta, gamma])| TriadModel {
                axes,
                non_orthogonality: NonOrthogonality { w_xy, w_xz, w_yz },
                misalignment: Misalignment { alpha, beta, gamma },
            },
        )
}

/// A valid calibration: any id up to the capacity (multi-byte UTF-8 too), any
/// fit time, plausible coefficients.
fn calibration_strategy() -> impl Strategy<Value = Calibration> {
    (
        "[A-Z0-9é_-]{0,16}",
        any::<u64>(),
        triad_strategy(),
        triad_strategy(),
    )
        .prop_map(|(id, t, accelerometer, magnetometer)| {
            Calibration::new(
                &id,
                t,
                ProbeModel {
                    accelerometer,
                    magnetometer,
                },
            )
            .unwrap()
        })
}

/// A blob sealed with a valid header and CRC around `payload`.
fn seal(payload: &[u8]) -> Vec<u8> {
    let mut b = b"MWDC\x01\x00".to_vec();
    b.extend_from_slice(&(payload.len() as u16).to_le_bytes());
    b.extend_from_slice(payload);
    b.extend_from_slice(&[0; 4]);
    reseal(b)
}

/// What a sealed payload is made of.
#[derive(Debug, Clone)]
enum Sealed {
    /// A valid calibration's payload, untouched.
    Valid(Calibration),
    /// A valid payload with bytes overwritten: (index, value) pairs.
    Mutated(Calibration, Vec<(usize, u8)>),
    /// Random bytes.
    Random(Vec<u8>),
}

fn sealed_strategy() -> impl Strategy<Value = Sealed> {
    prop_oneof![
        calibration_strategy().prop_map(Sealed::Valid),
        (
            calibration_strategy(),
            proptest::collection::vec((any::<usize>(), any::<u8>()), 1..4)
        )
            .prop_map(|(c, m)| Sealed::Mutated(c, m)),
        proptest::collection::vec(any::<u8>(), 0..400).prop_map(Sealed::Random),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]

    /// Random bytes are refused, each with the error its first bad field predicts,
    /// and the error says something.
    #[test]
    fn random_bytes_are_refused_with_the_predicted_error(bytes in random_blob()) {
        let expected = expected_random_error(&bytes);
        match Calibration::decode(&bytes) {
            Ok(cal) => prop_assert!(false, "random bytes decoded: {cal:?}"),
            Err(e) => {
                prop_assert!(expected(&e), "{} bytes gave {e:?}", bytes.len());
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }

    /// Sealed payloads reach the postcard decoder and the coefficient checks: a
    /// valid calibration's payload decodes to that calibration bit for bit; a
    /// mutated or random one is refused as malformed or invalid, or decodes to a
    /// calibration that re-encodes to the very same bytes.
    #[test]
    fn sealed_payloads_decode_exactly_or_are_refused(case in sealed_strategy()) {
        let (blob, original) = match &case {
            Sealed::Valid(cal) => (cal.to_bytes().unwrap().to_vec(), Some(cal)),
            Sealed::Mutated(cal, edits) => {
                let mut b = cal.to_bytes().unwrap().to_vec();
                let payload_len = b.len() - HEADER_LEN - CRC_LEN;
                for &(i, v) in edits {
                    b[HEADER_LEN + i % payload_len] = v;
                }
                (reseal(b), None)
            }
            Sealed::Random(payload) => (seal(payload), None),
        };
        match (Calibration::decode(&blob), original) {
            (Ok(back), Some(cal)) => {
                prop_assert_eq!(&back, cal);
                let bits = |c: &Calibration| {
                    let m = &c.model;
                    [&m.accelerometer, &m.magnetometer]
                        .iter()
                        .flat_map(|t| t.axes.iter().flat_map(|a| a.coefficients))
                        .map(f64::to_bits)
                        .collect::<Vec<_>>()
                };
                prop_assert_eq!(bits(&back), bits(cal));
            }
            (Err(e), Some(_)) => prop_assert!(false, "a valid blob was refused: {e:?}"),
            (Ok(back), None) => {
                prop_assert!(back.model.accelerometer.invalid_field().is_none());
                prop_assert!(back.model.magnetometer.invalid_field().is_none());
                let again = back.to_bytes().unwrap();
                prop_assert_eq!(again.as_slice(), blob.as_slice(), "{:?}", back);
            }
            (Err(e), None) => {
                prop_assert!(
                    matches!(e, BlobError::Malformed | BlobError::InvalidCoefficient { .. }),
                    "{e:?}"
                );
                prop_assert!(!e.to_string().is_empty());
            }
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

/// Found by `sealed_payloads_decode_exactly_or_are_refused`: postcard reads an
/// overlong varint (fit time 0 as `80 80 … 00`), so a resealed blob with one decoded
/// to the same calibration as the canonical blob. It is refused as malformed.
#[test]
fn a_non_canonical_payload_is_refused() {
    let mut cal = sample();
    cal.fit_time = 0;
    let bytes = cal.to_bytes().unwrap().to_vec();
    let at = HEADER_LEN + 1 + cal.probe_id.len(); // the fit time's one byte, 0x00
    assert_eq!(bytes[at], 0);
    let mut b = bytes[..at].to_vec();
    b.extend_from_slice(&[0x80, 0x00]);
    b.extend_from_slice(&bytes[at + 1..]);
    let len = u16::from_le_bytes([b[6], b[7]]) + 1;
    b[6..8].copy_from_slice(&len.to_le_bytes());
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
}
