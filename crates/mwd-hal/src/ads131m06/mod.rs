//! Driver for the TI ADS131M06: six simultaneously sampling 24-bit delta-sigma ADC
//! channels, a natural front end for a 3 + 3 axis probe (accelerometer on
//! channels 0–2, fluxgate on 3–5), over an embedded-hal 1.0 [`SpiDevice`].
//!
//! SPI frames (datasheet §8.5.1.7, default 24-bit words): the host sends a command
//! word, data words for a register write, and zero words; at the same time the
//! device sends the *response to the previous frame's command*, six channel words
//! (24-bit two's complement, MSB first) and a CRC word. 16-bit commands, responses
//! and CRCs sit in the top 16 bits of their 24-bit word. The output CRC is
//! CRC-16-CCITT (polynomial 0x1021, initial value 0xFFFF) over every byte of the
//! frame before the CRC word. The response to a NULL command is the STATUS register,
//! whose DRDY bits say which channels hold new data.
//!
//! The driver owns the frame format: 24-bit words, CRC-16-CCITT, and the input CRC
//! (MODE.RX_CRC_EN, set by [`Ads131m06::init`]; every input frame carries its CRC
//! right after the command and data words, so a corrupted command is ignored by
//! the device and flagged in STATUS.CRC_ERR). A MODE write that would change the
//! word length, the CRC type or the input CRC is refused
//! ([`Error::FrameFormat`]), not tracked.
//!
//! Faults it watches (datasheet SBAS949A), every one counted in
//! [`DriverCounters`]:
//! - after RESET it waits tREGACQ ([`T_REGACQ_NS`]) before the next frame, and
//!   ignores the CRC of the RESET frame's own output (that output answers whatever
//!   came before, possibly garbage: reset is the way out of an unknown state);
//! - after a reset, on the first read and on [`Ads131m06::resync`] (after a pause)
//!   it drains the device's two-deep conversion buffer (§8.5.1.9.1), which still
//!   holds earlier conversions, so no sample it returns is stale;
//! - every frame's output CRC ([`Error::Crc`]) and STATUS: RESET, or the reset
//!   response where STATUS was due (a brown-out: the configuration is gone) is
//!   [`Error::DeviceReset`]; REG_MAP (MODE.REGCRC_EN is on, §8.3.13: a register
//!   changed without a write, a silent scale error otherwise) is
//!   [`Error::RegisterMap`]; F_RESYNC (a SYNC pulse the driver did not make: the
//!   filter restarted) is [`Error::Resynchronized`] and the settling conversions
//!   are dropped; CRC_ERR (the device dropped a command) is [`Error::InputCrc`];
//! - the interface is locked (LOCK) while streaming, so a garbled frame cannot
//!   rewrite the configuration; the driver unlocks for its own writes.
//!
//! Recovery ([`Ads131m06::recover`], or [`Ads131m06::poll`] which reads and
//! recovers): a reset or register-map change re-initializes ([`Ads131m06::init`]
//! restores MODE, CLOCK, GAIN1/GAIN2 and CFG as last configured and reads every
//! configuration register back); after [`FAILURES_BEFORE_PIN_RESET`] consecutive
//! bus or frame-CRC failures the device is reset through its SYNC/RESET pin
//! ([`Ads131m06::with_sync_reset`], low for twice tw(RSL), §6.6) first, since a
//! software RESET cannot reach a device whose frames do not arrive.
//!
//! Gaps: the device makes one conversion (one DRDY edge) per period whether or not
//! it is read, and keeps two. [`DriverCounters::conversions`] counts those taken
//! from it; the DRDY edges the application counts, less that, are the conversions
//! lost (both counted from the same point while streaming).
//!
//! The data rate ([`Ads131m06::configure`], [`clock`]): CLOCK's OSR and power mode
//! for a rate and master clock (f_DATA = f_CLKIN / (2·OSR), §8.3.5), refused when
//! no OSR gives it exactly; CLOCK and GAIN1/GAIN2 read back; the channels
//! restarted together and the conversions the sinc filter needs to settle
//! (§8.3.7.1.2) dropped.

pub mod sim;

use crate::front_end::{ErrorKind, FrontEnd, FrontEndError, RawSample};
use embedded_hal::delay::DelayNs;
use embedded_hal::digital::OutputPin;
use embedded_hal::spi::SpiDevice;

/// Words per frame: response/command, six channels, CRC.
pub const WORDS: usize = 8;
/// Bytes per word (24-bit word length).
pub const WORD_BYTES: usize = 3;
/// Bytes per frame.
pub const FRAME_BYTES: usize = WORDS * WORD_BYTES;

/// Command opcodes.
pub mod opcode {
    /// No operation; the response is STATUS.
    pub const NULL: u16 = 0x0000;
    /// Software reset.
    pub const RESET: u16 = 0x0011;
    /// Standby.
    pub const STANDBY: u16 = 0x0022;
    /// Wake up.
    pub const WAKEUP: u16 = 0x0033;
    /// Read register(s): `0xA000 | addr << 7 | (n − 1)`.
    pub const RREG: u16 = 0xA000;
    /// Write register(s): `0x6000 | addr << 7 | (n − 1)`.
    pub const WREG: u16 = 0x6000;
    /// Lock the interface: only NULL, RREG and UNLOCK are taken (§8.5.1.10), so
    /// that a garbled frame cannot rewrite the configuration.
    pub const LOCK: u16 = 0x0555;
    /// Unlock the interface.
    pub const UNLOCK: u16 = 0x0655;
}

/// Register addresses.
pub mod reg {
    /// Device id: `0x2600 | revision` on the six-channel part.
    pub const ID: u8 = 0x00;
    /// Status (read-only).
    pub const STATUS: u8 = 0x01;
    /// Mode.
    pub const MODE: u8 = 0x02;
    /// Clock.
    pub const CLOCK: u8 = 0x03;
    /// Gains of channels 0–3.
    pub const GAIN1: u8 = 0x04;
    /// Gains of channels 4–5.
    pub const GAIN2: u8 = 0x05;
    /// Configuration.
    pub const CFG: u8 = 0x06;
    /// The last channel register (CH5_GCAL_LSB): 02h through here is the
    /// configuration the driver restores and reads back.
    pub const LAST_CONFIG: u8 = 0x26;
    /// The register-map CRC (read-only, §8.3.13).
    pub const REGMAP_CRC: u8 = 0x3E;
}

/// The value every configuration register (02h–26h) takes at reset (§8.6,
/// Table 8-12): CHn_GCAL_MSB 8000h (gain calibration 1), CFG 0600h, CLOCK
/// 3F0Eh, MODE 0510h, the others 0.
pub const fn reset_value(addr: u8) -> u16 {
    match addr {
        reg::MODE => 0x0510,
        reg::CLOCK => clock::CLOCK_RESET,
        reg::CFG => CFG_RESET,
        a if a >= 0x09 && a <= reg::LAST_CONFIG && (a - 0x09) % 5 == 3 => 0x8000,
        _ => 0,
    }
}

