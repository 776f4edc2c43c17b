//! One module per subcommand: its clap arguments and what it does. `crate::cli`
//! holds the top-level parser and hands each subcommand to its module here.

pub mod certificate;
pub mod field_cal;
pub mod filter;
pub mod fit;
pub mod inspect;
pub mod key;
pub mod msa;
pub mod pack;
pub mod probe;
pub mod records;
pub mod sign;
pub mod simulate;
pub mod simulate_shots;
pub mod simulate_well;
pub mod survey;

pub(crate) use crate::render::json_text;
use anyhow::{anyhow, bail, Result};
use mwd_core::{QcError, QcLimits, QcQuantity, ReferenceField};
use std::path::{Path, PathBuf};

/// The reference field from the `--gravity`, `--field-total` and `--dip` flags,
/// checked by the one validation every command shares
/// ([`ReferenceField::new`]); a refusal names the flag and its value.
pub(crate) fn reference_field(
    gravity: f64,
    b_total: Option<f64>,
    dip: Option<f64>,
) -> Result<ReferenceField<f64>> {
    ReferenceField::new(gravity, b_total, dip).map_err(|e| {
        let (flag, v) = match e {
            QcError::Gravity => ("gravity", Some(gravity)),
            QcError::FieldTotal => ("field-total", b_total),
            QcError::Dip => ("dip", dip),
            _ => ("reference", None),
        };
        let v = v.map(|v| format!(" {}", shown(v))).unwrap_or_default();
        anyhow!("--{flag}{v}: {e}")
    })
}

/// QC limits from tolerance flags `[(flag, value)]` for Gtotal (already in the
/// gravity unit), Btotal and dip, checked by [`QcLimits::new`].
pub(crate) fn qc_limits(g: (&str, f64), b: (&str, f64), dip: (&str, f64)) -> Result<QcLimits<f64>> {
    QcLimits::new(g.1, b.1, dip.1).map_err(|e| {
        let (flag, v) = match e {
            QcError::Tolerance(QcQuantity::GTotal) => g,
            QcError::Tolerance(QcQuantity::BTotal) => b,
            _ => dip,
        };
        anyhow!("--{flag} {}: {e}", shown(v))
    })
}

/// A number as a message shows it: plain when it is of a usual size, else in
/// scientific notation (`1e300`, not three hundred digits).
pub(crate) fn shown(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Checks that an angle flag is finite and within ±`max` degrees.
pub(crate) fn angle(name: &str, v: f64, max: f64) -> Result<f64> {
    if v.is_finite() && v.abs() <= max {
        Ok(v)
    } else {
        bail!(
            "--{name} must be an angle within -{max}…{max} degrees, got {}",
            shown(v)
        )
    }
}

/// Checks that a numeric flag is positive and finite.
pub(crate) fn positive_finite(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        bail!(
            "--{name} must be a positive finite number, got {}",
            shown(v)
        )
    }
}

/// A stand design by name (`standard-24`, `table1`) or from a CSV file.
pub(crate) fn design(name: &str) -> Result<Vec<mwd_calib::sim::stand_run::DesignedPosition>> {
    let path = std::path::Path::new(name);
    // Anything that exists is read as a file (a FIFO or device too, bounded).
    Ok(if path.exists() {
        mwd_calib::sim::stand_run::design_file(path)?
    } else {
        mwd_calib::sim::stand_run::named_design(name)?
    })
}

/// `--fit-time` as Unix seconds, or now (`fit` and `field-cal`).
pub(crate) fn fit_time(t: Option<&str>) -> Result<u64> {
    Ok(match t {
        Some(t) => {
            let t = time::OffsetDateTime::parse(t, &time::format_description::well_known::Rfc3339)
                .map_err(|e| anyhow!("--fit-time '{t}' is not an RFC 3339 time: {e}"))?;
            u64::try_from(t.unix_timestamp()).map_err(|_| anyhow!("--fit-time is before 1970"))?
        }
        None => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
    })
}

/// The blob a fit writes: `--output`, else the input with extension `.cal`.
pub(crate) fn blob_path(output: Option<&Path>, input: &Path) -> PathBuf {
    output.map_or_else(|| input.with_extension("cal"), Path::to_path_buf)
}

/// The probe id a blob carries: `--probe-id`, else the file's `# probe`, else the
/// file name.
pub(crate) fn probe_id(flag: Option<&str>, file: Option<&str>, input: &Path) -> String {
    flag.or(file)
        .map(str::to_string)
        .or_else(|| input.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "probe".into())
}
