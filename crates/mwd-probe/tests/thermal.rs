//! A temperature model on the probe: evaluated at the probe's temperature, again
//! only when the temperature has moved more than the step, clamped and flagged
//! (`temp-range`) outside the calibrated range, flagged (`temp-unknown`) without a
//! usable reading, never silently the mid-range model.
//!
//! The simulated front end senses through the drifting truth of
//! `fixtures/thermal-truth.toml` at its oven's temperature; the blob holds that
//! truth itself (it is written as the ideal correction), so a probe running it
//! surveys within its noise at any temperature in the range, while the same truth
//! frozen at mid-range (a single-temperature blob) is off by its drift.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_calib::sim::thermal_truth::ThermalTruth;
use mwd_core::blob::Calibration;
use mwd_core::pipeline::PipelineState;
use mwd_core::{angle_difference, EarthField, Orientation, ThermalProbeModel};
use mwd_hal::link::{Chunk, Command, QcFlags, Request, Response, StreamKind, Streamed, SurveyMsg};
use mwd_hal::FrontEnd;
use mwd_probe::sim::{SimulatedFrontEnd, TemperatureProfile, COUNTS_PER_G, COUNTS_PER_NT};
use mwd_probe::{Fixed, ProbeConfig, ProbeServer, FIR_CAPACITY};

fn truth() -> ThermalTruth {
    ThermalTruth::read(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/thermal-truth.toml"),
    )
    .unwrap()
}

/// The truth's model for raw readings in counts (the front end's): the same
/// polynomials in `raw / full_scale`, with the full scales in counts.
fn in_counts(m: &ThermalProbeModel<f64>) -> ThermalProbeModel<f64> {
    let mut m = *m;
    for a in &mut m.accelerometer.axes {
        a.full_scale *= COUNTS_PER_G;
    }
    for a in &mut m.magnetometer.axes {
        a.full_scale *= COUNTS_PER_NT;
    }
    m
}

fn thermal_blob(t: &ThermalTruth) -> Vec<u8> {
    Calibration::thermal("T-1", 0, &in_counts(&t.model))
        .unwrap()
        .to_bytes()
        .unwrap()
        .to_vec()
}

/// The truth frozen at mid-range: what a single-temperature calibration would be.
fn constant_blob(t: &ThermalTruth) -> Vec<u8> {
    let m = in_counts(&t.model);
    Calibration::new(
        "T-1",
        0,
        mwd_core::ProbeModel {
            accelerometer: m.accelerometer.at_tau(0.0),
            magnetometer: m.magnetometer.at_tau(0.0),
        },
    )
    .unwrap()
    .to_bytes()
    .unwrap()
    .to_vec()
}

fn load(p: &mut ProbeServer<'_, FIR_CAPACITY>, bytes: &[u8]) {
    let ack = |c| Response::Ack(c);
    assert_eq!(
        p.handle(
            Request::BeginCalibration {
                total: bytes.len() as u16
            },
            &mut Fixed
        ),
        ack(Command::BeginCalibration)
    );
    for (k, c) in bytes.chunks(128).enumerate() {
        let r = p.handle(
            Request::CalibrationChunk {
                offset: (k * 128) as u16,
                bytes: Chunk::from_slice(c).unwrap(),
            },
            &mut Fixed,
        );
        assert_eq!(r, ack(Command::CalibrationChunk));
    }
    assert_eq!(
        p.handle(
            Request::CommitCalibration {
                commission: false,
                upload_time: 0
            },
            &mut Fixed
        ),
        ack(Command::CommitCalibration)
    );
}

struct Rig {
    fe: SimulatedFrontEnd,
}

impl Rig {
    fn new(t: &ThermalTruth, oven: TemperatureProfile, seed: u64) -> Self {
        let f = t.field;
        let field = EarthField {
            gravity: f.gravity,
            b_total: f.b_total_nt,
            dip: f.dip_deg,
        };
        let mut fe = SimulatedFrontEnd::new(&t.model.at(75.0).0, field, 1e-4, 20.0, seed).unwrap();
        fe.set_thermal_truth(Box::leak(Box::new(t.model))).unwrap();
        fe.set_oven(oven);
        fe.orientation = Orientation {
            inclination: 63.0,
            azimuth: 141.0,
            toolface: 222.0,
        };
        Self { fe }
    }

