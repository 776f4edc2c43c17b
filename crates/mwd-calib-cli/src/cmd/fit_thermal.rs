//! `mwd-calib fit` over temperature: several stand files (plateaus of one probe),
//! or one file whose `temp` column holds several plateaus. Prints a per-plateau
//! summary (each plateau's own fit and the thermal model at its positions) and the
//! thermal model's coefficients with σ, then writes the temperature-compensated
//! blob (format version 2) when the model, as the blob stores it, meets the spec at
//! every position. Asked, it writes the certificate (JSON, HTML or PDF) of the
//! model as the blob stores it, and records it (`--record`), a FAIL too.

use super::json_text;
use crate::atomic::{write_atomic, write_output};
use anyhow::{anyhow, bail, Result};
use clap::Args;
use mwd_calib::certificate::{self, sha256_hex, FileDigest, Source};
use mwd_calib::fit::{self, Degrees, FitOptions, ThermalFit, ThermalOptions};
use mwd_calib::report::Spec;
use mwd_calib::stand::{self, FieldOverrides, StandData, StandPosition};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The thermal flags of `mwd-calib fit`.
#[derive(Debug, Args)]
pub struct ThermalArgs {
    /// Degree in τ of every parameter's temperature drift, 0…3, at most plateaus − 1
    /// (default: min(2, plateaus − 1)).
    #[arg(long)]
    temp_degree: Option<usize>,
    /// Degree of the offsets' (c0) drift (overrides --temp-degree).
    #[arg(long)]
    temp_degree_offsets: Option<usize>,
    /// Degree of the scales' (c1) drift.
    #[arg(long)]
    temp_degree_scales: Option<usize>,
    /// Degree of the higher linearization terms' (c2, c3) drift.
    #[arg(long)]
    temp_degree_higher: Option<usize>,
    /// Degree of the non-orthogonality's drift.
    #[arg(long)]
    temp_degree_nonorth: Option<usize>,
    /// Degree of the misalignment's drift.
    #[arg(long)]
    temp_degree_misalignment: Option<usize>,
    /// Position temperatures further apart than this start a new plateau, °C.
    #[arg(long, default_value_t = 5.0)]
    plateau_gap: f64,
    /// Skip the leave-one-plateau-out cross-validation (it chooses the default
    /// degree where the plateaus can test it, and is reported).
    #[arg(long)]
    no_cross_validation: bool,
}

impl ThermalArgs {
    /// `--plateau-gap`, °C.
    pub(crate) fn plateau_gap(&self) -> f64 {
        self.plateau_gap
    }

    fn any_degree(&self) -> bool {
        [
            self.temp_degree,
            self.temp_degree_offsets,
            self.temp_degree_scales,
            self.temp_degree_higher,
            self.temp_degree_nonorth,
            self.temp_degree_misalignment,
        ]
        .iter()
        .any(Option::is_some)
    }

    /// The degrees asked for, or `None` for the library's default.
    fn degrees(&self, plateaus: usize) -> Option<Degrees> {
        if !self.any_degree() {
            return None;
        }
        let base = self
            .temp_degree
            .unwrap_or_else(|| 2.min(plateaus.saturating_sub(1)));
        Some(Degrees {
            offsets: self.temp_degree_offsets.unwrap_or(base),
            scales: self.temp_degree_scales.unwrap_or(base),
            higher: self.temp_degree_higher.unwrap_or(base),
            non_orthogonality: self.temp_degree_nonorth.unwrap_or(base),
            misalignment: self.temp_degree_misalignment.unwrap_or(base),
        })
    }
}

/// True when the fit must model temperature: more than one file, a degree asked
/// for, or a file whose temperatures form several plateaus.
pub(crate) fn wants_thermal(more: &[PathBuf], stand: &StandData, a: &ThermalArgs) -> bool {
    !more.is_empty()
        || a.any_degree()
        || fit::group_plateaus(&stand.positions, a.plateau_gap).is_ok_and(|g| g.len() >= 2)
}

