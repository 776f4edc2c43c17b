//! MWD probe firmware for QEMU's `mps2-an386` (Cortex-M4F), the serving image: the
//! `mwd-probe` application on a simulated front end, serving the `mwd-hal` link
//! protocol on UART0. Acquisition is DRDY-driven: TIMER0 interrupts at the ADC's
//! data rate (1000 SPS) standing in for DRDY ([`board::drdy`]), and every
//! conversion is linearized and decimated (anti-alias cascade, 50 conversions
//! per 20 Hz sample); each block's end runs the pipeline (limit → FIR, 6
//! channels × 111 taps → align → survey → QC → frame).
//! Calibrations arrive over the link and are verified before use.
//!
//! Sampling never waits on the link: messages go into a transmit queue
//! ([`board::txq`], [`TX_QUEUE_BYTES`]) that drains while UART0's transmitter has
//! room; a frame the queue cannot hold whole is dropped and counted.
//!
//! The probe reads its temperature before each sample (the simulated front end's
//! oven); a temperature-model calibration is evaluated there when it moved more
//! than the configured step.
//!
//! Over semihosting it prints its stack high-water mark after every calibration
//! commit or read-back (the deepest path: a blob verified and swapped in) and, with
//! the count of frames dropped so far, every 200 samples;
//! `measure.sh` uploads a blob to read it. The instruction figures come from the
//! measurement harness (`src/bin/measure.rs`).
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::hprintln;
use mwd_hal::link::{FrameDecoder, FrameError, MessageWriter, Request, MAX_WIRE_FRAME_LEN};
use mwd_hal::FrontEnd;
use mwd_probe::sim::SimError;
use mwd_probe::ConfigError;
use mwd_probe_fw::board::{self, drdy, stack, systick, txq::TxQueue, uart};
use mwd_probe_fw::ProbeFrontEnd;
use static_cell::StaticCell;

/// The transmit queue's size: room for the largest response (a frame of protocol
/// 3 is at most 164 bytes on the wire) plus the stream frames of several samples (a
/// back-pressured link fills it within a second; after that frames are dropped,
/// and counted, instead of the sampling stopping).
pub const TX_QUEUE_BYTES: usize = 512;

type Queue = TxQueue<TX_QUEUE_BYTES>;

/// Queues one message, keeping `reserve` bytes free (a frame that does not fit is
/// dropped and counted; a message too large for a frame is dropped).
fn send(out: &mut MessageWriter, q: &mut Queue, reserve: usize, msg: &impl serde::Serialize) {
    let _ = out.write(&mut q.frames(reserve), msg);
}

/// The probe, on the filter state. Never inlined, so that the FIR design's
/// buffers are off the stack once serving starts (the configuration is built in
/// here, so the design is still specialized for it at compile time).
#[inline(never)]
fn new_server() -> &'static mut Result<Server, ConfigError> {
    match SERVER.try_init_with(|| {
        Server::new(
            mwd_probe_fw::pipeline_state(),
            mwd_probe_fw::blob_buffers(),
            &mwd_probe_fw::config(),
        )
    }) {
        Some(s) => s,
        None => board::exit(false),
    }
}

use mwd_probe_fw::Server;

/// The probe and its simulated front end, built where they stay (a `static`):
/// on the stack each was there twice, as a `Result` and as its value.
static SERVER: StaticCell<Result<Server, ConfigError>> = StaticCell::new();
static FRONT_END: StaticCell<Result<ProbeFrontEnd, SimError>> = StaticCell::new();

#[inline(never)]
fn new_front_end() -> &'static mut Result<ProbeFrontEnd, SimError> {
    match FRONT_END.try_init_with(mwd_probe_fw::probe_front_end) {
        Some(fe) => fe,
        None => board::exit(false),
    }
}

/// Answers a request. Never inlined: the request and its answer (half a
/// kilobyte each) then live in this frame only while it runs, not in the serve
/// loop's for good.
#[inline(never)]
fn answer(
    server: &mut Server,
    frame: Result<Request, FrameError>,
    fe: &mut ProbeFrontEnd,
    dropped_frames: u32,
) -> Option<mwd_hal::link::Response> {
    server.serve_frame(frame, fe, dropped_frames)
}