/// CFG after reset (GC_DLY 0011b, §8.6).
pub const CFG_RESET: u16 = 0x0600;

/// The response to RESET on the six-channel part.
pub const RESET_RESPONSE: u16 = 0xFF26;
/// ID register: channel count field.
pub const ID_CHANNELS_MASK: u16 = 0x0F00;
/// STATUS: DRDY bits of channels 0–5.
pub const STATUS_DRDY_MASK: u16 = 0x003F;
/// STATUS: an input CRC error happened.
pub const STATUS_CRC_ERR: u16 = 0x1000;
/// STATUS: the device was reset.
pub const STATUS_RESET: u16 = 0x0400;
/// STATUS: the interface is locked.
pub const STATUS_LOCK: u16 = 0x8000;
/// STATUS: the conversions were resynchronized (a SYNC pulse off their timing).
pub const STATUS_F_RESYNC: u16 = 0x4000;
/// STATUS: the register-map CRC changed since STATUS was last read.
pub const STATUS_REG_MAP: u16 = 0x2000;
/// MODE: the reset flag (write 0 to clear it).
pub const MODE_RESET: u16 = 0x0400;
/// MODE: register-map CRC enable (does not change the frame format).
pub const MODE_REG_CRC_EN: u16 = 0x2000;
/// MODE: input (host → device) CRC enable.
pub const MODE_RX_CRC_EN: u16 = 0x1000;
/// MODE: CRC type (0 = CCITT, 1 = ANSI).
pub const MODE_CRC_TYPE: u16 = 0x0800;
/// MODE: word length (01 = 24 bits).
pub const MODE_WLENGTH: u16 = 0x0300;
/// The MODE bits that make the frame format, which the driver owns.
pub const MODE_FORMAT_MASK: u16 = MODE_RX_CRC_EN | MODE_CRC_TYPE | MODE_WLENGTH;
/// The frame format the driver speaks: 24-bit words, CCITT CRC, input CRC on.
pub const MODE_FORMAT: u16 = MODE_RX_CRC_EN | 0x0100;
/// MODE as [`Ads131m06::init`] writes it: the datasheet default (0x0510) with the
/// reset flag cleared, the input CRC and the register-map CRC enabled.
pub const MODE_INIT: u16 = MODE_FORMAT | MODE_REG_CRC_EN | 0x0010;
/// Consecutive bus or frame-CRC failures after which [`Ads131m06::recover`] resets
/// the device through its SYNC/RESET pin: a software RESET cannot be trusted to
/// reach a device whose frames do not arrive.
pub const FAILURES_BEFORE_PIN_RESET: u8 = 3;
/// tw(RSL) (§6.6): SYNC/RESET low for at least 2048 CLKIN periods resets.
pub const T_RSL_CLKIN: u32 = 2048;
/// tREGACQ, the time from a RESET frame to the next frame, that the driver waits:
/// 10 µs, twice the datasheet's minimum of 5 µs (SBAS949A, timing requirements).
pub const T_REGACQ_NS: u32 = 10_000;
/// Conversions the device buffers per channel (§8.5.1.9.1).
pub const BUFFER_DEPTH: usize = 2;

/// The rate-setting part of the driver: the CLOCK and GAIN registers, and how many
/// conversions the digital filter needs after a restart (datasheet SBAS949A).
pub mod clock {
    /// CLOCK (03h, Table 8-12): CH5_EN … CH0_EN in bits 13–8 (bits 15–14 reserved).
    pub const CH_EN_ALL: u16 = 0x3F00;
    /// CLOCK: `OSR[2:0]` in bits 4–2 (bits 7–5 reserved: the six-channel part has no
    /// turbo mode).
    pub const OSR_SHIFT: u16 = 2;
    /// CLOCK: `OSR[2:0]` field.
    pub const OSR_MASK: u16 = 0x7 << OSR_SHIFT;
    /// CLOCK: `PWR[1:0]` in bits 1–0.
    pub const PWR_MASK: u16 = 0x0003;
    /// CLOCK after reset: all channels on, OSR 1024, high-resolution (4 kSPS at
    /// 8.192 MHz).
    pub const CLOCK_RESET: u16 = 0x3F0E;
    /// The nominal master clock (§6.3, high-resolution mode), Hz.
    pub const NOMINAL_CLKIN_HZ: u32 = 8_192_000;
    /// The lowest master clock of every power mode (§6.3), Hz.
    pub const MIN_CLKIN_HZ: u32 = 300_000;

