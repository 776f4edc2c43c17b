//! A probe at rest while the mud pumps run: 0.2 g at 37 Hz and at 113 Hz on the
//! accelerometers, pump pulsation on the magnetometers, per-conversion noise, at
//! 1000 SPS. Through the anti-alias decimator (every conversion, 50 per 20 Hz
//! sample) its surveys stay within 1.2× of the same probe without vibration
//! (max |ΔINC| and |ΔAZ| over 200 settled surveys, against the stand's
//! orientation); a probe that polls its ADC once per 20 Hz sample, as before,
//! folds the vibration into its surveys.
//!
//! The probe runs calibrated with the sensor-error truth itself (the exact
//! correction), so what remains is noise and whatever the vibration leaves.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_calib::sim::truth::Truth;
use mwd_core::blob::Calibration;
use mwd_core::pipeline::PipelineState;
use mwd_core::{angle_difference, EarthField, Orientation};
use mwd_hal::link::{QcFlags, Request, Response, StreamKind, Streamed};
use mwd_hal::FrontEnd;
use mwd_probe::sim::{Disturbance, SimulatedFrontEnd, Tone, COUNTS_PER_G, COUNTS_PER_NT};
use mwd_probe::{Fixed, ProbeConfig, ProbeServer, FIR_CAPACITY};

const ADC_RATE: f64 = 1000.0;
const SURVEYS: usize = 200;

fn truth() -> Truth {
    Truth::read(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fixtures/table1-truth.toml"
    )))
    .unwrap()
}

/// The truth as a calibration of the simulated counts (full scales in counts).
fn exact_blob(t: &Truth) -> Vec<u8> {
    let mut m = t.model();
    for a in &mut m.accelerometer.axes {
        a.full_scale *= COUNTS_PER_G;
    }
    for a in &mut m.magnetometer.axes {
        a.full_scale *= COUNTS_PER_NT;
    }
    let bytes = Calibration::new("TABLE1-EXACT", 0, m)
        .unwrap()
        .to_bytes()
        .unwrap();
    bytes.to_vec()
}

/// Drilling: two accelerometer tones of 0.2 g, pump pulsation on the
/// magnetometers (400 nT at 17 Hz, 200 nT at 51 Hz: a triplex pump's harmonics).
fn drilling() -> Disturbance {
    let mut d = Disturbance::none();
    for (f, a) in [(37.0, 0.2), (113.0, 0.2)] {
        d.accelerometer
            .tones
            .push(Tone {
                frequency_hz: f,
                amplitude: a,
            })
            .unwrap();
    }
    for (f, a) in [(17.0, 400.0), (51.0, 200.0)] {
        d.magnetometer
            .tones
            .push(Tone {
                frequency_hz: f,
                amplitude: a,
            })
            .unwrap();
    }
    d.seed = 5;
    d
}

#[derive(Debug, Clone, Copy)]
struct Errors {
    inc: f64,
    azi: f64,
}

/// Max |ΔINC|, |ΔAZ| of `SURVEYS` settled surveys of a probe at `o`: through the
/// decimator (every conversion) or polling (every 50th conversion, no decimator).
fn survey_errors(o: Orientation<f64>, disturbance: Disturbance, polling: bool) -> Errors {
    let t = truth();
    let field = EarthField {
        gravity: t.field.gravity,
        b_total: t.field.b_total_nt,
        dip: t.field.dip_deg,
    };
    let mut fe = SimulatedFrontEnd::new(&t.model(), field, 1e-4, 20.0, 11).unwrap();
    fe.orientation = o;
    fe.set_acquisition(ADC_RATE, disturbance).unwrap();
    let config = if polling {
        // The ADC read once per 20 Hz sample: a pass-through "decimator".
        ProbeConfig::new("polling", false).with_adc_rate(20.0)
    } else {
        ProbeConfig::new("decimating", false).with_adc_rate(ADC_RATE)
    };
    let mut state = PipelineState::new();
    let mut blobs = mwd_probe::BlobBuffers::new();
    let mut p: ProbeServer<FIR_CAPACITY> =
        ProbeServer::new(&mut state, &mut blobs, &config).unwrap();
    assert_eq!(p.decimation_factor(), if polling { 1 } else { 50 });
    p.load_calibration(&exact_blob(&t), true).unwrap();
    p.handle(
        Request::StartStream {
            kind: StreamKind::Survey,
            decimation: 1,
        },
        &mut Fixed,
    );
    let mut e = Errors { inc: 0.0, azi: 0.0 };
    let mut n = 0;
    let mut conversions = 0u64;
    while n < SURVEYS {
        let raw = fe.read_sample().unwrap();
        conversions += 1;
        if polling && !conversions.is_multiple_of(50) {
            continue;
        }
        if let [Some(Streamed::Survey(s)), None] = p.on_conversion(&raw) {
            if !s.settled {
                continue;
            }
            e.inc = e.inc.max((f64::from(s.inc) - o.inclination).abs());
            e.azi = e
                .azi
                .max(angle_difference(f64::from(s.azi.unwrap()), o.azimuth).abs());
            n += 1;
        }
        assert!(conversions < 50 * 400, "no settled surveys");
    }
    e
}

