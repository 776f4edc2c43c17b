//! The calibration certificate as one self-contained HTML file: inline CSS, inline
//! SVG plots drawn here by hand, no external resource, an A4 print layout. It is
//! rendered from [`Certificate`] only, so the HTML of a saved JSON certificate and
//! the one `fit --certificate` writes show the same numbers. All text is escaped
//! (probe ids, stand ids and operators are user input).

use mwd_calib::certificate::{Certificate, Deltas, Position, Source};
use std::fmt::Write as _;

/// Every section the certificate has, by id and heading, in order.
pub const SECTIONS: [(&str, &str); 8] = [
    ("identity", "Identity"),
    ("reference-field", "Reference field"),
    ("stand-design", "Stand design"),
    ("verdict", "Verdict"),
    ("positions", "Before and after, per position"),
    ("plots", "Errors against inclination and toolface"),
    ("coefficients", "Coefficients"),
    ("error-terms", "ISCWSA error terms"),
];

/// Escapes text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// A number with `d` decimals, or a dash.
pub(crate) fn num(v: Option<f64>, d: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.d$}"),
        _ => "—".into(),
    }
}

/// A number in a form that suits its size (coefficients, σ).
pub(crate) fn sci(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => {
            let a = v.abs();
            if a != 0.0 && !(1e-3..1e5).contains(&a) {
                format!("{v:.4e}")
            } else {
                format!("{v:.6}")
            }
        }
        _ => "—".into(),
    }
}