    /// The modulator's oversampling ratio (`CLOCK.OSR[2:0]`, §8.3.7.1.2):
    /// f_DATA = f_MOD / OSR with f_MOD = f_CLKIN / 2 (§8.3.5).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Osr {
        /// 000b.
        X128,
        /// 001b.
        X256,
        /// 010b.
        X512,
        /// 011b (after reset).
        X1024,
        /// 100b: sinc3 at 1024, then sinc1 at 2.
        X2048,
        /// 101b: sinc1 at 4.
        X4096,
        /// 110b: sinc1 at 8.
        X8192,
        /// 111b: sinc3 at 1016, then sinc1 at 16.
        X16256,
    }

    impl Osr {
        /// Every OSR, smallest (fastest rate) first.
        pub const ALL: [Osr; 8] = [
            Osr::X128,
            Osr::X256,
            Osr::X512,
            Osr::X1024,
            Osr::X2048,
            Osr::X4096,
            Osr::X8192,
            Osr::X16256,
        ];

        /// The ratio, modulator clocks per conversion.
        pub const fn ratio(self) -> u32 {
            match self {
                Osr::X128 => 128,
                Osr::X256 => 256,
                Osr::X512 => 512,
                Osr::X1024 => 1024,
                Osr::X2048 => 2048,
                Osr::X4096 => 4096,
                Osr::X8192 => 8192,
                Osr::X16256 => 16256,
            }
        }

        /// The `OSR[2:0]` code.
        pub const fn code(self) -> u16 {
            self as u16
        }

        /// The OSR a CLOCK value holds (every code is one).
        pub const fn of_clock(clock: u16) -> Osr {
            match (clock & OSR_MASK) >> OSR_SHIFT {
                0 => Osr::X128,
                1 => Osr::X256,
                2 => Osr::X512,
                3 => Osr::X1024,
                4 => Osr::X2048,
                5 => Osr::X4096,
                6 => Osr::X8192,
                _ => Osr::X16256,
            }
        }

        /// The data rate at master clock `clkin_hz`: f_CLKIN / (2 · OSR), SPS.
        pub fn data_rate_hz(self, clkin_hz: u32) -> f64 {
            f64::from(clkin_hz) / (2.0 * f64::from(self.ratio()))
        }

        /// The (sinc3 OSR, sinc1 OSR) the filter runs (§8.3.7.1.2): up to 1024
        /// a sinc3 alone; above, a sinc3 at 1024 (1016 for 16256) averaged by a
        /// sinc1.
        pub const fn stages(self) -> (u32, u32) {
            match self {
                Osr::X16256 => (1016, 16),
                o if o.ratio() > 1024 => (1024, o.ratio() / 1024),
                o => (o.ratio(), 1),
            }
        }

        /// The filter's impulse-response span in modulator clocks: a sinc3 of
        /// decimation n spans 3(n − 1) + 1, a sinc1 over m of its outputs adds
        /// (m − 1) · n.
        pub const fn span_clocks(self) -> u32 {
            let (n, m) = self.stages();
            3 * (n - 1) + 1 + (m - 1) * n
        }

        /// Conversions to drop after the filter restarts (a channel enabled, a gain
        /// changed, a resynchronization: §8.3.7.1.2 "require time to settle"):
        /// every conversion whose window reaches back before the restart. The
        /// datasheet does not say whether a restart also restarts the decimation
        /// phase, so the first conversion may come any time within one period:
        /// ⌈span / OSR⌉ of them can be unsettled (3 for a sinc3 alone, 2 with the
        /// sinc1).
        pub const fn settling_conversions(self) -> u8 {
            let (span, osr) = (self.span_clocks(), self.ratio());
            span.div_ceil(osr) as u8
        }
    }

    /// The modulator's power mode (`CLOCK.PWR[1:0]`, §8.3.5), which bounds the
    /// master clock (§6.3).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum PowerMode {
        /// 00b: f_CLKIN up to 2.08 MHz (nominal 2.048).
        VeryLowPower,
        /// 01b: up to 4.15 MHz (nominal 4.096).
        LowPower,
        /// 10b (after reset; 11b is the same): up to 8.4 MHz (nominal 8.192).
        HighResolution,
    }

    impl PowerMode {
        /// The `PWR[1:0]` code.
        pub const fn code(self) -> u16 {
            match self {
                PowerMode::VeryLowPower => 0b00,
                PowerMode::LowPower => 0b01,
                PowerMode::HighResolution => 0b10,
            }
        }

        /// The highest master clock the mode is specified for (§6.3), Hz.
        pub const fn max_clkin_hz(self) -> u32 {
            match self {
                PowerMode::VeryLowPower => 2_080_000,
                PowerMode::LowPower => 4_150_000,
                PowerMode::HighResolution => 8_400_000,
            }
        }

        /// The mode's name, as the datasheet writes it.
        pub const fn name(self) -> &'static str {
            match self {
                PowerMode::VeryLowPower => "very-low-power",
                PowerMode::LowPower => "low-power",
                PowerMode::HighResolution => "high-resolution",
            }
        }
    }

    /// A channel's PGA gain (`GAIN1/GAIN2.PGAGAINn[2:0]`, 2^code).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Gain {
        /// 000b (after reset).
        X1,
        /// 001b.
        X2,
        /// 010b.
        X4,
        /// 011b.
        X8,
        /// 100b.
        X16,
        /// 101b.
        X32,
        /// 110b.
        X64,
        /// 111b.
        X128,
    }

    impl Gain {
        /// The `PGAGAINn[2:0]` code.
        pub const fn code(self) -> u16 {
            self as u16
        }

        /// The gain, V/V.
        pub const fn factor(self) -> u16 {
            1 << (self as u16)
        }
    }

    /// GAIN1 (04h: channels 0–3) and GAIN2 (05h: channels 4–5): `PGAGAINn[2:0]` in
    /// bits 4n + 2 … 4n of its register, the bit above each field reserved.
    pub fn gain_registers(gains: &[Gain; 6]) -> (u16, u16) {
        let [g0, g1, g2, g3, g4, g5] = gains.map(Gain::code);
        (g0 | g1 << 4 | g2 << 8 | g3 << 12, g4 | g5 << 4)
    }

    /// Why a data rate cannot be set.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub enum RateError {
        /// The master clock is outside the power mode's range (§6.3).
        ClockOutOfRange {
            /// The master clock, Hz.
            clkin_hz: u32,
            /// The power mode.
            power: PowerMode,
        },
        /// No OSR gives the rate exactly from this clock.
        Unachievable {
            /// The rate asked for, SPS.
            rate_hz: f64,
            /// The master clock, Hz.
            clkin_hz: u32,
            /// The OSR of the nearest achievable rate below (none for a rate that is
            /// not a positive number).
            below: Option<Osr>,
            /// The OSR of the nearest achievable rate above.
            above: Option<Osr>,
        },
    }

    impl core::fmt::Display for RateError {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            match *self {
                RateError::ClockOutOfRange { clkin_hz, power } => write!(
                    f,
                    "an ADS131M06 master clock of {clkin_hz} Hz is outside {} mode's {MIN_CLKIN_HZ}–{} Hz",
                    power.name(),
                    power.max_clkin_hz()
                ),
                RateError::Unachievable {
                    rate_hz,
                    clkin_hz,
                    below,
                    above,
                } => {
                    write!(
                        f,
                        "no ADS131M06 oversampling ratio gives {rate_hz} SPS on a master clock of {clkin_hz} Hz (f_DATA = f_CLKIN / (2·OSR))"
                    )?;
                    let rate = |o: Osr| Sps(o.data_rate_hz(clkin_hz));
                    match (below, above) {
                        (Some(b), Some(a)) => {
                            write!(f, "; the nearest are {} and {} SPS", rate(b), rate(a))?
                        }
                        (Some(o), None) | (None, Some(o)) => {
                            write!(f, "; the nearest is {} SPS", rate(o))?
                        }
                        (None, None) => {}
                    }
                    f.write_str("; achievable:")?;
                    for (k, o) in Osr::ALL.iter().rev().enumerate() {
                        let sep = if k == 0 { " " } else { ", " };
                        write!(f, "{sep}{}", Sps(o.data_rate_hz(clkin_hz)))?;
                    }
                    f.write_str(" SPS")
                }
            }
        }
    }

    impl core::error::Error for RateError {}

    /// A data rate as a reader wants it: whole numbers whole, others to 3 decimals.
    struct Sps(f64);

    impl core::fmt::Display for Sps {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            let r = self.0;
            if r == (r as u64) as f64 {
                write!(f, "{r:.0}")
            } else {
                write!(f, "{r:.3}")
            }
        }
    }

    /// A CLOCK setting: the master clock it assumes, the OSR and the power mode.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct ClockSetting {
        /// The master clock at CLKIN, Hz.
        pub clkin_hz: u32,
        /// The oversampling ratio.
        pub osr: Osr,
        /// The power mode.
        pub power: PowerMode,
    }

    impl ClockSetting {
        /// The setting that gives `rate_hz` exactly (to 1e-9 relative, the
        /// rounding of an f64 quotient) from `clkin_hz` in `power` mode; an error
        /// naming the nearest achievable rates otherwise.
        pub fn for_rate(clkin_hz: u32, rate_hz: f64, power: PowerMode) -> Result<Self, RateError> {
            if !(MIN_CLKIN_HZ..=power.max_clkin_hz()).contains(&clkin_hz) {
                return Err(RateError::ClockOutOfRange { clkin_hz, power });
            }
            let (mut below, mut above) = (None, None);
            if rate_hz > 0.0 {
                // The OSR the rate needs, compared with each (one division: f64
                // is software on a Cortex-M4F).
                let needed = f64::from(clkin_hz) / (2.0 * rate_hz);
                for osr in Osr::ALL {
                    let r = f64::from(osr.ratio());
                    let (d, tol) = (r - needed, 1e-9 * r);
                    if d <= tol && -d <= tol {
                        return Ok(Self {
                            clkin_hz,
                            osr,
                            power,
                        });
                    }
                    // A larger OSR is a slower rate: the first above is the
                    // nearest rate below, the last under the nearest above.
                    if d > 0.0 && below.is_none() {
                        below = Some(osr);
                    } else if d < 0.0 {
                        above = Some(osr);
                    }
                }
            }
            Err(RateError::Unachievable {
                rate_hz,
                clkin_hz,
                below,
                above,
            })
        }

        /// The data rate, SPS.
        pub fn data_rate_hz(&self) -> f64 {
            self.osr.data_rate_hz(self.clkin_hz)
        }

        /// CLOCK with all six channels on (`enabled`) or off.
        pub const fn register(&self, enabled: bool) -> u16 {
            let ch = if enabled { CH_EN_ALL } else { 0 };
            ch | self.osr.code() << OSR_SHIFT | self.power.code()
        }
    }

    /// What the driver sets for a rate: the master clock it is wired to, the power
    /// mode and each channel's PGA gain.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct AdcSetup {
        /// The master clock at CLKIN, Hz.
        pub clkin_hz: u32,
        /// The modulator's power mode.
        pub power: PowerMode,
        /// PGA gains: accelerometer x, y, z, magnetometer x, y, z.
        pub gains: [Gain; 6],
    }

    impl AdcSetup {
        /// The datasheet's nominal clock (8.192 MHz), high-resolution, gain 1.
        pub const NOMINAL: Self = Self {
            clkin_hz: NOMINAL_CLKIN_HZ,
            power: PowerMode::HighResolution,
            gains: [Gain::X1; 6],
        };

        /// The CLOCK setting for `rate_hz` on this clock and mode.
        pub fn clock_for(&self, rate_hz: f64) -> Result<ClockSetting, RateError> {
            ClockSetting::for_rate(self.clkin_hz, rate_hz, self.power)
        }
    }

    impl Default for AdcSetup {
        fn default() -> Self {
            Self::NOMINAL
        }
    }
}