/// All positions of all files; ids get their file's stem when there are several
/// files (each plateau's file usually reuses the same position names). With
/// `digests`, each further file is read once, hashed and parsed from memory, and
/// its digest pushed there.
fn combine(
    first: &Path,
    stand: StandData,
    more: &[PathBuf],
    overrides: FieldOverrides,
    mut digests: Option<&mut Vec<FileDigest>>,
) -> Result<StandData> {
    if more.is_empty() {
        return Ok(stand);
    }
    let stem = |p: &Path| {
        p.file_stem()
            .map_or_else(|| p.display().to_string(), |s| s.to_string_lossy().into())
    };
    let tag = |p: &Path, v: Vec<StandPosition>| -> Vec<StandPosition> {
        v.into_iter()
            .map(|mut x| {
                x.id = format!("{}:{}", stem(p), x.id);
                x
            })
            .collect()
    };
    let mut all = stand.clone();
    all.positions = tag(first, stand.positions);
    all.lines.clear();
    // The same file twice would count its positions twice (σ too small, and one
    // plateau passed off as a temperature model): refused, as found by an
    // adversarial pass.
    let mut seen = vec![std::fs::canonicalize(first).unwrap_or_else(|_| first.to_path_buf())];
    for path in more {
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        if let Some(earlier) = seen.iter().position(|p| *p == canonical) {
            let name = if earlier == 0 {
                first.display().to_string()
            } else {
                more.get(earlier - 1)
                    .map_or_else(String::new, |p| p.display().to_string())
            };
            bail!(
                "{}: the same file as {name}, given twice: each plateau's stand file once",
                path.display()
            );
        }
        seen.push(canonical);
    }
    for path in more {
        let s = match digests.as_deref_mut() {
            Some(d) => {
                let bytes = mwd_calib::spreadsheet::read_bytes(path)?;
                let s = stand::parse_bytes_in(
                    path,
                    &bytes,
                    None,
                    overrides,
                    &mwd_calib::profile::Profile::default(),
                )?;
                d.push(super::fit::digest(path, &bytes));
                s
            }
            None => stand::read(path, overrides)?,
        };
        let (f, g) = (s.field, all.field);
        if (f.b_total - g.b_total).abs() > 1e-9 * g.b_total || (f.dip - g.dip).abs() > 1e-9 {
            bail!(
                "{}: reference field {} nT, dip {}° differs from {}'s {} nT, dip {}°: every plateau of a thermal fit must be made in one field (or give --field-total and --dip)",
                path.display(),
                f.b_total,
                f.dip,
                first.display(),
                g.b_total,
                g.dip
            );
        }
        // One probe's calibration: a file whose `# probe` names another is
        // refused (a file that names none is taken as the others').
        if let (Some(p), Some(q)) = (&s.probe, &all.probe) {
            if p != q {
                bail!(
                    "{}: `# probe = {p}`, but {} is of probe {q}: every plateau of a thermal fit must be of one probe",
                    path.display(),
                    first.display()
                );
            }
        }
        if all.probe.is_none() {
            all.probe.clone_from(&s.probe);
        }
        all.rows += s.rows;
        all.positions.extend(tag(path, s.positions));
    }
    Ok(all)
}

/// The certificate and record a thermal fit was asked for, with what only the
/// caller knows.
#[derive(Debug, Clone)]
pub(crate) struct CertificatePlan {
    /// The first stand file's digest (the others are read here).
    pub first: FileDigest,
    /// `--certificate-json`.
    pub json: Option<PathBuf>,
    /// `--certificate` (HTML or PDF).
    pub document: Option<PathBuf>,
    /// `--record`.
    pub record: Option<PathBuf>,
    /// `--stand-id`.
    pub stand_id: Option<String>,
    /// `--operator`.
    pub operator: Option<String>,
    /// The fit time, RFC 3339.
    pub fit_time: String,
    /// Where the reference total, dip and declination came from.
    pub sources: [Source; 3],
    /// Declination, degrees.
    pub declination_deg: Option<f64>,
}

