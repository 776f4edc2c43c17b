//! The probe side of the protocol: calibrations arrive in chunks and are swapped
//! all-or-nothing, read back byte for byte, a blob for another probe is refused
//! unless commissioned, streams honour their decimation, real probes refuse to
//! move, and a temperature model is evaluated at the probe's temperature.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::blob::Calibration;
use mwd_core::pipeline::PipelineState;
use mwd_core::{EarthField, Orientation, ProbeModel};
use mwd_hal::link::{
    BlobFault, Chunk, Command, NackReason, QcFlags, Request, Response, StreamKind, Streamed,
    UploadFault, LINK_CHUNK,
};
use mwd_hal::FrontEnd;
use mwd_probe::sim::{SimulatedFrontEnd, COUNTS_PER_G, COUNTS_PER_NT};
use mwd_probe::{Fixed, Positioner, ProbeConfig, ProbeServer, FIR_CAPACITY};

fn blob(id: &str) -> Vec<u8> {
    // Counts → g and nT: the simulated front end's scale, as an identity correction.
    let mut m = ProbeModel::<f64>::identity();
    for a in &mut m.accelerometer.axes {
        a.full_scale = 8_388_608.0;
        a.coefficients[1] = 8_388_608.0 / COUNTS_PER_G;
    }
    for a in &mut m.magnetometer.axes {
        a.full_scale = 8_388_608.0;
        a.coefficients[1] = 8_388_608.0 / COUNTS_PER_NT;
    }
    Calibration::new(id, 0, m)
        .unwrap()
        .to_bytes()
        .unwrap()
        .to_vec()
}

fn server<'s>(
    state: &'s mut PipelineState<f32, FIR_CAPACITY>,
    name: &'static str,
    simulated: bool,
) -> ProbeServer<'s, FIR_CAPACITY> {
    ProbeServer::new(
        state,
        Box::leak(Box::default()),
        &ProbeConfig::new(name, simulated),
    )
    .unwrap()
}

/// Uploads `bytes` as a host does (begin, chunks in order, commit): the first
/// refusal, or the commit's answer.
fn upload(p: &mut ProbeServer<'_, FIR_CAPACITY>, bytes: &[u8], commission: bool) -> Response {
    let begin = p.handle(
        Request::BeginCalibration {
            total: bytes.len() as u16,
        },
        &mut Fixed,
    );
    if begin != Response::Ack(Command::BeginCalibration) {
        return begin;
    }
    for (k, c) in bytes.chunks(LINK_CHUNK).enumerate() {
        let r = p.handle(
            Request::CalibrationChunk {
                offset: (k * LINK_CHUNK) as u16,
                bytes: Chunk::from_slice(c).unwrap(),
            },
            &mut Fixed,
        );
        if r != Response::Ack(Command::CalibrationChunk) {
            return r;
        }
    }
    p.handle(
        Request::CommitCalibration {
            commission,
            upload_time: 0,
        },
        &mut Fixed,
    )
}

fn set(p: &mut ProbeServer<'_, FIR_CAPACITY>, bytes: &[u8]) -> Response {
    upload(p, bytes, false)
}

const COMMITTED: Response = Response::Ack(Command::CommitCalibration);

fn nack(command: Command, reason: NackReason) -> Response {
    Response::Nack { command, reason }
}

/// The loaded blob read back chunk by chunk, as a host does (or the refusal).
#[allow(clippy::result_large_err)]
fn download(p: &mut ProbeServer<'_, FIR_CAPACITY>) -> Result<Vec<u8>, Response> {
    let mut out = Vec::new();
    loop {
        match p.handle(
            Request::GetCalibration {
                offset: out.len() as u16,
            },
            &mut Fixed,
        ) {
            Response::Calibration {
                total,
                offset,
                bytes,
            } => {
                assert_eq!(usize::from(offset), out.len());
                assert!(bytes.len() <= LINK_CHUNK);
                out.extend_from_slice(&bytes);
                if out.len() >= usize::from(total) {
                    assert_eq!(out.len(), usize::from(total));
                    return Ok(out);
                }
                assert!(!bytes.is_empty(), "no progress at {offset} of {total}");
            }
            r => return Err(r),
        }
    }
}

