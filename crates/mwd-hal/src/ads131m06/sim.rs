//! A simulated ADS131M06, written from the datasheet (TI SBAS949A) and not from the
//! driver, so that the driver can be tested against the device's behaviour rather
//! than its own assumptions; `no_std` and allocation-free so the firmware's QEMU
//! build can run the same driver against it behind `embedded_hal::spi::SpiDevice`.
//!
//! What it models (section numbers of SBAS949A):
//! - **Registers** (§8.6, Table 8-12) with their reset values: ID 26xxh, STATUS
//!   0500h, MODE 0510h, CLOCK 3F0Eh (six channels on, OSR 1024, high-resolution:
//!   4 kSPS at the nominal 8.192 MHz CLKIN), GAIN1/GAIN2 0000h, CFG 0600h,
//!   THRSHLD 0000h, CHn_CFG/OCAL 0000h, CHn_GCAL_MSB 8000h, and REGMAP_CRC (3Eh);
//!   reserved bits read 0, read-only registers ignore writes.
//! - **Frames** (§8.5.1.7): words of MODE.WLENGTH (16, 24 or 32 bits; 32-bit words
//!   zero-padded or sign-extended), the response to the previous frame's command,
//!   six channel words and the output CRC over everything before it (§8.3.12:
//!   CCITT 0x1021 or ANSI 0x8005 by MODE.CRC_TYPE, seed FFFFh). The output is
//!   latched when CS falls: a conversion that completes while the frame is
//!   clocked (a finite SCLK, [`Ads131m06Sim::set_sclk_hz`]) goes to the buffer and
//!   comes in a later frame.
//! - **Commands** (§8.5.1.10, Table 8-11) and their responses in the next frame:
//!   NULL → STATUS, RESET → FF26h, STANDBY → 0022h, WAKEUP → 0033h, LOCK → 0555h,
//!   UNLOCK → 0655h, RREG of one register → its value, of n → E000h | address |
//!   n − 1 followed by the values, WREG → 4000h | address | (written − 1). While
//!   locked only NULL, RREG and UNLOCK are taken (others answer as NULL).
//! - **Input CRC** (§8.3.12, MODE.RX_CRC_EN): the CRC word right after the command
//!   and data words; on a mismatch the command is not executed, except WREG which
//!   writes anyway, STATUS.CRC_ERR is set (cleared when STATUS is output) and the
//!   next frame answers as NULL.
//! - **Register-map CRC** (§8.3.13, MODE.REGCRC_EN): REGMAP_CRC holds the CRC of
//!   the configuration registers (MODE 02h through CH5_GCAL_LSB 26h, the register
//!   range this model takes for the datasheet's "configuration registers");
//!   STATUS.REG_MAP is set when it differs from its value when STATUS was last
//!   output (a register changed, by a write or by an upset:
//!   [`Ads131m06Sim::upset_register`]).
//! - **STATUS** (Table 8-14): LOCK, F_RESYNC (a SYNC pulse restarted running
//!   conversions), REG_MAP, CRC_ERR, CRC_TYPE, RESET (mirrors MODE.RESET: set by
//!   every reset, cleared by writing MODE.RESET = 0), WLENGTH, DRDY5…DRDY0 (the
//!   enabled channels, when the buffer holds a conversion not yet read).
//! - **Conversions** every 2·OSR / f_CLKIN (§8.3.5, §8.3.7.1.2) into a two-deep
//!   buffer (§8.5.1.9.1): a frame that clocks the channel words out takes the
//!   oldest; when the host does not read, the buffer keeps the two oldest and the
//!   later conversions are lost ([`Ads131m06Sim::overflowed`]); DRDY falls once
//!   per conversion whether or not the data are read
//!   ([`Ads131m06Sim::drdy_edges`]).
//! - **Analog inputs** per channel, volts, converted by the transfer function
//!   code = V·gain / V_REF · 2^23 (§8.5.1.5, V_REF = 1.2 V internal), saturating at
//!   the full-scale codes 7FFFFFh and 800000h.
//! - **Filter settling** (§8.3.7.1.2): enabling channels, changing OSR, power mode
//!   or a gain, WAKEUP or a SYNC pulse restarts the filter; a conversion whose
//!   sinc3 (+ sinc1) window reaches back before the restart carries only the part
//!   of the window after it (the filter starts from zero). After a reset the
//!   fast-settling filter (§8.3.7.1.1) gives settled data from the first
//!   conversion.
//! - **SYNC/RESET pin** (§8.4.1.2, §6.6): low for 1–2047 CLKIN periods
//!   (tw(SYL)) resynchronizes, at least 2048 (tw(RSL)) resets the device.
//! - **Resets** (§8.4.1): RESET command, the pin, power-on and a brown-out
//!   ([`Ads131m06Sim::brown_out`]) restore every default; for tREGACQ (5 µs)
//!   afterwards the interface is not ready (frames read all ones, commands are
//!   ignored); the first frame after answers FF26h.
//!
//! What it does not model: noise, offset and gain calibration (OCAL/GCAL are
//! stored but do not change the codes), phase calibration, the DC-block filter,
//! global chop, current-detect mode, the SPI timeout, daisy chains and the DRDY
//! pin's pulse format. Faults that the tests inject: an output or input bit flip,
//! bus failures, an interface that answers garbage until a pin reset, a register
//! upset and a brown-out.

