//! The anti-alias decimator against scipy (`fixtures/decimator-reference.json`,
//! made by `fixtures/decimator_reference.py`): the same cascade (stages, taps),
//! its magnitude response on a grid, its aliasing attenuation and passband
//! flatness, and the streaming cascade's outputs against scipy's `upfirdn` on a
//! test signal; then priming, restarts and refused designs.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::filter::{
    DecimatorCoefficients, DecimatorDesignError, DecimatorError, DecimatorSpec, DecimatorState,
};

const CAP: usize = 256;
const ACC: usize = 64;

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/decimator-reference.json"
    ))
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

#[test]
fn the_cascade_equals_scipys_design_and_response() {
    let doc = reference();
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    let (mut worst_tap, mut worst_h) = (0.0_f64, 0.0_f64);
    for c in cases {
        let adc = c["adc_rate"].as_f64().unwrap();
        let plan = DecimatorSpec::probe(adc).plan().unwrap();
        let coeffs: DecimatorCoefficients<f64, CAP> = plan.coefficients().unwrap();
        let stages = c["stages"].as_array().unwrap();
        assert_eq!(coeffs.stages(), stages.len(), "{adc} SPS: stage count");
        assert_eq!(coeffs.factor() as f64 * 20.0, adc);
        for (i, s) in stages.iter().enumerate() {
            let (m, taps) = coeffs.stage(i).unwrap();
            let want = floats(&s["taps"]);
            assert_eq!(
                m as u64,
                s["factor"].as_u64().unwrap(),
                "{adc} SPS stage {i}"
            );
            assert_eq!(taps, want.len(), "{adc} SPS stage {i}: taps");
            for (k, w) in want.iter().enumerate() {
                worst_tap = worst_tap.max((coeffs.tap(i, k).unwrap() - w).abs());
            }
            assert_eq!(coeffs.tap(i, taps), None);
        }
        for (f, want) in floats(&c["grid_hz"]).iter().zip(floats(&c["magnitude"])) {
            let got = coeffs.magnitude_response(*f, adc);
            worst_h = worst_h.max((got - want).abs());
            assert!(
                (got - want).abs() < 1e-9,
                "{adc} SPS, {f} Hz: {got} vs {want}"
            );
        }
        // Aliasing: everything from 10 Hz to the ADC's Nyquist frequency folds into
        // 0–10 Hz at 20 Hz. Our own scan (0.02 Hz) against scipy's (0.005 Hz).
        let scipy_db = c["alias_attenuation_db"].as_f64().unwrap();
        let mut worst = 0.0_f64;
        let mut f = 10.0;
        while f <= adc / 2.0 {
            worst = worst.max(coeffs.magnitude_response(f, adc));
            f += 0.02;
        }
        let ours = if coeffs.stages() == 0 {
            0.0
        } else {
            -db(worst)
        };
        eprintln!(
            "{adc:6} SPS: stages {:?}, {} taps, aliasing attenuation {ours:.2} dB (scipy {scipy_db:.2} dB), passband deviation {:.1e}, delay {:.1} ms",
            (0..coeffs.stages())
                .map(|i| coeffs.stage(i).unwrap().0)
                .collect::<Vec<_>>(),
            coeffs.taps(),
            c["passband_deviation"].as_f64().unwrap(),
            plan.delay_seconds() * 1e3
        );
        if coeffs.stages() > 0 {
            // Kaiser's order formula is approximate: 90 dB asked, ≥ 88.5 reached.
            assert!(scipy_db >= 88.5 && ours >= 88.5, "{adc}: {ours} {scipy_db}");
            // A coarser scan finds at most the fine scan's peak.
            assert!(ours >= scipy_db - 1e-6, "{adc}: {ours} vs {scipy_db}");
            assert!(c["passband_deviation"].as_f64().unwrap() < 2e-4);
        }
        let dc = coeffs.magnitude_response(0.0, adc);
        assert!((dc - 1.0).abs() < 1e-12, "{adc}: DC gain {dc}");
        let delay = c["delay_seconds"].as_f64().unwrap();
        assert!((plan.delay_seconds() - delay).abs() < 1e-12);
        assert!((coeffs.delay_samples() as f64 / adc - delay).abs() < 1e-12);
    }
    eprintln!("worst |tap − scipy| {worst_tap:.1e}, worst |H − scipy| {worst_h:.1e}");
    assert!(worst_tap < 1e-12, "{worst_tap}");
}

