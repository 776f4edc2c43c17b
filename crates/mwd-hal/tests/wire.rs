//! `mwd_hal::wire` against postcard itself: the same bytes for every kind of value
//! and every link message.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_hal::link::*;
use proptest::prelude::*;
use serde::Serialize;

fn both<T: Serialize + ?Sized>(v: &T) -> (Vec<u8>, Vec<u8>) {
    let mut ours = vec![0u8; 4096];
    let n = mwd_hal::wire::to_slice(v, &mut ours).unwrap();
    ours.truncate(n);
    (ours, postcard::to_allocvec(v).unwrap())
}

#[derive(Serialize, Debug, Clone, PartialEq)]
enum Every {
    Unit,
    Newtype(i64),
    Tuple(u8, i8, u16),
    Struct { a: u128, b: i128, c: char },
}

#[derive(Serialize, Debug, Clone, PartialEq)]
struct Mixed {
    b: bool,
    small: (u8, i8),
    ints: (u16, i16, u32, i32, u64, i64),
    floats: (f32, f64),
    text: String,
    bytes: Vec<u8>,
    opt: Option<u32>,
    none: Option<u32>,
    seq: Vec<i32>,
    map: std::collections::BTreeMap<u8, String>,
    every: Vec<Every>,
    unit: (),
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn same_bytes_as_postcard(
        b in any::<bool>(),
        small in any::<(u8, i8)>(),
        ints in any::<(u16, i16, u32, i32, u64, i64)>(),
        floats in any::<(f32, f64)>(),
        text in ".{0,40}",
        bytes in proptest::collection::vec(any::<u8>(), 0..300),
        opt in any::<u32>(),
        seq in proptest::collection::vec(any::<i32>(), 0..20),
        wide in any::<(u128, i128, char)>(),
    ) {
        let v = Mixed {
            b, small, ints, floats, text: text.clone(), bytes, opt: Some(opt), none: None, seq,
            map: [(1u8, text.clone()), (200u8, String::new())].into_iter().collect(),
            every: vec![
                Every::Unit,
                Every::Newtype(ints.5),
                Every::Tuple(small.0, small.1, ints.0),
                Every::Struct { a: wide.0, b: wide.1, c: wide.2 },
            ],
            unit: (),
        };
        let (ours, theirs) = both(&v);
        prop_assert_eq!(ours, theirs);
    }

    #[test]
    fn survey_and_raw_messages_match(
        seq in any::<u32>(),
        counts in any::<[i32; 6]>(),
        t in any::<Option<i16>>(),
        angles in any::<(f32, Option<f32>, Option<f32>, Option<f32>)>(),
        flags in any::<(bool, bool)>(),
        qc in any::<u16>(),
        clipped in any::<u16>(),
    ) {
        let raw = Response::Raw(RawSampleMsg { seq, counts, temperature_centi_c: t });
        let survey = Response::Survey(SurveyMsg {
            seq, inc: angles.0, azi: angles.1, gtf: angles.2, mtf: angles.3,
            g_total: 1.0, b_total: angles.2, dip: angles.3, settled: flags.0, calibrated: flags.1,
            qc: QcFlags(qc), temperature_centi_c: t,
            cal_digest: if flags.1 { seq.to_le_bytes().repeat(2).try_into().unwrap() } else { [0; 8] },
            clipped,
        });
        for m in [raw, survey] {
            let (ours, theirs) = both(&m);
            prop_assert_eq!(ours, theirs);
        }
    }

