//! The probe side of the protocol: calibrations are swapped all-or-nothing, read
//! back byte for byte, streams honour their decimation, real probes refuse to move.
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
    BlobBytes, BlobFault, Command, NackReason, QcFlags, Request, Response, StreamKind, Streamed,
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
    ProbeServer::new(state, &ProbeConfig::new(name, simulated)).unwrap()
}

fn set(p: &mut ProbeServer<'_, FIR_CAPACITY>, bytes: &[u8]) -> Response {
    let mut b = BlobBytes::new();
    b.extend_from_slice(bytes).unwrap();
    p.handle(Request::SetCalibration(b), &mut Fixed)
}

#[test]
fn calibration_is_all_or_nothing_and_reads_back_identically() {
    let mut state_p = PipelineState::new();
    let mut p = server(&mut state_p, "test", false);
    assert_eq!(
        p.handle(Request::GetCalibration, &mut Fixed),
        Response::Nack {
            command: Command::GetCalibration,
            reason: NackReason::NoCalibration
        }
    );
    let a = blob("A");
    assert_eq!(set(&mut p, &a), Response::Ack(Command::SetCalibration));
    let mut bad = blob("B");
    bad[30] ^= 1;
    assert_eq!(
        set(&mut p, &bad),
        Response::Nack {
            command: Command::SetCalibration,
            reason: NackReason::BadBlob(BlobFault::Crc)
        }
    );
    assert_eq!(
        set(&mut p, &bad[..40]),
        Response::Nack {
            command: Command::SetCalibration,
            reason: NackReason::BadBlob(BlobFault::Truncated)
        }
    );
    match p.handle(Request::GetCalibration, &mut Fixed) {
        Response::Calibration(b) => {
            assert_eq!(b.as_slice(), a.as_slice(), "the old calibration stays")
        }
        r => panic!("{r:?}"),
    }
    match p.handle(Request::GetInfo, &mut Fixed) {
        Response::Info(i) => {
            assert!(i.calibrated && i.probe_id == "A" && !i.simulated && i.fir_taps == 111)
        }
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
    assert_eq!(
        set(&mut p, &blob("S")),
        Response::Ack(Command::SetCalibration)
    );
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
    assert_eq!(set(&mut p, &good), Response::Ack(Command::SetCalibration));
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
            Response::Nack {
                command: Command::SetCalibration,
                reason: NackReason::BadBlob(BlobFault::Coefficient)
            },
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
