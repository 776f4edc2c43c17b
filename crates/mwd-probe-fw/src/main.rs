//! MWD probe firmware for QEMU's `mps2-an386` (Cortex-M4F): the `mwd-core`
//! per-sample pipeline (linearize → limit → FIR, 6 channels × 111 taps → align →
//! survey → QC → frame) at 20 Hz on a simulated front end, serving the `mwd-hal` link
//! protocol on UART0. Calibrations arrive over the link and are verified before use.
//!
//! At boot it measures, over semihosting, the SysTick ticks of each pipeline stage
//! (with `-icount shift=S`, instructions = ticks · 40 / 2^S), and the stack
//! high-water mark; `measure.sh` turns that into the figures and checks the targets.
#![no_std]
#![no_main]

mod uart;

use core::hint::black_box;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::hprintln;
use mwd_core::filter::{FirState, LimitFilter};
use mwd_core::pipeline::PipelineState;
use mwd_core::{
    AxisPolynomial, EarthField, Misalignment, NonOrthogonality, ProbeCorrection, ProbeModel, Qc,
    QcLimits, ReferenceField, Survey, TriadModel, Vec3,
};
use mwd_hal::link::{encode_frame, BlobBytes, FrameDecoder, MessageWriter, Request, MAX_FRAME_LEN};
use mwd_hal::probe::{calibrated_limits, paper_fir, ProbeServer};
use mwd_hal::sim::SimulatedFrontEnd;
use mwd_hal::FrontEnd;
use static_cell::ConstStaticCell;

include!(concat!(env!("OUT_DIR"), "/truth.rs"));
/// [`TRUTH`] as a coefficient blob (made by build.rs with `mwd_core::blob`).
const TRUTH_BLOB: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/truth.blob"));

const TAPS: usize = 111;
/// SysTick ticks per 50 ms sample at the 25 MHz core clock.
const TICKS_PER_SAMPLE: u32 = 1_250_000;
const STACK_PAINT: u32 = 0xA5A5_A5A5;

/// The six channels' filter state (5.3 KB): a zero-initialized static in `.bss`,
/// lent to one `ProbeServer` at a time, so it is never copied through the stack.
static PIPELINE_STATE: ConstStaticCell<PipelineState<f32, TAPS>> =
    ConstStaticCell::new(PipelineState::new());

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    hprintln!("mwd-probe-fw: panic");
    cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Elapsed SysTick ticks between two readings of the down-counter.
fn elapsed(from: u32, to: u32) -> u32 {
    from.wrapping_sub(to) & 0x00FF_FFFF
}

fn ticks(mut f: impl FnMut()) -> u32 {
    let a = SYST::get_current();
    f();
    elapsed(a, SYST::get_current())
}

extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
}

/// Fills the free RAM below the stack with a pattern (for the high-water mark).
fn paint_stack() {
    let bottom = core::ptr::addr_of_mut!(__sheap);
    let sp = cortex_m::register::msp::read() as usize;
    let mut p = bottom;
    while (p as usize) < sp - 512 {
        // SAFETY: [__sheap, sp − 512) is unused RAM between the statics and the stack.
        unsafe {
            p.write_volatile(STACK_PAINT);
            p = p.add(1);
        }
    }
}

/// Bytes of stack ever used: from the top down to the lowest unpainted word.
fn stack_high_water() -> usize {
    let bottom = core::ptr::addr_of_mut!(__sheap) as *const u32;
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = bottom;
    // SAFETY: reads of the RAM painted above; stops at the first overwritten word.
    while unsafe { p.read_volatile() } == STACK_PAINT && (p as usize) < top {
        p = unsafe { p.add(1) };
    }
    top - p as usize
}

fn send(out: &mut MessageWriter, uart: &mut uart::Uart, msg: &impl serde::Serialize) {
    // The UART's writes cannot fail; a message too large for a frame is dropped.
    let _ = out.write(uart, msg);
}