const CRC16: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

/// CRC-16-CCITT (0x1021, init 0xFFFF) as the ADS131M0x computes it.
pub fn crc16(bytes: &[u8]) -> u16 {
    CRC16.checksum(bytes)
}

/// Driver errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Error<E> {
    /// The SPI bus failed.
    Spi(E),
    /// The output frame's CRC does not match its contents.
    Crc {
        /// CRC in the frame.
        received: u16,
        /// CRC of the frame's contents.
        computed: u16,
    },
    /// Not every channel has new data (STATUS DRDY bits).
    NotReady {
        /// The STATUS word.
        status: u16,
    },
    /// The device answered a command with something else.
    UnexpectedResponse {
        /// What the command should get.
        expected: u16,
        /// What came.
        received: u16,
    },
    /// The ID register does not name a six-channel device.
    WrongDevice {
        /// The ID register.
        id: u16,
    },
    /// STATUS says the device was reset (a brown-out, or a reset the driver did
    /// not make): its configuration is lost; run [`Ads131m06::init`] again.
    DeviceReset {
        /// The STATUS word.
        status: u16,
    },
    /// STATUS says an input frame failed its CRC: the device ignored a command.
    InputCrc {
        /// The STATUS word.
        status: u16,
    },
    /// A MODE write would change the frame format the driver speaks (word length,
    /// CRC type or input CRC); it was not sent.
    FrameFormat {
        /// The refused MODE value.
        mode: u16,
    },
    /// The rate cannot be set ([`clock::ClockSetting::for_rate`]); nothing was
    /// written.
    Rate(clock::RateError),
    /// A register read back other than what was written (a device that did not
    /// take it, or a bus that garbles data the CRC cannot see).
    Readback {
        /// The register address.
        register: u8,
        /// The value written (for a register [`Ads131m06::init`] leaves at its
        /// reset value, that value).
        written: u16,
        /// The value read back.
        read: u16,
    },
    /// STATUS.REG_MAP: the register map changed without a write by the driver
    /// (an upset): the configuration cannot be trusted; [`Ads131m06::recover`]
    /// re-initializes.
    RegisterMap {
        /// The STATUS word.
        status: u16,
    },
    /// STATUS.F_RESYNC: the conversions were resynchronized (a SYNC/RESET pulse
    /// the driver did not make): the filter restarted, the next conversions are
    /// dropped while it settles.
    Resynchronized {
        /// The STATUS word.
        status: u16,
    },
    /// [`Ads131m06::recover`] found nothing to recover from.
    NothingToRecover,
    /// A conversion made while the digital filter settles after a restart
    /// ([`Ads131m06::configure`], [`Ads131m06::restart`]): dropped.
    Settling {
        /// Conversions still to drop after this one.
        left: u8,
    },
}

