//! The `msa` report as CSV (one row per station, before and after) and the fit's
//! summary for standard error.

use mwd_calib::msa::{Estimate, MsaFit, MsaReport};
use std::fmt::Write as _;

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
pub fn csv_text(r: &MsaReport) -> String {
    let mut out = String::from(
        "id,inc,az,az_true,tf,btotal,dip,qc,inc_corr,az_corr,az_true_corr,tf_corr,btotal_corr,dip_corr,qc_corr,sigma_az_sc,ill_conditioned\n",
    );
    let pass = |p: bool| if p { "pass" } else { "fail" };
    for s in &r.stations {
        let (b, c) = (&s.before, &s.after);
        let _ = writeln!(
            out,
            "{},{:.3},{},{},{},{:.1},{:.3},{},{:.3},{},{},{},{:.1},{:.3},{},{},{}",
            s.id,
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
