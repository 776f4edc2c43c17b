//! One probe's calibration trend: a panel per coefficient and ISCWSA term, its
//! value at each successive calibration with ±1σ bars, a jump beyond kσ between
//! two calibrations drawn in red. SVG (plotters), or an HTML page with the SVG
//! inline and the calibrations and jumps as tables.

use crate::render::escape;
use anyhow::{anyhow, Result};
use mwd_calib::records::{Series, Trend};
use plotters::prelude::*;
use std::fmt::Write as _;

/// Panels per row, and one panel's size in pixels.
const COLUMNS: usize = 4;
const PANEL: (u32, u32) = (300, 200);
/// Height of the title band.
const HEAD: u32 = 56;

fn plot_error<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("trend plot: {e}")
}

const JUMP: RGBColor = RGBColor(200, 30, 30);
const POINT: RGBColor = RGBColor(31, 95, 191);

/// The y range of a series with its σ bars, padded; never empty.
fn y_range(s: &Series) -> (f64, f64) {
    let (lo, hi) = s
        .points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let e = p.sigma.unwrap_or(0.0);
            (lo.min(p.value - e), hi.max(p.value + e))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = (hi - lo).max(hi.abs().max(lo.abs()) * 1e-9).max(1e-300);
    (lo - 0.12 * span, hi + 0.12 * span)
}

/// A tick label with as many digits as the panel's `span` needs to tell its ticks
/// apart (a scale of 1.0715 ± 5e-5 needs five decimals, a bias of 5750 nT none).
fn tick(v: f64, span: f64) -> String {
    let a = v.abs();
    let span = span.abs().max(1e-300);
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-2..1e5).contains(&a) {
        let significant = ((a / span).log10().ceil() + 2.0).clamp(2.0, 9.0) as usize;
        let p = significant - 1;
        return format!("{v:.p$e}");
    }
    let d = (-(span / 4.0).log10().floor()).clamp(0.0, 9.0) as usize;
    format!("{v:.d$}")
}

/// The trend as one SVG image.
pub fn svg(t: &Trend, k: f64) -> Result<String> {
    let n = t.series.len().max(1);
    let rows = n.div_ceil(COLUMNS);
    let head = if t.note.is_some() { HEAD + 16 } else { HEAD };
    let (w, h) = (
        PANEL.0 * COLUMNS as u32,
        head + PANEL.1 * u32::try_from(rows).unwrap_or(u32::MAX / PANEL.1).min(200),
    );
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let (head, body) = root.split_vertically(head);
        let first = t.calibrations.first().map_or("", |c| c.fit_time.as_str());
        let last = t.calibrations.last().map_or("", |c| c.fit_time.as_str());
        head.draw(&Text::new(
            format!(
                "Probe {}: {} calibrations, {first} … {last}",
                t.probe_id,
                t.calibrations.len()
            ),
            (10, 8),
            ("sans-serif", 18).into_font(),
        ))
        .map_err(plot_error)?;
        head.draw(&Text::new(
            format!(
                "value at each calibration with ±1σ bars; red: moved more than {k}σ since the previous calibration ({} jumps)",
                t.jumps.len()
            ),
            (10, 32),
            ("sans-serif", 13).into_font().color(&BLACK.mix(0.75)),
        ))
        .map_err(plot_error)?;
        if let Some(note) = &t.note {
            head.draw(&Text::new(
                note.clone(),
                (10, 50),
                ("sans-serif", 12).into_font().color(&BLACK.mix(0.75)),
            ))
            .map_err(plot_error)?;
        }
        let panels = body.split_evenly((rows, COLUMNS));
        let labels: Vec<String> = t
            .calibrations
            .iter()
            .map(|c| c.fit_time.get(..10).unwrap_or(&c.fit_time).to_string())
            .collect();
        for (si, (s, area)) in t.series.iter().zip(panels.iter()).enumerate() {
            let (y0, y1) = y_range(s);
            let x1 = t.calibrations.len().max(1) as f64 - 0.5;
            let caption = if s.term {
                format!("ISCWSA {} ({})", s.name, s.unit)
            } else {
                format!("{} {} ({})", s.triad, s.name, s.unit)
            };
            let jumped: Vec<usize> = t
                .jumps
                .iter()
                .filter(|j| j.series == si)
                .map(|j| j.to)
                .collect();
            let mut chart = ChartBuilder::on(area)
                .margin(6)
                .caption(
                    caption,
                    ("sans-serif", 12).into_font().color(if jumped.is_empty() {
                        &BLACK
                    } else {
                        &JUMP
                    }),
                )
                .x_label_area_size(22)
                .y_label_area_size(62)
                .build_cartesian_2d(-0.5..x1, y0..y1)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(t.calibrations.len().clamp(1, 4))
                .x_label_formatter(&|x| {
                    let i = x.round();
                    if (x - i).abs() > 1e-6 || i < 0.0 {
                        String::new()
                    } else {
                        labels.get(i as usize).cloned().unwrap_or_default()
                    }
                })
                .y_labels(4)
                .y_label_formatter(&|y| tick(*y, y1 - y0))
                .label_style(("sans-serif", 10))
                .draw()
                .map_err(plot_error)?;
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .map(|p| (p.calibration as f64, p.value))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), POINT.mix(0.5)))
                .map_err(plot_error)?;
            for j in t.jumps.iter().filter(|j| j.series == si) {
                let at = |c: usize| {
                    s.points
                        .iter()
                        .find(|p| p.calibration == c)
                        .map(|p| (c as f64, p.value))
                };
                if let (Some(a), Some(b)) = (at(j.from), at(j.to)) {
                    chart
                        .draw_series(LineSeries::new(vec![a, b], JUMP.stroke_width(3)))
                        .map_err(plot_error)?;
                }
            }
            chart
                .draw_series(s.points.iter().filter_map(|p| {
                    p.sigma.map(|e| {
                        let x = p.calibration as f64;
                        PathElement::new(
                            vec![(x, p.value - e), (x, p.value + e)],
                            BLACK.stroke_width(1),
                        )
                    })
                }))
                .map_err(plot_error)?;
            chart
                .draw_series(s.points.iter().map(|p| {
                    let color = if jumped.contains(&p.calibration) {
                        JUMP
                    } else {
                        POINT
                    };
                    Circle::new((p.calibration as f64, p.value), 3, color.filled())
                }))
                .map_err(plot_error)?;
        }
        root.present().map_err(plot_error)?;
    }
    Ok(out)
}

