//! `mwd-calib fit`: fit a probe's corrections from a stand CSV, print the
//! before/after report, write the coefficient blob (and, asked, the error plot).

use super::{json_text, positive_finite};
use crate::atomic::{check_output, write_atomic, write_output};
use crate::render;
use anyhow::{anyhow, bail, Result};
use clap::Args;
use mwd_calib::certificate::{self, sha256_hex, FileDigest, Source};
use mwd_calib::fit::{self, FitOptions};
use mwd_calib::profile::Profile;
use mwd_calib::raw_csv::CsvErrorKind;
use mwd_calib::report::{self, Spec};
use mwd_calib::schedule::{self, ScheduleError, SeriesInput};
use mwd_calib::spreadsheet::{self, Format};
use mwd_calib::stand::{self, FieldOverrides, StandData};
use std::path::{Path, PathBuf};

/// `mwd-calib fit` arguments.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The stand CSV (pos,inc,azi,hs,gx,gy,gz,bx,by,bz; optional temp), or a
    /// workbook (.xlsx, .ods) sheet in that layout; with --schedule, a time-series
    /// log (t,gx,gy,gz,bx,by,bz; optional temp).
    input: PathBuf,
    /// More stand CSVs of the same probe at other temperatures: the fit then models
    /// temperature (as it does for one file whose temp column has several plateaus).
    more: Vec<PathBuf>,
    /// Temperature model flags.
    #[command(flatten)]
    thermal: super::fit_thermal::ThermalArgs,
    /// The blob to write (default: the input with extension .cal). Written
    /// atomically, and only when the fit succeeds and meets the spec.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Sign the blob with this private key (PKCS#8 PEM, `mwd-calib key generate`),
    /// as `mwd-calib sign` would; the certificate's blob digest is the signed file's.
    #[arg(long, value_name = "KEY")]
    sign: Option<PathBuf>,
    /// Linearization polynomial order, 1…3.
    #[arg(long, default_value_t = 1)]
    order: usize,
    /// `refined` (the paper's Q1 + Q2, then a joint least-squares refinement) or
    /// `paper` (Q1 + Q2 only).
    #[arg(long, default_value = "refined", value_parser = ["refined", "paper"])]
    method: String,
    /// Reference total field, nT (overrides `# field_total_nt`).
    #[arg(long, allow_negative_numbers = true)]
    field_total: Option<f64>,
    /// Reference dip, degrees (overrides `# dip_deg`).
    #[arg(long, allow_hyphen_values = true)]
    dip: Option<f64>,
    /// Declination, degrees (overrides `# declination_deg`). Checked, not used: the
    /// stand's azimuths and the fit are magnetic.
    #[arg(long, allow_hyphen_values = true)]
    declination: Option<f64>,
    /// Probe id for the blob (default: `# probe`, else the file name).
    #[arg(long)]
    probe_id: Option<String>,
    /// Fit time for the blob, RFC 3339 (default: now).
    #[arg(long)]
    fit_time: Option<String>,
    /// Allowed |ΔINC| after correction, degrees.
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    spec_inc: f64,
    /// Allowed |ΔAZ| after correction, degrees.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    spec_azi: f64,
    /// Write the blob even when the fit misses the spec.
    #[arg(long)]
    force: bool,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Calibration stand id, for the certificate.
    #[arg(long)]
    stand_id: Option<String>,
    /// Operator, for the certificate.
    #[arg(long)]
    operator: Option<String>,
    /// Write the calibration certificate as JSON (checked before the fit, written
    /// atomically, also when the fit misses the spec: it says so).
    #[arg(long, value_name = "FILE")]
    certificate_json: Option<PathBuf>,
    /// Write the calibration certificate as one self-contained HTML file, or as an
    /// A4 PDF when FILE ends in `.pdf`.
    #[arg(long, value_name = "FILE")]
    certificate: Option<PathBuf>,
    /// Add the certificate to this calibration records file (as `records add`
    /// does; with the blob's bytes when the blob is written), a FAIL too.
    #[arg(long, value_name = "DB")]
    record: Option<PathBuf>,
    /// The stand's own layout (columns, axes, units, angle conventions), as a
    /// profile TOML (README "Stand profiles"); without it, DESIGN.md's format.
    #[arg(long, value_name = "P.toml")]
    profile: Option<PathBuf>,
    /// The input is a time-series log and this file (CSV or workbook) its
    /// schedule of positions: pos,inc,azi,hs and a centre time t (or start, end);
    /// each position is the mean of the log's samples in its window (README
    /// "Time-series logs").
    #[arg(long, value_name = "FILE")]
    schedule: Option<PathBuf>,
    /// A schedule window's width around its centre time, seconds (overrides the
    /// profile's [schedule] window_s; default 10).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    window: Option<f64>,
    /// The input workbook's sheet, by name or 1-based number (default: the
    /// profile's [input] sheet, else the first).
    #[arg(long, value_name = "NAME")]
    sheet: Option<String>,
    /// The schedule workbook's sheet, by name or 1-based number (default: the
    /// profile's [schedule] sheet, else the first).
    #[arg(long, value_name = "NAME")]
    schedule_sheet: Option<String>,
    /// Write a before/after error plot per position (SVG).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// Nelder–Mead iteration limit per stage.
    #[arg(long, default_value_t = 20_000)]
    max_iters: u64,
    /// Stand dial error, degrees (weights angle residuals in the refinement).
    #[arg(long, default_value_t = 0.02, allow_negative_numbers = true)]
    dial_sigma: f64,
    /// Accelerometer noise of a position mean, g (weights magnitude residuals).
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    accel_sigma: f64,
    /// Magnetometer noise of a position mean, nT.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    mag_sigma: f64,
}

