//! The §2.2 filters: taps against scipy, the paper's design example, the paper's
//! field-data experiment, and the streaming FIR against direct convolution.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use core::f64::consts::PI;
use mwd_core::filter::{
    magnitude_response, DesignError, FirCoefficients, FirHistories, FirSpec, FirState, LimitConfig,
    Window, WindowFamily,
};
use mwd_core::pipeline::ChannelFilter;

fn paper() -> FirSpec {
    FirSpec::Paper {
        sample_rate: 20.0,
        f0: 0.5,
        n: 0.5,
        ct: 0.8,
        window: WindowFamily::Hamming,
        attenuation_db: None,
    }
}

fn taps_of(spec: FirSpec) -> Vec<f64> {
    let plan = spec.plan().unwrap();
    let mut buf = vec![0.0; plan.taps];
    plan.taps_into(&mut buf).unwrap();
    buf
}

/// `fixtures/kaiser-reference.json`, made by `fixtures/kaiser_reference.py`:
/// `scipy.signal.kaiser_beta` from 0 to 130 dB (both sides of the 21 and 50 dB
/// branch points), and the attenuation scipy's β inverts to (brentq).
#[test]
fn kaiser_beta_and_its_inverse_equal_scipy() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/kaiser-reference.json"
    ))
    .unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let pairs = |key: &str| -> Vec<(f64, f64)> {
        doc[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect()
    };
    let close = |got: f64, want: f64, rel: f64| {
        (got - want).abs() <= rel * want.abs() || (got == 0.0 && want == 0.0)
    };
    let beta = pairs("beta");
    assert!(beta.len() > 500);
    for &(a, want) in &beta {
        let got = mwd_core::filter::kaiser_beta(a);
        assert!(
            close(got, want, 1e-12),
            "kaiser_beta({a}) = {got}, scipy {want}"
        );
    }
    let atten = pairs("atten");
    assert!(atten.len() > 10);
    for &(b, want) in &atten {
        let got = mwd_core::filter::kaiser_attenuation(b);
        assert!(
            close(got, want, 1e-10),
            "kaiser_attenuation({b}) = {got}, scipy {want}"
        );
    }
}

/// `fixtures/firwin-reference.json`, made by `fixtures/firwin_reference.py`.
#[test]
fn taps_equal_scipy_firwin() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/firwin-reference.json"
    ))
    .unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 30);
    let mut worst = 0.0_f64;
    for c in cases {
        let window = match &c["window"] {
            serde_json::Value::String(s) => match s.as_str() {
                "boxcar" => Window::Rectangular,
                "hann" => Window::Hann,
                "hamming" => Window::Hamming,
                "blackman" => Window::Blackman,
                other => panic!("{other}"),
            },
            serde_json::Value::Array(a) => Window::Kaiser {
                beta: a[1].as_f64().unwrap(),
            },
            other => panic!("{other}"),
        };
        let want: Vec<f64> = c["taps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let got = taps_of(FirSpec::Plain {
            sample_rate: c["fs"].as_f64().unwrap(),
            taps: c["numtaps"].as_u64().unwrap() as usize,
            cutoff: c["cutoff"].as_f64().unwrap(),
            window,
        });
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            worst = worst.max((g - w).abs());
            assert!((g - w).abs() <= 1e-6, "{c}: {g} vs {w}");
        }
    }
    eprintln!("worst |tap − scipy| = {worst:.1e}");
    assert!(worst < 1e-12, "expected agreement to rounding, got {worst}");
}

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

