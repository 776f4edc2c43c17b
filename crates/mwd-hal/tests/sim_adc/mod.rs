//! A simulated TI ADS131M06 behind an embedded-hal 1.0 [`SpiDevice`], for tests.
//!
//! What it models (datasheet SBAS949A):
//! - frames of eight words (24-bit by default: MODE.WLENGTH = 01): the device sends
//!   the response to the previous frame's command, six channel words and an output
//!   CRC-16-CCITT over everything before it; the host sends a command, data words
//!   and, when MODE.RX_CRC_EN is set, an input CRC right after them. Another word
//!   length or CRC type changes the layout the device clocks out (the 24-byte frame
//!   the host reads is then garbage to a 24-bit reader);
//! - a conversion every `period_ns` of the shared clock into a two-deep buffer
//!   (§8.5.1.9.1): when the host does not read, the buffer keeps the two earlier
//!   conversions and later ones are lost, so a read after a pause returns old data
//!   until the buffer is drained;
//! - RESET: for tREGACQ (5 µs) after the RESET frame the device is not ready — a
//!   frame started sooner reads all ones (bad CRC) and its command is ignored; the
//!   first frame after that answers 0xFF26;
//! - STATUS: RESET (bit 10) after power-up, RESET or a brown-out, until cleared by
//!   writing MODE.RESET = 0; CRC_ERR (bit 12) after a frame whose input CRC was
//!   wrong (with RX_CRC_EN), cleared when STATUS is read; DRDY bits while the
//!   buffer holds a conversion; WLENGTH and CRC_TYPE mirrored from MODE;
//! - registers ID (0x2601), STATUS, MODE (default 0x0510), CLOCK, GAIN1/2, CFG;
//! - CLOCK sets the conversion period, 2 · OSR / f_CLKIN (OSR from OSR[2:0],
//!   §8.3.5); with every CHn_EN off nothing converts; turning channels on,
//!   changing OSR or PWR while on, or writing a gain restarts the digital filter:
//!   conversions start again one `restart_phase` (default a full period) after the
//!   write, and each one whose filter window (sinc3 then sinc1, §8.3.7.1.2: span
//!   3(n − 1) + 1 + (m − 1)·n modulator clocks) reaches back before the restart is
//!   [`UNSETTLED`] on every channel. After a reset the fast-settling filter
//!   (§8.3.7.1.1) gives settled data at once.
//!
//! Time only passes through the shared [`Clock`] (advanced by [`SimDelay`] or by
//! the test): the bus itself is modelled as infinitely fast, the worst case for
//! tREGACQ.
#![allow(dead_code)]

use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::rc::Rc;

use embedded_hal::delay::DelayNs;
use embedded_hal::spi::{ErrorType, Operation, SpiDevice};

/// tREGACQ, the datasheet's minimum from a RESET to the next frame.
pub const T_REGACQ_NS: u64 = 5_000;
/// Conversions the device buffers.
pub const DEPTH: usize = 2;
/// Default MODE: RESET flag, 24-bit words, SPI timeout.
pub const MODE_DEFAULT: u16 = 0x0510;
/// MODE/STATUS bits.
pub const RESET_BIT: u16 = 0x0400;
pub const CRC_ERR: u16 = 0x1000;
pub const RX_CRC_EN: u16 = 0x1000;
pub const CRC_TYPE: u16 = 0x0800;
pub const WLENGTH: u16 = 0x0300;
/// What an unsettled conversion reads on every channel (the most negative code).
pub const UNSETTLED: i32 = -8_388_608;
/// The filter's (sinc3 OSR, sinc1 OSR) for each OSR[2:0] code (§8.3.7.1.2).
pub const FILTER: [(u64, u64); 8] = [
    (128, 1),
    (256, 1),
    (512, 1),
    (1024, 1),
    (1024, 2),
    (1024, 4),
    (1024, 8),
    (1016, 16),
];

