//! `mwd-probe-sim`: a probe emulator. It runs the probe side of the link protocol
//! and the `mwd-core` pipeline on a simulated front end (a sensor-error truth at a
//! settable orientation, with noise), on a pseudo-terminal it creates (printing the
//! device path) or on a given serial device. `mwd-calib probe …` talks to it exactly
//! as to a probe; it also accepts `probe orient` to move its simulated stand.
//! `MWD_SIM_DEBUG=1` prints every request and dropped frame to standard error.
//!
//! It runs `mwd_probe`'s `ProbeServer` with the probe's `ProbeConfig` defaults
//! (only the sampling rate, the ADC's rate and the serial can be changed, and a rate whose FIR
//! or decimator does not fit the probe is refused). The simulated ADC converts at
//! `--adc-rate` (1000 SPS by default) and every conversion goes through the
//! probe's anti-alias decimator; `--vibration`, `--random-vibration`,
//! `--pulsation` and `--random-pulsation` disturb the sensors as drilling does. A truth the simulated front end cannot sense
//! is refused at start-up; a sample that still fails is not sent, and counted on
//! standard error.
//!
//! The probe sits in a simulated oven (`--temp-profile`: a constant, a ramp, or a
//! logged series; `probe oven` changes it over the link): its temperature sensor
//! reads the oven, and a truth with a `[drift]` table senses at that temperature.

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use mwd_calib::sim::thermal_truth::ThermalTruth;
use mwd_calib::sim::truth::Truth;
use mwd_calib_cli::probe::link::is_quiet;
use mwd_core::pipeline::PipelineState;
use mwd_core::{EarthField, Orientation};
use mwd_hal::front_end::{Backlog, ADC_BUFFERED_CONVERSIONS};
use mwd_hal::link::{encode_wire_frame, FrameDecoder, Request, MAX_WIRE_FRAME_LEN};
use mwd_hal::FrontEnd;
use mwd_probe::config::DEFAULT_SAMPLE_RATE_HZ;
use mwd_probe::sim::{Disturbance, RandomBand, SimulatedFrontEnd, TemperatureProfile, Tone};

/// The transmit queue's size, as the firmware's (bytes).
const TX_QUEUE_BYTES: usize = 512;
use mwd_probe::{ProbeConfig, ProbeServer, FIR_CAPACITY};
use serialport::SerialPort;
use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// The Table 1 truth, built in so the emulator needs no files.
const DEFAULT_TRUTH: &str = include_str!("../../../../fixtures/table1-truth.toml");