#[test]
fn the_papers_design_example() {
    let plan = paper().plan().unwrap();
    assert_eq!(plan.taps, 111);
    assert_eq!(plan.delay_samples(), 55);
    assert!((plan.delay_seconds() - 2.75).abs() < 1e-12);
    let e = plan.edges.unwrap();
    assert!((e.pass_hz - 0.75).abs() < 1e-12 && (e.stop_hz - 1.35).abs() < 1e-12);
    assert!((e.transition - 0.1885).abs() < 5e-5, "Δω {}", e.transition);
    assert!((plan.cutoff_hz - 1.05).abs() < 1e-12);
    let h = taps_of(paper());
    // Stopband: at and beyond 1.35 Hz up to Nyquist, on a fine grid.
    let stop = (0..=20_000)
        .map(|k| 1.35 + (10.0 - 1.35) * f64::from(k) / 20_000.0)
        .map(|f| -db(magnitude_response(&h, f, 20.0)))
        .fold(f64::INFINITY, f64::min);
    // Passband: 0 … 0.75 Hz.
    let pass = (0..=5_000)
        .map(|k| 0.75 * f64::from(k) / 5_000.0)
        .map(|f| db(magnitude_response(&h, f, 20.0)).abs())
        .fold(0.0, f64::max);
    eprintln!("paper design: N 111, stopband ≥ {stop:.2} dB, passband deviation ≤ {pass:.4} dB");
    assert!(stop >= 50.0, "stopband attenuation {stop} dB");
    assert!(pass <= 0.1, "passband deviation {pass} dB");
}

#[test]
fn other_windows_follow_the_table() {
    for (w, n, a) in [
        (WindowFamily::Rectangular, 31, 21.0),
        (WindowFamily::Hann, 105, 44.0),
        (WindowFamily::Blackman, 185, 74.0),
    ] {
        let spec = FirSpec::Paper {
            sample_rate: 20.0,
            f0: 0.5,
            n: 0.5,
            ct: 0.8,
            window: w,
            attenuation_db: None,
        };
        let plan = spec.plan().unwrap();
        assert_eq!((plan.taps, plan.predicted_attenuation_db), (n, a), "{w:?}");
    }
    // Kaiser: order from N = (A − 8)/(2.285·Δω) + 1, β = 0.1102·(A − 8.7).
    let spec = FirSpec::Paper {
        sample_rate: 20.0,
        f0: 0.5,
        n: 0.5,
        ct: 0.8,
        window: WindowFamily::Kaiser,
        attenuation_db: Some(60.0),
    };
    let plan = spec.plan().unwrap();
    let dw = 2.0 * PI * 0.6 / 20.0;
    let n = ((60.0 - 8.0) / (2.285 * dw) + 1.0).ceil() as usize;
    assert_eq!(plan.taps, n | 1);
    assert_eq!(
        plan.window,
        Window::Kaiser {
            beta: 0.1102 * (60.0 - 8.7)
        }
    );
    let h = taps_of(spec);
    let stop = (0..=5_000)
        .map(|k| 1.35 + 8.65 * f64::from(k) / 5_000.0)
        .map(|f| -db(magnitude_response(&h, f, 20.0)))
        .fold(f64::INFINITY, f64::min);
    assert!(stop >= 59.0, "Kaiser 60 dB design reaches {stop} dB");
}

