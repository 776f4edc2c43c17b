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
