//! `ProbeConfig`: the defaults are the paper's and DESIGN.md's numbers, and a
//! configuration that cannot run is refused with a typed error instead of being
//! replaced by something else (a pass-through FIR, limits off).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::filter::{DesignError, LimitConfigError};
use mwd_core::pipeline::PipelineState;
use mwd_hal::link::{Request, Response};
use mwd_probe::{ConfigError, Fixed, LimitSetting, ProbeConfig, ProbeServer, FIR_CAPACITY};

fn info(config: &ProbeConfig) -> Result<mwd_hal::link::ProbeInfo, ConfigError> {
    let mut state = PipelineState::<f32, FIR_CAPACITY>::new();
    let mut blobs = mwd_probe::BlobBuffers::new();
    let mut p: ProbeServer<FIR_CAPACITY> = ProbeServer::new(&mut state, &mut blobs, config)?;
    match p.handle(Request::GetInfo, &mut Fixed) {
        Response::Info(i) => Ok(i),
        r => panic!("{r:?}"),
    }
}

#[test]
fn the_defaults_are_the_papers_filter_and_designs_tolerances() {
    let c = ProbeConfig::new("probe 1.0", true);
    assert_eq!(c.sample_rate_hz(), 20.0);
    // The paper's design at 20 Hz: N = 111, and the capacity is made for it.
    assert_eq!(c.fir_taps().unwrap(), 111);
    assert_eq!(FIR_CAPACITY, 111);
    assert_eq!(
        c.calibrated_limits.accelerometer,
        LimitSetting::On {
            max_step: 0.2,
            reacquire_after: 5
        }
    );
    assert_eq!(
        c.calibrated_limits.magnetometer,
        LimitSetting::On {
            max_step: 5000.0,
            reacquire_after: 5
        }
    );
    assert_eq!(c.uncalibrated_limits.accelerometer, LimitSetting::Off);
    assert_eq!(c.uncalibrated_limits.magnetometer, LimitSetting::Off);
    // DESIGN.md: 2.5 mg, 300 nT, 0.45°.
    let q = c.qc_limits;
    assert_eq!((q.g_total(), q.b_total(), q.dip()), (0.0025, 300.0, 0.45));
    let i = info(&c).unwrap();
    assert_eq!(
        (
            i.firmware.as_str(),
            i.simulated,
            i.sample_rate_hz,
            i.fir_taps
        ),
        ("probe 1.0", true, 20.0, 111)
    );
}

#[test]
fn a_design_beyond_the_capacity_is_refused_with_both_numbers() {
    // 40 Hz: the same band edges in Hz are half as wide in rad/sample, so the
    // order doubles: ⌈6.6π / 0.0942⌉ = 220 → 221 (odd).
    let c = ProbeConfig::default().with_sample_rate(40.0);
    let err = info(&c).unwrap_err();
    assert_eq!(
        err,
        ConfigError::FirCapacity {
            needed: 221,
            capacity: 111
        }
    );
    assert_eq!(
        err.to_string(),
        "the FIR design needs 221 taps, but the probe's FIR capacity is 111"
    );
    assert_eq!(c.fir_taps().unwrap(), 221, "the design itself is fine");
}

#[test]
fn a_shorter_design_runs_and_info_reports_its_real_taps() {
    // 10 Hz: ⌈6.6π / 0.377⌉ = 55 taps, zero-padded in the 111-tap filter.
    let c = ProbeConfig::default().with_sample_rate(10.0);
    let i = info(&c).unwrap();
    assert_eq!((i.sample_rate_hz, i.fir_taps), (10.0, 55));
}

#[test]
fn a_design_that_cannot_be_made_is_refused() {
    // 2 Hz: the stop edge 1.35 Hz is above Nyquist (1 Hz).
    let err = info(&ProbeConfig::default().with_sample_rate(2.0)).unwrap_err();
    assert!(
        matches!(
            err,
            ConfigError::FirDesign(DesignError::StopEdgeAboveNyquist { .. })
        ),
        "{err}"
    );
    assert!(err
        .to_string()
        .starts_with("the FIR cannot be designed: stop edge 1.35 Hz"));
}