#[test]
fn bad_design_parameters_are_refused() {
    let plain = |taps, cutoff, window| {
        FirSpec::Plain {
            sample_rate: 20.0,
            taps,
            cutoff,
            window,
        }
        .plan()
    };
    assert!(matches!(
        plain(111, 10.0, Window::Hamming),
        Err(DesignError::CutoffOutOfRange { .. })
    ));
    assert!(matches!(
        plain(111, 0.0, Window::Hamming),
        Err(DesignError::CutoffOutOfRange { .. })
    ));
    assert!(matches!(
        plain(111, f64::NAN, Window::Hamming),
        Err(DesignError::NonFinite("cutoff"))
    ));
    assert_eq!(
        plain(110, 1.0, Window::Hamming),
        Err(DesignError::EvenTaps(110))
    );
    assert!(matches!(
        plain(5001, 1.0, Window::Hamming),
        Err(DesignError::TooManyTaps { .. })
    ));
    assert_eq!(
        plain(11, 1.0, Window::Kaiser { beta: -1.0 }),
        Err(DesignError::NegativeBeta(-1.0))
    );
    let paper = |f0, ct, window, attenuation_db| {
        FirSpec::Paper {
            sample_rate: 20.0,
            f0,
            n: 0.5,
            ct,
            window,
            attenuation_db,
        }
        .plan()
    };
    assert_eq!(
        paper(0.5, 0.0, WindowFamily::Hamming, None),
        Err(DesignError::NotPositive("Ct"))
    );
    assert_eq!(
        paper(0.5, -0.2, WindowFamily::Hamming, None),
        Err(DesignError::NotPositive("Ct"))
    );
    assert!(matches!(
        paper(5.0, 0.8, WindowFamily::Hamming, None),
        Err(DesignError::StopEdgeAboveNyquist { .. })
    ));
    assert!(matches!(
        paper(0.5, 0.8, WindowFamily::Hamming, Some(60.0)),
        Err(DesignError::AttenuationUnreachable {
            window: "hamming",
            ..
        })
    ));
    assert_eq!(
        paper(0.5, 0.8, WindowFamily::Kaiser, None),
        Err(DesignError::AttenuationRequired)
    );
    // A transition so narrow the order explodes: the estimate is reported, not a
    // saturated count.
    assert!(matches!(
        FirSpec::Paper {
            sample_rate: 20.0,
            f0: 0.5,
            n: 0.5,
            ct: 1e-6,
            window: WindowFamily::Blackman,
            attenuation_db: None
        }
        .plan(),
        Err(DesignError::OrderTooLarge { .. })
    ));
    // Blackman needs 185 taps: too many for a 111-tap filter, and for a 111 buffer.
    let h = taps_of(FirSpec::Paper {
        sample_rate: 20.0,
        f0: 0.5,
        n: 0.5,
        ct: 0.8,
        window: WindowFamily::Blackman,
        attenuation_db: None,
    });
    let err = FirCoefficients::<f32, 111>::new(&h.iter().map(|&x| x as f32).collect::<Vec<_>>())
        .unwrap_err();
    assert_eq!((err.taps, err.capacity), (185, 111));
    let plan = FirSpec::Paper {
        sample_rate: 20.0,
        f0: 0.5,
        n: 0.5,
        ct: 0.8,
        window: WindowFamily::Blackman,
        attenuation_db: None,
    }
    .plan()
    .unwrap();
    let mut small = [0.0_f32; 111];
    assert!(matches!(
        plan.taps_into(&mut small),
        Err(DesignError::TooManyTaps {
            needed: 185,
            max: 111
        })
    ));
}

/// The textbook convolution `y[n] = Σ h[k]·x[n−k]` (zero before the start): the
/// oracle the streaming FIR is checked against.
fn direct_convolution(h: &[f64], x: &[f64], y: &mut [f64]) {
    for (n, out) in y.iter_mut().enumerate().take(x.len()) {
        *out = h
            .iter()
            .enumerate()
            .filter_map(|(k, hk)| n.checked_sub(k).and_then(|j| x.get(j)).map(|xj| hk * xj))
            .sum();
    }
}

#[test]
fn a_negative_n_is_reported_as_n_with_its_value() {
    let spec = |n| FirSpec::Paper {
        sample_rate: 20.0,
        f0: 0.5,
        n,
        ct: 0.8,
        window: WindowFamily::Hamming,
        attenuation_db: None,
    };
    let err = spec(-0.5).plan().unwrap_err();
    assert_eq!(
        err,
        DesignError::Negative {
            name: "n",
            value: -0.5
        }
    );
    assert_eq!(err.to_string(), "n must be ≥ 0 (got -0.5)");
    // n = 0 is allowed: the pass edge is then f0 itself.
    assert_eq!(spec(0.0).plan().unwrap().edges.unwrap().pass_hz, 0.5);
}