impl FitArgs {
    fn check(&self) -> Result<()> {
        for (n, v) in [
            ("spec-inc", self.spec_inc),
            ("spec-azi", self.spec_azi),
            ("dial-sigma", self.dial_sigma),
            ("accel-sigma", self.accel_sigma),
            ("mag-sigma", self.mag_sigma),
            ("plateau-gap", self.thermal.plateau_gap()),
        ] {
            positive_finite(n, v)?;
        }
        super::reference_field(1.0, self.field_total, self.dip)?;
        if let Some(d) = self.declination {
            super::angle("declination", d, 180.0)?;
        }
        if let Some(w) = self.window {
            positive_finite("window", w)?;
            if self.schedule.is_none() {
                bail!("--window: a window width needs --schedule (a time-series log's positions)");
            }
        }
        if self.schedule_sheet.is_some() && self.schedule.is_none() {
            bail!("--schedule-sheet: there is no --schedule");
        }
        for (flag, sheet, file) in [
            ("--sheet", &self.sheet, Some(&self.input)),
            (
                "--schedule-sheet",
                &self.schedule_sheet,
                self.schedule.as_ref(),
            ),
        ] {
            if let (Some(_), Some(file)) = (sheet, file) {
                if !Format::of(file)?.is_workbook() {
                    bail!(
                        "{flag}: {} is not a workbook (.xlsx, .ods): a CSV file has no sheets",
                        file.display()
                    );
                }
            }
        }
        if !self.more.is_empty() && self.schedule.is_some() {
            bail!(
                "--schedule: a fit over several stand files does not take a schedule; fit one log"
            );
        }
        Ok(())
    }

    /// `--probe-id`, else the file's `# probe`, else the file name.
    fn probe_id(&self, stand: &StandData) -> String {
        self.probe_id
            .clone()
            .or_else(|| stand.probe.clone())
            .or_else(|| {
                self.input
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
            })
            .unwrap_or_else(|| "probe".into())
    }