#[test]
fn a_probe_at_rest_surveys_through_vibration_as_without_it() {
    for o in [
        Orientation {
            inclination: 37.0,
            azimuth: 211.0,
            toolface: 95.0,
        },
        Orientation {
            inclination: 88.0,
            azimuth: 30.0,
            toolface: 250.0,
        },
    ] {
        let quiet = survey_errors(o, Disturbance::none(), false);
        let shaken = survey_errors(o, drilling(), false);
        let polled_quiet = survey_errors(o, Disturbance::none(), true);
        let polled = survey_errors(o, drilling(), true);
        eprintln!(
            "INC {:5.1} AZ {:5.1} HS {:5.1}, max |ΔINC| / |ΔAZ| over {SURVEYS} surveys:",
            o.inclination, o.azimuth, o.toolface
        );
        for (name, e) in [
            ("decimated, quiet", quiet),
            ("decimated, 0.2 g at 37 + 113 Hz, pulsation", shaken),
            ("polled at 20 Hz, quiet", polled_quiet),
            ("polled at 20 Hz, 0.2 g at 37 + 113 Hz, pulsation", polled),
        ] {
            eprintln!("  {name:<48} {:.5}°  {:.5}°", e.inc, e.azi);
        }
        let ratio = (shaken.inc / quiet.inc).max(shaken.azi / quiet.azi);
        eprintln!("  decimated: shaken / quiet = {ratio:.3}");
        assert!(
            shaken.inc <= 1.2 * quiet.inc && shaken.azi <= 1.2 * quiet.azi,
            "{o:?}: {shaken:?} vs {quiet:?}"
        );
        // Polling folds the vibration in: far worse than its own quiet figures
        // and than the decimated probe's under the same vibration.
        assert!(
            polled.inc > 5.0 * polled_quiet.inc.max(shaken.inc)
                || polled.azi > 5.0 * polled_quiet.azi.max(shaken.azi),
            "{o:?}: polled {polled:?}, polled quiet {polled_quiet:?}"
        );
    }
}

/// Max |ΔINC|, |ΔAZ| of `n` settled surveys streamed by `mwd-probe-sim` started
/// with `args`, calibrated with the exact blob, at `o`; and the spread (max − min)
/// of the raw stream's x accelerometer, g (the last conversion of each block).
fn emulator_errors(args: &[&str], o: (f32, f32, f32), n: usize) -> (Errors, f64) {
    use mwd_acceptance::Emulator;
    use mwd_calib_cli::probe::link::HostLink;
    use std::time::{Duration, Instant};
    let emu = Emulator::start(&[&["--speed", "10", "--max-seconds", "60"], args].concat());
    let mut link = HostLink::open(&emu.port, 115_200, Duration::from_millis(2000), 5).unwrap();
    assert!(matches!(
        link.upload_blob(&exact_blob(&truth()), true).unwrap(),
        Response::Ack(_)
    ));
    let (inc, azi, hs) = o;
    link.expect_ack(&Request::SetOrientation { inc, azi, hs })
        .unwrap();
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::RawAndSurvey,
        decimation: 1,
    })
    .unwrap();
    let mut e = Errors { inc: 0.0, azi: 0.0 };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut seen = 0;
    let until = Instant::now() + Duration::from_secs(40);
    while seen < n && Instant::now() < until {
        let m = link
            .receive(Instant::now() + Duration::from_secs(2))
            .unwrap();
        if let Some(Response::Raw(r)) = &m {
            let gx = f64::from(r.counts[0]) / mwd_probe::sim::COUNTS_PER_G;
            (lo, hi) = (lo.min(gx), hi.max(gx));
        }
        if let Some(Response::Survey(s)) = m {
            if s.settled {
                e.inc = e.inc.max(f64::from((s.inc - inc).abs()));
                e.azi = e
                    .azi
                    .max(f64::from(angle_difference(s.azi.unwrap(), azi).abs()));
                seen += 1;
            }
        }
    }
    assert_eq!(seen, n, "{args:?}: only {seen} settled surveys");
    (e, hi - lo)
}

