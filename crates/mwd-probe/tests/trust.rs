//! A keyed probe loads only blobs its key signed; an unkeyed one loads any blob
//! (and says it does not check). The audit trail names the loaded calibration
//! (its SHA-256 by `sha256sum`, signer, upload time and counter), survives a
//! stream's stop and start, and every survey carries the calibration's digest.
//! The probe's verifier (salty) is checked against RFC 8032 and the Python-signed
//! fixtures, and against the host's (ed25519-dalek) on non-canonical `S`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use ed25519_dalek::{Signer, SigningKey};
use mwd_core::blob::signature::{
    append_signature, key_id, split_signature, SignatureBlock, SignatureError, BLOCK_LEN,
};
use mwd_core::pipeline::PipelineState;
use mwd_hal::link::{
    AuditInfo, Chunk, Command, NackReason, Request, Response, StreamKind, Streamed, LINK_CHUNK,
};
use mwd_hal::RawSample;
use mwd_probe::trust::{verify, TrustedKey};
use mwd_probe::{Fixed, ProbeConfig, ProbeServer, FIR_CAPACITY};

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn fixture(name: &str) -> Vec<u8> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// fixtures/test-shop.pub's raw key (fixtures/sign_blob.py prints it).
const TEST_SHOP_PUBLIC: &str = "d8920a9cbfcc71532cfce572e2e171b3ffa3bff0828b843948600a8205eb81b8";
/// Its key id (Python's hashlib, as in mwd-core's signature tests).
const TEST_SHOP_ID: &str = "907f511218300225";
/// `sha256sum fixtures/probe.cal` (the unsigned blob inside probe-signed.cal).
const PROBE_CAL_SHA256: &str = "f4e80dec0da69d990686fd7020d07e45f4b6a3e3ea472bfc6dac3220faa3a13c";
/// `sha256sum fixtures/probe-thermal.cal`.
const THERMAL_CAL_SHA256: &str = "5545d9b82d61b6a1f664ac99a3807d7527b3792029b91bd8a4411d5e5a6fced6";

fn test_shop() -> TrustedKey {
    TrustedKey::from_bytes(&hex(TEST_SHOP_PUBLIC).try_into().unwrap()).unwrap()
}

/// A probe with the fixtures' serial, keyed or not.
fn probe(key: Option<TrustedKey>) -> ProbeServer<'static, FIR_CAPACITY> {
    let key: Option<&'static TrustedKey> = key.map(|k| &*Box::leak(Box::new(k)));
    let config = ProbeConfig::new("trust-test", true)
        .with_serial("FIXTURE-001")
        .with_trusted_key(key);
    ProbeServer::new(
        Box::leak(Box::new(PipelineState::new())),
        Box::leak(Box::default()),
        &config,
    )
    .unwrap()
}

fn upload(p: &mut ProbeServer<'_, FIR_CAPACITY>, bytes: &[u8], time: u64) -> Response {
    let begin = p.handle(
        Request::BeginCalibration {
            total: bytes.len() as u16,
        },
        &mut Fixed,
    );
    assert_eq!(begin, Response::Ack(Command::BeginCalibration));
    for (k, c) in bytes.chunks(LINK_CHUNK).enumerate() {
        let r = p.handle(
            Request::CalibrationChunk {
                offset: (k * LINK_CHUNK) as u16,
                bytes: Chunk::from_slice(c).unwrap(),
            },
            &mut Fixed,
        );
        assert_eq!(r, Response::Ack(Command::CalibrationChunk));
    }
    p.handle(
        Request::CommitCalibration {
            commission: false,
            upload_time: time,
        },
        &mut Fixed,
    )
}

fn refused(reason: NackReason) -> Response {
    Response::Nack {
        command: Command::CommitCalibration,
        reason,
    }
}

const COMMITTED: Response = Response::Ack(Command::CommitCalibration);

fn audit(p: &mut ProbeServer<'_, FIR_CAPACITY>) -> AuditInfo {
    match p.handle(Request::GetAudit, &mut Fixed) {
        Response::Audit(a) => a,
        r => panic!("{r:?}"),
    }
}