#[test]
fn calibration_is_all_or_nothing_and_reads_back_identically() {
    let mut state_p = PipelineState::new();
    let mut p = server(&mut state_p, "test", false);
    assert_eq!(
        download(&mut p),
        Err(nack(Command::GetCalibration, NackReason::NoCalibration))
    );
    let a = blob("A");
    assert!(a.len() > 2 * LINK_CHUNK, "the blob spans chunks");
    assert_eq!(set(&mut p, &a), COMMITTED);
    let mut bad = blob("B");
    bad[30] ^= 1;
    assert_eq!(
        set(&mut p, &bad),
        nack(
            Command::CommitCalibration,
            NackReason::BadBlob(BlobFault::Crc)
        )
    );
    assert_eq!(
        set(&mut p, &bad[..40]),
        nack(
            Command::CommitCalibration,
            NackReason::BadBlob(BlobFault::Truncated)
        )
    );
    assert_eq!(download(&mut p).unwrap(), a, "the old calibration stays");
    match p.handle(Request::GetInfo, &mut Fixed) {
        Response::Info(i) => {
            let c = i.calibration.unwrap();
            assert!(c.probe_id == "A" && !c.commissioned && c.range.is_none());
            assert_eq!(usize::from(c.bytes), a.len());
            assert!(!i.simulated && i.fir_taps == 111 && i.serial.is_empty());
        }
        r => panic!("{r:?}"),
    }
    // Reading past the end is refused; at the end, an empty chunk.
    assert_eq!(
        p.handle(
            Request::GetCalibration {
                offset: a.len() as u16 + 1
            },
            &mut Fixed
        ),
        nack(Command::GetCalibration, NackReason::BadParameter)
    );
    match p.handle(
        Request::GetCalibration {
            offset: a.len() as u16,
        },
        &mut Fixed,
    ) {
        Response::Calibration { bytes, .. } => assert!(bytes.is_empty()),
        r => panic!("{r:?}"),
    }
}

fn chunk_at(
    p: &mut ProbeServer<'_, FIR_CAPACITY>,
    bytes: &[u8],
    offset: usize,
    len: usize,
) -> Response {
    p.handle(
        Request::CalibrationChunk {
            offset: offset as u16,
            bytes: Chunk::from_slice(&bytes[offset..offset + len]).unwrap(),
        },
        &mut Fixed,
    )
}

