//! The certificate's plots as SVG, drawn here by hand: the errors before and
//! after against inclination and toolface, and a thermal certificate's drift
//! curves. The HTML inlines them; the PDF draws the same SVG.

use super::cells::{num, sci, GROUPS};
use crate::render::escape;
use mwd_calib::certificate::{
    Certificate, Deltas, DriftCoefficient, Position, Thermal, ThermalTriad,
};
use std::fmt::Write as _;

/// Picks an x value (degrees) from a position.
type XPick = fn(&Position) -> f64;

/// Picks an error (degrees) from a position's deltas.
type YPick = fn(&Deltas) -> Option<f64>;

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
const DRIFT_PW: f64 = 136.0;

const DRIFT_PH: f64 = 100.0;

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
        let sx = |x: f64| ox + ((x - lo) / (hi - lo)).clamp(0.0, 1.0) * DRIFT_PW;
        let sy = |y: f64| oy + DRIFT_PH - ((y - ymin) / (ymax - ymin)).clamp(0.0, 1.0) * DRIFT_PH;
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-weight=\"bold\">{} ({})</text>\
             <rect x=\"{ox:.1}\" y=\"{oy:.1}\" width=\"{DRIFT_PW}\" height=\"{DRIFT_PH}\" fill=\"none\" stroke=\"#333\"/>",
            ox + DRIFT_PW / 2.0,
            oy - 5.0,
            escape(&k.name),
            escape(&k.unit)
        );
        if ymin < 0.0 && ymax > 0.0 {
            let _ = write!(
                s,
                "<line x1=\"{ox:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#888\" stroke-dasharray=\"3,3\"/>",
                sy(0.0),
                ox + DRIFT_PW,
                sy(0.0)
            );
        }
        for xv in [lo, mid, hi] {
            let _ = write!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
                sx(xv),
                oy + DRIFT_PH + 11.0,
                num(Some(xv), 0)
            );
        }
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">T (°C); τ⁰ {}</text>",
            ox + DRIFT_PW / 2.0,
            oy + DRIFT_PH + 22.0,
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