    /// `n` samples through the probe, its temperature read before each, as the
    /// firmware and the emulator do: the surveys.
    fn run(&mut self, p: &mut ProbeServer<'_, FIR_CAPACITY>, n: usize) -> Vec<SurveyMsg> {
        let mut out = Vec::new();
        for _ in 0..n {
            let s = self.fe.read_sample().unwrap();
            p.set_temperature(self.fe.read_temperature().unwrap());
            for m in p.on_sample(&s).into_iter().flatten() {
                if let Streamed::Survey(s) = m {
                    out.push(s);
                }
            }
        }
        out
    }
}

fn server(state: &mut PipelineState<f32, FIR_CAPACITY>) -> ProbeServer<'_, FIR_CAPACITY> {
    let mut p = ProbeServer::new(
        state,
        Box::leak(Box::default()),
        &ProbeConfig::new("t", true),
    )
    .unwrap();
    p.handle(
        Request::StartStream {
            kind: StreamKind::Survey,
            decimation: 1,
        },
        &mut Fixed,
    );
    p
}

/// Worst |ΔINC|, |ΔAZ| of settled surveys against the stand.
fn worst(surveys: &[SurveyMsg], o: Orientation<f64>) -> (f64, f64) {
    surveys
        .iter()
        .filter(|s| s.settled)
        .fold((0.0, 0.0), |(i, a), s| {
            (
                f64::max(i, (f64::from(s.inc) - o.inclination).abs()),
                f64::max(
                    a,
                    angle_difference(f64::from(s.azi.unwrap()), o.azimuth).abs(),
                ),
            )
        })
}

#[test]
fn the_probe_runs_its_temperature_model_at_its_temperature() {
    let t = truth();
    let mut rows = Vec::new();
    for temp in [10.0, 75.0, 140.0] {
        let mut errs = [(0.0, 0.0); 2];
        for (k, blob) in [thermal_blob(&t), constant_blob(&t)].iter().enumerate() {
            let mut state = PipelineState::new();
            let mut p = server(&mut state);
            load(&mut p, blob);
            let mut rig = Rig::new(&t, TemperatureProfile::constant(temp).unwrap(), 11);
            let s = rig.run(&mut p, 250);
            let last = s.last().unwrap();
            assert_eq!(last.temperature_centi_c, Some((temp * 100.0) as i16));
            if k == 0 {
                // A thermal model: its temperature checked, in range.
                assert_eq!(last.qc.0 & 0xE0, QcFlags::TEMP_CHECKED, "{last:?}");
                assert_eq!(
                    p.thermal_evaluations(),
                    2,
                    "at the load, then at the first reading"
                );
            } else {
                assert_eq!(
                    last.qc.0 & 0xE0,
                    0,
                    "a single-temperature blob has no range"
                );
            }
            errs[k] = worst(&s, rig.fe.orientation);
        }
        rows.push((temp, errs));
    }
    for (temp, [th, c]) in &rows {
        eprintln!(
            "{temp:>5} °C: temperature model max |ΔINC| {:.4}° |ΔAZ| {:.4}°; mid-range model {:.4}° {:.4}°",
            th.0, th.1, c.0, c.1
        );
        // Within the noise (0.1 mg and 20 nT per sample, a 111-tap FIR).
        assert!(th.0 < 0.01 && th.1 < 0.05, "{temp}: {th:?}");
    }
    // At the ends of the range the frozen model is off by the drift: several times
    // worse (at mid-range the two are the same model).
    for (temp, [th, c]) in [&rows[0], &rows[2]] {
        assert!(c.1 > 5.0 * th.1 && c.1 > 0.1, "{temp}: {th:?} vs {c:?}");
    }
}