/// Every way a chunked upload can go wrong is refused by name, and none of them
/// touches the calibration in force: a gap, an overlap, a chunk past the announced
/// total, a total beyond the probe's capacity, chunks or a commit without a begin,
/// a commit before the end, an abort half-way, a new begin half-way.
#[test]
fn chunk_sequence_errors_are_refused_and_keep_the_old_calibration() {
    let mut state = PipelineState::new();
    let mut p = server(&mut state, "test", false);
    let a = blob("A");
    assert_eq!(set(&mut p, &a), COMMITTED);
    let b = blob("B");
    let up = |fault| nack(Command::CalibrationChunk, NackReason::Upload(fault));
    let begin = |p: &mut ProbeServer<'_, FIR_CAPACITY>, total: usize| {
        p.handle(
            Request::BeginCalibration {
                total: total as u16,
            },
            &mut Fixed,
        )
    };
    // Chunks and commits need a begin.
    assert_eq!(chunk_at(&mut p, &b, 0, 10), up(UploadFault::NotStarted));
    assert_eq!(
        p.handle(
            Request::CommitCalibration {
                commission: false,
                upload_time: 0
            },
            &mut Fixed
        ),
        nack(
            Command::CommitCalibration,
            NackReason::Upload(UploadFault::NotStarted)
        )
    );
    // Too large, or nothing.
    for total in [0, mwd_probe::BLOB_CAPACITY + 1, usize::from(u16::MAX)] {
        assert_eq!(
            begin(&mut p, total),
            nack(
                Command::BeginCalibration,
                NackReason::Upload(UploadFault::TooLarge { capacity: 928 })
            ),
            "{total}"
        );
    }
    assert_eq!(
        begin(&mut p, b.len()),
        Response::Ack(Command::BeginCalibration)
    );
    assert_eq!(
        chunk_at(&mut p, &b, 0, 100),
        Response::Ack(Command::CalibrationChunk)
    );
    // A gap, then an overlap: refused, and the upload goes on where it was.
    assert_eq!(
        chunk_at(&mut p, &b, 101, 20),
        up(UploadFault::Offset { expected: 100 })
    );
    assert_eq!(
        chunk_at(&mut p, &b, 99, 20),
        up(UploadFault::Offset { expected: 100 })
    );
    assert_eq!(
        chunk_at(&mut p, &b, 100, 100),
        Response::Ack(Command::CalibrationChunk)
    );
    // A commit before the end.
    assert_eq!(
        p.handle(
            Request::CommitCalibration {
                commission: false,
                upload_time: 0
            },
            &mut Fixed
        ),
        nack(
            Command::CommitCalibration,
            NackReason::Upload(UploadFault::Incomplete {
                received: 200,
                total: b.len() as u16
            })
        )
    );
    // A chunk past the total.
    let mut longer = b.clone();
    longer.extend_from_slice(&[0; 64]);
    assert_eq!(
        chunk_at(&mut p, &b, 200, 128),
        Response::Ack(Command::CalibrationChunk)
    );
    let rest = b.len() - 328;
    assert_eq!(
        chunk_at(&mut p, &longer, 328, rest + 1),
        up(UploadFault::Overrun {
            total: b.len() as u16
        })
    );
    // Abort half-way: the old calibration is in force, the upload gone.
    assert_eq!(
        p.handle(Request::AbortCalibration, &mut Fixed),
        Response::Ack(Command::AbortCalibration)
    );
    assert_eq!(chunk_at(&mut p, &b, 328, 10), up(UploadFault::NotStarted));
    assert_eq!(download(&mut p).unwrap(), a);
    // A new begin half-way starts afresh (the host lost its place).
    begin(&mut p, b.len());
    chunk_at(&mut p, &b, 0, 128);
    begin(&mut p, b.len());
    assert_eq!(
        chunk_at(&mut p, &b, 128, 10),
        up(UploadFault::Offset { expected: 0 })
    );
    assert_eq!(download(&mut p).unwrap(), a);
    match p.handle(Request::GetInfo, &mut Fixed) {
        Response::Info(i) => assert_eq!(i.calibration.unwrap().probe_id, "A"),
        r => panic!("{r:?}"),
    }
    // And the same upload done right is taken.
    assert_eq!(set(&mut p, &b), COMMITTED);
    assert_eq!(download(&mut p).unwrap(), b);
    // Twice in a row: the buffers swap roles, the read-back is still right.
    assert_eq!(set(&mut p, &a), COMMITTED);
    assert_eq!(download(&mut p).unwrap(), a);
}

/// A probe with a serial takes only its own blobs, unless the upload is committed
/// as commissioning, which `Info` then reports; an unprovisioned probe checks nothing.
#[test]
fn a_blob_for_another_probe_is_refused_unless_commissioned() {
    let mut state = PipelineState::new();
    let config = ProbeConfig::new("test", false).with_serial("SN-7");
    let mut p =
        ProbeServer::<FIR_CAPACITY>::new(&mut state, Box::leak(Box::default()), &config).unwrap();
    let own = blob("SN-7");
    let other = blob("SN-8");
    assert_eq!(set(&mut p, &own), COMMITTED);
    assert_eq!(
        set(&mut p, &other),
        nack(Command::CommitCalibration, NackReason::ProbeMismatch)
    );
    assert_eq!(download(&mut p).unwrap(), own, "the old calibration stays");
    let info = |p: &mut ProbeServer<'_, FIR_CAPACITY>| match p.handle(Request::GetInfo, &mut Fixed)
    {
        Response::Info(i) => i,
        r => panic!("{r:?}"),
    };
    let i = info(&mut p);
    assert_eq!(i.serial, "SN-7");
    assert!(!i.calibration.unwrap().commissioned);
    // Commissioning: taken, and recorded.
    assert_eq!(upload(&mut p, &other, true), COMMITTED);
    let c = info(&mut p).calibration.unwrap();
    assert!(c.commissioned && c.probe_id == "SN-8", "{c:?}");
    // Its own blob with the flag is not a commissioning.
    assert_eq!(upload(&mut p, &own, true), COMMITTED);
    assert!(!info(&mut p).calibration.unwrap().commissioned);
    // The same through load_calibration, as the emulator's --cal uses it.
    let e = p.load_calibration(&other, false).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the blob was fitted for probe 'SN-8', this probe is 'SN-7' (commission it to load it anyway)"
    );
    // Unprovisioned: anything verified goes.
    let mut state = PipelineState::new();
    let mut q = server(&mut state, "test", false);
    assert_eq!(set(&mut q, &other), COMMITTED);
    assert!(!info(&mut q).calibration.unwrap().commissioned);
}