/// The trend as an HTML page: the calibrations, the jumps and the SVG.
pub fn html(t: &Trend, k: f64) -> Result<String> {
    let picture = svg(t, k)?;
    let mut h = String::new();
    let title = format!("Calibration trend — probe {}", escape(&t.probe_id));
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n\
         <style>body{{font-family:\"DejaVu Sans\",Arial,sans-serif;margin:24px;font-size:13px}}\
         table{{border-collapse:collapse;margin:8px 0 16px}}th,td{{border:1px solid #bbb;padding:2px 8px;text-align:left}}\
         th{{background:#e8edf2}}.jump{{color:#b3261e;font-weight:bold}}svg{{max-width:100%;height:auto}}</style>\n\
         </head>\n<body>\n<h1>{title}</h1>\n<section id=\"calibrations\"><h2>Calibrations</h2>\n<table>\
         <tr><th>#</th><th>record</th><th>fit time</th><th>stand</th><th>operator</th><th>verdict</th><th>blob SHA-256</th></tr>\n"
    );
    let opt = |v: &Option<String>| v.as_deref().map_or("—".into(), escape);
    for (i, c) in t.calibrations.iter().enumerate() {
        let _ = writeln!(
            h,
            "<tr><td>{i}</td><td>#{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><code>{}</code></td></tr>",
            c.id,
            escape(&c.fit_time),
            opt(&c.stand_id),
            opt(&c.operator),
            if c.pass { "PASS" } else { "FAIL" },
            escape(&c.blob_sha256)
        );
    }
    let _ = write!(
        h,
        "</table></section>\n<section id=\"jumps\"><h2>Jumps beyond {k}σ</h2>\n"
    );
    if t.jumps.is_empty() {
        h.push_str("<p>None: every coefficient moved within its σ between calibrations.</p>\n");
    } else {
        h.push_str("<table><tr><th>parameter</th><th>from</th><th>to</th><th>change</th><th>in σ</th></tr>\n");
        for j in &t.jumps {
            let date = |i: usize| {
                t.calibrations
                    .get(i)
                    .map_or("?".into(), |c| escape(&c.fit_time))
            };
            let _ = writeln!(
                h,
                "<tr class=\"jump\"><td>{}</td><td>{}</td><td>{}</td><td>{:+.4e}</td><td>{:+.1}</td></tr>",
                escape(&j.parameter),
                date(j.from),
                date(j.to),
                j.change,
                j.sigmas
            );
        }
        h.push_str("</table>\n");
    }
    h.push_str("</section>\n<section id=\"trend\"><h2>Parameters over the calibrations</h2>\n");
    if let Some(note) = &t.note {
        let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(note));
    }
    h.push_str(&picture);
    h.push_str("\n</section>\n</body>\n</html>\n");
    Ok(h)
}
