//! The link protocol's variant indices are written in docs/DESIGN.md; the code must
//! say the same (mwd-hal checks the code against its own constants; this checks the
//! document against the code, so neither can drift).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use mwd_hal::link::{
    Chunk, Command, LogMsg, NackReason, ProbeInfo, QcFlags, RawSampleMsg, Request, ResetReason,
    Response, StoreFault, StoreRefusal, StoreStatus, StreamKind, SurveyMsg, UploadFault,
};
use std::collections::BTreeMap;

/// The `| index | \`Name\` | …` rows of the table after the line containing `title`.
fn table(title: &str) -> BTreeMap<String, u32> {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/DESIGN.md"),
    )
    .unwrap();
    let mut rows = BTreeMap::new();
    let mut lines = doc.lines().skip_while(|l| !l.contains(title)).skip(1);
    for l in lines.by_ref() {
        let cells: Vec<&str> = l.split('|').map(str::trim).collect();
        if cells.len() < 3 {
            if rows.is_empty() {
                continue;
            }
            break;
        }
        if let Ok(i) = cells[1].parse::<u32>() {
            rows.insert(cells[2].trim_matches('`').to_string(), i);
        }
    }
    assert!(
        !rows.is_empty(),
        "no table after {title:?} in docs/DESIGN.md"
    );
    rows
}

/// The version the document describes is the one the code speaks.
#[test]
fn the_design_document_describes_this_protocol_version() {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/DESIGN.md"),
    )
    .unwrap();
    let said = format!(
        "The protocol version is\n**{}**.",
        mwd_hal::link::PROTOCOL_VERSION
    );
    assert!(doc.contains(&said), "docs/DESIGN.md does not say {said:?}");
}

#[test]
fn request_indices_in_the_design_document_are_the_codes() {
    let requests = [
        ("Ping", Request::Ping { nonce: 1 }),
        ("GetInfo", Request::GetInfo),
        ("GetCalibration", Request::GetCalibration { offset: 0 }),
        ("BeginCalibration", Request::BeginCalibration { total: 1 }),
        (
            "StartStream",
            Request::StartStream {
                kind: StreamKind::Raw,
                decimation: 1,
            },
        ),
        ("StopStream", Request::StopStream),
        (
            "SetOrientation",
            Request::SetOrientation {
                inc: 0.0,
                azi: 0.0,
                hs: 0.0,
            },
        ),
        (
            "SetReference",
            Request::SetReference {
                b_total: 1.0,
                dip: 0.0,
            },
        ),
        (
            "CalibrationChunk",
            Request::CalibrationChunk {
                offset: 0,
                bytes: Chunk::new(),
            },
        ),
        (
            "CommitCalibration",
            Request::CommitCalibration {
                commission: false,
                upload_time: 0,
            },
        ),
        ("AbortCalibration", Request::AbortCalibration),
        (
            "SetTemperature",
            Request::SetTemperature {
                temp_c: 25.0,
                rate_c_per_min: 0.0,
            },
        ),
        ("GetAudit", Request::GetAudit),
    ];
    let code: BTreeMap<String, u32> = requests
        .iter()
        .map(|(n, r)| (n.to_string(), r.variant_index()))
        .collect();
    assert_eq!(table("Host → probe, `Request`"), code);
}

#[test]
fn response_indices_in_the_design_document_are_the_codes() {
    let survey = SurveyMsg {
        seq: 0,
        inc: 0.0,
        azi: None,
        gtf: None,
        mtf: None,
        g_total: 1.0,
        b_total: Some(1.0),
        dip: Some(0.0),
        settled: true,
        calibrated: true,
        qc: QcFlags::default(),
        temperature_centi_c: None,
        cal_digest: [0; 8],
        clipped: 0,
    };
    let responses = [
        ("Pong", Response::Pong { nonce: 1 }),
        (
            "Info",
            Response::Info(ProbeInfo {
                firmware: Default::default(),
                protocol: mwd_hal::link::PROTOCOL_VERSION,
                serial: Default::default(),
                sample_rate_hz: 20.0,
                fir_taps: 111,
                simulated: false,
                calibration: None,
                temperature_centi_c: None,
                dropped_frames: 0,
                trusted_key: None,
                reset_reason: ResetReason::PowerOn,
                missed_conversions: 0,
                gaps: 0,
            }),
        ),
        ("Ack", Response::Ack(Command::Ping)),
        (
            "Nack",
            Response::Nack {
                command: Command::Ping,
                reason: NackReason::Unsupported,
            },
        ),
        (
            "Raw",
            Response::Raw(RawSampleMsg {
                seq: 0,
                counts: [0; 6],
                temperature_centi_c: None,
            }),
        ),
        ("Survey", Response::Survey(survey)),
        (
            "Calibration",
            Response::Calibration {
                total: 0,
                offset: 0,
                bytes: Chunk::new(),
            },
        ),
        ("VersionMismatch", Response::VersionMismatch { received: 2 }),
        (
            "Audit",
            Response::Audit(mwd_hal::link::AuditInfo {
                uploads: 0,
                refused: 0,
                calibration: None,
                store: StoreStatus::NoStore,
                commit_fault: None,
            }),
        ),
        ("Log", Response::Log(LogMsg::StackHighWater { bytes: 1 })),
    ];
    let code: BTreeMap<String, u32> = responses
        .iter()
        .map(|(n, r)| (n.to_string(), r.variant_index()))
        .collect();
    assert_eq!(table("Probe → host, `Response`"), code);
}