/// Where a reference value came from, in words.
pub(crate) fn source(s: Source) -> &'static str {
    match s {
        Source::File => "stand file metadata",
        Source::Flag => "command-line flag",
        Source::None => "not given",
    }
}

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
pub fn html(c: &Certificate) -> String {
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
    identity(&mut h, c);
    field_and_design(&mut h, c);
    verdict(&mut h, c);
    // A thermal certificate's model, plateaus and drift come before the long
    // per-position table.
    if let Some(t) = &c.thermal {
        super::certificate_thermal::html(&mut h, c, t);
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
        use super::certificate_thermal::plateau_label;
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

fn deltas(d: Option<Deltas>) -> [String; 3] {
    [
        num(d.map(|d| d.inc_deg), 4),
        num(d.and_then(|d| d.azi_deg), 4),
        num(d.and_then(|d| d.gtf_deg), 4),
    ]
}

/// A position's id, with its temperature in a thermal certificate.
pub(crate) fn position_label_text(p: &Position) -> String {
    match p.temp_c {
        Some(t) => format!(
            "{} ({} °C)",
            p.pos,
            super::certificate_thermal::temp_text(t)
        ),
        None => p.pos.clone(),
    }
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

/// Picks an x value (degrees) from a position.
type XPick = fn(&Position) -> f64;
/// Picks an error (degrees) from a position's deltas.
type YPick = fn(&Deltas) -> Option<f64>;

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

/// The four plots (ΔINC and ΔAZ against inclination and toolface) as (caption,
/// SVG): the HTML inlines them, the PDF draws the same SVG.
pub(crate) fn plot_svgs(c: &Certificate) -> Vec<(String, String)> {
    let inc_x: XPick = |p| p.inc_ref_deg;
    let hs_x: XPick = |p| p.hs_ref_deg.rem_euclid(360.0);
    let d_inc: YPick = |d| Some(d.inc_deg);
    let d_azi: YPick = |d| d.azi_deg;
    let v = &c.verdict;
    let mut out = Vec::new();
    for (caption, xlabel, x, xmax, ylabel, y, spec) in [
        (
            "ΔINC against inclination",
            "inclination (°)",
            inc_x,
            180.0,
            "ΔINC (°)",
            d_inc,
            v.spec_inc_deg,
        ),
        (
            "ΔAZ against inclination",
            "inclination (°)",
            inc_x,
            180.0,
            "ΔAZ (°)",
            d_azi,
            v.spec_azi_deg,
        ),
        (
            "ΔINC against toolface",
            "high-side toolface (°)",
            hs_x,
            360.0,
            "ΔINC (°)",
            d_inc,
            v.spec_inc_deg,
        ),
        (
            "ΔAZ against toolface",
            "high-side toolface (°)",
            hs_x,
            360.0,
            "ΔAZ (°)",
            d_azi,
            v.spec_azi_deg,
        ),
    ] {
        out.push((
            format!(
                "{caption}: before (left, red) and after (right, blue); the grey band is the spec ±{}°",
                num(Some(spec), 3)
            ),
            plot_svg(c, x, xmax, xlabel, y, ylabel, spec),
        ));
    }
    out
}

/// Width and height of one plot's SVG, and of each of its two panels' plot area.
const W: f64 = 560.0;
const H: f64 = 220.0;
const PW: f64 = 205.0;
const PH: f64 = 150.0;

/// One plot: before and after side by side, each on its own scale (the errors
/// before are often a hundred times those after), the spec band shaded.
fn plot_svg(
    c: &Certificate,
    x: XPick,
    xmax: f64,
    xlabel: &str,
    y: YPick,
    ylabel: &str,
    spec: f64,
) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {W} {H}\" width=\"{W}\" height=\"{H}\" \
         font-family=\"DejaVu Sans,Arial,sans-serif\" font-size=\"10\">\
         <rect width=\"{W}\" height=\"{H}\" fill=\"#fff\"/>"
    );
    for (i, (after, color, title)) in [(false, "#c0392b", "before"), (true, "#1f5fbf", "after")]
        .into_iter()
        .enumerate()
    {
        let pts: Vec<(f64, f64)> = c
            .positions
            .iter()
            .filter_map(|p| {
                let d = if after { p.after } else { p.before };
                let v = d.as_ref().and_then(y)?;
                let xv = x(p);
                (v.is_finite() && xv.is_finite()).then_some((xv, v))
            })
            .collect();
        let lim = pts
            .iter()
            .fold(if after { spec * 1.2 } else { 0.0 }, |m, (_, v)| {
                m.max(v.abs())
            })
            .max(1e-6)
            * 1.1;
        let lim = if lim.is_finite() { lim } else { 1.0 };
        let ox = 60.0 + i as f64 * (W / 2.0);
        let oy = 22.0;
        let sx = |xv: f64| ox + (xv / xmax).clamp(0.0, 1.0) * PW;
        let sy = |v: f64| oy + PH / 2.0 - (v / lim).clamp(-1.0, 1.0) * PH / 2.0;
        // Panel frame, spec band, zero line.
        let (b0, b1) = (sy(spec.min(lim)), sy(-spec.min(lim)));
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"14\" text-anchor=\"middle\" font-weight=\"bold\">{title}</text>\
             <rect x=\"{ox:.1}\" y=\"{b0:.1}\" width=\"{PW}\" height=\"{:.1}\" fill=\"#ccc\" fill-opacity=\"0.55\"/>\
             <rect x=\"{ox:.1}\" y=\"{oy}\" width=\"{PW}\" height=\"{PH}\" fill=\"none\" stroke=\"#333\"/>\
             <line x1=\"{ox:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#888\" stroke-dasharray=\"3,3\"/>",
            ox + PW / 2.0,
            (b1 - b0).max(0.0),
            sy(0.0),
            ox + PW,
            sy(0.0)
        );
        // Axis ticks and labels.
        for k in 0..=4 {
            let xv = xmax * f64::from(k) / 4.0;
            let _ = write!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{xv:.0}</text>",
                sx(xv),
                oy + PH + 12.0
            );
        }
        for yv in [lim / 1.1, 0.0, -lim / 1.1] {
            let _ = write!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                ox - 4.0,
                sy(yv) + 3.0,
                tick(yv)
            );
        }
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\
             <text transform=\"translate({:.1},{:.1}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
            ox + PW / 2.0,
            oy + PH + 26.0,
            escape(xlabel),
            ox - 46.0,
            oy + PH / 2.0,
            escape(ylabel)
        );
        for (xv, v) in pts {
            let _ = write!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"{color}\" fill-opacity=\"0.8\"/>",
                sx(xv),
                sy(v)
            );
        }
    }
    s.push_str("</svg>");
    s
}

/// A tick label with enough digits for its size.
fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 10.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else if a >= 0.01 {
        format!("{v:.3}")
    } else {
        format!("{v:.1e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_the_five_characters() {
        assert_eq!(
            escape(r#"<script>"a"&'b'</script>"#),
            "&lt;script&gt;&quot;a&quot;&amp;&#39;b&#39;&lt;/script&gt;"
        );
    }
}