use core::cell::RefCell;
use embedded_hal::delay::DelayNs;
use embedded_hal::digital::{ErrorType as PinErrorType, OutputPin};
use embedded_hal::spi::{self, ErrorType, Operation, SpiDevice};

/// The datasheet's nominal master clock (§6.3), Hz.
pub const CLKIN_HZ: u32 = 8_192_000;
/// The internal reference (§8.3.4), volts.
pub const V_REF: f64 = 1.2;
/// tREGACQ (§6.6): from a reset to the interface being ready, ns.
pub const T_REGACQ_NS: u64 = 5_000;
/// tw(RSL) (§6.6): the SYNC/RESET low time that resets the device, CLKIN periods.
pub const T_RSL_CLKIN: u64 = 2048;
/// Conversions the device holds (§8.5.1.9.1).
pub const DEPTH: usize = 2;
/// The highest full-scale code.
pub const CODE_MAX: i32 = 0x7F_FFFF;
/// The lowest full-scale code.
pub const CODE_MIN: i32 = -0x80_0000;

const ID: u16 = 0x2620;
const STATUS: usize = 0x01;
const MODE: usize = 0x02;
const CLOCK: usize = 0x03;
const GAIN1: usize = 0x04;
const GAIN2: usize = 0x05;
const REGMAP_CRC: usize = 0x3E;
/// The registers the map CRC covers (MODE through CH5_GCAL_LSB).
const REGMAP_FIRST: usize = 0x02;
const REGMAP_LAST: usize = 0x26;

const MODE_REGCRC_EN: u16 = 1 << 13;
const MODE_RX_CRC_EN: u16 = 1 << 12;
const MODE_CRC_TYPE: u16 = 1 << 11;
const MODE_RESET: u16 = 1 << 10;

/// Longest frame the model handles, bytes (ten 32-bit words).
const FRAME_MAX: usize = 40;

/// The writable bits of each register (0: read-only or reserved).
fn writable_mask(addr: usize) -> u16 {
    match addr {
        MODE => 0x3F1F,
        CLOCK => 0x3F1F,
        GAIN1 => 0x7777,
        GAIN2 => 0x0077,
        0x06 => 0x1FFF, // CFG
        0x07 => 0xFFFF, // THRSHLD_MSB
        0x08 => 0xFF0F, // THRSHLD_LSB
        a if (0x09..=0x26).contains(&a) => match (a - 0x09) % 5 {
            0 => 0xFFC3, // CHn_CFG: PHASE, MUX
            2 | 4 => 0xFF00,
            _ => 0xFFFF,
        },
        _ => 0,
    }
}

fn reset_registers(regs: &mut [u16; 64]) {
    *regs = [0; 64];
    regs[0] = ID;
    regs[STATUS] = 0x0500;
    regs[MODE] = 0x0510;
    regs[CLOCK] = 0x3F0E;
    regs[0x06] = 0x0600;
    // CHn_GCAL_MSB: a gain of 1.
    for r in regs.iter_mut().skip(0x0C).step_by(5).take(6) {
        *r = 0x8000;
    }
}