#[test]
fn a_plan_without_taps_is_refused_not_underflowed() {
    let mut plan = paper().plan().unwrap();
    plan.taps = 0;
    let mut out = [0.0_f64; 8];
    assert_eq!(
        plan.taps_into(&mut out),
        Err(DesignError::NotPositive("taps"))
    );
    assert_eq!(plan.delay_samples(), 0);
    // Tap count 1 is the smallest plan: h = [1].
    plan.taps = 1;
    assert_eq!(plan.taps_into(&mut out).unwrap(), &[1.0]);
}

#[test]
fn each_window_family_designs_with_its_own_window() {
    // Before, every family that was not matched by name fell to Blackman.
    let cases = [
        (WindowFamily::Rectangular, None, "rectangular", 1.8),
        (WindowFamily::Hann, None, "hann", 6.2),
        (WindowFamily::Hamming, None, "hamming", 6.6),
        (WindowFamily::Blackman, None, "blackman", 11.0),
    ];
    for (family, attenuation_db, name, k) in cases {
        let plan = FirSpec::Paper {
            sample_rate: 20.0,
            f0: 0.5,
            n: 0.5,
            ct: 0.8,
            window: family,
            attenuation_db,
        }
        .plan()
        .unwrap();
        assert_eq!(plan.window.name(), name);
        // Order k·π/Δω, rounded up to odd (Δω = 0.1885 rad/sample).
        let n = (k * PI / 0.188_495_559_215_387_6 - 1e-9).ceil() as usize;
        assert_eq!(plan.taps, n.max(3) | 1, "{name}");
    }
    let kaiser = FirSpec::Paper {
        sample_rate: 20.0,
        f0: 0.5,
        n: 0.5,
        ct: 0.8,
        window: WindowFamily::Kaiser,
        attenuation_db: Some(60.0),
    }
    .plan()
    .unwrap();
    assert!(matches!(kaiser.window, Window::Kaiser { .. }));
}

#[test]
fn a_spec_moves_to_another_sample_rate() {
    let at_40 = paper().with_sample_rate(40.0);
    assert_eq!(at_40.sample_rate(), 40.0);
    assert_eq!(paper().sample_rate(), 20.0);
    // Twice the rate, the same band edges in Hz: twice the order.
    assert_eq!(at_40.plan().unwrap().taps, 221);
}

struct XorShift(u64);
impl XorShift {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn streaming_fir_equals_direct_convolution() {
    let h = taps_of(paper());
    let mut rng = XorShift(0x2545_F491_4F6C_DD1D);
    let x: Vec<f64> = (0..3000).map(|_| rng.next() * 2.0 - 1.0).collect();
    let mut want = vec![0.0; x.len()];
    direct_convolution(&h, &x, &mut want);

