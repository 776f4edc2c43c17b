//! The measurement harness (not the serving image): SysTick ticks of each
//! pipeline stage, of each ADC conversion's acquisition (temperature check,
//! linearize, decimate) and of each 20 Hz sample at a block's end, as the serving
//! image runs them with the temperature-model blob loaded at a general
//! orientation, of a block end whose temperature moved past the step (the model
//! evaluated again), and the stack high-water mark of the blob-upload path, over
//! semihosting; then it exits.
//! `measure.sh` runs it under QEMU `-icount shift=S`, where instructions =
//! ticks · 40 / 2^S. Without `-icount` (e.g. `cargo run --release --bin measure`,
//! whose runner does not use it) the ticks follow host time and are no
//! instruction counts; the first line it prints says so.
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m_rt::entry;
use cortex_m_semihosting::hprintln;
use mwd_core::blob::ProbeCalibration;
use mwd_core::filter::{FirHistories, LimitFilter};
use mwd_core::pipeline::PipelineState;
use mwd_core::{ProbeCorrection, ProbeModel, Qc, ReferenceField, Survey, Vec3};
use mwd_hal::link::{
    encode_frame, Chunk, FrameDecoder, Request, StreamKind, LINK_CHUNK, MAX_FRAME_LEN,
};
use mwd_hal::FrontEnd;
use mwd_probe::sim::SimulatedFrontEnd;
use mwd_probe::{BlobBuffers, Fixed, ProbeConfig, FIR_CAPACITY};
use mwd_probe_fw::board::{self, stack, systick::ticks};
use mwd_probe_fw::truth::{BOOT_TEMPERATURE_C, FIELD, TRUTH_BLOB, TRUTH_CONSTANT_BLOB};

const TAPS: usize = FIR_CAPACITY;

