//! The six-channel probe pipeline: a probe at rest reads its true vectors through
//! linearize → limit → FIR → align, and a spike on one channel is held.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::filter::{FirCoefficients, FirSpec, LimitConfig};
use mwd_core::pipeline::{PipelineState, ProbePipeline, SurveyCheck};
use mwd_core::{
    ideal_vectors, AxisPolynomial, EarthField, Misalignment, NonOrthogonality, Orientation,
    ProbeCorrection, ProbeModel, QcLimits, ReferenceField, Survey, TriadModel, Vec3,
};

fn model() -> ProbeModel<f64> {
    let axis = |b: f64, s: f64, c2: f64, c3: f64| AxisPolynomial {
        full_scale: 8_388_608.0,
        coefficients: [b, s, c2, c3],
    };
    ProbeModel {
        accelerometer: TriadModel {
            axes: [
                axis(0.012, 2.5, 0.004, -0.006),
                axis(-0.008, 2.47, -0.003, 0.005),
                axis(0.005, 2.53, 0.002, -0.004),
            ],
            non_orthogonality: NonOrthogonality {
                w_xy: 0.0021,
                w_xz: -0.0015,
                w_yz: 0.0032,
            },
            misalignment: Misalignment {
                alpha: 0.35,
                beta: -0.22,
                gamma: 0.18,
            },
        },
        magnetometer: TriadModel {
            axes: [
                axis(180.0, 101_000.0, 150.0, -220.0),
                axis(-95.0, 99_200.0, -120.0, 180.0),
                axis(60.0, 100_400.0, 90.0, -140.0),
            ],
            non_orthogonality: NonOrthogonality {
                w_xy: -0.0018,
                w_xz: 0.0026,
                w_yz: -0.0012,
            },
            misalignment: Misalignment {
                alpha: -0.41,
                beta: 0.27,
                gamma: -0.33,
            },
        },
    }
}

#[test]
fn a_probe_at_rest_reads_its_orientation_and_ignores_a_spike() {
    let m = model();
    let truth_probe = ProbeCorrection::new(&m);
    let o = Orientation {
        inclination: 37.0,
        azimuth: 211.0,
        toolface: 95.0,
    };
    let (g, b) = ideal_vectors(o, EarthField::DAGANG);
    let (g_raw, b_raw) = truth_probe.sense(g, b).unwrap();

    let plan = FirSpec::paper_example(20.0).plan().unwrap();
    let mut taps = [0.0_f32; 111];
    plan.taps_into(&mut taps).unwrap();
    let mut state = PipelineState::new();
    let mut p = ProbePipeline::<f32, 111>::new(
        &mut state,
        ProbeCorrection::new(&m.cast()),
        FirCoefficients::new(&taps).unwrap(),
        LimitConfig::new(0.02, 5).unwrap(),
        LimitConfig::new(500.0, 5).unwrap(),
    );
    let mut worst = [0.0_f64; 2];
    for n in 0..300 {
        // A 0.5 g spike on gy at sample 150.
        let g_in = if n == 150 {
            g_raw + Vec3::new(0.0, 0.2 * 8_388_608.0, 0.0)
        } else {
            g_raw
        };
        let out = p.push(g_in.cast(), b_raw.cast()).unwrap();
        assert_eq!(out.settled, n >= 110, "sample {n}");
        assert_eq!(out.held, if n == 150 { 0b10 } else { 0 }, "sample {n}");
        let s = Survey::from_vectors(out.gravity.cast::<f64>(), out.field.cast::<f64>()).unwrap();
        worst[0] = worst[0].max((s.inclination - 37.0).abs());
        worst[1] = worst[1].max(mwd_core::angle_difference(s.azimuth.unwrap(), 211.0).abs());
    }
    // f32 all the way: the FIR sums 111 products, so allow a few 1e-4 degrees.
    assert!(
        worst[0] < 5e-4 && worst[1] < 5e-4,
        "INC/AZ error through the pipeline {worst:?}"
    );
}

/// The whole pipeline to a checked survey: the orientation comes out, and QC
/// passes against the true field but names the dip when the reference dip is 1°
/// off (its 0.45° tolerance) and Btotal when the reference is 400 nT off (300 nT).
#[test]
fn push_survey_reads_the_orientation_and_checks_it_against_the_reference() {
    let m = model();
    let o = Orientation {
        inclination: 62.0,
        azimuth: 48.0,
        toolface: 300.0,
    };
    let field = EarthField::DAGANG;
    let (g, b) = ideal_vectors(o, field);
    let (g_raw, b_raw) = ProbeCorrection::new(&m).sense(g, b).unwrap();
    let plan = FirSpec::paper_example(20.0).plan().unwrap();
    let mut taps = [0.0_f64; 111];
    plan.taps_into(&mut taps).unwrap();
    let run = |reference: ReferenceField<f64>| {
        let mut state = PipelineState::new();
        let mut p = ProbePipeline::<f64, 111>::new(
            &mut state,
            ProbeCorrection::new(&m),
            FirCoefficients::new(&taps).unwrap(),
            LimitConfig::new(0.02, 5).unwrap(),
            LimitConfig::new(500.0, 5).unwrap(),
        );
        p.set_check(SurveyCheck {
            reference,
            limits: QcLimits::industry(),
        });
        let mut last = None;
        for _ in 0..120 {
            last = p.push_survey(g_raw, b_raw);
        }
        let out = last.unwrap();
        assert!(out.vectors.settled);
        out.checked.unwrap()
    };
    let truth = ReferenceField::new(1.0, Some(field.b_total), Some(field.dip)).unwrap();
    let c = run(truth);
    assert!((c.survey.inclination - 62.0).abs() < 1e-9, "{c:?}");
    assert!(mwd_core::angle_difference(c.survey.azimuth.unwrap(), 48.0).abs() < 1e-9);
    assert!((c.survey.gravity_toolface.unwrap() - 300.0).abs() < 1e-9);
    assert!(c.qc.pass(), "{c:?}");
    let c = run(ReferenceField::new(1.0, Some(field.b_total), Some(field.dip + 1.0)).unwrap());
    let dip = c.qc.dip.unwrap();
    assert!(!dip.pass && (dip.deviation + 1.0).abs() < 1e-9, "{dip:?}");
    assert!(c.qc.g_total.pass && c.qc.b_total.unwrap().pass && !c.qc.pass());
    let c = run(ReferenceField::new(1.0, Some(field.b_total + 400.0), Some(field.dip)).unwrap());
    let bt = c.qc.b_total.unwrap();
    assert!(!bt.pass && (bt.deviation + 400.0).abs() < 1e-6, "{bt:?}");
}