impl<E: core::fmt::Debug> core::fmt::Display for Error<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Error::Spi(e) => write!(f, "ADS131M06: SPI transfer failed: {e:?}"),
            Error::Crc { received, computed } => write!(
                f,
                "ADS131M06: frame CRC 0x{received:04x}, contents give 0x{computed:04x}"
            ),
            Error::NotReady { status } => {
                write!(
                    f,
                    "ADS131M06: not every channel is ready (STATUS 0x{status:04x})"
                )
            }
            Error::UnexpectedResponse { expected, received } => write!(
                f,
                "ADS131M06: expected response 0x{expected:04x}, got 0x{received:04x}"
            ),
            Error::WrongDevice { id } => {
                write!(
                    f,
                    "ADS131M06: ID register 0x{id:04x} is not a six-channel ADS131M0x"
                )
            }
            Error::DeviceReset { status } => write!(
                f,
                "ADS131M06: the device was reset (STATUS 0x{status:04x}); it needs init again"
            ),
            Error::InputCrc { status } => write!(
                f,
                "ADS131M06: the device saw an input CRC error and dropped a command (STATUS 0x{status:04x})"
            ),
            Error::FrameFormat { mode } => write!(
                f,
                "ADS131M06: MODE 0x{mode:04x} would change the frame format (word length, CRC type or input CRC); refused"
            ),
            Error::Rate(e) => write!(f, "{e}"),
            Error::Readback {
                register,
                written,
                read,
            } => write!(
                f,
                "ADS131M06: register 0x{register:02x} written 0x{written:04x} reads back 0x{read:04x}"
            ),
            Error::RegisterMap { status } => write!(
                f,
                "ADS131M06: the register map changed without a write (STATUS 0x{status:04x}); it needs init again"
            ),
            Error::Resynchronized { status } => write!(
                f,
                "ADS131M06: the conversions were resynchronized (STATUS 0x{status:04x}); dropping while the filter settles"
            ),
            Error::NothingToRecover => f.write_str("ADS131M06: nothing to recover from"),
            Error::Settling { left } => write!(
                f,
                "ADS131M06: conversion dropped while the filter settles ({left} more to drop)"
            ),
        }
    }
}

impl<E: core::fmt::Debug> core::error::Error for Error<E> {}

impl<E: core::fmt::Debug> FrontEndError for Error<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Error::Spi(_) => ErrorKind::Bus,
            Error::Crc { .. } => ErrorKind::Checksum,
            Error::NotReady { .. } | Error::Settling { .. } => ErrorKind::NotReady,
            Error::Rate(_) | Error::NothingToRecover => ErrorKind::Other,
            Error::RegisterMap { .. } | Error::Resynchronized { .. } => ErrorKind::Device,
            Error::UnexpectedResponse { .. }
            | Error::Readback { .. }
            | Error::WrongDevice { .. }
            | Error::DeviceReset { .. }
            | Error::InputCrc { .. }
            | Error::FrameFormat { .. } => ErrorKind::Device,
        }
    }
}

/// One parsed output frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// The response word (STATUS after a NULL command).
    pub response: u16,
    /// Channel conversions, sign-extended.
    pub channels: [i32; 6],
}

/// Sign-extends a 24-bit two's-complement value.
#[inline]
pub fn sign_extend_24(b: [u8; 3]) -> i32 {
    let [h, m, l] = b;
    // Put the 24 bits at the top of an i32, then shift back arithmetically.
    i32::from_be_bytes([h, m, l, 0]) >> 8
}

fn word16(frame: &[u8; FRAME_BYTES], index: usize) -> u16 {
    let i = index * WORD_BYTES;
    match frame.get(i..i + 2) {
        Some(&[a, b]) => u16::from_be_bytes([a, b]),
        _ => 0,
    }
}

/// Parses and checks an output frame.
pub fn parse_frame<E>(frame: &[u8; FRAME_BYTES]) -> Result<Frame, Error<E>> {
    let body = frame.get(..FRAME_BYTES - WORD_BYTES).unwrap_or(&[]);
    let computed = crc16(body);
    let received = word16(frame, WORDS - 1);
    if computed != received {
        return Err(Error::Crc { received, computed });
    }
    let mut channels = [0i32; 6];
    for (k, c) in channels.iter_mut().enumerate() {
        let i = (k + 1) * WORD_BYTES;
        if let Some(&[a, b, d]) = frame.get(i..i + 3) {
            *c = sign_extend_24([a, b, d]);
        }
    }
    Ok(Frame {
        response: word16(frame, 0),
        channels,
    })
}

/// Builds an input frame: command word, optional data words, then the input CRC
/// over those words (the device checks it when MODE.RX_CRC_EN is set and ignores
/// it otherwise, as zero padding).
pub fn input_frame(command: u16, data: &[u16]) -> [u8; FRAME_BYTES] {
    let mut f = [0u8; FRAME_BYTES];
    let mut n = 0;
    for (k, w) in core::iter::once(command)
        .chain(data.iter().copied())
        .enumerate()
        .take(WORDS - 1)
    {
        let [a, b] = w.to_be_bytes();
        if let Some(slot) = f.get_mut(k * WORD_BYTES..k * WORD_BYTES + 2) {
            slot.copy_from_slice(&[a, b]);
        }
        n = k + 1;
    }
    let crc = crc16(f.get(..n * WORD_BYTES).unwrap_or(&[]));
    if let Some(slot) = f.get_mut(n * WORD_BYTES..n * WORD_BYTES + 2) {
        slot.copy_from_slice(&crc.to_be_bytes());
    }
    f
}

/// What the driver saw and did, for the application to report (counts since
/// [`Ads131m06::new`], wrapping).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriverCounters {
    /// Conversions taken from the device's buffer by NULL frames (returned,
    /// dropped while settling, or drained): compared with the DRDY edges the
    /// application counts, the difference is the conversions the device lost.
    pub conversions: u32,
    /// Output frames whose CRC did not match.
    pub crc_errors: u32,
    /// Frames with STATUS.CRC_ERR (the device dropped a command).
    pub input_crc_errors: u32,
    /// SPI transfers that failed.
    pub bus_errors: u32,
    /// Resets the driver did not make (STATUS.RESET, or the reset response where
    /// STATUS was due: a brown-out).
    pub device_resets: u32,
    /// STATUS.REG_MAP without a write by the driver.
    pub register_map_changes: u32,
    /// STATUS.F_RESYNC.
    pub resyncs: u32,
    /// Resets through the SYNC/RESET pin.
    pub pin_resets: u32,
    /// Successful re-initializations by [`Ads131m06::recover`].
    pub recoveries: u32,
    /// Recoveries that failed.
    pub failed_recoveries: u32,
}

/// No SYNC/RESET pin: recovery is by software RESET only.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoSyncReset;

impl embedded_hal::digital::ErrorType for NoSyncReset {
    type Error = core::convert::Infallible;
}

