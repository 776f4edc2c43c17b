//! Bounded fuzzing of the link decoder (`FrameDecoder`), run by `cargo test`: the
//! seed corpus `fixtures/fuzz/link/` (byte streams made by
//! `fixtures/fuzz/make_corpus.py`, an independent encoder of the frame layout) first,
//! then 256 random mutations of it. Every frame is dropped with an error that says
//! something, or decoded to a request that re-encodes to the very same frame bytes;
//! after any stream, a valid frame is still decoded.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_hal::link::{encode_frame, FrameDecoder, FrameError, Request, MAX_FRAME_LEN};
use proptest::prelude::*;

include!("../../../fixtures/fuzz/mutate.rs");

/// Feeds `stream`, checks every frame's outcome; returns (accepted, dropped).
fn check(stream: &[u8]) -> Result<(usize, usize), TestCaseError> {
    let mut d = FrameDecoder::new();
    let mut frame = Vec::new();
    let (mut ok, mut bad) = (0, 0);
    for &b in stream {
        let got = d.feed::<Request>(b);
        if b != 0 {
            frame.push(b);
            prop_assert!(got.is_none());
            continue;
        }
        match got {
            None => prop_assert!(
                frame.is_empty(),
                "a frame of {} bytes vanished",
                frame.len()
            ),
            Some(Ok(msg)) => {
                let mut buf = [0u8; MAX_FRAME_LEN + 1];
                let n =
                    encode_frame(&msg, &mut buf).map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(
                    &buf[..n - 1],
                    frame.as_slice(),
                    "{:?} re-encodes otherwise",
                    msg
                );
                ok += 1;
            }
            Some(Err(e)) => {
                prop_assert!(!e.to_string().is_empty());
                prop_assert_eq!(
                    e == FrameError::Oversized,
                    frame.len() > MAX_FRAME_LEN,
                    "{:?} for a frame of {} bytes",
                    e,
                    frame.len()
                );
                bad += 1;
            }
        }
        frame.clear();
    }
    // Whatever came before, a leading delimiter and a valid frame get through.
    let mut buf = [0u8; MAX_FRAME_LEN + 1];
    let n = encode_frame(&Request::Ping { nonce: 7 }, &mut buf).unwrap();
    let mut last = None;
    for &b in std::iter::once(&0).chain(&buf[..n]) {
        if let Some(r) = d.feed::<Request>(b) {
            last = Some(r);
        }
    }
    prop_assert_eq!(last, Some(Ok(Request::Ping { nonce: 7 })));
    Ok((ok, bad))
}

#[test]
fn the_link_corpus_gives_its_valid_frames_and_drops_the_rest() {
    let mut accepted = 0;
    for (name, bytes) in corpus("link") {
        let (ok, bad) = check(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        if name.starts_with("valid-") {
            assert_eq!(bad, 0, "{name}");
            assert!(ok >= 1, "{name}");
        } else if !name.ends_with("-then-valid.bin") {
            assert_eq!(ok, 0, "{name}: {ok} frames accepted");
        }
        accepted += ok;
    }
    // 16 single-request files, the 16 of valid-all, 3 after garbage, a cut frame
    // or an oversized one.
    assert_eq!(accepted, 37);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(fuzz_cases()))]

    #[test]
    fn mutated_link_streams_give_exact_frames_or_errors(
        pick in any::<usize>(),
        edits in proptest::collection::vec(mutation(), 1..6),
    ) {
        check(&mutated("link", pick, &edits))?;
    }
}