/// CRC-16, seed FFFFh, MSB first (§8.3.12), written bitwise from the definition.
fn crc16(bytes: &[u8], poly: u16) -> u16 {
    let mut crc = 0xFFFFu16;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ poly
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// The fraction of a sinc3 window of decimation `n` (span 3n − 2) that the most
/// recent `m` modulator samples carry: the count of (a, b, c) in [0, n)³ with
/// a + b + c < m, over n³ (inclusion–exclusion on the triples with sum < x,
/// x(x+1)(x+2)/6).
///
/// A window wholly after the restart (m ≥ 3n − 2) carries all of it: exactly 1,
/// not the sum, whose terms (m³/6) pass 2^53 after some 600 conversions at OSR
/// 4096 and cancel to less than 1 by a few parts in 10^7.
fn sinc3_fraction(m: i64, n: i64) -> f64 {
    if m >= 3 * n - 2 {
        return 1.0;
    }
    let t = |x: i64| -> f64 {
        if x <= 0 {
            0.0
        } else {
            let x = x as f64;
            x * (x + 1.0) * (x + 2.0) / 6.0
        }
    };
    let c = t(m) - 3.0 * t(m - n) + 3.0 * t(m - 2 * n) - t(m - 3 * n);
    let n = n as f64;
    (c / (n * n * n)).clamp(0.0, 1.0)
}

/// The (sinc3 decimation, sinc1 length) of OSR[2:0] (§8.3.7.1.2).
fn filter_stages(osr_code: u16) -> (i64, i64) {
    match osr_code {
        0 => (128, 1),
        1 => (256, 1),
        2 => (512, 1),
        3 => (1024, 1),
        4 => (1024, 2),
        5 => (1024, 4),
        6 => (1024, 8),
        _ => (1016, 16),
    }
}

/// What the next frame's response word carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pending {
    Status,
    Word(u16),
    /// A multi-register read: the first address and the count.
    Registers(usize, usize),
}

/// The simulated device. Drive it with [`Ads131m06Sim::advance_ns`] and
/// [`Ads131m06Sim::set_inputs`]; talk to it through [`SimSpi`], [`SimSyncReset`]
/// and [`SimDelay`], which share it through a `RefCell`.
#[derive(Debug, Clone)]
pub struct Ads131m06Sim {
    clkin_hz: u32,
    sclk_hz: u32,
    now_ns: u64,
    regs: [u16; 64],
    inputs: [f64; 6],
    fifo: [[i32; 6]; DEPTH],
    fifo_len: usize,
    /// The channel words a frame carries when nothing new is buffered.
    last: [i32; 6],
    /// Time of the last filter restart, ns.
    restart_ns: u64,
    /// Modulator clocks from the restart to the first conversion.
    phase_clocks: u64,
    /// Conversions made since the restart.
    since_restart: u64,
    /// Whether the conversions since the restart are settled from the first
    /// (after a reset: the fast-settling filter).
    fast_settled: bool,
    standby: bool,
    locked: bool,
    crc_err: bool,
    f_resync: bool,
    reg_map: bool,
    /// REGMAP_CRC when STATUS was last output.
    regmap_seen: u16,
    pending: Pending,
    busy_until_ns: u64,
    pin_low_since: Option<u64>,
    next_phase: Option<u64>,
    // Injected faults.
    corrupt_output: bool,
    corrupt_input: bool,
    interface_fault: bool,
    bus_failures: u32,
    /// Registers that ignore writes (bit per address).
    stuck: u64,
    // Counters.
    drdy_edges: u64,
    overflowed: u64,
    conversions_read: u64,
    frames: u64,
}

impl Default for Ads131m06Sim {
    fn default() -> Self {
        Self::new(CLKIN_HZ)
    }
}

impl Ads131m06Sim {
    /// A device just powered up on a master clock of `clkin_hz`, with a 10 MHz SCLK
    /// and inputs at 0 V.
    pub fn new(clkin_hz: u32) -> Self {
        let mut s = Self {
            clkin_hz: clkin_hz.max(1),
            sclk_hz: 10_000_000,
            now_ns: 0,
            regs: [0; 64],
            inputs: [0.0; 6],
            fifo: [[0; 6]; DEPTH],
            fifo_len: 0,
            last: [0; 6],
            restart_ns: 0,
            phase_clocks: 0,
            since_restart: 0,
            fast_settled: true,
            standby: false,
            locked: false,
            crc_err: false,
            f_resync: false,
            reg_map: false,
            regmap_seen: 0,
            pending: Pending::Word(0xFF26),
            busy_until_ns: 0,
            pin_low_since: None,
            next_phase: None,
            corrupt_output: false,
            corrupt_input: false,
            interface_fault: false,
            bus_failures: 0,
            stuck: 0,
            drdy_edges: 0,
            overflowed: 0,
            conversions_read: 0,
            frames: 0,
        };
        s.power_on_reset();
        s
    }

