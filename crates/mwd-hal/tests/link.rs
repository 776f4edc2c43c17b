//! The link protocol: frames round-trip, a receiver resynchronizes after garbage,
//! corruption is never accepted, and arbitrary bytes never panic.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_hal::link::*;
use proptest::prelude::*;

fn chunk(bytes: &[u8]) -> Chunk {
    let mut c = Chunk::new();
    c.extend_from_slice(bytes).unwrap();
    c
}

fn name(s: &str) -> Name {
    let mut n = Name::new();
    n.push_str(s).unwrap();
    n
}

fn messages() -> Vec<Response> {
    vec![
        Response::Pong { nonce: 7 },
        Response::Info(ProbeInfo {
            firmware: name("mwd-probe-sim 0.1"),
            protocol: PROTOCOL_VERSION,
            serial: name("SN-0042"),
            sample_rate_hz: 20.0,
            fir_taps: 111,
            simulated: true,
            calibration: Some(CalibrationInfo {
                probe_id: name("SN-0042"),
                fit_time: 1_800_000_000,
                bytes: 589,
                range: Some(TemperatureSpan {
                    min_c: 0.0,
                    max_c: 150.0,
                }),
                commissioned: false,
                accelerometer_only: false,
                source: CalibrationSource::Flash,
            }),
            temperature_centi_c: Some(6025),
            dropped_frames: 3,
            trusted_key: Some([0x90, 0x7f, 0x51, 0x12, 0x18, 0x30, 0x02, 0x25]),
            reset_reason: ResetReason::Watchdog,
            missed_conversions: 298,
            gaps: 2,
        }),
        Response::Audit(AuditInfo {
            uploads: 2,
            refused: 1,
            calibration: Some(CalibrationAudit {
                sha256: [0x5a; 32],
                fit_time: 1_800_000_000,
                signer: Some([0x90, 0x7f, 0x51, 0x12, 0x18, 0x30, 0x02, 0x25]),
                verified: true,
                upload_time: 1_800_000_100,
                upload_seq: 4000,
                upload_number: 2,
                source: CalibrationSource::Upload,
                generation: None,
            }),
            store: StoreStatus::Refused {
                generation: 7,
                reason: StoreRefusal::Blob(BlobFault::Crc),
            },
            commit_fault: Some(StoreFault::Flash),
        }),
        Response::Log(LogMsg::Booted {
            reset_reason: ResetReason::HardFault,
            store: StoreStatus::Loaded { generation: 300 },
        }),
        Response::Log(LogMsg::StackHighWater { bytes: 5120 }),
        Response::Ack(Command::CommitCalibration),
        Response::Nack {
            command: Command::CommitCalibration,
            reason: NackReason::BadBlob(BlobFault::Crc),
        },
        Response::Raw(RawSampleMsg {
            seq: 1,
            counts: [0, -1, 8_388_607, -8_388_608, 42, 0],
            temperature_centi_c: Some(-500),
        }),
        Response::Survey(SurveyMsg {
            seq: 2,
            inc: 10.0,
            azi: None,
            gtf: Some(135.0),
            mtf: Some(3.0),
            g_total: 1.0,
            b_total: Some(53_650.0),
            dip: Some(57.16),
            settled: true,
            calibrated: true,
            qc: QcFlags(QcFlags::B_TOTAL_CHECKED | QcFlags::B_TOTAL_FAILED),
            temperature_centi_c: Some(15_010),
            cal_digest: [0xf4, 0xe8, 0x0d, 0xec, 0x0d, 0xa6, 0x9d, 0x99],
            clipped: 0,
        }),
        // An accelerometer-only probe's survey: nothing magnetic.
        Response::Survey(SurveyMsg {
            seq: 3,
            inc: 91.5,
            azi: None,
            gtf: Some(359.9),
            mtf: None,
            g_total: 0.9995,
            b_total: None,
            dip: None,
            settled: false,
            calibrated: true,
            qc: QcFlags(QcFlags::G_TOTAL_FAILED),
            temperature_centi_c: None,
            cal_digest: [0; 8],
            clipped: 17,
        }),
        Response::Calibration {
            total: 589,
            offset: 512,
            bytes: chunk(&[0xAB; 77]),
        },
        Response::Nack {
            command: Command::CalibrationChunk,
            reason: NackReason::Upload(UploadFault::Offset { expected: 256 }),
        },
        Response::VersionMismatch { received: 2 },
    ]
}

