//! `mwd-calib fit`: fit a probe's corrections from a stand CSV, print the
//! before/after report, write the coefficient blob (and, asked, the error plot).

use super::positive_finite;
use crate::atomic::check_output;
use crate::deliver::{deliver, Deliveries};
use crate::render::certificate::Format as CertificateFormat;
use anyhow::{anyhow, bail, Result};
use clap::Args;
use mwd_calib::fit::FitOptions;
use mwd_calib::read::csv::CsvErrorKind;
use mwd_calib::read::profile::Profile;
use mwd_calib::read::schedule::ScheduleError;
use mwd_calib::read::stand::{self, FieldOverrides, StandData};
use mwd_calib::read::workbook::Format;
use mwd_calib::report::Spec;
use mwd_calib::run::{
    self, CertificateRequest, ProfileRead, RunContext, ScheduleSource, SourceError, StandRead,
    StandSource,
};
use std::path::PathBuf;

pub mod one_triad;
pub mod thermal;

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
    thermal: thermal::ThermalArgs,
    /// The blob to write (default: the input with extension .cal). Written
    /// atomically, and only when the fit succeeds and meets the spec.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Sign the blob with this private key (PKCS#8 PEM, `mwd-calib key generate`),
    /// as `mwd-calib sign` would; the certificate's blob digest is the signed file's.
    #[arg(long, value_name = "KEY")]
    sign: Option<PathBuf>,
    /// Linearization polynomial order, 1…3. Default: for one stand file, the
    /// lowest order whose residuals an F-test over the positions cannot tell
    /// from the highest's (p ≥ 0.01, both triads), as the run says; otherwise 1.
    #[arg(long)]
    order: Option<usize>,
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
    /// profile TOML (docs/usage.md "Stand profiles"); without it, DESIGN.md's format.
    #[arg(long, value_name = "P.toml")]
    profile: Option<PathBuf>,
    /// The input is a time-series log and this file (CSV or workbook) its
    /// schedule of positions: pos,inc,azi,hs and a centre time t (or start, end);
    /// each position is the mean of the log's samples in its window
    /// (docs/usage.md "Time-series logs").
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
        super::probe_id(
            self.probe_id.as_deref(),
            stand.probe.as_deref(),
            &self.input,
        )
    }

    fn options(&self) -> FitOptions {
        FitOptions {
            order: self.order.unwrap_or(1),
            paper_only: self.method == "paper",
            max_iters: self.max_iters,
            dial_sigma_deg: self.dial_sigma,
            accel_sigma_g: self.accel_sigma,
            mag_sigma_nt: self.mag_sigma,
        }
    }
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
                 (docs/usage.md \"Stand profiles\", fixtures/profiles/)"
            )
        }
        // An empty magnetometer cell in the default layout: perhaps an
        // accelerometer-only stand that kept its magnetometer columns.
        stand::StandError::Csv(c)
            if !has_profile
                && matches!(c.kind, CsvErrorKind::EmptyCell)
                && matches!(&c.location.column,
                    Some(mwd_calib::read::input::Column::Named(n)) if ["bx", "by", "bz"].contains(&n.as_str())) =>
        {
            anyhow!(
                "{e}; an accelerometer-only stand leaves out the bx, by, bz columns \
                 (or is read through a profile with sensors = \"accelerometer\")"
            )
        }
        _ => e.into(),
    }
}

/// A schedule error: a stand-level one gets the profile hint.
fn series_error(e: ScheduleError, has_profile: bool) -> anyhow::Error {
    match e {
        ScheduleError::Stand(e) => hint(*e, has_profile),
        e => e.into(),
    }
}

/// A stand that cannot be read, as the tool says it: each inner error as itself
/// (a hint added to a stand-level one when `hints`).
pub(crate) fn source_error(e: SourceError, has_profile: bool, hints: bool) -> anyhow::Error {
    match e {
        SourceError::Stand(e) if hints => hint(*e, has_profile),
        SourceError::Schedule(e) if hints => series_error(e, has_profile),
        SourceError::Stand(e) => (*e).into(),
        SourceError::Schedule(e) => e.into(),
        SourceError::Read(e) => e.into(),
        e => e.into(),
    }
}