    fn options(&self) -> FitOptions {
        FitOptions {
            order: self.order,
            paper_only: self.method == "paper",
            max_iters: self.max_iters,
            dial_sigma_deg: self.dial_sigma,
            accel_sigma_g: self.accel_sigma,
            mag_sigma_nt: self.mag_sigma,
        }
    }
}

/// Writes the SVG plot and says where.
fn write_plot(path: &Path, r: &report::FitReport) -> Result<()> {
    write_atomic(path, render::fit_plot::svg(r)?.as_bytes())?;
    eprintln!("wrote plot {}", path.display());
    Ok(())
}

/// Unix seconds as RFC 3339 UTC.
fn rfc3339(t: u64) -> Result<String> {
    let t = i64::try_from(t)
        .ok()
        .and_then(|t| time::OffsetDateTime::from_unix_timestamp(t).ok())
        .ok_or_else(|| anyhow!("fit time {t} is out of range"))?;
    t.format(&time::format_description::well_known::Rfc3339)
        .map_err(|e| anyhow!("cannot format the fit time: {e}"))
}

/// Where the reference total, dip and declination came from.
fn sources(a: &FitArgs, stand: &StandData) -> [Source; 3] {
    let of = |flag: bool, known: bool| match (flag, known) {
        (true, _) => Source::Flag,
        (false, true) => Source::File,
        (false, false) => Source::None,
    };
    [
        of(a.field_total.is_some(), true),
        of(a.dip.is_some(), true),
        of(a.declination.is_some(), stand.field.declination.is_some()),
    ]
}

/// A stand file missing today's columns, read without a profile, is most likely a
/// stand writing its own layout: the message says how to describe it.
fn hint(e: stand::StandError, has_profile: bool) -> anyhow::Error {
    match &e {
        stand::StandError::Csv(c)
            if !has_profile && matches!(c.kind, CsvErrorKind::MissingColumns { .. }) =>
        {
            anyhow!(
                "{e}; if the stand writes its own layout (other column names, axes, units or \
                 angle conventions), describe it in a profile and pass --profile P.toml \
                 (README \"Stand profiles\", fixtures/profiles/)"
            )
        }
        // An empty magnetometer cell in the default layout: perhaps an
        // accelerometer-only stand that kept its magnetometer columns.
        stand::StandError::Csv(c)
            if !has_profile
                && matches!(c.kind, CsvErrorKind::EmptyCell)
                && matches!(&c.location.column,
                    Some(mwd_calib::input::Column::Named(n)) if ["bx", "by", "bz"].contains(&n.as_str())) =>
        {
            anyhow!(
                "{e}; an accelerometer-only stand leaves out the bx, by, bz columns \
                 (or is read through a profile with sensors = \"accelerometer\")"
            )
        }
        _ => e.into(),
    }
}

/// A file's digest for the certificate.
pub(crate) fn digest(path: &Path, bytes: &[u8]) -> FileDigest {
    FileDigest {
        name: path.display().to_string(),
        sha256: sha256_hex(bytes),
        bytes: bytes.len() as u64,
    }
}

/// A schedule error: a stand-level one gets the profile hint.
fn series_error(e: ScheduleError, has_profile: bool) -> anyhow::Error {
    match e {
        ScheduleError::Stand(e) => hint(*e, has_profile),
        e => e.into(),
    }
}