    /// Sets the SPI clock, Hz (a frame of 24 bytes at 10 MHz takes 19.2 µs).
    pub fn set_sclk_hz(&mut self, hz: u32) {
        self.sclk_hz = hz.max(1);
    }

    /// The differential input of each channel, volts.
    pub fn set_inputs(&mut self, volts: [f64; 6]) {
        self.inputs = volts;
    }

    /// The simulated time, ns.
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// Lets `ns` pass: conversions complete on schedule.
    pub fn advance_ns(&mut self, ns: u64) {
        let target = self.now_ns.saturating_add(ns);
        self.run_until(target);
        self.now_ns = target;
    }

    /// A register's value as the device holds it (test access, no SPI).
    pub fn register(&self, addr: u8) -> u16 {
        let a = usize::from(addr & 0x3F);
        match a {
            STATUS => self.status(),
            REGMAP_CRC => self.regmap_crc(),
            _ => self.regs.get(a).copied().unwrap_or(0),
        }
    }

    /// The conversion period CLOCK sets, ns (2·OSR / f_CLKIN).
    pub fn period_ns(&self) -> f64 {
        let (n, m) = filter_stages(self.osr_code());
        let osr = if m == 1 { n } else { n * m };
        2.0 * osr as f64 * 1e9 / f64::from(self.clkin_hz)
    }

    /// DRDY falling edges so far: one per conversion, read or not.
    pub fn drdy_edges(&self) -> u64 {
        self.drdy_edges
    }

    /// Conversions lost because the two-deep buffer was full.
    pub fn overflowed(&self) -> u64 {
        self.overflowed
    }

    /// Conversions the host has clocked out of the buffer.
    pub fn conversions_read(&self) -> u64 {
        self.conversions_read
    }

    /// Frames the host has clocked.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Whether the DRDY pin is low (a conversion is waiting).
    pub fn drdy_low(&self) -> bool {
        self.fifo_len > 0
    }

    /// The next filter restart puts the first conversion `clocks` modulator clocks
    /// after it (default: a full period): the datasheet does not give the phase.
    pub fn set_restart_phase(&mut self, clocks: u64) {
        self.next_phase = Some(clocks);
    }

    /// Flips a bit of the next output frame after its CRC is computed.
    pub fn corrupt_next_output(&mut self) {
        self.corrupt_output = true;
    }

    /// Flips a bit of the next input frame's command as it arrives.
    pub fn corrupt_next_input(&mut self) {
        self.corrupt_input = true;
    }

    /// The next `n` transfers fail on the bus (the `SpiDevice` returns an error).
    pub fn fail_transfers(&mut self, n: u32) {
        self.bus_failures = n;
    }

    /// The serial interface answers garbage and ignores commands until a reset
    /// by the SYNC/RESET pin or power (a latched-up interface).
    pub fn fault_interface(&mut self) {
        self.interface_fault = true;
    }

    /// A single-event upset: `addr` takes `value` without a write.
    pub fn upset_register(&mut self, addr: u8, value: u16) {
        let a = usize::from(addr & 0x3F);
        if (REGMAP_FIRST..=REGMAP_LAST).contains(&a) {
            if let Some(r) = self.regs.get_mut(a) {
                *r = value;
            }
        }
    }

    /// A damaged register: from now on `addr` ignores writes (it keeps its reset
    /// value through resets).
    pub fn stick_register(&mut self, addr: u8) {
        self.stuck |= 1 << (addr & 0x3F);
    }

    /// A brown-out: the device resets as at power-up, mid-stream.
    pub fn brown_out(&mut self) {
        self.power_on_reset();
    }

    /// Drives the SYNC/RESET pin (active low).
    pub fn set_sync_reset(&mut self, high: bool) {
        match (high, self.pin_low_since) {
            (false, None) => self.pin_low_since = Some(self.now_ns),
            (true, Some(t)) => {
                self.pin_low_since = None;
                let low_ns = self.now_ns.saturating_sub(t);
                let clocks = low_ns.saturating_mul(u64::from(self.clkin_hz)) / 1_000_000_000;
                if clocks >= T_RSL_CLKIN {
                    self.power_on_reset();
                } else if clocks >= 1 {
                    // Resynchronization: running conversions restart together.
                    if self.converting() {
                        self.f_resync = true;
                    }
                    self.restart_filter();
                }
            }
            _ => {}
        }
    }

