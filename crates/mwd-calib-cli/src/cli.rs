//! Command-line interface.

use crate::atomic::{write_atomic, write_output};
use crate::calfile::{format_time, CalibrationDoc, LoadedBlob};
use crate::filter_cmd;
use crate::survey_cmd::{self, SurveySettings};
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use mwd_core::filter::{FirSpec, Window, WindowFamily};
use mwd_core::{AzimuthReference, QcLimits, ReferenceField, TriadModel};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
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
    Survey(SurveyArgs),
    /// Fit a probe's corrections from a stand CSV; write the coefficient blob and a
    /// before/after report.
    Fit(FitArgs),
    /// Make a stand CSV from a sensor-error truth, a stand design and noise levels.
    Simulate(SimulateArgs),
    /// Talk to a probe (or mwd-probe-sim) over a serial port.
    Probe(ProbeArgs),
    /// Print the contents of a coefficient blob.
    Inspect {
        /// The blob (*.cal).
        blob: PathBuf,
        /// Print JSON (the form `pack` reads) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Design the probe's FIR low-pass, or run limit filter + FIR over a CSV.
    #[command(subcommand)]
    Filter(FilterCommand),
    /// Build a coefficient blob from its JSON form (as `inspect --json` prints it).
    Pack {
        /// The JSON calibration.
        json: PathBuf,
        /// The blob to write.
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Debug, Args)]
struct FitArgs {
    /// The stand CSV (pos,inc,azi,hs,gx,gy,gz,bx,by,bz; optional temp).
    input: PathBuf,
    /// The blob to write (default: the input with extension .cal). Written
    /// atomically, and only when the fit succeeds and meets the spec.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Linearization polynomial order, 1…3.
    #[arg(long, default_value_t = 1)]
    order: usize,
    /// `refined` (the paper's Q1 + Q2, then a joint least-squares refinement) or
    /// `paper` (Q1 + Q2 only).
    #[arg(long, default_value = "refined", value_parser = ["refined", "paper"])]
    method: String,
    /// Reference total field, nT (overrides `# field_total_nt`).
    #[arg(long)]
    field_total: Option<f64>,
    /// Reference dip, degrees (overrides `# dip_deg`).
    #[arg(long, allow_hyphen_values = true)]
    dip: Option<f64>,
    /// Declination, degrees (overrides `# declination_deg`).
    #[arg(long, allow_hyphen_values = true)]
    declination: Option<f64>,
    /// Probe id for the blob (default: `# probe`, else the file name).
    #[arg(long)]
    probe_id: Option<String>,
    /// Fit time for the blob, RFC 3339 (default: now).
    #[arg(long)]
    fit_time: Option<String>,
    /// Allowed |ΔINC| after correction, degrees.
    #[arg(long, default_value_t = 0.1)]
    spec_inc: f64,
    /// Allowed |ΔAZ| after correction, degrees.
    #[arg(long, default_value_t = 1.0)]
    spec_azi: f64,
    /// Write the blob even when the fit misses the spec.
    #[arg(long)]
    force: bool,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Write a before/after error plot per position (SVG).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// Nelder–Mead iteration limit per stage.
    #[arg(long, default_value_t = 20_000)]
    max_iters: u64,
    /// Stand dial error, degrees (weights angle residuals in the refinement).
    #[arg(long, default_value_t = 0.02)]
    dial_sigma: f64,
    /// Accelerometer noise of a position mean, g (weights magnitude residuals).
    #[arg(long, default_value_t = 1e-4)]
    accel_sigma: f64,
    /// Magnetometer noise of a position mean, nT.
    #[arg(long, default_value_t = 20.0)]
    mag_sigma: f64,
}

