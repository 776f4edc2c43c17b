//! End to end on one machine through a real pseudo-terminal: emulator up → `probe
//! capture` a stand run → `fit` → `probe upload` → `probe stream` at new
//! orientations within the Table 1 accuracy → `probe download` returns the same
//! blob, byte for byte.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{binary, Emulator};
use mwd_core::angle_difference;
use std::process::Command;

/// `mwd-calib ARGS`: its exit status, stdout and stderr.
fn calib_result(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn calib(args: &[&str]) -> String {
    let out = Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "mwd-calib {args:?} failed:\n{stderr}");
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn capture_fit_upload_stream_download() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let emu = Emulator::start(&[
        "--speed",
        "20",
        "--seed",
        "5",
        "--max-seconds",
        "300",
        "--serial",
        "E2E-1",
    ]);
    let port = emu.port.as_str();
    let stand = dir.join("stand.csv");
    let cal = dir.join("probe.cal");
    let back = dir.join("back.cal");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();

    let info = calib(&["probe", "--port", port, "info"]);
    assert!(
        info.contains("calibrated    no")
            && info.contains("simulated     yes")
            && info.contains("serial        E2E-1")
            && info.contains("temperature   25.00 °C")
            && info.contains("dropped       0 frames")
            && info.contains("trust         no key: signatures not checked"),
        "{info}"
    );
    calib(&[
        "probe",
        "--port",
        port,
        "capture",
        "--design",
        "standard-24",
        "--samples",
        "10",
        "--auto-stand",
        "--field-total",
        "53650",
        "--dip",
        "57.16",
        "-o",
        &s(&stand),
    ]);
    let text = std::fs::read_to_string(&stand).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with('P')).count(), 240);
    assert!(
        text.contains("# probe = E2E-1"),
        "capture records the serial"
    );
    let report = calib(&[
        "fit",
        &s(&stand),
        "-o",
        &s(&cal),
        "--fit-time",
        "2026-12-13T12:00:00Z",
        "--probe-id",
        "E2E-1",
    ]);
    assert!(report.contains("PASS"), "{report}");
    let up = calib(&["probe", "--port", port, "upload", &s(&cal)]);
    assert!(up.contains("verified the read-back"), "{up}");

    // New orientations, not among the stand's: corrected surveys from the probe.
    let mut worst = (0.0_f64, 0.0_f64);
    for (inc, azi, hs) in [
        (37.0, 211.0, 95.0),
        (12.0, 300.0, 10.0),
        (88.0, 45.0, 200.0),
        (143.0, 160.0, 300.0),
    ] {
        calib(&[
            "probe",
            "--port",
            port,
            "orient",
            "--inc",
            &inc.to_string(),
            "--azi",
            &azi.to_string(),
            "--hs",
            &hs.to_string(),
        ]);
        let csv = calib(&[
            "probe",
            "--port",
            port,
            "stream",
            "--csv",
            "--settled",
            "--field-total",
            "53650",
            "--dip",
            "57.16",
            "--count",
            "5",
        ]);
        let rows: Vec<Vec<String>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        assert_eq!(rows.len(), 5, "{csv}");
        for r in rows {
            let (i, a): (f64, f64) = (r[1].parse().unwrap(), r[2].parse().unwrap());
            assert_eq!(r[8], "25.00", "the probe's temperature");
            assert_eq!(r[10], "true", "calibrated flag");
            assert_eq!(r[11], "pass", "the probe's QC against the simulated field");
            assert_eq!(
                r[12], "Gtotal Btotal dip",
                "a single-temperature blob: no temp check"
            );
            worst.0 = worst.0.max((i - inc).abs());
            worst.1 = worst.1.max(angle_difference(a, azi).abs());
        }
    }
    eprintln!(
        "probe surveys at new orientations: max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°",
        worst.0, worst.1
    );
    // The paper's Table 1 accuracy (and the project's target).
    assert!(worst.0 <= 0.1 && worst.1 <= 1.0);
    assert!(worst.0 <= 0.02 && worst.1 <= 0.10, "{worst:?}");

    calib(&["probe", "--port", port, "download", "-o", &s(&back)]);
    assert_eq!(
        std::fs::read(&back).unwrap(),
        std::fs::read(&cal).unwrap(),
        "download is byte-identical"
    );
    let info = calib(&["probe", "--port", port, "info"]);
    assert!(
        info.contains("probe id      E2E-1")
            && info.contains("model         single temperature")
            && info.contains("commissioned  no"),
        "{info}"
    );
}