    fn power_on_reset(&mut self) {
        reset_registers(&mut self.regs);
        self.fifo_len = 0;
        self.last = [0; 6];
        self.standby = false;
        self.locked = false;
        self.crc_err = false;
        self.f_resync = false;
        self.reg_map = false;
        self.interface_fault = false;
        self.pending = Pending::Word(0xFF26);
        self.busy_until_ns = self.now_ns + T_REGACQ_NS;
        self.regmap_seen = self.regmap_crc();
        self.restart_filter();
        self.fast_settled = true;
    }

    fn osr_code(&self) -> u16 {
        (self.regs[CLOCK] >> 2) & 0x7
    }

    fn enabled(&self) -> u16 {
        (self.regs[CLOCK] >> 8) & 0x3F
    }

    fn converting(&self) -> bool {
        self.enabled() != 0 && !self.standby
    }

    fn osr(&self) -> u64 {
        let (n, m) = filter_stages(self.osr_code());
        (n * m) as u64
    }

    fn restart_filter(&mut self) {
        self.restart_ns = self.now_ns;
        self.phase_clocks = self.next_phase.take().unwrap_or_else(|| self.osr());
        self.since_restart = 0;
        self.fast_settled = false;
    }

    /// Time of conversion `k` (0-based) since the restart, ns.
    fn conversion_time(&self, k: u64) -> u64 {
        let clocks = self.phase_clocks + k * self.osr();
        // Modulator clock = CLKIN / 2.
        let ns = u128::from(clocks) * 2 * 1_000_000_000 / u128::from(self.clkin_hz);
        self.restart_ns + u64::try_from(ns).unwrap_or(u64::MAX)
    }

    fn run_until(&mut self, t: u64) {
        while self.converting() {
            let tk = self.conversion_time(self.since_restart);
            if tk > t {
                break;
            }
            let codes = self.convert(self.since_restart);
            self.since_restart += 1;
            self.drdy_edges += 1;
            if let Some(slot) = self.fifo.get_mut(self.fifo_len) {
                *slot = codes;
                self.fifo_len += 1;
            } else {
                self.overflowed += 1;
            }
        }
    }

    /// The codes of conversion `k` since the restart.
    fn convert(&self, k: u64) -> [i32; 6] {
        let (n, m) = filter_stages(self.osr_code());
        let clocks = (self.phase_clocks + k * self.osr()) as i64;
        let weight = if self.fast_settled {
            1.0
        } else {
            // sinc1 over m sinc3 outputs spaced n apart.
            (0..m)
                .map(|i| sinc3_fraction(clocks - i * n, n))
                .sum::<f64>()
                / m as f64
        };
        let mut out = [0i32; 6];
        let enabled = self.enabled();
        for (ch, o) in out.iter_mut().enumerate() {
            if enabled & (1 << ch) == 0 {
                continue;
            }
            let gain_reg = if ch < 4 {
                self.regs[GAIN1] >> (4 * ch)
            } else {
                self.regs[GAIN2] >> (4 * (ch - 4))
            };
            let gain = f64::from(1u16 << (gain_reg & 0x7));
            let v = self.inputs.get(ch).copied().unwrap_or(0.0);
            let code = v * gain / V_REF * 8_388_608.0 * weight;
            let code = if code.is_nan() { 0.0 } else { code };
            // Round half away from zero (`as` truncates), then saturate.
            let rounded = if code >= 0.0 { code + 0.5 } else { code - 0.5 };
            *o = rounded.clamp(f64::from(CODE_MIN), f64::from(CODE_MAX)) as i32;
        }
        out
    }

    fn word_bytes(&self) -> usize {
        match (self.regs[MODE] >> 8) & 0x3 {
            0 => 2,
            1 => 3,
            _ => 4,
        }
    }

    fn crc(&self, bytes: &[u8]) -> u16 {
        let poly = if self.regs[MODE] & MODE_CRC_TYPE != 0 {
            0x8005
        } else {
            0x1021
        };
        crc16(bytes, poly)
    }