/// The schedule's summary line: positions, samples per window, the log's span,
/// and the spread and motion limits of the triads the log holds.
fn say_series(sched: &std::path::Path, stand: &StandRead) {
    let Some(s) = &stand.series else {
        return;
    };
    let data = &stand.data;
    let (spread, limits) = match data.sensors {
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
        data.positions.len(),
        s.samples.0,
        s.samples.1,
        s.log_rows,
        s.span.0,
        s.span.1,
    );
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
                 --schedule S.csv (docs/usage.md \"Time-series logs\")",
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
    let out = super::blob_path(a.output.as_deref(), &a.input);
    // Every output is checked before the (long) fit starts.
    check_output(&out)?;
    for p in [&a.plot, &a.certificate, &a.certificate_json]
        .into_iter()
        .flatten()
    {
        check_output(p)?;
    }
    if let Some(p) = &a.certificate {
        CertificateFormat::of(None, p)?;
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
    let has_profile = a.profile.is_some();
    let profile = match &a.profile {
        Some(p) => {
            if !a.more.is_empty() {
                bail!("--profile: a fit over several stand files does not take a profile yet; convert them or fit one file");
            }
            ProfileRead::read(p)?
        }
        None => ProfileRead::default(),
    };
    let source = StandSource {
        input: &a.input,
        sheet: a.sheet.as_deref(),
        schedule: a.schedule.as_deref().map(|path| ScheduleSource {
            path,
            sheet: a.schedule_sheet.as_deref(),
            window_s: a.window,
        }),
        profile: &profile,
        overrides,
        digests: wants_certificate,
    };
    let stand = source.read().map_err(|e| {
        let e = source_error(e, has_profile, true);
        if a.schedule.is_none() {
            series_hint(e, &profile.profile)
        } else {
            e
        }
    })?;
    if let Some(sched) = &a.schedule {
        say_series(sched, &stand);
    }
    let mut ctx = RunContext {
        force: a.force,
        signer: signing_key.as_ref(),
        ..RunContext::new(
            a.input.display().to_string(),
            a.probe_id(&stand.data),
            fit_time,
            out.display().to_string(),
        )
    };
    let deliveries = Deliveries {
        blob: &out,
        json: a.json,
        plot: a.plot.as_deref(),
        certificate_json: a.certificate_json.as_deref(),
        certificate: a.certificate.as_deref(),
        record: a.record.as_deref(),
    };
    if stand.data.sensors != mwd_core::SensorSet::Both {
        // One triad: fitted alone, into a one-triad blob.
        for (given, flag) in [
            (
                thermal::wants_thermal(&a.more, &stand.data, &a.thermal),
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
                    stand.data.sensors
                );
            }
        }
        return one_triad::run(&stand.data, &a.options(), a.spec_inc, &ctx, &deliveries);
    }
    let spec = Spec {
        inc_deg: a.spec_inc,
        azi_deg: a.spec_azi,
    };
    let request = |stand: &StandRead| CertificateRequest {
        stand_id: a.stand_id.clone(),
        operator: a.operator.clone(),
        ..CertificateRequest::of(stand, overrides)
    };
    if thermal::wants_thermal(&a.more, &stand.data, &a.thermal) {
        // Nothing the thermal path cannot honour is dropped without a word.
        if a.plot.is_some() {
            bail!(
                "--plot: a fit over temperature plateaus draws no error plot (its certificate, \
                 --certificate, has the errors and drift curves)"
            );
        }
        let stand = stand
            .with_plateaus(&a.input, &a.more, overrides)
            .map_err(|e| source_error(e, has_profile, false))?;
        if wants_certificate {
            // The thermal certificate names the stand files alone.
            ctx.certificate = Some(CertificateRequest {
                profile: None,
                schedule: None,
                ..request(&stand)
            });
        }
        let mut names = vec![a.input.display().to_string()];
        names.extend(a.more.iter().map(|p| p.display().to_string()));
        ctx.input = names.join(", ");
        return thermal::run(
            &a.input,
            &stand.data,
            a.options(),
            &a.thermal,
            spec,
            &ctx,
            &deliveries,
        );
    }
    let mut opts = a.options();
    if a.order.is_none() {
        // The order from the evidence: an unmodelled even-order term rectifies
        // vibration into a bias at the ADC rate (DESIGN.md "Linearization order").
        let choice =
            mwd_calib::fit::fit_choosing_order(&stand.data.positions, &stand.data.field, &opts)
                .map_err(|error| mwd_calib::run::RunError::Fit {
                    input: ctx.input.clone(),
                    error,
                })?;
        eprintln!("mwd-calib: linearization {}", choice.how);
        opts.order = choice.order;
    }
    // One plateau with temperatures: say what the blob does not know.
    let temps: Vec<f64> = stand.data.positions.iter().filter_map(|p| p.temp).collect();
    if let (Some(lo), Some(hi)) = (
        temps.iter().copied().reduce(f64::min),
        temps.iter().copied().reduce(f64::max),
    ) {
        eprintln!(
            "mwd-calib: note: {}: one temperature plateau ({lo:.1}…{hi:.1} °C): a single-temperature blob, untested at other temperatures (tumble the probe at more temperatures for a temperature model)",
            a.input.display()
        );
    }
    if wants_certificate {
        ctx.certificate = Some(request(&stand));
    }
    let outcome = run::fit_stand(&stand.data, &opts, spec, &ctx)?;
    deliver(&outcome, &deliveries)
}