#[test]
fn a_silent_port_times_out_with_a_clear_message() {
    // A pty nobody serves: requests go unanswered.
    let (_master, slave) = serialport::TTYPort::pair().unwrap();
    let path = serialport::SerialPort::name(&slave).unwrap();
    drop(slave);
    let out = Command::new(binary("mwd-calib"))
        .args([
            "probe",
            "--port",
            &path,
            "--timeout-ms",
            "100",
            "--attempts",
            "2",
            "info",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("did not answer GetInfo after 2 attempts"),
        "{stderr}"
    );
    let out = Command::new(binary("mwd-calib"))
        .args(["probe", "--port", "/dev/does-not-exist", "info"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("cannot open serial port /dev/does-not-exist"));
}

/// Without `--auto-stand`, capture prompts for each position and waits for Enter;
/// input that ends early abandons the capture and writes nothing.
#[test]
fn capture_prompts_the_technician() {
    use std::io::Write;
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("stand.csv");
    let emu = Emulator::start(&["--speed", "20", "--max-seconds", "120"]);
    let run = |enters: usize| {
        let mut child = Command::new(binary("mwd-calib"))
            .args([
                "probe",
                "--port",
                &emu.port,
                "capture",
                "--design",
                "table1",
                "--samples",
                "2",
                "--settle",
                "1",
            ])
            .args([
                "--field-total",
                "53650",
                "--dip",
                "57.16",
                "-o",
                out.to_str().unwrap(),
            ])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        child
            .stdin
            .take()
            .unwrap()
            .write_all("\n".repeat(enters).as_bytes())
            .unwrap();
        child.wait_with_output().unwrap()
    };
    let short = run(3);
    assert!(!short.status.success());
    let err = String::from_utf8_lossy(&short.stderr);
    assert!(
        err.contains("Set the stand to position 1 of 8: T1")
            && err.contains("input closed before position T4"),
        "{err}"
    );
    assert!(!out.exists(), "an abandoned capture writes nothing");
    let full = run(8);
    assert!(
        full.status.success(),
        "{}",
        String::from_utf8_lossy(&full.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with('T')).count(), 16);
}

/// The emulator's oven follows its profile in simulated time: a logged series
/// (linear between rows) and a ramp, read back from the stream, whose sequence
/// numbers are the simulated clock (20 samples a second from boot). Checked
/// against that clock, not the wall's: under load the emulator runs slower than
/// `--speed` asks, and its oven with it.
#[test]
fn the_emulators_oven_follows_its_profile() {
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("oven.csv");
    // 20 °C at 0 s to 80 °C at 600 s of simulated time: 0.1 °C per second.
    std::fs::write(&log, "t,temp\n0,20\n600,80\n").unwrap();
    // (simulated seconds, °C) of one streamed survey.
    let reading = |port: &str| -> (f64, f64) {
        let csv = calib(&["probe", "--port", port, "stream", "--csv", "--count", "1"]);
        let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        let seq: f64 = row[0].parse().unwrap();
        (seq / 20.0, row[8].parse().unwrap())
    };
    for profile in [
        format!("series:{}", log.display()),
        "ramp:20:80:6".to_string(),
    ] {
        let emu = Emulator::start(&[
            "--speed",
            "100",
            "--max-seconds",
            "60",
            "--temp-profile",
            &profile,
        ]);
        let a = reading(&emu.port);
        std::thread::sleep(std::time::Duration::from_secs(2));
        let b = reading(&emu.port);
        assert!(b.0 > a.0 && b.1 > a.1, "{profile}: {a:?} then {b:?}");
        for (t, temp) in [a, b] {
            // 20 °C + 0.1 °C/s (80 °C from 600 s); the reading is taken at a
            // conversion of the sample's block (50 ms: 0.005 °C) and kept in
            // centi-°C.
            let expected = (20.0 + 0.1 * t).min(80.0);
            assert!(
                (temp - expected).abs() <= 0.02,
                "{profile}: {temp} °C at {t} s of simulated time, expected {expected}"
            );
        }
    }
}

/// The emulator's transmit queue drops frames while the host does not read, and
/// `Info` counts them.
#[test]
fn the_emulator_reports_dropped_frames() {
    use mwd_calib_cli::probe::link::HostLink;
    use mwd_hal::link::{Request, Response, StreamKind};
    let emu = Emulator::start(&["--speed", "50", "--max-seconds", "60"]);
    let mut link = HostLink::open(
        &emu.port,
        115_200,
        std::time::Duration::from_millis(2000),
        3,
    )
    .unwrap();
    let dropped = |link: &mut HostLink| match link.request(&Request::GetInfo).unwrap() {
        Response::Info(i) => i.dropped_frames,
        r => panic!("{r:?}"),
    };
    assert_eq!(dropped(&mut link), 0);
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::RawAndSurvey,
        decimation: 1,
    })
    .unwrap();
    // Not reading: the pseudo-terminal's buffer fills, then the queue.
    std::thread::sleep(std::time::Duration::from_secs(4));
    let n = dropped(&mut link);
    link.stop_streams().unwrap();
    eprintln!("the emulator dropped {n} frames while the host did not read for 4 s");
    assert!(n > 100, "{n}");
    assert!(dropped(&mut link) >= n, "the count only grows");
}

