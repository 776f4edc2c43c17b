//! The probe firmware in QEMU keeps sampling while the host stops reading: the
//! link is back-pressured for longer than the pty's buffer and the firmware's
//! transmit queue last, then read again; the sample counter must have advanced at
//! the sample rate (samples kept being taken) and the frames that did not fit are
//! missing (a gap in the sequence numbers), not delayed, and counted (in `Info`).
//!
//! It boots the mps2-an386 build: QEMU's CMSDK UART holds TX full while its pty
//! backend cannot write, so a host
//! that stops reading does back-pressure the firmware, once the kernel's pty
//! buffer (about 23 s of a RawAndSurvey stream at 20 Hz) is full: the pause is
//! 35 s for that reason. (QEMU 7.2's STM32 USART instead blocks the whole
//! emulator in the write until the pty drains, so the netduinoplus2 build
//! cannot show back-pressure: its clock stops with it.)
//!
//! Skipped with a notice without `qemu-system-arm` (`MWD_QEMU` names another
//! binary); `MWD_REQUIRE_QEMU=1` makes a missing QEMU a failure.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_calib_cli::probe::link::HostLink;
use mwd_hal::link::{Request, Response, StreamKind};
use std::time::{Duration, Instant};

fn seq_of(m: &Response) -> Option<u32> {
    match m {
        Response::Raw(r) => Some(r.seq),
        Response::Survey(s) => Some(s.seq),
        _ => None,
    }
}

#[test]
fn firmware_keeps_sampling_while_the_link_is_back_pressured() {
    if !mwd_acceptance::qemu::available("firmware_keeps_sampling_while_the_link_is_back_pressured")
    {
        return;
    }
    let fw = mwd_acceptance::qemu::boot_image(&mwd_acceptance::qemu::firmware_with(&[]), &[]);
    let pty = fw.pty.clone();

    let mut link = HostLink::open(&pty, 115_200, Duration::from_millis(2000), 5).unwrap();
    let rate = match link.request(&Request::GetInfo).unwrap() {
        Response::Info(i) => f64::from(i.sample_rate_hz),
        r => panic!("{r:?}"),
    };
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::RawAndSurvey,
        decimation: 1,
    })
    .unwrap();
    // Before: the stream flows; note the latest sequence number and when.
    let mut before = None;
    let until = Instant::now() + Duration::from_secs(2);
    while let Some(m) = link.receive(until).unwrap() {
        if let Some(s) = seq_of(&m) {
            before = Some((s, Instant::now()));
        }
    }
    let (s0, t0) = before.expect("no stream before the pause");

    // The host stops reading.
    let pause = Duration::from_secs(35);
    std::thread::sleep(pause);

    // Read again: first what was buffered during the pause, until the stream is
    // live (frames arrive at the sample rate, not as fast as they are read).
    let mut seqs = Vec::new();
    let until = Instant::now() + Duration::from_secs(10);
    let mut last_live = None;
    while Instant::now() < until {
        let got = link
            .receive(Instant::now() + Duration::from_millis(500))
            .unwrap();
        let Some(m) = got else { continue };
        if let Some(s) = seq_of(&m) {
            seqs.push(s);
            last_live = Some((s, Instant::now()));
        }
    }
    let (s1, t1) = last_live.expect("no stream after the pause");
    let elapsed = t1.duration_since(t0).as_secs_f64();
    let expected = rate * elapsed;
    let advanced = f64::from(s1.wrapping_sub(s0));
    assert!(
        (advanced - expected).abs() <= 0.1 * expected,
        "seq advanced {advanced} in {elapsed:.1} s at {rate} Hz (expected {expected:.0}): \
         the firmware stopped sampling while the link was back-pressured"
    );
    // Frames were dropped, not delayed: a gap in the sequence numbers.
    let gap = seqs
        .windows(2)
        .map(|w| w[1].wrapping_sub(w[0]))
        .max()
        .unwrap_or(0);
    assert!(gap > 1, "no gap in {} frames after the pause", seqs.len());
    // And counted: `Info` carries the transmit queue's count, at least the
    // frames missing from what was read.
    link.request(&Request::StopStream).unwrap();
    link.drain(Duration::from_millis(200)).unwrap();
    let missing: u32 = seqs
        .windows(2)
        .map(|w| w[1].wrapping_sub(w[0]).saturating_sub(1))
        .sum();
    match link.request(&Request::GetInfo).unwrap() {
        Response::Info(i) => assert!(
            i.dropped_frames > 0 && i.dropped_frames >= missing,
            "Info says {} frames dropped; {missing} sequence numbers are missing",
            i.dropped_frames
        ),
        r => panic!("{r:?}"),
    }
}
