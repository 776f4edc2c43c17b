//! `mwd-calib probe`: talk to a probe (or mwd-probe-sim) over a serial port.

use super::positive_finite;
use crate::atomic::{write_atomic, write_output};
use anyhow::Result;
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
    /// Show the probe's firmware, calibration and settings.
    Info,
    /// Load a coefficient blob into the probe (verified first, read back after).
    Upload {
        /// The blob.
        blob: PathBuf,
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
        #[arg(long, requires = "dip")]
        field_total: Option<f32>,
        /// Local dip, degrees, for the probe's QC of dip (with --field-total).
        #[arg(long, allow_hyphen_values = true, requires = "field_total")]
        dip: Option<f32>,
        /// Output file for --csv.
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
        #[arg(long)]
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
    /// Move a simulated probe's stand (mwd-probe-sim only).
    Orient {
        /// Inclination, degrees.
        #[arg(long)]
        inc: f64,
        /// Magnetic azimuth, degrees.
        #[arg(long, allow_hyphen_values = true)]
        azi: f64,
        /// High-side toolface, degrees.
        #[arg(long, allow_hyphen_values = true)]
        hs: f64,
    },
}

/// Runs `mwd-calib probe …`.
pub fn run(a: &ProbeArgs) -> Result<()> {
    use crate::probe_cmd as p;
    let mut link = crate::probe_link::HostLink::open(
        &a.port,
        a.baud,
        std::time::Duration::from_millis(a.timeout_ms),
        a.attempts,
    )?;
    let text = match &a.action {
        ProbeAction::Info => p::info(&mut link)?,
        ProbeAction::Upload { blob } => p::upload(&mut link, blob)?,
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
                p::set_reference(&mut link, b_total, dip)?;
            }
            let out = p::stream(&mut link, *count, *decimation, *csv, *settled)?;
            if *csv {
                write_output(output.as_deref(), out.as_bytes())?;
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
            positive_finite("field-total", *field_total)?;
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
