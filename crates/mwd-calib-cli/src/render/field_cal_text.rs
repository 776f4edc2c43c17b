//! The text report of a field (roll) calibration.

use mwd_calib::certificate::Source;
use mwd_calib::field_cal::Stats;
use mwd_calib::run::FieldReport;
use std::fmt::Write as _;

fn source_word(s: Source) -> &'static str {
    match s {
        Source::Flag => "flag",
        Source::File => "file",
        Source::None => "none",
    }
}

/// A number to four significant digits: the magnetometer's figures are in the
/// shots' unit, which for a relative class may be µT or counts.
struct Sig(f64);

impl std::fmt::Display for Sig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let digits = (3 - self.0.abs().log10().floor() as i32).clamp(0, 8) as usize;
        write!(f, "{:.*}", digits, self.0)
    }
}

fn row(s: &mut String, what: &str, scale: f64, digits: usize, before: &Stats, after: &Stats) {
    let _ = writeln!(
        s,
        "  {what:<9} {:>11.d$} {:>9.d$} {:>9.d$}    {:>11.d$} {:>9.d$} {:>9.d$}",
        before.mean * scale,
        before.std * scale,
        before.max_abs_dev * scale,
        after.mean * scale,
        after.std * scale,
        after.max_abs_dev * scale,
        d = digits
    );
}

/// The text report: the field, the roll runs' spread, the uniformity before
/// and after, the parameters with σ, the anomalous shots and the verdict.
pub fn text(r: &FieldReport) -> String {
    let f = &r.fit;
    let mut s = String::new();
    let runs = f.runs.len();
    let in_runs: usize = f.runs.iter().map(|x| x.shots).sum();
    let _ = writeln!(
        s,
        "field calibration of {} ({} shots: {} independent, {in_runs} in {runs} roll run(s)), probe {}",
        r.input,
        r.shots,
        r.shots - in_runs,
        r.probe_id
    );
    let field = &f.field;
    let total = if field.b_total_estimated {
        format!(
            "Btotal {:.0} nT estimated (no reference: the magnetometer's nominal scale, mean axis \
             gain 1; give --field-total for Btotal QC)",
            field.b_total
        )
    } else {
        format!(
            "Btotal {:.1} nT ({})",
            field.b_total,
            source_word(r.reference.field_total_source)
        )
    };
    let dip = match field.dip_reference {
        Some(d) => format!(
            "dip {:.4}° ± {:.4}° fitted, reference {d:.3}° ({}), Δ {:+.4}°",
            field.dip,
            field.dip_sigma,
            source_word(r.reference.dip_source),
            field.dip - d
        ),
        None => format!(
            "dip {:.4}° ± {:.4}° fitted (no reference)",
            field.dip, field.dip_sigma
        ),
    };
    let _ = writeln!(s, "field: {total}; {dip}");
    let c = &f.class;
    let _ = writeln!(
        s,
        "instrument class: {} (noise {:.1e} g, {} nT; QC |G| {:.1} mg, |B| {} nT, dip {:.2}°; \
         spread ≤ {:.2}°{})",
        c.class.name(),
        c.accel_sigma_g,
        Sig(c.mag_sigma_nt),
        c.qc.g_total_g * 1e3,
        Sig(c.qc.b_total_nt),
        c.qc.dip_deg,
        c.max_spread_deg,
        if c.mag_unit == 1.0 {
            String::new()
        } else {
            "; magnetometer figures in the shots' units, scaled with the field total".into()
        }
    );
    let _ = writeln!(
        s,
        "fit: {} iterations, weighted RMS residual {:.3} ({} degrees of freedom), condition {:.1}",
        f.iterations, f.rms_weighted, f.degrees_of_freedom, f.condition
    );
    let _ = writeln!(
        s,
        "\npointing spread per roll run, degrees (RMS / max from the run's mean direction):"
    );
    let _ = writeln!(
        s,
        "  run          shots   roll    INC      AZ        before            after"
    );
    for q in &f.runs {
        let az = q
            .azimuth_deg
            .map_or_else(|| "   –  ".into(), |a| format!("{a:7.2}"));
        let _ = writeln!(
            s,
            "  {:<12} {:>5} {:>5.0}° {:>7.2} {az}   {:>7.3} / {:<7.3}  {:>7.4} / {:<7.4}",
            q.name,
            q.shots,
            q.roll_arc_deg,
            q.inclination_deg,
            q.before.rms_deg,
            q.before.max_deg,
            q.after.rms_deg,
            q.after.max_deg
        );
    }
    let _ = writeln!(
        s,
        "\nuniformity over all shots    before (raw as g, nT)                 after"
    );
    let _ = writeln!(
        s,
        "  {:<9} {:>11} {:>9} {:>9}    {:>11} {:>9} {:>9}",
        "", "mean", "std", "max|Δ|", "mean", "std", "max|Δ|"
    );
    row(
        &mut s,
        "|G| mg",
        1e3,
        3,
        &f.before.g_total,
        &f.after.g_total,
    );
    row(
        &mut s,
        "|B| nT",
        1.0,
        1,
        &f.before.b_total,
        &f.after.b_total,
    );
    row(&mut s, "dip °", 1.0, 4, &f.before.dip, &f.after.dip);
    let _ = writeln!(
        s,
        "  (max|Δ| from 1 g, Btotal {:.0} nT and the fitted dip)",
        field.b_total
    );
    let _ = writeln!(s, "\nparameters (σ from the Jacobian):");
    for e in &f.parameters {
        let _ = writeln!(
            s,
            "  {:<28} {:>16.6} {:<13} ± {:.3e}",
            e.name.to_string(),
            e.value,
            e.name.unit(),
            e.sigma
        );
    }
    let _ = writeln!(
        s,
        "  (accelerometer alpha_deg is 0 by definition: a shot set cannot see the toolface zero)"
    );
    if f.anomalous.is_empty() {
        let _ = writeln!(s, "\nanomalous shots: none");
    } else {
        let _ = writeln!(s, "\nanomalous shots:");
        for x in &f.anomalous {
            let line = x.line.map(|l| format!(" (line {l})")).unwrap_or_default();
            let _ = writeln!(s, "  {}{line}: {}", x.shot, x.reasons.join("; "));
        }
    }
    for w in &f.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    if f.plausible() {
        let _ = writeln!(s, "\nverdict: plausible");
    } else {
        let _ = writeln!(s, "\nverdict: NOT plausible: {}", f.implausible.join("; "));
    }
    s
}
