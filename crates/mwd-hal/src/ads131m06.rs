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
//! Faults it watches (datasheet SBAS949A):
//! - after RESET it waits tREGACQ ([`T_REGACQ_NS`]) before the next frame, and
//!   ignores the CRC of the RESET frame's own output (that output answers whatever
//!   came before, possibly garbage: reset is the way out of an unknown state);
//! - after a reset, on the first read and on [`Ads131m06::resync`] (after a pause)
//!   it drains the device's two-deep conversion buffer (§8.5.1.9.1), which still
//!   holds earlier conversions, so no sample it returns is stale;
//! - STATUS.RESET (a brown-out or an unexpected reset: the configuration is gone)
//!   is [`Error::DeviceReset`], STATUS.CRC_ERR (the device dropped a command) is
//!   [`Error::InputCrc`], both [`ErrorKind::Device`].

use crate::front_end::{ErrorKind, FrontEnd, FrontEndError, RawSample};
use embedded_hal::delay::DelayNs;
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
}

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
/// reset flag cleared and the input CRC enabled.
pub const MODE_INIT: u16 = MODE_FORMAT | 0x0010;
/// tREGACQ, the time from a RESET frame to the next frame, that the driver waits:
/// 10 µs, twice the datasheet's minimum of 5 µs (SBAS949A, timing requirements).
pub const T_REGACQ_NS: u32 = 10_000;
/// Conversions the device buffers per channel (§8.5.1.9.1).
pub const BUFFER_DEPTH: usize = 2;

const CRC16: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

/// CRC-16-CCITT (0x1021, init 0xFFFF) as the ADS131M0x computes it.
pub fn crc16(bytes: &[u8]) -> u16 {
    CRC16.checksum(bytes)
}

/// Driver errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
        }
    }
}

impl<E: core::fmt::Debug> core::error::Error for Error<E> {}

impl<E: core::fmt::Debug> FrontEndError for Error<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Error::Spi(_) => ErrorKind::Bus,
            Error::Crc { .. } => ErrorKind::Checksum,
            Error::NotReady { .. } => ErrorKind::NotReady,
            Error::UnexpectedResponse { .. }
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

/// The ADS131M06 on an SPI device.
#[derive(Debug)]
pub struct Ads131m06<SPI> {
    spi: SPI,
    /// Whether the conversion buffer has been drained since the last reset or
    /// [`Ads131m06::resync`] request.
    synced: bool,
}

impl<SPI: SpiDevice> Ads131m06<SPI> {
    /// Wraps the SPI device (mode 1, CS managed by the [`SpiDevice`]).
    pub fn new(spi: SPI) -> Self {
        Self { spi, synced: false }
    }

    /// Gives the SPI device back.
    pub fn release(self) -> SPI {
        self.spi
    }

    /// One full-duplex frame: sends `command` (+ data), returns the raw output.
    fn transfer(
        &mut self,
        command: u16,
        data: &[u16],
    ) -> Result<[u8; FRAME_BYTES], Error<SPI::Error>> {
        let tx = input_frame(command, data);
        let mut rx = [0u8; FRAME_BYTES];
        self.spi.transfer(&mut rx, &tx).map_err(Error::Spi)?;
        Ok(rx)
    }

    /// One full-duplex frame: sends `command` (+ data), returns the checked output.
    fn exchange(&mut self, command: u16, data: &[u16]) -> Result<Frame, Error<SPI::Error>> {
        let rx = self.transfer(command, data)?;
        parse_frame(&rx)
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

    /// Software reset; waits tREGACQ ([`T_REGACQ_NS`]) and checks the device's
    /// reset acknowledgement (0xFF26). The RESET frame's own output answers the
    /// previous command (garbage from an unknown state), so its CRC is not
    /// checked; only a bus failure stops the reset there.
    pub fn reset(&mut self, delay: &mut impl DelayNs) -> Result<(), Error<SPI::Error>> {
        self.synced = false;
        self.transfer(opcode::RESET, &[])?;
        delay.delay_ns(T_REGACQ_NS);
        self.expect(RESET_RESPONSE).map(|_| ())
    }

    /// Drains the device's conversion buffer ([`BUFFER_DEPTH`] frames, their data
    /// dropped): call it after a pause in reading, so that the next sample is a
    /// new conversion, not one the device kept from before. The first read after
    /// [`Ads131m06::new`] or a reset does it by itself.
    pub fn resync(&mut self) -> Result<(), Error<SPI::Error>> {
        for _ in 0..BUFFER_DEPTH {
            let f = self.exchange(opcode::NULL, &[])?;
            check_status(f.response)?;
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
    /// sent.
    pub fn write_register(&mut self, addr: u8, value: u16) -> Result<(), Error<SPI::Error>> {
        if addr & 0x3F == reg::MODE && value & MODE_FORMAT_MASK != MODE_FORMAT {
            return Err(Error::FrameFormat { mode: value });
        }
        self.write_register_unchecked(addr, value)
    }

    fn write_register_unchecked(&mut self, addr: u8, value: u16) -> Result<(), Error<SPI::Error>> {
        let a = u16::from(addr & 0x3F) << 7;
        self.exchange(opcode::WREG | a, &[value])?;
        self.expect(0x4000 | a).map(|_| ())
    }

    /// Resets the device, checks that it is a six-channel part, and writes MODE
    /// ([`MODE_INIT`]: the reset flag cleared, so that a later reset shows, and the
    /// input CRC on). Also the recovery after [`Error::DeviceReset`].
    pub fn init(&mut self, delay: &mut impl DelayNs) -> Result<(), Error<SPI::Error>> {
        self.reset(delay)?;
        let id = self.read_register(reg::ID)?;
        if id & ID_CHANNELS_MASK != 0x0600 {
            return Err(Error::WrongDevice { id });
        }
        self.write_register_unchecked(reg::MODE, MODE_INIT)
    }

    /// Reads the next conversion of all six channels (a NULL frame), after
    /// draining the buffer when a reset or [`Ads131m06::resync`] asked for it.
    pub fn read_frame(&mut self) -> Result<Frame, Error<SPI::Error>> {
        if !self.synced {
            self.resync()?;
        }
        let f = self.exchange(opcode::NULL, &[])?;
        check_status(f.response)?;
        if f.response & STATUS_DRDY_MASK != STATUS_DRDY_MASK {
            return Err(Error::NotReady { status: f.response });
        }
        Ok(f)
    }
}

/// The STATUS faults: a reset the driver did not make, an input CRC error.
fn check_status<E>(status: u16) -> Result<(), Error<E>> {
    if status & STATUS_RESET != 0 {
        Err(Error::DeviceReset { status })
    } else if status & STATUS_CRC_ERR != 0 {
        Err(Error::InputCrc { status })
    } else {
        Ok(())
    }
}

impl<SPI: SpiDevice> FrontEnd for Ads131m06<SPI> {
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