    let h32: Vec<f32> = h.iter().map(|&v| v as f32).collect();
    let c32 = FirCoefficients::<f32, 111>::new(&h32).unwrap();
    let mut s32 = FirState::new();
    let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let mut y32 = vec![0.0_f32; x.len()];
    // Half per sample, half as a block: the two APIs share the state.
    let (a, b) = x32.split_at(1500);
    let (ya, yb) = y32.split_at_mut(1500);
    for (x, y) in a.iter().zip(ya.iter_mut()) {
        *y = s32.process(&c32, *x);
    }
    assert_eq!(s32.process_block(&c32, b, yb), 1500);
    let worst32 = y32
        .iter()
        .zip(&want)
        .map(|(a, b)| (f64::from(*a) - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst32 <= 1e-6,
        "f32 streaming vs direct convolution: {worst32}"
    );

    // f64 with spare capacity (zero padding) must agree to rounding.
    let c64 = FirCoefficients::<f64, 128>::new(&h).unwrap();
    let mut s64 = FirState::new();
    let mut y64 = x.clone();
    s64.process_in_place(&c64, &mut y64);
    let worst64 = y64
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst64 <= 1e-14, "f64: {worst64}");
    eprintln!("streaming vs direct convolution: f32 {worst32:.1e}, f64 {worst64:.1e}");
    assert_eq!(c64.delay(), 55);
}

/// Six channels' histories in 7N samples give each channel the direct
/// convolution, independently, for the paper's taps, asymmetric taps and tiny
/// filters (whose runs have no room to spare), across many block moves.
#[test]
fn shared_histories_equal_direct_convolution_per_channel() {
    fn check<const N: usize>(h: &[f64]) {
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15 ^ h.len() as u64);
        let x: Vec<[f64; 6]> = (0..5 * N + 41)
            .map(|_| core::array::from_fn(|_| rng.next() * 2.0 - 1.0))
            .collect();
        let c = FirCoefficients::<f64, N>::new(h).unwrap();
        let mut hist = FirHistories::<f64, N>::new();
        let mut worst = 0.0_f64;
        let mut wants = Vec::new();
        for ch in 0..6 {
            let xs: Vec<f64> = x.iter().map(|v| v[ch]).collect();
            let mut want = vec![0.0; xs.len()];
            direct_convolution(h, &xs, &mut want);
            wants.push(want);
        }
        for (k, v) in x.iter().enumerate() {
            for ch in 0..6 {
                let y = hist.process(ch, &c, v[ch]);
                worst = worst.max((y - wants[ch][k]).abs());
            }
        }
        assert!(worst <= 1e-14, "N {N}, {} taps: {worst}", h.len());
        assert_eq!(hist.process(6, &c, 1.0), 0.0);
    }
    let paper = taps_of(paper());
    check::<111>(&paper);
    check::<128>(&paper);
    check::<7>(&[0.1, 0.2, 0.3, 0.4, 0.3, 0.2, 0.1]);
    check::<5>(&[0.5, -0.25, 1.0, 0.125, 2.0]);
    check::<2>(&[0.5, 0.25]);
    check::<1>(&[0.75]);
}