/// Measures each pipeline stage, `REPS` times, and prints the SysTick ticks.
/// Never inlined: its buffers must not stay in `main`'s frame afterwards.
#[inline(never)]
fn measure(
    fe: &mut SimulatedFrontEnd,
    state: &mut PipelineState<f32, TAPS>,
    blobs: &mut BlobBuffers,
    config: &ProbeConfig,
) -> Option<()> {
    const REPS: u32 = 16;
    let temp = BOOT_TEMPERATURE_C as f32;
    let model: ProbeModel<f32> = ProbeCalibration::decode(TRUTH_BLOB).ok()?.model.at(temp).0;
    let correction = ProbeCorrection::new(&model);
    let fir = config.fir_coefficients::<TAPS>().ok()?;
    let (lg, lb) = config.calibrated_limits.build("calibrated").ok()?;
    // A probe in the hole, not at the stand's vertical start (where the survey's
    // arithmetic takes shortcuts): the costs of a general orientation.
    fe.orientation = mwd_core::Orientation {
        inclination: 37.0,
        azimuth: 211.0,
        toolface: 95.0,
    };
    let raw = fe.read_sample().ok()?;
    let (g_raw, b_raw): (Vec3<f32>, Vec3<f32>) = (raw.gravity_counts(), raw.field_counts());
    let mut limits = [LimitFilter::<f32>::new(); 6];
    // The six channels' histories, as the pipeline keeps them.
    let mut fir_state = FirHistories::<f32, TAPS>::new();
    let reference =
        ReferenceField::new(1.0_f32, Some(FIELD.b_total as f32), Some(FIELD.dip as f32)).ok()?;
    let qc_limits = config.qc_limits;
    // The truth blobs are unsigned: the sample stages run on the same probe
    // without its key (a sample's path does not depend on it; the verification
    // is measured on its own, `measure_verify`).
    let unkeyed = config.with_trusted_key(None);
    let config = &unkeyed;
    let empty = ticks(|| {
        for _ in 0..REPS {
            black_box(&g_raw);
        }
    });
    let mut g = Vec3::default();
    let mut b = Vec3::default();
    let t_lin = ticks(|| {
        for _ in 0..REPS {
            g = black_box(correction.accelerometer.linearize(black_box(g_raw)));
            b = black_box(correction.magnetometer.linearize(black_box(b_raw)));
        }
    });
    let ch = [g.x, g.y, g.z, b.x, b.y, b.z];
    let t_limit = ticks(|| {
        for _ in 0..REPS {
            for (l, x) in limits.iter_mut().zip(ch) {
                black_box(l.process(if true { &lg } else { &lb }, black_box(x)));
            }
        }
    });
    let mut y = [0.0_f32; 6];
    let t_fir = ticks(|| {
        for _ in 0..REPS {
            y = black_box(fir_state.process_all(&fir, black_box(ch)));
        }
    });
    // The aligned outputs of settled filters on a constant input: what the survey
    // stage sees while serving (the FIR runs above on one history for brevity, so
    // its outputs mix channels).
    let (ga, ba) = (
        correction.accelerometer.align(g),
        correction.magnetometer.align(b),
    );
    let [y0, y1, y2, y3, y4, y5] = y;
    let t_align = ticks(|| {
        for _ in 0..REPS {
            black_box(
                correction
                    .accelerometer
                    .align(black_box(Vec3::new(y0, y1, y2))),
            );
            black_box(
                correction
                    .magnetometer
                    .align(black_box(Vec3::new(y3, y4, y5))),
            );
        }
    });
    let mut survey = None;
    let t_survey = ticks(|| {
        for _ in 0..REPS {
            survey = black_box(Survey::from_vectors(black_box(ga), black_box(ba)).ok());
        }
    });
    let t_qc = ticks(|| {
        if let Some(s) = &survey {
            for _ in 0..REPS {
                black_box(Qc::check(black_box(s), &reference, &qc_limits));
            }
        }
    });
    let stopwatch = ticks(|| {});
    // The chain as the serving image runs it, streaming surveys: every conversion
    // acquired (the temperature taken, linearized, decimated), every R-th ending a
    // block whose pipeline-rate sample (limit, FIR, align, survey, QC) is framed.
    // `recompute`: every block's temperature half a degree from the last (past
    // the step), so each evaluates the model and rebuilds the correction.
    let mut frame = [0u8; MAX_FRAME_LEN];
    let mut run = |server: &mut mwd_probe_fw::ServerOn<'_>,
                   temp: Option<f32>,
                   recompute: bool|
     -> (u32, u32) {
        let r = server.decimation_factor();
        let (mut t_acquire, mut t_sample) = (0u32, 0u32);
        // Numbered as the serving image numbers them (its DRDY count).
        let mut index = 0u32;
        for k in 0..REPS {
            let t = temp.map(|t| t + if recompute && k % 2 == 0 { 0.5 } else { 0.0 });
            for _ in 0..r {
                let mut end = None;
                t_acquire += ticks(|| {
                    server.set_temperature(black_box(t));
                    server.number(black_box(index));
                    end = black_box(server.acquire(black_box(&raw)));
                })
                .saturating_sub(stopwatch);
                index = index.wrapping_add(1);
                if let Some(e) = end {
                    t_sample += ticks(|| {
                        for m in server.on_block_end(black_box(&raw), e).iter().flatten() {
                            black_box(encode_frame(m, &mut frame).ok());
                        }
                    })
                    .saturating_sub(stopwatch);
                }
            }
        }
        (t_acquire, t_sample)
    };
    let start = |server: &mut mwd_probe_fw::ServerOn<'_>, temp: Option<f32>| {
        server.set_temperature(temp);
        let _ = server.handle(
            Request::StartStream {
                kind: StreamKind::Survey,
                decimation: 1,
            },
            &mut Fixed,
        );
        // Two blocks: the decimators restarted by the calibration run again.
        let mut first = None;
        for _ in 0..2 * server.decimation_factor() {
            if let [Some(m), _] = server.on_conversion(&raw) {
                first = Some(m);
            }
        }
        first
    };
    // For comparison: the same with a single-temperature blob and no temperature
    // reading (what the probe ran before temperature compensation).
    let t_constant = {
        let mut server = mwd_probe_fw::ServerOn::new(&mut *state, &mut *blobs, config).ok()?;
        server.load_calibration(TRUTH_CONSTANT_BLOB, false).ok()?;
        start(&mut server, None)?;
        run(&mut server, None, false).1
    };
    let mut server = mwd_probe_fw::ServerOn::new(state, blobs, config).ok()?;
    server.load_calibration(TRUTH_BLOB, false).ok()?;
    let first = start(&mut server, Some(temp))?;
    let r = server.decimation_factor();
    let mut frame_buf = [0u8; MAX_FRAME_LEN];
    let t_frame = ticks(|| {
        for _ in 0..REPS {
            black_box(encode_frame(black_box(&first), &mut frame_buf).ok());
        }
    });
    // Steady temperature: the model is not evaluated again.
    let before = server.thermal_evaluations();
    let (t_acquire, t_sample) = run(&mut server, Some(temp), false);
    if server.thermal_evaluations() != before {
        hprintln!("measure: the steady samples evaluated the model");
        return None;
    }
    // A re-evaluation happens at the block's first conversion (where the new
    // reading is taken): its extra acquisition time is charged to the sample.
    let t_recompute = {
        let (a, s) = run(&mut server, Some(temp), true);
        s + a.saturating_sub(t_acquire)
    };
    if server.thermal_evaluations() != before + REPS {
        hprintln!(
            "measure: not every block's move re-evaluated the model ({} of {})",
            server.thermal_evaluations() - before,
            REPS
        );
        return None;
    }
    // The two parts of a re-evaluation: the plain model at a temperature, then the
    // correction (rotation and non-orthogonality matrices) from it.
    let cal = ProbeCalibration::decode(TRUTH_BLOB).ok()?;
    let mut at = cal.at(temp).0;
    let t_model_at = ticks(|| {
        for k in 0..REPS {
            at = black_box(cal.model.at(black_box(temp + k as f32 * 0.01)).0);
        }
    });
    let t_correction = ticks(|| {
        for _ in 0..REPS {
            black_box(mwd_probe::correction::correction(black_box(&at)));
        }
    });
    // The same with libm's `sincosf` (what `ProbeCorrection::new` uses).
    let t_correction_libm = ticks(|| {
        for _ in 0..REPS {
            black_box(ProbeCorrection::new(black_box(&at)));
        }
    });
    let net = |t: u32| t.saturating_sub(empty);
    hprintln!("measure reps={} empty={} taps={}", REPS, empty, fir.len());
    hprintln!("measure stage=linearize ticks={}", net(t_lin));
    hprintln!("measure stage=limit ticks={}", net(t_limit));
    hprintln!("measure stage=fir ticks={}", net(t_fir));
    hprintln!("measure stage=align ticks={}", net(t_align));
    hprintln!("measure stage=survey ticks={}", net(t_survey));
    hprintln!("measure stage=qc ticks={}", net(t_qc));
    hprintln!("measure stage=frame ticks={}", net(t_frame));
    hprintln!("measure stage=sample ticks={}", t_sample);
    hprintln!("measure stage=sample_recompute ticks={}", t_recompute);
    hprintln!("measure stage=sample_constant ticks={}", t_constant);
    hprintln!("measure stage=model_at ticks={}", net(t_model_at));
    hprintln!("measure stage=correction_new ticks={}", net(t_correction));
    hprintln!(
        "measure stage=correction_libm ticks={}",
        net(t_correction_libm)
    );
    hprintln!(
        "measure adc conversions={} ticks={} factor={}",
        REPS as usize * r,
        t_acquire,
        r
    );
    Some(())
}

