//! A calibration run, from the stand's files to what leaves the shop: read the
//! stand ([`StandSource`]), fit it (plain, one-triad, thermal, or from field shots),
//! and get one [`Outcome`] whatever the fit: the report, the blob (signed when a
//! key is given), the certificate when asked, and the verdict that decides whether
//! the blob may be written. A program runs the same calibration the tool does
//! without its command line; the tool only parses, calls, renders and writes.
//!
//! ```no_run
//! use mwd_calib::run::{self, ProfileRead, RunContext, StandSource};
//! use mwd_calib::{fit::FitOptions, read::stand::FieldOverrides, report::Spec};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let profile = ProfileRead::default();
//! let source = StandSource {
//!     input: "stand.csv".as_ref(),
//!     sheet: None,
//!     schedule: None,
//!     profile: &profile,
//!     overrides: FieldOverrides::default(),
//!     digests: true,
//! };
//! let stand = source.read()?;
//! let ctx = RunContext::new("stand.csv", "P-1", 1_700_000_000, "stand.cal")
//!     .with_certificate(run::CertificateRequest::of(&stand, FieldOverrides::default()));
//! let outcome = run::fit_stand(&stand.data, &FitOptions::default(), Spec::default(), &ctx)?;
//! println!("pass: {}", outcome.verdict.pass());
//! # Ok(())
//! # }
//! ```

mod error;
mod fits;
mod outcome;
mod source;

pub use error::RunError;
pub use fits::{
    field_cal, fit_one_triad, fit_stand, fit_thermal, fit_thermal_one_triad, FieldShots,
};
pub use outcome::{
    CertificateRequest, FieldReport, FieldReportBlob, FieldReportReferences, Outcome, Report,
    RunContext, StoredErrors, StoredTriadErrors, ThermalReport, ThermalTriadReport, Verdict,
};
pub use source::{ProfileRead, ScheduleSource, SourceError, StandRead, StandSource};