    fn regmap_crc(&self) -> u16 {
        let mut bytes = [0u8; 2 * (REGMAP_LAST - REGMAP_FIRST + 1)];
        for (pair, r) in bytes
            .chunks_exact_mut(2)
            .zip(&self.regs[REGMAP_FIRST..=REGMAP_LAST])
        {
            pair.copy_from_slice(&r.to_be_bytes());
        }
        self.crc(&bytes)
    }

    fn status(&self) -> u16 {
        let mode = self.regs[MODE];
        let mut s = mode & (MODE_CRC_TYPE | MODE_RESET | 0x0300);
        if self.locked {
            s |= 1 << 15;
        }
        if self.f_resync {
            s |= 1 << 14;
        }
        if self.reg_map || (mode & MODE_REGCRC_EN != 0 && self.regmap_crc() != self.regmap_seen) {
            s |= 1 << 13;
        }
        if self.crc_err {
            s |= 1 << 12;
        }
        if self.fifo_len > 0 {
            s |= self.enabled();
        }
        s
    }

    /// Puts a 16-bit value (`left`: MSB-aligned) or a 24-bit code in a word.
    fn put_word(&self, out: &mut [u8], index: usize, value: u32, is_data: bool) -> usize {
        let wb = self.word_bytes();
        let at = index * wb;
        let mut w = [0u8; 4];
        let wl = (self.regs[MODE] >> 8) & 0x3;
        if is_data {
            let [_, a, b, c] = value.to_be_bytes();
            match wl {
                0 => w[..2].copy_from_slice(&[a, b]),
                1 | 2 => w[..3].copy_from_slice(&[a, b, c]),
                _ => {
                    let ext = if a & 0x80 != 0 { 0xFF } else { 0 };
                    w = [ext, a, b, c];
                }
            }
        } else {
            let [_, _, a, b] = value.to_be_bytes();
            w[..2].copy_from_slice(&[a, b]);
        }
        if let (Some(dst), Some(src)) = (out.get_mut(at..at + wb), w.get(..wb)) {
            dst.copy_from_slice(src);
        }
        at + wb
    }

    /// Latches the output frame when CS falls; returns its length and whether
    /// it carries a new conversion.
    fn latch_output(&mut self, out: &mut [u8; FRAME_MAX]) -> (usize, bool) {
        *out = [0; FRAME_MAX];
        if self.now_ns < self.busy_until_ns || self.interface_fault {
            *out = [0xFF; FRAME_MAX];
            return (FRAME_MAX, false);
        }
        let response = match self.pending {
            Pending::Status => {
                let s = self.status();
                self.crc_err = false;
                self.f_resync = false;
                self.reg_map = false;
                self.regmap_seen = self.regmap_crc();
                s
            }
            Pending::Word(w) => w,
            Pending::Registers(addr, n) => 0xE000 | ((addr as u16) << 7) | (n as u16 - 1),
        };
        let mut end = self.put_word(out, 0, u32::from(response), false);
        let mut new_data = false;
        if let Pending::Registers(addr, n) = self.pending {
            for i in 0..n.min(6) {
                let v = self.register((addr + i) as u8);
                end = self.put_word(out, 1 + i, u32::from(v), false);
            }
        } else {
            let data = if self.fifo_len > 0 {
                new_data = true;
                self.fifo[0]
            } else {
                self.last
            };
            for (i, code) in data.iter().enumerate() {
                end = self.put_word(out, 1 + i, *code as u32, true);
            }
        }
        let crc = self.crc(out.get(..end).unwrap_or(&[]));
        let crc_index = end / self.word_bytes();
        end = self.put_word(out, crc_index, u32::from(crc), false);
        if self.corrupt_output {
            self.corrupt_output = false;
            if let Some(b) = out.get_mut(4) {
                *b ^= 0x10;
            }
        }
        (end, new_data)
    }

    /// One CS-low frame: `mosi` in, `miso` out, time passing at SCLK.
    fn frame(&mut self, mosi: &[u8], miso: &mut [u8]) {
        self.frames += 1;
        let mut out = [0u8; FRAME_MAX];
        // Whether the interface was ready when CS fell.
        let busy = self.now_ns < self.busy_until_ns || self.interface_fault;
        let (len, new_data) = self.latch_output(&mut out);
        for (i, m) in miso.iter_mut().enumerate() {
            *m = out.get(i).copied().unwrap_or(0);
        }
        let bits = (mosi.len().max(miso.len()) as u64) * 8;
        let dur = bits * 1_000_000_000 / u64::from(self.sclk_hz);
        self.advance_ns(dur);
        // The channel words were clocked out: the oldest conversion leaves.
        if new_data && miso.len() >= len {
            if let Some(first) = self.fifo.first().copied() {
                self.last = first;
            }
            self.fifo.rotate_left(1);
            self.fifo_len -= 1;
            self.conversions_read += 1;
        }
        if busy {
            return;
        }
        self.execute(mosi);
    }