#[derive(Debug, Args)]
struct ProbeArgs {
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

#[derive(Debug, Subcommand)]
enum ProbeAction {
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

fn probe_cmd(a: &ProbeArgs) -> Result<()> {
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
            let d = if std::path::Path::new(design).is_file() {
                crate::simulate::design_file(std::path::Path::new(design))?
            } else {
                crate::simulate::named_design(design)?
            };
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

#[derive(Debug, Args)]
struct SimulateArgs {
    /// The sensor-error truth (TOML or JSON; see fixtures/table1-truth.toml).
    #[arg(long)]
    truth: PathBuf,
    /// A named stand design (standard-24, table1) or a CSV file with inc,azi,hs.
    #[arg(long, default_value = "standard-24")]
    design: String,
    /// Samples per position.
    #[arg(long, default_value_t = 10)]
    samples: usize,
    /// Accelerometer noise per sample and axis, g (1σ).
    #[arg(long, default_value_t = 1e-4)]
    accel_noise: f64,
    /// Magnetometer noise per sample and axis, nT (1σ).
    #[arg(long, default_value_t = 20.0)]
    mag_noise: f64,
    /// Stand dial error per angle and position, degrees (1σ).
    #[arg(long, default_value_t = 0.02)]
    dial_noise: f64,
    /// Random seed (the same seed gives the same file).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output stand CSV (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

fn positive_finite(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        bail!("--{name} must be a positive finite number, got {v}")
    }
}

fn fit_cmd(a: &FitArgs) -> Result<()> {
    for (n, v) in [
        ("spec-inc", a.spec_inc),
        ("spec-azi", a.spec_azi),
        ("dial-sigma", a.dial_sigma),
        ("accel-sigma", a.accel_sigma),
        ("mag-sigma", a.mag_sigma),
    ] {
        positive_finite(n, v)?;
    }
    if let Some(v) = a.field_total {
        positive_finite("field-total", v)?;
    }
    let fit_time = match &a.fit_time {
        Some(t) => {
            let t = time::OffsetDateTime::parse(t, &time::format_description::well_known::Rfc3339)
                .map_err(|e| anyhow::anyhow!("--fit-time '{t}' is not an RFC 3339 time: {e}"))?;
            u64::try_from(t.unix_timestamp())
                .map_err(|_| anyhow::anyhow!("--fit-time is before 1970"))?
        }
        None => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
    };
    let stand = crate::stand::read(
        &a.input,
        crate::stand::FieldOverrides {
            b_total: a.field_total,
            dip: a.dip,
            declination: a.declination,
        },
    )?;
    let probe_id = a
        .probe_id
        .clone()
        .or_else(|| stand.probe.clone())
        .or_else(|| {
            a.input
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "probe".into());
    let opts = crate::fit::FitOptions {
        order: a.order,
        paper_only: a.method == "paper",
        max_iters: a.max_iters,
        dial_sigma_deg: a.dial_sigma,
        accel_sigma_g: a.accel_sigma,
        mag_sigma_nt: a.mag_sigma,
    };
    let fit = crate::fit::fit(&stand, &opts)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.input.display()))?;
    let spec = crate::fit_report::Spec {
        inc_deg: a.spec_inc,
        azi_deg: a.spec_azi,
    };
    let report = crate::fit_report::build(
        &a.input.display().to_string(),
        &probe_id,
        &stand,
        &fit,
        a.order,
        opts.paper_only,
        spec,
    );
    let cal = mwd_core::blob::Calibration::new(&probe_id, fit_time, fit.model())
        .map_err(|e| anyhow::anyhow!("cannot make the blob: {e}"))?;
    let bytes = cal
        .to_bytes()
        .map_err(|e| anyhow::anyhow!("cannot make the blob: {e}"))?;
    let text = if a.json {
        let mut j = serde_json::to_string_pretty(&report).context("cannot format JSON")?;
        j.push('\n');
        j
    } else {
        crate::fit_report::text(&report)
    };
    write_output(None, text.as_bytes())?;
    if let Some(path) = &a.plot {
        write_atomic(path, crate::fit_report::plot(&report)?.as_bytes())?;
    }
    let out = a
        .output
        .clone()
        .unwrap_or_else(|| a.input.with_extension("cal"));
    if !report.summary.pass && !a.force {
        bail!(
            "the fit misses the spec (max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°); {} not written (use --force to write it anyway)",
            report.summary.inc_after.max_abs,
            report.summary.azi_after.max_abs,
            out.display()
        );
    }
    write_atomic(&out, &bytes)?;
    eprintln!(
        "wrote {} ({} bytes, probe {probe_id})",
        out.display(),
        bytes.len()
    );
    Ok(())
}

fn simulate_cmd(a: &SimulateArgs) -> Result<()> {
    let truth = crate::truth::Truth::read(&a.truth)?;
    let design = if std::path::Path::new(&a.design).is_file() {
        crate::simulate::design_file(std::path::Path::new(&a.design))?
    } else {
        crate::simulate::named_design(&a.design)?
    };
    let noise = crate::simulate::Noise {
        accel_g: a.accel_noise,
        mag_nt: a.mag_noise,
        dial_deg: a.dial_noise,
    };
    let sim = crate::simulate::simulate(&truth, &design, noise, a.samples, a.seed)?;
    let notes = vec![
        format!(
            "simulated by mwd-calib simulate --truth {} --design {} --samples {} --accel-noise {} --mag-noise {} --dial-noise {} --seed {}",
            a.truth.display(),
            a.design,
            a.samples,
            a.accel_noise,
            a.mag_noise,
            a.dial_noise,
            a.seed
        ),
    ];
    let csv = crate::simulate::to_stand_csv(&truth, &sim, &notes);
    write_output(a.output.as_deref(), csv.as_bytes())
}

#[derive(Debug, Subcommand)]
enum FilterCommand {
    /// Design a window-method FIR low-pass and report it (N, delay, attenuation).
    Design(DesignArgs),
    /// Filter columns of a CSV through the probe's limit filter and FIR.
    Apply(ApplyArgs),
}

/// The filter, in the paper's terms (--f0 [--n] [--ct]) or plainly (--taps --cutoff).
#[derive(Debug, Args)]
struct FilterSpecArgs {
    /// Sampling rate, Hz.
    #[arg(long = "fs", default_value_t = 20.0)]
    sample_rate: f64,
    /// Data-signal centre frequency f0, Hz (paper design).
    #[arg(long, conflicts_with_all = ["taps", "cutoff"], required_unless_present_any = ["taps", "cutoff"])]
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
    /// Required stopband attenuation, dB (sets Kaiser's order and β; checked for the others).
    #[arg(long)]
    attenuation: Option<f64>,
    /// Number of taps (plain design, odd).
    #[arg(long, requires = "cutoff")]
    taps: Option<usize>,
    /// Cutoff, Hz (plain design).
    #[arg(long, requires = "taps")]
    cutoff: Option<f64>,
    /// Kaiser β (plain design with --window kaiser).
    #[arg(long)]
    beta: Option<f64>,
}

impl FilterSpecArgs {
    fn spec(&self) -> Result<FirSpec> {
        let family = filter_cmd::window_family(&self.window)?;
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

#[derive(Debug, Args)]
struct DesignArgs {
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

#[derive(Debug, Args)]
struct ApplyArgs {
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
    #[arg(long)]
    max_step: Option<f64>,
    /// Limit-filter deviation for gx, gy, gz (overrides --max-step).
    #[arg(long)]
    max_step_g: Option<f64>,
    /// Limit-filter deviation for bx, by, bz (overrides --max-step).
    #[arg(long)]
    max_step_b: Option<f64>,
    /// Consecutive consistent rejections after which the limit filter accepts a new
    /// level (0: never).
    #[arg(long, default_value_t = 5)]
    reacquire: u16,
}

fn filter_design(a: &DesignArgs) -> Result<()> {
    let (plan, report) = filter_cmd::design(&a.spec.spec()?)?;
    if let Some(path) = &a.taps_csv {
        write_atomic(path, filter_cmd::taps_csv(&report.taps).as_bytes())?;
    }
    if let Some(path) = &a.plot {
        write_atomic(
            path,
            filter_cmd::response_svg(&plan, &report.taps)?.as_bytes(),
        )?;
    }
    let text = if a.json {
        let mut j = serde_json::to_string_pretty(&report).context("cannot format JSON")?;
        j.push('\n');
        j
    } else {
        filter_cmd::design_text(&plan, &report)
    };
    write_output(None, text.as_bytes())
}

fn filter_apply(a: &ApplyArgs) -> Result<()> {
    let columns: Vec<String> = a
        .columns
        .iter()
        .map(|c| c.trim().to_ascii_lowercase())
        .collect();
    let (plan, _) = filter_cmd::design(&a.spec.spec()?)?;
    let table = filter_cmd::read_table(&a.input, &columns)?;
    if let Some(w) = filter_cmd::sampling_warning(&table, plan.sample_rate) {
        eprintln!("mwd-calib: warning: {w}");
    }
    let limits = filter_cmd::ApplyLimits {
        all: a.max_step,
        gravity: a.max_step_g,
        field: a.max_step_b,
        reacquire_after: a.reacquire,
    };
    let (csv, held) = filter_cmd::apply(&table, &columns, &plan, &limits)?;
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

#[derive(Debug, Args)]
struct SurveyArgs {
    /// The raw survey CSV.
    input: PathBuf,
    /// Correct the readings with this coefficient blob; without it the columns are
    /// taken as already in g and nT.
    #[arg(long)]
    cal: Option<PathBuf>,
    /// Output file (default: standard output). Written atomically.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Write JSON instead of CSV.
    #[arg(long)]
    json: bool,
    /// Reference gravity in the accelerometer's unit (1 for g, 9.80665 for m/s²).
    #[arg(long, default_value_t = 1.0)]
    gravity: f64,
    /// Reference total field, nT: enables the Btotal check.
    #[arg(long)]
    field_total: Option<f64>,
    /// Reference dip, degrees: enables the dip check.
    #[arg(long)]
    dip: Option<f64>,
    /// Magnetic declination, degrees east: adds the azi_true column.
    #[arg(long, allow_hyphen_values = true)]
    declination: Option<f64>,
    /// Grid convergence, degrees: azi_true becomes grid azimuth (needs --declination).
    #[arg(long, allow_hyphen_values = true, requires = "declination")]
    convergence: Option<f64>,
    /// Gtotal tolerance, mg (thousandths of the reference gravity).
    #[arg(long, default_value_t = 2.5)]
    g_tol_mg: f64,
    /// Btotal tolerance, nT.
    #[arg(long, default_value_t = 300.0)]
    b_tol: f64,
    /// Dip tolerance, degrees.
    #[arg(long, default_value_t = 0.45)]
    dip_tol: f64,
    /// Inclination below which magnetic toolface is reported, degrees.
    #[arg(long, default_value_t = mwd_core::DEFAULT_TOOLFACE_SWITCH_DEG)]
    toolface_switch: f64,
}

fn finite(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        bail!("--{name} must be a finite number, got {v}")
    }
}

fn survey(a: &SurveyArgs) -> Result<()> {
    for (n, v) in [
        ("gravity", Some(a.gravity)),
        ("field-total", a.field_total),
        ("dip", a.dip),
        ("declination", a.declination),
        ("convergence", a.convergence),
        ("g-tol-mg", Some(a.g_tol_mg)),
        ("b-tol", Some(a.b_tol)),
        ("dip-tol", Some(a.dip_tol)),
        ("toolface-switch", Some(a.toolface_switch)),
    ] {
        if let Some(v) = v {
            finite(n, v)?;
        }
    }
    if a.gravity <= 0.0 {
        bail!("--gravity must be positive");
    }
    let mut s = SurveySettings {
        reference: ReferenceField {
            gravity: a.gravity,
            b_total: a.field_total,
            dip: a.dip,
        },
        limits: QcLimits {
            g_total: a.g_tol_mg * 1e-3 * a.gravity,
            b_total: a.b_tol,
            dip: a.dip_tol,
        },
        azimuth_reference: a.declination.map(|declination| match a.convergence {
            Some(convergence) => AzimuthReference::Grid {
                declination,
                convergence,
            },
            None => AzimuthReference::True { declination },
        }),
        toolface_switch: a.toolface_switch,
        ..SurveySettings::default()
    };
    if let Some(cal) = &a.cal {
        s.correction = LoadedBlob::read(cal)?.correction();
    }
    let (table, rows) = survey_cmd::run(&a.input, &s)?;
    let text = if a.json {
        let mut j = serde_json::to_string_pretty(&rows).context("cannot format JSON")?;
        j.push('\n');
        j
    } else {
        survey_cmd::to_csv(&table, &rows, s.azimuth_reference.is_some())
    };
    write_output(a.output.as_deref(), text.as_bytes())
}

fn triad_text(out: &mut String, name: &str, t: &TriadModel<f64>) {
    let _ = writeln!(out, "{name}");
    let _ = writeln!(
        out,
        "  axis  {:>12}  {:>14}  {:>14}  {:>14}  {:>14}  order",
        "full_scale", "c0", "c1", "c2", "c3"
    );
    for (axis, p) in ["x", "y", "z"].iter().zip(t.axes.iter()) {
        let [c0, c1, c2, c3] = p.coefficients;
        let _ = writeln!(
            out,
            "  {axis:<4}  {:>12}  {c0:>14.7e}  {c1:>14.7e}  {c2:>14.7e}  {c3:>14.7e}  {}",
            p.full_scale,
            p.order()
        );
    }
    let n = &t.non_orthogonality;
    let _ = writeln!(
        out,
        "  non-orthogonality  w_xy {:+.6e}  w_xz {:+.6e}  w_yz {:+.6e}",
        n.w_xy, n.w_xz, n.w_yz
    );
    let m = &t.misalignment;
    let _ = writeln!(
        out,
        "  misalignment       alpha {:+.5}°  beta {:+.5}°  gamma {:+.5}°",
        m.alpha, m.beta, m.gamma
    );
}

fn inspect(path: &Path, json: bool) -> Result<()> {
    let blob = LoadedBlob::read(path)?;
    let cal = &blob.calibration;
    let doc = CalibrationDoc::from_calibration(cal, Some(&blob.bytes));
    let text = if json {
        let mut j = serde_json::to_string_pretty(&doc).context("cannot format JSON")?;
        j.push('\n');
        j
    } else {
        let mut out = String::new();
        let facts = doc.blob.as_ref();
        let _ = writeln!(
            out,
            "{}: calibration blob, format version {}, {} bytes, CRC-32 {} (verified)",
            path.display(),
            mwd_core::blob::FORMAT_VERSION,
            blob.bytes.len(),
            facts.map(|f| f.crc32.as_str()).unwrap_or("")
        );
        let _ = writeln!(out, "probe id   {}", cal.probe_id);
        let _ = writeln!(out, "fit time   {}", format_time(cal.fit_time));
        triad_text(&mut out, "accelerometer (g)", &cal.model.accelerometer);
        triad_text(&mut out, "magnetometer (nT)", &cal.model.magnetometer);
        out
    };
    write_output(None, text.as_bytes())
}

fn pack(json: &Path, output: &Path) -> Result<()> {
    let doc = CalibrationDoc::read(json)?;
    let cal = doc.to_calibration(json)?;
    let bytes = cal
        .to_bytes()
        .map_err(|e| anyhow::anyhow!("{}: {e}", json.display()))?;
    write_atomic(output, &bytes)?;
    eprintln!(
        "wrote {} ({} bytes, probe {})",
        output.display(),
        bytes.len(),
        cal.probe_id
    );
    Ok(())
}

/// Runs the tool with the given arguments.
pub fn run(cli: Cli) -> Result<()> {
    match &cli.command {
        Command::Survey(a) => survey(a),
        Command::Fit(a) => fit_cmd(a),
        Command::Probe(a) => probe_cmd(a),
        Command::Simulate(a) => simulate_cmd(a),
        Command::Inspect { blob, json } => inspect(blob, *json),
        Command::Filter(FilterCommand::Design(a)) => filter_design(a),
        Command::Filter(FilterCommand::Apply(a)) => filter_apply(a),
        Command::Pack { json, output } => pack(json, output),
    }
}

/// The binary's entry point: errors go to standard error with exit status 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mwd-calib: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
