//! The temperature model's part of a certificate (HTML, and the SVG drift curves
//! the PDF draws too), from [`Thermal`] only: the drift polynomials with σ, the
//! plateaus before and after, the leave-one-plateau-out evidence and one drift
//! picture per triad and parameter group.

use super::certificate_html::{escape, num, sci};
use mwd_calib::certificate::{Certificate, DriftCoefficient, Thermal, ThermalTriad};
use std::fmt::Write as _;

/// The thermal sections, by id and heading, in order (present only in a thermal
/// certificate).
pub const THERMAL_SECTIONS: [(&str, &str); 4] = [
    ("temperature-model", "Temperature model"),
    ("plateaus", "Before and after, per plateau"),
    ("cross-validation", "Leave-one-plateau-out cross-validation"),
    ("drift", "Drift curves"),
];

/// The parameter groups in the order drawn, with the names of their members.
const GROUPS: [(&str, &[&str]); 5] = [
    ("offsets", &["x.c0", "y.c0", "z.c0"]),
    ("scales", &["x.c1", "y.c1", "z.c1"]),
    (
        "higher terms",
        &["x.c2", "y.c2", "z.c2", "x.c3", "y.c3", "z.c3"],
    ),
    ("non-orthogonality", &["w_xy", "w_xz", "w_yz"]),
    ("misalignment", &["alpha_deg", "beta_deg", "gamma_deg"]),
];

/// A temperature to 0.1 °C, without the "-0.0" of a plateau just below zero.
pub(crate) fn temp_text(v: f64) -> String {
    let s = num(Some(v), 1);
    if s == "-0.0" {
        "0.0".into()
    } else {
        s
    }
}

/// A plateau's label: its mean temperature.
pub(crate) fn plateau_label(t: &Thermal, k: Option<usize>) -> String {
    k.and_then(|k| t.plateaus.get(k))
        .map_or("—".into(), |p| format!("{} °C", temp_text(p.temp_c)))
}

/// The degrees, in words.
pub(crate) fn degrees_text(t: &Thermal) -> String {
    let d = &t.degrees;
    format!(
        "offsets {}, scales {}, higher terms {}, non-orthogonality {}, misalignment {}",
        d.offsets, d.scales, d.higher, d.non_orthogonality, d.misalignment
    )
}

/// `v ± σ` for each term of a drift, τ⁰ first.
pub(crate) fn terms_text(k: &DriftCoefficient) -> Vec<String> {
    (0..4)
        .map(|i| match (k.terms.get(i), k.sigmas.get(i)) {
            (Some(v), Some(s)) => format!("{} ± {}", sci(Some(*v)), sci(Some(*s))),
            _ => "—".into(),
        })
        .collect()
}

/// The model's summary rows (key, value), shared by HTML and PDF.
pub(crate) fn summary_rows(c: &Certificate, t: &Thermal) -> Vec<(String, String)> {
    vec![
        (
            "Calibrated range".into(),
            format!(
                "{} … {} °C (the model is clamped outside it)",
                num(Some(t.range_c[0]), 2),
                num(Some(t.range_c[1]), 2)
            ),
        ),
        (
            "Temperature variable".into(),
            format!(
                "τ = (T − {} °C) / {} °C; every parameter p(T) = Σ p_k·τ^k",
                num(Some(t.reference_temp_c), 2),
                num(Some(t.half_range_c), 2)
            ),
        ),
        (
            "Coefficients table".into(),
            format!(
                "the τ⁰ terms: the model at the reference temperature {} °C (the ISCWSA terms follow from their σ)",
                num(Some(t.reference_temp_c), 2)
            ),
        ),
        ("Degrees in τ".into(), degrees_text(t)),
        ("Degrees chosen".into(), t.degree_choice.clone()),
        (
            "Plateaus".into(),
            t.plateaus
                .iter()
                .map(|p| format!("{} °C ({} positions)", temp_text(p.temp_c), p.positions))
                .collect::<Vec<_>>()
                .join(", "),
        ),
        (
            "Largest errors after".into(),
            format!(
                "|ΔINC| {}° at {} (plateau {}); |ΔAZ| {}° at {} (plateau {})",
                num(Some(c.verdict.max_inc_deg), 4),
                c.verdict.max_inc_position.as_deref().unwrap_or("—"),
                plateau_label(t, t.max_inc_plateau),
                num(Some(c.verdict.max_azi_deg), 4),
                c.verdict.max_azi_position.as_deref().unwrap_or("—"),
                plateau_label(t, t.max_azi_plateau)
            ),
        ),
    ]
}

