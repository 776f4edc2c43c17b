//! Why a calibration run gives no outcome.

use crate::certificate::CheckError;
use crate::field_cal::FieldCalError;
use crate::fit::{FitError, ThermalFitError};
use crate::sign::SignError;
use mwd_core::blob::BlobError;

/// Why a calibration run gives no outcome; every variant names the input where
/// the tool's message does.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The stand fit (plain or one-triad) refused the data.
    #[error("{input}: {error}")]
    Fit {
        /// The input, as named in messages.
        input: String,
        /// Why.
        error: FitError,
    },
    /// The thermal fit refused the data.
    #[error("{input}: {error}")]
    Thermal {
        /// The inputs, as named in messages.
        input: String,
        /// Why.
        error: ThermalFitError,
    },
    /// The field calibration refused the shots.
    #[error("{input}: {error}")]
    FieldCal {
        /// The shots file, as named in messages.
        input: String,
        /// Why.
        error: FieldCalError,
    },
    /// The fitted model does not fit in a blob (a sensor mounted other than the
    /// tool's axes fits as a huge misalignment: `mounting` says which mapping
    /// removes it).
    #[error(
        "{}cannot make the blob: {error}{}",
        .input.as_ref().map(|i| format!("{i}: ")).unwrap_or_default(),
        if .mounting.is_empty() { String::new() } else { format!("; {}", .mounting.join("; ")) }
    )]
    Blob {
        /// The input, where the message names it.
        input: Option<String>,
        /// Why.
        error: BlobError,
        /// The fit's mounting diagnostics.
        mounting: Vec<String>,
    },
    /// The blob could not be signed.
    #[error(transparent)]
    Sign(#[from] SignError),
    /// The fit time cannot be written as a date.
    #[error("fit time {0} is out of range")]
    FitTime(u64),
    /// The certificate disagrees with itself (a defect, not bad input).
    #[error("{input}: the thermal certificate is inconsistent: {error}")]
    Certificate {
        /// The inputs, as named in messages.
        input: String,
        /// What disagrees.
        error: CheckError,
    },
}