fn encode<T: serde::Serialize>(m: &T) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let n = encode_frame(m, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn decode_all<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> (Vec<T>, Vec<FrameError>) {
    let mut d = FrameDecoder::new();
    let (mut ok, mut bad) = (Vec::new(), Vec::new());
    for b in bytes {
        match d.feed::<T>(*b) {
            Some(Ok(m)) => ok.push(m),
            Some(Err(e)) => bad.push(e),
            None => {}
        }
    }
    (ok, bad)
}

#[test]
fn every_message_round_trips_and_frames_have_one_delimiter() {
    for m in messages() {
        let f = encode(&m);
        assert_eq!(f.iter().filter(|b| **b == 0).count(), 1, "{m:?}");
        assert_eq!(*f.last().unwrap(), 0);
        let (ok, bad) = decode_all::<Response>(&f);
        assert_eq!((ok, bad), (vec![m], vec![]));
    }
    let reqs = vec![
        Request::Ping { nonce: u32::MAX },
        Request::GetInfo,
        Request::GetCalibration { offset: 640 },
        Request::BeginCalibration { total: 1024 },
        Request::StartStream {
            kind: StreamKind::Survey,
            decimation: 20,
        },
        Request::StopStream,
        Request::SetOrientation {
            inc: 45.0,
            azi: 10.0,
            hs: 90.0,
        },
        Request::SetReference {
            b_total: 53_650.0,
            dip: 57.16,
        },
        Request::CalibrationChunk {
            offset: 896,
            bytes: chunk(&[0u8; LINK_CHUNK]),
        },
        Request::CommitCalibration {
            commission: true,
            upload_time: 0,
        },
        Request::AbortCalibration,
        Request::SetTemperature {
            temp_c: 150.0,
            rate_c_per_min: -2.0,
        },
    ];
    for r in reqs {
        let f = encode(&r);
        assert!(f.len() <= MAX_FRAME_LEN);
        assert_eq!(decode_all::<Request>(&f).0, vec![r]);
    }
}

#[test]
fn resynchronizes_after_garbage_and_a_cut_frame() {
    let msgs = messages();
    let mut stream = vec![0x13, 0x37, 0xFF, 0x42]; // garbage before the first frame
    stream.push(0);
    let cut = encode(&msgs[1]);
    stream.extend(&cut[..cut.len() / 2]); // a frame cut short by a lost tail…
    for m in &msgs {
        stream.extend(encode(m)); // …runs into the next frame, which is then lost too
    }
    let (ok, bad) = decode_all::<Response>(&stream);
    assert_eq!(
        ok,
        msgs[1..].to_vec(),
        "every frame after the damaged one arrives"
    );
    assert_eq!(
        bad.len(),
        2,
        "the garbage and the merged frame are dropped: {bad:?}"
    );
}

#[test]
fn oversized_frames_are_dropped_and_the_next_is_accepted() {
    let mut stream = vec![0x55; MAX_FRAME_LEN + 10];
    stream.push(0);
    stream.extend(encode(&Response::Pong { nonce: 1 }));
    let (ok, bad) = decode_all::<Response>(&stream);
    assert_eq!(ok, vec![Response::Pong { nonce: 1 }]);
    assert_eq!(bad, vec![FrameError::Oversized]);
}

#[test]
fn every_single_and_double_bit_flip_is_rejected() {
    for m in messages().into_iter().take(7) {
        let f = encode(&m);
        let body = f.len() - 1; // not the delimiter
        for i in 0..body * 8 {
            for j in [None, Some((i * 7 + 3) % (body * 8))] {
                let mut g = f.clone();
                g[i / 8] ^= 1 << (i % 8);
                if let Some(j) = j {
                    if j != i {
                        g[j / 8] ^= 1 << (j % 8);
                    }
                }
                let (ok, _) = decode_all::<Response>(&g);
                assert!(
                    ok.iter().all(|x| *x == m),
                    "corruption accepted as another message: {ok:?}"
                );
                if j.is_none() {
                    assert!(ok.is_empty(), "single-bit flip at bit {i} accepted");
                }
            }
        }
    }
}

#[test]
fn another_protocol_version_is_refused() {
    // Version 1 (surveys without QC flags), 2 (single-frame blobs) and 3 (|B|
    // and dip always measured, unsigned-only probes), 4 (no store, no reset
    // reason, no log), 5 (no gap or clip counts): a frame with a good CRC and
    // another version byte is refused by its version.
    for version in [1u8, 2, 3, 4, 5] {
        let mut raw = vec![version];
        raw.extend(postcard::to_allocvec(&Response::Pong { nonce: 1 }).unwrap());
        let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&raw);
        raw.extend(crc.to_le_bytes());
        let mut f = cobs::encode_vec(&raw);
        f.push(0);
        let (ok, bad) = decode_all::<Response>(&f);
        assert!(ok.is_empty());
        assert_eq!(bad, vec![FrameError::Version(version)]);
        assert_eq!(
            FrameError::Version(version).to_string(),
            format!("frame has protocol version {version}, this side speaks {PROTOCOL_VERSION}")
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(5000))]

    /// Random bytes are refused, not only survived: a random frame passes CRC-32
    /// with odds 2⁻³², so nothing may decode.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        prop_assert!(decode_all::<Response>(&bytes).0.is_empty());
        prop_assert!(decode_all::<Request>(&bytes).0.is_empty());
    }

    /// Random payloads behind a valid version and CRC reach the postcard decoder:
    /// each frame gives exactly one outcome, and a message that decodes is one
    /// that round-trips through the encoder (nothing invented).
    #[test]
    fn decoded_messages_always_carry_a_valid_crc(body in proptest::collection::vec(any::<u8>(), 0..600)) {
        let mut raw = vec![PROTOCOL_VERSION];
        raw.extend_from_slice(&body);
        let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&raw);
        raw.extend_from_slice(&crc.to_le_bytes());
        let mut frame = vec![0u8];
        frame.extend(cobs::encode_vec(&raw));
        frame.push(0);
        let (ok, bad) = decode_all::<Request>(&frame);
        prop_assert_eq!(ok.len() + bad.len(), 1, "one frame, one outcome");
        for m in ok {
            prop_assert_eq!(decode_all::<Request>(&encode(&m)).0, vec![m]);
        }
        // The same frame with its CRC broken is refused.
        let mut broken = raw.clone();
        let last = broken.len() - 1;
        broken[last] ^= 0x01;
        let mut frame = vec![0u8];
        frame.extend(cobs::encode_vec(&broken));
        frame.push(0);
        prop_assert!(decode_all::<Request>(&frame).0.is_empty());
    }

    /// Valid frames mixed into random bytes: every one comes out, in order, and
    /// nothing else (each frame is preceded by a 0x00, as senders do).
    #[test]
    fn corrupted_streams_yield_only_original_messages(
        picks in proptest::collection::vec(0usize..9, 1..25),
        garbage in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..80), 25),
    ) {
        let msgs = messages();
        let mut stream = Vec::new();
        let mut want = Vec::new();
        for (k, g) in picks.iter().zip(&garbage) {
            stream.extend_from_slice(g);
            stream.push(0);
            let m = msgs[k % msgs.len()].clone();
            stream.extend(encode(&m));
            want.push(m);
        }
        let (ok, _) = decode_all::<Response>(&stream);
        prop_assert_eq!(ok, want);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// Our COBS interoperates with the `cobs` crate both ways.
    #[test]
    fn cobs_matches_the_reference_crate(data in proptest::collection::vec(any::<u8>(), 0..700)) {
        let mut ours = vec![0u8; mwd_hal::cobs::max_encoded_len(data.len())];
        let n = mwd_hal::cobs::encode(&data, &mut ours).unwrap();
        prop_assert!(!ours[..n].contains(&0));
        prop_assert_eq!(cobs::decode_vec(&ours[..n]).unwrap(), data.clone());
        prop_assert_eq!(&ours[..n], &cobs::encode_vec(&data)[..], "byte for byte");
        let mut theirs = cobs::encode_vec(&data);
        let m = mwd_hal::cobs::decode_in_place(&mut theirs).unwrap();
        prop_assert_eq!(&theirs[..m], &data[..]);
    }
}

