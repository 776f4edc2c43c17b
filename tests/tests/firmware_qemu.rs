//! The probe firmware (`crates/mwd-probe-fw`) booted in QEMU (the STM32F4 board's
//! build on `netduinoplus2`,
//! Cortex-M4F). Its simulated sensors drift with temperature (the built-in truth is
//! `fixtures/thermal-truth.toml`). A temperature model made the technician's way
//! on the host emulator (the same truth: oven captures at three temperatures, one
//! fit of the three files) is uploaded over the emulated UART in chunks; the
//! firmware's oven is set between the plateaus; it streams raw counts and its own
//! surveys at known orientations, and its surveys are checked against the host's
//! computation (parity within f32 rounding) and against the orientation (the
//! Table 1 accuracy). The firmware is keyed with the published test key
//! (`fixtures/test-shop.pub`): the fitted blob is refused unsigned and
//! loaded once `mwd-calib sign` signed it; a corrupted blob, an edited one with its
//! CRC recomputed and a blob for another probe are refused and the old calibration
//! stays; every survey carries the calibration digest `sha256sum` gives for the
//! unsigned blob, and the audit trail its whole SHA-256.
//!
//! The firmware is DRDY-driven: TIMER0 interrupts at 1000 SPS, and every
//! conversion is linearized and decimated, 50 per 20 Hz sample. Its simulated
//! front end is deterministic (the built-in drifting truth at the oven's
//! temperature, noise seed 7, one draw per conversion), so the host makes the
//! same conversions: sample `s` ends with conversion `50·s` since boot, which the
//! raw stream shows (every conversion taken, none skipped). A new orientation
//! restarts the decimators at the next block; the first settled survey (111 FIR
//! samples after the decimators' 14 priming outputs) tells the host which block
//! that was, and the host's own `ProbeServer` (the same blob, the same
//! temperature readings), fed the same conversions from there, must give the same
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

use mwd_acceptance::{binary, fixtures, Emulator};
use mwd_calib::sim::thermal_truth::ThermalTruth;
use mwd_calib_cli::probe::link::HostLink;
use mwd_core::blob::Calibration;
use mwd_core::pipeline::PipelineState;
use mwd_core::{angle_difference, EarthField};
use mwd_hal::link::{
    BlobFault, Command, NackReason, QcFlags, Request, Response, StreamKind, Streamed, SurveyMsg,
};
use mwd_hal::FrontEnd;
use mwd_probe::sim::{Disturbance, SimulatedFrontEnd, TemperatureProfile};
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

/// The oven temperature the firmware streams at: between the plateaus.
const STREAM_C: f32 = 100.0;

