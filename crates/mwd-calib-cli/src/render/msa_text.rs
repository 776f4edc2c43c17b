//! The `msa` report as CSV (one row per station, before and after) and the fit's
//! summary for standard error.

use mwd_calib::msa::{Estimate, MsaFit, MsaReport};
use std::fmt::Write as _;

/// One CSV line of `cells`, quoting those that need it.
fn csv_line(cells: &[String]) -> String {
    let quoted: Vec<String> = cells
        .iter()
        .map(|c| {
            if c.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.clone()
            }
        })
        .collect();
    quoted.join(",") + "\n"
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.3}")).unwrap_or_default()
}

/// The fit's conditioning, residuals, estimates and warnings, one per line.
pub fn summary(f: &MsaFit) -> String {
    let mut s = format!(
        "msa: condition {:.1}, weighted rms {:.2} -> {:.2}, toolface spread {:.0}°, INC spread {:.0}°, AZ spread {:.0}°\n",
        f.condition,
        f.rms_before,
        f.rms_after,
        f.toolface_spread_deg,
        f.inclination_spread_deg,
        f.azimuth_spread_deg
    );
    for Estimate { name, value, sigma } in &f.estimates {
        let _ = writeln!(s, "  {name} = {value:.6} ± {sigma:.6}");
    }
    for w in &f.warnings {
        let _ = writeln!(s, "  warning: {w}");
    }
    s
}

/// The corrected survey CSV: each station's survey and QC before and after.
///
/// The input's own columns come first, as given (so `md` and anything else the
/// file carried stay with the station); an `id` column is added when the input
/// has none, and an input column named like a computed one is kept as
/// `input_NAME`.
pub fn csv_text(r: &MsaReport) -> String {
    const COMPUTED: [&str; 16] = [
        "inc",
        "az",
        "az_true",
        "tf",
        "btotal",
        "dip",
        "qc",
        "inc_corr",
        "az_corr",
        "az_true_corr",
        "tf_corr",
        "btotal_corr",
        "dip_corr",
        "qc_corr",
        "sigma_az_sc",
        "ill_conditioned",
    ];
    let has_id = r.input_columns.iter().any(|c| c == "id");
    let mut header: Vec<String> = Vec::new();
    if !has_id {
        header.push("id".into());
    }
    header.extend(r.input_columns.iter().map(|c| {
        if COMPUTED.contains(&c.as_str()) {
            format!("input_{c}")
        } else {
            c.clone()
        }
    }));
    header.extend(COMPUTED.iter().map(|c| c.to_string()));
    let mut out = csv_line(&header);
    let pass = |p: bool| if p { "pass" } else { "fail" };
    for s in &r.stations {
        let (b, c) = (&s.before, &s.after);
        let mut cells: Vec<String> = Vec::new();
        if !has_id {
            cells.push(s.id.clone());
        }
        cells.extend(s.input.iter().cloned());
        out += &csv_line(&cells);
        out.pop();
        let _ = writeln!(
            out,
            ",{:.3},{},{},{},{:.1},{:.3},{},{:.3},{},{},{},{:.1},{:.3},{},{},{}",
            b.inc,
            opt(b.az),
            opt(b.az_true),
            opt(b.toolface),
            b.b_total,
            b.dip,
            pass(b.qc_pass),
            c.inc,
            opt(c.az),
            opt(c.az_true),
            opt(c.toolface),
            c.b_total,
            c.dip,
            pass(c.qc_pass),
            // An unbounded σ (an ill-conditioned station) is left empty, never `inf`.
            s.short_collar
                .filter(|x| x.sigma_az_deg.is_finite())
                .map(|x| format!("{:.3}", x.sigma_az_deg))
                .unwrap_or_default(),
            s.short_collar
                .map(|x| x.ill_conditioned.to_string())
                .unwrap_or_default(),
        );
    }
    out
}