#[test]
fn unusable_limits_and_qc_tolerances_are_refused() {
    let mut c = ProbeConfig::default();
    c.calibrated_limits.magnetometer = LimitSetting::On {
        max_step: -1.0,
        reacquire_after: 5,
    };
    let err = info(&c).unwrap_err();
    assert_eq!(
        err,
        ConfigError::Limit {
            which: "calibrated",
            triad: "magnetometer",
            error: LimitConfigError::MaxStep
        }
    );
    assert!(err
        .to_string()
        .starts_with("calibrated magnetometer limit: "));
    // QC limits are checked where they are made: a NaN tolerance cannot reach a
    // probe's configuration at all.
    assert!(mwd_core::QcLimits::new(0.0025_f32, 300.0, f32::NAN).is_err());
}

// ---- The ADC's clock ----

use mwd_hal::ads131m06::clock::{Osr, RateError, NOMINAL_CLKIN_HZ};

#[test]
fn the_default_adc_rate_is_osr_4096_on_the_nominal_clock() {
    let c = ProbeConfig::default();
    assert_eq!(c.adc.clkin_hz, 8_192_000);
    assert_eq!(NOMINAL_CLKIN_HZ, 8_192_000);
    let s = c.adc_clock().unwrap();
    // 8 192 000 / (2 · 4096) = 1000 SPS.
    assert_eq!(s.osr, Osr::X4096);
    assert_eq!(s.data_rate_hz(), 1000.0);
    assert_eq!(s.data_rate_hz(), c.adc_rate_hz());
    info(&c).unwrap();
}

#[test]
fn an_adc_rate_no_osr_gives_is_refused_naming_the_achievable_rates() {
    // 1200 SPS: a whole multiple of 20 Hz the decimator can be designed for,
    // but 8.192 MHz / (2·OSR) gives 1000 or 2000, not 1200.
    let c = ProbeConfig::default().with_adc_rate(1200.0);
    let err = info(&c).unwrap_err();
    assert_eq!(
        err,
        ConfigError::AdcRate(RateError::Unachievable {
            rate_hz: 1200.0,
            clkin_hz: 8_192_000,
            below: Some(Osr::X4096),
            above: Some(Osr::X2048)
        })
    );
    assert_eq!(
        err.to_string(),
        "no ADS131M06 oversampling ratio gives 1200 SPS on a master clock of 8192000 Hz \
         (f_DATA = f_CLKIN / (2·OSR)); the nearest are 1000 and 2000 SPS; achievable: \
         251.969, 500, 1000, 2000, 4000, 8000, 16000, 32000 SPS"
    );
    // 240 SPS is refused on 8.192 MHz, and runs on a clock made for it:
    // 240 · 2 · 16256 = 7 802 880 Hz.
    let c = ProbeConfig::default().with_adc_rate(240.0);
    assert!(matches!(info(&c), Err(ConfigError::AdcRate(_))));
    let mut c = c;
    c.adc.clkin_hz = 7_802_880;
    assert_eq!(c.adc_clock().unwrap().osr, Osr::X16256);
    info(&c).unwrap();
    // A clock beyond the power mode's range.
    let mut c = ProbeConfig::default();
    c.adc.clkin_hz = 9_000_000;
    assert!(matches!(
        info(&c),
        Err(ConfigError::AdcRate(RateError::ClockOutOfRange { .. }))
    ));
}

#[test]
fn a_pass_through_polls_a_free_running_adc_and_is_not_checked() {
    // with_adc_rate(20): one conversion per sample, the old polling; 20 SPS is
    // the rate it reads at, not the ADC's data rate.
    let c = ProbeConfig::default().with_adc_rate(20.0);
    assert!(c.adc_clock().is_err());
    info(&c).unwrap();
}
