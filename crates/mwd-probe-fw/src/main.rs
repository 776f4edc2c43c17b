//! MWD probe firmware for QEMU's `mps2-an386` (Cortex-M4F), the serving image: the
//! `mwd-probe` application (per-sample pipeline: linearize → limit → FIR, 6
//! channels × 111 taps → align → survey → QC → frame) at the configured rate on a
//! simulated front end, serving the `mwd-hal` link protocol on UART0.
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
use mwd_hal::link::{FrameDecoder, MessageWriter, Request, MAX_WIRE_FRAME_LEN};
use mwd_hal::FrontEnd;
use mwd_probe::{ConfigError, ProbeServer, FIR_CAPACITY};
use mwd_probe_fw::board::{self, stack, systick, txq::TxQueue, uart};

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
fn new_server() -> Result<ProbeServer<'static, FIR_CAPACITY>, ConfigError> {
    ProbeServer::new(mwd_probe_fw::pipeline_state(), &mwd_probe_fw::config())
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
    let mut fe = match mwd_probe_fw::front_end() {
        Ok(fe) => fe,
        Err(_) => {
            hprintln!("mwd-probe-fw: the built-in truth is unusable");
            board::exit(false)
        }
    };
    let ticks_per_sample = systick::ticks_per_sample(mwd_probe_fw::config().sample_rate_hz());
    // Used where it is built (borrowed, not moved out of its `Result`): the move
    // costs 0.8 KB more of this frame (measured).
    let mut server = new_server();
    let server = match &mut server {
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
    let mut last = systick::now();
    let mut due: u32 = 0;
    let mut samples: u32 = 0;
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
            if let Some(resp) = server.serve_frame(frame, &mut fe, q.dropped()) {
                // A response may use the whole queue.
                send(&mut out, &mut q, 0, &resp);
            }
            if calibration {
                hprintln!("serving stack_high_water_bytes={}", stack::high_water());
            }
        }
        let now = systick::now();
        due = due.saturating_add(systick::elapsed(last, now));
        last = now;
        if due >= ticks_per_sample {
            due -= ticks_per_sample;
            samples = samples.wrapping_add(1);
            if samples.is_multiple_of(200) {
                hprintln!(
                    "serving stack_high_water_bytes={} after {} samples ({} failed, {} frames dropped)",
                    stack::high_water(),
                    samples,
                    fe.failures(),
                    q.dropped()
                );
            }
            // The sample, then the temperature at its time, then the pipeline. A
            // sample the truth cannot produce is not sent (counted above).
            let sample = fe.read_sample();
            server.set_temperature(fe.read_temperature().ok().flatten());
            if let Ok(sample) = sample {
                // Stream frames leave room for a response of the largest size.
                for m in server.on_sample(&sample).iter().flatten() {
                    send(&mut out, &mut q, MAX_WIRE_FRAME_LEN, m);
                }
                q.pump(&mut uart);
            }
        }
    }
}