#[derive(Debug, Parser)]
#[command(
    name = "mwd-probe-sim",
    version,
    about = "MWD probe emulator on a pseudo-terminal"
)]
struct Args {
    /// Serve on this serial device instead of creating a pseudo-terminal.
    #[arg(long)]
    port: Option<String>,
    /// Baud rate when --port is given.
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// Sensor-error truth (TOML or JSON); default: the Table 1 truth.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Calibration blob loaded at start.
    #[arg(long, conflicts_with = "flash")]
    cal: Option<PathBuf>,
    /// The probe's calibration store, kept in this file (created erased if
    /// absent): it boots with the calibration last committed to it, and every
    /// accepted upload is written to it. Each flash write or erase replaces the
    /// file atomically, so a killed emulator leaves it as a power cut leaves a
    /// probe's flash. One emulator at a time: it locks FILE.lock beside it.
    #[arg(long, value_name = "FILE")]
    flash: Option<PathBuf>,
    /// Load the --cal blob although it was fitted for another probe than --serial
    /// (recorded, as a commissioning upload is).
    #[arg(long, requires = "cal")]
    commission: bool,
    /// The probe's serial number (at most 32 bytes): blobs fitted for another
    /// probe are refused unless commissioned. Default: none (not provisioned).
    #[arg(long, default_value = "")]
    serial: String,
    /// The shop's public key (SubjectPublicKeyInfo PEM, `key generate --public`):
    /// the probe then loads only calibrations signed by it. Default: none (it
    /// loads unsigned and signed ones, without checking signatures).
    #[arg(long, value_name = "FILE.pub")]
    trusted_key: Option<PathBuf>,
    /// The oven: a temperature (°C, e.g. `60`), `ramp:FROM:TO:RATE` (°C, °C,
    /// °C/min, then held at TO), or `series:FILE` (a CSV log with columns `t`, s,
    /// and `temp`, °C: linear between rows, held after the last).
    #[arg(long, default_value = "25", allow_hyphen_values = true)]
    temp_profile: String,
    /// Sampling rate of the probe, Hz (its FIR design must fit the probe's FIR
    /// capacity).
    #[arg(long, default_value_t = DEFAULT_SAMPLE_RATE_HZ)]
    rate: f64,
    /// Run this many times faster than real time (tests), up to 1000.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    speed: f64,
    /// Initial orientation: inc,azi,hs in degrees.
    #[arg(long, default_value = "0,0,0")]
    orientation: String,
    /// Accelerometer noise per sample and axis, g.
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    accel_noise: f64,
    /// Magnetometer noise per sample and axis, nT.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    mag_noise: f64,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// ADC data rate, samples per second: a whole multiple of --rate (default: 50
    /// conversions per sample, 1000 SPS at 20 Hz; --adc-rate equal to --rate polls
    /// the ADC once per sample, without decimation).
    #[arg(long, allow_negative_numbers = true)]
    adc_rate: Option<f64>,
    /// Vibration on every accelerometer axis, HZ:G (amplitude in g); repeatable,
    /// up to 4.
    #[arg(long, value_name = "HZ:G")]
    vibration: Vec<String>,
    /// Random vibration on every accelerometer axis, LOW_HZ:HIGH_HZ:RMS_G.
    #[arg(long, value_name = "LOW:HIGH:RMS")]
    random_vibration: Option<String>,
    /// Pump pulsation on every magnetometer axis, HZ:NT (amplitude in nT);
    /// repeatable, up to 4.
    #[arg(long, value_name = "HZ:NT")]
    pulsation: Vec<String>,
    /// Random pulsation on every magnetometer axis, LOW_HZ:HIGH_HZ:RMS_NT.
    #[arg(long, value_name = "LOW:HIGH:RMS")]
    random_pulsation: Option<String>,
    /// Stall the probe's reading loop every EVERY_S seconds of simulated time
    /// for CONVERSIONS conversions: the ADC keeps the last two, the rest are
    /// lost; the probe counts them (`probe info`) and restarts its filters.
    #[arg(long, value_name = "EVERY_S:CONVERSIONS")]
    stall: Option<String>,
    /// Stop after this many seconds of wall time.
    #[arg(long)]
    max_seconds: Option<f64>,
}

/// `--stall EVERY_S:CONVERSIONS` at `adc_rate`: conversions between stalls and
/// the conversions each stall lasts.
fn parse_stall(s: &str, adc_rate: f64) -> Result<(u64, u32)> {
    let bad = || {
        anyhow!("--stall '{s}': expected EVERY_S:CONVERSIONS (seconds > 0, conversions 1…1000000)")
    };
    let (every, n) = s.split_once(':').ok_or_else(bad)?;
    let every: f64 = every.trim().parse().map_err(|_| bad())?;
    let n: u32 = n.trim().parse().map_err(|_| bad())?;
    let period = (every * adc_rate).round();
    if !(every.is_finite() && (1.0..1e12).contains(&period) && (1..=1_000_000).contains(&n)) {
        return Err(bad());
    }
    Ok((period as u64, n))
}

/// The store region in a file: NOR rules (erase to `0xFF`, a word written only
/// when erased), and the file replaced after every write and erase.
struct FileFlash {
    path: PathBuf,
    bytes: Vec<u8>,
    /// Held while the emulator runs: a second one on the file is refused.
    _lock: nix::fcntl::Flock<std::fs::File>,
}

/// Why the store's flash failed.
#[derive(Debug)]
enum FileFlashError {
    Flash(mwd_probe::store::MemoryFlashError),
    /// The file could not be written (said on standard error).
    File,
}

impl embedded_storage::nor_flash::NorFlashError for FileFlashError {
    fn kind(&self) -> embedded_storage::nor_flash::NorFlashErrorKind {
        match self {
            FileFlashError::Flash(e) => e.kind(),
            FileFlashError::File => embedded_storage::nor_flash::NorFlashErrorKind::Other,
        }
    }
}

