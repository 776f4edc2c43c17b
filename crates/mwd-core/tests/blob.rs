//! The coefficient blob: round trip, every single-bit flip and every truncation
//! refused with the right error, random bytes and sealed
//! payloads refused with the error their layout predicts, valid payloads decoded exactly.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::blob::{
    crc32, v2, BlobError, Calibration, CalibrationModel, Sensor, CRC_LEN, HEADER_LEN, MAX_BLOB_LEN,
};
use mwd_core::{
    AxisPolynomial, Misalignment, ModelField, NonOrthogonality, ProbeModel, TemperatureRange,
    ThermalProbeModel, ThermalTriadModel, TriadModel,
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
    assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), 2);
    assert!(bytes.len() <= MAX_BLOB_LEN);
    let back = Calibration::decode(&bytes).unwrap();
    assert_eq!(back, cal);
    // Bit-exact coefficients (f64 stored as f64).
    assert_eq!(bits(&back), bits(&cal));
}

/// Every stored number of a calibration, as bits.
fn bits(c: &Calibration) -> Vec<u64> {
    c.model
        .triads()
        .iter()
        .flat_map(|(_, t)| {
            let fs: Vec<f64> = t.axes.iter().map(|a| a.full_scale).collect();
            fs.into_iter()
                .chain(v2::params(t).into_iter().flatten())
                .collect::<Vec<_>>()
        })
        .map(f64::to_bits)
        .collect()
}

fn constant(c: &Calibration) -> &ProbeModel<f64> {
    c.model.constant().unwrap()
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
    // The payload ends with the magnetometer's gamma (an f64) and six degree
    // bytes: make gamma NaN.
    let mut b = bytes.clone();
    let end = b.len() - CRC_LEN - 6;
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
    let mut m = *constant(&cal);
    m.accelerometer.axes[0].full_scale = -1.0;
    bad.model = CalibrationModel::Constant(m);
    assert!(matches!(
        bad.to_bytes(),
        Err(BlobError::InvalidCoefficient {
            sensor: Sensor::Accelerometer,
            ..
        })
    ));
    assert_eq!(
        Calibration::new(&"x".repeat(33), 0, *constant(&cal)).unwrap_err(),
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
    if b[4..6] != [1, 0] && b[4..6] != [2, 0] {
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
                    | BlobError::InvalidAtTemperature { .. }
                    | BlobError::MissingTriad(_)
                    | BlobError::ImplausibleRange
                    | BlobError::ImplausibleFitTime(_)
            )
        },
    }
}

