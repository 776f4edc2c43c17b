//! The probe firmware (`crates/mwd-probe-fw`) booted in QEMU (`mps2-an386`,
//! Cortex-M4F): a blob made by `mwd-calib` is uploaded over the emulated UART, the
//! firmware streams raw counts and its own surveys at known orientations, and its
//! surveys are checked against the host's computation (parity within f32
//! rounding) and against the orientation (Table 1 accuracy). A corrupted blob is
//! refused and the old calibration stays.
//!
//! The firmware is DRDY-driven: TIMER0 interrupts at 1000 SPS, and every
//! conversion is linearized and decimated, 50 per 20 Hz sample. Its simulated
//! front end is deterministic (the built-in truth, noise seed 7, one draw per
//! conversion), so the host makes the same conversions: sample `s` ends with
//! conversion `50·s` since boot, which the raw stream shows (every conversion
//! taken, none skipped). A new orientation restarts the decimators at the next
//! block; the first settled survey (111 FIR samples after the decimators' 14
//! priming outputs) tells the host which block that was, and the host's own
//! `ProbeServer`, fed the same conversions from there, must give the same
//! surveys.
//!
//! Needs `qemu-system-arm` (`apt-get install qemu-system-arm`; `.ci/run` installs
//! it; `MWD_QEMU` names another binary). Without it the test is skipped with a notice on the terminal (not hidden by
//! the test harness's capture); with `MWD_REQUIRE_QEMU=1` (CI) a missing QEMU fails.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, Emulator};
use mwd_calib::truth::Truth;
use mwd_calib_cli::probe_link::HostLink;
use mwd_core::pipeline::PipelineState;
use mwd_core::{angle_difference, EarthField};
use mwd_hal::link::{
    BlobBytes, BlobFault, Command, NackReason, Request, Response, StreamKind, Streamed, SurveyMsg,
};
use mwd_hal::FrontEnd;
use mwd_probe::sim::{Disturbance, SimulatedFrontEnd};
use mwd_probe::{Fixed, Positioner, ProbeConfig, ProbeServer, FIR_CAPACITY};
use std::collections::BTreeMap;
use std::process::Command as Process;
use std::time::{Duration, Instant};

