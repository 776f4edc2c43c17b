//! Signed blobs: the block's form, the Ed25519 verifier against RFC 8032's
//! test vectors and against blobs signed by Python's `cryptography`
//! (fixtures/sign_blob.py), and tampering.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::blob::signature::{
    append_signature, calibration_digest, key_id, verify, PublicKey, SignatureError, BLOCK_LEN,
};
use mwd_core::blob::{
    split_signature, BlobError, Calibration, ProbeCalibration, SignatureBlock, MAX_BLOB_LEN,
};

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

fn test_shop() -> PublicKey {
    PublicKey::from_bytes(&hex(TEST_SHOP_PUBLIC).try_into().unwrap()).unwrap()
}

/// RFC 8032 §7.1: TEST 1, 2, 3 and SHA(abc) (public key, message, signature).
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
fn the_verifier_accepts_the_rfc_8032_vectors_and_nothing_near_them() {
    for (pk, msg, sig) in RFC8032 {
        let key = PublicKey::from_bytes(&hex(pk).try_into().unwrap()).unwrap();
        let block = SignatureBlock {
            key_id: key.key_id(),
            signature: hex(sig).try_into().unwrap(),
        };
        let msg = hex(msg);
        assert_eq!(verify(&msg, &block, &key), Ok(()), "vector {pk}");
        // Another message: one byte more, or one bit flipped.
        let mut longer = msg.clone();
        longer.push(0);
        assert_eq!(verify(&longer, &block, &key), Err(SignatureError::Invalid));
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
    // Every vector's signature under another vector's key (its id set to match).
    let key = PublicKey::from_bytes(&hex(RFC8032[1].0).try_into().unwrap()).unwrap();
    let block = SignatureBlock {
        key_id: key.key_id(),
        signature: hex(RFC8032[0].2).try_into().unwrap(),
    };
    assert_eq!(verify(&[], &block, &key), Err(SignatureError::Invalid));
}

#[test]
fn key_ids_are_the_first_8_bytes_of_the_keys_sha256() {
    // sha256(bytes.fromhex(RFC 8032 TEST 1 public key))[:8], by Python's hashlib.
    let pk: [u8; 32] = hex(RFC8032[0].0).try_into().unwrap();
    assert_eq!(key_id(&pk).to_vec(), hex("21fe31dfa154a261"));
    assert_eq!(test_shop().key_id().to_vec(), hex("907f511218300225"));
}

#[test]
fn unusable_public_keys_are_refused() {
    // The identity point (small order): anyone could sign for it.
    let mut identity = [0u8; 32];
    identity[0] = 1;
    assert_eq!(
        PublicKey::from_bytes(&identity),
        Err(SignatureError::BadPublicKey)
    );
    // y = 2 is not on the curve.
    let mut off = [0u8; 32];
    off[0] = 2;
    assert_eq!(
        PublicKey::from_bytes(&off),
        Err(SignatureError::BadPublicKey)
    );
}

#[test]
fn python_signed_blobs_split_decode_and_verify() {
    for (unsigned_name, signed_name, digest) in [
        ("probe.cal", "probe-signed.cal", "f4e80dec0da69d99"),
        (
            "probe-thermal.cal",
            "probe-thermal-signed.cal",
            "5545d9b82d61b6a1",
        ),
    ] {
        let unsigned = fixture(unsigned_name);
        let signed = fixture(signed_name);
        assert_eq!(signed.len(), unsigned.len() + BLOCK_LEN);
        let (u, block) = split_signature(&signed).unwrap();
        assert_eq!(
            u,
            unsigned.as_slice(),
            "{signed_name}: the unsigned blob unchanged"
        );
        let block = block.expect("signed");
        assert_eq!(block.key_id, test_shop().key_id());
        assert_eq!(verify(u, &block, &test_shop()), Ok(()));
        // The block's bytes are what was appended.
        assert_eq!(block.to_bytes().as_slice(), &signed[unsigned.len()..]);
        // The digest (by Python's hashlib) does not change with signing.
        assert_eq!(calibration_digest(u).to_vec(), hex(digest));
        assert_eq!(
            split_signature(&unsigned).unwrap(),
            (unsigned.as_slice(), None)
        );
        // Both decoders read the signed blob as the unsigned one.
        assert_eq!(Calibration::decode(&signed), Calibration::decode(&unsigned));
        assert!(Calibration::decode(&signed).is_ok());
        assert_eq!(
            ProbeCalibration::decode(&signed),
            ProbeCalibration::decode(&unsigned)
        );
        // Appending the same block again makes the Python file.
        let mut buf = [0u8; MAX_BLOB_LEN];
        buf[..unsigned.len()].copy_from_slice(&unsigned);
        let n = append_signature(&mut buf, unsigned.len(), &block).unwrap();
        assert_eq!(&buf[..n], signed.as_slice());
        // But not to a signed blob.
        assert_eq!(
            append_signature(&mut buf, n, &block),
            Err(BlobError::MultipleSignatures)
        );
    }
}

/// Recomputes the CRC of an unsigned blob of `len` bytes at the start of `b`.
fn reseal(b: &mut [u8], len: usize) {
    let crc = mwd_core::blob::crc32(&b[..len - 4]);
    b[len - 4..len].copy_from_slice(&crc.to_le_bytes());
}

/// Every flipped bit is caught: in the unsigned blob with its CRC recomputed (an
/// edit made on purpose) the signature fails, or the container refuses it; in the
/// block, its form, the key id or the signature fails.
#[test]
fn every_flipped_bit_fails_verification() {
    let signed = fixture("probe-signed.cal");
    let n = signed.len() - BLOCK_LEN;
    let key = test_shop();
    for bit in 0..signed.len() * 8 {
        let mut b = signed.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        let byte = bit / 8;
        if byte < n - 4 {
            reseal(&mut b, n);
        }
        match split_signature(&b) {
            Err(_) => assert!(
                byte < 8 || byte >= n - 4,
                "byte {byte}: refused before verify"
            ),
            Ok((u, Some(block))) => {
                let r = verify(u, &block, &key);
                if (n + 6..n + 14).contains(&byte) {
                    assert!(
                        matches!(r, Err(SignatureError::OtherKey { .. })),
                        "byte {byte}"
                    );
                } else {
                    assert_eq!(r, Err(SignatureError::Invalid), "byte {byte}");
                }
            }
            Ok((_, None)) => panic!("byte {byte}: the block vanished"),
        }
    }
}

#[test]
fn malformed_blocks_are_refused_with_their_own_errors() {
    let signed = fixture("probe-signed.cal");
    let n = signed.len() - BLOCK_LEN;
    // Every truncation of the block: 1–3 bytes are not a tag (trailing bytes),
    // 4–77 are a truncated block.
    for cut in 1..BLOCK_LEN {
        let b = &signed[..n + cut];
        let e = split_signature(b).unwrap_err();
        if cut < 4 {
            assert!(matches!(e, BlobError::TrailingBytes { .. }), "{cut}: {e:?}");
        } else {
            assert_eq!(
                e,
                BlobError::SignatureTruncated {
                    needed: BLOCK_LEN,
                    found: cut
                }
            );
        }
        assert_eq!(Calibration::decode(b).unwrap_err(), e);
        assert_eq!(ProbeCalibration::decode(b).unwrap_err(), e);
    }
    // Two blocks.
    let mut two = signed.clone();
    two.extend_from_slice(&signed[n..]);
    assert_eq!(split_signature(&two), Err(BlobError::MultipleSignatures));
    assert_eq!(
        Calibration::decode(&two),
        Err(BlobError::MultipleSignatures)
    );
    // Garbage after the block.
    let mut garbage = signed.clone();
    garbage.push(0);
    assert_eq!(
        split_signature(&garbage),
        Err(BlobError::TrailingBytes {
            expected: signed.len(),
            found: signed.len() + 1
        })
    );
    // An unknown algorithm.
    let mut alg = signed.clone();
    alg[n + 4] = 2;
    assert_eq!(
        split_signature(&alg),
        Err(BlobError::UnknownSignatureAlgorithm(2))
    );
    // A signed blob over the size limit is refused before anything else.
    let mut big = signed.clone();
    big.resize(MAX_BLOB_LEN + 1, 0);
    assert!(matches!(
        split_signature(&big),
        Err(BlobError::Oversized { .. })
    ));
}

#[test]
fn the_block_does_not_hide_a_bad_crc() {
    let mut signed = fixture("probe-signed.cal");
    signed[20] ^= 1;
    assert!(matches!(
        split_signature(&signed),
        Err(BlobError::BadCrc { .. })
    ));
}
