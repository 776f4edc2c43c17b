//! Stalls of the probe's reading loop on the emulator (`mwd-probe-sim --stall`):
//! the ADC keeps two conversions and the rest are lost; the probe counts them in
//! `Info` (`probe info` prints them) and restarts its filters, so the surveys
//! after each gap are unsettled until the filters are full again.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, Emulator};
use mwd_calib_cli::probe::link::HostLink;
use mwd_hal::link::{Request, Response, StreamKind};
use std::time::{Duration, Instant};

fn info(link: &mut HostLink) -> mwd_hal::link::ProbeInfo {
    match link.request(&Request::GetInfo).unwrap() {
        Response::Info(i) => i,
        other => panic!("{other:?}"),
    }
}

/// A stall of 500 conversions every 8 simulated seconds: 498 lost each time.
#[test]
fn stalls_are_counted_and_no_settled_survey_spans_one() {
    let emu = Emulator::start(&["--speed", "10", "--max-seconds", "60", "--stall", "8:500"]);
    let mut link = HostLink::open(&emu.port, 115_200, Duration::from_millis(2000), 5).unwrap();
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::Survey,
        decimation: 1,
    })
    .unwrap();
    // Settled → unsettled transitions in the stream, and the seq of each.
    let mut last_settled = false;
    let mut restarts = 0;
    let mut settled_runs = Vec::new();
    let mut run = 0u32;
    let until = Instant::now() + Duration::from_secs(30);
    while restarts < 3 && Instant::now() < until {
        if let Some(Response::Survey(s)) = link
            .receive(Instant::now() + Duration::from_secs(2))
            .unwrap()
        {
            if last_settled && !s.settled {
                restarts += 1;
                settled_runs.push(run);
                run = 0;
            }
            run += u32::from(s.settled);
            last_settled = s.settled;
        }
    }
    link.expect_ack(&Request::StopStream).unwrap();
    assert!(restarts >= 3, "{restarts} restarts seen");
    let i = info(&mut link);
    assert!(i.gaps >= 3, "{i:?}");
    assert_eq!(i.missed_conversions, 498 * i.gaps, "{i:?}");
    // Between two stalls (8 s, 160 blocks) at most 160 − 117 settled surveys:
    // none of them holds data from before a gap.
    for r in &settled_runs[1..] {
        assert!(*r <= 160 - 117 + 1, "{settled_runs:?}");
    }
    // The host prints the count.
    drop(link);
    let out = std::process::Command::new(binary("mwd-calib"))
        .args(["probe", "--port", &emu.port, "info"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        text.contains("conversions missed in")
            && text.contains(" gaps (the filters restart across each)"),
        "{text}{err}"
    );
}

/// A stall the emulator cannot make is refused at start-up, saying why.
#[test]
fn a_bad_stall_is_refused() {
    for bad in ["8", "0:10", "8:0", "x:5", "8:-1"] {
        let out = std::process::Command::new(binary("mwd-probe-sim"))
            .args(["--max-seconds", "1", "--stall", bad])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{bad}: accepted");
        assert!(err.contains(&format!("--stall '{bad}'")), "{bad}: {err}");
    }
}