#[test]
fn nack_reasons_and_upload_faults_in_the_design_document_are_the_codes() {
    let reasons = [
        (
            "BadBlob",
            NackReason::BadBlob(mwd_hal::link::BlobFault::Crc),
        ),
        ("NoCalibration", NackReason::NoCalibration),
        ("BadParameter", NackReason::BadParameter),
        ("Unsupported", NackReason::Unsupported),
        ("ProbeMismatch", NackReason::ProbeMismatch),
        ("Upload", NackReason::Upload(UploadFault::NotStarted)),
        ("Unsigned", NackReason::Unsigned { probe: [0; 8] }),
        (
            "OtherKey",
            NackReason::OtherKey {
                blob: [0; 8],
                probe: [0; 8],
            },
        ),
        ("BadSignature", NackReason::BadSignature),
    ];
    let code: BTreeMap<String, u32> = reasons
        .iter()
        .map(|(n, r)| (n.to_string(), r.variant_index()))
        .collect();
    assert_eq!(table("`NackReason`"), code);
    let faults = [
        ("NotStarted", UploadFault::NotStarted),
        ("Offset", UploadFault::Offset { expected: 0 }),
        ("Overrun", UploadFault::Overrun { total: 0 }),
        (
            "Incomplete",
            UploadFault::Incomplete {
                received: 0,
                total: 0,
            },
        ),
        ("TooLarge", UploadFault::TooLarge { capacity: 0 }),
    ];
    let code: BTreeMap<String, u32> = faults
        .iter()
        .map(|(n, f)| (n.to_string(), f.variant_index()))
        .collect();
    assert_eq!(table("`UploadFault`"), code);
}

#[test]
fn qc_bits_in_the_design_document_are_the_codes() {
    let bits = [
        ("G_TOTAL_FAILED", QcFlags::G_TOTAL_FAILED),
        ("B_TOTAL_FAILED", QcFlags::B_TOTAL_FAILED),
        ("DIP_FAILED", QcFlags::DIP_FAILED),
        ("B_TOTAL_CHECKED", QcFlags::B_TOTAL_CHECKED),
        ("DIP_CHECKED", QcFlags::DIP_CHECKED),
        ("TEMP_CHECKED", QcFlags::TEMP_CHECKED),
        ("TEMP_RANGE", QcFlags::TEMP_RANGE),
        ("TEMP_UNKNOWN", QcFlags::TEMP_UNKNOWN),
        ("CLIPPED", QcFlags::CLIPPED),
    ];
    // The table's index column is the bit number.
    let code: BTreeMap<String, u32> = bits
        .iter()
        .map(|(n, b)| (n.to_string(), b.trailing_zeros()))
        .collect();
    assert_eq!(table("QC flags (`QcFlags`"), code);
}

#[test]
fn reset_reasons_store_status_and_log_messages_in_the_design_document_are_the_codes() {
    let reasons = [
        ("PowerOn", ResetReason::PowerOn),
        ("Watchdog", ResetReason::Watchdog),
        ("HardFault", ResetReason::HardFault),
        ("Panic", ResetReason::Panic),
        ("Software", ResetReason::Software),
        ("Unknown", ResetReason::Unknown),
    ];
    // Fieldless: the discriminant is the declaration position, postcard's index.
    let code: BTreeMap<String, u32> = reasons
        .iter()
        .map(|(n, r)| (n.to_string(), *r as u32))
        .collect();
    assert_eq!(table("Why the probe last reset, `ResetReason`"), code);
    let status = [
        ("NoStore", StoreStatus::NoStore),
        ("Empty", StoreStatus::Empty),
        ("Loaded", StoreStatus::Loaded { generation: 1 }),
        (
            "Refused",
            StoreStatus::Refused {
                generation: 1,
                reason: StoreRefusal::Size,
            },
        ),
        ("Unreadable", StoreStatus::Unreadable(StoreFault::Flash)),
    ];
    let code: BTreeMap<String, u32> = status
        .iter()
        .map(|(n, s)| (n.to_string(), s.variant_index()))
        .collect();
    assert_eq!(
        table("What the calibration store gave at boot, `StoreStatus`"),
        code
    );
    let logs = [
        (
            "Booted",
            LogMsg::Booted {
                reset_reason: ResetReason::PowerOn,
                store: StoreStatus::Empty,
            },
        ),
        ("StoreCommitted", LogMsg::StoreCommitted { generation: 1 }),
        (
            "StoreCommitFailed",
            LogMsg::StoreCommitFailed {
                fault: StoreFault::Full,
            },
        ),
        ("StackHighWater", LogMsg::StackHighWater { bytes: 1 }),
        ("DutyCycle", LogMsg::DutyCycle { busy_per_mille: 1 }),
        ("Board", LogMsg::Board { code: 1, value: 1 }),
    ];
    let code: BTreeMap<String, u32> = logs
        .iter()
        .map(|(n, l)| (n.to_string(), l.variant_index()))
        .collect();
    assert_eq!(table("What a probe reports unasked, `LogMsg`"), code);
}