/// Reads one conversion and takes it through the probe, queueing what it
/// streams (stream frames leave room for a response of the largest size). A
/// conversion the truth cannot produce is not decimated (it is counted). Never
/// inlined, for the same reason as [`answer`].
#[inline(never)]
fn convert(server: &mut Server, fe: &mut ProbeFrontEnd, out: &mut MessageWriter, q: &mut Queue) {
    // The conversion, then the temperature at its time, then the probe.
    let sample = fe.read_sample();
    server.set_temperature(fe.read_temperature().ok().flatten());
    if let Ok(sample) = sample {
        for m in server.on_conversion(&sample).iter().flatten() {
            send(out, q, MAX_WIRE_FRAME_LEN, m);
        }
    }
}

#[entry]
fn main() -> ! {
    stack::paint();
    // `take` succeeds on the first call; there is no second.
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        board::exit(false)
    };
    systick::start(&mut cp.SYST);
    // SAFETY: UART0 of mps2-an386, owned by this firmware alone. BAUDDIV 16 is the
    // fastest the CMSDK UART allows (QEMU does not pace it anyway).
    let uart = unsafe { uart::Uart::new(uart::UART0, 16) };
    serve(uart)
}

/// The probe's main loop: serves the link on `uart` and samples the front end at
/// the configured rate.
fn serve(mut uart: uart::Uart) -> ! {
    let fe = match new_front_end() {
        Ok(fe) => fe,
        Err(_) => {
            hprintln!("mwd-probe-fw: the built-in truth is unusable");
            board::exit(false)
        }
    };
    // Used where it is built (borrowed, not moved out of its `Result`): the move
    // costs 0.8 KB more of this frame (measured).
    let server = match new_server() {
        Ok(s) => s,
        Err(e) => mwd_probe_fw::refuse_config(e),
    };
    hprintln!(
        "mwd-probe-fw: serving on UART0 (stack high-water after set-up: {} bytes)",
        stack::high_water()
    );
    let mut decoder = FrameDecoder::new();
    let mut out = MessageWriter::new();
    let mut q = Queue::new();
    let mut taken: u32 = 0;
    let mut backlog: u32 = 0;
    let mut conversions: u32 = 0;
    // A report every 200 pipeline samples.
    let every = u32::try_from(server.decimation_factor())
        .unwrap_or(1)
        .saturating_mul(200)
        .max(1);
    // The temperature at boot, so `Info` has it before the first conversion.
    server.set_temperature(fe.read_temperature().ok().flatten());
    drdy::start(mwd_probe_fw::config().adc_rate_hz());
    loop {
        q.pump(&mut uart);
        while let Some(b) = uart.try_read_byte() {
            let Some(frame) = decoder.feed::<Request>(b) else {
                continue;
            };
            let calibration = matches!(
                frame,
                Ok(Request::CommitCalibration { .. } | Request::GetCalibration { .. })
            );
            if let Some(resp) = answer(server, frame, fe, q.dropped()) {
                // A response may use the whole queue.
                send(&mut out, &mut q, 0, &resp);
            }
            if calibration {
                hprintln!("serving stack_high_water_bytes={}", stack::high_water());
            }
        }
        // One conversion per DRDY pulse, in order, none skipped: a loop that
        // fell behind (a blob upload) catches up.
        let pending = drdy::pulses().wrapping_sub(taken);
        backlog = backlog.max(pending);
        for _ in 0..pending {
            taken = taken.wrapping_add(1);
            conversions = conversions.wrapping_add(1);
            if conversions.is_multiple_of(every) {
                hprintln!(
                    "serving stack_high_water_bytes={} after {} conversions ({} failed, {} frames dropped, DRDY backlog at most {})",
                    stack::high_water(),
                    conversions,
                    fe.failures(),
                    q.dropped(),
                    backlog
                );
            }
            convert(server, fe, &mut out, &mut q);
            q.pump(&mut uart);
        }
    }
}