/// The plateau table's rows: temperature, span, positions, before, own fit,
/// temperature model (max |ΔINC|, |ΔAZ| each).
pub(crate) fn plateau_rows(t: &Thermal) -> Vec<Vec<String>> {
    t.plateaus
        .iter()
        .map(|p| {
            vec![
                num(Some(p.temp_c), 2),
                format!("{}…{}", num(Some(p.min_c), 2), num(Some(p.max_c), 2)),
                p.positions.to_string(),
                num(Some(p.before_max_inc_deg), 4),
                num(Some(p.before_max_azi_deg), 4),
                num(Some(p.own_max_inc_deg), 4),
                num(Some(p.own_max_azi_deg), 4),
                num(Some(p.max_inc_deg), 4),
                num(Some(p.max_azi_deg), 4),
            ]
        })
        .collect()
}

/// The cross-validation rows: degree, plateau left out, max |ΔINC|, max |ΔAZ|,
/// RMS pointing, note; then the degree's interior score.
pub(crate) fn cross_validation_rows(t: &Thermal) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for cv in &t.cross_validation {
        for h in &cv.held_out {
            rows.push(vec![
                cv.degree.to_string(),
                format!("{} °C", temp_text(h.temp_c)),
                num(Some(h.max_inc_deg), 4),
                num(Some(h.max_azi_deg), 4),
                num(Some(h.rms_pointing_deg), 4),
                if h.interior {
                    "interior".into()
                } else {
                    "end plateau: outside the others' range (clamped)".into()
                },
            ]);
        }
        rows.push(vec![
            cv.degree.to_string(),
            "interior plateaus".into(),
            String::new(),
            String::new(),
            num(cv.score_deg, 4),
            "score: RMS pointing".into(),
        ]);
    }
    rows
}

