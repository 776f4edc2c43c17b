//! MWD probe firmware, the serving image: the `mwd-probe` application on the
//! board's front end (`mwd_probe_fw::ProbeFrontEnd`: the ADS131M06 on the probe
//! board, a simulated one in QEMU), serving the `mwd-hal` link protocol on the
//! board's serial link ([`board`]: the STM32F405 probe board, its QEMU
//! netduinoplus2 build, or QEMU's mps2-an386). Acquisition is DRDY-driven: one
//! conversion per DRDY pulse ([`board::drdy`]: the ADC's line on EXTI, or a timer
//! standing in for it in QEMU) at the ADC's data rate (1000 SPS), and every
//! conversion is linearized and decimated (anti-alias cascade, 50 conversions
//! per 20 Hz sample); each block's end runs the pipeline (limit → FIR, 6
//! channels × 111 taps → align → survey → QC → frame).
//! Calibrations arrive over the link and are verified before use; every one
//! accepted is committed to the calibration store in flash ([`board::flash`],
//! `mwd_probe::store`), and at boot the newest stored one is loaded and checked
//! as an upload is, so the probe surveys calibrated after a power cycle with no
//! upload.
//!
//! Sampling never waits on the link: messages go into a transmit queue
//! ([`board::txq`], [`TX_QUEUE_BYTES`]) that drains while the link's transmitter has
//! room; a frame the queue cannot hold whole is dropped and counted.
//!
//! The probe reads its temperature before each sample (the simulated front end's
//! oven); a temperature-model calibration is evaluated there when it moved more
//! than the configured step.
//!
//! It runs without a debugger: no semihosting (a probe with none attached would
//! fault at the first call; measure.sh checks the image's symbols). What it has
//! to say goes out as `Log` frames on the link ([`mwd_hal::link::LogMsg`]):
//! at boot why it reset and what its calibration store gave (lost when no host
//! listens yet: `Info` and `Audit` say the same), its stack high-water mark after
//! every calibration commit or read-back (the deepest path: a blob verified and
//! swapped in), and every 200 samples its stack mark, its duty cycle and
//! [`board::log_code`]'s counters. The serve loop feeds the watchdog
//! ([`board::watchdog`]) and sleeps (WFI) whenever it has nothing to do; a panic
//! or a HardFault resets the probe, the reason kept for `Info` after the boot
//! ([`board::reset`]). The instruction figures come from the measurement
//! harness (`src/bin/measure.rs`).
#![no_std]
#![no_main]

use cortex_m_rt::entry;
#[cfg(feature = "stm32f4")]
use mwd_hal::front_end::{Backlog, ADC_BUFFERED_CONVERSIONS};
use mwd_hal::link::StoreFault;
use mwd_hal::link::{
    FrameDecoder, FrameError, LogMsg, MessageWriter, Request, ResetReason, Streamed,
    MAX_WIRE_FRAME_LEN,
};
use mwd_hal::FrontEnd;
use mwd_probe::store::CalibrationStore;
use mwd_probe::ConfigError;
use mwd_probe_fw::board::reset::{self, Cause};
use mwd_probe_fw::board::sleep::DutyCycle;
use mwd_probe_fw::board::{self, drdy, flash, log_code, stack, txq::TxQueue, watchdog};
use mwd_probe_fw::{FrontEndFault, ProbeFrontEnd};
use static_cell::StaticCell;

/// The transmit queue's size: room for the largest response (a frame of protocol
/// 6 is at most 180 bytes on the wire) plus the stream frames of several samples (a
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
    let (Some(state), Some(blobs)) = (mwd_probe_fw::pipeline_state(), mwd_probe_fw::blob_buffers())
    else {
        board::halt()
    };
    match SERVER.try_init_with(|| Server::new(state, blobs, &mwd_probe_fw::config())) {
        Some(s) => s,
        None => board::halt(),
    }
}

use mwd_probe_fw::Server;

/// The probe and its simulated front end, built where they stay (a `static`):
/// on the stack each was there twice, as a `Result` and as its value.
static SERVER: StaticCell<Result<Server, ConfigError>> = StaticCell::new();
static FRONT_END: StaticCell<Result<ProbeFrontEnd, FrontEndFault>> = StaticCell::new();