const SECTOR: usize = mwd_probe::store::STORE_SECTOR_SIZE;

impl FileFlash {
    /// The region in `path`, or an erased one when the file does not exist;
    /// held by this emulator alone (a lock on `FILE.lock` beside it: the file
    /// itself is replaced at every write, so a lock on it would not last).
    fn open(path: &std::path::Path) -> Result<Self> {
        let size = mwd_probe::store::STORE_REGION_SIZE;
        let shown = path.display();
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => std::path::Path::new("."),
        };
        if !dir.is_dir() {
            bail!(
                "--flash {shown}: directory {} does not exist",
                dir.display()
            );
        }
        let lock_path = {
            let mut p = path.as_os_str().to_owned();
            p.push(".lock");
            PathBuf::from(p)
        };
        let lock = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .with_context(|| format!("--flash {shown}: cannot open {}", lock_path.display()))?;
        // flock, not std's `File::try_lock`: that is newer than the workspace's MSRV.
        use nix::fcntl::{Flock, FlockArg};
        let lock = match Flock::lock(lock, FlockArg::LockExclusiveNonblock) {
            Ok(l) => l,
            Err((_, nix::errno::Errno::EWOULDBLOCK)) => bail!(
                "--flash {shown}: another emulator is using this flash file (it holds {})",
                lock_path.display()
            ),
            Err((_, e)) => bail!("--flash {shown}: cannot lock {}: {e}", lock_path.display()),
        };
        let bytes = match std::fs::metadata(path) {
            Ok(m) if !m.is_file() => {
                use std::os::unix::fs::FileTypeExt;
                let ft = m.file_type();
                let what = if ft.is_dir() {
                    "a directory"
                } else if ft.is_fifo() {
                    "a FIFO"
                } else if ft.is_socket() {
                    "a socket"
                } else if ft.is_char_device() || ft.is_block_device() {
                    "a device"
                } else {
                    "not a regular file"
                };
                bail!("--flash {shown}: {what}, not a flash file (a regular file this emulator wrote, or none)");
            }
            Ok(m) if m.len() != size as u64 => bail!(
                "--flash {shown}: {} bytes, but a store region is {size} (a file this emulator wrote, or none)",
                m.len()
            ),
            Ok(_) => {
                let b = mwd_calib_cli::input::read_bounded(path, size as u64)
                    .with_context(|| format!("--flash {shown}"))?;
                if b.len() != size {
                    bail!(
                        "--flash {shown}: {} bytes, but a store region is {size} (a file this emulator wrote, or none)",
                        b.len()
                    );
                }
                b
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => vec![0xFF; size],
            Err(e) => bail!("--flash {shown}: {e}"),
        };
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
            _lock: lock,
        })
    }

    fn with<T>(
        &mut self,
        op: impl FnOnce(
            &mut mwd_probe::store::MemoryFlash<'_, SECTOR>,
        ) -> Result<T, mwd_probe::store::MemoryFlashError>,
    ) -> Result<T, FileFlashError> {
        let mut flash = mwd_probe::store::MemoryFlash::<SECTOR>::new(&mut self.bytes).ok_or(
            FileFlashError::Flash(mwd_probe::store::MemoryFlashError::Bounds),
        )?;
        op(&mut flash).map_err(FileFlashError::Flash)
    }

    fn persist(&self) -> Result<(), FileFlashError> {
        mwd_calib_cli::atomic::write_atomic(&self.path, &self.bytes).map_err(|e| {
            eprintln!("mwd-probe-sim: --flash: {e:#}");
            FileFlashError::File
        })
    }
}

impl embedded_storage::nor_flash::ErrorType for FileFlash {
    type Error = FileFlashError;
}

impl embedded_storage::nor_flash::ReadNorFlash for FileFlash {
    const READ_SIZE: usize = 1;
    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        self.with(|f| f.read(offset, bytes))
    }
    fn capacity(&self) -> usize {
        self.bytes.len()
    }
}

impl embedded_storage::nor_flash::NorFlash for FileFlash {
    const WRITE_SIZE: usize = mwd_probe::store::STORE_WRITE_SIZE;
    const ERASE_SIZE: usize = SECTOR;
    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        self.with(|f| f.erase(from, to))?;
        self.persist()
    }
    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        self.with(|f| f.write(offset, bytes))?;
        self.persist()
    }
}

