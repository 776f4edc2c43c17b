//! Bounded fuzzing of the blob decoder (`Calibration::decode`), run by `cargo test`:
//! the seed corpus `fixtures/fuzz/blob/` (made by `fixtures/fuzz/make_corpus.py`)
//! first, then 256 random mutations of it. Every input is refused with an error that
//! says something, or accepted and re-encodes to the very same bytes (a version-1
//! blob, which is re-encoded as version 2, to one that decodes to the same
//! calibration).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::blob::Calibration;
use proptest::prelude::*;

include!("../../../fixtures/fuzz/mutate.rs");

/// Checks one input's outcome; true when it was accepted.
fn check(bytes: &[u8]) -> Result<bool, TestCaseError> {
    match Calibration::decode(bytes) {
        Ok(cal) => {
            let again = cal
                .to_bytes()
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            if Calibration::version_of(bytes) == Some(1) {
                let back =
                    Calibration::decode(&again).map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(back, cal, "a version-1 blob changes when re-encoded");
            } else {
                prop_assert_eq!(again.as_slice(), bytes, "accepted but re-encodes otherwise");
            }
            Ok(true)
        }
        Err(e) => {
            prop_assert!(!e.to_string().is_empty(), "{:?} has no message", e);
            Ok(false)
        }
    }
}

#[test]
fn the_blob_corpus_is_refused_except_its_valid_files() {
    for (name, bytes) in corpus("blob") {
        let accepted = check(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        let valid = name.starts_with("valid-") || name == "v1-probe.cal";
        assert_eq!(accepted, valid, "{name}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(fuzz_cases()))]

    #[test]
    fn mutated_blobs_are_refused_or_re_encode_identically(
        pick in any::<usize>(),
        edits in proptest::collection::vec(mutation(), 1..6),
    ) {
        check(&mutated("blob", pick, &edits))?;
    }
}
