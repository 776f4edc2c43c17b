//! The link protocol's variant indices are written in docs/DESIGN.md; the code must
//! say the same (mwd-hal checks the code against its own constants; this checks the
//! document against the code, so neither can drift).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use mwd_hal::link::{
    BlobBytes, Command, NackReason, ProbeInfo, QcFlags, RawSampleMsg, Request, Response,
    StreamKind, SurveyMsg,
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

#[test]
fn request_indices_in_the_design_document_are_the_codes() {
    let requests = [
        ("Ping", Request::Ping { nonce: 1 }),
        ("GetInfo", Request::GetInfo),
        ("GetCalibration", Request::GetCalibration),
        ("SetCalibration", Request::SetCalibration(BlobBytes::new())),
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
        b_total: 1.0,
        dip: 0.0,
        settled: true,
        calibrated: true,
        qc: QcFlags::default(),
    };
    let responses = [
        ("Pong", Response::Pong { nonce: 1 }),
        (
            "Info",
            Response::Info(ProbeInfo {
                firmware: Default::default(),
                protocol: 2,
                probe_id: Default::default(),
                sample_rate_hz: 20.0,
                fir_taps: 111,
                calibrated: false,
                simulated: false,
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
        ("Calibration", Response::Calibration(BlobBytes::new())),
    ];
    let code: BTreeMap<String, u32> = responses
        .iter()
        .map(|(n, r)| (n.to_string(), r.variant_index()))
        .collect();
    assert_eq!(table("Probe → host, `Response`"), code);
}