/// A frame the way a protocol-2 peer writes it: version byte 2, the message, CRC-32.
fn v2_frame(message: &[u8]) -> Vec<u8> {
    let mut body = vec![2u8];
    body.extend_from_slice(message);
    let crc = mwd_core::crc32::Crc32::checksum(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    let mut out = vec![0u8; mwd_hal::cobs::max_encoded_len(body.len()) + 2];
    let n = mwd_hal::cobs::encode(&body, &mut out[1..]).unwrap();
    out.truncate(n + 2);
    out[0] = 0;
    out[n + 1] = 0;
    out
}

/// An older peer and this one do not talk past each other: the emulator answers a
/// protocol-2 frame with `VersionMismatch` in a frame of its own version (which a
/// protocol-2 decoder reports as "frame has protocol version 6"), and `mwd-calib`
/// facing a protocol-2 probe says which version it speaks instead of timing out
/// silently.
#[test]
fn protocol_two_peers_get_a_version_error() {
    use serialport::SerialPort as _;
    use std::io::{Read, Write};
    // (a) A protocol-2 host's GetInfo (variant 1) to the emulator.
    let emu = Emulator::start(&["--max-seconds", "60"]);
    let mut port = serialport::new(&emu.port, 115_200)
        .timeout(std::time::Duration::from_millis(50))
        .open_native()
        .unwrap();
    port.write_all(&v2_frame(&[1])).unwrap();
    let mut decoder = mwd_hal::link::FrameDecoder::new();
    let until = std::time::Instant::now() + std::time::Duration::from_secs(5);
    let mut answer = None;
    let mut buf = [0u8; 256];
    while answer.is_none() && std::time::Instant::now() < until {
        let n = port.read(&mut buf).unwrap_or(0);
        for &b in &buf[..n] {
            if let Some(Ok(m)) = decoder.feed::<mwd_hal::link::Response>(b) {
                answer = Some(m);
            }
        }
    }
    assert_eq!(
        answer,
        Some(mwd_hal::link::Response::VersionMismatch { received: 2 })
    );
    // (b) A protocol-2 probe: answers every frame with a protocol-2 Pong.
    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    master
        .set_timeout(std::time::Duration::from_millis(20))
        .unwrap();
    let path = slave.name().unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s = stop.clone();
    let fake = std::thread::spawn(move || {
        let _keep = slave;
        let mut buf = [0u8; 256];
        while !s.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok(n) = master.read(&mut buf) {
                if buf[..n].contains(&0) {
                    let _ = master.write_all(&v2_frame(&[0, 7]));
                }
            }
        }
    });
    let out = Command::new(binary("mwd-calib"))
        .args([
            "probe",
            "--port",
            &path,
            "--timeout-ms",
            "300",
            "--attempts",
            "2",
            "info",
        ])
        .output()
        .unwrap();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    fake.join().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains(&format!(
            "the probe did not answer GetInfo: it speaks link protocol version 2, this mwd-calib speaks {}",
            mwd_hal::link::PROTOCOL_VERSION
        )),
        "{err}"
    );
}

/// The digest of fixtures/probe.cal: `sha256sum fixtures/probe.cal | cut -c1-16`.
const PROBE_CAL_DIGEST: &str = "f4e80dec0da69d99";

