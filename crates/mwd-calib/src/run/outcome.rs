//! What a calibration run gives, whichever fit made it, and what it needs to know
//! that the data do not say.

use super::source::StandRead;
use crate::certificate::{Certificate, FileDigest, Software, Source};
use crate::field_cal::FieldCal;
use crate::fit::ThermalFit;
use crate::read::stand::{FieldOverrides, FieldReference, StandData};
use crate::records::{Added, Records, RecordsError};
use crate::report::{FitReport, OneTriadReport, Spec};
use ed25519_dalek::SigningKey;
use mwd_core::blob::Calibration;
use serde::Serialize;
use std::path::Path;

/// Who and what a run is for: the identity the blob carries, where it goes, and
/// whether it is written whatever the verdict.
#[derive(Debug, Clone)]
pub struct RunContext<'a> {
    /// The input file(s), as messages and reports name them.
    pub input: String,
    /// The probe id the blob carries.
    pub probe_id: String,
    /// The fit time the blob carries, Unix seconds.
    pub fit_time: u64,
    /// The blob's name (as the certificate and report name it).
    pub blob_name: String,
    /// Write the blob even when the verdict fails (the certificate says so).
    pub force: bool,
    /// Sign the blob with this key.
    pub signer: Option<&'a SigningKey>,
    /// Make a certificate (the stand fits; a field calibration makes none).
    pub certificate: Option<CertificateRequest>,
}

impl<'a> RunContext<'a> {
    /// A run of `input` for `probe_id` at `fit_time`, its blob named `blob_name`:
    /// unsigned, not forced, no certificate.
    pub fn new(
        input: impl Into<String>,
        probe_id: impl Into<String>,
        fit_time: u64,
        blob_name: impl Into<String>,
    ) -> Self {
        Self {
            input: input.into(),
            probe_id: probe_id.into(),
            fit_time,
            blob_name: blob_name.into(),
            force: false,
            signer: None,
            certificate: None,
        }
    }

    /// The same run, with a certificate.
    pub fn with_certificate(mut self, request: CertificateRequest) -> Self {
        self.certificate = Some(request);
        self
    }

    /// The same run, the blob signed with `key`.
    pub fn signed_by(mut self, key: &'a SigningKey) -> Self {
        self.signer = Some(key);
        self
    }
}

/// What a certificate needs beyond the fit: the files it covers and where the
/// reference field came from.
#[derive(Debug, Clone)]
pub struct CertificateRequest {
    /// The calibration stand's id.
    pub stand_id: Option<String>,
    /// The operator.
    pub operator: Option<String>,
    /// The software that made it.
    pub software: Software,
    /// The stand files fitted, first to last.
    pub inputs: Vec<FileDigest>,
    /// The profile they were read through.
    pub profile: Option<FileDigest>,
    /// The schedule of a time-series log.
    pub schedule: Option<FileDigest>,
    /// Where the reference total, dip and declination came from.
    pub sources: [Source; 3],
}

impl CertificateRequest {
    /// The request for a stand as read with `overrides` (a value given there came
    /// from the caller, the others from the file), without stand id or operator.
    pub fn of(stand: &StandRead, overrides: FieldOverrides) -> Self {
        Self {
            stand_id: None,
            operator: None,
            software: Software::mwd_calib(),
            inputs: stand.inputs.clone(),
            profile: stand.profile.clone(),
            schedule: stand.schedule.clone(),
            sources: sources(overrides, &stand.data.field),
        }
    }
}

/// Where the reference total, dip and declination came from: an override, else the
/// file (the declination may be absent from both).
pub fn sources(overrides: FieldOverrides, field: &FieldReference) -> [Source; 3] {
    let of = |flag: bool, known: bool| match (flag, known) {
        (true, _) => Source::Flag,
        (false, true) => Source::File,
        (false, false) => Source::None,
    };
    [
        of(overrides.b_total.is_some(), true),
        of(overrides.dip.is_some(), true),
        of(overrides.declination.is_some(), field.declination.is_some()),
    ]
}

/// Whether the blob may be written.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// It meets the spec (or, from field shots, is plausible).
    Pass,
    /// It does not; why, as the refusal to write it says.
    Fail(String),
}

impl Verdict {
    /// True for [`Verdict::Pass`].
    pub fn pass(&self) -> bool {
        matches!(self, Verdict::Pass)
    }
}

/// The model as the blob stores it, surveyed at every position at its own
/// temperature: the worst errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StoredErrors {
    /// Max |ΔINC|, degrees.
    pub max_inc_deg: f64,
    /// Max |ΔAZ| over INC 5…175°, degrees.
    pub max_azi_deg: f64,
    /// Positions the model cannot survey.
    pub unsurveyed: usize,
}

