//! Fault injection on the link: a proxy between two pseudo-terminals corrupts,
//! drops, truncates and pads the bytes between `HostLink` and `mwd-probe-sim`.
//! Neither side panics, no corrupt frame is accepted, the stream resumes on the next
//! good frame, and an interrupted upload leaves the old calibration in force.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::{fixtures, Emulator};
use mwd_calib_cli::probe::link::HostLink;
use mwd_hal::link::{Chunk, Command, NackReason, Request, Response, StreamKind};
use rand::{Rng, SeedableRng};
use serialport::SerialPort;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the proxy does to the bytes.
const CLEAN: u8 = 0;
/// Probe → host: flip, drop, and insert garbage and oversized frames.
const NOISY_DOWNLINK: u8 = 1;
/// Host → probe: after 100 bytes of a frame, drop everything else (a cable pulled
/// mid-upload).
const CUT_UPLINK: u8 = 2;

#[derive(Default)]
struct Counters {
    /// Frames the probe sent (delimiters seen on the downlink).
    sent: AtomicU64,
    /// Frames the proxy damaged (one or more bytes changed, dropped or inserted).
    corrupted: AtomicU64,
}

struct Proxy {
    path: String,
    mode: Arc<AtomicU8>,
    counters: Arc<Counters>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Proxy {
    fn start(probe_path: &str) -> Self {
        let mut probe = serialport::new(probe_path, 115_200)
            .timeout(Duration::from_millis(1))
            .open_native()
            .unwrap();
        let (mut master, slave) = serialport::TTYPort::pair().unwrap();
        master.set_timeout(Duration::from_millis(1)).unwrap();
        let path = slave.name().unwrap();
        let (mode, counters, stop) = (
            Arc::new(AtomicU8::new(CLEAN)),
            Arc::new(Counters::default()),
            Arc::new(AtomicBool::new(false)),
        );
        let (m, c, s) = (mode.clone(), counters.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            let _keep = slave;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
            let mut buf = [0u8; 4096];
            let mut frame_damaged = false;
            let mut up_in_frame = 0usize;
            let mut prev_data = false;
            while !s.load(Ordering::Relaxed) {
                // Host → probe.
                if let Ok(n) = master.read(&mut buf) {
                    let mut out = Vec::with_capacity(n);
                    for &b in &buf[..n] {
                        if m.load(Ordering::Relaxed) == CUT_UPLINK && up_in_frame >= 100 {
                            continue;
                        }
                        up_in_frame = if b == 0 { 0 } else { up_in_frame + 1 };
                        out.push(b);
                    }
                    write_fully(&mut probe, &out);
                }
                // Probe → host.
                if let Ok(n) = probe.read(&mut buf) {
                    let noisy = m.load(Ordering::Relaxed) == NOISY_DOWNLINK;
                    let mut out = Vec::with_capacity(n + 64);
                    for &b in &buf[..n] {
                        // A frame ends at a delimiter after data (leading ones are empty).
                        let end_of_frame = b == 0 && prev_data;
                        if end_of_frame {
                            c.sent.fetch_add(1, Ordering::Relaxed);
                        }
                        prev_data = b != 0;
                        if noisy {
                            let r: f64 = rng.random();
                            if r < 0.002 {
                                out.push(b ^ (1 << rng.random_range(0..8)));
                                frame_damaged = true;
                            } else if r < 0.003 {
                                frame_damaged = true; // dropped
                            } else if r < 0.0035 {
                                // Garbage, then an oversized junk frame, mid-stream.
                                out.extend_from_slice(&[0x13, 0x37, 0x00]);
                                out.extend(std::iter::repeat_n(0x55, 900));
                                out.push(0);
                                out.push(b);
                                frame_damaged = true;
                            } else {
                                out.push(b);
                            }
                        } else {
                            out.push(b);
                        }
                        if end_of_frame {
                            if frame_damaged {
                                c.corrupted.fetch_add(1, Ordering::Relaxed);
                            }
                            frame_damaged = false;
                        }
                    }
                    write_fully(&mut master, &out);
                }
            }
        });
        Self {
            path,
            mode,
            counters,
            stop,
            thread: Some(thread),
        }
    }