#[test]
fn the_model_is_evaluated_again_only_when_the_temperature_moved_more_than_the_step() {
    let t = truth();
    let mut state = PipelineState::new();
    let mut p = server(&mut state);
    load(&mut p, &thermal_blob(&t));
    assert_eq!(
        p.thermal_evaluations(),
        1,
        "at the load (mid-range, no reading yet)"
    );
    // A steady oven: one more, at the first reading, and then none.
    let mut rig = Rig::new(&t, TemperatureProfile::constant(60.0).unwrap(), 3);
    rig.run(&mut p, 400);
    assert_eq!(p.thermal_evaluations(), 2);
    // Warming at 3 °C/min for 60 s (1200 samples): 3 °C. The probe holds its
    // readings in 0.01 °C and evaluates when one is more than 0.25 °C from the last
    // evaluation: every 0.26 °C, so 11 times (2.86 °C), give or take the last.
    rig.fe
        .set_oven(TemperatureProfile::ramp(60.0, 100.0, 3.0).unwrap());
    let s = rig.run(&mut p, 1200);
    let n = p.thermal_evaluations() - 2;
    assert!((10..=12).contains(&n), "{n} evaluations over 3 °C");
    // Between evaluations the surveys stay within the noise: the held model is a
    // quarter of a degree's drift off at most.
    assert!(worst(&s, rig.fe.orientation).1 < 0.05);
    // Step 0: every new reading.
    let mut state = PipelineState::new();
    let mut config = ProbeConfig::new("t", true);
    config.temperature_step_c = 0.0;
    let mut q =
        ProbeServer::<FIR_CAPACITY>::new(&mut state, Box::leak(Box::default()), &config).unwrap();
    load(&mut q, &thermal_blob(&t));
    let mut rig = Rig::new(&t, TemperatureProfile::ramp(60.0, 100.0, 3.0).unwrap(), 3);
    rig.run(&mut q, 1200);
    // 3 °C in 0.01 °C steps: 300 new readings (and the load, the first reading).
    let n = q.thermal_evaluations();
    assert!((299..=302).contains(&n), "{n}");
    // A step that is not a number is refused when the server is built.
    config.temperature_step_c = f32::NAN;
    let mut state = PipelineState::new();
    assert!(
        ProbeServer::<FIR_CAPACITY>::new(&mut state, Box::leak(Box::default()), &config).is_err()
    );
}

#[test]
fn outside_the_range_the_model_is_clamped_and_flagged() {
    let t = truth();
    let mut state = PipelineState::new();
    let mut p = server(&mut state);
    load(&mut p, &thermal_blob(&t));
    // 160 °C, above the calibrated 0…150 °C.
    let mut rig = Rig::new(&t, TemperatureProfile::constant(160.0).unwrap(), 5);
    let s = rig.run(&mut p, 200);
    let last = s.last().unwrap();
    assert_eq!(
        last.qc.0 & 0xE0,
        QcFlags::TEMP_CHECKED | QcFlags::TEMP_RANGE,
        "{last:?}"
    );
    assert!(!last.qc.pass());
    assert_eq!(last.qc.failures().as_str(), "temp-range");
    // Clamped, not extrapolated: the model at 150 °C, whatever the reading above.
    let before = p.thermal_evaluations();
    rig.fe
        .set_oven(TemperatureProfile::constant(200.0).unwrap());
    rig.run(&mut p, 50);
    assert_eq!(
        p.thermal_evaluations(),
        before,
        "no new model above the range"
    );
    // Back inside: the flag goes, the model follows.
    rig.fe
        .set_oven(TemperatureProfile::constant(120.0).unwrap());
    let s = rig.run(&mut p, 200);
    assert_eq!(s.last().unwrap().qc.0 & 0xE0, QcFlags::TEMP_CHECKED);
    assert_eq!(p.thermal_evaluations(), before + 1);
    // Below.
    rig.fe
        .set_oven(TemperatureProfile::constant(-20.0).unwrap());
    let s = rig.run(&mut p, 5);
    assert_eq!(s.last().unwrap().qc.failures().as_str(), "temp-range");
}