impl OutputPin for NoSyncReset {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// The ADS131M06 on an SPI device, with its SYNC/RESET pin when the board wires
/// it (`PIN`).
///
/// Recovery rules ([`Ads131m06::recover`]): STATUS is checked on every frame; a
/// reset the driver did not make (STATUS.RESET, a brown-out) or a register map
/// that changed (STATUS.REG_MAP) needs re-initialization, which restores the
/// configuration the driver last set ([`Ads131m06::configure`]) and reads every
/// register back; after [`FAILURES_BEFORE_PIN_RESET`] consecutive bus or frame-CRC
/// failures the device is reset through the pin first. F_RESYNC drops the
/// settling conversions; CRC_ERR is counted.
#[derive(Debug)]
pub struct Ads131m06<SPI, PIN = NoSyncReset> {
    spi: SPI,
    pin: Option<PIN>,
    /// Whether the conversion buffer has been drained since the last reset or
    /// [`Ads131m06::resync`] request.
    synced: bool,
    /// The oversampling ratio CLOCK holds (1024 after reset).
    osr: clock::Osr,
    /// New conversions still to drop while the filter settles.
    settling: u8,
    /// The configuration init restores: master clock (for the pin timing),
    /// CLOCK with the channels on, GAIN1, GAIN2.
    clkin_hz: u32,
    clock_on: u16,
    gains: (u16, u16),
    /// Whether the interface is locked.
    locked: bool,
    /// A reset or register-map change was seen: re-initialization is due.
    needs_init: bool,
    /// Consecutive bus or frame-CRC failures.
    failures: u8,
    /// REGMAP_CRC as init left it.
    regmap_crc: u16,
    counters: DriverCounters,
}

impl<SPI: SpiDevice> Ads131m06<SPI, NoSyncReset> {
    /// Wraps the SPI device (mode 1, CS managed by the [`SpiDevice`]), without a
    /// SYNC/RESET pin.
    pub fn new(spi: SPI) -> Self {
        Self {
            spi,
            pin: None,
            synced: false,
            osr: clock::Osr::X1024,
            settling: 0,
            clkin_hz: clock::NOMINAL_CLKIN_HZ,
            clock_on: clock::CLOCK_RESET,
            gains: (0, 0),
            locked: false,
            needs_init: true,
            failures: 0,
            regmap_crc: 0,
            counters: DriverCounters::default(),
        }
    }

    /// Gives the driver the SYNC/RESET pin (active low; held high by this call),
    /// so that recovery can reset a device that SPI no longer reaches.
    pub fn with_sync_reset<P: OutputPin>(self, mut pin: P) -> Ads131m06<SPI, P> {
        let _ = pin.set_high();
        Ads131m06 {
            spi: self.spi,
            pin: Some(pin),
            synced: self.synced,
            osr: self.osr,
            settling: self.settling,
            clkin_hz: self.clkin_hz,
            clock_on: self.clock_on,
            gains: self.gains,
            locked: self.locked,
            needs_init: self.needs_init,
            failures: self.failures,
            regmap_crc: self.regmap_crc,
            counters: self.counters,
        }
    }
}

impl<SPI: SpiDevice, PIN: OutputPin> Ads131m06<SPI, PIN> {
    /// Gives the SPI device back.
    pub fn release(self) -> SPI {
        self.spi
    }

    /// What the driver has seen and done.
    pub fn counters(&self) -> DriverCounters {
        self.counters
    }

    /// REGMAP_CRC as the driver's last configuration left it.
    pub fn register_map_crc(&self) -> u16 {
        self.regmap_crc
    }

    /// Whether [`Ads131m06::recover`] is due: a reset or register-map change was
    /// seen, or SPI failed [`FAILURES_BEFORE_PIN_RESET`] times in a row.
    pub fn needs_recovery(&self) -> bool {
        self.needs_init || self.failures >= FAILURES_BEFORE_PIN_RESET
    }

    /// One full-duplex frame: sends `command` (+ data), returns the raw output.
    fn transfer(
        &mut self,
        command: u16,
        data: &[u16],
    ) -> Result<[u8; FRAME_BYTES], Error<SPI::Error>> {
        let tx = input_frame(command, data);
        let mut rx = [0u8; FRAME_BYTES];
        match self.spi.transfer(&mut rx, &tx) {
            Ok(()) => Ok(rx),
            Err(e) => {
                self.counters.bus_errors = self.counters.bus_errors.wrapping_add(1);
                self.failures = self.failures.saturating_add(1);
                Err(Error::Spi(e))
            }
        }
    }

    /// One full-duplex frame: sends `command` (+ data), returns the checked output.
    fn exchange(&mut self, command: u16, data: &[u16]) -> Result<Frame, Error<SPI::Error>> {
        let rx = self.transfer(command, data)?;
        match parse_frame(&rx) {
            Ok(f) => {
                self.failures = 0;
                Ok(f)
            }
            Err(e) => {
                self.counters.crc_errors = self.counters.crc_errors.wrapping_add(1);
                self.failures = self.failures.saturating_add(1);
                Err(e)
            }
        }
    }

    fn expect(&mut self, expected: u16) -> Result<Frame, Error<SPI::Error>> {
        let f = self.exchange(opcode::NULL, &[])?;
        if f.response != expected {
            return Err(Error::UnexpectedResponse {
                expected,
                received: f.response,
            });
        }
        Ok(f)
    }

    /// Software reset (UNLOCK first: a locked device ignores RESET); waits
    /// tREGACQ ([`T_REGACQ_NS`]) and checks the device's reset acknowledgement
    /// (0xFF26). The output of the frames that carry UNLOCK and RESET answers
    /// earlier commands (garbage from an unknown state), so their CRC is not
    /// checked; only a bus failure stops the reset there.
    ///
    /// After reset the fast-settling filter (§8.3.7.1.1) gives settled data from
    /// the first conversion, at OSR 1024: nothing to drop.
    pub fn reset(&mut self, delay: &mut impl DelayNs) -> Result<(), Error<SPI::Error>> {
        self.forget_state();
        self.transfer(opcode::UNLOCK, &[])?;
        self.transfer(opcode::RESET, &[])?;
        delay.delay_ns(T_REGACQ_NS);
        self.expect(RESET_RESPONSE).map(|_| ())
    }

    /// Resets the device through SYNC/RESET: low for twice tw(RSL) (2048 CLKIN
    /// periods, §6.6), then tREGACQ; checks the reset acknowledgement.
    pub fn pin_reset(&mut self, delay: &mut impl DelayNs) -> Result<(), Error<SPI::Error>> {
        if self.pin.is_none() {
            return self.reset(delay);
        }
        self.forget_state();
        let low_ns = 2 * u64::from(T_RSL_CLKIN) * 1_000_000_000 / u64::from(self.clkin_hz.max(1));
        let Some(pin) = self.pin.as_mut() else {
            return self.reset(delay);
        };
        let _ = pin.set_low();
        delay.delay_ns(u32::try_from(low_ns).unwrap_or(u32::MAX));
        let _ = pin.set_high();
        delay.delay_ns(T_REGACQ_NS);
        self.counters.pin_resets = self.counters.pin_resets.wrapping_add(1);
        self.expect(RESET_RESPONSE).map(|_| ())
    }

    fn forget_state(&mut self) {
        self.synced = false;
        self.osr = clock::Osr::X1024;
        self.settling = 0;
        self.locked = false;
    }