/// Virtual time in nanoseconds, shared by the device and the delay.
#[derive(Clone, Default)]
pub struct Clock(Rc<Cell<u64>>);

impl Clock {
    pub fn now(&self) -> u64 {
        self.0.get()
    }
    pub fn advance_ns(&self, ns: u64) {
        self.0.set(self.0.get() + ns);
    }
    pub fn advance_us(&self, us: u64) {
        self.advance_ns(us * 1_000);
    }
}

/// A [`DelayNs`] that advances the shared clock.
pub struct SimDelay(pub Clock);

impl DelayNs for SimDelay {
    fn delay_ns(&mut self, ns: u32) {
        self.0.advance_ns(u64::from(ns));
    }
}

pub use crate::crc16::{crc_ansi, crc_ccitt};

/// The channel values of conversion `k` (channel 0 is `k` itself, so a test can
/// tell how old a sample is).
pub fn conversion(k: u64) -> [i32; 6] {
    let k = (k % 1_000_000) as i32;
    [k, -k, k + 100, -(k + 100), 2 * k, -2 * k]
}

#[derive(Debug)]
struct State {
    /// Registers 0x00..=0x3F.
    regs: [u16; 64],
    /// Buffered conversions (index k).
    fifo: VecDeque<u64>,
    /// The last conversion clocked out (repeated when nothing new is ready).
    last: Option<u64>,
    /// Conversion k ≥ 1 since the filter's last restart happens at `t0` plus
    /// `phase + (k − 1) · OSR` modulator clocks.
    t0: u64,
    /// Modulator clocks from the restart to the first conversion.
    phase: u64,
    /// Whether conversions since the restart can be unsettled (not after a reset).
    settling: bool,
    /// The phase the next restart takes (None: a full period).
    restart_phase: Option<u64>,
    /// Next conversion index to happen (overall, for [`conversion`]).
    next: u64,
    /// The index of the first conversion since the restart.
    first: u64,
    /// Not ready until this time (after a RESET).
    busy_until: u64,
    /// The response the next frame carries.
    pending: Pending,
    crc_err: bool,
    corrupt_next_output: bool,
    corrupt_next_input: bool,
    /// Every frame's first command word as received, for tests.
    commands: Vec<u16>,
    /// Whether each frame's input CRC was right (when checked).
    frames: usize,
}

#[derive(Debug, Clone, Copy)]
enum Pending {
    Status,
    Word(u16),
}

/// The simulated device. Clone it to keep a handle for inspection and faults.
#[derive(Clone)]
pub struct SimAdc {
    clock: Clock,
    clkin_hz: u64,
    state: Rc<RefCell<State>>,
}

impl SimAdc {
    /// Powered up (long ago, at time 0) on an 8.192 MHz clock: 4 kSPS.
    pub fn new(clock: Clock) -> Self {
        Self::with_clkin(clock, 8_192_000)
    }

    pub fn with_clkin(clock: Clock, clkin_hz: u64) -> Self {
        let now = clock.now();
        let mut s = State {
            regs: [0; 64],
            fifo: VecDeque::new(),
            last: None,
            t0: now,
            phase: 1024,
            settling: false,
            restart_phase: None,
            next: 1,
            first: 1,
            busy_until: now,
            pending: Pending::Status,
            crc_err: false,
            corrupt_next_output: false,
            corrupt_next_input: false,
            commands: Vec::new(),
            frames: 0,
        };
        defaults(&mut s.regs);
        Self {
            clock,
            clkin_hz,
            state: Rc::new(RefCell::new(s)),
        }
    }

    /// The next filter restart makes its first conversion `clocks` modulator
    /// clocks later (1 ..= OSR), not a full period: the worst case for settling.
    pub fn set_restart_phase(&self, clocks: u64) {
        self.state.borrow_mut().restart_phase = Some(clocks);
    }

    /// Every conversion made since the last filter restart: (index, settled).
    pub fn made_since_restart(&self) -> Vec<(u64, bool)> {
        let now = self.clock.now();
        let mut s = self.state.borrow_mut();
        self.catch_up(&mut s, now);
        (s.first..s.next).map(|k| (k, settled(&s, k))).collect()
    }

