//! The fit report's data: per position, how far the probe was off before and after
//! the correction (like the paper's Table 1), with QC, the fitted parameters, and
//! pass/fail against the accuracy spec. Rendering it (text, SVG) is the CLI's job;
//! this is what any front end shows, and what `fit --json` prints.

use crate::fit::{FitOptions, ProbeFit};
use crate::read::stand::{StandData, StandPosition};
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

// ---- one triad fitted alone ----

/// One position of a one-triad fit: the errors the triad alone can show.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OnePositionReport {
    /// Position id.
    pub pos: String,
    /// Line of its first row in the stand file.
    pub line: Option<u64>,
    /// Samples averaged.
    pub samples: usize,
    /// Reference inclination.
    pub inc_ref: f64,
    /// Reference azimuth.
    pub azi_ref: f64,
    /// Reference high side.
    pub hs_ref: f64,
    /// Accelerometer: ΔINC uncorrected (the raw readings taken as g), degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inc_before: Option<f64>,
    /// Accelerometer: ΔINC corrected, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inc_after: Option<f64>,
    /// Accelerometer: ΔGTF corrected, degrees (`None` near vertical).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gtf_after: Option<f64>,
    /// Accelerometer: corrected Gtotal − 1 g, mg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub g_total_dev_mg: Option<f64>,
    /// Magnetometer: corrected Btotal − reference, nT.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b_total_dev_nt: Option<f64>,
    /// Magnetometer: ΔMTF corrected, degrees (`None` with the field along the
    /// tool axis).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mtf_after: Option<f64>,
    /// Magnetometer: corrected dip − reference against the gravity the stand
    /// angles imply, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dip_dev_deg: Option<f64>,
    /// QC of what the triad measures (2.5 mg; or 300 nT and 0.45°).
    pub qc_pass: bool,
    /// Largest sample scatter (raw units).
    pub scatter: Option<f64>,
}

/// The summary of a one-triad fit: the accelerometer's ΔINC and ΔGTF, or the
/// magnetometer's ΔBtotal, ΔMTF and Δdip; no azimuth (one triad has none).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OneSummary {
    /// ΔINC before (accelerometer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inc_before: Option<Stats>,
    /// ΔINC after (accelerometer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inc_after: Option<Stats>,
    /// ΔGTF after, over the positions with reference INC within 5…175°
    /// (accelerometer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gtf_after: Option<Stats>,
    /// Gtotal − 1 g after, mg (accelerometer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub g_total_mg: Option<Stats>,
    /// Btotal − reference after, nT (magnetometer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b_total_nt: Option<Stats>,
    /// ΔMTF after (magnetometer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mtf_after: Option<Stats>,
    /// Δdip after (magnetometer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dip_after: Option<Stats>,
    /// The inclination spec (the accelerometer's verdict).
    pub inc_spec_deg: f64,
    /// Accelerometer: every position surveyed and max |ΔINC| within the spec.
    /// Magnetometer: every position within the Btotal and dip QC tolerances.
    pub pass: bool,
    /// Positions failing QC after correction.
    pub qc_failures: usize,
}

/// The report of a one-triad fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OneTriadReport {
    /// The stand file.
    pub input: String,
    /// Probe id.
    pub probe_id: String,
    /// `accelerometer` or `magnetometer`.
    pub sensors: mwd_core::SensorSet,
    /// Linearization order.
    pub order: usize,
    /// `paper` or `refined`.
    pub method: Method,
    /// Reference field total, nT (magnetometer only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field_total_nt: Option<f64>,
    /// Reference dip, degrees (magnetometer only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dip_deg: Option<f64>,
    /// Data rows read.
    pub rows: usize,
    /// Per position.
    pub positions: Vec<OnePositionReport>,
    /// Summary.
    pub summary: OneSummary,
    /// The fit.
    pub fit: crate::fit::OneTriadFit,
    /// Warnings.
    pub warnings: Vec<String>,
}

