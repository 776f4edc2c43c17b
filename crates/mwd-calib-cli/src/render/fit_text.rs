//! The fit report as text for the terminal: the before/after table per position
//! (like the paper's Table 1), the summary against the spec, and per triad the
//! paper's costs and the fitted parameters with their units, each cost explained.

use mwd_calib::fit::{Stage, TriadFit};
use mwd_calib::report::{FitReport, PositionReport};
use mwd_calib::Sensor;
use std::fmt::Write as _;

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
    positions(&mut s, r);
    scatter(&mut s, r);
    summary(&mut s, r);
    for sensor in [Sensor::Accelerometer, Sensor::Magnetometer] {
        let _ = writeln!(s);
        triad(&mut s, r, sensor);
    }
    let _ = writeln!(s);
    costs_legend(&mut s, r);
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

/// One row per position: reference angles, errors before and after, QC.
fn positions(s: &mut String, r: &FitReport) {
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
}

/// The largest sample scatter of each triad, and where.
fn scatter(s: &mut String, r: &FitReport) {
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
}

/// Max and RMS errors before and after, and the verdict.
fn summary(s: &mut String, r: &FitReport) {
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
        "after: max |ΔGTF| {:.4}°, RMS ΔGTF {:.4}° (positions with INC 5…175°)",
        m.gtf_after.max_abs, m.gtf_after.rms
    );
    let _ = writeln!(
        s,
        "spec ±{}° INC, ±{}° AZ: {}",
        m.spec.inc_deg,
        m.spec.azi_deg,
        if m.pass { "PASS" } else { "FAIL" }
    );
    for f in &m.field_failures {
        let _ = writeln!(s, "FAIL: {f}");
    }
}

/// The triad's output unit and reference magnitude.
fn output(r: &FitReport, sensor: Sensor) -> (&'static str, f64) {
    match sensor {
        Sensor::Accelerometer => ("g", 1.0),
        Sensor::Magnetometer => ("nT", r.field_total_nt),
    }
}

/// A triad's Q1 and Q2, its stages with what each cost is, its parameters.
fn triad(s: &mut String, r: &FitReport, sensor: Sensor) {
    let t = r.fit.triad(sensor);
    let (unit, magnitude) = output(r, sensor);
    let full_scale = t.model.axes[0].full_scale;
    let _ = writeln!(
        s,
        "{sensor} (output in {unit}; coefficient ck multiplies r^k, r = raw / full scale, full scale {full_scale:.6e} raw units)"
    );
    let rms = t.q1.sqrt();
    let _ = writeln!(
        s,
        "  Q1 magnitude spread  {:.3e} {unit}²  (RMS {rms:.3e} {unit}, {:.0} ppm of {magnitude} {unit})",
        t.q1,
        rms / magnitude * 1e6
    );
    let _ = writeln!(
        s,
        "  Q2 angle misfit      {:.3e} deg²  (√Q2 {:.4}°)",
        t.q2,
        t.q2.sqrt()
    );
    stages(s, t);
    parameters(s, t, sensor);
}

/// The short name of a stage's cost (the legend explains it).
fn cost_name(stage: Stage) -> &'static str {
    match stage {
        Stage::Q1 => "relative Q1",
        Stage::Q2 => "Q2 (deg²)",
        _ => "Σ (r/σ)²",
    }
}

fn stages(s: &mut String, t: &TriadFit) {
    let _ = writeln!(
        s,
        "  {:<34} {:<12} {:>10}   {:<10} {:>10}",
        "stage", "cost", "start", "end", "iterations"
    );
    for st in &t.stages {
        let dof = st
            .degrees_of_freedom
            .map(|d| {
                format!(
                    "; {d} degrees of freedom, {:.2} each",
                    st.cost_end / d.max(1) as f64
                )
            })
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "  {:<34} {:<12} {:>10.4e} → {:<10.4e} {:>10}{}{dof}",
            st.stage.to_string(),
            cost_name(st.stage),
            st.cost_start,
            st.cost_end,
            st.iterations,
            if st.hit_iteration_limit {
                " (iteration limit)"
            } else {
                ""
            },
        );
    }
}

fn parameters(s: &mut String, t: &TriadFit, sensor: Sensor) {
    let _ = writeln!(
        s,
        "  {:<10} {:>16} {:>10}  {:<13} meaning",
        "parameter", "value", "± 1σ", "unit"
    );
    for p in &t.parameters {
        let sigma = p.sigma.map(|v| format!("± {v:.2e}")).unwrap_or_default();
        let _ = writeln!(
            s,
            "  {:<10} {:>+16.8e} {sigma:>10}  {:<13} {}",
            p.name.to_string(),
            p.value,
            p.name.unit(sensor),
            p.name.meaning()
        );
    }
}

/// What Q1, Q2 and the refinement cost are, for the technician reading the report.
fn costs_legend(s: &mut String, r: &FitReport) {
    let b2 = r.field_total_nt * r.field_total_nt;
    let _ = writeln!(
        s,
        "Q1 (magnitude spread): the mean over positions of (D − DP)², D the corrected |G| or |B|
  and DP their RMS, in g² or nT²: how far the corrected magnitudes are from constant.
relative Q1: Q1 / DP², dimensionless. The Q1 stage minimizes it because the scale is fixed
  only after that stage (DP set to 1 g, or to the field total); for the magnetometer
  DP² ≈ {b2:.2e} nT², so its relative Q1 is that many times smaller than its Q1.
Q2 (angle misfit): per position the squared angle errors summed, averaged over positions,
  deg²: accelerometer ΔINC and sin(INC)·ΔHS; magnetometer sin(INC)·ΔAZ and Δdip."
    );
    let refined = r
        .fit
        .accelerometer
        .stages
        .iter()
        .any(|st| st.stage == Stage::Refinement);
    if refined {
        for l in [
            "refinement cost: Σ (residual/σ)², dimensionless: each magnitude error divided by the",
            "  sensor noise (--accel-sigma, --mag-sigma), each angle error by the dial error",
            "  (--dial-sigma); about one per degree of freedom when those match the stand.",
        ] {
            let _ = writeln!(s, "{l}");
        }
    }
}