#[test]
fn without_a_usable_reading_the_survey_is_flagged_and_the_last_model_kept() {
    let t = truth();
    let mut state = PipelineState::new();
    let mut p = server(&mut state);
    load(&mut p, &thermal_blob(&t));
    let mut rig = Rig::new(&t, TemperatureProfile::constant(140.0).unwrap(), 9);
    // No reading at all yet: the mid-range model, and flagged.
    let s = rig.fe.read_sample().unwrap();
    p.on_sample(&s);
    let s = rig.fe.read_sample().unwrap();
    match p.on_sample(&s) {
        [Some(Streamed::Survey(m)), None] => {
            assert_eq!(m.qc.0 & 0xE0, QcFlags::TEMP_CHECKED | QcFlags::TEMP_UNKNOWN);
            assert_eq!(m.qc.failures().as_str(), "temp-unknown");
            assert_eq!(m.temperature_centi_c, None);
        }
        r => panic!("{r:?}"),
    }
    let good = rig.run(&mut p, 250);
    let n = p.thermal_evaluations();
    // The sensor fails (NaN, out of range, none): flagged, the 140 °C model kept.
    for bad in [
        Some(f32::NAN),
        Some(f32::INFINITY),
        Some(400.0),
        Some(-300.0),
        None,
    ] {
        p.set_temperature(bad);
        let s = rig.fe.read_sample().unwrap();
        let [Some(Streamed::Survey(m)), None] = p.on_sample(&s) else {
            panic!()
        };
        assert_eq!(m.qc.failures().as_str(), "temp-unknown", "{bad:?}");
        assert_eq!(m.temperature_centi_c, None);
        assert_eq!(p.thermal_evaluations(), n, "{bad:?}: no new model");
        let last = good.last().unwrap();
        assert!((m.inc - last.inc).abs() < 0.01, "{m:?} vs {last:?}");
    }
}

/// A refused commit leaves the temperature model in force exactly as it was: the
/// probe decodes a blob in place and, on a refusal (here: fitted for another
/// serial, refused only after it decoded whole), decodes its loaded blob back. Its
/// surveys afterwards are bit for bit those of a twin that never saw the upload.
#[test]
fn a_refused_commit_keeps_the_model_in_force() {
    let t = truth();
    let config = ProbeConfig::new("t", true).with_serial("T-1");
    let mut other_truth = t.clone();
    other_truth.model.accelerometer.axes[0].coefficients[0][1] += 0.003;
    let other = Calibration::thermal("T-2", 0, &in_counts(&other_truth.model))
        .unwrap()
        .to_bytes()
        .unwrap()
        .to_vec();
    let mut runs = Vec::new();
    for refuse_one in [false, true] {
        let mut state = PipelineState::new();
        let mut p =
            ProbeServer::<FIR_CAPACITY>::new(&mut state, Box::leak(Box::default()), &config)
                .unwrap();
        p.handle(
            Request::StartStream {
                kind: StreamKind::Survey,
                decimation: 1,
            },
            &mut Fixed,
        );
        load(&mut p, &thermal_blob(&t));
        let mut rig = Rig::new(&t, TemperatureProfile::ramp(90.0, 120.0, 4.0).unwrap(), 21);
        rig.run(&mut p, 150);
        if refuse_one {
            p.handle(
                Request::BeginCalibration {
                    total: other.len() as u16,
                },
                &mut Fixed,
            );
            for (k, c) in other.chunks(128).enumerate() {
                p.handle(
                    Request::CalibrationChunk {
                        offset: (k * 128) as u16,
                        bytes: Chunk::from_slice(c).unwrap(),
                    },
                    &mut Fixed,
                );
            }
            assert_eq!(
                p.handle(
                    Request::CommitCalibration {
                        commission: false,
                        upload_time: 0
                    },
                    &mut Fixed
                ),
                Response::Nack {
                    command: Command::CommitCalibration,
                    reason: mwd_hal::link::NackReason::ProbeMismatch
                }
            );
            assert_eq!(p.calibration_info().unwrap().probe_id, "T-1");
        }
        runs.push((rig.run(&mut p, 300), p.thermal_evaluations()));
    }
    assert_eq!(
        runs[0], runs[1],
        "the surveys after a refused commit are the same"
    );
    // The refused model was a different one (else this test would not bite).
    assert_ne!(thermal_blob(&t), other);
}