    /// The time of conversion `k` (an overall index), ns.
    pub fn time_of(&self, k: u64) -> u64 {
        let s = self.state.borrow();
        self.conversion_time(&s, k)
    }

    fn conversion_time(&self, s: &State, k: u64) -> u64 {
        let osr = osr_of(s.regs[0x03]);
        let clocks = s.phase + (k - s.first) * osr;
        // f_MOD = f_CLKIN / 2.
        s.t0 + (u128::from(clocks) * 2_000_000_000 / u128::from(self.clkin_hz)) as u64
    }

    pub fn clock(&self) -> &Clock {
        &self.clock
    }

    /// The register as the device holds it.
    pub fn register(&self, addr: u8) -> u16 {
        let mut s = self.state.borrow_mut();
        status_refresh(&mut s);
        s.regs[usize::from(addr & 0x3F)]
    }

    /// Sets a register directly (a test's way to start from another state).
    pub fn set_register(&self, addr: u8, value: u16) {
        self.state.borrow_mut().regs[usize::from(addr & 0x3F)] = value;
    }

    /// The next output frame is corrupted (one bit), as by noise on MISO or an
    /// unknown prior state.
    pub fn corrupt_next_output(&self) {
        self.state.borrow_mut().corrupt_next_output = true;
    }

    /// The next input frame is corrupted (one bit of its command) on MOSI.
    pub fn corrupt_next_input(&self) {
        self.state.borrow_mut().corrupt_next_input = true;
    }

    /// A supply brown-out: the device resets itself (registers to their defaults,
    /// the buffer emptied, STATUS.RESET set).
    pub fn brown_out(&self) {
        let now = self.clock.now();
        let mut s = self.state.borrow_mut();
        power_on_reset(&mut s, now);
    }

    /// The first command word of every frame so far.
    pub fn commands(&self) -> Vec<u16> {
        self.state.borrow().commands.clone()
    }

    pub fn frames(&self) -> usize {
        self.state.borrow().frames
    }

    fn catch_up(&self, s: &mut State, now: u64) {
        if now < s.busy_until || s.regs[0x03] & 0x3F00 == 0 {
            return;
        }
        while self.conversion_time(s, s.next) <= now {
            if s.fifo.len() < DEPTH {
                s.fifo.push_back(s.next);
            }
            s.next += 1;
        }
    }

    /// The filter restarts now (a channel enabled, the rate or a gain changed).
    fn restart(&self, s: &mut State, now: u64) {
        let osr = osr_of(s.regs[0x03]);
        s.t0 = now;
        s.phase = s.restart_phase.take().unwrap_or(osr).clamp(1, osr);
        s.settling = true;
        s.first = s.next;
    }