/// Fastest simulation, times real time.
const MAX_SPEED: f64 = 1000.0;
/// Most pipeline samples made up at once after a stall.
const MAX_CATCH_UP: u32 = 100;

fn parse_orientation(s: &str) -> Result<Orientation<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--orientation '{s}': expected inc,azi,hs"))?;
    match v.as_slice() {
        [i, a, h] if (0.0..=180.0).contains(i) && a.is_finite() && h.is_finite() => {
            Ok(Orientation {
                inclination: *i,
                azimuth: *a,
                toolface: *h,
            })
        }
        _ => bail!("--orientation '{s}': expected inc,azi,hs with inc in 0…180"),
    }
}

/// `N` numbers separated by colons, for `flag`.
fn numbers<const N: usize>(flag: &str, s: &str, shape: &str) -> Result<[f64; N]> {
    let v: Vec<f64> = s
        .split(':')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{flag} '{s}': expected {shape}"))?;
    <[f64; N]>::try_from(v).map_err(|_| anyhow!("{flag} '{s}': expected {shape}"))
}

/// The disturbances the flags ask for.
fn disturbance(a: &Args) -> Result<Disturbance> {
    let mut d = Disturbance::none();
    d.seed = a.seed;
    for (flag, list, unit, tones) in [
        (
            "--vibration",
            &a.vibration,
            "HZ:G",
            &mut d.accelerometer.tones,
        ),
        (
            "--pulsation",
            &a.pulsation,
            "HZ:NT",
            &mut d.magnetometer.tones,
        ),
    ] {
        for s in list {
            let [frequency_hz, amplitude] = numbers(flag, s, unit)?;
            tones
                .push(Tone {
                    frequency_hz,
                    amplitude,
                })
                .map_err(|_| {
                    anyhow!(
                        "{flag}: at most {} tones",
                        mwd_probe::sim::vibration::MAX_TONES
                    )
                })?;
        }
    }
    for (flag, value, slot) in [
        (
            "--random-vibration",
            &a.random_vibration,
            &mut d.accelerometer.random,
        ),
        (
            "--random-pulsation",
            &a.random_pulsation,
            &mut d.magnetometer.random,
        ),
    ] {
        if let Some(s) = value {
            let [low_hz, high_hz, rms] = numbers(flag, s, "LOW_HZ:HIGH_HZ:RMS")?;
            *slot = Some(RandomBand {
                low_hz,
                high_hz,
                rms,
            });
        }
    }
    Ok(d)
}

/// Largest `series:` file, bytes (a day at 1 Hz is about 1 MB).
const MAX_SERIES_BYTES: u64 = 16 * 1024 * 1024;

/// `--temp-profile`.
fn temp_profile(spec: &str) -> Result<TemperatureProfile> {
    let flag = |e: &dyn std::fmt::Display| anyhow!("--temp-profile '{spec}': {e}");
    if let Some(path) = spec.strip_prefix("series:") {
        return series(std::path::Path::new(path));
    }
    if let Some(rest) = spec.strip_prefix("ramp:") {
        let v: Vec<f64> = rest
            .split(':')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| flag(&"expected ramp:FROM:TO:RATE (°C, °C, °C per minute)"))?;
        let [from, to, rate] = v[..] else {
            return Err(flag(&"expected ramp:FROM:TO:RATE (°C, °C, °C per minute)"));
        };
        return TemperatureProfile::ramp(from, to, rate).map_err(|e| flag(&e));
    }
    let t: f64 = spec
        .trim()
        .parse()
        .map_err(|_| flag(&"expected a temperature in °C, ramp:FROM:TO:RATE or series:FILE"))?;
    TemperatureProfile::constant(t).map_err(|e| flag(&e))
}

