//! `mwd-calib key generate`: a calibration shop's Ed25519 signing key.

use crate::files::Files;
use crate::signing;
use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// `mwd-calib key` subcommands.
#[derive(Debug, Subcommand)]
pub enum KeyCommand {
    /// Make a new signing key: the private key (PKCS#8 PEM, mode 0600, never
    /// overwritten) and, with --public, its public key (SPKI PEM) for probes and
    /// surveyors.
    Generate(GenerateArgs),
}

/// `mwd-calib key generate` arguments.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// The private key file to create.
    #[arg(short, long)]
    output: PathBuf,
    /// Also write the public key here.
    #[arg(long, value_name = "FILE")]
    public: Option<PathBuf>,
}

/// Runs `mwd-calib key`.
pub fn run(c: &KeyCommand) -> Result<()> {
    match c {
        KeyCommand::Generate(a) => generate(a),
    }
}

fn generate(a: &GenerateArgs) -> Result<()> {
    // Both names are checked before either is written.
    for p in std::iter::once(&a.output).chain(a.public.as_ref()) {
        if std::fs::symlink_metadata(p).is_ok() {
            bail!(
                "{}: exists; a key file is never overwritten (remove it first, or choose another name)",
                p.display()
            );
        }
    }
    Files::new()
        .output("--output", &a.output)
        .output_opt("--public", a.public.as_deref())
        .check()?;
    let key = signing::generate()?;
    let public = signing::public_pem(&key)?;
    signing::write_new(&a.output, signing::private_pem(&key)?.as_bytes(), 0o600)?;
    if let Some(p) = &a.public {
        if let Err(e) = signing::write_new(p, public.as_bytes(), 0o644) {
            // No private key without the public one asked for.
            let _ = std::fs::remove_file(&a.output);
            return Err(e);
        }
    }
    eprintln!(
        "wrote {} (key id {}){}",
        a.output.display(),
        mwd_calib::digest::hex(&mwd_calib::sign::signing_key_id(&key)),
        a.public
            .as_ref()
            .map(|p| format!(" and {}", p.display()))
            .unwrap_or_default()
    );
    Ok(())
}