/// Random bytes, some behind a good magic and version and some with a matching
/// length too, so every early check is reached.
fn random_blob() -> impl Strategy<Value = Vec<u8>> {
    (
        proptest::collection::vec(any::<u8>(), 0..1100),
        0u8..4,
        any::<bool>(),
    )
        .prop_map(|(mut b, prefix, v1)| {
            if prefix >= 1 && b.len() >= 6 {
                b[..6].copy_from_slice(if v1 { b"MWDC\x01\x00" } else { b"MWDC\x02\x00" });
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

/// A drifting triad: `t` at mid-range, each parameter drifting by a small fraction
/// of its size (or of the angle/non-orthogonality bound) in τ, τ², τ³, with some
/// groups held constant.
fn thermal_triad_strategy() -> impl Strategy<Value = ThermalTriadModel<f64>> {
    (
        triad_strategy(),
        proptest::collection::vec(-1.0f64..1.0, 54),
        [
            0usize..4,
            0usize..4,
            0usize..4,
            0usize..4,
            0usize..4,
            0usize..4,
        ],
    )
        .prop_map(|(t, r, degrees)| {
            let base = ThermalTriadModel::constant(&t);
            let mut p = v2::params(&base);
            // Room for the drift inside the plausibility bounds at both ends.
            for q in &mut p[12..15] {
                q[0] = q[0].clamp(-0.195, 0.195);
            }
            for q in &mut p[15..18] {
                q[0] = q[0].clamp(-9.8, 9.8);
            }
            for (g, (_, members)) in v2::GROUPS.iter().enumerate() {
                for (j, &i) in members.iter().enumerate() {
                    let size = match i {
                        12..=14 => 1e-3,
                        15..=17 => 0.05,
                        _ => 1e-3 * p[i][0].abs().max(p[(i / 4) * 4 + 1][0]),
                    };
                    for k in 1..=degrees[g] {
                        // Rounded to f32, as the blob stores drift terms.
                        p[i][k] = f64::from((size * r[(g * 3 + j) * 3 + k - 1]) as f32);
                    }
                }
            }
            v2::from_params(base.axes.map(|a| a.full_scale), p)
        })
}

/// A valid calibration: any id up to the capacity (multi-byte UTF-8 too), any
/// fit time, plausible coefficients; single-temperature or a temperature model.
fn calibration_strategy() -> impl Strategy<Value = Calibration> {
    (
        "[A-Z0-9é_-]{0,16}",
        0..=mwd_core::blob::MAX_FIT_TIME,
        thermal_triad_strategy(),
        thermal_triad_strategy(),
        proptest::option::of((-50.0f64..100.0, 1.0f64..200.0)),
        0..3u8,
    )
        .prop_map(
            |(id, t, accelerometer, magnetometer, range, set)| match (range, set) {
                // One triad: an accelerometer-only probe (1) or a magnetometer alone (2).
                (Some((lo, span)), 1 | 2) => {
                    let (sensor, m) = one_of(set, accelerometer, magnetometer);
                    let r = TemperatureRange::new(lo, lo + span).unwrap();
                    Calibration::thermal_triad(&id, t, sensor, r, &m).unwrap()
                }
                (None, 1 | 2) => {
                    let (sensor, m) = one_of(set, accelerometer, magnetometer);
                    Calibration::triad(&id, t, sensor, m.at_tau(0.0)).unwrap()
                }
                (Some((lo, span)), _) => Calibration::thermal(
                    &id,
                    t,
                    &ThermalProbeModel {
                        range: TemperatureRange::new(lo, lo + span).unwrap(),
                        accelerometer,
                        magnetometer,
                    },
                )
                .unwrap(),
                (None, _) => Calibration::new(
                    &id,
                    t,
                    ProbeModel {
                        accelerometer: accelerometer.at_tau(0.0),
                        magnetometer: magnetometer.at_tau(0.0),
                    },
                )
                .unwrap(),
            },
        )
}

/// The triad a one-triad strategy case keeps.
fn one_of(
    set: u8,
    accelerometer: ThermalTriadModel<f64>,
    magnetometer: ThermalTriadModel<f64>,
) -> (Sensor, ThermalTriadModel<f64>) {
    if set == 1 {
        (Sensor::Accelerometer, accelerometer)
    } else {
        (Sensor::Magnetometer, magnetometer)
    }
}

/// A blob sealed with a valid header and CRC around `payload`.
fn seal(payload: &[u8]) -> Vec<u8> {
    let mut b = b"MWDC\x02\x00".to_vec();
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
        proptest::collection::vec(any::<u8>(), 0..900).prop_map(Sealed::Random),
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
                prop_assert_eq!(bits(&back), bits(cal));
            }
            (Err(e), Some(_)) => prop_assert!(false, "a valid blob was refused: {e:?}"),
            (Ok(back), None) => {
                for (_, t) in back.model.triads().iter() {
                    prop_assert!(t.invalid_field().is_none());
                }
                let again = back.to_bytes().unwrap();
                prop_assert_eq!(again.as_slice(), blob.as_slice(), "{:?}", back);
            }
            (Err(e), None) => {
                prop_assert!(
                    matches!(
                        e,
                        BlobError::Malformed
                            | BlobError::InvalidCoefficient { .. }
                            | BlobError::InvalidAtTemperature { .. }
                            | BlobError::MissingTriad(_)
                            | BlobError::ImplausibleRange
                            | BlobError::ImplausibleFitTime(_)
                    ),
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

fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures")
            .join(name),
    )
    .unwrap()
}

fn json_fixture(name: &str) -> serde_json::Value {
    serde_json::from_slice(&fixture(name)).unwrap()
}

/// A JSON number or `[a0, a1, a2, a3]` drift, as four terms.
fn terms(v: &serde_json::Value) -> [f64; 4] {
    match v.as_array() {
        Some(a) => [0, 1, 2, 3].map(|i| a[i].as_f64().unwrap()),
        None => [v.as_f64().unwrap(), 0.0, 0.0, 0.0],
    }
}

/// A triad's stored numbers as the JSON document has them: full scales, then the
/// 18 parameters' drifts in payload order.
fn json_triad(t: &serde_json::Value) -> Vec<f64> {
    let axes = t["axes"].as_array().unwrap();
    let mut out: Vec<f64> = axes
        .iter()
        .map(|a| a["full_scale"].as_f64().unwrap())
        .collect();
    for a in axes {
        for c in a["coefficients"].as_array().unwrap() {
            out.extend(terms(c));
        }
    }
    for k in ["w_xy", "w_xz", "w_yz"] {
        out.extend(terms(&t["non_orthogonality"][k]));
    }
    for k in ["alpha_deg", "beta_deg", "gamma_deg"] {
        out.extend(terms(&t["misalignment"][k]));
    }
    out
}

/// The blobs `fixtures/encode_blob.py` wrote from the JSON documents (Python's
/// struct and zlib, from DESIGN.md's layout) decode to exactly the documents'
/// numbers: version 1, version 2 single-temperature, and a temperature model.
#[test]
fn python_encoded_blobs_decode_to_their_documents() {
    for (blob, json, thermal) in [
        ("probe-v1.cal", "probe-model.json", false),
        ("probe-python.cal", "probe-model.json", false),
        ("probe-thermal-python.cal", "probe-thermal-model.json", true),
    ] {
        let cal = Calibration::decode(&fixture(blob)).unwrap();
        let doc = json_fixture(json);
        assert_eq!(cal.probe_id.as_str(), doc["probe_id"].as_str().unwrap());
        let expected: Vec<u64> = ["accelerometer", "magnetometer"]
            .iter()
            .flat_map(|t| json_triad(&doc[t]))
            .map(f64::to_bits)
            .collect();
        assert_eq!(bits(&cal), expected, "{blob}");
        assert_eq!(cal.model.range().is_some(), thermal, "{blob}");
        if let Some(r) = cal.model.range() {
            let d = &doc["temperature_range"];
            assert_eq!(r.min(), d["min_c"].as_f64().unwrap());
            assert_eq!(r.max(), d["max_c"].as_f64().unwrap());
        }
    }
}

/// A version-1 blob is read as a single-temperature model and written again as
/// version 2 (the format this build writes) with the same numbers.
#[test]
fn a_version_1_blob_reads_as_a_constant_model() {
    let cal = Calibration::decode(&fixture("probe-v1.cal")).unwrap();
    assert!(cal.model.constant().is_some());
    assert_eq!(
        cal.model.at(None).unwrap().1,
        mwd_core::InRange::Inside,
        "a constant model needs no temperature"
    );
    let v2 = cal.to_bytes().unwrap();
    assert_eq!(v2.as_slice(), fixture("probe-python.cal").as_slice());
}

/// Found by `sealed_payloads_decode_exactly_or_are_refused`: postcard reads an
/// overlong varint, so a resealed version-1 blob with one decoded to the same
/// calibration as the canonical blob. It is refused as malformed.
#[test]
fn a_non_canonical_version_1_payload_is_refused() {
    let bytes = fixture("probe-v1.cal");
    let id_len = usize::from(bytes[HEADER_LEN]);
    // The fit time's varint starts after the id; its last byte has no high bit.
    let start = HEADER_LEN + 1 + id_len;
    let last = (start..).find(|&i| bytes[i] & 0x80 == 0).unwrap();
    let mut b = bytes[..last].to_vec();
    b.extend_from_slice(&[bytes[last] | 0x80, 0x00]);
    b.extend_from_slice(&bytes[last + 1..]);
    let len = u16::from_le_bytes([b[6], b[7]]) + 1;
    b[6..8].copy_from_slice(&len.to_le_bytes());
    assert!(Calibration::decode(&bytes).is_ok());
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
}

/// The version-2 payload's own rules, each broken by hand on the Python-encoded
/// temperature model.
#[test]
fn version_2_layout_rules_are_enforced() {
    let good = fixture("probe-thermal-python.cal");
    let cal = Calibration::decode(&good).unwrap();
    let id_len = usize::from(good[HEADER_LEN]);
    let flags_at = HEADER_LEN + 1 + id_len + 8;
    assert_eq!(good[flags_at], 7);
    // An unknown flag bit.
    let mut b = good.clone();
    b[flags_at] |= 8;
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
    // The accelerometer's degree bytes follow its 21 f64s (after the 16-byte range).
    let acc = flags_at + 1 + 16;
    let deg_at = acc + 21 * 8;
    let degrees = v2::degrees(cal.model.triads().accelerometer().unwrap());
    assert_eq!(good[deg_at..deg_at + 6], degrees);
    // A degree above 3.
    let mut b = good.clone();
    b[deg_at] = 4;
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
    // A degree whose top terms are all zero is a second encoding of a lower one:
    // raise the c2 group (degree 0 here) to 1 and insert three zero f32s.
    assert_eq!(good[deg_at + 2], 0);
    let first_group_terms: usize = degrees[..2].iter().map(|d| 3 * usize::from(*d)).sum();
    let insert_at = deg_at + 6 + 4 * first_group_terms;
    let mut b = good[..insert_at].to_vec();
    b[deg_at + 2] = 1;
    b.extend_from_slice(&[0u8; 12]);
    b.extend_from_slice(&good[insert_at..]);
    let len = u16::from_le_bytes([b[6], b[7]]) + 12;
    b[6..8].copy_from_slice(&len.to_le_bytes());
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
    // Without the magnetometer flag (its bytes gone too): a one-triad blob.
    let mag_len = v2::triad_len(&v2::degrees(cal.model.triads().magnetometer().unwrap()));
    let mut b = good[..good.len() - CRC_LEN - mag_len].to_vec();
    b[flags_at] = 1 | 4;
    let len = u16::from_le_bytes([b[6], b[7]]) - mag_len as u16;
    b[6..8].copy_from_slice(&len.to_le_bytes());
    b.extend_from_slice(&[0; 4]);
    let one = Calibration::decode(&reseal(b)).unwrap();
    assert_eq!(one.model.sensors(), mwd_core::SensorSet::Accelerometer);
    assert_eq!(
        one.model.triads().accelerometer(),
        cal.model.triads().accelerometer()
    );
    assert_eq!(one.model.range(), cal.model.range());
    // Drift terms without a temperature range: clear the range flag and drop the
    // range's 16 bytes.
    let mut b = good[..flags_at + 1].to_vec();
    b[flags_at] = 3;
    b.extend_from_slice(&good[flags_at + 17..]);
    let len = u16::from_le_bytes([b[6], b[7]]) - 16;
    b[6..8].copy_from_slice(&len.to_le_bytes());
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
    // An empty or reversed range.
    let mut b = good.clone();
    b[flags_at + 1..flags_at + 9].copy_from_slice(&200.0f64.to_le_bytes());
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
}

/// A temperature model that is fine at mid-range but whose accelerometer x scale
/// drifts through zero before the hot end is refused, naming where.
#[test]
fn a_model_unusable_somewhere_in_its_range_is_refused() {
    let cal = Calibration::decode(&fixture("probe-thermal-python.cal")).unwrap();
    let CalibrationModel::Thermal(mut t) = cal.model.clone() else {
        panic!("the fixture is a temperature model")
    };
    let c1 = t.accelerometer.axes[0].coefficients[1][0];
    t.accelerometer.axes[0].coefficients[1][1] = -1.5 * c1;
    match Calibration::thermal("X", 0, &t) {
        Err(BlobError::InvalidAtTemperature {
            sensor: Sensor::Accelerometer,
            temp_c,
            ..
        }) => assert!(f64::from(temp_c) > t.range.mid(), "{temp_c}"),
        other => panic!("{other:?}"),
    }
    // A bias that is plausible at mid-range but not at the cold end.
    let CalibrationModel::Thermal(mut t) = cal.model.clone() else {
        unreachable!()
    };
    let c1 = t.magnetometer.axes[2].coefficients[1][0];
    t.magnetometer.axes[2].coefficients[0][1] = 11.0 * c1;
    assert!(matches!(
        Calibration::thermal("X", 0, &t),
        Err(BlobError::InvalidAtTemperature {
            sensor: Sensor::Magnetometer,
            ..
        })
    ));
}

/// The blob stores drift terms as f32: a calibration is rounded once, when made,
/// and then survives the round trip bit for bit.
#[test]
fn drift_terms_are_rounded_to_f32_when_the_calibration_is_made() {
    let cal = Calibration::decode(&fixture("probe-thermal-python.cal")).unwrap();
    let CalibrationModel::Thermal(mut t) = cal.model.clone() else {
        unreachable!()
    };
    t.accelerometer.axes[1].coefficients[0][1] += 1e-12;
    let made = Calibration::thermal("X", 0, &t).unwrap();
    let CalibrationModel::Thermal(m) = &made.model else {
        unreachable!()
    };
    let v = m.accelerometer.axes[1].coefficients[0][1];
    assert_eq!(f64::from(v as f32), v);
    let back = Calibration::decode(&made.to_bytes().unwrap()).unwrap();
    assert_eq!(bits(&back), bits(&made));
}

/// A scale that is positive at all nine grid points
/// but negative between two of them (x.c1(τ) = 64τ² − 16τ + 0.5 is −0.5 at
/// τ = 0.125) must be refused; its extremum is checked too.
#[test]
fn a_scale_that_changes_sign_between_grid_points_is_refused() {
    let cal = Calibration::decode(&fixture("probe-thermal-python.cal")).unwrap();
    let CalibrationModel::Thermal(mut t) = cal.model.clone() else {
        unreachable!()
    };
    t.accelerometer.axes[0].coefficients[1] = [0.5, -16.0, 64.0, 0.0];
    for k in 0..=8 {
        let tau = f64::from(k) / 4.0 - 1.0;
        let c1 = 0.5 - 16.0 * tau + 64.0 * tau * tau;
        assert!(c1 > 0.0, "the grid sees a positive scale at {tau}");
    }
    match Calibration::thermal("X", 0, &t) {
        Err(BlobError::InvalidAtTemperature {
            sensor: Sensor::Accelerometer,
            field: ModelField::Monotonicity(_) | ModelField::Coefficient(_, 1),
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

/// A calibrated range no probe has, and a fit time no calendar names, are refused.
#[test]
fn implausible_ranges_and_fit_times_are_refused() {
    let cal = Calibration::decode(&fixture("probe-thermal-python.cal")).unwrap();
    let CalibrationModel::Thermal(t) = cal.model.clone() else {
        unreachable!()
    };
    for (lo, hi) in [
        (-300.0, 150.0),
        (0.0, 5000.0),
        (50.0, 50.5),
        (-1e300, 1e300),
    ] {
        let m = ThermalProbeModel {
            range: TemperatureRange::new(lo, hi).unwrap(),
            ..t
        };
        assert_eq!(
            Calibration::thermal("X", 0, &m),
            Err(BlobError::ImplausibleRange),
            "{lo}…{hi}"
        );
    }
    let plain = *constant(&sample());
    assert_eq!(
        Calibration::new("X", mwd_core::blob::MAX_FIT_TIME + 1, plain),
        Err(BlobError::ImplausibleFitTime(
            mwd_core::blob::MAX_FIT_TIME + 1
        ))
    );
    assert!(Calibration::new("X", mwd_core::blob::MAX_FIT_TIME, plain).is_ok());
}

// ---- ProbeCalibration::decode: the probe's low-memory decoder against decode ----

/// What `ProbeCalibration::decode` must give for `bytes`: `Calibration::decode`'s
/// error, or its model narrowed to f32 (the f32 form is checked independently).
fn narrow_agrees(bytes: &[u8]) -> Result<(), String> {
    use mwd_core::blob::ProbeCalibration;
    use mwd_core::SensorSet;
    let wide = Calibration::decode(bytes);
    let narrow = ProbeCalibration::decode(bytes);
    match (wide, narrow) {
        (Err(a), Err(b)) if a == b => Ok(()),
        // A magnetometer alone: the probe's decoder refuses it by name, at the
        // flags, before the values the full decoder goes on to check.
        (Ok(c), Err(BlobError::MissingTriad(_)))
            if c.model.sensors() == SensorSet::Magnetometer =>
        {
            Ok(())
        }
        (
            Err(
                BlobError::InvalidCoefficient { .. }
                | BlobError::InvalidAtTemperature { .. }
                | BlobError::ImplausibleFitTime(_)
                | BlobError::ImplausibleRange,
            ),
            Err(BlobError::MissingTriad(_)),
        ) => Ok(()),
        (Ok(c), Ok(p)) => {
            let identity = ThermalTriadModel::constant(&mwd_core::TriadModel::<f32>::identity());
            if p.sensors != c.model.sensors() {
                return Err(format!(
                    "sensors {:?} vs {:?}",
                    p.sensors,
                    c.model.sensors()
                ));
            }
            let (acc, mag, thermal) = match &c.model {
                CalibrationModel::Constant(m) => (
                    ThermalTriadModel::constant(&m.accelerometer.cast::<f32>()),
                    ThermalTriadModel::constant(&m.magnetometer.cast::<f32>()),
                    false,
                ),
                CalibrationModel::Thermal(t) => {
                    let t = t.cast::<f32>().map_err(|e| e.to_string())?;
                    if p.model.range != t.range {
                        return Err(format!("range {:?} vs {:?}", p.model.range, t.range));
                    }
                    (t.accelerometer, t.magnetometer, true)
                }
                // The accelerometer alone; the magnetometer's place holds the
                // identity, unused.
                CalibrationModel::ConstantTriad {
                    sensor: Sensor::Accelerometer,
                    model,
                } => (
                    ThermalTriadModel::constant(&model.cast::<f32>()),
                    identity,
                    false,
                ),
                CalibrationModel::ThermalTriad {
                    sensor: Sensor::Accelerometer,
                    range,
                    model,
                } => {
                    let range = range.cast::<f32>().map_err(|e| format!("{e:?}"))?;
                    if p.model.range != range {
                        return Err(format!("range {:?} vs {:?}", p.model.range, range));
                    }
                    (model.cast::<f32>(), identity, true)
                }
                CalibrationModel::ConstantTriad { .. } | CalibrationModel::ThermalTriad { .. } => {
                    return Err(format!("a magnetometer-only model taken: {p:?}"));
                }
            };
            if p.model.accelerometer != acc
                || p.model.magnetometer != mag
                || p.thermal != thermal
                || p.probe_id != c.probe_id
                || p.fit_time != c.fit_time
            {
                return Err(format!("decoded otherwise: {p:?} vs {c:?}"));
            }
            // And the plain model it runs is the wide one's, narrowed.
            if let CalibrationModel::Constant(m) = &c.model {
                if p.at(33.0).0 != m.cast::<f32>() {
                    return Err("the constant model at a temperature differs".into());
                }
            }
            Ok(())
        }
        (Ok(c), Err(e)) => {
            // Only a model that is unusable in f32 may be refused after all:
            // unusable, or a scale not positive, at one of the nine check points.
            let bad = match &c.model {
                CalibrationModel::Constant(m) => m.cast::<f32>().invalid_field().is_some(),
                CalibrationModel::Thermal(t) => t.cast::<f32>().map_or(true, |t| {
                    (0..=8).any(|i| {
                        let tau = i as f32 / 4.0 - 1.0;
                        [t.accelerometer.at_tau(tau), t.magnetometer.at_tau(tau)]
                            .iter()
                            .any(|m| {
                                m.invalid_field().is_some()
                                    || m.axes.iter().any(|a| a.coefficients[1] <= 0.0)
                            })
                    })
                }),
                CalibrationModel::ConstantTriad { .. } | CalibrationModel::ThermalTriad { .. } => {
                    false
                }
            };
            if bad {
                Ok(())
            } else {
                Err(format!("refused with {e:?} what decode accepts"))
            }
        }
        (a, b) => Err(format!("decode {a:?}, narrow {b:?}")),
    }
}

/// Every byte of every fixture blob changed four ways, with the CRC as it was
/// (a transmission error) and recomputed (an edit or a faulty encoder, which reach
/// the payload and coefficient checks): the two decoders agree on every one.
#[test]
fn the_probe_decoder_agrees_with_decode_on_every_edited_byte() {
    let mut cases = 0;
    let mut accepted = 0;
    let mut errors = std::collections::BTreeSet::new();
    let kind = |e: &BlobError| {
        format!("{e:?}")
            .split(['(', ' ', '{'])
            .next()
            .unwrap_or("")
            .to_string()
    };
    for name in [
        "probe.cal",
        "probe-v1.cal",
        "probe-thermal.cal",
        "probe-python.cal",
        "probe-thermal-python.cal",
        "probe-accel-only.cal",
        "probe-thermal-accel-only.cal",
        "probe-mag-only.cal",
    ] {
        let blob = fixture(name);
        narrow_agrees(&blob).unwrap_or_else(|e| panic!("{name}: {e}"));
        for i in 0..blob.len() - CRC_LEN {
            for edit in [0x01u8, 0x80, 0x00, 0xFF] {
                let mut b = blob.clone();
                b[i] = if edit == 0x01 || edit == 0x80 {
                    b[i] ^ edit
                } else {
                    edit
                };
                for sealed in [false, true] {
                    let mut b = b.clone();
                    if sealed {
                        let n = b.len() - CRC_LEN;
                        let crc = crc32(&b[..n]).to_le_bytes();
                        b[n..].copy_from_slice(&crc);
                    }
                    narrow_agrees(&b)
                        .unwrap_or_else(|e| panic!("{name}, byte {i} edited {edit:#x}: {e}"));
                    cases += 1;
                    match Calibration::decode(&b) {
                        Ok(_) => accepted += 1,
                        Err(e) => {
                            errors.insert(kind(&e));
                        }
                    }
                }
            }
        }
    }
    // The edits reach every stage: some are accepted (a changed coefficient that
    // is still plausible) and many kinds of error occur.
    assert!(cases > 15_000, "{cases}");
    assert!(accepted > 1_000, "{accepted} of {cases} accepted");
    assert!(errors.len() >= 7, "{} kinds of error", errors.len());
}

/// The order of the checks across the two triads: a magnetometer fault at the cold
/// end is reported before an accelerometer one further up, as `validate_thermal`
/// reports it, although the probe's decoder reads the triads one at a time.
#[test]
fn the_probe_decoder_reports_the_first_fault_in_decode_order() {
    let c = Calibration::decode(&fixture("probe-thermal.cal")).unwrap();
    let CalibrationModel::Thermal(t) = c.model.clone() else {
        panic!("not thermal")
    };
    let mut t = t;
    // An accelerometer bias that grows to implausible (above 10 scales) at the
    // warm end only: 5.25·s·(τ + τ²) is 0 at τ = −1 and 10.5·s at τ = 1…
    let s = t.accelerometer.axes[0].coefficients[1][0];
    t.accelerometer.axes[0].coefficients[0] = [0.0, 5.25 * s, 5.25 * s, 0.0];
    // …and a magnetometer misalignment beyond 10° at the cold end.
    t.magnetometer.misalignment.alpha = [0.0, -10.5, 0.0, 0.0];
    // The blob of that model, written past the encoder's checks.
    let ok = Calibration::thermal(&c.probe_id, c.fit_time, &{
        let mut u = t;
        u.accelerometer = ThermalTriadModel::constant(&t.accelerometer.at_tau(0.0));
        u.magnetometer = ThermalTriadModel::constant(&t.magnetometer.at_tau(0.0));
        u
    })
    .unwrap();
    let mut buf = [0u8; MAX_BLOB_LEN];
    let n = ok.encode(&mut buf).unwrap();
    let mut w_buf = [0u8; MAX_BLOB_LEN];
    let mut w = v2::Writer::new(&mut w_buf[HEADER_LEN..]);
    v2::write_head(&mut w, &c.probe_id, c.fit_time, Some(&t.range)).unwrap();
    v2::write_triad(&mut w, &t.accelerometer).unwrap();
    v2::write_triad(&mut w, &t.magnetometer).unwrap();
    let len = w.len();
    w_buf[..HEADER_LEN].copy_from_slice(&buf[..HEADER_LEN]);
    w_buf[6..8].copy_from_slice(&(len as u16).to_le_bytes());
    let crc = crc32(&w_buf[..HEADER_LEN + len]).to_le_bytes();
    w_buf[HEADER_LEN + len..HEADER_LEN + len + CRC_LEN].copy_from_slice(&crc);
    let bad = &w_buf[..HEADER_LEN + len + CRC_LEN];
    assert!(n > 0);
    let e = Calibration::decode(bad).unwrap_err();
    assert!(
        matches!(
            e,
            BlobError::InvalidAtTemperature {
                sensor: Sensor::Magnetometer,
                ..
            }
        ),
        "{e:?}"
    );
    narrow_agrees(bad).unwrap();
}

// ---- sensor sets: one-triad blobs ----

/// `fixtures/encode_blob.py` wrote the one-triad fixtures from documents without a
/// magnetometer (or accelerometer): they decode to exactly the documents' numbers,
/// hold only that triad, and this crate writes them again byte for byte.
#[test]
fn python_encoded_one_triad_blobs_decode_and_encode_byte_identically() {
    for (blob, json, set, thermal) in [
        (
            "probe-accel-only.cal",
            "probe-accel-only-model.json",
            mwd_core::SensorSet::Accelerometer,
            false,
        ),
        (
            "probe-mag-only.cal",
            "probe-mag-only-model.json",
            mwd_core::SensorSet::Magnetometer,
            false,
        ),
        (
            "probe-thermal-accel-only.cal",
            "probe-thermal-accel-only-model.json",
            mwd_core::SensorSet::Accelerometer,
            true,
        ),
    ] {
        let bytes = fixture(blob);
        let cal = Calibration::decode(&bytes).unwrap();
        let doc = json_fixture(json);
        assert_eq!(cal.model.sensors(), set, "{blob}");
        assert_eq!(cal.model.range().is_some(), thermal, "{blob}");
        let present: Vec<&str> = ["accelerometer", "magnetometer"]
            .into_iter()
            .filter(|t| doc.get(t).is_some())
            .collect();
        assert_eq!(present.len(), 1, "{json}");
        let expected: Vec<u64> = present
            .iter()
            .flat_map(|t| json_triad(&doc[t]))
            .map(f64::to_bits)
            .collect();
        assert_eq!(bits(&cal), expected, "{blob}");
        // The flags byte names the one triad (bit 0 / bit 1), plus the range bit.
        let flags = bytes[HEADER_LEN + 1 + usize::from(bytes[HEADER_LEN]) + 8];
        let triad_bit = match set {
            mwd_core::SensorSet::Accelerometer => v2::FLAG_ACCELEROMETER,
            _ => v2::FLAG_MAGNETOMETER,
        };
        let range_bit = if thermal { v2::FLAG_TEMPERATURE } else { 0 };
        assert_eq!(flags, triad_bit | range_bit, "{blob}");
        assert_eq!(
            cal.to_bytes().unwrap().as_slice(),
            bytes.as_slice(),
            "{blob}"
        );
        // A one-triad model has no two-triad model at any temperature.
        assert!(matches!(
            cal.model.at(Some(20.0)),
            Err(mwd_core::blob::ModelAtError::OneTriad(_))
        ));
        assert_eq!(cal.model.triads_at(Some(20.0)).unwrap().0.sensors(), set);
    }
}

/// The probe's in-place decoder takes an accelerometer-only blob (single
/// temperature or a temperature model) with the Python documents' numbers,
/// narrowed to f32, and the identity in the magnetometer's place; a magnetometer
/// alone is refused by name, not misread.
#[test]
fn the_probes_decoder_takes_an_accelerometer_alone_and_refuses_a_magnetometer_alone() {
    use mwd_core::blob::ProbeCalibration;
    for (blob, json, thermal) in [
        ("probe-accel-only.cal", "probe-accel-only-model.json", false),
        (
            "probe-thermal-accel-only.cal",
            "probe-thermal-accel-only-model.json",
            true,
        ),
    ] {
        let p = ProbeCalibration::decode(&fixture(blob)).unwrap();
        assert_eq!(p.sensors, mwd_core::SensorSet::Accelerometer, "{blob}");
        assert_eq!(p.thermal, thermal, "{blob}");
        // The document's numbers (f64) as f32, in the blob's order (the full
        // scales, then each parameter's τ⁰…τ³ terms).
        let doc = json_fixture(json);
        let expected: Vec<f32> = json_triad(&doc["accelerometer"])
            .into_iter()
            .map(|v| v as f32)
            .collect();
        let a = &p.model.accelerometer;
        let mut got: Vec<f32> = Vec::new();
        for axis in &a.axes {
            got.push(axis.full_scale);
        }
        for axis in &a.axes {
            for c in &axis.coefficients {
                got.extend(c);
            }
        }
        let n = &a.non_orthogonality;
        let m = &a.misalignment;
        for c in [&n.w_xy, &n.w_xz, &n.w_yz, &m.alpha, &m.beta, &m.gamma] {
            got.extend(c);
        }
        assert_eq!(got, expected, "{blob}");
        assert_eq!(
            p.model.magnetometer,
            ThermalTriadModel::constant(&mwd_core::TriadModel::<f32>::identity()),
            "{blob}"
        );
        assert!(narrow_agrees(&fixture(blob)).is_ok(), "{blob}");
    }
    assert_eq!(
        ProbeCalibration::decode(&fixture("probe-mag-only.cal")),
        Err(BlobError::MissingTriad("a magnetometer"))
    );
}

/// Flags that name no triad, and flags that name one over a payload with two
/// triads' bytes, are refused (resealed, so the CRC matches).
#[test]
fn flags_that_disagree_with_the_payload_are_refused() {
    let good = fixture("probe-accel-only.cal");
    let flags_at = HEADER_LEN + 1 + usize::from(good[HEADER_LEN]) + 8;
    // No triad: the accelerometer's bytes are then trailing bytes, but the
    // flags are checked for a triad first.
    let mut b = good[..flags_at + 1].to_vec();
    b[flags_at] = 0;
    b[6..8].copy_from_slice(&((flags_at + 1 - HEADER_LEN) as u16).to_le_bytes());
    b.extend_from_slice(&[0; 4]);
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::NoTriad));
    // One triad flagged, two triads' bytes (the two-triad fixture's).
    let both = fixture("probe-python.cal");
    let mut b = both.clone();
    let at = HEADER_LEN + 1 + usize::from(both[HEADER_LEN]) + 8;
    b[at] = v2::FLAG_ACCELEROMETER;
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
    // And the other way: both flagged over one triad's bytes.
    let mut b = good.clone();
    b[flags_at] = v2::FLAG_ACCELEROMETER | v2::FLAG_MAGNETOMETER;
    assert_eq!(Calibration::decode(&reseal(b)), Err(BlobError::Malformed));
}

/// A one-triad calibration is validated as a two-triad one is: an implausible
/// coefficient names its triad, in the constructor and in the decoder.
#[test]
fn one_triad_coefficients_are_validated_naming_the_triad() {
    let cal = Calibration::decode(&fixture("probe-mag-only.cal")).unwrap();
    let CalibrationModel::ConstantTriad { sensor, mut model } = cal.model else {
        panic!("not a constant one-triad model");
    };
    assert_eq!(sensor, Sensor::Magnetometer);
    model.misalignment.beta = 12.0;
    assert_eq!(
        Calibration::triad("P", 0, sensor, model),
        Err(BlobError::InvalidCoefficient {
            sensor: Sensor::Magnetometer,
            field: ModelField::Misalignment("beta"),
        })
    );
    // The same value written into the bytes (beta is the 17th parameter f64).
    let mut b = fixture("probe-mag-only.cal");
    let triad_at = HEADER_LEN + 1 + usize::from(b[HEADER_LEN]) + 8 + 1;
    let beta_at = triad_at + 8 * (3 + 16);
    b[beta_at..beta_at + 8].copy_from_slice(&12.0f64.to_le_bytes());
    assert_eq!(
        Calibration::decode(&reseal(b)),
        Err(BlobError::InvalidCoefficient {
            sensor: Sensor::Magnetometer,
            field: ModelField::Misalignment("beta"),
        })
    );
}
