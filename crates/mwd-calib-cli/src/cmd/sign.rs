//! `mwd-calib sign`: adds a signature block to a coefficient blob.

use crate::atomic::write_atomic;
use crate::files::{same_file, Files};
use crate::input::{read_bounded, InputError, Location};
use crate::signing;
use anyhow::Result;
use clap::Args;
use mwd_core::blob::{Calibration, MAX_BLOB_LEN};
use std::path::PathBuf;

/// `mwd-calib sign` arguments.
#[derive(Debug, Args)]
pub struct SignArgs {
    /// The blob (*.cal).
    blob: PathBuf,
    /// The shop's private key (PKCS#8 PEM, `mwd-calib key generate`).
    #[arg(long, value_name = "KEY")]
    key: PathBuf,
    /// The signed blob to write (default: the blob itself, replaced atomically).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Replace an existing signature instead of refusing the blob.
    #[arg(long)]
    replace: bool,
}

/// Runs `mwd-calib sign`.
pub fn run(a: &SignArgs) -> Result<()> {
    let out = a.output.clone().unwrap_or_else(|| a.blob.clone());
    // Without -o the blob is signed in place, on purpose.
    let in_place = same_file(&out, &a.blob);
    Files::new()
        .input("--key", &a.key)
        .input_opt("the blob", (!in_place).then_some(a.blob.as_path()))
        .output("the signed blob (--output)", &out)
        .check()?;
    let key = signing::read_signing_key(&a.key)?;
    let bytes = read_bounded(&a.blob, MAX_BLOB_LEN as u64)?;
    let at = |e: String| InputError::new(Location::file(&a.blob), e);
    // Only a blob that decodes is signed: a signature vouches for a calibration.
    let cal = Calibration::decode(&bytes).map_err(|e| at(e.to_string()))?;
    let signed =
        mwd_calib::sign::sign_blob(&bytes, &key, a.replace).map_err(|e| at(format!("{e:#}")))?;
    write_atomic(&out, &signed)?;
    eprintln!(
        "wrote {} ({} bytes, probe {}, signed by key {})",
        out.display(),
        signed.len(),
        cal.probe_id,
        mwd_calib::digest::hex(&mwd_calib::sign::signing_key_id(&key))
    );
    Ok(())
}