/// Measures each pipeline stage, `REPS` times, and prints the SysTick ticks.
/// Never inlined: its buffers must not stay in `main`'s frame while serving.
#[inline(never)]
fn measure(fe: &mut SimulatedFrontEnd, state: &mut PipelineState<f32, TAPS>) {
    const REPS: u32 = 16;
    let model: ProbeModel<f32> = TRUTH.cast();
    let correction = ProbeCorrection::new(&model);
    let fir = paper_fir::<TAPS>(20.0);
    let (lg, lb) = calibrated_limits();
    let raw = fe.read_sample().unwrap_or_default();
    let (g_raw, b_raw): (Vec3<f32>, Vec3<f32>) = (raw.gravity_counts(), raw.field_counts());
    let mut limits = [LimitFilter::<f32>::new(); 6];
    // One history for the six channels' inputs: the same work as six, without
    // 5.3 KB more stack.
    let mut fir_state = FirState::<f32, TAPS>::new();
    let reference = ReferenceField {
        gravity: 1.0_f32,
        b_total: Some(FIELD.b_total as f32),
        dip: Some(FIELD.dip as f32),
    };
    let qc_limits = QcLimits::<f32>::industry();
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
            for (x, o) in ch.into_iter().zip(y.iter_mut()) {
                *o = black_box(fir_state.process(&fir, black_box(x)));
            }
        }
    });
    // The aligned outputs of settled filters on a constant input: what the survey
    // stage sees while serving (the FIR runs above on one history for brevity, so
    // its outputs mix channels).
    let (ga, ba) = (
        correction.accelerometer.align(g),
        correction.magnetometer.align(b),
    );
    let t_align = ticks(|| {
        for _ in 0..REPS {
            black_box(
                correction
                    .accelerometer
                    .align(black_box(Vec3::new(y[0], y[1], y[2]))),
            );
            black_box(
                correction
                    .magnetometer
                    .align(black_box(Vec3::new(y[3], y[4], y[5]))),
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
    // The whole sample as `serve` runs it, on a calibrated probe (correction and
    // limit filters on) streaming surveys.
    let mut server = ProbeServer::<TAPS>::new(state, "measure", 20.0, true);
    let _ = server.load_calibration(TRUTH_BLOB);
    let _ = server.handle(
        Request::StartStream {
            kind: mwd_hal::link::StreamKind::Survey,
            decimation: 1,
        },
        &mut mwd_hal::probe::Fixed,
    );
    let mut frame = [0u8; MAX_FRAME_LEN];
    let msg = server.on_sample(&raw);
    let t_frame = ticks(|| {
        for _ in 0..REPS {
            if let Some(m) = &msg[0] {
                black_box(encode_frame(black_box(m), &mut frame).ok());
            }
        }
    });
    let t_sample = ticks(|| {
        for _ in 0..REPS {
            for m in server.on_sample(black_box(&raw)).iter().flatten() {
                black_box(encode_frame(m, &mut frame).ok());
            }
        }
    });
    let net = |t: u32| t.saturating_sub(empty);
    hprintln!("measure reps={} empty={}", REPS, empty);
    hprintln!("measure stage=linearize ticks={}", net(t_lin));
    hprintln!("measure stage=limit ticks={}", net(t_limit));
    hprintln!("measure stage=fir ticks={}", net(t_fir));
    hprintln!("measure stage=align ticks={}", net(t_align));
    hprintln!("measure stage=survey ticks={}", net(t_survey));
    hprintln!("measure stage=qc ticks={}", net(t_qc));
    hprintln!("measure stage=frame ticks={}", net(t_frame));
    hprintln!("measure stage=sample ticks={}", net(t_sample));
}

#[entry]
fn main() -> ! {
    paint_stack();
    // `take` succeeds on the first call; there is no second.
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    };
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00FF_FFFF);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();
    // SAFETY: UART0 of mps2-an386, owned by this firmware alone. BAUDDIV 16 is the
    // fastest the CMSDK UART allows (QEMU does not pace it anyway).
    let uart = unsafe { uart::Uart::new(uart::UART0, 16) };
    // The only `take`: it succeeds.
    let Some(state) = PIPELINE_STATE.try_take() else {
        cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    };
    let truth = ProbeCorrection::new(&TRUTH);
    let mut fe = SimulatedFrontEnd::new(truth, FIELD, 1e-4, 20.0, 7);
    measure(&mut fe, state);
    hprintln!(
        "measure stack_high_water_bytes={} (measurement phase)",
        stack_high_water()
    );
    paint_stack();
    exercise_protocol(state);
    serve(uart, fe, state)
}

/// Runs the deepest protocol path once (a blob upload: frame decoded, blob
/// verified and swapped in) and prints its stack high-water mark.
#[inline(never)]
fn exercise_protocol(state: &mut PipelineState<f32, TAPS>) {
    let mut server = ProbeServer::<TAPS>::new(state, "stack", 20.0, true);
    let mut dec = FrameDecoder::new();
    let mut f = [0u8; MAX_FRAME_LEN];
    let mut blob = BlobBytes::new();
    let _ = blob.extend_from_slice(TRUTH_BLOB);
    let req = Request::SetCalibration(blob);
    if let Ok(n) = encode_frame(&req, &mut f) {
        for b in f.iter().take(n) {
            if let Some(Ok(r)) = dec.feed::<Request>(*b) {
                black_box(server.handle(r, &mut mwd_hal::probe::Fixed));
            }
        }
    }
    hprintln!(
        "protocol stack_high_water_bytes={} (blob upload path)",
        stack_high_water()
    );
}

/// The probe's main loop. Its stack use is reported over semihosting after each
/// calibration request (the deepest path), so a host can read it while it runs.
#[inline(never)]
fn serve(
    mut uart: uart::Uart,
    mut fe: SimulatedFrontEnd,
    state: &'static mut PipelineState<f32, TAPS>,
) -> ! {
    paint_stack();
    hprintln!("mwd-probe-fw: serving on UART0");
    let mut server = ProbeServer::<TAPS>::new(
        state,
        concat!("mwd-probe-fw ", env!("CARGO_PKG_VERSION")),
        20.0,
        true,
    );
    let mut decoder = FrameDecoder::new();
    let mut out = MessageWriter::new();
    let mut last = SYST::get_current();
    let mut due: u32 = 0;
    let mut samples: u32 = 0;
    loop {
        while let Some(b) = uart.try_read_byte() {
            if let Some(Ok(req)) = decoder.feed::<Request>(b) {
                let calibration =
                    matches!(req, Request::SetCalibration(_) | Request::GetCalibration);
                let resp = server.handle(req, &mut fe);
                send(&mut out, &mut uart, &resp);
                if calibration {
                    hprintln!("serving stack_high_water_bytes={}", stack_high_water());
                }
            }
        }
        let now = SYST::get_current();
        due = due.saturating_add(elapsed(last, now));
        last = now;
        if due >= TICKS_PER_SAMPLE {
            due -= TICKS_PER_SAMPLE;
            samples = samples.wrapping_add(1);
            if samples.is_multiple_of(200) {
                hprintln!(
                    "serving stack_high_water_bytes={} after {} samples",
                    stack_high_water(),
                    samples
                );
            }
            let Ok(sample) = fe.read_sample();
            for m in server.on_sample(&sample).iter().flatten() {
                send(&mut out, &mut uart, m);
            }
        }
    }
}