/// A frame of protocol 2 (good CRC, version byte 2) is answered with
/// `VersionMismatch`, so a peer of another version learns why; other damaged
/// frames get no answer; `Info` reports the transmit queue's drop count.
#[test]
fn frames_of_another_version_are_answered_and_drops_reported() {
    use mwd_hal::link::FrameError;
    let mut state = PipelineState::new();
    let mut p = server(&mut state, "test", false);
    assert_eq!(
        p.serve_frame(Err(FrameError::Version(2)), &mut Fixed, 0),
        Some(Response::VersionMismatch { received: 2 })
    );
    assert_eq!(p.serve_frame(Err(FrameError::Crc), &mut Fixed, 0), None);
    match p.serve_frame(Ok(Request::GetInfo), &mut Fixed, 41) {
        Some(Response::Info(i)) => assert_eq!(
            (i.dropped_frames, i.protocol),
            (41, mwd_hal::link::PROTOCOL_VERSION)
        ),
        r => panic!("{r:?}"),
    }
}

struct Recorder(Option<(f32, f32, f32)>);
impl Positioner for Recorder {
    fn set_orientation(&mut self, inc: f32, azi: f32, hs: f32) -> bool {
        self.0 = Some((inc, azi, hs));
        true
    }
}

#[test]
fn only_a_simulated_probe_moves() {
    let mut state_real = PipelineState::new();
    let mut real = server(&mut state_real, "real", false);
    let mv = Request::SetOrientation {
        inc: 30.0,
        azi: 10.0,
        hs: 5.0,
    };
    let mut rec = Recorder(None);
    assert_eq!(
        real.handle(mv.clone(), &mut rec),
        Response::Nack {
            command: Command::SetOrientation,
            reason: NackReason::Unsupported
        }
    );
    assert_eq!(rec.0, None);
    let mut state_sim = PipelineState::new();
    let mut sim = server(&mut state_sim, "sim", true);
    assert_eq!(
        sim.handle(mv, &mut rec),
        Response::Ack(Command::SetOrientation)
    );
    assert_eq!(rec.0, Some((30.0, 10.0, 5.0)));
    let bad = Request::SetOrientation {
        inc: 200.0,
        azi: 0.0,
        hs: 0.0,
    };
    assert!(matches!(
        sim.handle(bad, &mut rec),
        Response::Nack {
            reason: NackReason::BadParameter,
            ..
        }
    ));
}

#[test]
fn streams_surveys_at_the_requested_decimation_and_accuracy() {
    let mut state_p = PipelineState::new();
    let mut p = server(&mut state_p, "sim", true);
    assert_eq!(set(&mut p, &blob("S")), COMMITTED);
    assert_eq!(
        p.handle(
            Request::StartStream {
                kind: StreamKind::Survey,
                decimation: 0
            },
            &mut Fixed
        ),
        Response::Nack {
            command: Command::StartStream,
            reason: NackReason::BadParameter
        }
    );
    p.handle(
        Request::StartStream {
            kind: StreamKind::Survey,
            decimation: 4,
        },
        &mut Fixed,
    );
    let truth = ProbeModel::identity();
    let mut fe = SimulatedFrontEnd::new(&truth, EarthField::DAGANG, 1e-4, 20.0, 3).unwrap();
    fe.orientation = Orientation {
        inclination: 60.0,
        azimuth: 123.0,
        toolface: 45.0,
    };
    let mut got = Vec::new();
    for _ in 0..400 {
        if let [Some(Streamed::Survey(s)), None] = p.on_sample(&fe.read_sample().unwrap()) {
            got.push(s);
        }
    }
    assert_eq!(got.len(), 100);
    assert!(got.windows(2).all(|w| w[1].seq == w[0].seq + 4));
    let last = got.last().unwrap();
    assert!(last.settled && last.calibrated);
    assert!(
        (last.inc - 60.0).abs() < 0.01 && (last.azi.unwrap() - 123.0).abs() < 0.05,
        "{last:?}"
    );
    p.handle(Request::StopStream, &mut Fixed);
    assert_eq!(p.on_sample(&fe.read_sample().unwrap()), [None, None]);
}

