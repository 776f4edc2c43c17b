//! `mwd-calib filter`: design the probe's FIR low-pass, or run limit filter + FIR
//! over a CSV.

use super::{json_text, positive_finite};
use crate::atomic::{write_atomic, write_output};
use crate::files::Files;
use crate::filter;
use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use mwd_core::filter::{FirSpec, Window, WindowFamily};
use std::path::PathBuf;

/// `mwd-calib filter design|apply`.
#[derive(Debug, Subcommand)]
pub enum FilterCommand {
    /// Design a window-method FIR low-pass and report it (N, delay, attenuation).
    Design(DesignArgs),
    /// Filter columns of a CSV through the probe's limit filter and FIR.
    Apply(ApplyArgs),
}

/// The filter, in the paper's terms (--f0 [--n] [--ct]) or plainly (--taps --cutoff).
#[derive(Debug, Args)]
pub struct FilterSpecArgs {
    /// Sampling rate, Hz.
    #[arg(long = "fs", default_value_t = 20.0, allow_negative_numbers = true)]
    sample_rate: f64,
    /// Data-signal centre frequency f0, Hz (paper design).
    #[arg(long, conflicts_with_all = ["taps", "cutoff"], required_unless_present_any = ["taps", "cutoff"], allow_negative_numbers = true)]
    f0: Option<f64>,
    /// Pass-edge factor n: fp = (1 + n)·f0 (paper design; the paper's example: 0.5).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    n: f64,
    /// Transition coefficient Ct: fs = fp·(1 + Ct) (paper design; the paper's example: 0.8).
    #[arg(long, default_value_t = 0.8, allow_hyphen_values = true)]
    ct: f64,
    /// Window: rectangular, hann, hamming, blackman, kaiser.
    #[arg(long, default_value = "hamming")]
    window: String,
    /// Required stopband attenuation, dB: sets Kaiser's order and β; for the other
    /// windows it is checked against the window's table value (the report gives
    /// what the designed taps reach).
    #[arg(long, allow_negative_numbers = true)]
    attenuation: Option<f64>,
    /// Number of taps (plain design, odd).
    #[arg(long, requires = "cutoff")]
    taps: Option<usize>,
    /// Cutoff, Hz (plain design).
    #[arg(long, requires = "taps", allow_negative_numbers = true)]
    cutoff: Option<f64>,
    /// Kaiser β (plain design with --window kaiser).
    #[arg(long, allow_negative_numbers = true)]
    beta: Option<f64>,
}

impl FilterSpecArgs {
    fn spec(&self) -> Result<FirSpec> {
        let family = filter::window_family(&self.window)?;
        if let (Some(taps), Some(cutoff)) = (self.taps, self.cutoff) {
            let window = match family {
                WindowFamily::Rectangular => Window::Rectangular,
                WindowFamily::Hann => Window::Hann,
                WindowFamily::Hamming => Window::Hamming,
                WindowFamily::Blackman => Window::Blackman,
                WindowFamily::Kaiser => Window::Kaiser {
                    beta: match (self.beta, self.attenuation) {
                        (Some(b), _) => b,
                        (None, Some(a)) => mwd_core::filter::kaiser_beta(a),
                        (None, None) => {
                            bail!("--window kaiser with --taps needs --beta or --attenuation")
                        }
                    },
                },
            };
            return Ok(FirSpec::Plain {
                sample_rate: self.sample_rate,
                taps,
                cutoff,
                window,
            });
        }
        if self.beta.is_some() {
            bail!("--beta applies to a plain design (--taps, --cutoff); a paper design takes --attenuation");
        }
        let f0 = self
            .f0
            .ok_or_else(|| anyhow::anyhow!("give --f0 (paper design) or --taps and --cutoff"))?;
        Ok(FirSpec::Paper {
            sample_rate: self.sample_rate,
            f0,
            n: self.n,
            ct: self.ct,
            window: family,
            attenuation_db: self.attenuation,
        })
    }
}

/// `mwd-calib filter design` arguments.
#[derive(Debug, Args)]
pub struct DesignArgs {
    #[command(flatten)]
    spec: FilterSpecArgs,
    /// Print the design as one JSON object (its `taps` field holds the coefficients).
    #[arg(long)]
    json: bool,
    /// Write the taps as CSV (k,h).
    #[arg(long, value_name = "FILE")]
    taps_csv: Option<PathBuf>,
    /// Write the magnitude response as an SVG plot, band edges marked.
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
}

