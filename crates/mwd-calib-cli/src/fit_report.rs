//! The fit report: per position, how far the probe was off before and after the
//! correction (like the paper's Table 1), with QC, the fitted parameters, and
//! pass/fail against the accuracy spec.

use crate::fit::ProbeFit;
use crate::stand::StandData;
use anyhow::{anyhow, Result};
use mwd_core::{angle_difference, ProbeCorrection, ProbeModel, Survey};
use serde::Serialize;
use std::fmt::Write as _;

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
    /// Line of its first row.
    pub line: u64,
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

/// Summary statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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
    /// The spec.
    pub spec: Spec,
    /// Max errors after within the spec.
    pub pass: bool,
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
    pub method: &'static str,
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

/// Evaluates the fit on the stand positions.
#[allow(clippy::too_many_arguments)]
pub fn build(
    input: &str,
    probe_id: &str,
    stand: &StandData,
    fit: &ProbeFit,
    order: usize,
    paper_only: bool,
    spec: Spec,
) -> FitReport {
    let before = ProbeCorrection::new(&ProbeModel::<f64>::identity());
    let after = ProbeCorrection::new(&fit.model());
    let reference = mwd_core::ReferenceField {
        gravity: 1.0,
        b_total: Some(stand.field.b_total),
        dip: Some(stand.field.dip),
    };
    let limits = mwd_core::QcLimits::industry();
    let positions: Vec<PositionReport> = stand
        .positions
        .iter()
        .map(|p| {
            let sb = before.correct(p.g_raw, p.b_raw);
            let sa = after.correct(p.g_raw, p.b_raw);
            let sb = Survey::from_vectors(sb.0, sb.1).ok();
            let sa = Survey::from_vectors(sa.0, sa.1).ok();
            let qc = sa.map(|s| mwd_core::Qc::check(&s, &reference, &limits));
            PositionReport {
                pos: p.id.clone(),
                line: p.line,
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
        })
        .collect();
    let pick = |f: fn(&PositionReport) -> Option<f64>| stats(positions.iter().filter_map(f));
    let summary_without_spec = (
        pick(|p| p.before.map(|e| e.inc)),
        pick(|p| p.before.and_then(|e| e.azi)),
        pick(|p| p.after.map(|e| e.inc)),
        pick(|p| p.after.and_then(|e| e.azi)),
        pick(|p| p.after.and_then(|e| e.hs)),
    );
    let (inc_before, azi_before, inc_after, azi_after, hs_after) = summary_without_spec;
    let all_surveyed = positions.iter().all(|p| p.after.is_some());
    let summary = Summary {
        inc_before,
        azi_before,
        inc_after,
        azi_after,
        hs_after,
        spec,
        pass: all_surveyed
            && inc_after.max_abs <= spec.inc_deg
            && azi_after.max_abs <= spec.azi_deg,
        qc_failures: positions.iter().filter(|p| !p.qc_pass).count(),
    };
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
        order,
        method: if paper_only { "paper" } else { "refined" },
        field_total_nt: stand.field.b_total,
        dip_deg: stand.field.dip,
        rows: stand.rows,
        positions,
        summary,
        fit: fit.clone(),
        warnings,
    }
}

fn opt(v: Option<f64>, w: usize, d: usize) -> String {
    v.map_or_else(|| format!("{:>w$}", "—"), |x| format!("{x:>w$.d$}"))
}