/// Runs the blob-upload path once (the chunk frames decoded, the blob verified and
/// swapped in) and prints its stack high-water mark: for comparison with the
/// serving image's own figure, which `measure.sh` reads from a real upload.
#[inline(never)]
fn exercise_protocol(
    state: &mut PipelineState<f32, TAPS>,
    blobs: &mut BlobBuffers,
    config: &ProbeConfig,
) -> Option<()> {
    let mut server = mwd_probe_fw::ServerOn::new(state, blobs, config).ok()?;
    let mut dec = FrameDecoder::new();
    let mut f = [0u8; MAX_FRAME_LEN];
    let mut feed = |server: &mut mwd_probe_fw::ServerOn<'_>, req: &Request| -> Option<()> {
        let n = encode_frame(req, &mut f).ok()?;
        for b in f.iter().take(n) {
            if let Some(r) = dec.feed::<Request>(*b) {
                black_box(server.serve_frame(r, &mut Fixed, 0));
            }
        }
        Some(())
    };
    // A keyed build takes the signed fixture (fitted for another probe:
    // commissioned), which it verifies on the way.
    let blob = if config.trusted_key.is_some() {
        SIGNED_BLOB
    } else {
        TRUTH_BLOB
    };
    let total = u16::try_from(blob.len()).ok()?;
    feed(&mut server, &Request::BeginCalibration { total })?;
    for (k, c) in blob.chunks(LINK_CHUNK).enumerate() {
        let bytes = Chunk::from_slice(c).ok()?;
        let offset = u16::try_from(k * LINK_CHUNK).ok()?;
        feed(&mut server, &Request::CalibrationChunk { offset, bytes })?;
    }
    feed(
        &mut server,
        &Request::CommitCalibration {
            commission: true,
            upload_time: 0,
        },
    )?;
    if server.calibration() != Some(blob) {
        hprintln!("measure: the chunked upload was not taken");
        return None;
    }
    hprintln!(
        "protocol stack_high_water_bytes={} (harness: blob upload path)",
        stack::high_water()
    );
    Some(())
}