    fn set(&self, mode: u8) {
        self.mode.store(mode, Ordering::Relaxed);
    }
}

/// Writes everything, waiting out a full pty buffer (a slow reader under load)
/// rather than losing bytes the test did not mean to lose.
fn write_fully(port: &mut serialport::TTYPort, mut data: &[u8]) {
    let until = Instant::now() + Duration::from_secs(2);
    while !data.is_empty() && Instant::now() < until {
        match port.write(data) {
            Ok(n) => data = &data[n..],
            Err(_) => std::thread::sleep(Duration::from_micros(200)),
        }
    }
}

impl Drop for Proxy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn blob(name: &str) -> Vec<u8> {
    std::fs::read(fixtures().join(name)).unwrap()
}

fn set_cal(link: &mut HostLink, bytes: &[u8]) -> Response {
    link.upload_blob(bytes, false).unwrap()
}

fn get_cal(link: &mut HostLink) -> Vec<u8> {
    link.download_blob().unwrap()
}

const COMMITTED: Response = Response::Ack(Command::CommitCalibration);

#[test]
fn faults_on_the_link() {
    let emu = Emulator::start(&[
        "--speed",
        "200",
        "--orientation",
        "37,211,95",
        "--max-seconds",
        "300",
    ]);
    let proxy = Proxy::start(&emu.port);
    let mut link = HostLink::open(&proxy.path, 115_200, Duration::from_millis(500), 3).unwrap();

    // A calibration in force.
    let a = blob("probe.cal");
    assert_eq!(set_cal(&mut link, &a), COMMITTED);
    assert_eq!(get_cal(&mut link), a);

    // 1. A noisy downlink while streaming surveys.
    link.request(&Request::StartStream {
        kind: StreamKind::Survey,
        decimation: 1,
    })
    .unwrap();
    link.drain(Duration::from_millis(300)).unwrap(); // let the filters settle
    let (sent0, bad0) = (
        proxy.counters.sent.load(Ordering::Relaxed),
        proxy.counters.corrupted.load(Ordering::Relaxed),
    );
    let (acc0, rej0) = (link.stats.accepted, link.stats.rejected);
    proxy.set(NOISY_DOWNLINK);
    let mut surveys = Vec::new();
    let until = Instant::now() + Duration::from_secs(60);
    while proxy.counters.sent.load(Ordering::Relaxed) - sent0 < 12_000 && Instant::now() < until {
        if let Some(Response::Survey(s)) = link
            .receive(Instant::now() + Duration::from_millis(50))
            .unwrap()
        {
            surveys.push(s);
        }
    }
    proxy.set(CLEAN);
    // Everything in flight arrives; then the stream is clean again.
    let settle = Instant::now() + Duration::from_millis(300);
    while let Some(m) = link.receive(settle).unwrap() {
        if let Response::Survey(s) = m {
            surveys.push(s);
        }
    }
    let sent = proxy.counters.sent.load(Ordering::Relaxed) - sent0;
    let corrupted = proxy.counters.corrupted.load(Ordering::Relaxed) - bad0;
    let accepted = link.stats.accepted - acc0;
    let rejected = link.stats.rejected - rej0;
    eprintln!("noisy downlink: {sent} frames sent, {corrupted} corrupted by the proxy, {rejected} rejected, {accepted} accepted");
    assert!(sent >= 10_000, "only {sent} frames");
    assert!(
        corrupted > 50,
        "the proxy must really damage frames ({corrupted})"
    );
    // No corrupt frame accepted: every survey is one the probe computed at its
    // orientation (the fixture blob is for another probe, so only consistency
    // between surveys is checked: all within a small spread of their median).
    let mut incs: Vec<f32> = surveys.iter().map(|s| s.inc).collect();
    incs.sort_by(f32::total_cmp);
    let median = incs[incs.len() / 2];
    assert!(
        surveys
            .iter()
            .all(|s| (s.inc - median).abs() < 0.5 && s.calibrated),
        "a corrupt survey was accepted"
    );
    // Sequence numbers only increase: no frame was garbled into an earlier one.
    assert!(surveys.windows(2).all(|w| w[0].seq < w[1].seq));
    // Only damaged frames (and their neighbours merged by a lost delimiter) are lost.
    assert!(
        accepted + 2 * corrupted + 10 >= sent,
        "accepted {accepted} of {sent} with {corrupted} damaged"
    );
    assert!(
        rejected >= corrupted / 2,
        "damaged frames are rejected, not silently lost: {rejected} vs {corrupted}"
    );
    link.request(&Request::StopStream).unwrap();
    link.drain(Duration::from_millis(100)).unwrap();

    // 2. An upload interrupted mid-frame leaves the old calibration in force.
    // A different valid blob: the fixture's model under another probe id.
    let mut other = Vec::new();
    let doc =
        mwd_calib_cli::calfile::CalibrationDoc::read(&fixtures().join("probe-model.json")).unwrap();
    let mut cal = doc
        .to_calibration(&fixtures().join("probe-model.json"))
        .unwrap();
    cal.probe_id.clear();
    cal.probe_id.push_str("REPLACEMENT").unwrap();
    other.clear();
    other.extend_from_slice(&cal.to_bytes().unwrap());
    assert_ne!(other, a);
    // Its first chunk arrives whole; from the second on, the cable is cut after
    // 100 bytes of each frame: the upload never completes.
    assert_eq!(
        link.request(&Request::BeginCalibration {
            total: other.len() as u16
        })
        .unwrap(),
        Response::Ack(Command::BeginCalibration)
    );
    let first = Chunk::from_slice(&other[..64]).unwrap();
    assert_eq!(
        link.request(&Request::CalibrationChunk {
            offset: 0,
            bytes: first
        })
        .unwrap(),
        Response::Ack(Command::CalibrationChunk)
    );
    proxy.set(CUT_UPLINK);
    (link.attempts, link.timeout) = (1, Duration::from_millis(300));
    let second = Chunk::from_slice(&other[64..192]).unwrap();
    let cut = link.request(&Request::CalibrationChunk {
        offset: 64,
        bytes: second,
    });
    assert!(
        cut.is_err(),
        "the cut chunk cannot be acknowledged: {cut:?}"
    );
    (link.attempts, link.timeout) = (3, Duration::from_millis(500));
    proxy.set(CLEAN);
    // The probe never saw the rest: a commit now is refused as incomplete.
    match link
        .request(&Request::CommitCalibration {
            commission: false,
            upload_time: 0,
        })
        .unwrap()
    {
        Response::Nack {
            reason: NackReason::Upload(mwd_hal::link::UploadFault::Incomplete { received: 64, .. }),
            ..
        } => {}
        r => panic!("{r:?}"),
    }
    assert_eq!(
        get_cal(&mut link),
        a,
        "the old calibration stays after an interrupted upload"
    );
    // A whole upload through a cable that cuts every frame after 100 bytes fails
    // (its first full chunk does not arrive) and leaves the old one too.
    proxy.set(CUT_UPLINK);
    (link.attempts, link.timeout) = (1, Duration::from_millis(300));
    assert!(link.upload_blob(&other, false).is_err());
    (link.attempts, link.timeout) = (3, Duration::from_millis(500));
    proxy.set(CLEAN);
    assert_eq!(get_cal(&mut link), a);

    // 3. A complete frame carrying a corrupt blob is refused; the old one stays.
    let mut bad = other.clone();
    bad[20] ^= 0x10;
    match set_cal(&mut link, &bad) {
        Response::Nack {
            reason: NackReason::BadBlob(f),
            ..
        } => assert_eq!(f, mwd_hal::link::BlobFault::Crc),
        r => panic!("{r:?}"),
    }
    assert_eq!(get_cal(&mut link), a);
    // 4. And a good one is then taken.
    assert_eq!(set_cal(&mut link, &other), COMMITTED);
    assert_eq!(get_cal(&mut link), other);
}