/// A thermal fit's report: the fit, the stand it was fitted to, and the stored
/// model's errors against the spec.
#[derive(Debug, Clone)]
pub struct ThermalReport {
    /// The inputs, as named.
    pub inputs: String,
    /// The combined stand.
    pub data: StandData,
    /// The fit.
    pub fit: ThermalFit,
    /// The blob model's errors.
    pub stored: StoredErrors,
    /// The spec.
    pub spec: Spec,
}

/// A one-triad thermal fit's stored model, surveyed at every stand position at
/// its own temperature.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredTriadErrors {
    /// Per position: its id, temperature (°C) and error (accelerometer ΔINC,
    /// degrees; magnetometer ΔBtotal, nT); `None` where it cannot be surveyed.
    pub positions: Vec<(String, f64, Option<f64>)>,
    /// The worst |error| (degrees or nT).
    pub max_abs: f64,
    /// Positions the model cannot survey.
    pub unsurveyed: usize,
}

/// A one-triad thermal fit's report.
#[derive(Debug, Clone)]
pub struct ThermalTriadReport {
    /// The inputs, as named.
    pub inputs: String,
    /// The combined stand.
    pub data: StandData,
    /// The fit.
    pub fit: crate::fit::ThermalTriadFit,
    /// The blob model's errors.
    pub stored: StoredTriadErrors,
    /// The limit the stored errors are judged by (degrees of INC, or nT of Btotal).
    pub limit: f64,
}

/// Where a field calibration's reference values came from.
#[derive(Debug, Clone, Serialize)]
pub struct FieldReportReferences {
    /// Reference total field, nT.
    pub field_total_nt: Option<f64>,
    /// Its source.
    pub field_total_source: Source,
    /// Reference dip, degrees.
    pub dip_deg: Option<f64>,
    /// Its source.
    pub dip_source: Source,
}

/// The blob of a field calibration, as its report names it.
#[derive(Debug, Clone, Serialize)]
pub struct FieldReportBlob {
    /// Its name.
    pub path: String,
    /// Its length, bytes.
    pub bytes: usize,
    /// Whether it is written.
    pub written: bool,
}

/// A field calibration's report.
#[derive(Debug, Clone, Serialize)]
pub struct FieldReport {
    /// The shots file.
    pub input: String,
    /// The probe id.
    pub probe_id: String,
    /// Shots read.
    pub shots: usize,
    /// The reference values and their sources.
    pub reference: FieldReportReferences,
    /// The fit.
    pub fit: FieldCal,
    /// The blob.
    pub blob: FieldReportBlob,
}

/// A fit's report, by kind of fit.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
pub enum Report {
    /// Both triads at one temperature.
    Plain(FitReport),
    /// One triad alone.
    OneTriad(OneTriadReport),
    /// Both triads over temperature.
    Thermal(Box<ThermalReport>),
    /// One triad over temperature.
    ThermalTriad(Box<ThermalTriadReport>),
    /// Both triads from shots at unknown orientations.
    Field(Box<FieldReport>),
}

/// What every fit gives: its report, the blob (signed when a key was given), the
/// certificate when asked, and the verdict.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The report.
    pub report: Report,
    /// The calibration the blob holds.
    pub calibration: Calibration,
    /// The blob's bytes, signed when a key was given.
    pub blob: Vec<u8>,
    /// Whether the blob is to be written: it passes, or the run was forced.
    pub blob_written: bool,
    /// The certificate, when asked for.
    pub certificate: Option<Certificate>,
    /// Whether the blob may be written.
    pub verdict: Verdict,
}

impl Outcome {
    /// The certificate as JSON (pretty, a final newline), as it is saved and
    /// recorded.
    pub fn certificate_json(&self) -> Option<Result<String, serde_json::Error>> {
        self.certificate.as_ref().map(|c| {
            serde_json::to_string_pretty(c).map(|mut j| {
                j.push('\n');
                j
            })
        })
    }

    /// Adds the certificate to the records file `db` (created if absent), with the
    /// blob's bytes when the blob is written, a FAIL too. `None` without a
    /// certificate.
    pub fn record(&self, db: &Path) -> Option<Result<Added, RecordsError>> {
        let c = self.certificate.as_ref()?;
        let text = match self.certificate_json()? {
            Ok(t) => t,
            Err(e) => return Some(Err(RecordsError::Encode(e.to_string()))),
        };
        let kept = self.blob_written.then_some(self.blob.as_slice());
        Some(Records::record(db, c, &text, kept))
    }
}