    fn read_word(&self, mosi: &[u8], index: usize) -> Option<u16> {
        let wb = self.word_bytes();
        let at = index * wb;
        match mosi.get(at..at + 2) {
            Some(&[a, b]) => Some(u16::from_be_bytes([a, b])),
            _ => None,
        }
    }

    fn execute(&mut self, mosi: &[u8]) {
        let mut buf = [0u8; FRAME_MAX];
        let n = mosi.len().min(FRAME_MAX);
        if let (Some(dst), Some(src)) = (buf.get_mut(..n), mosi.get(..n)) {
            dst.copy_from_slice(src);
        }
        if self.corrupt_input {
            self.corrupt_input = false;
            buf[1] ^= 0x01;
        }
        let mosi = buf.get(..n).unwrap_or(&[]);
        let Some(cmd) = self.read_word(mosi, 0) else {
            self.pending = Pending::Status;
            return;
        };
        let is_wreg = cmd & 0xE000 == 0x6000;
        let data_words = if is_wreg {
            usize::from(cmd & 0x7F) + 1
        } else {
            0
        };
        let crc_ok = if self.regs[MODE] & MODE_RX_CRC_EN != 0 {
            let wb = self.word_bytes();
            let covered = (1 + data_words) * wb;
            match (mosi.get(..covered), self.read_word(mosi, 1 + data_words)) {
                (Some(body), Some(sent)) => self.crc(body) == sent,
                _ => false,
            }
        } else {
            true
        };
        if !crc_ok {
            self.crc_err = true;
        }
        if !crc_ok && !is_wreg {
            self.pending = Pending::Status;
            return;
        }
        let addr = usize::from((cmd >> 7) & 0x3F);
        let count = usize::from(cmd & 0x7F) + 1;
        self.pending = match cmd {
            0x0000 => Pending::Status,
            0x0655 => {
                self.locked = false;
                Pending::Word(0x0655)
            }
            c if c & 0xE000 == 0xA000 => {
                if count == 1 {
                    Pending::Word(self.register(addr as u8))
                } else {
                    Pending::Registers(addr, count)
                }
            }
            _ if self.locked => Pending::Status,
            0x0011 => {
                self.power_on_reset();
                return;
            }
            0x0022 => {
                self.standby = true;
                Pending::Word(0x0022)
            }
            0x0033 => {
                if self.standby {
                    self.standby = false;
                    self.restart_filter();
                }
                Pending::Word(0x0033)
            }
            0x0555 => {
                self.locked = true;
                Pending::Word(0x0555)
            }
            _ if is_wreg => {
                let mut written = 0u16;
                for i in 0..count {
                    if let Some(v) = self.read_word(mosi, 1 + i) {
                        if self.write(addr + i, v) {
                            written += 1;
                        }
                    }
                }
                Pending::Word(0x4000 | ((addr as u16) << 7) | written.saturating_sub(1))
            }
            _ => Pending::Status,
        };
    }

    /// A register write as the device takes it; false for a read-only address.
    fn write(&mut self, addr: usize, value: u16) -> bool {
        let mask = writable_mask(addr);
        if mask == 0 || (self.stuck >> (addr & 0x3F)) & 1 != 0 {
            return false;
        }
        let Some(r) = self.regs.get_mut(addr) else {
            return false;
        };
        let old = *r;
        let new = value & mask;
        *r = new;
        let restarts = match addr {
            CLOCK => {
                let newly_on = (new >> 8) & !(old >> 8) & 0x3F != 0;
                let rate = (old ^ new) & 0x1F != 0;
                newly_on || (rate && new & 0x3F00 != 0)
            }
            GAIN1 | GAIN2 => old != new,
            _ => false,
        };
        if restarts {
            self.run_until(self.now_ns);
            self.restart_filter();
        }
        true
    }
}