/// Where and when the blob goes, and what it must meet.
#[derive(Debug, Clone)]
pub(crate) struct BlobPlan {
    /// The blob to write.
    pub output: PathBuf,
    /// Its probe id.
    pub probe_id: String,
    /// Its fit time, Unix seconds.
    pub fit_time: u64,
    /// Write even when the spec is missed.
    pub force: bool,
    /// Allowed |ΔINC|, degrees.
    pub spec_inc: f64,
    /// Allowed |ΔAZ|, degrees (positions with INC 5…175°, as the plain fit).
    pub spec_azi: f64,
    /// `--sign`: the key the blob is signed with.
    pub signing_key: Option<ed25519_dalek::SigningKey>,
}

/// The blob model's worst errors over all positions: (max |ΔINC|, max |ΔAZ| over
/// INC 5…175°, positions that could not be surveyed).
fn blob_errors(
    cal: &mwd_core::blob::Calibration,
    positions: &[StandPosition],
) -> (f64, f64, usize) {
    let errors = fit::errors_with(positions, |t| match cal.model.at(Some(t)) {
        Ok((m, _)) => m,
        // A constant model needs no temperature; a thermal one was given one.
        Err(_) => mwd_core::ProbeModel::identity(),
    });
    let (mut inc, mut azi, mut failed) = (0.0_f64, 0.0_f64, 0);
    for (p, e) in positions.iter().zip(errors) {
        let Some(e) = e else {
            failed += 1;
            continue;
        };
        inc = inc.max(e.inc.abs());
        if (5.0..=175.0).contains(&p.inc) {
            match e.azi {
                Some(a) => azi = azi.max(a.abs()),
                None => failed += 1,
            }
        }
    }
    (inc, azi, failed)
}

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// The text report.
fn text(inputs: &str, data: &StandData, t: &ThermalFit) -> String {
    let mut s = String::new();
    let d = &t.degrees;
    let _ = writeln!(
        s,
        "thermal fit of {} positions from {inputs}: {} plateaus, calibrated range {:.2}…{:.2} °C",
        data.positions.len(),
        t.plateaus.len(),
        t.range_c.0,
        t.range_c.1
    );
    let _ = writeln!(
        s,
        "degrees in τ = (T − {:.2} °C) / {:.2} °C: offsets {}, scales {}, higher terms {}, non-orthogonality {}, misalignment {}\n",
        t.model.range.mid(),
        t.model.range.half(),
        d.offsets,
        d.scales,
        d.higher,
        d.non_orthogonality,
        d.misalignment
    );
    let _ = writeln!(
        s,
        "{:>9} {:>9} {:>17}   {:>22}   {:>22}",
        "plateau",
        "positions",
        "temperatures",
        "own fit max |ΔINC| |ΔAZ|",
        "thermal max |ΔINC| |ΔAZ|"
    );
    let errors = t.errors_at(&data.positions);
    for p in &t.plateaus {
        let own = p.fit.model();
        let c = mwd_core::ProbeCorrection::new(&own);
        let own_err: Vec<(f64, Option<f64>)> = p
            .positions
            .iter()
            .filter_map(|i| data.positions.get(*i))
            .filter_map(|x| {
                let (g, b) = c.correct(x.g_raw, x.b_raw);
                let sv = mwd_core::Survey::from_vectors(g, b).ok()?;
                Some((
                    sv.inclination - x.inc,
                    sv.azimuth.map(|a| mwd_core::angle_difference(a, x.azi)),
                ))
            })
            .collect();
        let th: Vec<_> = p
            .positions
            .iter()
            .filter_map(|i| errors.get(*i).copied().flatten())
            .collect();
        let _ = writeln!(
            s,
            "{:>6} °C {:>9} {:>7.2}…{:<7.2} °C   {:>10.4}° {:>10.4}°   {:>10.4}° {:>10.4}°",
            crate::render::certificate_thermal::temp_text(p.temp_c),
            p.positions.len(),
            p.min_c,
            p.max_c,
            max_abs(own_err.iter().map(|e| e.0)),
            max_abs(own_err.iter().filter_map(|e| e.1)),
            max_abs(th.iter().map(|e| e.inc)),
            max_abs(th.iter().filter_map(|e| e.azi)),
        );
    }
    if let Some(c) = &t.degree_choice {
        let _ = writeln!(s, "\ndegrees: {}", c.how);
        if !c.checks.is_empty() {
            let _ = writeln!(
                s,
                "leave-one-plateau-out (fit without the plateau, survey it; RMS pointing = √(ΔINC² + (sin INC·ΔAZ)²)):"
            );
            let _ = writeln!(
                s,
                "  {:>6}  {:>9}  {:>10}  {:>10}  {:>12}",
                "degree", "left out", "max |ΔINC|", "max |ΔAZ|", "RMS pointing"
            );
            for chk in &c.checks {
                for h in &chk.held_out {
                    let _ = writeln!(
                        s,
                        "  {:>6}  {:>6} °C  {:>9.4}°  {:>9.4}°  {:>11.4}°{}",
                        chk.degree,
                        crate::render::certificate_thermal::temp_text(h.temp_c),
                        h.max_inc_deg,
                        h.max_azi_deg,
                        h.rms_pointing_deg,
                        if h.interior {
                            ""
                        } else {
                            "  (end plateau: outside the others' range, clamped)"
                        }
                    );
                }
                if let Some(sc) = chk.score_deg {
                    let _ = writeln!(
                        s,
                        "  {:>6}  interior plateaus: RMS pointing {sc:.4}°",
                        chk.degree
                    );
                }
            }
        }
    }
    let _ = writeln!(s, "\ncoefficients (value ± σ; unit per τ^k):");
    for e in &t.parameters {
        let p = e.parameter;
        let _ = writeln!(
            s,
            "  {:<36} {:>16.9e} ± {:<10.3e} {}",
            p.to_string(),
            e.value,
            e.sigma,
            p.name.unit(p.sensor)
        );
    }
    let _ = writeln!(
        s,
        "\njoint refinement (Levenberg–Marquardt, noise-weighted):"
    );
    for st in &t.stages {
        let _ = writeln!(
            s,
            "  {}: cost {:.4} → {:.4} ({} iterations, {} degrees of freedom)",
            st.name(),
            st.cost_start,
            st.cost_end,
            st.iterations,
            st.degrees_of_freedom.unwrap_or(0)
        );
    }
    let _ = writeln!(s, "fitted local dip {:.4}°", t.fitted_dip_deg);
    for w in &t.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}