/// The report as text for the terminal.
pub fn text(r: &FitReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: probe {}, {} rows, {} positions, field {} nT, dip {}°; order {}, method {}",
        r.input,
        r.probe_id,
        r.rows,
        r.positions.len(),
        r.field_total_nt,
        r.dip_deg,
        r.order,
        r.method
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{:<8} {:>7} {:>7} {:>7} | {:>8} {:>8} | {:>8} {:>8} {:>8} | {:>7} {:>7} {:>7} {:>3}",
        "pos",
        "INC",
        "AZ",
        "HS",
        "ΔINC",
        "ΔAZ",
        "ΔINC",
        "ΔAZ",
        "ΔHS",
        "ΔG mg",
        "ΔB nT",
        "Δdip",
        "QC"
    );
    let _ = writeln!(
        s,
        "{:<8} {:>7} {:>7} {:>7} | {:^17} | {:^26} |",
        "", "ref", "ref", "ref", "before", "after"
    );
    for p in &r.positions {
        let _ = writeln!(
            s,
            "{:<8} {:>7.2} {:>7.2} {:>7.2} | {} {} | {} {} {} | {} {} {} {:>3}",
            p.pos,
            p.inc_ref,
            p.azi_ref,
            p.hs_ref,
            opt(p.before.map(|e| e.inc), 8, 3),
            opt(p.before.and_then(|e| e.azi), 8, 3),
            opt(p.after.map(|e| e.inc), 8, 4),
            opt(p.after.and_then(|e| e.azi), 8, 4),
            opt(p.after.and_then(|e| e.hs), 8, 4),
            opt(p.g_total_dev_mg, 7, 3),
            opt(p.b_total_dev_nt, 7, 1),
            opt(p.dip_dev_deg, 7, 3),
            if p.qc_pass { "ok" } else { "FAIL" }
        );
    }
    let worst = |f: fn(&PositionReport) -> Option<f64>| {
        r.positions
            .iter()
            .filter_map(|p| f(p).map(|v| (v, p.pos.as_str())))
            .max_by(|a, b| a.0.total_cmp(&b.0))
    };
    if let (Some((g, gp)), Some((b, bp))) = (worst(|p| p.g_scatter), worst(|p| p.b_scatter)) {
        let _ = writeln!(
            s,
            "sample scatter (1σ, raw units): accelerometer up to {g:.3e} at {gp}, magnetometer up to {b:.3e} at {bp}"
        );
    }
    let m = &r.summary;
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "                max |ΔINC|   RMS ΔINC   max |ΔAZ|   RMS ΔAZ"
    );
    let _ = writeln!(
        s,
        "before         {:>10.4}° {:>9.4}° {:>10.4}° {:>8.4}°",
        m.inc_before.max_abs, m.inc_before.rms, m.azi_before.max_abs, m.azi_before.rms
    );
    let _ = writeln!(
        s,
        "after          {:>10.4}° {:>9.4}° {:>10.4}° {:>8.4}°",
        m.inc_after.max_abs, m.inc_after.rms, m.azi_after.max_abs, m.azi_after.rms
    );
    let _ = writeln!(
        s,
        "spec ±{}° INC, ±{}° AZ: {}",
        m.spec.inc_deg,
        m.spec.azi_deg,
        if m.pass { "PASS" } else { "FAIL" }
    );
    for (name, t) in [
        ("accelerometer", &r.fit.accelerometer),
        ("magnetometer", &r.fit.magnetometer),
    ] {
        let _ = writeln!(s);
        let _ = writeln!(s, "{name}: Q1 {:.3e}, Q2 {:.3e} deg²", t.q1, t.q2);
        for st in &t.stages {
            let _ = writeln!(
                s,
                "  {:<48} cost {:.4e} → {:.4e} in {} iterations{}",
                st.stage,
                st.cost_start,
                st.cost_end,
                st.iterations,
                if st.hit_iteration_limit {
                    " (iteration limit)"
                } else {
                    ""
                }
            );
        }
        for p in &t.parameters {
            let sigma = p.sigma.map(|v| format!(" ± {v:.2e}")).unwrap_or_default();
            let _ = writeln!(s, "  {:<10} {:>+16.8e}{sigma}", p.name, p.value);
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "fitted local dip {:.4}° (reference {:.4}°)",
        r.fit.fitted_dip_deg, r.dip_deg
    );
    for w in &r.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}

/// Picks one error out of a position's errors.
type ErrorPick = fn(&AngleErrors) -> Option<f64>;

/// A before/after error plot per position, as SVG: inclination and azimuth errors,
/// before (left) and after (right) the correction, each on its own scale, the spec
/// drawn as grey lines.
pub fn plot(r: &FitReport) -> Result<String> {
    use plotters::prelude::*;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        let areas = root.split_evenly((2, 2));
        let n = r.positions.len();
        let inc: ErrorPick = |e| Some(e.inc);
        let azi: ErrorPick = |e| e.azi;
        let panels = [
            (
                "inclination error before (°)",
                false,
                inc,
                r.summary.spec.inc_deg,
                RED,
            ),
            (
                "inclination error after (°)",
                true,
                inc,
                r.summary.spec.inc_deg,
                BLUE,
            ),
            (
                "azimuth error before (°)",
                false,
                azi,
                r.summary.spec.azi_deg,
                RED,
            ),
            (
                "azimuth error after (°)",
                true,
                azi,
                r.summary.spec.azi_deg,
                BLUE,
            ),
        ];
        for (area, (label, after, get, spec, color)) in areas.iter().zip(panels) {
            let pts: Vec<(f64, f64)> = r
                .positions
                .iter()
                .enumerate()
                .filter_map(|(i, p)| {
                    let e = if after {
                        p.after.as_ref()
                    } else {
                        p.before.as_ref()
                    };
                    e.and_then(get).map(|v| (i as f64, v))
                })
                .collect();
            let lim = pts
                .iter()
                .fold(if after { spec } else { 0.0 }, |m, (_, v)| m.max(v.abs()))
                .max(1e-6)
                * 1.15;
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{} — {label}", r.probe_id), ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(-0.5..(n as f64 - 0.5), -lim..lim)
                .map_err(|e| anyhow!("plot: {e}"))?;
            chart
                .configure_mesh()
                .x_desc("stand position (file order)")
                .y_desc(label)
                .draw()
                .map_err(|e| anyhow!("plot: {e}"))?;
            chart
                .draw_series(
                    pts.iter()
                        .map(|&(x, y)| Circle::new((x, y), 4, color.filled())),
                )
                .map_err(|e| anyhow!("plot: {e}"))?;
            if spec < lim {
                for sign in [-1.0, 1.0] {
                    chart
                        .draw_series(LineSeries::new(
                            vec![(-0.5, sign * spec), (n as f64 - 0.5, sign * spec)],
                            BLACK.mix(0.4),
                        ))
                        .map_err(|e| anyhow!("plot: {e}"))?;
                }
            }
        }
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    Ok(svg)
}