    /// Protocol 3's new messages: chunks both ways, the upload's Nacks, `Info`
    /// with its optional calibration.
    #[test]
    fn calibration_and_info_messages_match(
        offset in any::<u16>(),
        total in any::<u16>(),
        bytes in proptest::collection::vec(any::<u8>(), 0..=LINK_CHUNK),
        commission in any::<bool>(),
        names in ("[a-zA-Z0-9 -]{0,32}", "[a-zA-Z0-9 -]{0,32}", "[a-zA-Z0-9 -]{0,32}"),
        numbers in any::<(u64, u32, Option<i16>, f32, f32)>(),
        flags in any::<(bool, bool, bool)>(),
    ) {
        let chunk = Chunk::from_slice(&bytes).unwrap();
        let name = |s: &str| Name::try_from(s).unwrap();
        let calibration = flags.1.then(|| CalibrationInfo {
            probe_id: name(&names.2),
            fit_time: numbers.0,
            bytes: total,
            range: flags.2.then_some(TemperatureSpan { min_c: numbers.3, max_c: numbers.4 }),
            commissioned: commission,
            accelerometer_only: flags.0,
            source: [CalibrationSource::Flash, CalibrationSource::Upload, CalibrationSource::Preloaded][usize::from(offset % 3)],
        });
        let msgs = [
            Response::Calibration { total, offset, bytes: chunk.clone() },
            Response::Info(ProbeInfo {
                firmware: name(&names.0),
                protocol: PROTOCOL_VERSION,
                serial: name(&names.1),
                sample_rate_hz: numbers.3,
                fir_taps: offset,
                simulated: flags.0,
                calibration,
                temperature_centi_c: numbers.2,
                dropped_frames: numbers.1,
                trusted_key: flags.1.then_some([offset as u8; 8]),
                reset_reason: ResetReason::Panic,
                missed_conversions: numbers.1 / 3,
                gaps: u32::from(total),
            }),
            Response::Audit(AuditInfo {
                uploads: numbers.1,
                refused: u32::from(offset),
                calibration: flags.2.then_some(CalibrationAudit {
                    sha256: [total as u8; 32],
                    fit_time: numbers.0,
                    signer: flags.0.then_some([offset as u8; 8]),
                    verified: flags.1,
                    upload_time: numbers.0 >> 3,
                    upload_seq: numbers.1 >> 2,
                    upload_number: u32::from(total),
                    source: CalibrationSource::Flash,
                    generation: flags.0.then_some(numbers.1),
                }),
                store: StoreStatus::Refused {
                    generation: numbers.1,
                    reason: StoreRefusal::OtherKey { blob: [total as u8; 8] },
                },
                commit_fault: flags.1.then_some(StoreFault::Full),
            }),
            Response::Log(LogMsg::Booted {
                reset_reason: ResetReason::Software,
                store: StoreStatus::Loaded { generation: numbers.1 },
            }),
            Response::Log(LogMsg::Board { code: offset, value: numbers.1 }),
            Response::Nack {
                command: Command::CalibrationChunk,
                reason: NackReason::Upload(UploadFault::Incomplete { received: offset, total }),
            },
            Response::Nack { command: Command::CommitCalibration, reason: NackReason::ProbeMismatch },
            Response::VersionMismatch { received: offset as u8 },
        ];
        for m in msgs {
            let (ours, theirs) = both(&m);
            prop_assert_eq!(ours, theirs);
        }
        let reqs = [
            Request::CalibrationChunk { offset, bytes: chunk },
            Request::BeginCalibration { total },
            Request::GetCalibration { offset },
            Request::CommitCalibration { commission, upload_time: u64::from(numbers.1) << 20 },
            Request::GetAudit,
            Request::SetTemperature { temp_c: numbers.3, rate_c_per_min: numbers.4 },
        ];
        for r in reqs {
            let (ours, theirs) = both(&r);
            prop_assert_eq!(ours, theirs);
        }
    }
}

#[test]
fn a_full_buffer_is_an_error_not_a_panic() {
    let v = Every::Struct {
        a: u128::MAX,
        b: i128::MIN,
        c: 'é',
    };
    let need = postcard::to_allocvec(&v).unwrap().len();
    for len in 0..need {
        let mut out = vec![0u8; len];
        assert_eq!(
            mwd_hal::wire::to_slice(&v, &mut out),
            Err(mwd_hal::wire::WireError::BufferFull),
            "{len}"
        );
    }
    let mut out = vec![0u8; need];
    assert_eq!(mwd_hal::wire::to_slice(&v, &mut out), Ok(need));
}
