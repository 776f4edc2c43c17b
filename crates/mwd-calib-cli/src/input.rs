//! The CLI's own located input errors (a survey row that cannot be surveyed, a
//! column `filter apply` lacks, a calibration JSON that does not load): a location
//! from [`mwd_calib::input`] and the message. The library's typed errors
//! ([`mwd_calib::raw_csv::CsvError`], …) convert into it where a command mixes both.

pub use mwd_calib::input::{Column, Location};
use mwd_calib::raw_csv::CsvError;

/// A located input error.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{location}: {message}")]
pub struct InputError {
    /// Where.
    pub location: Location,
    /// What.
    pub message: String,
}

impl InputError {
    /// Builds an error at `location`.
    pub fn new(location: Location, message: impl Into<String>) -> Self {
        Self {
            location,
            message: message.into(),
        }
    }
}

impl From<CsvError> for InputError {
    fn from(e: CsvError) -> Self {
        Self::new(e.location, e.kind.to_string())
    }
}