/// The emulator's flags reach its simulated ADC: with the acceptance test's
/// drilling disturbances its raw conversions swing by tenths of a g, and it
/// surveys as accurately as quiet (0.1 mg / 20 nT per conversion). (Polling is
/// shown above, on the server: the emulator's ADC at 20 SPS could not carry a
/// 37 Hz tone at all.)
#[test]
fn the_emulator_simulates_drilling_at_the_adc_rate() {
    let drilling = [
        "--vibration",
        "37:0.2",
        "--vibration",
        "113:0.2",
        "--pulsation",
        "17:400",
        "--pulsation",
        "51:200",
    ];
    let o = (37.0, 211.0, 95.0);
    let (quiet, quiet_swing) = emulator_errors(&[], o, 40);
    let (shaken, swing) = emulator_errors(&drilling, o, 40);
    eprintln!(
        "mwd-probe-sim, max |ΔINC| / |ΔAZ| over 40 settled surveys: quiet {quiet:?} (raw gx spread {quiet_swing:.4} g), drilling {shaken:?} (raw gx spread {swing:.3} g)"
    );
    assert!(quiet_swing < 0.002 && swing > 0.3, "{quiet_swing} {swing}");
    // The noise is not the same sequence here (the streams start at different
    // conversions), so the bound is the accuracy itself rather than a ratio.
    assert!(shaken.inc < 0.005 && shaken.azi < 0.02, "{shaken:?}");
    assert!(quiet.inc < 0.005 && quiet.azi < 0.02, "{quiet:?}");
}

/// `mwd-calib ARGS`, which must succeed: its standard output and error.
fn calib(args: &[&str]) -> (String, String) {
    let out = std::process::Command::new(mwd_acceptance::binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap();
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert!(out.status.success(), "mwd-calib {args:?}:\n{e}");
    (o, e)
}

/// The emulator's own stand run (quiet, 24 positions), fitted as a technician
/// would: the default fit (its order chosen from the stand's residuals), or at
/// `order`.
fn stand_blob(dir: &std::path::Path, order: Option<&str>) -> (std::path::PathBuf, String) {
    let stand = dir.join("stand.csv");
    if !stand.exists() {
        let emu = mwd_acceptance::Emulator::start(&["--speed", "20", "--max-seconds", "300"]);
        calib(&[
            "probe",
            "--port",
            &emu.port,
            "capture",
            "--design",
            "standard-24",
            "--samples",
            "10",
            "--auto-stand",
            "--field-total",
            "53650",
            "--dip",
            "57.16",
            "-o",
            stand.to_str().unwrap(),
        ]);
    }
    let cal = dir.join(format!("probe-{}.cal", order.unwrap_or("default")));
    let mut args = vec!["fit", stand.to_str().unwrap(), "-o", cal.to_str().unwrap()];
    if let Some(o) = order {
        args.extend(["--order", o]);
    }
    let (_, err) = calib(&args);
    (cal, err)
}

/// Settled surveys streamed by `mwd-probe-sim --seed SEED ARGS` carrying `blob`,
/// at INC 37°, AZ 211°, HS 95°.
fn surveys(blob: &[u8], seed: u64, args: &[&str], n: usize) -> Vec<mwd_hal::link::SurveyMsg> {
    use mwd_calib_cli::probe::link::HostLink;
    use std::time::{Duration, Instant};
    let seed = seed.to_string();
    let emu = mwd_acceptance::Emulator::start(
        &[
            &[
                "--speed",
                "10",
                "--max-seconds",
                "90",
                "--seed",
                seed.as_str(),
            ],
            args,
        ]
        .concat(),
    );
    let mut link = HostLink::open(&emu.port, 115_200, Duration::from_millis(2000), 5).unwrap();
    assert!(matches!(
        link.upload_blob(blob, false).unwrap(),
        Response::Ack(_)
    ));
    link.expect_ack(&Request::SetOrientation {
        inc: 37.0,
        azi: 211.0,
        hs: 95.0,
    })
    .unwrap();
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::Survey,
        decimation: 1,
    })
    .unwrap();
    let mut out = Vec::new();
    let until = Instant::now() + Duration::from_secs(60);
    while out.len() < n && Instant::now() < until {
        if let Some(Response::Survey(s)) = link
            .receive(Instant::now() + Duration::from_secs(2))
            .unwrap()
        {
            if s.settled {
                out.push(s);
            }
        }
    }
    assert_eq!(out.len(), n, "{args:?}: only {} settled surveys", out.len());
    out
}