    /// One frame: `mosi` in, returns MISO (same length).
    fn frame(&self, mosi: &[u8]) -> Vec<u8> {
        let now = self.clock.now();
        let mut s = self.state.borrow_mut();
        s.frames += 1;
        if now < s.busy_until {
            // Still in reset: MISO floats high, the command is ignored.
            s.commands.push(u16::from_be_bytes([
                mosi.first().copied().unwrap_or(0),
                mosi.get(1).copied().unwrap_or(0),
            ]));
            return vec![0xFF; mosi.len()];
        }
        self.catch_up(&mut s, now);
        status_refresh(&mut s);
        let mode = s.regs[0x02];
        let wl = match mode & WLENGTH {
            0x0000 => 2,
            0x0100 => 3,
            _ => 4,
        };
        // Output: response, six channels, CRC.
        let response = match s.pending {
            Pending::Status => {
                let st = s.regs[0x01];
                s.crc_err = false; // cleared by reading STATUS
                st
            }
            Pending::Word(w) => w,
        };
        let data_of = |s: &State, k: u64| {
            if settled(s, k) {
                conversion(k)
            } else {
                [UNSETTLED; 6]
            }
        };
        let data = match s.fifo.pop_front() {
            Some(k) => {
                s.last = Some(k);
                data_of(&s, k)
            }
            None => s.last.map(|k| data_of(&s, k)).unwrap_or([0; 6]),
        };
        let mut out = Vec::new();
        let push_word16 = |out: &mut Vec<u8>, w: u16| {
            out.extend(w.to_be_bytes());
            out.resize(out.len() + wl - 2, 0);
        };
        push_word16(&mut out, response);
        for c in data {
            let b = c.to_be_bytes();
            match wl {
                2 => out.extend(&b[1..3]),
                3 => out.extend(&b[1..4]),
                _ => {
                    out.extend(&b[1..4]);
                    out.push(0);
                }
            }
        }
        let crc = if mode & CRC_TYPE != 0 {
            crc_ansi(&out)
        } else {
            crc_ccitt(&out)
        };
        push_word16(&mut out, crc);
        out.resize(mosi.len().max(out.len()), 0);
        out.truncate(mosi.len());
        if std::mem::take(&mut s.corrupt_next_output) {
            if let Some(b) = out.get_mut(4) {
                *b ^= 0x10;
            }
        }
        // Input: command, data, CRC (24-bit words assumed by this model for input).
        let mut mosi = mosi.to_vec();
        if std::mem::take(&mut s.corrupt_next_input) {
            if let Some(b) = mosi.get_mut(1) {
                *b ^= 0x01;
            }
        }
        let w = |i: usize| -> u16 {
            let j = i * wl;
            u16::from_be_bytes([
                mosi.get(j).copied().unwrap_or(0),
                mosi.get(j + 1).copied().unwrap_or(0),
            ])
        };
        let cmd = w(0);
        s.commands.push(cmd);
        let n_data = if cmd & 0xE000 == 0x6000 {
            usize::from(cmd & 0x7F) + 1
        } else {
            0
        };
        if mode & RX_CRC_EN != 0 {
            let covered = mosi.get(..(1 + n_data) * wl).unwrap_or(&[]);
            let want = if mode & CRC_TYPE != 0 {
                crc_ansi(covered)
            } else {
                crc_ccitt(covered)
            };
            if w(1 + n_data) != want {
                s.crc_err = true;
                s.pending = Pending::Status;
                status_refresh(&mut s);
                return out;
            }
        }
        s.pending = Pending::Status;
        match cmd {
            0x0000 => {}
            0x0011 => {
                power_on_reset(&mut s, now);
                s.busy_until = now + T_REGACQ_NS;
                s.t0 = s.busy_until;
                s.first = s.next;
                s.pending = Pending::Word(0xFF26);
            }
            0x0022 | 0x0033 => s.pending = Pending::Word(cmd),
            c if c & 0xE000 == 0xA000 => {
                let addr = usize::from((c >> 7) & 0x3F);
                s.pending = Pending::Word(s.regs[addr]);
            }
            c if c & 0xE000 == 0x6000 => {
                let addr = usize::from((c >> 7) & 0x3F);
                for k in 0..n_data {
                    let a = addr + k;
                    let v = w(1 + k);
                    match a {
                        0x00 | 0x01 => {} // read-only
                        0x02 => {
                            // The RESET flag is cleared by writing 0, never set.
                            let keep = s.regs[0x02] & RESET_BIT & v;
                            s.regs[0x02] = (v & !RESET_BIT) | keep;
                        }
                        0x03 => {
                            // Bits 15–14 and 7–5 are reserved (read 0).
                            let (old, new) = (s.regs[0x03], v & 0x3F1F);
                            s.regs[0x03] = new;
                            let on = new & 0x3F00 != 0;
                            let was_on = old & 0x3F00 != 0;
                            if on && (!was_on || old & 0x1F != new & 0x1F) {
                                self.restart(&mut s, now);
                            }
                        }
                        0x04 | 0x05 => {
                            // The bit above each 3-bit gain field is reserved.
                            let mask = if a == 0x04 { 0x7777 } else { 0x0077 };
                            let changed = s.regs[a] != v & mask;
                            s.regs[a] = v & mask;
                            if changed && s.regs[0x03] & 0x3F00 != 0 {
                                self.restart(&mut s, now);
                            }
                        }
                        a if a < 64 => s.regs[a] = v,
                        _ => {}
                    }
                }
                s.pending = Pending::Word(0x4000 | (c & 0x1FFF));
            }
            _ => {}
        }
        status_refresh(&mut s);
        out
    }
}

