//! A one-triad fit's report as terminal text: per position the errors that triad
//! shows (accelerometer ΔINC, ΔGTF, ΔG; magnetometer ΔB, ΔMTF, Δdip), the summary
//! (no azimuth: one triad has none), the fitted parameters.

use mwd_calib::report::{OneTriadReport, Stats};
use mwd_calib::Sensor;
use std::fmt::Write as _;

fn opt(v: Option<f64>, w: usize, d: usize) -> String {
    v.map_or_else(|| format!("{:>w$}", "—"), |x| format!("{x:>w$.d$}"))
}

fn stat_line(s: &mut String, name: &str, st: Option<Stats>, unit: &str, note: &str) {
    if let Some(st) = st {
        let _ = writeln!(
            s,
            "{name:<8} max |Δ| {:>10.4}{unit}  RMS {:>10.4}{unit}{note}",
            st.max_abs, st.rms
        );
    }
}

/// The report as text.
pub fn text(r: &OneTriadReport) -> String {
    let mut s = String::new();
    let sensor = r.fit.sensor;
    let field = match (r.field_total_nt, r.dip_deg) {
        (Some(b), Some(d)) => format!(", field {b} nT, dip {d}°"),
        _ => String::new(),
    };
    let _ = writeln!(
        s,
        "{}: probe {}, {} rows, {} positions, {}{field}; order {}, method {}",
        r.input,
        r.probe_id,
        r.rows,
        r.positions.len(),
        r.sensors,
        r.order,
        r.method
    );
    let _ = writeln!(s);
    match sensor {
        Sensor::Accelerometer => {
            let _ = writeln!(
                s,
                "{:<8} {:>7} {:>7} | {:>8} | {:>8} {:>8} {:>8} {:>4}",
                "pos", "INC", "HS", "ΔINC", "ΔINC", "ΔGTF", "ΔG mg", "QC"
            );
            let _ = writeln!(
                s,
                "{:<8} {:>7} {:>7} | {:^8} | {:^26} |",
                "", "ref", "ref", "before", "after"
            );
            for p in &r.positions {
                let _ = writeln!(
                    s,
                    "{:<8} {:>7.2} {:>7.2} | {} | {} {} {} {:>4}",
                    p.pos,
                    p.inc_ref,
                    p.hs_ref,
                    opt(p.inc_before, 8, 3),
                    opt(p.inc_after, 8, 4),
                    opt(p.gtf_after, 8, 4),
                    opt(p.g_total_dev_mg, 8, 3),
                    if p.qc_pass { "ok" } else { "FAIL" }
                );
            }
        }
        Sensor::Magnetometer => {
            let _ = writeln!(
                s,
                "{:<8} {:>7} {:>7} {:>7} | {:>8} {:>8} {:>8} {:>4}",
                "pos", "INC", "AZ", "HS", "ΔB nT", "ΔMTF", "Δdip", "QC"
            );
            for p in &r.positions {
                let _ = writeln!(
                    s,
                    "{:<8} {:>7.2} {:>7.2} {:>7.2} | {} {} {} {:>4}",
                    p.pos,
                    p.inc_ref,
                    p.azi_ref,
                    p.hs_ref,
                    opt(p.b_total_dev_nt, 8, 1),
                    opt(p.mtf_after, 8, 4),
                    opt(p.dip_dev_deg, 8, 4),
                    if p.qc_pass { "ok" } else { "FAIL" }
                );
            }
        }
    }
    let _ = writeln!(s);
    let m = &r.summary;
    stat_line(&mut s, "ΔINC", m.inc_before, "°", " (before)");
    stat_line(&mut s, "ΔINC", m.inc_after, "°", " (after)");
    stat_line(
        &mut s,
        "ΔGTF",
        m.gtf_after,
        "°",
        " (after; positions with INC 5…175°)",
    );
    stat_line(&mut s, "ΔG", m.g_total_mg, " mg", " (after)");
    stat_line(&mut s, "ΔB", m.b_total_nt, " nT", " (after)");
    stat_line(&mut s, "ΔMTF", m.mtf_after, "°", " (after)");
    stat_line(
        &mut s,
        "Δdip",
        m.dip_after,
        "°",
        " (after, against the stand's gravity)",
    );
    let _ = match sensor {
        Sensor::Accelerometer => writeln!(
            s,
            "spec ±{}° INC: {} (no azimuth: the probe has no magnetometer)",
            m.inc_spec_deg,
            if m.pass { "PASS" } else { "FAIL" }
        ),
        Sensor::Magnetometer => writeln!(
            s,
            "QC ±300 nT, ±0.45° dip at every position: {} (no inclination: the probe has no accelerometer)",
            if m.pass { "PASS" } else { "FAIL" }
        ),
    };
    let t = &r.fit.fit;
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{sensor}: Q1 magnitude spread {:.3e}, Q2 angle misfit {:.3e} deg²",
        t.q1, t.q2
    );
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
    if let Some(d) = r.fit.fitted_dip_deg {
        let _ = writeln!(s, "fitted local dip {d:.4}°");
    }
    for w in &r.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}
