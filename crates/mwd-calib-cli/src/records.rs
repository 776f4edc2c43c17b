//! What the fleet's records file takes in: a certificate that validates against
//! `docs/certificate.schema.json` and agrees with its own data, and a blob that is
//! the one the certificate names, checked before anything is written.

use crate::calfile::LoadedBlob;
use crate::render::certificate::Seal;
use crate::signing::TrustedKey;
use anyhow::{anyhow, bail, Context as _, Result};
use mwd_calib::certificate::{self, sha256_hex, Certificate};
use mwd_calib::sign::{check_certificate, CertificateTrust};
use std::path::Path;
use time::format_description::well_known::Rfc3339;
use time::OffsetDateTime;

/// The JSON Schema every certificate must meet (compiled in: the binary checks
/// what the repository documents).
const SCHEMA: &str = include_str!("../../../docs/certificate.schema.json");

/// The certificate at `path`, schema-valid and self-consistent; and its text.
pub fn read_checked(path: &Path) -> Result<(Certificate, String)> {
    let (c, text) = crate::cmd::certificate::read_text(path)?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let schema: serde_json::Value =
        serde_json::from_str(SCHEMA).context("the compiled-in certificate schema")?;
    let validator = jsonschema::draft202012::new(&schema)
        .map_err(|e| anyhow!("the compiled-in certificate schema: {e}"))?;
    if let Some(e) = validator.iter_errors(&value).next() {
        let at = e.instance_path.to_string();
        bail!(
            "{}: does not match the certificate schema (docs/certificate.schema.json) at {}: {e}",
            path.display(),
            if at.is_empty() { "/" } else { at.as_str() }
        );
    }
    certificate::check(&c).map_err(|why| {
        anyhow!(
            "{}: not a certificate as mwd-calib wrote it (edited or damaged?): {why}",
            path.display()
        )
    })?;
    let id = &c.identity;
    let t = OffsetDateTime::parse(&id.fit_time, &Rfc3339).map_err(|e| {
        anyhow!(
            "{}: identity.fit_time {:?} is not an RFC 3339 time: {e}",
            path.display(),
            id.fit_time
        )
    })?;
    if i128::from(t.unix_timestamp()) != i128::from(id.fit_time_unix) {
        bail!(
            "{}: identity.fit_time {} is Unix {}, but identity.fit_time_unix is {}",
            path.display(),
            id.fit_time,
            t.unix_timestamp(),
            id.fit_time_unix
        );
    }
    Ok((c, text))
}

/// What `c`'s signature says against the `trusted` public keys, as a rendered
/// certificate shows it.
pub fn seal(c: &Certificate, trusted: &[TrustedKey]) -> Seal {
    let keys: Vec<[u8; 32]> = trusted.iter().map(|k| k.key.to_bytes()).collect();
    match check_certificate(c, &keys) {
        CertificateTrust::Verified(i) => Seal::Signed(format!(
            "by the shop key {} (verified against {})",
            c.signature.as_ref().map_or("?", |s| s.key_id.as_str()),
            trusted
                .get(i)
                .map_or_else(String::new, |k| k.path.display().to_string())
        )),
        CertificateTrust::Unsigned => Seal::Unsigned("the certificate carries no signature".into()),
        CertificateTrust::UnknownKey(id) if trusted.is_empty() => Seal::Unsigned(format!(
            "signed by key {id}, not checked (give --trusted-key)"
        )),
        CertificateTrust::UnknownKey(id) => {
            Seal::Unsigned(format!("signed by key {id}, which is not a trusted key"))
        }
        CertificateTrust::Invalid(i) => Seal::Unsigned(format!(
            "the signature does not verify against {}: edited after signing",
            trusted
                .get(i)
                .map_or_else(String::new, |k| k.path.display().to_string())
        )),
        CertificateTrust::Malformed(why) => {
            Seal::Unsigned(format!("a malformed signature ({why})"))
        }
    }
}

/// The blob at `path`, checked to be the one `c` names (digest, length, probe,
/// fit time, every coefficient).
pub fn check_blob(c: &Certificate, path: &Path) -> Result<Vec<u8>> {
    let blob = LoadedBlob::read(path)?;
    let named = &c.identity.blob;
    let digest = sha256_hex(&blob.bytes);
    if digest != named.sha256 || blob.bytes.len() as u64 != named.bytes {
        bail!(
            "{}: SHA-256 {digest} ({} bytes), but the certificate's blob is {} ({} bytes): not \
             the blob this certificate was made with",
            path.display(),
            blob.bytes.len(),
            named.sha256,
            named.bytes
        );
    }
    let cal = &blob.calibration;
    if cal.probe_id.as_str() != c.identity.probe_id || cal.fit_time != c.identity.fit_time_unix {
        bail!(
            "{}: probe {} fitted at Unix {}, the certificate says probe {} at Unix {}",
            path.display(),
            cal.probe_id,
            cal.fit_time,
            c.identity.probe_id,
            c.identity.fit_time_unix
        );
    }
    match &cal.model {
        mwd_core::blob::CalibrationModel::Constant(model) => {
            if c.thermal.is_some() {
                bail!(
                    "{}: a single-temperature blob, but the certificate is of a temperature model",
                    path.display()
                );
            }
            certificate::check_against_model(c, model)
        }
        mwd_core::blob::CalibrationModel::Thermal(model) => {
            certificate::check_against_thermal_model(c, model)
        }
        // Certificates are of two-triad calibrations (a one-triad fit writes none).
        m @ (mwd_core::blob::CalibrationModel::ConstantTriad { .. }
        | mwd_core::blob::CalibrationModel::ThermalTriad { .. }) => bail!(
            "{}: a calibration of the {} only; certificates and records are of two-triad calibrations",
            path.display(),
            m.sensors()
        ),
    }
    .map_err(|why| anyhow!("{}: does not match the certificate: {why}", path.display()))?;
    Ok(blob.bytes)
}

/// Adds the certificate at `cert` (and with `blob`, its blob) to the records file
/// `db` after [`read_checked`] and [`check_blob`]; `create_dir` makes the file's
/// folder when the file does not exist yet.
pub fn add(
    db: &Path,
    cert: &Path,
    blob: Option<&Path>,
    trusted: &[TrustedKey],
    create_dir: bool,
) -> Result<()> {
    let (c, text) = read_checked(cert)?;
    // With trusted keys, only a certificate signed by one of them is recorded.
    match seal(&c, trusted) {
        Seal::Unsigned(why) if !trusted.is_empty() => bail!(
            "{}: refused: {why} (records add --trusted-key records only certificates signed by a trusted key)",
            cert.display()
        ),
        Seal::Unsigned(why) => eprintln!(
            "mwd-calib: warning: {}: {why}; recorded without a signature check",
            cert.display()
        ),
        Seal::Signed(_) => {}
    }
    let bytes = blob.map(|b| check_blob(&c, b)).transpose()?;
    if create_dir && !db.exists() {
        if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| {
                format!("{}: cannot create the records directory", dir.display())
            })?;
        }
    }
    crate::deliver::record(db, &c, &text, bytes.as_deref())
}