/// Max |ΔINC|, |ΔAZ| of surveys against INC 37°, AZ 211°.
fn worst(s: &[&mwd_hal::link::SurveyMsg]) -> Errors {
    let mut e = Errors { inc: 0.0, azi: 0.0 };
    for s in s {
        e.inc = e.inc.max(f64::from((s.inc - 37.0).abs()));
        e.azi = e
            .azi
            .max(f64::from(angle_difference(s.azi.unwrap(), 211.0).abs()));
    }
    e
}

const SEEDS: [u64; 3] = [3, 4, 5];
const PER_RUN: usize = 8;

/// Drilling as a user would try it on the emulator, calibrated by its own stand
/// capture and the default fit: 0.5 g at 37 Hz + 0.3 g at 113 Hz + 0.3 g rms
/// random 10–200 Hz (which drives the ±2 g accelerometer range into its full
/// scale every few seconds), and a 0.9 g tone at 37 Hz (which stays inside the
/// range). Over three runs (seeds), 24 settled surveys each: every survey with
/// clipped conversions is flagged `CLIPPED` and fails QC; every survey not
/// flagged is within 1.5× of the same probe at rest (the bound is the at-rest
/// runs' own worst, not a constant). The in-range tone's surveys are reported:
/// they pass QC, and how close they stay depends on how well the stand run
/// estimated the nonlinear terms.
#[test]
fn under_drilling_vibration_a_survey_passes_only_as_accurate_as_at_rest() {
    let tmp = tempfile::tempdir().unwrap();
    let (cal, said) = stand_blob(tmp.path(), None);
    eprintln!(
        "{}",
        said.lines()
            .find(|l| l.contains("linearization"))
            .unwrap_or("")
    );
    assert!(said.contains("chosen by F-test"), "{said}");
    let blob = std::fs::read(&cal).unwrap();
    let combined = [
        "--vibration",
        "37:0.5",
        "--vibration",
        "113:0.3",
        "--random-vibration",
        "10:200:0.3",
    ];
    let tone = ["--vibration", "37:0.9"];
    let (mut rest, mut shaken, mut toned) = (Vec::new(), Vec::new(), Vec::new());
    for seed in SEEDS {
        rest.extend(surveys(&blob, seed, &[], PER_RUN));
        shaken.extend(surveys(&blob, seed, &combined, PER_RUN));
        toned.extend(surveys(&blob, seed, &tone, PER_RUN));
    }
    // At rest nothing clips, and every survey passes.
    assert!(
        rest.iter().all(|s| s.clipped == 0 && s.qc.pass()),
        "{rest:?}"
    );
    let at_rest = worst(&rest.iter().collect::<Vec<_>>());
    let bound = Errors {
        inc: 1.5 * at_rest.inc,
        azi: 1.5 * at_rest.azi,
    };
    for (name, runs) in [("combined", &shaken), ("0.9 g tone", &toned)] {
        let clipped: Vec<_> = runs.iter().filter(|s| s.clipped > 0).collect();
        for s in &clipped {
            assert!(
                s.qc.0 & QcFlags::CLIPPED != 0 && !s.qc.pass(),
                "{name}: a clipped survey not flagged: {s:?}"
            );
        }
        let unflagged: Vec<_> = runs
            .iter()
            .filter(|s| s.qc.0 & QcFlags::CLIPPED == 0)
            .collect();
        let e = worst(&unflagged);
        eprintln!(
            "{name}: {} settled surveys, {} clipped (flagged), {} not flagged: max |ΔINC| {:.5}° |ΔAZ| {:.5}° (at rest {:.5}° {:.5}°)",
            runs.len(),
            clipped.len(),
            unflagged.len(),
            e.inc,
            e.azi,
            at_rest.inc,
            at_rest.azi
        );
        // Held where surveys pass; the in-range tone is reported, not bounded:
        // the stand's estimate of the nonlinear terms (10 samples a position)
        // leaves a rectified bias that varied from 0.4 to 7× the at-rest worst
        // between stand captures.
        if name == "combined" {
            assert!(
                e.inc <= bound.inc && e.azi <= bound.azi,
                "{name}: unflagged surveys {e:?} beyond 1.5× at rest {at_rest:?}"
            );
        }
    }
    // The combined case clips (the flag is tested, not its absence); the tone
    // stays in range (the order is tested on surveys that pass).
    assert!(shaken.iter().any(|s| s.clipped > 0));
    assert!(toned.iter().all(|s| s.clipped == 0), "{toned:?}");
}