fn defaults(regs: &mut [u16; 64]) {
    *regs = [0; 64];
    regs[0x00] = 0x2601;
    regs[0x02] = MODE_DEFAULT;
    regs[0x03] = 0x3F0E;
    regs[0x06] = 0x0600;
}

/// The OSR a CLOCK value selects.
fn osr_of(clock: u16) -> u64 {
    let (n, m) = FILTER[usize::from((clock >> 2) & 0x7)];
    n * m
}

/// Whether conversion `k`'s filter window lies wholly after the last restart.
fn settled(s: &State, k: u64) -> bool {
    if !s.settling || k < s.first {
        return true;
    }
    let (n, m) = FILTER[usize::from((s.regs[0x03] >> 2) & 0x7)];
    let span = 3 * (n - 1) + 1 + (m - 1) * n;
    s.phase + (k - s.first) * n * m >= span
}

fn power_on_reset(s: &mut State, now: u64) {
    defaults(&mut s.regs);
    s.fifo.clear();
    s.last = None;
    s.t0 = now;
    s.phase = 1024;
    s.settling = false;
    s.next = 1;
    s.first = 1;
    s.crc_err = false;
    s.pending = Pending::Status;
    status_refresh(s);
}

/// STATUS from the state: CRC_ERR, RESET, CRC_TYPE and WLENGTH, DRDY.
fn status_refresh(s: &mut State) {
    let mode = s.regs[0x02];
    let mut st = mode & (RESET_BIT | CRC_TYPE | WLENGTH);
    if s.crc_err {
        st |= CRC_ERR;
    }
    if !s.fifo.is_empty() {
        st |= 0x003F;
    }
    s.regs[0x01] = st;
}

impl ErrorType for SimAdc {
    type Error = core::convert::Infallible;
}

impl SpiDevice for SimAdc {
    fn transaction(&mut self, operations: &mut [Operation<'_, u8>]) -> Result<(), Self::Error> {
        // One transaction is one frame (CS low … CS high).
        let mut mosi = Vec::new();
        for op in operations.iter() {
            match op {
                Operation::Write(w) => mosi.extend_from_slice(w),
                Operation::Transfer(_, w) => mosi.extend_from_slice(w),
                Operation::TransferInPlace(b) => mosi.extend_from_slice(b),
                Operation::Read(r) => mosi.resize(mosi.len() + r.len(), 0),
                Operation::DelayNs(_) => {}
            }
        }
        let miso = self.frame(&mosi);
        let mut at = 0;
        for op in operations.iter_mut() {
            match op {
                Operation::Write(w) => at += w.len(),
                Operation::Transfer(r, w) => {
                    let n = w.len().max(r.len());
                    for (k, b) in r.iter_mut().enumerate() {
                        *b = miso.get(at + k).copied().unwrap_or(0);
                    }
                    at += n;
                }
                Operation::TransferInPlace(b) => {
                    for (k, x) in b.iter_mut().enumerate() {
                        *x = miso.get(at + k).copied().unwrap_or(0);
                    }
                    at += b.len();
                }
                Operation::Read(r) => {
                    for (k, x) in r.iter_mut().enumerate() {
                        *x = miso.get(at + k).copied().unwrap_or(0);
                    }
                    at += r.len();
                }
                Operation::DelayNs(ns) => self.clock.advance_ns(u64::from(*ns)),
            }
        }
        Ok(())
    }
}
