//! The certificate's text, cell by cell: numbers as the certificate writes them,
//! labels, section headings and the thermal tables' rows. The HTML and the PDF
//! lay out the same cells, so the two can never disagree in a figure.

use mwd_calib::certificate::{Certificate, Deltas, DriftCoefficient, Position, Source, Thermal};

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

/// A position's ΔINC, ΔAZ and ΔGTF, four decimals each.
pub(crate) fn deltas(d: Option<Deltas>) -> [String; 3] {
    [
        num(d.map(|d| d.inc_deg), 4),
        num(d.and_then(|d| d.azi_deg), 4),
        num(d.and_then(|d| d.gtf_deg), 4),
    ]
}

/// A position's id, with its temperature in a thermal certificate.
pub(crate) fn position_label_text(p: &Position) -> String {
    match p.temp_c {
        Some(t) => format!("{} ({} °C)", p.pos, temp_text(t)),
        None => p.pos.clone(),
    }
}

/// The thermal sections, by id and heading, in order (present only in a thermal
/// certificate).
pub const THERMAL_SECTIONS: [(&str, &str); 4] = [
    ("temperature-model", "Temperature model"),
    ("plateaus", "Before and after, per plateau"),
    ("cross-validation", "Leave-one-plateau-out cross-validation"),
    ("drift", "Drift curves"),
];

/// The parameter groups in the order drawn, with the names of their members.
pub(crate) const GROUPS: [(&str, &[&str]); 5] = [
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