/// A logged temperature series (`t`, `temp` columns), each row checked where it is.
fn series(path: &std::path::Path) -> Result<TemperatureProfile> {
    let bytes = mwd_calib_cli::input::read_bounded(path, MAX_SERIES_BYTES)?;
    let table = mwd_calib::read::csv::Table::parse(path, &bytes, &["t", "temp"])?;
    let mut points: Vec<(f64, f64)> = Vec::with_capacity(table.len());
    for row in table.rows() {
        let t = row.number("t")?;
        let temp = row.number("temp")?;
        if let Some(&(last, _)) = points.last() {
            if t <= last {
                bail!(
                    "{}: {t} s is not after the previous row's {last} s (a series runs forward in time)",
                    row.location("t")
                );
            }
        }
        if TemperatureProfile::constant(temp).is_err() {
            bail!(
                "{}: {temp} °C is not a temperature from {} to {} °C",
                row.location("temp"),
                mwd_probe::sim::oven::MIN_C,
                mwd_probe::sim::oven::MAX_C
            );
        }
        points.push((t, temp));
    }
    if points.is_empty() {
        bail!("{}: no data rows after the header", path.display());
    }
    // The emulator runs until it exits: the series lives as long.
    let points: &'static [(f64, f64)] = Box::leak(points.into_boxed_slice());
    TemperatureProfile::series(points).map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// Set by SIGINT, SIGTERM or SIGHUP: the serve loop stops between requests, so
/// no flash write is cut.
static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn run(a: &Args) -> Result<()> {
    // Installed before any file is written, so it (not the output writer's
    // "no output was written") handles a signal.
    ctrlc::set_handler(|| STOP.store(true, std::sync::atomic::Ordering::SeqCst))
        .context("cannot install the signal handler")?;
    if !(a.rate > 0.0 && a.rate.is_finite() && a.speed > 0.0 && a.speed.is_finite()) {
        bail!("--rate and --speed must be positive");
    }
    // Beyond this a sample period rounds towards zero and the loop could not keep
    // time (at 1e9 it never advanced and never exited).
    if a.speed > MAX_SPEED {
        bail!("--speed {}: at most {MAX_SPEED} times real time", a.speed);
    }
    for (name, v) in [
        ("--accel-noise", a.accel_noise),
        ("--mag-noise", a.mag_noise),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{name} {v}: must be a finite number ≥ 0");
        }
    }
    if a.max_seconds.is_some_and(|m| !(m.is_finite() && m >= 0.0)) {
        bail!("--max-seconds must be a finite number ≥ 0");
    }
    let oven = temp_profile(&a.temp_profile)?;
    // A truth file may drift with temperature ([drift]); the built-in one does not.
    let (truth, drift) = match &a.truth {
        Some(p) => {
            let t = ThermalTruth::read(p)?;
            let plain = t.at(t.model.range.mid());
            (plain, t.drifts.then_some(t.model))
        }
        None => (
            toml::from_str::<Truth>(DEFAULT_TRUTH).context("built-in truth")?,
            None,
        ),
    };
    let field = EarthField {
        gravity: truth.field.gravity,
        b_total: truth.field.b_total_nt,
        dip: truth.field.dip_deg,
    };
    let truth_name = a.truth.as_ref().map_or_else(
        || "the built-in truth".to_string(),
        |p| p.display().to_string(),
    );
    let mut fe = SimulatedFrontEnd::new(&truth.model(), field, a.accel_noise, a.mag_noise, a.seed)
        .map_err(|e| anyhow!("{truth_name}: {e}"))?;
    if let Some(model) = drift {
        // The emulator runs until it exits: the truth lives as long.
        fe.set_thermal_truth(Box::leak(Box::new(model)))
            .map_err(|e| anyhow!("{truth_name}: {e}"))?;
    }
    fe.set_oven(oven);
    fe.check_orientations()
        .map_err(|e| anyhow!("{truth_name}: {e} (at {:.2} °C)", fe.temperature_c()))?;
    fe.orientation = parse_orientation(&a.orientation)?;
    // The probe's configuration lives as long as the emulator.
    let serial: &'static str = Box::leak(a.serial.clone().into_boxed_str());
    let mut config = ProbeConfig::new(concat!("mwd-probe-sim ", env!("CARGO_PKG_VERSION")), true)
        .with_sample_rate(a.rate)
        .with_serial(serial);
    if let Some(p) = &a.trusted_key {
        let key = mwd_calib_cli::signing::read_public_key(p)
            .map_err(|e| anyhow!("--trusted-key: {e}"))?;
        let key = mwd_probe::TrustedKey::from_bytes(&key.key.to_bytes())
            .map_err(|e| anyhow!("--trusted-key {}: {e}", p.display()))?;
        // The configuration's key lives as long as the emulator.
        config = config.with_trusted_key(Some(Box::leak(Box::new(key))));
    }
    if let Some(adc) = a.adc_rate {
        config = config.with_adc_rate(adc);
    }
    let mut store = match &a.flash {
        Some(p) => {
            let flash = FileFlash::open(p)?;
            let region = mwd_probe::store::STORE_REGION_SIZE as u32;
            Some(
                mwd_probe::store::CalibrationStore::new(flash, 0..region)
                    .map_err(|e| anyhow!("--flash {}: {e}", p.display()))?,
            )
        }
        None => None,
    };
    let mut state = PipelineState::new();
    let mut blobs = mwd_probe::BlobBuffers::new();
    let mut server: ProbeServer<FIR_CAPACITY> = ProbeServer::new(&mut state, &mut blobs, &config)
        .map_err(|e| match (e, a.adc_rate) {
        (e @ mwd_probe::ConfigError::Serial { .. }, _) => {
            anyhow!("--serial '{}': {e}", a.serial)
        }
        (e, Some(adc)) => anyhow!("--rate {} --adc-rate {adc}: {e}", a.rate),
        (e, None) => anyhow!("--rate {}: {e}", a.rate),
    })?;
    let adc_rate = config.adc_rate_hz();
    let stall = a
        .stall
        .as_deref()
        .map(|s| parse_stall(s, adc_rate))
        .transpose()?;
    fe.set_acquisition(adc_rate, disturbance(a)?)
        .map_err(|e| anyhow!("--adc-rate {adc_rate}: {e}"))?;
    // Every start of the emulator is a power-on.
    server.set_reset_reason(mwd_hal::link::ResetReason::PowerOn);
    server.set_temperature(fe.read_temperature().ok().flatten());
    if let (Some(store), Some(p)) = (store.as_mut(), &a.flash) {
        let status = server.attach_store(store);
        eprintln!(
            "mwd-probe-sim: store {}: {}",
            p.display(),
            mwd_calib_cli::probe::ops::store_text(status, &a.serial)
        );
    }
    if let Some(p) = &a.cal {
        let bytes = mwd_calib_cli::input::read_bounded(p, mwd_probe::BLOB_CAPACITY as u64)?;
        server
            .load_calibration(&bytes, a.commission)
            .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    }
    // Keep the slave end open so the pty stays up between host connections.
    let (mut port, _slave): (Box<dyn serialport::SerialPort>, Option<serialport::TTYPort>) =
        match &a.port {
            Some(p) => (
                serialport::new(p, a.baud)
                    .timeout(Duration::from_millis(1))
                    .open()
                    .with_context(|| format!("cannot open {p}"))?,
                None,
            ),
            None => {
                let (mut master, slave) =
                    serialport::TTYPort::pair().context("cannot create a pseudo-terminal")?;
                master
                    .set_timeout(Duration::from_millis(1))
                    .context("pty timeout")?;
                let name = slave.name().unwrap_or_default();
                println!("mwd-probe-sim: listening on {name}");
                (Box::new(master), Some(slave))
            }
        };
    std::io::stdout().flush().ok();
    // One conversion per period; the pipeline runs every R of them.
    let period = Duration::from_secs_f64(1.0 / (adc_rate * a.speed));
    let max_catch_up = MAX_CATCH_UP.saturating_mul(server.decimation_factor() as u32);
    let start = Instant::now();
    let mut next_sample = start;
    let mut samples: u64 = 0;
    let mut since_stall: u64 = 0;
    let mut decoder = FrameDecoder::new();
    let mut buf = [0u8; 512];
    let mut frame = [0u8; MAX_WIRE_FRAME_LEN];
    let debug = std::env::var_os("MWD_SIM_DEBUG").is_some();
    // The transmit queue, as on the firmware: whole frames in, drained while the
    // port takes bytes; a frame that does not fit is dropped whole (never
    // half-sent) and counted, and sampling goes on.
    let mut queue: std::collections::VecDeque<u8> = std::collections::VecDeque::new();
    let dropped = std::cell::Cell::new(0u64);
    let mut send = |queue: &mut std::collections::VecDeque<u8>,
                    reserve: usize,
                    msg: &mwd_hal::link::Response| {
        if let Ok(n) = encode_wire_frame(msg, &mut frame) {
            if queue.len() + n + reserve > TX_QUEUE_BYTES {
                let d = dropped.get() + 1;
                dropped.set(d);
                if d == 1 || d.is_multiple_of(1000) {
                    eprintln!("mwd-probe-sim: {d} frames dropped (the host is not reading)");
                }
            } else {
                queue.extend(frame.get(..n).unwrap_or(&[]));
            }
        }
    };
    loop {
        if STOP.load(std::sync::atomic::Ordering::SeqCst) {
            match &a.flash {
                Some(p) => eprintln!(
                    "mwd-probe-sim: stopped by a signal; --flash {} holds every calibration committed",
                    p.display()
                ),
                None => eprintln!("mwd-probe-sim: stopped by a signal"),
            }
            std::process::exit(130);
        }
        if a.max_seconds
            .is_some_and(|m| start.elapsed().as_secs_f64() > m)
        {
            if fe.failures() > 0 {
                eprintln!(
                    "mwd-probe-sim: {} of {samples} conversions could not be simulated and were not sent",
                    fe.failures()
                );
            }
            return Ok(());
        }
        match port.read(&mut buf) {
            Ok(n) => {
                for b in buf.iter().take(n) {
                    let Some(frame) = decoder.feed::<Request>(*b) else {
                        continue;
                    };
                    if debug {
                        match &frame {
                            Ok(req) => eprintln!("mwd-probe-sim: request {:?}", req.command()),
                            Err(e) => eprintln!("mwd-probe-sim: dropped a frame: {e}"),
                        }
                    }
                    let drops = u32::try_from(dropped.get()).unwrap_or(u32::MAX);
                    let resp = server.serve_frame(frame, &mut fe, drops);
                    // What the request made the probe report, then its answer.
                    if let Some(log) = server.take_log() {
                        send(&mut queue, 0, &mwd_hal::link::Response::Log(log));
                    }
                    if let Some(resp) = resp {
                        send(&mut queue, 0, &resp);
                    }
                }
            }
            Err(e) if is_quiet(&e) => {}
            // The host end closed: keep serving (a new host may open the pty).
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
        while !queue.is_empty() {
            let (chunk, _) = queue.as_slices();
            match port.write(chunk) {
                Ok(0) => break,
                Ok(n) => {
                    queue.drain(..n.min(queue.len()));
                }
                Err(_) => break,
            }
        }
        let now = Instant::now();
        // A probe that falls behind drops samples rather than catching up for ever
        // (a stalled host must not stop the wall-clock deadline being seen).
        if now.saturating_duration_since(next_sample) > period * max_catch_up {
            next_sample = now;
        }
        while next_sample <= now {
            next_sample += period;
            samples += 1;
            if let Some((every, length)) = stall {
                since_stall += 1;
                if since_stall >= every {
                    since_stall = 0;
                    // The ADC went on converting; it holds the last two.
                    let made = fe.next_index().wrapping_add(length);
                    let b = Backlog::of(made, fe.next_index(), ADC_BUFFERED_CONVERSIONS);
                    fe.skip(b.missed);
                }
            }
            // The sample (numbered by the ADC's count), then the temperature at
            // its time, then the pipeline.
            let index = fe.next_index();
            let sample = fe.read_sample();
            server.set_temperature(fe.read_temperature().ok().flatten());
            match sample {
                Ok(sample) => {
                    for msg in server
                        .on_numbered_conversion(index, &sample)
                        .iter()
                        .flatten()
                    {
                        send(
                            &mut queue,
                            MAX_WIRE_FRAME_LEN,
                            &mwd_hal::link::Response::from(*msg),
                        );
                    }
                }
                // Reported, not sent: the first, then every 100th.
                Err(e) if fe.failures() % 100 == 1 => eprintln!(
                    "mwd-probe-sim: sample {samples} not sent: {e} ({} failed so far)",
                    fe.failures()
                ),
                Err(_) => {}
            }
        }
    }
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mwd-probe-sim: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