/// A probe provisioned with the shop's key: the host refuses what the
/// probe would (unsigned, another key) before sending, in the probe's words; an
/// edited coefficient with a recomputed CRC reaches the probe, which refuses it;
/// the shop's blob is loaded, and its audit trail and every streamed survey name
/// it by the digest `sha256sum` gives, across a stream's stop and start.
#[test]
fn a_keyed_probe_takes_only_the_shops_calibrations_and_names_them() {
    let fx = mwd_acceptance::fixtures();
    let tmp = tempfile::tempdir().unwrap();
    let shop_pub = fx.join("test-shop.pub");
    let emu = Emulator::start(&[
        "--speed",
        "20",
        "--max-seconds",
        "300",
        "--serial",
        "FIXTURE-001",
        "--trusted-key",
        shop_pub.to_str().unwrap(),
    ]);
    let port = emu.port.as_str();
    let info = calib(&["probe", "--port", port, "info"]);
    assert!(
        info.contains("trust         key 907f511218300225 (loads only calibrations signed by it)")
            && info.contains("uploads       0 committed since boot, 0 refused"),
        "{info}"
    );
    let upload = |path: &std::path::Path| {
        calib_result(&["probe", "--port", port, "upload", path.to_str().unwrap()])
    };
    // Unsigned: refused on the host, nothing sent (the probe counts no refusal).
    let (ok, _, err) = upload(&fx.join("probe.cal"));
    assert!(!ok);
    assert!(
        err.contains(
            "the blob is unsigned; this probe accepts only blobs signed by key 907f511218300225"
        ) && err.contains("nothing was sent"),
        "{err}"
    );
    // Another shop's key: refused on the host, naming both keys.
    let other_key = tmp.path().join("other.key");
    calib(&["key", "generate", "-o", other_key.to_str().unwrap()]);
    let other = tmp.path().join("other.cal");
    calib(&[
        "sign",
        fx.join("probe.cal").to_str().unwrap(),
        "--key",
        other_key.to_str().unwrap(),
        "-o",
        other.to_str().unwrap(),
    ]);
    let (ok, _, err) = upload(&other);
    assert!(!ok);
    assert!(
        err.contains("; this probe accepts only key 907f511218300225")
            && err.contains("the blob is signed by key "),
        "{err}"
    );
    let info = calib(&["probe", "--port", port, "info"]);
    assert!(
        info.contains("uploads       0 committed since boot, 0 refused")
            && info.contains("calibrated    no"),
        "nothing reached the probe: {info}"
    );
    // A coefficient edited and the CRC recomputed: the host cannot tell (it does
    // not hold the probe's key), the probe refuses it and says why.
    let mut edited = std::fs::read(fx.join("probe-signed.cal")).unwrap();
    let n = edited.len() - mwd_core::blob::signature::BLOCK_LEN;
    edited[30] ^= 0x01;
    let crc = mwd_core::blob::crc32(&edited[..n - 4]);
    edited[n - 4..n].copy_from_slice(&crc.to_le_bytes());
    let edited_path = tmp.path().join("edited.cal");
    std::fs::write(&edited_path, &edited).unwrap();
    let (ok, _, err) = upload(&edited_path);
    assert!(!ok);
    assert!(
        err.contains(
            "the probe refused it: the blob's signature does not verify with this probe's key"
        ) && err.contains("it keeps its calibration"),
        "{err}"
    );
    // The shop's blob (Python-signed): loaded, and the probe's SHA-256 checked.
    let (ok, out, err) = upload(&fx.join("probe-signed.cal"));
    assert!(ok, "{err}");
    assert!(
        out.contains(&format!("calibration digest {PROBE_CAL_DIGEST}")),
        "{out}"
    );
    let inspect = calib(&["inspect", fx.join("probe-signed.cal").to_str().unwrap()]);
    assert!(inspect.contains(PROBE_CAL_DIGEST), "{inspect}");
    let trail = |info: &str| -> Vec<String> {
        info.lines()
            .filter(|l| {
                ["cal digest", "sha256", "signer", "uploaded", "uploads"]
                    .iter()
                    .any(|k| l.starts_with(k))
            })
            .map(String::from)
            .collect()
    };
    let info = calib(&["probe", "--port", port, "info"]);
    assert!(
        info.contains(&format!("cal digest    {PROBE_CAL_DIGEST}"))
            && info.contains(
                "sha256        f4e80dec0da69d990686fd7020d07e45f4b6a3e3ea472bfc6dac3220faa3a13c"
            )
            && info.contains("signer        key 907f511218300225 (verified with the probe's key)")
            && info.contains("uploaded      upload 1 since boot, at ")
            && info.contains("uploads       1 committed since boot, 1 refused"),
        "{info}"
    );
    let before = trail(&info);
    // Two streams (stopped and started): every survey names the calibration.
    for _ in 0..2 {
        let csv = calib(&["probe", "--port", port, "stream", "--csv", "--count", "3"]);
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.last(), Some(&"cal_digest"), "{csv}");
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 3, "{csv}");
        for r in rows {
            assert_eq!(r.split(',').next_back(), Some(PROBE_CAL_DIGEST), "{r}");
        }
    }
    assert_eq!(
        trail(&calib(&["probe", "--port", port, "info"])),
        before,
        "the audit trail survives the streams"
    );
}