/// The frame as the wire format table in `link`'s docs spells it, built from the
/// `cobs` crate: COBS(version ‖ postcard ‖ CRC-32 little-endian) ‖ 0x00.
fn reference_frame<T: serde::Serialize>(m: &T) -> Vec<u8> {
    let mut body = [0u8; 1024];
    let n = postcard::to_slice(m, &mut body).unwrap().len();
    let mut raw = vec![PROTOCOL_VERSION];
    raw.extend_from_slice(&body[..n]);
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&raw);
    raw.extend_from_slice(&crc.to_le_bytes());
    let mut frame = cobs::encode_vec(&raw);
    frame.push(0);
    frame
}

#[test]
fn frames_are_byte_for_byte_the_documented_layout() {
    for m in messages() {
        assert_eq!(encode(&m), reference_frame(&m), "{m:?}");
    }
}

#[test]
fn streamed_messages_encode_as_their_responses() {
    for m in messages() {
        let streamed = match &m {
            Response::Raw(r) => Streamed::Raw(*r),
            Response::Survey(s) => Streamed::Survey(*s),
            Response::Log(l) => Streamed::Log(*l),
            _ => continue,
        };
        assert_eq!(encode(&streamed), encode(&m), "{m:?}");
        let (got, bad) = decode_all::<Response>(&encode(&streamed));
        assert_eq!((got, bad), (vec![m.clone()], vec![]));
        assert_eq!(Response::from(streamed), m);
    }
}