    /// Drains the device's conversion buffer ([`BUFFER_DEPTH`] frames, their data
    /// dropped): call it after a pause in reading, so that the next sample is a
    /// new conversion, not one the device kept from before. The first read after
    /// [`Ads131m06::new`] or a reset does it by itself.
    ///
    /// A drained new conversion counts towards those still to drop after a
    /// restart (it is dropped either way).
    pub fn resync(&mut self) -> Result<(), Error<SPI::Error>> {
        for _ in 0..BUFFER_DEPTH {
            let f = self.exchange(opcode::NULL, &[])?;
            self.check_status(&f)?;
            if f.response & STATUS_DRDY_MASK == STATUS_DRDY_MASK {
                self.settling = self.settling.saturating_sub(1);
            }
        }
        self.synced = true;
        Ok(())
    }

    /// Reads one register (its value arrives in the next frame).
    pub fn read_register(&mut self, addr: u8) -> Result<u16, Error<SPI::Error>> {
        self.exchange(opcode::RREG | (u16::from(addr & 0x3F) << 7), &[])?;
        Ok(self.exchange(opcode::NULL, &[])?.response)
    }

    /// Writes one register; checks the device's write acknowledgement. A MODE
    /// value whose frame-format bits ([`MODE_FORMAT_MASK`]) differ from the
    /// driver's ([`MODE_FORMAT`]) is refused with [`Error::FrameFormat`] and not
    /// sent. A locked interface is unlocked for the write and locked again.
    pub fn write_register(&mut self, addr: u8, value: u16) -> Result<(), Error<SPI::Error>> {
        if addr & 0x3F == reg::MODE && value & MODE_FORMAT_MASK != MODE_FORMAT {
            return Err(Error::FrameFormat { mode: value });
        }
        let relock = self.locked;
        if relock {
            self.command(opcode::UNLOCK)?;
        }
        self.write_register_unchecked(addr, value)?;
        if relock {
            self.command(opcode::LOCK)?;
        }
        self.absorb_own_write()
    }

    fn write_register_unchecked(&mut self, addr: u8, value: u16) -> Result<(), Error<SPI::Error>> {
        let a = u16::from(addr & 0x3F) << 7;
        self.exchange(opcode::WREG | a, &[value])?;
        self.expect(0x4000 | a).map(|_| ())
    }

    /// A command whose response is its own opcode (LOCK, UNLOCK, STANDBY, WAKEUP).
    fn command(&mut self, op: u16) -> Result<(), Error<SPI::Error>> {
        self.exchange(op, &[])?;
        self.expect(op)?;
        match op {
            opcode::LOCK => self.locked = true,
            opcode::UNLOCK => self.locked = false,
            _ => {}
        }
        Ok(())
    }

    /// After a write the register-map CRC changes, and the next STATUS shows
    /// REG_MAP: read that STATUS here, so that a later REG_MAP means an upset.
    fn absorb_own_write(&mut self) -> Result<(), Error<SPI::Error>> {
        let f = self.exchange(opcode::NULL, &[])?;
        self.count_conversion(&f);
        if f.response & STATUS_DRDY_MASK == STATUS_DRDY_MASK {
            self.settling = self.settling.saturating_sub(1);
        }
        self.regmap_crc = self.read_register(reg::REGMAP_CRC)?;
        Ok(())
    }

    fn count_conversion(&mut self, f: &Frame) {
        if f.response & STATUS_DRDY_MASK == STATUS_DRDY_MASK {
            self.counters.conversions = self.counters.conversions.wrapping_add(1);
        }
    }

    /// Resets the device (through SYNC/RESET when the software RESET does not
    /// take), checks that it is a six-channel part, restores MODE
    /// ([`MODE_INIT`]: reset flag cleared so a later reset shows, input CRC and
    /// register-map CRC on), CLOCK (OSR, power mode, channels), GAIN1, GAIN2 and
    /// CFG as last set, reads every configuration register (02h–26h) back
    /// ([`Error::Readback`] on a mismatch), restarts the channels together and
    /// locks the interface. Also the recovery after [`Error::DeviceReset`] and
    /// [`Error::RegisterMap`].
    pub fn init(&mut self, delay: &mut impl DelayNs) -> Result<(), Error<SPI::Error>> {
        if let Err(e) = self.reset(delay) {
            if self.pin.is_none() {
                return Err(e);
            }
            self.pin_reset(delay)?;
        }
        let id = self.read_register(reg::ID)?;
        if id & ID_CHANNELS_MASK != 0x0600 {
            return Err(Error::WrongDevice { id });
        }
        self.write_register_unchecked(reg::MODE, MODE_INIT)?;
        let off = self.clock_on & !clock::CH_EN_ALL;
        self.write_register_unchecked(reg::CLOCK, off)?;
        self.write_register_unchecked(reg::GAIN1, self.gains.0)?;
        self.write_register_unchecked(reg::GAIN2, self.gains.1)?;
        self.write_register_unchecked(reg::CFG, CFG_RESET)?;
        for addr in reg::MODE..=reg::LAST_CONFIG {
            let expected = match addr {
                reg::MODE => MODE_INIT,
                reg::CLOCK => off,
                reg::GAIN1 => self.gains.0,
                reg::GAIN2 => self.gains.1,
                a => reset_value(a),
            };
            let read = self.read_register(addr)?;
            if read != expected {
                return Err(Error::Readback {
                    register: addr,
                    written: expected,
                    read,
                });
            }
        }
        self.osr = clock::Osr::of_clock(self.clock_on);
        self.start(self.clock_on)?;
        self.command(opcode::LOCK)?;
        self.absorb_own_write()?;
        self.needs_init = false;
        self.failures = 0;
        Ok(())
    }

    /// Recovers from what the last reads saw: re-initializes after a reset or a
    /// register-map change, and after [`FAILURES_BEFORE_PIN_RESET`] consecutive
    /// bus or frame-CRC failures resets through SYNC/RESET first. Counted in
    /// [`DriverCounters::recoveries`] / [`DriverCounters::failed_recoveries`].
    pub fn recover(&mut self, delay: &mut impl DelayNs) -> Result<(), Error<SPI::Error>> {
        if !self.needs_recovery() {
            return Err(Error::NothingToRecover);
        }
        let pin_first = self.failures >= FAILURES_BEFORE_PIN_RESET && self.pin.is_some();
        let result = if pin_first {
            self.pin_reset(delay).and_then(|()| self.init(delay))
        } else {
            self.init(delay)
        };
        match result {
            Ok(()) => self.counters.recoveries = self.counters.recoveries.wrapping_add(1),
            Err(_) => {
                self.counters.failed_recoveries = self.counters.failed_recoveries.wrapping_add(1);
                self.needs_init = true;
            }
        }
        result
    }

