//! The fit report's data: per position, how far the probe was off before and after
//! the correction (like the paper's Table 1), with QC, the fitted parameters, and
//! pass/fail against the accuracy spec. Rendering it (text, SVG) is the CLI's job;
//! this is what any front end shows, and what `fit --json` prints.

use crate::fit::{FitOptions, ProbeFit};
use crate::stand::{StandData, StandPosition};
use mwd_core::pipeline::SurveyCheck;
use mwd_core::{angle_difference, ProbeCorrection, ProbeModel, Survey};
use serde::Serialize;

/// The accuracy spec a fit is judged against.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spec {
    /// Allowed |ΔINC|, degrees.
    pub inc_deg: f64,
    /// Allowed |ΔAZ|, degrees.
    pub azi_deg: f64,
}

impl Default for Spec {
    /// The paper's spec: ±0.1° inclination, ±1° azimuth.
    fn default() -> Self {
        Self {
            inc_deg: 0.1,
            azi_deg: 1.0,
        }
    }
}

/// Errors of one position, degrees (measured − reference).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AngleErrors {
    /// Inclination error.
    pub inc: f64,
    /// Azimuth error (`None` near vertical).
    pub azi: Option<f64>,
    /// High-side error (`None` near vertical).
    pub hs: Option<f64>,
}

/// One row of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PositionReport {
    /// Position id.
    pub pos: String,
    /// Line of its first row in the stand file (when it came from one).
    pub line: Option<u64>,
    /// Samples averaged.
    pub samples: usize,
    /// Reference inclination.
    pub inc_ref: f64,
    /// Reference azimuth.
    pub azi_ref: f64,
    /// Reference high side.
    pub hs_ref: f64,
    /// Uncorrected errors.
    pub before: Option<AngleErrors>,
    /// Corrected errors.
    pub after: Option<AngleErrors>,
    /// Corrected Gtotal − 1 g, mg.
    pub g_total_dev_mg: Option<f64>,
    /// Corrected Btotal − reference, nT.
    pub b_total_dev_nt: Option<f64>,
    /// Corrected dip − reference, degrees.
    pub dip_dev_deg: Option<f64>,
    /// QC of the corrected survey (2.5 mg, 300 nT, 0.45°).
    pub qc_pass: bool,
    /// Largest accelerometer sample scatter (raw units).
    pub g_scatter: Option<f64>,
    /// Largest magnetometer sample scatter (raw units).
    pub b_scatter: Option<f64>,
}

/// Max and RMS of a set of errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Stats {
    /// Largest |error|.
    pub max_abs: f64,
    /// Root mean square.
    pub rms: f64,
}

fn stats(v: impl Iterator<Item = f64>) -> Stats {
    let v: Vec<f64> = v.collect();
    if v.is_empty() {
        return Stats::default();
    }
    Stats {
        max_abs: v.iter().fold(0.0, |m, x| m.max(x.abs())),
        rms: (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt(),
    }
}

/// ΔGTF is summarized only where INC is at least this far from vertical, degrees.
pub const GTF_MIN_INC_DEG: f64 = 5.0;

/// Summary statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Inclination errors before.
    pub inc_before: Stats,
    /// Azimuth errors before.
    pub azi_before: Stats,
    /// Inclination errors after.
    pub inc_after: Stats,
    /// Azimuth errors after.
    pub azi_after: Stats,
    /// High-side errors after.
    pub hs_after: Stats,
    /// Gravity-toolface errors after (ΔGTF), over the positions where toolface is
    /// well defined: reference INC within 5…175° (near vertical it is not).
    pub gtf_after: Stats,
    /// The spec.
    pub spec: Spec,
    /// Max errors after within the spec, and the field consistent with the
    /// reference ([`Summary::field_failures`] empty).
    pub pass: bool,
    /// Why the stand data disagree with the reference field, one sentence each
    /// (empty when they agree): the fitted local dip against the reference dip,
    /// beyond the QC dip tolerance.
    pub field_failures: Vec<String>,
    /// Positions failing QC after correction.
    pub qc_failures: usize,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The stand file.
    pub input: String,
    /// Probe id.
    pub probe_id: String,
    /// Linearization order.
    pub order: usize,
    /// `paper` (Q1 + Q2) or `refined` (Q1 + Q2 + least squares).
    pub method: Method,
    /// Reference field total, nT.
    pub field_total_nt: f64,
    /// Reference dip, degrees.
    pub dip_deg: f64,
    /// Data rows read.
    pub rows: usize,
    /// Per position.
    pub positions: Vec<PositionReport>,
    /// Summary.
    pub summary: Summary,
    /// The fit (parameters, uncertainties, stages).
    pub fit: ProbeFit,
    /// Warnings.
    pub warnings: Vec<String>,
}

fn errors(s: &Survey<f64>, inc: f64, azi: f64, hs: f64) -> AngleErrors {
    let defined = inc > 0.5 && inc < 179.5;
    AngleErrors {
        inc: s.inclination - inc,
        azi: s
            .azimuth
            .filter(|_| defined)
            .map(|a| angle_difference(a, azi)),
        hs: s
            .gravity_toolface
            .filter(|_| defined)
            .map(|t| angle_difference(t, hs)),
    }
}

/// Which stages a fit ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's Q1 and Q2, then the joint least-squares refinement.
    Refined,
    /// The paper's Q1 and Q2 only.
    Paper,
}

impl Method {
    /// The method `opts` ask for.
    pub fn of(opts: &FitOptions) -> Self {
        if opts.paper_only {
            Method::Paper
        } else {
            Method::Refined
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::Refined => "refined",
            Method::Paper => "paper",
        })
    }
}