/// The paper's field-data check: DC + a low-frequency data signal + high-frequency
/// interference + spikes, through limit filter and FIR, in f32 as the probe runs it.
#[test]
fn field_data_experiment() {
    const FS: f64 = 20.0;
    const LEN: usize = 4000;
    let (dc, a_data, f_data, a_hf, f_hf) = (0.5, 0.1, 0.5, 0.05, 4.0);
    let step_at = 2600;
    let step = 1.0;
    let mut rng = XorShift(7);
    let clean = |n: usize| {
        let t = n as f64 / FS;
        dc + a_data * (2.0 * PI * f_data * t).sin() + if n >= step_at { step } else { 0.0 }
    };
    let hf = |n: usize| a_hf * (2.0 * PI * f_hf * n as f64 / FS + 0.3).sin();
    // Single-sample spikes of 0.5…3 units, either sign, one every 150–250 samples (so
    // at most one is inside the 111-tap window at a time), none near the step.
    let mut spikes = vec![0.0; LEN];
    let mut n = 120;
    while n < LEN {
        if n.abs_diff(step_at) > 20 {
            let sign = if rng.next() < 0.5 { -1.0 } else { 1.0 };
            spikes[n] = sign * (0.5 + 2.5 * rng.next());
        }
        n += 150 + (rng.next() * 100.0) as usize;
    }
    let h: Vec<f32> = taps_of(paper()).iter().map(|&v| v as f32).collect();
    let fir = FirCoefficients::<f32, 111>::new(&h).unwrap();
    let max_h = h.iter().fold(0.0_f32, |m, v| m.max(v.abs()));
    let max_step = 0.15_f32;
    let limit = LimitConfig::new(max_step, 5).unwrap();
    let run = |signal: &dyn Fn(usize) -> f64, use_limit: bool| -> Vec<f64> {
        let cfg = if use_limit {
            limit
        } else {
            LimitConfig::new(1e9, 0).unwrap()
        };
        let mut ch = ChannelFilter::<f32, 111>::new();
        (0..LEN)
            .map(|n| f64::from(ch.process(&cfg, &fir, signal(n) as f32).unwrap().0))
            .collect()
    };
    let data_only = run(&|n| clean(n), true);
    let with_hf = run(&|n| clean(n) + hf(n), true);
    let full = run(&|n| clean(n) + hf(n) + spikes[n], true);
    let unlimited = run(&|n| clean(n) + hf(n) + spikes[n], false);
    let delay = 55;
    let steady = |n: usize| n >= 400 && !(step_at..step_at + 5 + 111 + 5).contains(&n);

    // 1. Interference attenuated by ≥ 50 dB.
    let hf_left = (0..LEN)
        .filter(|&n| steady(n))
        .map(|n| (with_hf[n] - data_only[n]).abs())
        .fold(0.0, f64::max);
    let attenuation = 20.0 * (a_hf / hf_left).log10();
    // 2. The data signal passes with ≤ 1 % amplitude error after the known delay.
    let data_err = (0..LEN)
        .filter(|&n| steady(n))
        .map(|n| (data_only[n] - clean(n - delay)).abs())
        .fold(0.0, f64::max);
    // 3. Spikes: with the limit filter the output moves by at most one held sample's
    //    worth (≤ max_step·max|h|); without it a spike shows at ≥ 0.5·max|h|.
    let spike_trace = (0..LEN)
        .filter(|&n| steady(n))
        .map(|n| (full[n] - with_hf[n]).abs())
        .fold(0.0, f64::max);
    let unlimited_trace = (0..LEN)
        .filter(|&n| steady(n))
        .map(|n| (unlimited[n] - with_hf[n]).abs())
        .fold(0.0, f64::max);
    let spike_bound = f64::from(max_step * max_h);
    // 4. The genuine step (10× the allowed deviation) is followed: after
    //    re-acquisition (5 samples) and the FIR length, the output is back on the
    //    delayed clean signal.
    let after_step = (step_at + 5 + 111..LEN)
        .map(|n| (full[n] - clean(n - delay)).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "field data: interference −{attenuation:.1} dB, data error {:.3} % of amplitude, \
         spike trace {spike_trace:.2e} (bound {spike_bound:.2e}; {unlimited_trace:.2e} without the limit filter), \
         after step {after_step:.2e}",
        100.0 * data_err / a_data
    );
    assert!(
        attenuation >= 50.0,
        "interference attenuated by {attenuation} dB"
    );
    assert!(data_err <= 0.01 * a_data, "data error {data_err}");
    assert!(
        spike_trace <= spike_bound,
        "spike trace {spike_trace} > {spike_bound}"
    );
    assert!(
        unlimited_trace >= 0.5 * f64::from(max_h),
        "the test signal has real spikes"
    );
    // Back to normal operation: data error plus at most a spike's trace.
    assert!(
        after_step <= 0.01 * a_data + spike_bound,
        "after the step: {after_step}"
    );
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]

    /// However the input is cut into blocks, block and per-sample filtering agree.
    #[test]
    fn block_splits_do_not_change_the_output(
        cuts in proptest::collection::vec(0usize..300, 1..12),
        seed in 1u64..u64::MAX,
    ) {
        let h = taps_of(paper());
        let c = FirCoefficients::<f64, 111>::new(&h).unwrap();
        let mut rng = XorShift(seed);
        let x: Vec<f64> = (0..cuts.iter().sum::<usize>()).map(|_| rng.next() - 0.5).collect();
        let mut per_sample = FirState::new();
        let want: Vec<f64> = x.iter().map(|v| per_sample.process(&c, *v)).collect();
        let mut blocks = FirState::new();
        let mut got = vec![0.0; x.len()];
        let mut at = 0;
        for n in cuts {
            blocks.process_block(&c, &x[at..at + n], &mut got[at..at + n]);
            at += n;
        }
        for (a, b) in got.iter().zip(&want) {
            proptest::prop_assert!((a - b).abs() <= 1e-15, "{a} vs {b}");
        }
        proptest::prop_assert_eq!(blocks, per_sample);
    }
}