#[test]
fn streaming_from_rest_equals_scipy_upfirdn() {
    let doc = reference();
    for c in doc["cases"].as_array().unwrap() {
        let adc = c["adc_rate"].as_f64().unwrap();
        let coeffs: DecimatorCoefficients<f64, CAP> = DecimatorSpec::probe(adc)
            .plan()
            .unwrap()
            .coefficients()
            .unwrap();
        let want = floats(&c["signal"]["output"]);
        let n = c["signal"]["samples"].as_u64().unwrap() as usize;
        let mut state = DecimatorState::<f64, ACC>::new();
        state.clear();
        let mut got = Vec::new();
        for i in 0..n {
            let t = i as f64 / adc;
            let tau = 2.0 * std::f64::consts::PI;
            let x = 1.0
                + 0.2 * (tau * 37.0 * t).sin()
                + 0.2 * (tau * 113.0 * t + 0.3).sin()
                + 0.01 * (tau * 0.4 * t).sin();
            if let Some([y]) = state.process(&coeffs, [x]) {
                got.push(y);
            }
        }
        assert_eq!(got.len(), want.len(), "{adc} SPS");
        assert_eq!(got.len(), n / coeffs.factor());
        let worst = got
            .iter()
            .zip(&want)
            .map(|(g, w)| (g - w).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{adc} SPS: {worst}");
    }
}

fn probe_1000<T: mwd_core::Real>() -> DecimatorCoefficients<T, CAP> {
    DecimatorSpec::probe(1000.0)
        .plan()
        .unwrap()
        .coefficients()
        .unwrap()
}

#[test]
fn a_primed_state_reads_a_constant_from_its_first_output_and_settles_after_its_span() {
    let c = probe_1000::<f64>();
    assert_eq!(
        (c.factor(), c.taps(), c.accumulators(), c.slots()),
        (50, 128, 20, 135)
    );
    // Span 65 + 62·10 = 685 ADC samples: 14 outputs to settle, delay 342 samples.
    assert_eq!(
        (c.span(), c.settle_outputs(), c.delay_samples()),
        (685, 14, 342)
    );
    let mut s = DecimatorState::<f64, ACC>::new();
    let mut outputs = 0;
    for i in 0..50 * 20 {
        let y = s.process(&c, [53_650.0]).map(|[y]| y);
        assert_eq!(y.is_some(), i % 50 == 49, "sample {i}");
        if let Some(y) = y {
            outputs += 1;
            assert!((y - 53_650.0).abs() < 1e-9, "{y}");
            assert_eq!(s.is_settled(&c), outputs >= 14, "output {outputs}");
        }
    }
}

#[test]
fn a_restart_waits_for_the_next_block_and_keeps_the_blocks_in_place() {
    let c = probe_1000::<f64>();
    let mut s = DecimatorState::<f64, ACC>::new();
    for _ in 0..50 * 30 {
        s.process(&c, [1.0]);
    }
    // Restart 20 samples into a block, at a new level: that block gives nothing,
    // the next is primed with the new level and reads it at once.
    for _ in 0..20 {
        assert_eq!(s.process(&c, [1.0]).map(|[y]| y), None);
    }
    s.reset();
    assert!(!s.is_settled(&c));
    for i in 20..50 {
        assert_eq!(
            s.process(&c, [2.0]).map(|[y]| y),
            None,
            "sample {i} of the restarted block"
        );
    }
    for i in 0..50 {
        let y = s.process(&c, [2.0]).map(|[y]| y);
        assert_eq!(y.is_some(), i == 49);
        if let Some(y) = y {
            assert!((y - 2.0).abs() < 1e-12, "{y}");
        }
    }
    assert_eq!(s.outputs(), 1);
}

#[test]
fn f32_follows_f64() {
    let (c32, c64) = (probe_1000::<f32>(), probe_1000::<f64>());
    let (mut s32, mut s64) = (
        DecimatorState::<f32, ACC>::new(),
        DecimatorState::<f64, ACC>::new(),
    );
    let mut worst = 0.0_f64;
    for i in 0..50 * 100 {
        let t = i as f64 / 1000.0;
        let x = 0.6 + 0.2 * (2.0 * std::f64::consts::PI * 37.0 * t).sin();
        let (a, b) = (s32.process(&c32, [x as f32]), s64.process(&c64, [x]));
        assert_eq!(a.is_some(), b.is_some());
        if let (Some([a]), Some([b])) = (a, b) {
            worst = worst.max((f64::from(a) - b).abs());
        }
    }
    // 0.2 g at 37 Hz is gone (below 1e-5 g after the cascade alone) in both.
    assert!(worst < 1e-6, "{worst}");
}

#[test]
fn the_ratio_must_be_whole_and_the_bands_must_make_sense() {
    use DecimatorDesignError as E;
    let p = DecimatorSpec::probe;
    // 250 SPS is 12.5 × 20 Hz: an ADS131M06 is clocked for a whole multiple instead.
    assert!(matches!(p(250.0).plan(), Err(E::NotAMultiple { .. })));
    assert!(matches!(p(f64::NAN).plan(), Err(E::NonFinite(_))));
    assert!(matches!(p(-1000.0).plan(), Err(E::NotPositive(_))));
    assert!(matches!(p(1e9).plan(), Err(E::RatioTooLarge { .. })));
    assert!(matches!(p(10.0).plan(), Err(E::NotAMultiple { .. })));
    let mut s = p(1000.0);
    s.protect_hz = 11.0;
    assert!(matches!(s.plan(), Err(E::ProtectAboveNyquist { .. })));
    let mut s = p(1000.0);
    s.pass_hz = 10.0;
    assert!(matches!(s.plan(), Err(E::PassAboveProtect { .. })));
    let mut s = p(1000.0);
    s.attenuation_db = 300.0;
    assert!(matches!(s.plan(), Err(E::AttenuationOutOfRange(_))));
    // A cascade too large for its destination is refused, not truncated.
    let plan = p(1000.0).plan().unwrap();
    assert_eq!((plan.taps(), plan.slots()), (128, 135));
    let r: Result<DecimatorCoefficients<f32, 134>, _> = plan.coefficients();
    assert_eq!(
        r,
        Err(E::Coefficients(DecimatorError::TooManyTaps {
            needed: 135,
            capacity: 134,
        }))
    );
    // 20 Hz in, 20 Hz out: no stages, every input an output.
    let c: DecimatorCoefficients<f64, CAP> = p(20.0).plan().unwrap().coefficients().unwrap();
    assert_eq!((c.stages(), c.factor(), c.settle_outputs()), (0, 1, 1));
    let mut st = DecimatorState::<f64, 1>::new();
    assert_eq!(st.process(&c, [3.5]), Some([3.5]));
}

#[test]
fn hand_made_stages_are_checked() {
    let h = [0.25, 0.5, 0.25];
    let nan = [0.25, f64::NAN, 0.25];
    type C = DecimatorCoefficients<f64, 10>;
    assert_eq!(
        C::new(&[(0, &h[..])]),
        Err(DecimatorError::BadFactor {
            stage: 0,
            factor: 0
        })
    );
    assert_eq!(C::new(&[(2, &[][..])]), Err(DecimatorError::NoTaps(0)));
    assert_eq!(
        C::new(&[(2, &nan[..])]),
        Err(DecimatorError::NonFiniteTap(0))
    );
    // Three taps decimating by 2 take 2 × 2 polyphase slots.
    assert_eq!(
        C::new(&[(2, &h[..]), (2, &h[..]), (2, &h[..])]),
        Err(DecimatorError::TooManyTaps {
            needed: 12,
            capacity: 10
        })
    );
    assert!(matches!(
        C::new(&[(2, &h[..]); 5]),
        Err(DecimatorError::TooManyStages(5))
    ));
    // [¼ ½ ¼] decimating by 2, from rest: y[m] = ¼x[2m+1] + ½x[2m] + ¼x[2m−1].
    let c = C::new(&[(2, &h[..])]).unwrap();
    let mut s = DecimatorState::<f64, 2>::new();
    s.clear();
    let ys: Vec<f64> = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
        .iter()
        .filter_map(|x| s.process(&c, [*x]).map(|[y]| y))
        .collect();
    assert_eq!(
        ys,
        vec![
            0.25 * 2.0 + 0.5 * 1.0,
            0.25 * 4.0 + 0.5 * 3.0 + 0.25 * 2.0,
            0.25 * 6.0 + 0.5 * 5.0 + 0.25 * 4.0
        ]
    );
}

/// Six channels in one state decimate as six single-channel states.
#[test]
fn channels_in_one_state_are_independent() {
    let c = probe_1000::<f32>();
    let mut six = DecimatorState::<f32, ACC, 6>::new();
    let mut one: [DecimatorState<f32, ACC>; 6] = Default::default();
    for i in 0..50 * 40 {
        let x: [f32; 6] = core::array::from_fn(|k| (k as f32 + 1.0) * (0.01 * i as f32).sin());
        let a = six.process(&c, x);
        for (k, s) in one.iter_mut().enumerate() {
            assert_eq!(a.map(|v| v[k]), s.process(&c, [x[k]]).map(|[y]| y));
        }
    }
}