#[test]
fn surveys_carry_qc_against_the_reference_field() {
    let mut state = PipelineState::new();
    let mut p = server(&mut state, "sim", true);
    set(&mut p, &blob("Q"));
    let bad = |b_total, dip| Request::SetReference { b_total, dip };
    for r in [bad(0.0, 50.0), bad(f32::NAN, 50.0), bad(50_000.0, 91.0)] {
        assert!(matches!(
            p.handle(r, &mut Fixed),
            Response::Nack {
                command: Command::SetReference,
                reason: NackReason::BadParameter
            }
        ));
    }
    p.handle(
        Request::StartStream {
            kind: StreamKind::Survey,
            decimation: 1,
        },
        &mut Fixed,
    );
    let field = EarthField::DAGANG;
    let truth = ProbeModel::identity();
    let mut fe = SimulatedFrontEnd::new(&truth, field, 1e-4, 20.0, 5).unwrap();
    let mut last = |p: &mut ProbeServer<'_, FIR_CAPACITY>| {
        let mut s = None;
        for _ in 0..150 {
            if let [Some(Streamed::Survey(m)), None] = p.on_sample(&fe.read_sample().unwrap()) {
                s = Some(m);
            }
        }
        s.unwrap()
    };
    // No reference yet: |G| only, and it is 1 g.
    let s = last(&mut p);
    assert_eq!(s.qc, QcFlags(0), "{s:?}");
    assert!(s.qc.pass() && s.qc.failures().is_empty());
    // The true field passes; 400 nT and 0.6° off fail (limits 300 nT, 0.45°).
    let (b, dip) = (field.b_total as f32, field.dip as f32);
    let checked = QcFlags::B_TOTAL_CHECKED | QcFlags::DIP_CHECKED;
    assert_eq!(
        p.handle(bad(b, dip), &mut Fixed),
        Response::Ack(Command::SetReference)
    );
    assert_eq!(last(&mut p).qc, QcFlags(checked));
    p.handle(bad(b + 400.0, dip - 0.6), &mut Fixed);
    let q = last(&mut p).qc;
    assert_eq!(
        q,
        QcFlags(checked | QcFlags::B_TOTAL_FAILED | QcFlags::DIP_FAILED)
    );
    assert!(!q.pass());
    assert_eq!(q.failures().as_str(), "Btotal dip");
    p.handle(bad(b + 250.0, dip + 0.4), &mut Fixed);
    assert_eq!(last(&mut p).qc, QcFlags(checked), "within the limits");
}

