//! The probe firmware (`crates/mwd-probe-fw`) booted in QEMU (`mps2-an386`,
//! Cortex-M4F): a blob made by `mwd-calib` is uploaded over the emulated UART, the
//! firmware streams raw counts and its own surveys at known orientations, and its
//! surveys are checked against the host's computation on the same counts (parity
//! within f32 rounding) and against the orientation (Table 1 accuracy). A corrupted
//! blob is refused and the old calibration stays.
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
use mwd_calib_cli::probe_link::HostLink;
use mwd_core::blob::Calibration;
use mwd_core::pipeline::{PipelineState, ProbePipeline};
use mwd_core::{angle_difference, ProbeCorrection, Survey};
use mwd_hal::link::{BlobFault, Command, NackReason, QcFlags, Request, Response, StreamKind};
use mwd_probe::{ProbeConfig, FIR_CAPACITY};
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
                && i.calibration.is_none()
                && usize::from(i.fir_taps) == config.fir_taps().unwrap()
                && f64::from(i.sample_rate_hz) == config.sample_rate_hz(),
            "{i:?}"
        ),
        r => panic!("{r:?}"),
    }
    assert_eq!(
        link.upload_blob(&blob, false).unwrap(),
        Response::Ack(Command::CommitCalibration)
    );
    assert_eq!(link.download_blob().unwrap(), blob);
    // A corrupted blob is refused by the firmware; the old calibration stays.
    let mut bad = blob.clone();
    bad[40] ^= 0x08;
    assert_eq!(
        link.upload_blob(&bad, false).unwrap(),
        Response::Nack {
            command: Command::CommitCalibration,
            reason: NackReason::BadBlob(BlobFault::Crc)
        }
    );
    assert_eq!(link.download_blob().unwrap(), blob);

    // The host's computation: the same pipeline, in f32, from the same blob.
    let model = Calibration::decode(&blob)
        .unwrap()
        .model
        .constant()
        .unwrap()
        .cast::<f32>();
    let (lg, lb) = config.calibrated_limits.build("calibrated").unwrap();
    let mut parity = 0.0_f64;
    let mut worst = (0.0_f64, 0.0_f64);
    let mut compared = 0;
    // The simulated probe's field (fixtures/table1-truth.toml), as the QC reference.
    let reference = mwd_core::ReferenceField::new(1.0_f32, Some(53_650.0), Some(57.16)).unwrap();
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
        let mut state = PipelineState::new();
        let mut host = ProbePipeline::<f32, FIR_CAPACITY>::new(
            &mut state,
            ProbeCorrection::new(&model),
            config.fir_coefficients().unwrap(),
            lg,
            lb,
        );
        let mut seen = 0;
        let mut pending_host: Option<(u32, Survey<f32>)> = None;
        let until = Instant::now() + Duration::from_secs(30);
        while seen < 125 && Instant::now() < until {
            match link
                .receive(Instant::now() + Duration::from_secs(2))
                .unwrap()
            {
                Some(Response::Raw(r)) => {
                    let [a, b, c, d, e, f] = r.counts.map(|v| v as f32);
                    let out = host
                        .push(mwd_core::Vec3::new(a, b, c), mwd_core::Vec3::new(d, e, f))
                        .unwrap();
                    pending_host = Survey::from_vectors(out.gravity, out.field)
                        .ok()
                        .map(|s| (r.seq, s));
                    seen += 1;
                }
                Some(Response::Survey(s)) => {
                    // After N shared samples both FIR histories hold the same data.
                    if let (Some((seq, h)), true) = (pending_host, seen > FIR_CAPACITY) {
                        assert_eq!(seq, s.seq);
                        let d = [
                            (h.inclination - s.inc).abs(),
                            angle_difference(h.azimuth.unwrap(), s.azi.unwrap()).abs(),
                            angle_difference(h.gravity_toolface.unwrap(), s.gtf.unwrap()).abs(),
                            (h.dip - s.dip).abs(),
                        ];
                        parity = d.iter().fold(parity, |m, x| m.max(f64::from(*x)));
                        let host_qc = mwd_core::Qc::check(&h, &reference, &config.qc_limits);
                        assert_eq!(s.qc, QcFlags::from_qc(&host_qc), "QC as the host's");
                        assert!(s.qc.pass(), "{s:?}");
                        worst.0 = worst.0.max(f64::from((s.inc - inc).abs()));
                        worst.1 = worst
                            .1
                            .max(f64::from(angle_difference(s.azi.unwrap(), azi).abs()));
                        compared += 1;
                    }
                }
                _ => {}
            }
        }
        link.request(&Request::StopStream).unwrap();
        link.drain(Duration::from_millis(100)).unwrap();
    }
    let lines = log.lock().unwrap().clone();
    eprintln!("firmware vs host parity over {compared} surveys: max difference {parity:.2e}°");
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
    assert!(compared >= 20, "only {compared} surveys compared");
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
