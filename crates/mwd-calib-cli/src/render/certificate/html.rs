//! The calibration certificate as one self-contained HTML file: inline CSS, inline
//! SVG plots, no external resource, an A4 print layout. It is rendered from
//! [`Certificate`] only, so the HTML of a saved JSON certificate and the one `fit
//! --certificate` writes show the same numbers. All text is escaped (probe ids,
//! stand ids and operators are user input).

use super::cells::{
    cross_validation_rows, deltas, num, plateau_label, plateau_rows, position_label_text, sci,
    source, summary_rows, terms_text, SECTIONS, THERMAL_SECTIONS,
};
use super::svg::{drift_svgs, plot_svgs};
use crate::render::escape;
use mwd_calib::certificate::{Certificate, Position, Thermal};
use std::fmt::Write as _;

const CSS: &str = r#"
*{box-sizing:border-box}
body{font-family:"DejaVu Sans",Arial,Helvetica,sans-serif;color:#111;margin:24px auto;max-width:1180px;font-size:13px;line-height:1.35}
h1{font-size:22px;margin:0 0 4px}
h2{font-size:16px;border-bottom:2px solid #234;padding-bottom:2px;margin:18px 0 8px}
.sub{color:#555;margin:0 0 10px}
table{border-collapse:collapse;width:100%}
th,td{border:1px solid #bbb;padding:2px 6px;text-align:right;font-variant-numeric:tabular-nums}
th{background:#e8edf2}
td.l,th.l{text-align:left}
table.kv td:first-child{text-align:left;width:30%;background:#f5f7f9}
table.kv td{text-align:left}
.pass{color:#fff;background:#1a7f37;padding:2px 10px;font-weight:bold}
.fail{color:#fff;background:#b3261e;padding:2px 10px;font-weight:bold}
.verdict{font-size:18px;margin:6px 0}
.seal{margin:0 0 10px;padding:3px 8px;font-weight:bold}
.seal.signed{color:#1a7f37;border:1px solid #1a7f37}
.seal.unsigned{color:#fff;background:#b3261e}
@media print{.seal.unsigned{position:fixed;top:0;left:0;right:0;margin:0}}
.mono{font-family:"DejaVu Sans Mono",monospace;font-size:11px;word-break:break-all}
.plots{display:flex;flex-wrap:wrap;gap:10px}
.plots figure{margin:0;flex:1 1 560px}
.plots figcaption{font-size:12px;color:#333}
svg{display:block;width:100%;height:auto}
.warn{color:#8a4b00}
.cols{display:flex;gap:16px}
.cols>section{flex:1}
td.qcf{color:#b3261e;font-weight:bold}
@page{size:A4;margin:12mm}
@media print{
 body{margin:0;max-width:none;font-size:8.5pt}
 h1{font-size:15pt}
 h2{font-size:11pt;margin:8pt 0 4pt}
 th,td{padding:1px 3px}
 section{break-inside:avoid}
 #positions{break-inside:auto}
 #plots{break-before:page}
 .plots figure{flex:1 1 48%}
 .pass,.fail,th{-webkit-print-color-adjust:exact;print-color-adjust:exact}
}
"#;

/// The certificate as an HTML document.
pub fn html(c: &Certificate, seal: &super::Seal) -> String {
    let mut h = String::new();
    let id = &c.identity;
    let title = format!("Calibration certificate — probe {}", escape(&id.probe_id));
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{title}</title>\n<style>{CSS}</style>\n</head>\n<body>\n\
         <h1>{title}</h1>\n<p class=\"sub\">{} {} · certificate format {} · fit {}</p>\n",
        escape(&id.software.name),
        escape(&id.software.version),
        c.version,
        escape(&id.fit_time)
    );
    // Fixed, so a printed certificate carries it on every page.
    let (class, line) = match seal {
        super::Seal::Signed(_) => ("seal signed", seal.line()),
        super::Seal::Unsigned(_) => ("seal unsigned", seal.line()),
    };
    let _ = writeln!(h, "<p class=\"{class}\" id=\"seal\">{}</p>", escape(&line));
    identity(&mut h, c);
    field_and_design(&mut h, c);
    verdict(&mut h, c);
    // A thermal certificate's model, plateaus and drift come before the long
    // per-position table.
    if let Some(t) = &c.thermal {
        thermal(&mut h, c, t);
    }
    positions(&mut h, c);
    plots(&mut h, c);
    coefficients(&mut h, c);
    error_terms(&mut h, c);
    if !c.warnings.is_empty() {
        h.push_str("<section id=\"warnings\"><h2>Warnings</h2><ul>");
        for w in &c.warnings {
            let _ = write!(h, "<li class=\"warn\">{}</li>", escape(w));
        }
        h.push_str("</ul></section>\n");
    }
    h.push_str("</body>\n</html>\n");
    h
}

fn open(h: &mut String, i: usize) {
    if let Some((id, title)) = SECTIONS.get(i) {
        let _ = write!(h, "<section id=\"{id}\">\n<h2>{title}</h2>\n");
    }
}

fn kv(h: &mut String, k: &str, v: &str) {
    let _ = writeln!(h, "<tr><td>{k}</td><td>{v}</td></tr>");
}

fn identity(h: &mut String, c: &Certificate) {
    let id = &c.identity;
    open(h, 0);
    h.push_str("<table class=\"kv\">\n");
    kv(h, "Probe", &escape(&id.probe_id));
    let opt = |v: &Option<String>| v.as_deref().map_or("—".into(), escape);
    kv(h, "Stand", &opt(&id.stand_id));
    kv(h, "Operator", &opt(&id.operator));
    kv(
        h,
        "Fit time",
        &format!("{} (Unix {})", escape(&id.fit_time), id.fit_time_unix),
    );
    kv(
        h,
        "Software",
        &format!(
            "{} {}",
            escape(&id.software.name),
            escape(&id.software.version)
        ),
    );
    kv(
        h,
        "Fit",
        &format!("order {}, method {}", id.order, escape(&id.method)),
    );
    let named = [("Profile", &id.profile), ("Schedule", &id.schedule)];
    let extra = named
        .into_iter()
        .filter_map(|(what, f)| f.as_ref().map(|f| (what, f)));
    for (what, f) in id.inputs.iter().map(|f| ("Input", f)).chain(extra) {
        kv(
            h,
            &format!("{what} {}", escape(&f.name)),
            &format!(
                "<span class=\"mono\">SHA-256 {}</span> ({} bytes)",
                escape(&f.sha256),
                f.bytes
            ),
        );
    }
    kv(
        h,
        &format!("Blob {}", escape(&id.blob.name)),
        &format!(
            "<span class=\"mono\">SHA-256 {}</span> ({} bytes, {})",
            escape(&id.blob.sha256),
            id.blob.bytes,
            if id.blob_written {
                "written"
            } else {
                "not written"
            }
        ),
    );
    h.push_str("</table>\n</section>\n");
}

fn field_and_design(h: &mut String, c: &Certificate) {
    let f = &c.reference_field;
    h.push_str("<div class=\"cols\">\n");
    open(h, 1);
    h.push_str("<table class=\"kv\">\n");
    kv(
        h,
        "Total field",
        &format!(
            "{} nT ({})",
            num(Some(f.total_nt), 1),
            source(f.total_source)
        ),
    );
    kv(
        h,
        "Dip",
        &format!("{}° ({})", num(Some(f.dip_deg), 3), source(f.dip_source)),
    );
    kv(
        h,
        "Declination",
        &format!(
            "{}° ({})",
            num(f.declination_deg, 3),
            source(f.declination_source)
        ),
    );
    kv(
        h,
        "Dip from the stand data",
        &format!("{}°", num(Some(f.fitted_dip_deg), 3)),
    );
    h.push_str("</table>\n</section>\n");
    let d = &c.stand_design;
    open(h, 2);
    h.push_str("<table class=\"kv\">\n");
    kv(
        h,
        "Positions",
        &format!("{} ({} rows)", d.positions, d.rows),
    );
    kv(
        h,
        "Inclination range",
        &format!(
            "{}° … {}°",
            num(Some(d.inc_min_deg), 1),
            num(Some(d.inc_max_deg), 1)
        ),
    );
    let q: Vec<String> = d
        .toolface_quadrants
        .iter()
        .map(|q| {
            let a = u32::from(*q) * 90;
            format!("{a}–{}°", a + 90)
        })
        .collect();
    kv(
        h,
        "Toolface quadrants",
        &format!("{} of 4: {}", d.toolface_quadrants.len(), q.join(", ")),
    );
    h.push_str("</table>\n</section>\n</div>\n");
}

fn verdict(h: &mut String, c: &Certificate) {
    let v = &c.verdict;
    open(h, 3);
    let _ = writeln!(
        h,
        "<p class=\"verdict\"><span class=\"{}\">{}</span> against the spec |ΔINC| ≤ {}°, |ΔAZ| ≤ {}°</p>",
        if v.pass { "pass" } else { "fail" },
        if v.pass { "PASS" } else { "FAIL" },
        num(Some(v.spec_inc_deg), 3),
        num(Some(v.spec_azi_deg), 3)
    );
    h.push_str("<table class=\"kv\">\n");
    let at = |p: &Option<String>| p.as_deref().map_or("—".into(), escape);
    kv(
        h,
        "Max |ΔINC| after",
        &format!(
            "{}° at {} (RMS {}°)",
            num(Some(v.max_inc_deg), 4),
            at(&v.max_inc_position),
            num(Some(v.rms_inc_deg), 4)
        ),
    );
    kv(
        h,
        "Max |ΔAZ| after",
        &format!(
            "{}° at {} (RMS {}°)",
            num(Some(v.max_azi_deg), 4),
            at(&v.max_azi_position),
            num(Some(v.rms_azi_deg), 4)
        ),
    );
    if let Some(t) = &c.thermal {
        kv(
            h,
            "Set by",
            &escape(&format!(
                "|ΔINC|: plateau {}; |ΔAZ|: plateau {} (the temperature model at each position's temperature)",
                plateau_label(t, t.max_inc_plateau),
                plateau_label(t, t.max_azi_plateau)
            )),
        );
    }
    kv(h, "Positions failing QC", &v.qc_failures.to_string());
    for f in &v.field_failures {
        kv(
            h,
            "Reference field",
            &format!("<span class=\"warn\">{}</span>", escape(f)),
        );
    }
    h.push_str("</table>\n</section>\n");
}

fn position_label(p: &Position) -> String {
    escape(&position_label_text(p))
}

fn positions(h: &mut String, c: &Certificate) {
    open(h, 4);
    h.push_str(
        "<table>\n<thead><tr><th class=\"l\" rowspan=\"2\">pos</th><th colspan=\"3\">reference (°)</th>\
         <th colspan=\"3\">before (°)</th><th colspan=\"3\">after (°)</th>\
         <th rowspan=\"2\">ΔG (mg)</th><th rowspan=\"2\">ΔB (nT)</th><th rowspan=\"2\">Δdip (°)</th>\
         <th rowspan=\"2\">QC</th></tr>\n<tr><th>INC</th><th>AZ</th><th>HS</th>\
         <th>ΔINC</th><th>ΔAZ</th><th>ΔGTF</th><th>ΔINC</th><th>ΔAZ</th><th>ΔGTF</th></tr></thead>\n<tbody>\n",
    );
    for p in &c.positions {
        let [bi, ba, bg] = deltas(p.before);
        let [ai, aa, ag] = deltas(p.after);
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{bi}</td><td>{ba}</td><td>{bg}</td>\
             <td>{ai}</td><td>{aa}</td><td>{ag}</td><td>{}</td><td>{}</td><td>{}</td>{}</tr>",
            position_label(p),
            num(Some(p.inc_ref_deg), 2),
            num(Some(p.azi_ref_deg), 2),
            num(Some(p.hs_ref_deg), 2),
            num(p.dg_mg, 3),
            num(p.db_nt, 1),
            num(p.ddip_deg, 4),
            if p.qc_pass {
                "<td>pass</td>"
            } else {
                "<td class=\"qcf\">fail</td>"
            }
        );
    }
    h.push_str("</tbody>\n</table>\n</section>\n");
}

fn coefficients(h: &mut String, c: &Certificate) {
    open(h, 6);
    for t in &c.triads {
        let [fx, fy, fz] = t.full_scale;
        let _ = writeln!(
            h,
            "<h3>{}</h3><p class=\"sub\">full scale x, y, z: {}, {}, {} (raw units)</p>",
            escape(&t.sensor),
            sci(Some(fx)),
            sci(Some(fy)),
            sci(Some(fz))
        );
        h.push_str(
            "<table>\n<thead><tr><th class=\"l\">parameter</th><th class=\"l\">meaning</th>\
             <th>value</th><th>1σ</th><th class=\"l\">unit</th></tr></thead>\n<tbody>\n",
        );
        for k in &t.coefficients {
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                escape(&k.name),
                escape(&k.meaning),
                sci(Some(k.value)),
                sci(k.sigma),
                escape(&k.unit)
            );
        }
        h.push_str("</tbody>\n</table>\n");
    }
    h.push_str("</section>\n");
}

fn error_terms(h: &mut String, c: &Certificate) {
    open(h, 7);
    h.push_str(
        "<p class=\"sub\">The probe's predicted 1σ residual sensor errors after this calibration \
         (from the fit's parameter uncertainties), beside the ISCWSA MWD model's standard magnitudes.</p>\n\
         <table>\n<thead><tr><th class=\"l\">term</th><th class=\"l\">what</th><th>predicted 1σ</th>\
         <th>ISCWSA standard</th><th class=\"l\">unit</th><th class=\"l\">derived as</th></tr></thead>\n<tbody>\n",
    );
    for t in &c.error_terms {
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td></tr>",
            escape(&t.name),
            escape(&t.description),
            sci(t.predicted),
            sci(Some(t.standard)),
            escape(&t.unit),
            escape(&t.derivation)
        );
    }
    h.push_str("</tbody>\n</table>\n</section>\n");
}

fn plots(h: &mut String, c: &Certificate) {
    open(h, 5);
    h.push_str("<div class=\"plots\">\n");
    for (caption, svg) in plot_svgs(c) {
        let _ = write!(h, "<figure><figcaption>{}</figcaption>", escape(&caption));
        h.push_str(&svg);
        h.push_str("</figure>\n");
    }
    h.push_str("</div>\n</section>\n");
}

/// The thermal sections of the HTML certificate.
fn thermal(h: &mut String, c: &Certificate, t: &Thermal) {
    let open = |h: &mut String, i: usize| {
        if let Some((id, title)) = THERMAL_SECTIONS.get(i) {
            let _ = write!(h, "<section id=\"{id}\">\n<h2>{title}</h2>\n");
        }
    };
    open(h, 0);
    h.push_str("<table class=\"kv\">\n");
    for (k, v) in summary_rows(c, t) {
        let _ = writeln!(h, "<tr><td>{}</td><td>{}</td></tr>", escape(&k), escape(&v));
    }
    h.push_str("</table>\n");
    for tt in &t.triads {
        let _ = writeln!(
            h,
            "<h3>{} drift terms</h3><p class=\"sub\">unit per τ^k; full scale x, y, z: {}, {}, {} (raw units)</p>",
            escape(&tt.sensor),
            sci(Some(tt.full_scale[0])),
            sci(Some(tt.full_scale[1])),
            sci(Some(tt.full_scale[2]))
        );
        h.push_str(
            "<table>\n<thead><tr><th class=\"l\">parameter</th><th>degree</th><th>τ⁰ ± σ</th>\
             <th>τ¹ ± σ</th><th>τ² ± σ</th><th>τ³ ± σ</th><th class=\"l\">unit</th></tr></thead>\n<tbody>\n",
        );
        for k in &tt.coefficients {
            let [a, b, cc, d] = <[String; 4]>::try_from(terms_text(k)).unwrap_or_default();
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{a}</td><td>{b}</td><td>{cc}</td><td>{d}</td><td class=\"l\">{}</td></tr>",
                escape(&k.name),
                k.degree,
                escape(&k.unit)
            );
        }
        h.push_str("</tbody>\n</table>\n");
    }
    h.push_str("</section>\n");

    open(h, 1);
    h.push_str(
        "<p class=\"sub\">Max |ΔINC| and |ΔAZ| (°) of each plateau's positions: uncorrected, corrected by the \
         plateau's own single-temperature fit, and by the temperature model at each position's temperature.</p>\n\
         <table>\n<thead><tr><th rowspan=\"2\">plateau (°C)</th><th rowspan=\"2\">span (°C)</th><th rowspan=\"2\">positions</th>\
         <th colspan=\"2\">before</th><th colspan=\"2\">own fit</th><th colspan=\"2\">temperature model</th></tr>\n\
         <tr><th>|ΔINC|</th><th>|ΔAZ|</th><th>|ΔINC|</th><th>|ΔAZ|</th><th>|ΔINC|</th><th>|ΔAZ|</th></tr></thead>\n<tbody>\n",
    );
    for row in plateau_rows(t) {
        h.push_str("<tr>");
        for cell in row {
            let _ = write!(h, "<td>{}</td>", escape(&cell));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table>\n</section>\n");

    open(h, 2);
    if t.cross_validation.is_empty() {
        h.push_str(
            "<p class=\"sub\">No cross-validation: it was skipped, or the plateaus cannot test a degree \
             (a degree-d model needs d + 2 plateaus to be tested between them).</p>\n",
        );
    } else {
        h.push_str(
            "<p class=\"sub\">Each plateau in turn left out, the model fitted on the others and surveyed at \
             its positions (°; RMS pointing = √(ΔINC² + (sin INC·ΔAZ)²)). The interior plateaus' score \
             justifies the degree.</p>\n<table>\n<thead><tr><th>degree</th><th class=\"l\">left out</th>\
             <th>max |ΔINC|</th><th>max |ΔAZ|</th><th>RMS pointing</th><th class=\"l\">note</th></tr></thead>\n<tbody>\n",
        );
        for row in cross_validation_rows(t) {
            let [a, b, cc, d, e, f] = <[String; 6]>::try_from(row).unwrap_or_default();
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                escape(&a),
                escape(&b),
                escape(&cc),
                escape(&d),
                escape(&e),
                escape(&f)
            );
        }
        h.push_str("</tbody>\n</table>\n");
    }
    h.push_str("</section>\n");

    open(h, 3);
    h.push_str("<div class=\"plots\">\n");
    for (caption, svg, _) in drift_svgs(t) {
        let _ = write!(h, "<figure><figcaption>{}</figcaption>", escape(&caption));
        h.push_str(&svg);
        h.push_str("</figure>\n");
    }
    h.push_str("</div>\n</section>\n");
}
