//! Conversions numbered and clipped ones seen: after a gap in the numbering the
//! probe counts what it missed and restarts its filters, so no survey joins data
//! across the gap; a survey whose filters hold a conversion at the ADC's full
//! scale is flagged `CLIPPED` and fails QC.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::pipeline::PipelineState;
use mwd_core::{EarthField, Orientation, ProbeModel};
use mwd_hal::link::{QcFlags, Request, Response, StreamKind, Streamed, SurveyMsg};
use mwd_hal::{FrontEnd, RawSample};
use mwd_probe::sim::{Disturbance, RandomBand, SimulatedFrontEnd, Tone};
use mwd_probe::{BlobBuffers, Fixed, ProbeConfig, ProbeServer, FIR_CAPACITY};

const ADC_RATE: f64 = 1000.0;

fn config() -> ProbeConfig {
    ProbeConfig::new("gaps", true).with_adc_rate(ADC_RATE)
}

fn front_end(o: Orientation<f64>) -> SimulatedFrontEnd {
    let mut fe =
        SimulatedFrontEnd::new(&ProbeModel::identity(), EarthField::DAGANG, 1e-4, 20.0, 3).unwrap();
    fe.orientation = o;
    fe.set_acquisition(ADC_RATE, Disturbance::none()).unwrap();
    fe
}

const A: Orientation<f64> = Orientation {
    inclination: 20.0,
    azimuth: 100.0,
    toolface: 40.0,
};
const B: Orientation<f64> = Orientation {
    inclination: 37.0,
    azimuth: 211.0,
    toolface: 95.0,
};

fn stream(p: &mut ProbeServer<'_, FIR_CAPACITY>) {
    let r = p.handle(
        Request::StartStream {
            kind: StreamKind::Survey,
            decimation: 1,
        },
        &mut Fixed,
    );
    assert!(matches!(r, Response::Ack(_)));
}

fn survey(out: [Option<Streamed>; 2]) -> Option<SurveyMsg> {
    match out {
        [Some(Streamed::Survey(s)), _] => Some(s),
        _ => None,
    }
}

/// The probe settles at A; the reader stalls 250 conversions (the ADC keeps
/// two, 248 are lost) while the probe moves to B. Every survey after the gap is
/// bit for bit that of a probe that never saw A (started at the first block
/// boundary after the gap), so nothing before the gap is in them; they are
/// unsettled until the filters have filled again; `Info` counts the loss.
#[test]
fn a_gap_restarts_the_filters_and_is_counted() {
    let (mut s1, mut b1) = (PipelineState::new(), BlobBuffers::new());
    let mut p: ProbeServer<FIR_CAPACITY> = ProbeServer::new(&mut s1, &mut b1, &config()).unwrap();
    stream(&mut p);
    let r = p.decimation_factor();
    let mut fe = front_end(A);
    let mut settled_before = 0;
    for _ in 0..(r * 200 + 17) {
        let i = fe.next_index();
        let raw = fe.read_sample().unwrap();
        if survey(p.on_numbered_conversion(i, &raw)).is_some_and(|s| s.settled) {
            settled_before += 1;
        }
    }
    assert!(settled_before > 50, "{settled_before}");
    assert_eq!(p.missed_conversions(), (0, 0));
    // The stall: 250 made, 2 still buffered, 248 lost.
    let b = mwd_hal::front_end::Backlog::of(
        fe.next_index().wrapping_add(250),
        fe.next_index(),
        mwd_hal::front_end::ADC_BUFFERED_CONVERSIONS,
    );
    assert_eq!((b.missed, b.buffered), (248, 2));
    fe.skip(b.missed);
    fe.orientation = B;
    // After the gap: the restarted probe, and the conversions from the next
    // block boundary for a fresh probe.
    let mut after: Vec<(u32, RawSample)> = Vec::new();
    for _ in 0..(r * 260) {
        let i = fe.next_index();
        after.push((i, fe.read_sample().unwrap()));
    }
    let mut restarted = Vec::new();
    let mut boundary = None;
    for (k, (i, raw)) in after.iter().enumerate() {
        if let Some(s) = survey(p.on_numbered_conversion(*i, raw)) {
            restarted.push(s);
        }
        if boundary.is_none() && p.block_phase() == 0 {
            boundary = Some(k + 1);
        }
    }
    let info = match p.handle(Request::GetInfo, &mut Fixed) {
        Response::Info(i) => i,
        other => panic!("{other:?}"),
    };
    assert_eq!((info.missed_conversions, info.gaps), (248, 1));
    let boundary = boundary.unwrap();
    let (mut s2, mut b2) = (PipelineState::new(), BlobBuffers::new());
    let mut fresh: ProbeServer<FIR_CAPACITY> =
        ProbeServer::new(&mut s2, &mut b2, &config()).unwrap();
    stream(&mut fresh);
    let mut clean = Vec::new();
    for (_, raw) in &after[boundary..] {
        if let Some(s) = survey(fresh.on_conversion(raw)) {
            clean.push(s);
        }
    }
    // The restarted probe's block in progress at the gap gave nothing.
    assert!(clean.len() > 120, "{}", clean.len());
    assert_eq!(restarted.len(), clean.len());
    let tail = &restarted[..];
    let mut settled = 0;
    for (a, b) in tail.iter().zip(&clean) {
        assert_eq!(
            (a.inc, a.azi, a.gtf, a.g_total, a.b_total, a.settled),
            (b.inc, b.azi, b.gtf, b.g_total, b.b_total, b.settled)
        );
        settled += usize::from(a.settled);
    }
    // Unsettled until the FIR has 111 real decimator outputs again.
    let first_settled = tail.iter().position(|s| s.settled).unwrap();
    assert!(first_settled >= 111, "{first_settled}");
    assert!(settled > 10, "{settled}");
    // And settled at B, not somewhere between A and B.
    let last = tail.last().unwrap();
    assert!(
        (f64::from(last.inc) - B.inclination).abs() < 0.02,
        "{last:?}"
    );
}

