//! `mwd-calib probe`: talk to a probe (or mwd-probe-sim) over a serial port.

use super::{angle, reference_field};
use crate::atomic::{write_atomic, write_output};
use crate::files::Files;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// `mwd-calib probe …`: the serial link and what to do over it.
#[derive(Debug, Args)]
pub struct ProbeArgs {
    /// Serial device (e.g. /dev/ttyUSB0, or the path mwd-probe-sim prints).
    #[arg(long, env = "MWD_PORT")]
    port: String,
    /// Baud rate.
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// How long to wait for each answer, ms.
    #[arg(long, default_value_t = 1000)]
    timeout_ms: u64,
    /// How many times to send a request before giving up.
    #[arg(long, default_value_t = 3)]
    attempts: u32,
    #[command(subcommand)]
    action: ProbeAction,
}

/// What to do with the probe.
#[derive(Debug, Subcommand)]
pub enum ProbeAction {
    /// Show the probe's firmware, serial, calibration, temperature and settings.
    Info,
    /// Load a coefficient blob into the probe (verified and checked against the
    /// probe's serial first, sent in chunks, read back after).
    Upload {
        /// The blob.
        blob: PathBuf,
        /// Commissioning: load a blob fitted under another probe id (the probe
        /// records it, `probe info` shows it).
        #[arg(long)]
        commission: bool,
    },
    /// Save the probe's coefficient blob.
    Download {
        /// Where to write it (atomically).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Print live corrected surveys.
    Stream {
        /// Stop after this many surveys.
        #[arg(long, default_value_t = 20)]
        count: usize,
        /// One survey per this many samples.
        #[arg(long, default_value_t = 1)]
        decimation: u16,
        /// CSV instead of text (to standard output, or -o).
        #[arg(long)]
        csv: bool,
        /// Skip surveys taken before the filters settled.
        #[arg(long)]
        settled: bool,
        /// Local total field, nT, for the probe's QC of Btotal (with --dip).
        #[arg(long, requires = "dip", allow_negative_numbers = true)]
        field_total: Option<f32>,
        /// Local dip, degrees, for the probe's QC of dip (with --field-total).
        #[arg(long, allow_hyphen_values = true, requires = "field_total")]
        dip: Option<f32>,
        /// Output file for --csv. The stream is a log, not an atomic artifact: it
        /// is written directly and flushed after each survey, so an interrupt
        /// keeps every survey received.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Record a stand run position by position into a stand CSV for `fit`.
    Capture {
        /// Stand design: standard-24, table1, or a CSV file of inc,azi,hs.
        #[arg(long, default_value = "standard-24")]
        design: String,
        /// Samples recorded per position.
        #[arg(long, default_value_t = 10)]
        samples: usize,
        /// Samples discarded after each move.
        #[arg(long, default_value_t = 5)]
        settle: usize,
        /// Reference total field, nT.
        #[arg(long, allow_negative_numbers = true)]
        field_total: f64,
        /// Reference dip, degrees.
        #[arg(long, allow_hyphen_values = true)]
        dip: f64,
        /// Declination, degrees.
        #[arg(long, allow_hyphen_values = true)]
        declination: Option<f64>,
        /// Move a simulated probe's stand by command instead of prompting.
        #[arg(long)]
        auto_stand: bool,
        /// The stand CSV to write (atomically).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Set a simulated probe's oven: go to a temperature and hold it, at once or at
    /// a rate from the oven's temperature now (mwd-probe-sim and the QEMU firmware
    /// only).
    Oven {
        /// Target temperature, °C.
        #[arg(long, allow_negative_numbers = true)]
        temp: f64,
        /// How fast to get there, °C per minute (0, the default: at once).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        rate: f64,
    },
    /// Move a simulated probe's stand (mwd-probe-sim and the QEMU firmware only).
    Orient {
        /// Inclination, degrees.
        #[arg(long, allow_negative_numbers = true)]
        inc: f64,
        /// Magnetic azimuth, degrees.
        #[arg(long, allow_hyphen_values = true)]
        azi: f64,
        /// High-side toolface, degrees.
        #[arg(long, allow_hyphen_values = true)]
        hs: f64,
    },
}

/// Checks an action's arguments and outputs before the port is opened, so a bad
/// flag or a missing output folder is refused before any talk with the probe.
fn check(action: &ProbeAction) -> Result<()> {
    match action {
        ProbeAction::Info => {}
        ProbeAction::Upload { blob, .. } => {
            crate::probe::ops::uploadable(blob)?;
        }
        ProbeAction::Oven { temp, rate } => {
            use mwd_probe::server::{
                MAX_OVEN_RATE_C_PER_MIN, MAX_TEMPERATURE_C, MIN_TEMPERATURE_C,
            };
            // Compared as the link carries it (f32): −273.15 as f64 is below the
            // f32 bound's widened value.
            if !temp.is_finite()
                || !(MIN_TEMPERATURE_C..=MAX_TEMPERATURE_C).contains(&(*temp as f32))
            {
                bail!(
                    "--temp {temp}: must be a temperature from {MIN_TEMPERATURE_C} to {MAX_TEMPERATURE_C} °C"
                );
            }
            if !(rate.is_finite() && rate.abs() <= f64::from(MAX_OVEN_RATE_C_PER_MIN)) {
                bail!("--rate {rate}: must be a finite number of at most ±{MAX_OVEN_RATE_C_PER_MIN} °C per minute");
            }
        }
        ProbeAction::Download { output } => Files::new().output("--output", output).check()?,
        ProbeAction::Orient { inc, azi, hs } => {
            // The probe takes 0…180 (an inclination), and would refuse the rest
            // without naming the flag.
            if !(0.0..=180.0).contains(inc) {
                bail!("--inc {inc}: an inclination is 0…180°");
            }
            angle("azi", *azi, 360.0)?;
            angle("hs", *hs, 360.0)?;
        }
        ProbeAction::Stream {
            field_total,
            dip,
            csv,
            output,
            count,
            decimation,
            ..
        } => {
            reference_field(1.0, field_total.map(f64::from), dip.map(f64::from))?;
            if *count == 0 {
                bail!("--count 0: ask for at least one survey");
            }
            if *decimation == 0 {
                bail!("--decimation 0: one survey per 1 or more samples");
            }
            if let Some(o) = output
                .as_deref()
                .filter(|o| *o != std::path::Path::new("-"))
            {
                if !*csv {
                    bail!("-o applies to --csv");
                }
                Files::new().output("--output", o).check()?;
            }
        }
        ProbeAction::Capture {
            design,
            samples,
            field_total,
            dip,
            declination,
            output,
            ..
        } => {
            reference_field(1.0, Some(*field_total), Some(*dip))?;
            if let Some(d) = declination {
                angle("declination", *d, 180.0)?;
            }
            if *samples == 0 {
                bail!("--samples must be at least 1");
            }
            let file = std::path::Path::new(design);
            Files::new()
                .input_opt("--design", file.exists().then_some(file))
                .output("--output", output)
                .check()?;
            super::design(design)?;
        }
    }
    Ok(())
}

/// Runs `mwd-calib probe …`.
pub fn run(a: &ProbeArgs) -> Result<()> {
    use crate::probe::ops as p;
    // An hour: beyond it a wait is a hang, not a timeout.
    if a.timeout_ms > 3_600_000 {
        bail!("--timeout-ms {}: at most 3600000 (an hour)", a.timeout_ms);
    }
    check(&a.action)?;
    let mut link = crate::probe::link::HostLink::open(
        &a.port,
        a.baud,
        std::time::Duration::from_millis(a.timeout_ms),
        a.attempts,
    )?;
    let text = match &a.action {
        ProbeAction::Info => p::info(&mut link)?,
        ProbeAction::Upload { blob, commission } => p::upload(&mut link, blob, *commission)?,
        ProbeAction::Oven { temp, rate } => {
            p::oven(&mut link, *temp, *rate)?;
            if *rate == 0.0 {
                format!("set the simulated oven to {temp} °C\n")
            } else {
                format!("set the simulated oven to {temp} °C, moving {rate} °C per minute\n")
            }
        }
        ProbeAction::Download { output } => p::download(&mut link, output)?,
        ProbeAction::Orient { inc, azi, hs } => {
            p::orient(&mut link, *inc, *azi, *hs)?;
            format!("moved the simulated stand to INC {inc}° AZ {azi}° HS {hs}°\n")
        }
        ProbeAction::Stream {
            count,
            decimation,
            csv,
            settled,
            field_total,
            dip,
            output,
        } => {
            if let (Some(b_total), Some(dip)) = (*field_total, *dip) {
                // Refused rather than ignored, as `survey --cal` does.
                if let Some(c) = p::probe_info(&mut link)?
                    .calibration
                    .filter(|c| c.accelerometer_only)
                {
                    anyhow::bail!(
                        "--field-total/--dip: the probe's calibration (probe id '{}') is accelerometer-only: it measures no |B| or dip to check against a reference; stream without them",
                        c.probe_id
                    );
                }
                p::set_reference(&mut link, b_total, dip)?;
            }
            // A log, not an artifact: written straight to the file (flushed per
            // survey), so an interrupt keeps what arrived.
            match output
                .as_deref()
                .filter(|o| *o != std::path::Path::new("-"))
            {
                Some(o) => {
                    let mut f = std::fs::File::create(o)
                        .with_context(|| format!("{}: cannot create", o.display()))?;
                    p::stream(&mut link, *count, *decimation, *csv, *settled, &mut f)?;
                }
                None => {
                    let mut so = std::io::stdout();
                    p::stream(&mut link, *count, *decimation, *csv, *settled, &mut so)?;
                }
            }
            String::new()
        }
        ProbeAction::Capture {
            design,
            samples,
            settle,
            field_total,
            dip,
            declination,
            auto_stand,
            output,
        } => {
            let d = super::design(design)?;
            let field = p::CaptureField {
                b_total: *field_total,
                dip: *dip,
                declination: *declination,
            };
            let csv = p::capture(&mut link, &d, *samples, *settle, *auto_stand, field)?;
            write_atomic(output, csv.as_bytes())?;
            format!(
                "wrote {} ({} positions × {samples} samples)\n",
                output.display(),
                d.len()
            )
        }
    };
    if link.stats.rejected > 0 {
        eprintln!(
            "mwd-calib: link: {} frames accepted, {} rejected",
            link.stats.accepted, link.stats.rejected
        );
    }
    write_output(None, text.as_bytes())
}