/// Fits over temperature, prints the report and writes the blob (see the module docs).
#[allow(clippy::too_many_arguments)]
pub(crate) fn run(
    first: &Path,
    stand: StandData,
    more: &[PathBuf],
    overrides: FieldOverrides,
    fit_opts: FitOptions,
    a: &ThermalArgs,
    json: bool,
    blob: &BlobPlan,
    certificate: Option<&CertificatePlan>,
) -> Result<()> {
    let mut digests = certificate.map(|c| vec![c.first.clone()]);
    let data = combine(first, stand, more, overrides, digests.as_mut())?;
    let plateaus = fit::group_plateaus(&data.positions, a.plateau_gap)
        .map_err(|e| anyhow!("{}: {e}", first.display()))?
        .len();
    let opts = ThermalOptions {
        fit: fit_opts,
        degrees: a.degrees(plateaus),
        plateau_gap_c: a.plateau_gap,
        cross_validate: !a.no_cross_validation,
    };
    let mut names = vec![first.display().to_string()];
    names.extend(more.iter().map(|p| p.display().to_string()));
    let inputs = names.join(", ");
    let t = fit::fit_thermal(&data.positions, &data.field, &opts)
        .map_err(|e| anyhow!("{inputs}: {e}"))?;
    let out = if json {
        json_text(&t)?
    } else {
        text(&inputs, &data, &t)
    };
    write_output(None, out.as_bytes())?;
    let out = &blob.output;
    let cal = mwd_core::blob::Calibration::thermal(&blob.probe_id, blob.fit_time, &t.model)
        .map_err(|e| anyhow!("{inputs}: cannot make the blob: {e}"))?;
    let bytes = cal
        .to_bytes()
        .map_err(|e| anyhow!("{inputs}: cannot make the blob: {e}"))?;
    let bytes = match &blob.signing_key {
        Some(k) => crate::signing::sign_blob(&bytes, k, false)?,
        None => bytes.to_vec(),
    };
    let (inc, azi, failed) = blob_errors(&cal, &data.positions);
    let meets = failed == 0 && inc <= blob.spec_inc && azi <= blob.spec_azi;
    // The verdict, as the single-temperature report states it (a new-user pass
    // found the thermal report had none).
    if !json {
        let mut v = format!(
            "\nspec ±{}° INC, ±{}° AZ: {} (the model as the blob stores it, every position at its own temperature: max |ΔINC| {inc:.4}°, max |ΔAZ| {azi:.4}°",
            blob.spec_inc,
            blob.spec_azi,
            if meets { "PASS" } else { "FAIL" }
        );
        if failed > 0 {
            let _ = write!(v, "; {failed} position(s) cannot be surveyed");
        }
        v.push_str(")\n");
        write_output(None, v.as_bytes())?;
    }
    if let (Some(plan), Some(inputs_digests), mwd_core::blob::CalibrationModel::Thermal(stored)) =
        (certificate, digests, &cal.model)
    {
        let ctx = certificate::Context {
            stand_id: plan.stand_id.clone(),
            operator: plan.operator.clone(),
            fit_time: plan.fit_time.clone(),
            fit_time_unix: blob.fit_time,
            software: certificate::Software {
                name: "mwd-calib".into(),
                version: env!("CARGO_PKG_VERSION").into(),
            },
            inputs: inputs_digests,
            profile: None,
            schedule: None,
            blob: FileDigest {
                name: out.display().to_string(),
                sha256: sha256_hex(&bytes),
                bytes: bytes.len() as u64,
            },
            blob_written: blob.force || meets,
            sources: plan.sources,
            declination_deg: plan.declination_deg,
        };
        let spec = Spec {
            inc_deg: blob.spec_inc,
            azi_deg: blob.spec_azi,
        };
        let cert = certificate::build_thermal(
            &inputs,
            &blob.probe_id,
            &data,
            &t,
            stored,
            &opts.fit,
            spec,
            ctx,
        );
        certificate::check(&cert)
            .map_err(|why| anyhow!("{inputs}: the thermal certificate is inconsistent: {why}"))?;
        let text = json_text(&cert)?;
        if let Some(path) = &plan.json {
            write_atomic(path, text.as_bytes())?;
            eprintln!("wrote certificate {}", path.display());
        }
        if let Some(path) = &plan.document {
            let format = super::certificate::Format::of(None, path)?;
            write_atomic(path, &super::certificate::render(&cert, format)?)?;
            eprintln!("wrote certificate {}", path.display());
        }
        if let Some(db) = &plan.record {
            let kept = (blob.force || meets).then_some(bytes.as_slice());
            super::records::record(db, &cert, &text, kept)?;
        }
    }
    if failed > 0 && !blob.force {
        bail!(
            "{inputs}: the temperature model cannot survey {failed} position(s); {} not written (use --force to write it anyway)",
            out.display()
        );
    }
    if (inc > blob.spec_inc || azi > blob.spec_azi) && !blob.force {
        bail!(
            "the temperature model misses the spec at some position (max |ΔINC| {inc:.4}° against {}°, max |ΔAZ| {azi:.4}° against {}°); {} not written (use --force to write it anyway)",
            blob.spec_inc,
            blob.spec_azi,
            out.display()
        );
    }
    write_atomic(out, &bytes)?;
    eprintln!(
        "wrote {} ({} bytes, format version 2, temperature model over {:.2}…{:.2} °C, probe {}; max |ΔINC| {inc:.4}°, max |ΔAZ| {azi:.4}° as stored)",
        out.display(),
        bytes.len(),
        t.model.range.min(),
        t.model.range.max(),
        blob.probe_id
    );
    Ok(())
}
