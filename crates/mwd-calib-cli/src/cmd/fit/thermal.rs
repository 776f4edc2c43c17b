//! `mwd-calib fit` over temperature: several stand files (plateaus of one probe),
//! or one file whose `temp` column holds several plateaus. Prints a per-plateau
//! summary (each plateau's own fit and the thermal model at its positions) and the
//! thermal model's coefficients with σ, then writes the temperature-compensated
//! blob (format version 2) when the model, as the blob stores it, meets the spec at
//! every position. Asked, it writes the certificate (JSON, HTML or PDF) of the
//! model as the blob stores it, and records it (`--record`), a FAIL too.

use crate::deliver::{deliver, Deliveries};
use anyhow::{anyhow, Result};
use clap::Args;
use mwd_calib::fit::{self, Degrees, FitOptions, ThermalOptions};
use mwd_calib::read::stand::StandData;
use mwd_calib::report::Spec;
use mwd_calib::run::{self, RunContext};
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

/// Fits over temperature and delivers the outcome (see the module docs).
pub(crate) fn run(
    first: &Path,
    data: &StandData,
    fit_opts: FitOptions,
    a: &ThermalArgs,
    spec: Spec,
    ctx: &RunContext<'_>,
    deliveries: &Deliveries<'_>,
) -> Result<()> {
    let plateaus = fit::group_plateaus(&data.positions, a.plateau_gap)
        .map_err(|e| anyhow!("{}: {e}", first.display()))?
        .len();
    let opts = ThermalOptions {
        fit: fit_opts,
        degrees: a.degrees(plateaus),
        plateau_gap_c: a.plateau_gap,
        cross_validate: !a.no_cross_validation,
    };
    let outcome = run::fit_thermal(data, &opts, spec, ctx)?;
    deliver(&outcome, deliveries)
}

/// Fits the one triad `data` holds over temperature and delivers the outcome.
pub(crate) fn run_one_triad(
    first: &Path,
    data: &StandData,
    fit_opts: FitOptions,
    a: &ThermalArgs,
    spec_inc: f64,
    ctx: &RunContext<'_>,
    deliveries: &Deliveries<'_>,
) -> Result<()> {
    let plateaus = fit::group_plateaus(&data.positions, a.plateau_gap)
        .map_err(|e| anyhow!("{}: {e}", first.display()))?
        .len();
    let opts = ThermalOptions {
        fit: fit_opts,
        degrees: a.degrees(plateaus),
        plateau_gap_c: a.plateau_gap,
        cross_validate: false,
    };
    let outcome = run::fit_thermal_one_triad(data, &opts, spec_inc, ctx)?;
    deliver(&outcome, deliveries)
}