/// `unsigned` signed by the key of `seed`.
fn signed_by(unsigned: &[u8], seed: [u8; 32]) -> Vec<u8> {
    let sk = SigningKey::from_bytes(&seed);
    let block = SignatureBlock {
        key_id: key_id(&sk.verifying_key().to_bytes()),
        signature: sk.sign(unsigned).to_bytes(),
    };
    let mut buf = unsigned.to_vec();
    buf.resize(unsigned.len() + BLOCK_LEN, 0);
    let n = append_signature(&mut buf, unsigned.len(), &block).unwrap();
    buf.truncate(n);
    buf
}

/// The CRC of the unsigned blob of `len` bytes at the start of `b`, recomputed.
fn reseal(b: &mut [u8], len: usize) {
    let crc = mwd_core::blob::crc32(&b[..len - 4]);
    b[len - 4..len].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn a_keyed_probe_loads_only_blobs_its_key_signed() {
    let mut p = probe(Some(test_shop()));
    let id: [u8; 8] = hex(TEST_SHOP_ID).try_into().unwrap();
    let info = match p.handle(Request::GetInfo, &mut Fixed) {
        Response::Info(i) => i,
        r => panic!("{r:?}"),
    };
    assert_eq!(info.trusted_key, Some(id));

    // Unsigned: refused, naming the key it needs; nothing loaded.
    let unsigned = fixture("probe.cal");
    let nack = upload(&mut p, &unsigned, 1);
    assert_eq!(nack, refused(NackReason::Unsigned { probe: id }));
    if let Response::Nack { reason, .. } = nack {
        assert!(reason.to_string().contains(TEST_SHOP_ID), "{reason}");
    }
    assert!(p.calibration().is_none());

    // Signed by the shop (Python's signature): loaded.
    let signed = fixture("probe-signed.cal");
    assert_eq!(upload(&mut p, &signed, 1_800_000_000), COMMITTED);
    assert_eq!(p.calibration(), Some(signed.as_slice()));

    // Signed by another key: refused, naming both; the old one stays.
    let other = signed_by(&unsigned, [7; 32]);
    let other_id = key_id(&SigningKey::from_bytes(&[7; 32]).verifying_key().to_bytes());
    let nack = upload(&mut p, &other, 2);
    assert_eq!(
        nack,
        refused(NackReason::OtherKey {
            blob: other_id,
            probe: id
        })
    );
    if let Response::Nack { reason, .. } = nack {
        let words = reason.to_string();
        assert!(words.contains(TEST_SHOP_ID), "{words}");
        assert!(
            words.contains(
                &other_id
                    .iter()
                    .map(|b| format!("{b:02x}"))
                    .collect::<String>()
            ),
            "{words}"
        );
    }
    assert_eq!(p.calibration(), Some(signed.as_slice()));

    // Unsigned again, now with a calibration loaded: refused, the old one stays.
    assert_eq!(
        upload(&mut p, &unsigned, 3),
        refused(NackReason::Unsigned { probe: id })
    );
    assert_eq!(p.calibration(), Some(signed.as_slice()));

    // One coefficient changed (a byte of the payload's first f64) and the CRC
    // recomputed, as a deliberate edit would: the container is fine, the
    // signature is not.
    let n = unsigned.len();
    for at in [9 + 12, n / 2, n - 6] {
        let mut edited = signed.clone();
        edited[at] ^= 0x01;
        reseal(&mut edited, n);
        assert!(
            split_signature(&edited).is_ok(),
            "byte {at}: a well-formed blob"
        );
        assert_eq!(
            upload(&mut p, &edited, 4),
            refused(NackReason::BadSignature),
            "byte {at}"
        );
        assert_eq!(p.calibration(), Some(signed.as_slice()));
    }

    // The trail: one upload taken, five refused, the loaded one's SHA-256 is
    // `sha256sum`'s, signed and verified, with the host's time.
    let a = audit(&mut p);
    assert_eq!((a.uploads, a.refused), (1, 6));
    let c = a.calibration.unwrap();
    assert_eq!(c.sha256.to_vec(), hex(PROBE_CAL_SHA256));
    assert_eq!(c.signer, Some(id));
    assert!(c.verified);
    assert_eq!(c.upload_time, 1_800_000_000);
    assert_eq!(c.upload_number, 1);
}

#[test]
fn an_unkeyed_probe_loads_any_blob_and_does_not_check_signatures() {
    let mut p = probe(None);
    let info = match p.handle(Request::GetInfo, &mut Fixed) {
        Response::Info(i) => i,
        r => panic!("{r:?}"),
    };
    assert_eq!(info.trusted_key, None);
    let unsigned = fixture("probe.cal");
    assert_eq!(upload(&mut p, &unsigned, 10), COMMITTED);
    let c = audit(&mut p).calibration.unwrap();
    assert_eq!((c.signer, c.verified), (None, false));
    // Another key's signature: taken, unchecked (it says so: verified false).
    let other = signed_by(&unsigned, [7; 32]);
    assert_eq!(upload(&mut p, &other, 11), COMMITTED);
    let a = audit(&mut p);
    let c = a.calibration.unwrap();
    assert!(c.signer.is_some() && !c.verified);
    // Signing does not change which calibration it is.
    assert_eq!(c.sha256.to_vec(), hex(PROBE_CAL_SHA256));
    assert_eq!((a.uploads, a.refused, c.upload_number), (2, 0, 2));
}

#[test]
fn the_audit_trail_survives_a_stream_reset_and_surveys_carry_the_digest() {
    let mut p = probe(Some(test_shop()));
    let sample = RawSample {
        accelerometer: [1000, 2000, 3_000_000],
        magnetometer: [100_000, 200_000, 300_000],
    };
    let digests = |p: &mut ProbeServer<'_, FIR_CAPACITY>, n: usize| {
        let mut out = Vec::new();
        for _ in 0..n {
            for m in p.on_sample(&sample).into_iter().flatten() {
                if let Streamed::Survey(s) = m {
                    out.push(s.digest());
                }
            }
        }
        out
    };
    let start = Request::StartStream {
        kind: StreamKind::Survey,
        decimation: 1,
    };
    assert_eq!(
        p.handle(start.clone(), &mut Fixed),
        Response::Ack(Command::StartStream)
    );
    // No calibration: no digest.
    let before = digests(&mut p, 5);
    assert!(!before.is_empty() && before.iter().all(Option::is_none));
    let thermal = fixture("probe-thermal-signed.cal");
    // Fitted for another probe: commissioned.
    let total = thermal.len() as u16;
    p.handle(Request::BeginCalibration { total }, &mut Fixed);
    for (k, c) in thermal.chunks(LINK_CHUNK).enumerate() {
        p.handle(
            Request::CalibrationChunk {
                offset: (k * LINK_CHUNK) as u16,
                bytes: Chunk::from_slice(c).unwrap(),
            },
            &mut Fixed,
        );
    }
    assert_eq!(
        p.handle(
            Request::CommitCalibration {
                commission: true,
                upload_time: 1_800_000_123
            },
            &mut Fixed
        ),
        COMMITTED
    );
    let trail = audit(&mut p);
    let expected: [u8; 8] = hex(&THERMAL_CAL_SHA256[..16]).try_into().unwrap();
    let c = trail.calibration.unwrap();
    assert_eq!(c.sha256.to_vec(), hex(THERMAL_CAL_SHA256));
    assert_eq!(c.upload_seq, 5, "the sample counter at the commit");
    p.set_temperature(Some(60.0));
    let after = digests(&mut p, 200);
    assert!(!after.is_empty(), "settled surveys");
    assert!(after.iter().all(|d| *d == Some(expected)), "{after:?}");
    // Stop and start the stream: the trail and the digest are the same.
    p.handle(Request::StopStream, &mut Fixed);
    assert!(digests(&mut p, 3).is_empty());
    p.handle(start, &mut Fixed);
    let again = digests(&mut p, 150);
    assert!(!again.is_empty() && again.iter().all(|d| *d == Some(expected)));
    assert_eq!(audit(&mut p), trail);
}

