//! The probe firmware in QEMU (`mps2-an386`, whose CMSDK watchdog QEMU models)
//! resets itself when its serve loop stalls, when it panics and when it faults,
//! and says why after the boot.
//!
//! The image is the serving image built with the test-only feature
//! `fault-on-ping`: a `Ping` with nonce 1 makes its serve loop spin without
//! feeding the watchdog (interrupts still served, so DRDY keeps counting), nonce 2
//! panics, nonce 3 executes an undefined instruction (a HardFault). The
//! watchdog's first timeout raises the NMI (the firmware records the watchdog as
//! the reason in its no-init RAM word), its second resets the machine; the panic
//! and HardFault handlers record theirs and request a system reset. Each time
//! the rebooted probe's `Info` names the reason. Before the stall the probe
//! streams; during it nothing arrives; after it the probe has started again (its
//! sample counter is back near zero and the stream is off, as at any boot).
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
use mwd_hal::link::{ProbeInfo, Request, ResetReason, Response, StreamKind};
use std::time::{Duration, Instant};

fn info(link: &mut HostLink) -> ProbeInfo {
    match link.request(&Request::GetInfo).unwrap() {
        Response::Info(i) => i,
        r => panic!("{r:?}"),
    }
}

/// `Info`, once the probe answers again (within 20 s).
fn answer_again(link: &mut HostLink, after: &str) -> ProbeInfo {
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until {
        if let Ok(Response::Info(i)) = link.request(&Request::GetInfo) {
            return i;
        }
    }
    panic!("no answer within 20 s of {after}");
}

fn seq_of(m: &Response) -> Option<u32> {
    match m {
        Response::Raw(r) => Some(r.seq),
        Response::Survey(s) => Some(s.seq),
        _ => None,
    }
}

#[test]
fn stalls_panics_and_faults_reset_the_probe_which_says_why() {
    if !mwd_acceptance::qemu::available("stalls_panics_and_faults_reset_the_probe_which_says_why") {
        return;
    }
    let elf = mwd_acceptance::qemu::firmware_with(&["fault-on-ping"]);
    let fw = mwd_acceptance::qemu::boot_image(&elf, &[]);
    let mut link = HostLink::open(&fw.pty, 115_200, Duration::from_millis(2000), 5).unwrap();
    let before = info(&mut link);
    assert_eq!(before.reset_reason, ResetReason::PowerOn, "{before:?}");

    // Streaming, for 3 s: longer than the watchdog's timeout, so a loop that
    // serves feeds it in time.
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::Raw,
        decimation: 1,
    })
    .unwrap();
    let mut last_seq = None;
    let until = Instant::now() + Duration::from_secs(3);
    while let Some(m) = link.receive(until).unwrap() {
        last_seq = seq_of(&m).or(last_seq);
    }
    let last_seq = last_seq.expect("no stream before the stall");
    assert!(
        last_seq >= 40,
        "3 s of a 20 Hz stream reached seq {last_seq}"
    );

    // The stall: no answer, and the stream stops.
    link.send(&Request::Ping { nonce: 1 }).unwrap();
    let stalled_at = Instant::now();
    let mut after_ping = 0;
    let until = stalled_at + Duration::from_millis(700);
    while let Some(m) = link.receive(until).unwrap() {
        after_ping += usize::from(seq_of(&m).is_some());
        assert!(
            !matches!(m, Response::Pong { .. }),
            "the stalled loop answered the Ping"
        );
    }
    // A frame or two may have been in the queue when the loop stopped.
    assert!(
        after_ping <= 2,
        "{after_ping} stream frames after the stall"
    );

    // Rebooted by the watchdog (two timeouts: NMI, then the reset), with the reason.
    let rebooted = answer_again(&mut link, "the stall");
    eprintln!(
        "watchdog reset: answered again {:.1} s after the stalling Ping; Info: {:?}",
        stalled_at.elapsed().as_secs_f64(),
        rebooted.reset_reason
    );
    assert_eq!(rebooted.reset_reason, ResetReason::Watchdog, "{rebooted:?}");
    // A new boot: the stream is off and the sample counter started again.
    link.drain(Duration::from_millis(300)).unwrap();
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::Raw,
        decimation: 1,
    })
    .unwrap();
    let until = Instant::now() + Duration::from_secs(3);
    let mut seq = None;
    while seq.is_none() {
        let Some(m) = link.receive(until).unwrap() else {
            break;
        };
        seq = seq_of(&m);
    }
    let seq = seq.expect("no stream after the reboot");
    assert!(
        seq < last_seq,
        "seq {seq} after the reboot, {last_seq} before the stall: the probe did not start again"
    );

    // A panic, then a HardFault: each resets the probe at once, and says so.
    for (nonce, reason) in [(2, ResetReason::Panic), (3, ResetReason::HardFault)] {
        link.drain(Duration::from_millis(300)).unwrap();
        link.send(&Request::Ping { nonce }).unwrap();
        let i = answer_again(&mut link, &format!("the Ping with nonce {nonce}"));
        assert_eq!(i.reset_reason, reason, "{i:?}");
    }
    // And a Ping it is not asked to fail on is answered.
    assert_eq!(
        link.request(&Request::Ping { nonce: 7 }).unwrap(),
        Response::Pong { nonce: 7 }
    );
}
