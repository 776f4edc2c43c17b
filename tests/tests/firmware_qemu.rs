//! The probe firmware (`crates/mwd-probe-fw`) booted in QEMU (`mps2-an386`,
//! Cortex-M4F). Its simulated sensors drift with temperature (the built-in truth is
//! `fixtures/thermal-truth.toml`). A temperature model made the technician's way
//! on the host emulator (the same truth: oven captures at three temperatures, one
//! fit of the three files) is uploaded over the emulated UART in chunks; the
//! firmware's oven is set between the plateaus; it streams raw counts and its own
//! surveys at known orientations, and its surveys are checked against the host's
//! computation on the same counts and temperatures (the same pipeline and
//! temperature model in f32, as `mwd_probe` evaluates it: parity within f32
//! rounding) and against the orientation (the Table 1 accuracy). A corrupted blob
//! and a blob for another probe are refused and the old calibration stays.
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

use mwd_acceptance::{binary, fixtures, Emulator};
use mwd_calib_cli::probe_link::HostLink;
use mwd_core::blob::{Calibration, ProbeCalibration};
use mwd_core::pipeline::{PipelineState, ProbePipeline};
use mwd_core::{angle_difference, Survey};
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

/// The oven temperature the firmware streams at: between the plateaus.
const STREAM_C: f32 = 100.0;

#[test]
fn firmware_in_qemu_matches_the_host() {
    if !mwd_acceptance::qemu::available("firmware_in_qemu_matches_the_host") {
        return;
    }
    // A temperature model for the firmware's probe (serial QEMU-1), made the
    // technician's way on the host emulator with the same truth: the stand at
    // three oven temperatures, one fit.
    let tmp = tempfile::tempdir().unwrap();
    let cal = tmp.path().join("probe.cal");
    let mut stands = Vec::new();
    {
        let truth = fixtures().join("thermal-truth.toml");
        let emu = Emulator::start(&[
            "--truth",
            truth.to_str().unwrap(),
            "--serial",
            "QEMU-1",
            "--speed",
            "20",
            "--seed",
            "9",
            "--max-seconds",
            "300",
        ]);
        for t in ["20", "75", "130"] {
            let stand = tmp.path().join(format!("stand-{t}.csv"));
            calib(&["probe", "--port", &emu.port, "oven", "--temp", t]);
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
            stands.push(stand);
        }
    }
    let s: Vec<&str> = stands.iter().map(|p| p.to_str().unwrap()).collect();
    calib(&[
        "fit",
        s[0],
        s[1],
        s[2],
        "-o",
        cal.to_str().unwrap(),
        "--fit-time",
        "2026-12-18T12:00:00Z",
    ]);
    let blob = std::fs::read(&cal).unwrap();
    let decoded = Calibration::decode(&blob).unwrap();
    assert_eq!(decoded.probe_id, "QEMU-1");
    assert!(decoded.model.range().is_some(), "a temperature model");

    let fw = mwd_acceptance::qemu::boot();
    let (pty, log) = (fw.pty.clone(), fw.log.clone());

    // The probe's settings, as the host computes with them.
    let config = ProbeConfig::default();
    let mut link = HostLink::open(&pty, 115_200, Duration::from_millis(2000), 5).unwrap();
    let info = |link: &mut HostLink| match link.request(&Request::GetInfo).unwrap() {
        Response::Info(i) => i,
        r => panic!("{r:?}"),
    };
    let i = info(&mut link);
    assert!(
        i.firmware.starts_with("mwd-probe-fw")
            && i.protocol == 3
            && i.serial == "QEMU-1"
            && i.calibration.is_none()
            && i.temperature_centi_c == Some(2500)
            && usize::from(i.fir_taps) == config.fir_taps().unwrap()
            && f64::from(i.sample_rate_hz) == config.sample_rate_hz(),
        "{i:?}"
    );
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
    // So is another probe's (the fixture's is fitted for FIXTURE-001).
    let other = std::fs::read(fixtures().join("probe.cal")).unwrap();
    assert_eq!(
        link.upload_blob(&other, false).unwrap(),
        Response::Nack {
            command: Command::CommitCalibration,
            reason: NackReason::ProbeMismatch
        }
    );
    assert_eq!(link.download_blob().unwrap(), blob);
    let c = info(&mut link).calibration.unwrap();
    assert!(
        c.probe_id == "QEMU-1" && !c.commissioned && c.range.is_some(),
        "{c:?}"
    );

    // The oven between the plateaus.
    assert_eq!(
        link.request(&Request::SetTemperature {
            temp_c: STREAM_C,
            rate_c_per_min: 0.0
        })
        .unwrap(),
        Response::Ack(Command::SetTemperature)
    );

    // The host's computation: the same pipeline and temperature model, in f32,
    // from the same blob, evaluated as the probe evaluates it.
    let probe_cal = ProbeCalibration::decode(&blob).unwrap();
    let (lg, lb) = config.calibrated_limits.build("calibrated").unwrap();
    let mut parity = 0.0_f64;
    let mut worst = (0.0_f64, 0.0_f64);
    let mut compared = 0;
    // The simulated probe's field (fixtures/thermal-truth.toml), as the QC reference.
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
        // The model at the probe's reading, as the probe evaluated it (once: the
        // oven holds its temperature, checked on every raw sample below).
        let correction = mwd_probe::correction::correction(&probe_cal.at(STREAM_C).0);
        let mut state = PipelineState::new();
        let mut host = ProbePipeline::<f32, FIR_CAPACITY>::new(
            &mut state,
            correction,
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
                    let t = mwd_probe::centi_to_c(r.temperature_centi_c.unwrap());
                    assert_eq!(t, STREAM_C, "the oven's temperature");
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
                        assert_eq!(s.temperature_centi_c, Some(10_000));
                        let d = [
                            (h.inclination - s.inc).abs(),
                            angle_difference(h.azimuth.unwrap(), s.azi.unwrap()).abs(),
                            angle_difference(h.gravity_toolface.unwrap(), s.gtf.unwrap()).abs(),
                            (h.dip - s.dip).abs(),
                        ];
                        parity = d.iter().fold(parity, |m, x| m.max(f64::from(*x)));
                        let host_qc = mwd_core::Qc::check(&h, &reference, &config.qc_limits);
                        assert_eq!(
                            s.qc,
                            QcFlags(QcFlags::from_qc(&host_qc).0 | QcFlags::TEMP_CHECKED),
                            "QC as the host's, the temperature inside the range"
                        );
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
    eprintln!("firmware vs host parity over {compared} surveys at {STREAM_C} °C (temperature model 20…130 °C): max difference {parity:.2e}°");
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
