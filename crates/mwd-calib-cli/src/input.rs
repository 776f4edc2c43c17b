//! The CLI's own located input errors (a survey row that cannot be surveyed, a
//! column `filter apply` lacks, a calibration JSON that does not load): a location
//! from [`mwd_calib::read::input`] and the message. The library's typed errors
//! ([`mwd_calib::read::csv::CsvError`], …) convert into it where a command mixes both.

use mwd_calib::read::csv::CsvError;
pub use mwd_calib::read::input::{Column, Location};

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

/// Reads at most `limit` bytes of `path` (with `take(limit + 1)`, so an endless
/// input such as a FIFO or `/dev/zero` is never read to its end); more is refused.
pub fn read_bounded(path: &std::path::Path, limit: u64) -> Result<Vec<u8>, InputError> {
    use std::io::Read;
    let at = || Location::file(path);
    let f = std::fs::File::open(path)
        .map_err(|e| InputError::new(at(), format!("cannot read: {e}")))?;
    let mut bytes = Vec::new();
    f.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| InputError::new(at(), format!("cannot read: {e}")))?;
    if bytes.len() as u64 > limit {
        return Err(InputError::new(
            at(),
            format!("too large: more than {limit} bytes"),
        ));
    }
    Ok(bytes)
}