/// The calibration store over the board's flash, where it stays (its working
/// buffer holds a whole record).
type Store = CalibrationStore<flash::StoreFlash>;
static STORE: StaticCell<Result<Store, StoreFault>> = StaticCell::new();

/// The store on the board's whole store region (`Layout` if the region cannot
/// be had).
#[inline(never)]
fn new_store() -> Option<&'static mut Result<Store, StoreFault>> {
    STORE.try_init_with(|| {
        let flash = flash::take().ok_or(StoreFault::Layout)?;
        // BYTES (64 KiB) fits a u32.
        CalibrationStore::new(flash, 0..flash::BYTES as u32)
    })
}

#[inline(never)]
fn new_front_end(parts: board::FrontEndParts) -> &'static mut Result<ProbeFrontEnd, FrontEndFault> {
    match FRONT_END.try_init_with(|| mwd_probe_fw::probe_front_end(parts)) {
        Some(fe) => fe,
        None => board::halt(),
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

/// Reads conversion `index` (the DRDY count's number for it) and takes it
/// through the probe, queueing what it streams (stream frames leave room for a
/// response of the largest size). A conversion the truth cannot produce is not
/// decimated (it is counted, and the probe sees a gap in the numbers). Never
/// inlined, for the same reason as [`answer`].
#[inline(never)]
fn convert(
    server: &mut Server,
    fe: &mut ProbeFrontEnd,
    index: u32,
    out: &mut MessageWriter,
    q: &mut Queue,
) {
    // The conversion, then the temperature at its time, then the probe.
    let sample = fe.read_sample();
    server.set_temperature(fe.read_temperature().ok().flatten());
    if let Ok(sample) = sample {
        for m in server
            .on_numbered_conversion(index, &sample)
            .iter()
            .flatten()
        {
            send(out, q, MAX_WIRE_FRAME_LEN, m);
        }
    }
}

/// The reset reason as the link reports it.
fn reported(cause: Cause) -> ResetReason {
    match cause {
        Cause::PowerOn => ResetReason::PowerOn,
        Cause::Watchdog => ResetReason::Watchdog,
        Cause::HardFault => ResetReason::HardFault,
        Cause::Panic => ResetReason::Panic,
        Cause::Software => ResetReason::Software,
        Cause::Unknown => ResetReason::Unknown,
    }
}

#[entry]
fn main() -> ! {
    // First: the next reset overwrites the word.
    let cause = reset::take();
    stack::paint();
    // The board's clocks, SysTick, link and front-end parts (once: there is no
    // second call).
    let Some(b) = board::init(cause) else {
        board::halt()
    };
    serve(b)
}

/// Queues a log message (it keeps room for a response, as stream frames do).
fn log(out: &mut MessageWriter, q: &mut Queue, msg: LogMsg) {
    send(out, q, MAX_WIRE_FRAME_LEN, &Streamed::Log(msg));
}

/// The stack's deepest so far, as a log message.
fn stack_log() -> LogMsg {
    LogMsg::StackHighWater {
        bytes: u32::try_from(stack::high_water()).unwrap_or(u32::MAX),
    }
}

/// The probe's main loop: serves the board's link and samples the front end at
/// the configured rate.
fn serve(b: board::Board) -> ! {
    let (mut uart, cause) = (b.link, b.cause);
    let fe = match new_front_end(b.front_end) {
        Ok(fe) => fe,
        Err(_) => board::halt(),
    };
    // Used where it is built (borrowed, not moved out of its `Result`): the move
    // costs 0.8 KB more of this frame (measured).
    let server = match new_server() {
        Ok(s) => s,
        Err(_) => board::halt(),
    };
    server.set_reset_reason(reported(cause));
    // The newest stored calibration, checked as an upload is (a store that
    // cannot be had leaves the probe without one: `Audit` says NoStore).
    if let Some(Ok(store)) = new_store() {
        server.attach_store(store);
    }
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
    log(&mut out, &mut q, server.boot_log());
    log(&mut out, &mut q, stack_log());
    for (code, value) in b.facts {
        log(&mut out, &mut q, LogMsg::Board { code, value });
    }
    watchdog::start();
    uart.wake_on_traffic();
    let mut duty = DutyCycle::new();
    let mut reported_at = (0u64, 0u64);
    drdy::start(mwd_probe_fw::config().adc_rate_hz());
    loop {
        watchdog::feed();
        q.pump(&mut uart);
        while let Some(b) = uart.try_read_byte() {
            let Some(frame) = decoder.feed::<Request>(b) else {
                continue;
            };
            let calibration = matches!(
                frame,
                Ok(Request::CommitCalibration { .. } | Request::GetCalibration { .. })
            );
            #[cfg(feature = "fault-on-ping")]
            if let Ok(Request::Ping { nonce }) = frame {
                fail_on_purpose(nonce);
            }
            if let Some(resp) = answer(server, frame, fe, q.dropped()) {
                // A response may use the whole queue.
                send(&mut out, &mut q, 0, &resp);
            }
            if let Some(m) = server.take_log() {
                log(&mut out, &mut q, m);
            }
            if calibration {
                log(&mut out, &mut q, stack_log());
            }
        }
        // One conversion per DRDY pulse, in order, numbered by the count. The
        // stand-in's pulses come late when QEMU's host is busy, which no real
        // ADC does, so this loop catches up (none skipped); on an ADS131M06 a
        // loop more than `ADC_BUFFERED_CONVERSIONS` behind has lost the rest
        // (`mwd_hal::front_end::Backlog`), and the probe counts that gap.
        let made = drdy::pulses();
        backlog = backlog.max(made.wrapping_sub(taken));
        // The real ADC holds two: the rest are lost, skipped in the numbering so
        // the probe counts the gap and restarts its filters across it.
        #[cfg(feature = "stm32f4")]
        let pending = {
            let late = Backlog::of(made, taken, ADC_BUFFERED_CONVERSIONS);
            taken = taken.wrapping_add(late.missed);
            conversions = conversions.wrapping_add(late.missed);
            late.buffered
        };
        #[cfg(not(feature = "stm32f4"))]
        let pending = made.wrapping_sub(taken);
        for _ in 0..pending {
            duty.tick();
            taken = taken.wrapping_add(1);
            conversions = conversions.wrapping_add(1);
            if conversions.is_multiple_of(every) {
                let (awake, total) = duty.awake_and_total();
                let (awake, period) = (awake - reported_at.0, total - reported_at.1);
                reported_at = (reported_at.0 + awake, total);
                log(&mut out, &mut q, stack_log());
                let busy_per_mille = (awake * 1000).checked_div(period).unwrap_or(0);
                log(
                    &mut out,
                    &mut q,
                    LogMsg::DutyCycle {
                        busy_per_mille: u16::try_from(busy_per_mille).unwrap_or(u16::MAX),
                    },
                );
                for (code, value) in [
                    (log_code::AWAKE_TICKS, awake),
                    (log_code::PERIOD_TICKS, period),
                    (log_code::DRDY_BACKLOG, u64::from(backlog)),
                    (log_code::CONVERSION_FAILURES, u64::from(fe.failures())),
                ] {
                    let value = u32::try_from(value).unwrap_or(u32::MAX);
                    log(&mut out, &mut q, LogMsg::Board { code, value });
                }
            }
            convert(server, fe, taken.wrapping_sub(1), &mut out, &mut q);
            q.pump(&mut uart);
        }
        duty.sleep(|| {
            uart.rx_ready() || (!q.is_empty() && uart.tx_ready()) || drdy::pulses() != taken
        });
    }
}

/// Test images only (feature `fault-on-ping`): the failures a probe must survive,
/// on request. 1: the serve loop stalls (spins, interrupts still served, the
/// watchdog no longer fed); 2: a panic; 3: a HardFault (an undefined
/// instruction, escalated: no UsageFault handler is enabled). Other nonces are
/// answered as usual.
#[cfg(feature = "fault-on-ping")]
fn fail_on_purpose(nonce: u32) {
    match nonce {
        1 => loop {
            cortex_m::asm::nop();
        },
        2 => panic!("a panic on request (fault-on-ping)"),
        3 => cortex_m::asm::udf(),
        _ => {}
    }
}

/// A panic resets the probe, saying so (`Info` after the boot).
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    reset::restart(Cause::Panic)
}