/// `mwd-calib filter apply` arguments.
#[derive(Debug, Args)]
pub struct ApplyArgs {
    /// The input CSV (header row; `#` comments).
    input: PathBuf,
    /// Output CSV: the input with the filtered columns replaced. Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Columns to filter (default: gx,gy,gz,bx,by,bz).
    #[arg(long, value_delimiter = ',', default_value = "gx,gy,gz,bx,by,bz")]
    columns: Vec<String>,
    #[command(flatten)]
    spec: FilterSpecArgs,
    /// Limit filter: allowed sample-to-sample deviation for every filtered column,
    /// in the column's unit. Without any --max-step the limit filter is off.
    #[arg(long, allow_negative_numbers = true)]
    max_step: Option<f64>,
    /// Limit-filter deviation for gx, gy, gz (overrides --max-step).
    #[arg(long, allow_negative_numbers = true)]
    max_step_g: Option<f64>,
    /// Limit-filter deviation for bx, by, bz (overrides --max-step).
    #[arg(long, allow_negative_numbers = true)]
    max_step_b: Option<f64>,
    /// Consecutive consistent rejections after which the limit filter accepts a new
    /// level (0: never).
    #[arg(long, default_value_t = 5)]
    reacquire: u16,
}

/// An `--attenuation` asked for is what the taps must reach, measured from them,
/// not only what the window's table promises.
fn check_reached(spec: &FilterSpecArgs, report: &filter::DesignReport) -> Result<()> {
    let Some(asked) = spec.attenuation else {
        return Ok(());
    };
    match report.measured_attenuation_db {
        Some(m) if m >= asked => Ok(()),
        Some(m) => bail!(
            "--attenuation {asked}: the designed taps reach {m:.2} dB (the window's table promises {:.1} dB); ask for less, or use --window kaiser",
            report.predicted_attenuation_db
        ),
        None => bail!(
            "--attenuation {asked}: with {} taps the filter has no stopband below Nyquist",
            report.num_taps
        ),
    }
}

fn design(a: &DesignArgs) -> Result<()> {
    Files::new()
        .output_opt("--taps-csv", a.taps_csv.as_deref())
        .output_opt("--plot", a.plot.as_deref())
        .check()?;
    let (plan, report) = filter::design(&a.spec.spec()?)?;
    check_reached(&a.spec, &report)?;
    if let Some(path) = &a.taps_csv {
        write_atomic(path, filter::taps_csv(&report.taps).as_bytes())?;
    }
    if let Some(path) = &a.plot {
        write_atomic(path, filter::response_svg(&plan, &report.taps)?.as_bytes())?;
    }
    let text = if a.json {
        json_text(&report)?
    } else {
        filter::design_text(&plan, &report)
    };
    write_output(None, text.as_bytes())
}

fn apply(a: &ApplyArgs) -> Result<()> {
    let columns: Vec<String> = a
        .columns
        .iter()
        .map(|c| c.trim().to_ascii_lowercase())
        .collect();
    for (n, v) in [
        ("max-step", a.max_step),
        ("max-step-g", a.max_step_g),
        ("max-step-b", a.max_step_b),
    ] {
        if let Some(v) = v {
            positive_finite(n, v)?;
        }
    }
    let (plan, report) = filter::design(&a.spec.spec()?)?;
    check_reached(&a.spec, &report)?;
    Files::new()
        .input("the input file", &a.input)
        .output_opt("--output", a.output.as_deref())
        .check()?;
    let table = filter::read_table(&a.input, &columns)?;
    if let Some(w) = filter::sampling_warning(&table, plan.sample_rate) {
        eprintln!("mwd-calib: warning: {w}");
    }
    let limits = filter::ApplyLimits {
        all: a.max_step,
        gravity: a.max_step_g,
        field: a.max_step_b,
        reacquire_after: a.reacquire,
    };
    let (csv, held) = filter::apply(&table, &columns, &plan, &limits)?;
    write_output(a.output.as_deref(), csv.as_bytes())?;
    let held: Vec<String> = held.iter().map(|(c, n)| format!("{c} {n}")).collect();
    eprintln!(
        "filtered {} rows: {}-tap {} FIR (delay {} samples, {:.3} s); samples held by the limit filter: {}",
        table.len(),
        plan.taps,
        plan.window.name(),
        plan.delay_samples(),
        plan.delay_seconds(),
        held.join(", ")
    );
    Ok(())
}

/// Runs `mwd-calib filter …`.
pub fn run(c: &FilterCommand) -> Result<()> {
    match c {
        FilterCommand::Design(a) => design(a),
        FilterCommand::Apply(a) => apply(a),
    }
}