/// One position's errors before (identity correction) and after `fit`, and QC.
fn position_report(
    p: &StandPosition,
    line: Option<u64>,
    before: &ProbeCorrection<f64>,
    after: &ProbeCorrection<f64>,
    check: &SurveyCheck<f64>,
) -> PositionReport {
    // The position's mean reading is one independent sample: correction, survey
    // and QC as the probe's pipeline does them, without its filters.
    let sb = before.correct(p.g_raw, p.b_raw);
    let sa = after.correct(p.g_raw, p.b_raw);
    let sb = check.survey(sb.0, sb.1).ok().map(|c| c.survey);
    let checked = check.survey(sa.0, sa.1).ok();
    let sa = checked.map(|c| c.survey);
    let qc = checked.map(|c| c.qc);
    PositionReport {
        pos: p.id.clone(),
        line,
        samples: p.samples,
        inc_ref: p.inc,
        azi_ref: p.azi,
        hs_ref: p.hs,
        before: sb.map(|s| errors(&s, p.inc, p.azi, p.hs)),
        after: sa.map(|s| errors(&s, p.inc, p.azi, p.hs)),
        g_total_dev_mg: qc.map(|q| q.g_total.deviation * 1e3),
        b_total_dev_nt: qc.and_then(|q| q.b_total.map(|c| c.deviation)),
        dip_dev_deg: qc.and_then(|q| q.dip.map(|c| c.deviation)),
        qc_pass: qc.is_some_and(|q| q.pass()),
        g_scatter: p.g_scatter,
        b_scatter: p.b_scatter,
    }
}

/// The statistics of the positions' errors and the verdict against `spec`.
fn summary(positions: &[PositionReport], spec: Spec) -> Summary {
    let pick = |f: fn(&PositionReport) -> Option<f64>| stats(positions.iter().filter_map(f));
    let (inc_after, azi_after) = (
        pick(|p| p.after.map(|e| e.inc)),
        pick(|p| p.after.and_then(|e| e.azi)),
    );
    let all_surveyed = positions.iter().all(|p| p.after.is_some());
    Summary {
        inc_before: pick(|p| p.before.map(|e| e.inc)),
        azi_before: pick(|p| p.before.and_then(|e| e.azi)),
        inc_after,
        azi_after,
        hs_after: pick(|p| p.after.and_then(|e| e.hs)),
        gtf_after: stats(
            positions
                .iter()
                .filter(|p| (GTF_MIN_INC_DEG..=180.0 - GTF_MIN_INC_DEG).contains(&p.inc_ref))
                .filter_map(|p| p.after.and_then(|e| e.hs)),
        ),
        spec,
        pass: all_surveyed
            && inc_after.max_abs <= spec.inc_deg
            && azi_after.max_abs <= spec.azi_deg,
        field_failures: Vec::new(),
        qc_failures: positions.iter().filter(|p| !p.qc_pass).count(),
    }
}

/// Evaluates `fit` (made with `opts`) on the stand positions it was fitted to.
/// `input` names the stand data (a file name) and `probe_id` the probe, for the
/// report's heading.
pub fn build(
    input: &str,
    probe_id: &str,
    stand: &StandData,
    fit: &ProbeFit,
    opts: &FitOptions,
    spec: Spec,
) -> FitReport {
    let model = fit.model();
    build_with(input, probe_id, stand, fit, opts, spec, |_| model)
}

/// [`build`] with each position corrected by its own model, `after(position)`: a
/// thermal fit's model at the position's temperature (the certificate of a thermal
/// fit); `fit` gives the parameters, dip and warnings reported.
pub fn build_with(
    input: &str,
    probe_id: &str,
    stand: &StandData,
    fit: &ProbeFit,
    opts: &FitOptions,
    spec: Spec,
    after: impl Fn(&StandPosition) -> ProbeModel<f64>,
) -> FitReport {
    let before = ProbeCorrection::new(&ProbeModel::<f64>::identity());
    // The stand reader checked the field; should it still be unusable, the verdict
    // fails below, saying so, and QC checks |G| only.
    let reference =
        mwd_core::ReferenceField::new(1.0, Some(stand.field.b_total), Some(stand.field.dip));
    let check = SurveyCheck {
        reference: reference.unwrap_or_else(|_| mwd_core::ReferenceField::gravity_only()),
        limits: mwd_core::QcLimits::industry(),
    };
    let positions: Vec<PositionReport> = stand
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let line = stand.lines.get(i).copied();
            position_report(p, line, &before, &ProbeCorrection::new(&after(p)), &check)
        })
        .collect();
    let mut summary = summary(&positions, spec);
    let dip_tol = mwd_core::QcLimits::<f64>::industry().dip();
    let dip_off = fit.fitted_dip_deg - stand.field.dip;
    if dip_off.is_nan() || dip_off.abs() > dip_tol {
        summary.field_failures.push(format!(
            "the stand data give a local dip of {:.3}° but the reference dip is {:.3}° ({:+.3}°, beyond the {dip_tol}° dip tolerance): the reference field or the stand is wrong",
            fit.fitted_dip_deg, stand.field.dip, dip_off
        ));
    }
    if let Err(e) = reference {
        summary
            .field_failures
            .push(format!("the reference field is unusable: {e}"));
    }
    summary.pass = summary.pass && summary.field_failures.is_empty();
    let mut warnings = fit.warnings.clone();
    if summary.qc_failures > 0 {
        warnings.push(format!(
            "{} position(s) fail QC after correction",
            summary.qc_failures
        ));
    }
    FitReport {
        input: input.to_string(),
        probe_id: probe_id.to_string(),
        order: opts.order,
        method: Method::of(opts),
        field_total_nt: stand.field.b_total,
        dip_deg: stand.field.dip,
        rows: stand.rows,
        positions,
        summary,
        fit: fit.clone(),
        warnings,
    }
}