/// The signed fixture (Python-signed with the published test key,
/// `fixtures/sign_blob.py`): one verification is timed.
const SIGNED_BLOB: &[u8] = include_bytes!("../../../../fixtures/probe-signed.cal");

/// Ticks of one Ed25519 verification of [`SIGNED_BLOB`] with the build's trusted
/// key (run once per upload, not per sample), and its stack high-water mark.
/// The image must be built with `MWD_PROBE_TRUSTED_KEY` = the test key.
#[inline(never)]
fn measure_verify(config: &ProbeConfig) -> Option<()> {
    let Some(key) = config.trusted_key else {
        hprintln!("measure verify skipped: built without MWD_PROBE_TRUSTED_KEY");
        return Some(());
    };
    let (unsigned, block) = mwd_core::blob::split_signature(SIGNED_BLOB).ok()?;
    let block = block?;
    stack::paint();
    let mut ok = false;
    let t = ticks(|| {
        ok = black_box(mwd_probe::trust::verify(
            black_box(unsigned),
            black_box(&block),
            key,
        ))
        .is_ok();
    });
    if !ok {
        hprintln!("measure: the signed fixture does not verify with the build's key");
        return None;
    }
    hprintln!(
        "measure verify ticks={} bytes={} stack_high_water_bytes={}",
        t,
        unsigned.len(),
        stack::high_water()
    );
    Some(())
}

#[entry]
fn main() -> ! {
    stack::paint();
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        board::exit(false)
    };
    mwd_probe_fw::board::systick::start(&mut cp.SYST);
    hprintln!(
        "measure note: ticks are instructions only under QEMU -icount shift=S (instructions = ticks * 40 / 2^S; measure.sh uses -icount); the cargo runner has no -icount, so its ticks follow host time"
    );
    let (Some(state), Some(blobs)) = (mwd_probe_fw::pipeline_state(), mwd_probe_fw::blob_buffers())
    else {
        hprintln!("measure: the filter state or the blob buffers are taken twice");
        board::exit(false)
    };
    let config = mwd_probe_fw::config();
    let Ok(mut fe) = mwd_probe_fw::front_end() else {
        hprintln!("measure: the built-in truth is unusable");
        board::exit(false)
    };
    if measure(&mut fe, state, blobs, &config).is_none() {
        hprintln!("measure: a stage could not be set up");
        board::exit(false)
    }
    hprintln!(
        "measure stack_high_water_bytes={} (harness: measurement phase)",
        stack::high_water()
    );
    if measure_verify(&config).is_none() {
        board::exit(false)
    }
    stack::paint();
    if exercise_protocol(state, blobs, &config).is_none() {
        hprintln!("measure: the upload could not be run");
        board::exit(false)
    }
    board::exit(true)
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    hprintln!("measure: panic");
    board::exit(false)
}