/// Reads the stand data: a time-series log and its schedule, a workbook sheet, or
/// a CSV file (streamed unless a certificate needs its bytes). The digests of the
/// input and the schedule, when asked.
fn read_stand(
    a: &FitArgs,
    overrides: FieldOverrides,
    profile: &Profile,
    digests: bool,
) -> Result<(StandData, Option<FileDigest>, Option<FileDigest>)> {
    let has_profile = a.profile.is_some();
    if let Some(sched) = &a.schedule {
        let log_bytes = spreadsheet::read_bytes(&a.input)?;
        let sched_bytes = spreadsheet::read_bytes(sched)?;
        let input = SeriesInput {
            log: &a.input,
            log_bytes: &log_bytes,
            log_sheet: a.sheet.as_deref(),
            schedule: sched,
            schedule_bytes: &sched_bytes,
            schedule_sheet: a.schedule_sheet.as_deref(),
        };
        let (stand, s) = schedule::parse_series(input, overrides, profile, a.window)
            .map_err(|e| series_error(e, has_profile))?;
        // Only the triads the log holds have a spread.
        let (spread, limits) = match stand.sensors {
            mwd_core::SensorSet::Both => (
                format!("{:.2e} g, {:.2e} nT", s.median_spread.0, s.median_spread.1),
                format!("{:.2e} g, {:.2e} nT", s.limits.0, s.limits.1),
            ),
            mwd_core::SensorSet::Accelerometer => (
                format!("{:.2e} g", s.median_spread.0),
                format!("{:.2e} g", s.limits.0),
            ),
            mwd_core::SensorSet::Magnetometer => (
                format!("{:.2e} nT", s.median_spread.1),
                format!("{:.2e} nT", s.limits.1),
            ),
        };
        eprintln!(
            "schedule {}: {} positions, {}…{} samples each, from {} log rows ({}…{} s); median spread {spread}; motion limits {limits}",
            sched.display(),
            stand.positions.len(),
            s.samples.0,
            s.samples.1,
            s.log_rows,
            s.span.0,
            s.span.1,
        );
        let d = digests.then(|| (digest(&a.input, &log_bytes), digest(sched, &sched_bytes)));
        return Ok(match d {
            Some((l, s)) => (stand, Some(l), Some(s)),
            None => (stand, None, None),
        });
    }
    if digests || Format::of(&a.input)?.is_workbook() {
        // A certificate covers the bytes fitted: the file is read once, hashed and
        // parsed from memory (a FIFO cannot be read twice).
        let bytes = spreadsheet::read_bytes(&a.input)?;
        let stand = stand::parse_bytes_in(&a.input, &bytes, a.sheet.as_deref(), overrides, profile)
            .map_err(|e| hint(e, has_profile))?;
        return Ok((stand, digests.then(|| digest(&a.input, &bytes)), None));
    }
    let stand = stand::read_with(&a.input, overrides, profile).map_err(|e| hint(e, has_profile))?;
    Ok((stand, None, None))
}

/// A stand file lacking position columns but holding the profile's time column is
/// most likely a time-series log given without its schedule: the message says so.
fn series_hint(e: anyhow::Error, profile: &Profile) -> anyhow::Error {
    let header = e
        .chain()
        .find_map(|c| match c.downcast_ref::<stand::StandError>() {
            Some(stand::StandError::Csv(c)) => match &c.kind {
                CsvErrorKind::MissingColumns { missing, header } => Some((missing, header)),
                _ => None,
            },
            Some(stand::StandError::ProfileColumns { error, .. }) => match &error.kind {
                CsvErrorKind::MissingColumns { missing, header } => Some((missing, header)),
                _ => None,
            },
            _ => None,
        });
    match header {
        Some((missing, header))
            if missing.contains(&profile.columns.pos) && header.contains(&profile.time.column) =>
        {
            anyhow!(
                "{e}; it has the time column '{}': a time-series log needs its schedule, \
                 --schedule S.csv (README \"Time-series logs\")",
                profile.time.column
            )
        }
        _ => e,
    }
}