/// The firmware's simulated probe, made again on the host: the drifting truth
/// (fixtures/thermal-truth.toml) with its field, 0.1 mg and 20 nT per conversion,
/// seed 7, 1000 SPS, in an oven held at STREAM_C. (The firmware's oven is at 25 °C
/// from boot until it is set, which happens before any block compared, and the
/// model changes only at a temperature step, so the host may hold STREAM_C from
/// the start.)
fn firmware_probe(thermal: &ThermalTruth) -> SimulatedFrontEnd {
    let field = EarthField {
        gravity: thermal.field.gravity,
        b_total: thermal.field.b_total_nt,
        dip: thermal.field.dip_deg,
    };
    let mid = thermal.at(thermal.model.range.mid());
    let mut fe = SimulatedFrontEnd::new(&mid.model(), field, 1e-4, 20.0, 7).unwrap();
    fe.set_acquisition(1000.0, Disturbance::none()).unwrap();
    fe.set_thermal_truth(Box::leak(Box::new(thermal.model)))
        .unwrap();
    fe.set_oven(TemperatureProfile::constant(f64::from(STREAM_C)).unwrap());
    fe
}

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
    let unsigned = std::fs::read(&cal).unwrap();
    let signed_path = tmp.path().join("probe-signed.cal");
    let shop = fixtures().join("test-shop.key");
    calib(&[
        "sign",
        cal.to_str().unwrap(),
        "--key",
        shop.to_str().unwrap(),
        "-o",
        signed_path.to_str().unwrap(),
    ]);
    let blob = std::fs::read(&signed_path).unwrap();
    // The unsigned blob's SHA-256 by coreutils, not by the code under test.
    let sha256sum = Process::new("sha256sum").arg(&cal).output().unwrap();
    let sha256_hex = String::from_utf8(sha256sum.stdout).unwrap()[..64].to_string();
    let sha256: Vec<u8> = (0..32)
        .map(|i| u8::from_str_radix(&sha256_hex[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    let digest: [u8; 8] = sha256[..8].try_into().unwrap();
    let shop_id = [0x90, 0x7f, 0x51, 0x12, 0x18, 0x30, 0x02, 0x25];
    let decoded = Calibration::decode(&blob).unwrap();
    assert_eq!(decoded.probe_id, "QEMU-1");
    assert!(decoded.model.range().is_some(), "a temperature model");

    let fw = mwd_acceptance::qemu::boot();
    let pty = fw.pty.clone();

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
            && i.protocol == mwd_hal::link::PROTOCOL_VERSION
            && i.trusted_key == Some(shop_id)
            && i.serial == "QEMU-1"
            && i.calibration.is_none()
            && i.temperature_centi_c == Some(2500)
            && usize::from(i.fir_taps) == config.fir_taps().unwrap()
            && f64::from(i.sample_rate_hz) == config.sample_rate_hz(),
        "{i:?}"
    );
    // Unsigned: refused by the keyed firmware.
    assert_eq!(
        link.upload_blob(&unsigned, false).unwrap(),
        Response::Nack {
            command: Command::CommitCalibration,
            reason: NackReason::Unsigned { probe: shop_id }
        }
    );
    assert_eq!(
        link.upload_blob(&blob, false).unwrap(),
        Response::Ack(Command::CommitCalibration)
    );
    assert_eq!(link.download_blob().unwrap(), blob);
    // A coefficient edited and the CRC recomputed: the signature fails.
    let mut edited = blob.clone();
    let n = unsigned.len();
    edited[n / 2] ^= 0x01;
    let crc = mwd_core::blob::crc32(&edited[..n - 4]);
    edited[n - 4..n].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        link.upload_blob(&edited, false).unwrap(),
        Response::Nack {
            command: Command::CommitCalibration,
            reason: NackReason::BadSignature
        }
    );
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
    // So is another probe's (the fixture's is fitted for FIXTURE-001, signed by
    // the shop).
    let other = std::fs::read(fixtures().join("probe-signed.cal")).unwrap();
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

    // The firmware's simulated probe, made again on the host (`firmware_probe`).
    let thermal = ThermalTruth::read(&fixtures().join("thermal-truth.toml")).unwrap();
    let config = config.with_serial("QEMU-1");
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

        // The host: the same probe in the same oven, fed conversions b0·R + 1 …
        // from a fresh decimator (it restarts at that block boundary).
        let mut fe = firmware_probe(&thermal);
        for _ in 0..b0 * r {
            fe.read_sample().unwrap();
        }
        assert!(fe.set_orientation(inc, azi, hs));
        let mut state = PipelineState::new();
        let mut blobs = mwd_probe::BlobBuffers::new();
        let mut host: ProbeServer<FIR_CAPACITY> =
            ProbeServer::new(&mut state, &mut blobs, &config).unwrap();
        host.load_calibration(&blob, false).unwrap();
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
                let sample = fe.read_sample().unwrap();
                host.set_temperature(fe.read_temperature().unwrap());
                out = host.on_conversion(&sample);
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
            assert_eq!(
                s.cal_digest, digest,
                "the calibration's digest, block {seq}"
            );
            assert_eq!(h.cal_digest, digest, "the host's probe too, block {seq}");
            assert_eq!(s.temperature_centi_c, Some(10_000), "block {seq}");
            assert_eq!(s.qc, h.qc, "QC as the host's, block {seq}");
            assert_ne!(s.qc.0 & QcFlags::TEMP_CHECKED, 0, "inside the range: {s:?}");
            let d = [
                (h.inc - s.inc).abs(),
                angle_difference(h.azi.unwrap(), s.azi.unwrap()).abs(),
                angle_difference(h.gtf.unwrap(), s.gtf.unwrap()).abs(),
                (h.dip.unwrap() - s.dip.unwrap()).abs(),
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
    // The audit trail after the streams (stopped and started for each
    // orientation): the whole SHA-256, the shop's signature verified, one upload
    // taken and three refused.
    let audit = match link.request(&Request::GetAudit).unwrap() {
        Response::Audit(a) => a,
        r => panic!("{r:?}"),
    };
    let c = audit.calibration.unwrap();
    assert_eq!(c.sha256.to_vec(), sha256, "{audit:?}");
    assert_eq!((c.signer, c.verified), (Some(shop_id), true));
    assert_eq!((audit.uploads, audit.refused, c.upload_number), (1, 4, 1));
    assert!(
        c.upload_time > 1_700_000_000,
        "the host's clock: {}",
        c.upload_time
    );
    assert_eq!(c.fit_time, decoded.fit_time);
    eprintln!(
        "firmware vs host parity over {compared} settled surveys at {STREAM_C} °C (temperature model 19…131 °C; {raw_checked} raw conversions equal): max difference {parity:.2e}°"
    );
    eprintln!(
        "firmware surveys: max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°",
        worst.0, worst.1
    );
    assert!(compared >= 40, "only {compared} surveys compared");
    assert!(
        raw_checked >= 40,
        "only {raw_checked} raw conversions compared"
    );
    // Same code, same IEEE single precision, same libm: bit-identical in practice;
    // the bound allows for one f32 ulp at 360° (3e-5°).
    assert!(parity <= 3.1e-5, "parity {parity}");
    assert!(worst.0 <= 0.02 && worst.1 <= 0.10, "{worst:?}");
    // Its stack high-water mark after each commit and read-back, and its boot
    // report, came as Log frames (it has no semihosting).
    assert!(link.stats.logs >= 2, "{:?}", link.stats);
    drop(fw);
}

/// An accelerometer-only calibration in the firmware: a temperature
/// model of the accelerometer alone (the built-in truth's, in counts, for
/// serial QEMU-1) is uploaded; at two orientations in the oven at STREAM_C the
/// firmware streams surveys of INC, GTF and |G| with no azimuth, magnetic
/// toolface, |B| or dip (and no magnetic QC although a reference is set), equal
/// to the host's own `ProbeServer` on the same conversions, and within noise of
/// the orientation (the blob is the truth itself).
#[test]
fn an_accelerometer_only_blob_in_qemu_matches_the_host() {
    use mwd_core::blob::Sensor;
    if !mwd_acceptance::qemu::available("an_accelerometer_only_blob_in_qemu_matches_the_host") {
        return;
    }
    let thermal = ThermalTruth::read(&fixtures().join("thermal-truth.toml")).unwrap();
    let mut counts = thermal.model;
    for a in &mut counts.accelerometer.axes {
        a.full_scale *= mwd_probe::sim::COUNTS_PER_G;
    }
    let blob = Calibration::thermal_triad(
        "QEMU-1",
        0,
        Sensor::Accelerometer,
        counts.range,
        &counts.accelerometer,
    )
    .unwrap()
    .to_bytes()
    .unwrap()
    .to_vec();
    // Signed with the shop key the test firmware trusts.
    let tmp = tempfile::tempdir().unwrap();
    let sign = |bytes: &[u8], name: &str| {
        let (unsigned, signed) = (tmp.path().join(name), tmp.path().join(format!("s-{name}")));
        std::fs::write(&unsigned, bytes).unwrap();
        let key = fixtures().join("test-shop.key");
        calib(&[
            "sign",
            unsigned.to_str().unwrap(),
            "--key",
            key.to_str().unwrap(),
            "-o",
            signed.to_str().unwrap(),
        ]);
        std::fs::read(&signed).unwrap()
    };
    let blob = sign(&blob, "accel.cal");

    let fw = mwd_acceptance::qemu::boot();
    let mut link = HostLink::open(&fw.pty, 115_200, Duration::from_millis(2000), 5).unwrap();
    assert_eq!(
        link.upload_blob(&blob, false).unwrap(),
        Response::Ack(Command::CommitCalibration)
    );
    assert_eq!(link.download_blob().unwrap(), blob);
    let Response::Info(i) = link.request(&Request::GetInfo).unwrap() else {
        panic!("no Info");
    };
    let c = i.calibration.unwrap();
    assert!(c.accelerometer_only && c.range.is_some(), "{c:?}");
    // A magnetometer alone is refused; the accelerometer's stays.
    let mut mag = thermal.model;
    for a in &mut mag.magnetometer.axes {
        a.full_scale *= mwd_probe::sim::COUNTS_PER_NT;
    }
    let mag = Calibration::thermal_triad(
        "QEMU-1",
        0,
        Sensor::Magnetometer,
        mag.range,
        &mag.magnetometer,
    )
    .unwrap()
    .to_bytes()
    .unwrap()
    .to_vec();
    let mag = sign(&mag, "mag.cal");
    assert_eq!(
        link.upload_blob(&mag, false).unwrap(),
        Response::Nack {
            command: Command::CommitCalibration,
            reason: NackReason::BadBlob(BlobFault::Sensors)
        }
    );
    assert_eq!(link.download_blob().unwrap(), blob);
    for r in [
        Request::SetTemperature {
            temp_c: STREAM_C,
            rate_c_per_min: 0.0,
        },
        Request::SetReference {
            b_total: 53_650.0,
            dip: 57.16,
        },
    ] {
        assert!(matches!(link.request(&r).unwrap(), Response::Ack(_)));
    }

    let config = ProbeConfig::default().with_serial("QEMU-1");
    let (r, settle) = (50_u32, 111 + 14);
    let (mut parity, mut worst, mut compared) = (0.0_f64, (0.0_f64, 0.0_f64), 0);
    for (inc, azi, hs) in [(37.0_f32, 211.0_f32, 95.0_f32), (120.0, 30.0, 250.0)] {
        assert_eq!(
            link.request(&Request::SetOrientation { inc, azi, hs })
                .unwrap(),
            Response::Ack(Command::SetOrientation)
        );
        assert_eq!(
            link.request(&Request::StartStream {
                kind: StreamKind::Survey,
                decimation: 1
            })
            .unwrap(),
            Response::Ack(Command::StartStream)
        );
        let mut surveys: BTreeMap<u32, SurveyMsg> = BTreeMap::new();
        let until = Instant::now() + Duration::from_secs(40);
        while surveys.values().filter(|s| s.settled).count() < 20 && Instant::now() < until {
            if let Some(Response::Survey(m)) = link
                .receive(Instant::now() + Duration::from_secs(2))
                .unwrap()
            {
                surveys.insert(m.seq, m);
            }
        }
        link.request(&Request::StopStream).unwrap();
        link.drain(Duration::from_millis(100)).unwrap();
        let b0 = surveys
            .values()
            .find(|s| s.settled)
            .map(|s| s.seq)
            .expect("no settled survey")
            - settle;
        let last = *surveys.keys().last().unwrap();

        // The host: the firmware's simulated probe made again, the same blob and
        // readings.
        let mut fe = firmware_probe(&thermal);
        for _ in 0..b0 * r {
            fe.read_sample().unwrap();
        }
        assert!(fe.set_orientation(inc, azi, hs));
        let mut state = PipelineState::new();
        let mut blobs = mwd_probe::BlobBuffers::new();
        let mut host: ProbeServer<FIR_CAPACITY> =
            ProbeServer::new(&mut state, &mut blobs, &config).unwrap();
        host.load_calibration(&blob, false).unwrap();
        for req in [
            Request::SetReference {
                b_total: 53_650.0,
                dip: 57.16,
            },
            Request::StartStream {
                kind: StreamKind::Survey,
                decimation: 1,
            },
        ] {
            host.handle(req, &mut Fixed);
        }
        for seq in b0 + 1..=last {
            let mut out = [None, None];
            for _ in 0..r {
                let sample = fe.read_sample().unwrap();
                host.set_temperature(fe.read_temperature().unwrap());
                out = host.on_conversion(&sample);
            }
            let [Some(Streamed::Survey(h)), None] = out else {
                panic!("host block {seq}: {out:?}");
            };
            let Some(s) = surveys.get(&seq) else {
                continue;
            };
            assert_eq!(
                (s.azi, s.mtf, s.b_total, s.dip),
                (None, None, None, None),
                "{s:?}"
            );
            assert_eq!((s.settled, s.qc), (h.settled, h.qc), "block {seq}");
            assert_eq!(
                s.qc.0 & (QcFlags::B_TOTAL_CHECKED | QcFlags::DIP_CHECKED),
                0,
                "{s:?}"
            );
            parity = parity
                .max(f64::from((h.inc - s.inc).abs()))
                .max(f64::from(
                    angle_difference(h.gtf.unwrap(), s.gtf.unwrap()).abs(),
                ))
                .max(f64::from((h.g_total - s.g_total).abs()));
            if s.settled {
                assert!(s.qc.pass(), "{s:?}");
                worst.0 = worst.0.max(f64::from((s.inc - inc).abs()));
                worst.1 = worst
                    .1
                    .max(f64::from(angle_difference(s.gtf.unwrap(), hs).abs()));
                compared += 1;
            }
        }
    }
    eprintln!(
        "accelerometer-only firmware vs host parity over {compared} settled surveys at {STREAM_C} °C: max difference {parity:.2e}; max |ΔINC| {:.4}°, max |ΔGTF| {:.4}°",
        worst.0, worst.1
    );
    assert!(compared >= 30, "only {compared} surveys compared");
    assert!(parity <= 3.1e-5, "parity {parity}");
    assert!(worst.0 <= 0.02 && worst.1 <= 0.05, "{worst:?}");
    drop(fw);
}