/// Evaluates a one-triad fit on the stand positions it was fitted to.
pub fn build_one(
    input: &str,
    probe_id: &str,
    stand: &StandData,
    fit: &crate::fit::OneTriadFit,
    opts: &FitOptions,
    inc_spec_deg: f64,
) -> OneTriadReport {
    use mwd_core::{
        ideal_vectors, EarthField, GravitySurvey, Orientation, Sensor, TriadCorrection,
    };
    let magnetometer = fit.sensor == Sensor::Magnetometer;
    let after = TriadCorrection::new(&fit.fit.model);
    let limits = mwd_core::QcLimits::<f64>::industry();
    let field = stand.field;
    let earth = EarthField {
        gravity: 1.0,
        b_total: field.b_total,
        dip: field.dip,
    };
    let positions: Vec<OnePositionReport> = stand
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut r = OnePositionReport {
                pos: p.id.clone(),
                line: stand.lines.get(i).copied(),
                samples: p.samples,
                inc_ref: p.inc,
                azi_ref: p.azi,
                hs_ref: p.hs,
                inc_before: None,
                inc_after: None,
                gtf_after: None,
                g_total_dev_mg: None,
                b_total_dev_nt: None,
                mtf_after: None,
                dip_dev_deg: None,
                qc_pass: false,
                scatter: if magnetometer {
                    p.b_scatter
                } else {
                    p.g_scatter
                },
            };
            if magnetometer {
                let (g_ref, b_ref) = ideal_vectors(
                    Orientation {
                        inclination: p.inc,
                        azimuth: p.azi,
                        toolface: p.hs,
                    },
                    earth,
                );
                let b = after.correct(p.b_raw);
                if let (Ok(s), Ok(truth)) = (
                    mwd_core::Survey::from_vectors(g_ref, b),
                    mwd_core::Survey::from_vectors(g_ref, b_ref),
                ) {
                    r.b_total_dev_nt = Some(s.b_total - field.b_total);
                    r.mtf_after = s
                        .magnetic_toolface
                        .zip(truth.magnetic_toolface)
                        .map(|(a, t)| angle_difference(a, t));
                    r.dip_dev_deg = Some(s.dip - field.dip);
                    r.qc_pass = (s.b_total - field.b_total).abs() <= limits.b_total()
                        && (s.dip - field.dip).abs() <= limits.dip();
                }
            } else {
                let defined = p.inc > 0.5 && p.inc < 179.5;
                if let Ok(s) = GravitySurvey::from_gravity(p.g_raw) {
                    r.inc_before = Some(s.inclination - p.inc);
                }
                if let Ok(s) = GravitySurvey::from_gravity(after.correct(p.g_raw)) {
                    r.inc_after = Some(s.inclination - p.inc);
                    r.gtf_after = s
                        .gravity_toolface
                        .filter(|_| defined)
                        .map(|t| angle_difference(t, p.hs));
                    r.g_total_dev_mg = Some((s.g_total - 1.0) * 1e3);
                    r.qc_pass = (s.g_total - 1.0).abs() <= limits.g_total();
                }
            }
            r
        })
        .collect();
    let pick = |f: fn(&OnePositionReport) -> Option<f64>| {
        let v: Vec<f64> = positions.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| stats(v.into_iter()))
    };
    let inc_after = pick(|p| p.inc_after);
    let qc_failures = positions.iter().filter(|p| !p.qc_pass).count();
    let pass = if magnetometer {
        qc_failures == 0
    } else {
        positions.iter().all(|p| p.inc_after.is_some())
            && inc_after.is_some_and(|s| s.max_abs <= inc_spec_deg)
    };
    let summary = OneSummary {
        inc_before: pick(|p| p.inc_before),
        inc_after,
        gtf_after: (!magnetometer).then(|| {
            stats(
                positions
                    .iter()
                    .filter(|p| (GTF_MIN_INC_DEG..=180.0 - GTF_MIN_INC_DEG).contains(&p.inc_ref))
                    .filter_map(|p| p.gtf_after),
            )
        }),
        g_total_mg: pick(|p| p.g_total_dev_mg),
        b_total_nt: pick(|p| p.b_total_dev_nt),
        mtf_after: pick(|p| p.mtf_after),
        dip_after: pick(|p| p.dip_dev_deg),
        inc_spec_deg,
        pass,
        qc_failures,
    };
    let mut warnings = fit.warnings.clone();
    if qc_failures > 0 {
        warnings.push(format!(
            "{qc_failures} position(s) fail QC after correction"
        ));
    }
    OneTriadReport {
        input: input.to_string(),
        probe_id: probe_id.to_string(),
        sensors: mwd_core::SensorSet::only(fit.sensor),
        order: opts.order,
        method: Method::of(opts),
        field_total_nt: magnetometer.then_some(field.b_total),
        dip_deg: magnetometer.then_some(field.dip),
        rows: stand.rows,
        positions,
        summary,
        fit: fit.clone(),
        warnings,
    }
}