/// An accelerometer-only probe's round, the technician's way: the
/// emulator's stand run with its magnetometer columns dropped (what an
/// inclinometer's stand writes) → `fit` (an accelerometer-only blob) → `probe
/// upload` → `probe stream --csv`: inclination and gravity toolface within the
/// Table 1 accuracy at new orientations, the azimuth, MTF, Btotal and dip cells
/// empty, only |G| checked, and a reference field refused (nothing to check).
#[test]
fn an_accelerometer_only_calibration_streams_inclination_and_toolface() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let emu = Emulator::start(&[
        "--speed",
        "20",
        "--seed",
        "6",
        "--max-seconds",
        "300",
        "--serial",
        "INC-7",
    ]);
    let port = emu.port.as_str();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let stand = dir.join("stand.csv");
    calib(&[
        "probe",
        "--port",
        port,
        "capture",
        "--auto-stand",
        "--field-total",
        "53650",
        "--dip",
        "57.16",
        "-o",
        &s(&stand),
    ]);
    // Without the magnetometer's columns.
    let text = std::fs::read_to_string(&stand).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !["bx", "by", "bz"].contains(&header[i]))
        .collect();
    assert_eq!(keep.len(), header.len() - 3, "{header:?}");
    let mut accel = String::new();
    for l in text.lines() {
        if l.starts_with('#') {
            accel.push_str(l);
        } else {
            let c: Vec<&str> = l.split(',').collect();
            accel.push_str(&keep.iter().map(|&i| c[i]).collect::<Vec<_>>().join(","));
        }
        accel.push('\n');
    }
    let accel_csv = dir.join("accel.csv");
    std::fs::write(&accel_csv, accel).unwrap();
    let cal = dir.join("accel.cal");
    let report = calib(&["fit", &s(&accel_csv), "-o", &s(&cal)]);
    assert!(report.contains("PASS"), "{report}");
    let inspect = calib(&["inspect", &s(&cal)]);
    assert!(inspect.contains("accelerometer only"), "{inspect}");
    let up = calib(&["probe", "--port", port, "upload", &s(&cal)]);
    assert!(
        up.contains("verified the read-back") && up.contains("accelerometer only"),
        "{up}"
    );
    let info = calib(&["probe", "--port", port, "info"]);
    assert!(
        info.contains("probe id      INC-7") && info.contains("sensors       accelerometer only"),
        "{info}"
    );
    // A reference field has nothing to check: refused, not ignored.
    let out = Command::new(binary("mwd-calib"))
        .args(["probe", "--port", port, "stream", "--count", "1"])
        .args(["--field-total", "53650", "--dip", "57.16"])
        .output()
        .unwrap();
    assert!(
        !out.status.success()
            && String::from_utf8_lossy(&out.stderr)
                .contains("is accelerometer-only: it measures no |B| or dip"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut worst = (0.0_f64, 0.0_f64);
    for (inc, azi, hs) in [
        (37.0, 211.0, 95.0),
        (88.0, 45.0, 200.0),
        (143.0, 160.0, 300.0),
    ] {
        calib(&[
            "probe",
            "--port",
            port,
            "orient",
            "--inc",
            &inc.to_string(),
            "--azi",
            &azi.to_string(),
            "--hs",
            &hs.to_string(),
        ]);
        let csv = calib(&[
            "probe",
            "--port",
            port,
            "stream",
            "--csv",
            "--settled",
            "--count",
            "5",
        ]);
        let mut rows = csv.lines();
        assert_eq!(
            rows.next(),
            Some("seq,inc,azi,gtf,mtf,g_total,b_total,dip,temp,settled,calibrated,qc,qc_checked,cal_digest")
        );
        let rows: Vec<Vec<&str>> = rows.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 5, "{csv}");
        for r in rows {
            assert_eq!(
                (r[2], r[4], r[6], r[7]),
                ("", "", "", ""),
                "not measured: {r:?}"
            );
            assert_eq!((r[10], r[11], r[12]), ("true", "pass", "Gtotal"), "{r:?}");
            let (i, g): (f64, f64) = (r[1].parse().unwrap(), r[3].parse().unwrap());
            worst.0 = worst.0.max((i - inc).abs());
            worst.1 = worst.1.max(angle_difference(g, hs).abs());
        }
    }
    eprintln!(
        "accelerometer-only probe at new orientations: max |ΔINC| {:.4}°, max |ΔGTF| {:.4}°",
        worst.0, worst.1
    );
    assert!(worst.0 <= 0.02 && worst.1 <= 0.10, "{worst:?}");
}