    /// Reads a conversion ([`Ads131m06::read_frame`]); when that shows a fault
    /// that needs it, recovers at once ([`Ads131m06::recover`]) and returns the
    /// read's error (the conversion is lost either way).
    pub fn poll(&mut self, delay: &mut impl DelayNs) -> Result<Frame, Error<SPI::Error>> {
        let r = self.read_frame();
        if r.is_err() && self.needs_recovery() {
            let _ = self.recover(delay);
        }
        r
    }

    /// Sets the data rate `rate_hz` on `setup`'s clock, power mode and gains
    /// (SBAS949A §8.3.5, §8.6 CLOCK, GAIN1, GAIN2), restarts the channels
    /// together, and keeps the setting for [`Ads131m06::init`] to restore:
    /// 1. CLOCK with every channel off at the new OSR and power mode, read back:
    ///    conversions stop, so the buffer can be emptied of the old rate's;
    /// 2. GAIN1 and GAIN2, each read back;
    /// 3. the buffer drained ([`BUFFER_DEPTH`] frames);
    /// 4. CLOCK with the channels on (its acknowledgement checked; a read-back
    ///    here would take two frames whose STATUS the driver does not see, so a
    ///    conversion made meanwhile would go uncounted): the filters restart,
    ///    and the next [`clock::Osr::settling_conversions`] conversions are
    ///    dropped ([`Error::Settling`]).
    ///
    /// A rate no OSR gives exactly is [`Error::Rate`] before anything is sent;
    /// a read-back that differs is [`Error::Readback`]. Call it after
    /// [`Ads131m06::init`].
    pub fn configure(
        &mut self,
        setup: &clock::AdcSetup,
        rate_hz: f64,
    ) -> Result<clock::ClockSetting, Error<SPI::Error>> {
        let setting = setup.clock_for(rate_hz).map_err(Error::Rate)?;
        let relock = self.locked;
        if relock {
            self.command(opcode::UNLOCK)?;
        }
        self.write_verified(reg::CLOCK, setting.register(false))?;
        let (gain1, gain2) = clock::gain_registers(&setup.gains);
        self.write_verified(reg::GAIN1, gain1)?;
        self.write_verified(reg::GAIN2, gain2)?;
        self.clkin_hz = setup.clkin_hz;
        self.clock_on = setting.register(true);
        self.gains = (gain1, gain2);
        self.osr = setting.osr;
        self.start(setting.register(true))?;
        if relock {
            self.command(opcode::LOCK)?;
        }
        self.absorb_own_write()?;
        Ok(setting)
    }

    /// Restarts all six channels' filters together over SPI (CLOCK's channels
    /// off, the buffer drained, on again): a synchronization without the
    /// SYNC/RESET pin, after which the settling conversions are dropped as after
    /// [`Ads131m06::configure`]. Keeps the OSR and power mode CLOCK holds.
    pub fn restart(&mut self) -> Result<(), Error<SPI::Error>> {
        let relock = self.locked;
        if relock {
            self.command(opcode::UNLOCK)?;
        }
        let on = self.read_register(reg::CLOCK)? | clock::CH_EN_ALL;
        self.write_register_unchecked(reg::CLOCK, on & !clock::CH_EN_ALL)?;
        self.osr = clock::Osr::of_clock(on);
        self.start(on)?;
        if relock {
            self.command(opcode::LOCK)?;
        }
        self.absorb_own_write()
    }

    fn start(&mut self, clock_on: u16) -> Result<(), Error<SPI::Error>> {
        self.settling = 0;
        self.resync()?;
        self.write_register_unchecked(reg::CLOCK, clock_on)?;
        self.settling = self.osr.settling_conversions();
        Ok(())
    }

    /// Writes a register and reads it back.
    fn write_verified(&mut self, addr: u8, value: u16) -> Result<(), Error<SPI::Error>> {
        self.write_register_unchecked(addr, value)?;
        let read = self.read_register(addr)?;
        if read != value {
            return Err(Error::Readback {
                register: addr,
                written: value,
                read,
            });
        }
        Ok(())
    }

    /// The STATUS faults, counted: a reset the driver did not make (STATUS.RESET,
    /// or the reset response where STATUS was due: the first frame after a
    /// brown-out), a register map that changed, a resynchronization, an input
    /// CRC error.
    fn check_status(&mut self, f: &Frame) -> Result<(), Error<SPI::Error>> {
        let status = f.response;
        let c = &mut self.counters;
        // Counted once per event: reported on every frame until recovered.
        let first = !self.needs_init;
        if status == RESET_RESPONSE || status & STATUS_RESET != 0 {
            if first {
                c.device_resets = c.device_resets.wrapping_add(1);
            }
            self.needs_init = true;
            return Err(Error::DeviceReset { status });
        }
        if status & STATUS_REG_MAP != 0 {
            if first {
                c.register_map_changes = c.register_map_changes.wrapping_add(1);
            }
            self.needs_init = true;
            return Err(Error::RegisterMap { status });
        }
        self.count_conversion(f);
        let c = &mut self.counters;
        if status & STATUS_F_RESYNC != 0 {
            c.resyncs = c.resyncs.wrapping_add(1);
            self.settling = self.osr.settling_conversions();
            return Err(Error::Resynchronized { status });
        }
        if status & STATUS_CRC_ERR != 0 {
            c.input_crc_errors = c.input_crc_errors.wrapping_add(1);
            return Err(Error::InputCrc { status });
        }
        Ok(())
    }

    /// Reads the next conversion of all six channels (a NULL frame), after
    /// draining the buffer when a reset or [`Ads131m06::resync`] asked for it;
    /// the frame CRC and STATUS are checked and counted ([`DriverCounters`]);
    /// while the filter settles after a restart the conversion is dropped
    /// ([`Error::Settling`], kind `NotReady`). A reset or register-map change
    /// stays reported until [`Ads131m06::recover`] (or [`Ads131m06::init`]).
    pub fn read_frame(&mut self) -> Result<Frame, Error<SPI::Error>> {
        if !self.synced {
            self.resync()?;
        }
        let f = self.exchange(opcode::NULL, &[])?;
        self.check_status(&f)?;
        if f.response & STATUS_DRDY_MASK != STATUS_DRDY_MASK {
            return Err(Error::NotReady { status: f.response });
        }
        if self.settling > 0 {
            self.settling -= 1;
            return Err(Error::Settling {
                left: self.settling,
            });
        }
        Ok(f)
    }
}

impl<SPI: SpiDevice, PIN: OutputPin> FrontEnd for Ads131m06<SPI, PIN> {
    type Error = Error<SPI::Error>;
    fn read_sample(&mut self) -> Result<RawSample, Self::Error> {
        let f = self.read_frame()?;
        let [a, b, c, d, e, g] = f.channels;
        Ok(RawSample {
            accelerometer: [a, b, c],
            magnetometer: [d, e, g],
        })
    }
}