#[test]
fn a_message_too_large_for_a_frame_is_refused_whole() {
    let mut out = [0u8; 24];
    let m = &messages()[1]; // Info: 70 bytes framed
    assert_eq!(encode_frame(m, &mut out), Err(FrameError::TooLarge));
    let mut out = [0u8; 2 * MAX_FRAME_LEN];
    let big = [7u8; MAX_PAYLOAD_LEN]; // serialized as 160 + 2 length bytes
    assert_eq!(encode_frame(&big[..], &mut out), Err(FrameError::TooLarge));
    // The largest that fits: payload = version + message + CRC.
    let fits = [7u8; MAX_PAYLOAD_LEN - 1 - 2 - 4];
    assert!(encode_frame(&fits[..], &mut out).is_ok());
    let over = [7u8; MAX_PAYLOAD_LEN - 1 - 2 - 4 + 1];
    assert_eq!(encode_frame(&over[..], &mut out), Err(FrameError::TooLarge));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Chunks of every size, with zero runs (COBS blocks of every length), both
    /// ways.
    #[test]
    fn calibration_frames_match_the_reference(
        len in 0usize..=LINK_CHUNK,
        zero_every in 1usize..150,
        seed in any::<u8>(),
        offset in any::<u16>(),
    ) {
        let mut bytes = Chunk::new();
        for i in 0..len {
            let b = if i % zero_every == 0 { 0 } else { seed.wrapping_add(i as u8) | 1 };
            bytes.push(b).unwrap();
        }
        let down = Response::Calibration { total: u16::MAX, offset, bytes: bytes.clone() };
        prop_assert_eq!(encode(&down), reference_frame(&down));
        let up = Request::CalibrationChunk { offset, bytes };
        prop_assert_eq!(encode(&up), reference_frame(&up));
        prop_assert_eq!(decode_all::<Request>(&encode(&up)).0, vec![up]);
    }

    /// In-place COBS at the smallest allowed offset equals the `cobs` crate's.
    #[test]
    fn cobs_in_place_equals_cobs(data in proptest::collection::vec(any::<u8>(), 0..800)) {
        let from = data.len() / 254 + 1;
        let mut buf = vec![0xEE; from + data.len()];
        buf[from..].copy_from_slice(&data);
        let n = mwd_hal::cobs::encode_in_place(&mut buf, from, data.len()).unwrap();
        prop_assert_eq!(&buf[..n], &cobs::encode_vec(&data)[..]);
        prop_assert_eq!(mwd_hal::cobs::encode_in_place(&mut buf, from - 1, data.len()), None);
    }
}