/// RFC 8032 §7.1 TEST 1, 2, 3 and SHA(abc): public key, message, signature.
const RFC8032: [(&str, &str, &str); 4] = [
    (
        "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a",
        "",
        "e5564300c360ac729086e2cc806e828a84877f1eb8e5d974d873e065224901555fb8821590a33bacc61e39701cf9b46bd25bf5f0595bbe24655141438e7a100b",
    ),
    (
        "3d4017c3e843895a92b70aa74d1b7ebc9c982ccf2ec4968cc0cd55f12af4660c",
        "72",
        "92a009a9f0d4cab8720e820b5f642540a2b27b5416503f8fb3762223ebdb69da085ac1e43e15996e458f3613d0f11d8c387b2eaeb4302aeeb00d291612bb0c00",
    ),
    (
        "fc51cd8e6218a1a38da47ed00230f0580816ed13ba3303ac5deb911548908025",
        "af82",
        "6291d657deec24024827e69c3abe01a30ce548a284743a445e3680d7db5ac3ac18ff9b538d16f290ae67f760984dc6594a7c15e9716ed28dc027beceea1ec40a",
    ),
    (
        "ec172b93ad5e563bf4932c70e1245034c35467ef2efd4d64ebf819683467e2bf",
        "ddaf35a193617abacc417349ae20413112e6fa4e89a97ea20a9eeee64b55d39a2192992a274fc1a836ba3c23a3feebbd454d4423643ce80e2a9ac94fa54ca49f",
        "dc2a4459e7369633a52b1bf277839a00201009a3efbf3ecb69bea2186c26b58909351fc9ac90b3ecfdfbc7c66431e0303dca179c138ac17ad9bef1177331a704",
    ),
];