/// The bus fault [`SimSpi`] reports when a transfer is made to fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimBusError;

impl spi::Error for SimBusError {
    fn kind(&self) -> spi::ErrorKind {
        spi::ErrorKind::Other
    }
}

/// The device's SPI port (mode 1, CS low for each transaction).
#[derive(Debug, Clone, Copy)]
pub struct SimSpi<'a>(pub &'a RefCell<Ads131m06Sim>);

impl ErrorType for SimSpi<'_> {
    type Error = SimBusError;
}

impl SpiDevice for SimSpi<'_> {
    fn transaction(&mut self, operations: &mut [Operation<'_, u8>]) -> Result<(), SimBusError> {
        let mut dev = self.0.try_borrow_mut().map_err(|_| SimBusError)?;
        if dev.bus_failures > 0 {
            dev.bus_failures -= 1;
            return Err(SimBusError);
        }
        // Gather the frame's bytes (a frame longer than the model's is cut).
        let mut mosi = [0u8; FRAME_MAX];
        let mut miso = [0u8; FRAME_MAX];
        let mut n = 0usize;
        for op in operations.iter() {
            let bytes: &[u8] = match op {
                Operation::Write(w) => w,
                Operation::Transfer(_, w) => w,
                Operation::TransferInPlace(b) => b,
                Operation::Read(r) => {
                    n = (n + r.len()).min(FRAME_MAX);
                    continue;
                }
                // Delays inside a frame are let pass after it (below).
                Operation::DelayNs(_) => continue,
            };
            for &b in bytes {
                if let Some(slot) = mosi.get_mut(n) {
                    *slot = b;
                    n += 1;
                }
            }
        }
        let n = n.min(FRAME_MAX);
        let (mosi, miso_n) = (
            mosi.get(..n).unwrap_or(&[]),
            miso.get_mut(..n).unwrap_or(&mut []),
        );
        dev.frame(mosi, miso_n);
        let mut k = 0usize;
        for op in operations.iter_mut() {
            match op {
                Operation::Read(r) | Operation::Transfer(r, _) | Operation::TransferInPlace(r) => {
                    for b in r.iter_mut() {
                        *b = miso.get(k).copied().unwrap_or(0);
                        k += 1;
                    }
                }
                Operation::Write(w) => k += w.len(),
                Operation::DelayNs(d) => dev.advance_ns(u64::from(*d)),
            }
        }
        Ok(())
    }
}

/// The SYNC/RESET pin as an `OutputPin`.
#[derive(Debug, Clone, Copy)]
pub struct SimSyncReset<'a>(pub &'a RefCell<Ads131m06Sim>);

impl PinErrorType for SimSyncReset<'_> {
    type Error = core::convert::Infallible;
}

impl OutputPin for SimSyncReset<'_> {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        if let Ok(mut d) = self.0.try_borrow_mut() {
            d.set_sync_reset(false);
        }
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Self::Error> {
        if let Ok(mut d) = self.0.try_borrow_mut() {
            d.set_sync_reset(true);
        }
        Ok(())
    }
}

/// A delay that lets the device's time pass.
#[derive(Debug, Clone, Copy)]
pub struct SimDelay<'a>(pub &'a RefCell<Ads131m06Sim>);

impl DelayNs for SimDelay<'_> {
    fn delay_ns(&mut self, ns: u32) {
        if let Ok(mut d) = self.0.try_borrow_mut() {
            d.advance_ns(u64::from(ns));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinc3_fraction_is_the_cumulative_window() {
        // Whole window and nothing.
        assert_eq!(sinc3_fraction(3 * 128 - 2, 128), 1.0);
        assert_eq!(sinc3_fraction(0, 128), 0.0);
        // n = 2: weights 1,3,3,1 over 8; the first two samples carry 4/8.
        assert_eq!(sinc3_fraction(2, 2), 0.5);
        assert_eq!(sinc3_fraction(1, 2), 0.125);
        // Long after a restart (here 10^6 conversions at OSR 4096).
        assert_eq!(sinc3_fraction(4_096_000_000, 1024), 1.0);
    }

    #[test]
    fn crc_check_value() {
        // CRC-16/IBM-3740 and CRC-16/CMS check values of "123456789".
        assert_eq!(crc16(b"123456789", 0x1021), 0x29B1);
        assert_eq!(crc16(b"123456789", 0x8005), 0xAEE7);
    }
}