/// Runs `mwd-calib fit`.
pub fn run(a: &FitArgs) -> Result<()> {
    a.check()?;
    let fit_time = super::fit_time(a.fit_time.as_deref())?;
    let out = a
        .output
        .clone()
        .unwrap_or_else(|| a.input.with_extension("cal"));
    // Every output is checked before the (long) fit starts.
    check_output(&out)?;
    for p in [&a.plot, &a.certificate, &a.certificate_json]
        .into_iter()
        .flatten()
    {
        check_output(p)?;
    }
    if let Some(p) = &a.certificate {
        super::certificate::Format::of(None, p)?;
    }
    // A bad signing key is refused before the fit, not after.
    let signing_key = a
        .sign
        .as_deref()
        .map(crate::signing::read_signing_key)
        .transpose()?;
    // A records file that exists must open (schema, integrity) before the fit.
    if let Some(db) = a.record.as_deref().filter(|d| d.exists()) {
        mwd_calib::records::Records::open(db)?;
    }
    let overrides = FieldOverrides {
        b_total: a.field_total,
        dip: a.dip,
        declination: a.declination,
    };
    let wants_certificate =
        a.certificate.is_some() || a.certificate_json.is_some() || a.record.is_some();
    let (profile, profile_digest) = match &a.profile {
        Some(p) => {
            if !a.more.is_empty() {
                bail!("--profile: a fit over several stand files does not take a profile yet; convert them or fit one file");
            }
            let bytes = Profile::read_bytes(p)?;
            (Profile::from_bytes(p, &bytes)?, Some(digest(p, &bytes)))
        }
        None => (Profile::default(), None),
    };
    let (stand, input_digest, schedule_digest) =
        read_stand(a, overrides, &profile, wants_certificate).map_err(|e| {
            if a.schedule.is_none() {
                series_hint(e, &profile)
            } else {
                e
            }
        })?;
    if stand.sensors != mwd_core::SensorSet::Both {
        // One triad: fitted alone, into a one-triad blob (cmd::fit_one).
        for (given, flag) in [
            (
                super::fit_thermal::wants_thermal(&a.more, &stand, &a.thermal),
                "a temperature model (several files or temperature plateaus, or drift degrees)",
            ),
            (a.plot.is_some(), "--plot"),
            (a.certificate.is_some(), "--certificate"),
            (a.certificate_json.is_some(), "--certificate-json"),
            (a.record.is_some(), "--record"),
        ] {
            if given {
                bail!(
                    "{flag}: {} holds the {}; a one-triad fit is made from one stand file at one temperature and writes no plot, certificate or record yet",
                    a.input.display(),
                    stand.sensors
                );
            }
        }
        let plan = super::fit_one::OnePlan {
            input: &a.input,
            output: &out,
            probe_id: a.probe_id(&stand),
            fit_time,
            force: a.force,
            spec_inc: a.spec_inc,
            json: a.json,
            signing_key: signing_key.as_ref(),
        };
        return super::fit_one::run(&stand, &a.options(), &plan);
    }
    if super::fit_thermal::wants_thermal(&a.more, &stand, &a.thermal) {
        // Nothing the thermal path cannot honour is dropped without a word.
        if a.plot.is_some() {
            bail!(
                "--plot: a fit over temperature plateaus draws no error plot (its certificate, \
                 --certificate, has the errors and drift curves)"
            );
        }
        let certificate = match input_digest {
            Some(first) if wants_certificate => Some(super::fit_thermal::CertificatePlan {
                first,
                json: a.certificate_json.clone(),
                document: a.certificate.clone(),
                record: a.record.clone(),
                stand_id: a.stand_id.clone(),
                operator: a.operator.clone(),
                fit_time: rfc3339(fit_time)?,
                sources: sources(a, &stand),
                declination_deg: stand.field.declination,
            }),
            _ => None,
        };
        let blob = super::fit_thermal::BlobPlan {
            output: out,
            probe_id: a.probe_id(&stand),
            fit_time,
            force: a.force,
            spec_inc: a.spec_inc,
            spec_azi: a.spec_azi,
            signing_key,
        };
        return super::fit_thermal::run(
            &a.input,
            stand,
            &a.more,
            overrides,
            a.options(),
            &a.thermal,
            a.json,
            &blob,
            certificate.as_ref(),
        );
    }
    let probe_id = a.probe_id(&stand);
    let opts = a.options();
    // One plateau with temperatures: say what the blob does not know.
    let temps: Vec<f64> = stand.positions.iter().filter_map(|p| p.temp).collect();
    if let (Some(lo), Some(hi)) = (
        temps.iter().copied().reduce(f64::min),
        temps.iter().copied().reduce(f64::max),
    ) {
        eprintln!(
            "mwd-calib: note: {}: one temperature plateau ({lo:.1}…{hi:.1} °C): a single-temperature blob, untested at other temperatures (tumble the probe at more temperatures for a temperature model)",
            a.input.display()
        );
    }
    let fitted = fit::fit(&stand.positions, &stand.field, &opts)
        .map_err(|e| anyhow!("{}: {e}", a.input.display()))?;
    let spec = Spec {
        inc_deg: a.spec_inc,
        azi_deg: a.spec_azi,
    };
    let input = a.input.display().to_string();
    let report = report::build(&input, &probe_id, &stand, &fitted, &opts, spec);
    let cal =
        mwd_core::blob::Calibration::new(&probe_id, fit_time, fitted.model()).map_err(|e| {
            // A sensor mounted other than the tool's axes fits as a huge misalignment,
            // which no blob holds: the diagnostic says which mapping removes it.
            let mounting: Vec<&String> = fitted
                .warnings
                .iter()
                .filter(|w| w.contains(fit::MOUNTING_MARK))
                .collect();
            if mounting.is_empty() {
                anyhow!("cannot make the blob: {e}")
            } else {
                anyhow!(
                    "{}: cannot make the blob: {e}; {}",
                    a.input.display(),
                    mounting
                        .iter()
                        .map(|w| w.as_str())
                        .collect::<Vec<_>>()
                        .join("; ")
                )
            }
        })?;
    let bytes = cal
        .to_bytes()
        .map_err(|e| anyhow!("cannot make the blob: {e}"))?;
    let bytes = match &signing_key {
        Some(k) => crate::signing::sign_blob(&bytes, k, false)?,
        None => bytes.to_vec(),
    };
    let text = if a.json {
        json_text(&report)?
    } else {
        render::fit_text::text(&report)
    };
    write_output(None, text.as_bytes())?;
    if let Some(path) = &a.plot {
        write_plot(path, &report)?;
    }
    let blob_written = a.force || (report.summary.field_failures.is_empty() && report.summary.pass);
    if let Some(input) = input_digest {
        let ctx = certificate::Context {
            stand_id: a.stand_id.clone(),
            operator: a.operator.clone(),
            fit_time: rfc3339(fit_time)?,
            fit_time_unix: fit_time,
            software: certificate::Software {
                name: "mwd-calib".into(),
                version: env!("CARGO_PKG_VERSION").into(),
            },
            inputs: vec![input],
            profile: profile_digest,
            schedule: schedule_digest,
            blob: FileDigest {
                name: out.display().to_string(),
                sha256: sha256_hex(&bytes),
                bytes: bytes.len() as u64,
            },
            blob_written,
            sources: sources(a, &stand),
            declination_deg: stand.field.declination,
        };
        let cert = certificate::build(&report, ctx);
        if let Some(path) = &a.certificate_json {
            write_atomic(path, json_text(&cert)?.as_bytes())?;
            eprintln!("wrote certificate {}", path.display());
        }
        if let Some(path) = &a.certificate {
            let format = super::certificate::Format::of(None, path)?;
            write_atomic(path, &super::certificate::render(&cert, format)?)?;
            eprintln!("wrote certificate {}", path.display());
        }
        if let Some(db) = &a.record {
            let kept = blob_written.then_some(bytes.as_slice());
            super::records::record(db, &cert, &json_text(&cert)?, kept)?;
        }
    }
    if !report.summary.field_failures.is_empty() && !a.force {
        bail!(
            "{}: {}; {} not written (use --force to write it anyway)",
            a.input.display(),
            report.summary.field_failures.join("; "),
            out.display()
        );
    }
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