/// Under vibration beyond the ±2 g range (0.5 g at 37 Hz, 0.3 g at 113 Hz and
/// 0.3 g rms from 10 to 200 Hz at INC 37°), each survey's `clipped` is the count
/// of full-scale codes the test finds itself in the conversions of the survey's
/// span of blocks; a survey with any is flagged and fails QC, one without is not
/// flagged.
#[test]
fn every_survey_whose_span_holds_a_full_scale_code_is_flagged() {
    let (mut s1, mut b1) = (PipelineState::new(), BlobBuffers::new());
    let mut p: ProbeServer<FIR_CAPACITY> = ProbeServer::new(&mut s1, &mut b1, &config()).unwrap();
    stream(&mut p);
    let r = p.decimation_factor();
    let span = p.survey_span_blocks();
    // The FIR's 111 taps, the decimator's priming blocks, the block under way.
    assert!((113..=128).contains(&span), "{span}");
    let mut fe = front_end(B);
    let mut d = Disturbance::none();
    for (f, a) in [(37.0, 0.5), (113.0, 0.3)] {
        d.accelerometer
            .tones
            .push(Tone {
                frequency_hz: f,
                amplitude: a,
            })
            .unwrap();
    }
    d.accelerometer.random = Some(RandomBand {
        low_hz: 10.0,
        high_hz: 200.0,
        rms: 0.3,
    });
    d.seed = 9;
    fe.set_acquisition(ADC_RATE, d).unwrap();
    // Full-scale codes per block, found here from the counts.
    let mut per_block: Vec<u32> = Vec::new();
    let mut in_block = 0;
    let (mut flagged, mut clean) = (0, 0);
    for n in 1..=(r * 600) {
        let i = fe.next_index();
        let raw = fe.read_sample().unwrap();
        let full = |c: &i32| *c == 0x7F_FFFF || *c == -0x80_0000;
        in_block += raw.accelerometer.iter().chain(&raw.magnetometer).any(full) as u32;
        let out = p.on_numbered_conversion(i, &raw);
        if n % r != 0 {
            assert!(survey(out).is_none());
            continue;
        }
        per_block.push(in_block);
        in_block = 0;
        let s = survey(out).unwrap();
        let expected: u32 = per_block.iter().rev().take(span).sum();
        assert_eq!(u32::from(s.clipped), expected, "block {}", per_block.len());
        assert_eq!(s.qc.0 & QcFlags::CLIPPED != 0, expected > 0);
        if expected > 0 {
            assert!(!s.qc.pass() && s.qc.failures().contains("clipped"), "{s:?}");
            flagged += 1;
        } else {
            clean += 1;
        }
    }
    let clipped_blocks = per_block.iter().filter(|c| **c > 0).count();
    eprintln!(
        "{} blocks, {clipped_blocks} with full-scale codes ({} codes); surveys flagged {flagged}, clean {clean}",
        per_block.len(),
        per_block.iter().sum::<u32>()
    );
    // The vibration does clip, often: a test of the flag, not of its absence.
    assert!(
        clipped_blocks > 20 && flagged > 400,
        "{clipped_blocks} {flagged}"
    );
}