/// A blob whose numbers would not survive the probe's f32 (a full scale of 1e-50
/// is zero in f32, a magnetometer scale of 1e39 infinite) is refused, and the old
/// calibration stays: before, the probe took such a blob and its surveys stopped
/// without a word. (The blob's plausibility bounds refuse these at decoding now;
/// the probe's own f32 check stays behind them.)
#[test]
fn a_blob_that_overflows_in_f32_is_refused() {
    let mut state = PipelineState::new();
    let mut p = server(&mut state, "test", false);
    let good = blob("GOOD");
    assert_eq!(set(&mut p, &good), COMMITTED);
    let scale = 8_388_608.0 / COUNTS_PER_NT;
    for (find, put) in [(8_388_608.0_f64, 1e-50_f64), (scale, 1e39)] {
        // Edit the bytes and reseal the CRC: a deliberate edit, not an accident.
        let mut b = good[..good.len() - 4].to_vec();
        let at = b.windows(8).position(|w| w == find.to_le_bytes()).unwrap();
        b[at..at + 8].copy_from_slice(&put.to_le_bytes());
        let crc = mwd_core::crc32::Crc32::checksum(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        assert_eq!(
            set(&mut p, &b),
            nack(
                Command::CommitCalibration,
                NackReason::BadBlob(BlobFault::Coefficient)
            ),
            "{find} → {put}"
        );
    }
    assert_eq!(p.calibration(), Some(good.as_slice()));
}

/// Every conversion goes through the decimator: one pipeline sample per 50
/// conversions at 1000 SPS, numbered by blocks; `settled` waits for the FIR's
/// 111 samples after the decimator's 14 priming outputs (⌈685 / 50⌉); a new
/// orientation drops the block in progress and the filters prime again.
#[test]
fn conversions_are_decimated_and_settled_waits_for_both_filters() {
    let mut state = PipelineState::new();
    let mut p = server(&mut state, "sim", true);
    assert_eq!(
        (p.decimation_factor(), p.decimator_delay_samples()),
        (50, 342)
    );
    set(&mut p, &blob("D"));
    p.handle(
        Request::StartStream {
            kind: StreamKind::Survey,
            decimation: 1,
        },
        &mut Fixed,
    );
    let mut fe =
        SimulatedFrontEnd::new(&ProbeModel::identity(), EarthField::DAGANG, 1e-4, 20.0, 3).unwrap();
    fe.set_acquisition(1000.0, Default::default()).unwrap();
    fe.orientation = Orientation {
        inclination: 60.0,
        azimuth: 123.0,
        toolface: 45.0,
    };
    let mut surveys = Vec::new();
    for i in 1..=50 * 130 {
        let out = p.on_conversion(&fe.read_sample().unwrap());
        match out {
            [Some(Streamed::Survey(s)), None] => {
                assert_eq!(i % 50, 0, "conversion {i}");
                assert_eq!(s.seq as usize, i / 50);
                surveys.push(s);
            }
            [None, None] => assert_ne!(i % 50, 0, "conversion {i}"),
            other => panic!("{other:?}"),
        }
    }
    let first_settled = surveys.iter().position(|s| s.settled).unwrap();
    assert_eq!(first_settled + 1, 111 + 14);
    let last = surveys.last().unwrap();
    assert!(
        (last.inc - 60.0).abs() < 0.01 && (last.azi.unwrap() - 123.0).abs() < 0.05,
        "{last:?}"
    );
    // Moved 10 conversions into a block: that block gives no survey, the next
    // one is primed at the new orientation and reads it at once, unsettled.
    for _ in 0..10 {
        assert_eq!(p.on_conversion(&fe.read_sample().unwrap()), [None, None]);
    }
    assert_eq!(
        p.handle(
            Request::SetOrientation {
                inc: 30.0,
                azi: 10.0,
                hs: 0.0
            },
            &mut fe
        ),
        Response::Ack(Command::SetOrientation)
    );
    let mut after = Vec::new();
    for _ in 0..90 {
        if let [Some(Streamed::Survey(s)), None] = p.on_conversion(&fe.read_sample().unwrap()) {
            after.push(s);
        }
    }
    assert_eq!(after.len(), 1, "{after:?}");
    assert_eq!(after[0].seq, 132);
    assert!(!after[0].settled);
    assert!((after[0].inc - 30.0).abs() < 0.02, "{:?}", after[0]);
}

/// The probe's blob capacity is the largest calibration format version 2 can
/// hold: a 32-byte probe id and both triads with cubic drift in every group, which
/// the probe takes; one byte more is refused at the begin.
#[test]
fn the_largest_blob_there_can_be_fits_the_probe() {
    use mwd_core::{TemperatureRange, ThermalProbeModel, ThermalTriadModel};
    let mut m = ProbeModel::<f64>::identity();
    for a in m
        .accelerometer
        .axes
        .iter_mut()
        .chain(m.magnetometer.axes.iter_mut())
    {
        a.full_scale = 8_388_608.0;
        a.coefficients = [0.001, 1.0, 1e-4, 1e-4];
    }
    m.accelerometer.misalignment.alpha = 0.1;
    let drift = |t: &mut ThermalTriadModel<f64>| {
        let small = |d: &mut [f64; 4]| {
            d[1] = 1e-6 * (d[0].abs() + 1e-3);
            d[2] = d[1] / 2.0;
            d[3] = d[1] / 4.0;
        };
        for a in &mut t.axes {
            for c in &mut a.coefficients {
                small(c);
            }
        }
        let (n, r) = (&mut t.non_orthogonality, &mut t.misalignment);
        for d in [
            &mut n.w_xy,
            &mut n.w_xz,
            &mut n.w_yz,
            &mut r.alpha,
            &mut r.beta,
            &mut r.gamma,
        ] {
            small(d);
        }
    };
    let mut t = ThermalProbeModel::constant(&m, TemperatureRange::new(-20.0, 175.0).unwrap());
    drift(&mut t.accelerometer);
    drift(&mut t.magnetometer);
    let id = "P".repeat(32);
    let bytes = Calibration::thermal(&id, mwd_core::blob::MAX_FIT_TIME, &t)
        .unwrap()
        .to_bytes()
        .unwrap()
        .to_vec();
    // The largest unsigned blob and its signature block.
    let block = mwd_core::blob::signature::BLOCK_LEN;
    assert_eq!(bytes.len() + block, mwd_probe::BLOB_CAPACITY);
    assert_eq!(
        mwd_core::blob::v2::triad_len(&[3; 6]) * 2 + 8 + 1 + 32 + 8 + 1 + 16 + 4 + 78,
        mwd_probe::BLOB_CAPACITY
    );
    let mut signed = bytes.clone();
    signed.resize(bytes.len() + block, 0);
    let signature = mwd_core::blob::signature::SignatureBlock {
        key_id: [1; 8],
        signature: [2; 64],
    };
    mwd_core::blob::signature::append_signature(&mut signed, bytes.len(), &signature).unwrap();
    let mut state = PipelineState::new();
    let mut p = server(&mut state, "test", false);
    assert_eq!(set(&mut p, &bytes), COMMITTED);
    assert_eq!(download(&mut p).unwrap(), bytes);
    // Signed (an unkeyed probe does not check the signature): it fits too.
    assert_eq!(set(&mut p, &signed), COMMITTED);
    assert_eq!(download(&mut p).unwrap(), signed);
    assert_eq!(
        p.handle(
            Request::BeginCalibration {
                total: signed.len() as u16 + 1
            },
            &mut Fixed
        ),
        nack(
            Command::BeginCalibration,
            NackReason::Upload(UploadFault::TooLarge { capacity: 928 })
        )
    );
}

/// `blob`'s model as a one-triad blob of `sensor`.
fn one_triad_blob(id: &str, sensor: mwd_core::blob::Sensor) -> Vec<u8> {
    let both = Calibration::decode(&blob(id)).unwrap();
    let m = *both.model.constant().unwrap();
    let triad = match sensor {
        mwd_core::blob::Sensor::Accelerometer => m.accelerometer,
        mwd_core::blob::Sensor::Magnetometer => m.magnetometer,
    };
    Calibration::triad(id, 0, sensor, triad)
        .unwrap()
        .to_bytes()
        .unwrap()
        .to_vec()
}

/// An accelerometer-only probe (its magnetometer channels read nothing): with an
/// accelerometer-only blob it surveys inclination, gravity toolface and |G| — the
/// same numbers, bit for bit, as the two-triad blob gives from the same
/// accelerometer counts, and within noise of the orientation — and reports no
/// azimuth, magnetic toolface, |B| or dip, nor checks them against a reference.
/// A magnetometer-only blob is refused (no inclination without an accelerometer)
/// and the calibration in force stays.
#[test]
fn an_accelerometer_only_blob_surveys_with_the_accelerometer_alone() {
    use mwd_core::blob::Sensor;
    let orientation = Orientation {
        inclination: 60.0,
        azimuth: 123.0,
        toolface: 45.0,
    };
    let surveys = |bytes: &[u8], zero_magnetometer: bool| {
        let mut state = PipelineState::new();
        let mut p = server(&mut state, "sim", true);
        assert_eq!(set(&mut p, bytes), COMMITTED);
        let field = EarthField::DAGANG;
        p.handle(
            Request::SetReference {
                b_total: field.b_total as f32,
                dip: field.dip as f32,
            },
            &mut Fixed,
        );
        p.handle(
            Request::StartStream {
                kind: StreamKind::Survey,
                decimation: 1,
            },
            &mut Fixed,
        );
        let mut fe =
            SimulatedFrontEnd::new(&ProbeModel::identity(), field, 1e-4, 20.0, 11).unwrap();
        fe.orientation = orientation;
        let mut got = Vec::new();
        for _ in 0..200 {
            let mut raw = fe.read_sample().unwrap();
            if zero_magnetometer {
                raw.magnetometer = [0; 3];
            }
            if let [Some(Streamed::Survey(s)), None] = p.on_sample(&raw) {
                got.push(s);
            }
        }
        let Response::Info(info) = p.handle(Request::GetInfo, &mut Fixed) else {
            panic!("no Info");
        };
        (got, info, p.calibration().map(<[u8]>::to_vec))
    };
    let accel = one_triad_blob("S", Sensor::Accelerometer);
    let (only, info, _) = surveys(&accel, true);
    let (full, full_info, _) = surveys(&blob("S"), false);
    assert!(info.calibration.as_ref().unwrap().accelerometer_only);
    assert!(!full_info.calibration.as_ref().unwrap().accelerometer_only);
    assert_eq!(
        only.len(),
        200,
        "a survey per sample without a magnetometer"
    );
    assert_eq!(full.len(), 200);
    for (a, f) in only.iter().zip(&full) {
        assert_eq!(
            (
                a.seq,
                a.inc.to_bits(),
                a.gtf.map(f32::to_bits),
                a.g_total.to_bits()
            ),
            (
                f.seq,
                f.inc.to_bits(),
                f.gtf.map(f32::to_bits),
                f.g_total.to_bits()
            ),
            "the gravity half of the two-triad survey"
        );
        assert_eq!(
            (a.azi, a.mtf, a.b_total, a.dip),
            (None, None, None, None),
            "{a:?}"
        );
        assert!(f.azi.is_some() && f.b_total.is_some() && f.dip.is_some());
        // |G| checked, and nothing magnetic although a reference is set.
        assert_eq!(
            a.qc.0 & (QcFlags::B_TOTAL_CHECKED | QcFlags::DIP_CHECKED),
            0
        );
        assert_eq!(
            f.qc.0 & (QcFlags::B_TOTAL_CHECKED | QcFlags::DIP_CHECKED),
            QcFlags::B_TOTAL_CHECKED | QcFlags::DIP_CHECKED
        );
        assert!(a.calibrated);
    }
    let last = only.last().unwrap();
    assert!(last.settled && last.qc.pass(), "{last:?}");
    assert!(
        (last.inc - 60.0).abs() < 0.01
            && mwd_core::angle_difference(last.gtf.unwrap(), 45.0).abs() < 0.05
            && (last.g_total - 1.0).abs() < 1e-3,
        "{last:?}"
    );

    // A magnetometer alone is refused by name; the accelerometer blob stays.
    let mut state = PipelineState::new();
    let mut p = server(&mut state, "sim", true);
    assert_eq!(set(&mut p, &accel), COMMITTED);
    assert_eq!(
        set(&mut p, &one_triad_blob("S", Sensor::Magnetometer)),
        nack(
            Command::CommitCalibration,
            NackReason::BadBlob(BlobFault::Sensors)
        )
    );
    assert_eq!(download(&mut p).unwrap(), accel);
    assert!(p.calibration_info().unwrap().accelerometer_only);
}

/// `Info` and `Audit` say where the calibration came from and why the probe
/// reset; a probe without a store says so and stores nothing.
#[test]
fn info_and_audit_name_the_source_and_the_reset_reason() {
    use mwd_hal::link::{CalibrationSource, ResetReason, StoreStatus};
    let mut state = PipelineState::new();
    let mut p = server(&mut state, "test", false);
    let info = |p: &mut ProbeServer<'_, FIR_CAPACITY>| match p.handle(Request::GetInfo, &mut Fixed)
    {
        Response::Info(i) => i,
        r => panic!("{r:?}"),
    };
    let audit =
        |p: &mut ProbeServer<'_, FIR_CAPACITY>| match p.handle(Request::GetAudit, &mut Fixed) {
            Response::Audit(a) => a,
            r => panic!("{r:?}"),
        };
    assert_eq!(info(&mut p).reset_reason, ResetReason::Unknown);
    p.set_reset_reason(ResetReason::Watchdog);
    assert_eq!(info(&mut p).reset_reason, ResetReason::Watchdog);
    assert_eq!(
        p.boot_log(),
        mwd_hal::link::LogMsg::Booted {
            reset_reason: ResetReason::Watchdog,
            store: StoreStatus::NoStore
        }
    );
    p.load_calibration(&blob("SN-1"), false).unwrap();
    let c = info(&mut p).calibration.unwrap();
    assert_eq!(c.source, CalibrationSource::Preloaded);
    let a = audit(&mut p);
    assert_eq!(a.store, StoreStatus::NoStore);
    let t = a.calibration.unwrap();
    assert_eq!(
        (t.source, t.generation),
        (CalibrationSource::Preloaded, None)
    );
    assert_eq!(set(&mut p, &blob("SN-2")), COMMITTED);
    assert_eq!(
        info(&mut p).calibration.unwrap().source,
        CalibrationSource::Upload
    );
    let a = audit(&mut p);
    let t = a.calibration.unwrap();
    assert_eq!((t.source, t.generation), (CalibrationSource::Upload, None));
    // No store: nothing to fail, nothing to log.
    assert_eq!((a.commit_fault, p.take_log()), (None, None));
}