fn calib(args: &[&str]) {
    let out = Process::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "mwd-calib {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn firmware_in_qemu_matches_the_host() {
    if !mwd_acceptance::qemu::available("firmware_in_qemu_matches_the_host") {
        return;
    }
    // A calibration for the Table 1 probe, made the technician's way on the host
    // emulator (same truth, same counts): capture, fit.
    let tmp = tempfile::tempdir().unwrap();
    let (stand, cal) = (tmp.path().join("stand.csv"), tmp.path().join("probe.cal"));
    {
        let emu = Emulator::start(&["--speed", "20", "--seed", "9", "--max-seconds", "120"]);
        calib(&[
            "probe",
            "--port",
            &emu.port,
            "capture",
            "--auto-stand",
            "--field-total",
            "53650",
            "--dip",
            "57.16",
            "-o",
            stand.to_str().unwrap(),
        ]);
    }
    calib(&[
        "fit",
        stand.to_str().unwrap(),
        "-o",
        cal.to_str().unwrap(),
        "--probe-id",
        "QEMU-1",
        "--fit-time",
        "2026-12-13T12:00:00Z",
    ]);
    let blob = std::fs::read(&cal).unwrap();

    let fw = mwd_acceptance::qemu::boot();
    let (pty, log) = (fw.pty.clone(), fw.log.clone());

    // The probe's settings, as the host computes with them.
    let config = ProbeConfig::default();
    let mut link = HostLink::open(&pty, 115_200, Duration::from_millis(2000), 5).unwrap();
    match link.request(&Request::GetInfo).unwrap() {
        Response::Info(i) => assert!(
            i.firmware.starts_with("mwd-probe-fw")
                && !i.calibrated
                && usize::from(i.fir_taps) == config.fir_taps().unwrap()
                && f64::from(i.sample_rate_hz) == config.sample_rate_hz(),
            "{i:?}"
        ),
        r => panic!("{r:?}"),
    }
    let mut b = BlobBytes::new();
    b.extend_from_slice(&blob).unwrap();
    assert_eq!(
        link.request(&Request::SetCalibration(b)).unwrap(),
        Response::Ack(Command::SetCalibration)
    );
    let get = |link: &mut HostLink| match link.request(&Request::GetCalibration).unwrap() {
        Response::Calibration(b) => b.to_vec(),
        r => panic!("{r:?}"),
    };
    assert_eq!(get(&mut link), blob);
    // A corrupted blob is refused by the firmware; the old calibration stays.
    let mut bad = blob.clone();
    bad[40] ^= 0x08;
    let mut bb = BlobBytes::new();
    bb.extend_from_slice(&bad).unwrap();
    assert_eq!(
        link.request(&Request::SetCalibration(bb)).unwrap(),
        Response::Nack {
            command: Command::SetCalibration,
            reason: NackReason::BadBlob(BlobFault::Crc)
        }
    );
    assert_eq!(get(&mut link), blob);

    // The firmware's simulated probe, made again on the host: the built-in truth
    // (fixtures/table1-truth.toml), 0.1 mg and 20 nT per conversion, seed 7.
    let truth = Truth::read(&mwd_acceptance::fixtures().join("table1-truth.toml")).unwrap();
    let field = EarthField {
        gravity: truth.field.gravity,
        b_total: truth.field.b_total_nt,
        dip: truth.field.dip_deg,
    };
    let r = 50_u32;
    let settle = 111 + 14;
    let mut parity = 0.0_f64;
    let mut worst = (0.0_f64, 0.0_f64);
    let mut compared = 0;
    let mut raw_checked = 0;
    assert_eq!(
        link.request(&Request::SetReference {
            b_total: 53_650.0,
            dip: 57.16
        })
        .unwrap(),
        Response::Ack(Command::SetReference)
    );
    for (inc, azi, hs) in [(37.0_f32, 211.0_f32, 95.0_f32), (120.0, 30.0, 250.0)] {
        assert_eq!(
            link.request(&Request::SetOrientation { inc, azi, hs })
                .unwrap(),
            Response::Ack(Command::SetOrientation)
        );
        assert_eq!(
            link.request(&Request::StartStream {
                kind: StreamKind::RawAndSurvey,
                decimation: 1
            })
            .unwrap(),
            Response::Ack(Command::StartStream)
        );
        let mut raws: BTreeMap<u32, [i32; 6]> = BTreeMap::new();
        let mut surveys: BTreeMap<u32, SurveyMsg> = BTreeMap::new();
        let until = Instant::now() + Duration::from_secs(40);
        while surveys.values().filter(|s| s.settled).count() < 30 && Instant::now() < until {
            match link
                .receive(Instant::now() + Duration::from_secs(2))
                .unwrap()
            {
                Some(Response::Raw(m)) => {
                    raws.insert(m.seq, m.counts);
                }
                Some(Response::Survey(m)) => {
                    surveys.insert(m.seq, m);
                }
                _ => {}
            }
        }
        link.request(&Request::StopStream).unwrap();
        link.drain(Duration::from_millis(100)).unwrap();
        let first_settled = surveys
            .values()
            .find(|s| s.settled)
            .map(|s| s.seq)
            .expect("no settled survey");
        // The block the orientation arrived in: no survey of its own.
        let b0 = first_settled - settle;
        assert!(
            !surveys.contains_key(&b0),
            "block {b0} restarted the decimators"
        );
        let last = *surveys.keys().last().unwrap();

        // The host: the same probe, fed conversions b0·R + 1 … from a fresh
        // decimator (it restarts at that block boundary).
        let mut fe = SimulatedFrontEnd::new(&truth.model(), field, 1e-4, 20.0, 7).unwrap();
        fe.set_acquisition(1000.0, Disturbance::none()).unwrap();
        for _ in 0..b0 * r {
            fe.read_sample().unwrap();
        }
        assert!(fe.set_orientation(inc, azi, hs));
        let mut state = PipelineState::new();
        let mut host: ProbeServer<FIR_CAPACITY> = ProbeServer::new(&mut state, &config).unwrap();
        let mut b = BlobBytes::new();
        b.extend_from_slice(&blob).unwrap();
        assert_eq!(
            host.handle(Request::SetCalibration(b), &mut Fixed),
            Response::Ack(Command::SetCalibration)
        );
        host.handle(
            Request::SetReference {
                b_total: 53_650.0,
                dip: 57.16,
            },
            &mut Fixed,
        );
        host.handle(
            Request::StartStream {
                kind: StreamKind::RawAndSurvey,
                decimation: 1,
            },
            &mut Fixed,
        );
        for seq in b0 + 1..=last {
            let mut out = [None, None];
            for _ in 0..r {
                out = host.on_conversion(&fe.read_sample().unwrap());
            }
            let [Some(Streamed::Raw(hr)), Some(Streamed::Survey(h))] = out else {
                panic!("host block {seq}: {out:?}");
            };
            // The raw stream carries the block's last conversion: 50·seq since boot.
            if let Some(fw_raw) = raws.get(&seq) {
                assert_eq!(*fw_raw, hr.counts, "conversion {} (block {seq})", seq * r);
                raw_checked += 1;
            }
            let Some(s) = surveys.get(&seq) else {
                continue;
            };
            assert_eq!(s.settled, h.settled, "block {seq}");
            assert_eq!(s.qc, h.qc, "QC as the host's, block {seq}");
            let d = [
                (h.inc - s.inc).abs(),
                angle_difference(h.azi.unwrap(), s.azi.unwrap()).abs(),
                angle_difference(h.gtf.unwrap(), s.gtf.unwrap()).abs(),
                (h.dip - s.dip).abs(),
            ];
            parity = d.iter().fold(parity, |m, x| m.max(f64::from(*x)));
            if s.settled {
                assert!(s.qc.pass(), "{s:?}");
                worst.0 = worst.0.max(f64::from((s.inc - inc).abs()));
                worst.1 = worst
                    .1
                    .max(f64::from(angle_difference(s.azi.unwrap(), azi).abs()));
                compared += 1;
            }
        }
    }
    let lines = log.lock().unwrap().clone();
    eprintln!(
        "firmware vs host parity over {compared} settled surveys ({raw_checked} raw conversions equal): max difference {parity:.2e}°"
    );
    eprintln!(
        "firmware surveys: max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°",
        worst.0, worst.1
    );
    for l in lines
        .iter()
        .filter(|l| l.contains("measure") || l.contains("stack"))
    {
        eprintln!("  {l}");
    }
    assert!(compared >= 40, "only {compared} surveys compared");
    assert!(
        raw_checked >= 40,
        "only {raw_checked} raw conversions compared"
    );
    // Same code, same IEEE single precision, same libm: bit-identical in practice;
    // the bound allows for one f32 ulp at 360° (3e-5°).
    assert!(parity <= 3.1e-5, "parity {parity}");
    assert!(worst.0 <= 0.02 && worst.1 <= 0.10, "{worst:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("serving stack_high_water_bytes=")),
        "{lines:?}"
    );
    drop(fw);
}