#[test]
fn the_probe_verifier_accepts_rfc_8032_and_nothing_near_it() {
    for (pk, msg, sig) in RFC8032 {
        let key = TrustedKey::from_bytes(&hex(pk).try_into().unwrap()).unwrap();
        let block = SignatureBlock {
            key_id: key.key_id(),
            signature: hex(sig).try_into().unwrap(),
        };
        let msg = hex(msg);
        assert_eq!(verify(&msg, &block, &key), Ok(()), "vector {pk}");
        for bit in 0..msg.len() * 8 {
            let mut m = msg.clone();
            m[bit / 8] ^= 1 << (bit % 8);
            assert_eq!(verify(&m, &block, &key), Err(SignatureError::Invalid));
        }
        for bit in 0..512 {
            let mut b = block;
            b.signature[bit / 8] ^= 1 << (bit % 8);
            assert_eq!(
                verify(&msg, &b, &key),
                Err(SignatureError::Invalid),
                "bit {bit}"
            );
        }
    }
}

#[test]
fn the_probe_and_host_verifiers_agree_on_the_fixtures_and_on_non_canonical_s() {
    let host_key = mwd_core::blob::signature::PublicKey::from_bytes(
        &hex(TEST_SHOP_PUBLIC).try_into().unwrap(),
    )
    .unwrap();
    for name in ["probe-signed.cal", "probe-thermal-signed.cal"] {
        let signed = fixture(name);
        let (u, block) = split_signature(&signed).unwrap();
        let block = block.unwrap();
        assert_eq!(verify(u, &block, &test_shop()), Ok(()), "{name}");
        assert_eq!(
            mwd_core::blob::signature::verify(u, &block, &host_key),
            Ok(())
        );
        // S + ℓ: the same point equation, a second encoding of the signature.
        // Both refuse it (one blob, one valid signature per key).
        let mut malleated = block;
        let ell = hex("edd3f55c1a631258d69cf7a2def9de1400000000000000000000000000000010");
        let mut carry = 0u16;
        for (s, l) in malleated.signature[32..].iter_mut().zip(&ell) {
            let v = u16::from(*s) + u16::from(*l) + carry;
            *s = v as u8;
            carry = v >> 8;
        }
        assert_eq!(carry, 0, "S + ℓ fits 256 bits");
        assert_eq!(
            verify(u, &malleated, &test_shop()),
            Err(SignatureError::Invalid)
        );
        assert_eq!(
            mwd_core::blob::signature::verify(u, &malleated, &host_key),
            Err(SignatureError::Invalid)
        );
    }
}

#[test]
fn unusable_keys_are_refused_when_provisioned() {
    // The identity (small order), a point of order 2 (y = −1), and y = 2 (no
    // curve point).
    let mut identity = [0u8; 32];
    identity[0] = 1;
    let mut minus_one = [0xFFu8; 32];
    minus_one[0] = 0xEC;
    minus_one[31] = 0x7F;
    let mut off = [0u8; 32];
    off[0] = 2;
    for k in [identity, minus_one, off] {
        assert_eq!(
            TrustedKey::from_bytes(&k),
            Err(SignatureError::BadPublicKey),
            "{k:02x?}"
        );
    }
    assert_eq!(test_shop().key_id().to_vec(), hex(TEST_SHOP_ID));
}
