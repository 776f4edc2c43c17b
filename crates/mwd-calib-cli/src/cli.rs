//! Command-line interface: the top-level parser and the dispatch to one module per
//! subcommand in [`crate::cmd`].

use crate::cmd;
use anyhow::Result;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Calibration and survey tool for MWD directional probes.
#[derive(Debug, Parser)]
#[command(name = "mwd-calib", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Compute surveys (INC, AZ, toolface, Gtotal, Btotal, dip, QC) from a raw CSV
    /// with columns gx,gy,gz,bx,by,bz (optional t, temp, id).
    Survey(cmd::survey::SurveyArgs),
    /// Fit a probe's corrections from a stand CSV; write the coefficient blob and a
    /// before/after report.
    Fit(Box<cmd::fit::FitArgs>),
    /// Make a stand CSV from a sensor-error truth, a stand design and noise levels.
    Simulate(cmd::simulate::SimulateArgs),
    /// Multi-station analysis (or short collar) of a raw downhole survey CSV:
    /// fitted magnetometer corrections and surveys with QC before and after.
    Msa(Box<cmd::msa::MsaArgs>),
    /// Make the survey CSV of a simulated well with drill-string interference.
    SimulateWell(cmd::simulate_well::SimulateWellArgs),
    /// Field (roll) calibration from shots at unknown orientations: fit the
    /// corrections, report the shots before and after, write the blob.
    FieldCal(Box<cmd::field_cal::FieldCalArgs>),
    /// Make a shots CSV for field-cal from a sensor-error truth.
    SimulateShots(cmd::simulate_shots::SimulateShotsArgs),
    /// Talk to a probe (or mwd-probe-sim) over a serial port.
    Probe(cmd::probe::ProbeArgs),
    /// Print the contents of a coefficient blob.
    Inspect(cmd::inspect::InspectArgs),
    /// Design the probe's FIR low-pass, or run limit filter + FIR over a CSV.
    #[command(subcommand)]
    Filter(cmd::filter::FilterCommand),
    /// Build a coefficient blob from its JSON form (as `inspect --json` prints it).
    Pack(cmd::pack::PackArgs),
    /// Render a saved JSON certificate (`fit --certificate-json`) as HTML or PDF.
    Certificate(cmd::certificate::CertificateArgs),
    /// Calibration records: add certificates to a fleet's SQLite file, list them,
    /// draw one probe's trend.
    Records(cmd::records::RecordsArgs),
    /// Signing keys for calibrations: a calibration shop's Ed25519 key pair.
    #[command(subcommand)]
    Key(cmd::key::KeyCommand),
    /// Sign a coefficient blob with the shop's key.
    Sign(cmd::sign::SignArgs),
}

/// Runs the tool with the given arguments.
pub fn run(cli: Cli) -> Result<()> {
    match &cli.command {
        Command::Survey(a) => cmd::survey::run(a),
        Command::Fit(a) => cmd::fit::run(a),
        Command::Probe(a) => cmd::probe::run(a),
        Command::Simulate(a) => cmd::simulate::run_with_temps(a),
        Command::Msa(a) => cmd::msa::run(a),
        Command::SimulateWell(a) => cmd::simulate_well::run(a),
        Command::FieldCal(a) => cmd::field_cal::run(a),
        Command::SimulateShots(a) => cmd::simulate_shots::run(a),
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Filter(c) => cmd::filter::run(c),
        Command::Pack(a) => cmd::pack::run(a),
        Command::Certificate(a) => cmd::certificate::run(a),
        Command::Records(a) => cmd::records::run(a),
        Command::Key(c) => cmd::key::run(c),
        Command::Sign(a) => cmd::sign::run(a),
    }
}

/// True when `e` is standard output's reader having gone away: an `EPIPE`,
/// possibly wrapped by the csv writer (whose error keeps it only as text).
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            || c.to_string().ends_with("Broken pipe (os error 32)")
    })
}

/// A flag given a negative number it cannot take (a count, or a flag that reads a
/// leading `-` as another flag) is a bad value, exit 1 as every other bad value,
/// named with the flag; anything else is clap's own usage error (exit 2) or help.
fn clap_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    let is_negative = |s: &str| {
        s.len() > 1 && s.starts_with('-') && s.get(1..).is_some_and(|n| n.parse::<f64>().is_ok())
    };
    if matches!(
        e.kind(),
        ErrorKind::UnknownArgument | ErrorKind::ValueValidation | ErrorKind::InvalidValue
    ) {
        let text = e.to_string();
        let args: Vec<String> = std::env::args().collect();
        let given = args.iter().enumerate().find_map(|(i, a)| {
            let (flag, value) = match a.split_once('=') {
                Some((f, v)) if f.starts_with("--") => (f.to_string(), v.to_string()),
                _ => (args.get(i.checked_sub(1)?)?.clone(), a.clone()),
            };
            (flag.starts_with('-') && is_negative(&value) && text.contains(&format!("'{value}'")))
                .then_some((flag, value))
        });
        if let Some((flag, value)) = given {
            eprintln!("mwd-calib: error: {flag} {value}: must not be negative");
            return ExitCode::FAILURE;
        }
    }
    let _ = e.print();
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => ExitCode::SUCCESS,
        _ => ExitCode::from(2),
    }
}

/// The binary's entry point: errors go to standard error with exit status 1 (a
/// closed standard output ends the command quietly, status 0; `records trend`
/// exits 3 when it finds jumps).
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_error(e),
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of standard output went away (`mwd-calib survey … | head`):
        // nothing is wrong with the input, and there is no one left to tell.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<cmd::records::JumpsFound>().is_some() => {
            eprintln!("mwd-calib: {e}");
            ExitCode::from(cmd::records::JUMPS_FOUND_EXIT)
        }
        Err(e) => {
            eprintln!("mwd-calib: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