/// The thermal sections of the HTML certificate.
pub fn html(h: &mut String, c: &Certificate, t: &Thermal) {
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

/// One drift picture per triad and parameter group present, as (caption, SVG,
/// height / width).
pub(crate) fn drift_svgs(t: &Thermal) -> Vec<(String, String, f32)> {
    let mut out = Vec::new();
    for tt in &t.triads {
        for (group, names) in GROUPS {
            let members: Vec<&DriftCoefficient> = names
                .iter()
                .filter_map(|n| tt.coefficients.iter().find(|k| k.name == *n))
                .collect();
            if members.is_empty() {
                continue;
            }
            let aspect = (CELL_H * members.len().div_ceil(3) as f64)
                / (CELL_W * members.len().min(3) as f64);
            out.push((
                format!(
                    "{} {group} against temperature, minus each τ⁰ value: the model (line) over the calibrated range, \
                     each plateau's own fit (points, ±1σ bars)",
                    tt.sensor
                ),
                drift_svg(t, tt, &members),
                aspect as f32,
            ));
        }
    }
    out
}

/// Panel plot area and spacing, SVG units.
const PW: f64 = 136.0;
const PH: f64 = 100.0;
const CELL_W: f64 = 200.0;
const CELL_H: f64 = 150.0;

/// `Σ terms[k]·τ^k − terms[0]`.
fn drift_at(k: &DriftCoefficient, tau: f64) -> f64 {
    k.terms
        .iter()
        .skip(1)
        .rev()
        .fold(0.0, |acc, a| acc * tau + a)
        * tau
}

fn drift_svg(t: &Thermal, tt: &ThermalTriad, members: &[&DriftCoefficient]) -> String {
    let cols = members.len().min(3);
    let rows = members.len().div_ceil(3);
    let (w, h) = (CELL_W * cols as f64, CELL_H * rows as f64);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {w} {h}\" width=\"{w}\" height=\"{h}\" \
         font-family=\"DejaVu Sans,Arial,sans-serif\" font-size=\"9\"><rect width=\"{w}\" height=\"{h}\" fill=\"#fff\"/>"
    );
    let [lo, hi] = t.range_c;
    let (mid, half) = (t.reference_temp_c, t.half_range_c.max(1e-9));
    for (i, k) in members.iter().enumerate() {
        let ox = 52.0 + CELL_W * (i % 3) as f64;
        let oy = 18.0 + CELL_H * (i / 3) as f64;
        let base = k.terms.first().copied().unwrap_or(0.0);
        let curve: Vec<(f64, f64)> = (0..=48)
            .map(|j| {
                let temp = lo + (hi - lo) * f64::from(j) / 48.0;
                (temp, drift_at(k, (temp - mid) / half))
            })
            .collect();
        let points: Vec<(f64, f64, f64)> = t
            .plateaus
            .iter()
            .filter_map(|p| {
                let pc = p
                    .coefficients
                    .iter()
                    .find(|x| x.sensor == tt.sensor && x.name == k.name)?;
                Some((p.temp_c, pc.value - base, pc.sigma.unwrap_or(0.0)))
            })
            .filter(|(x, y, e)| x.is_finite() && y.is_finite() && e.is_finite())
            .collect();
        let (mut ymin, mut ymax) = curve
            .iter()
            .map(|c| c.1)
            .chain(points.iter().flat_map(|p| [p.1 - p.2, p.1 + p.2]))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !(ymin.is_finite() && ymax.is_finite()) {
            (ymin, ymax) = (-1.0, 1.0);
        }
        let span = (ymax - ymin).max(1e-12 * base.abs().max(1e-12));
        let (ymin, ymax) = (ymin - 0.08 * span, ymax + 0.08 * span);
        let sx = |x: f64| ox + ((x - lo) / (hi - lo)).clamp(0.0, 1.0) * PW;
        let sy = |y: f64| oy + PH - ((y - ymin) / (ymax - ymin)).clamp(0.0, 1.0) * PH;
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-weight=\"bold\">{} ({})</text>\
             <rect x=\"{ox:.1}\" y=\"{oy:.1}\" width=\"{PW}\" height=\"{PH}\" fill=\"none\" stroke=\"#333\"/>",
            ox + PW / 2.0,
            oy - 5.0,
            escape(&k.name),
            escape(&k.unit)
        );
        if ymin < 0.0 && ymax > 0.0 {
            let _ = write!(
                s,
                "<line x1=\"{ox:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#888\" stroke-dasharray=\"3,3\"/>",
                sy(0.0),
                ox + PW,
                sy(0.0)
            );
        }
        for xv in [lo, mid, hi] {
            let _ = write!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
                sx(xv),
                oy + PH + 11.0,
                num(Some(xv), 0)
            );
        }
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">T (°C); τ⁰ {}</text>",
            ox + PW / 2.0,
            oy + PH + 22.0,
            escape(&sci(Some(base)))
        );
        for yv in [ymin + 0.08 * span, ymax - 0.08 * span] {
            let _ = write!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                ox - 3.0,
                sy(yv) + 3.0,
                format_tick(yv)
            );
        }
        let path: Vec<String> = curve
            .iter()
            .map(|(x, y)| format!("{:.1},{:.1}", sx(*x), sy(*y)))
            .collect();
        let _ = write!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f5fbf\" stroke-width=\"1.5\"/>",
            path.join(" ")
        );
        for (x, y, e) in points {
            let (px, py) = (sx(x), sy(y));
            let _ = write!(
                s,
                "<line x1=\"{px:.1}\" y1=\"{:.1}\" x2=\"{px:.1}\" y2=\"{:.1}\" stroke=\"#c0392b\"/>\
                 <line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#c0392b\"/>\
                 <line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#c0392b\"/>\
                 <circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"2.5\" fill=\"#c0392b\"/>",
                sy(y - e),
                sy(y + e),
                px - 3.0,
                sy(y - e),
                px + 3.0,
                sy(y - e),
                px - 3.0,
                sy(y + e),
                px + 3.0,
                sy(y + e)
            );
        }
    }
    s.push_str("</svg>");
    s
}

/// A y tick: three significant digits.
fn format_tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        "0".into()
    } else if (1e-2..1e4).contains(&v.abs()) {
        format!("{v:.3}")
    } else {
        format!("{v:.2e}")
    }
}
