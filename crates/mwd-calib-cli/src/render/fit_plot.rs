//! The fit report's before/after error plot as SVG: inclination and azimuth errors
//! per stand position, before (left) and after (right) the correction, each on its
//! own scale, the x axis labelled with the position names and the spec drawn as
//! labelled grey lines.

use anyhow::{anyhow, Result};
use mwd_calib::report::{AngleErrors, FitReport};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Picks one error out of a position's errors.
type ErrorPick = fn(&AngleErrors) -> Option<f64>;

/// One of the four panels.
struct Panel {
    label: &'static str,
    after: bool,
    get: ErrorPick,
    spec: f64,
    color: RGBColor,
}

fn plot_error<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// The name of the position at x (positions sit at 0, 1, 2 …), or nothing between.
fn position_name(r: &FitReport, x: f64) -> String {
    let i = x.round();
    if (x - i).abs() > 1e-6 || i < 0.0 {
        return String::new();
    }
    r.positions
        .get(i as usize)
        .map(|p| p.pos.clone())
        .unwrap_or_default()
}

/// The ±spec lines across the panel, labelled.
fn draw_spec<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    panel: &Panel,
    lim: f64,
    (x0, x1): (f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let grey = BLACK.mix(0.6);
    let style = TextStyle::from(("sans-serif", 12).into_font())
        .color(&grey)
        .pos(Pos::new(HPos::Left, VPos::Bottom));
    // Lines closer than a tenth of the panel share one label.
    let apart = panel.spec / lim > 0.1;
    for (sign, mark) in [(1.0, "+"), (-1.0, "−")] {
        let y = sign * panel.spec;
        chart
            .draw_series(LineSeries::new(vec![(x0, y), (x1, y)], BLACK.mix(0.4)))
            .map_err(plot_error)?;
        let label = match (apart, sign > 0.0) {
            (true, _) => format!("spec {mark}{}°", panel.spec),
            (false, true) => format!("spec ±{}°", panel.spec),
            (false, false) => continue,
        };
        chart
            .draw_series(std::iter::once(Text::new(label, (x0, y), style.clone())))
            .map_err(plot_error)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &FitReport,
    panel: &Panel,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let n = r.positions.len();
    let pts: Vec<(f64, f64)> = r
        .positions
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let e = if panel.after { &p.after } else { &p.before };
            e.as_ref().and_then(panel.get).map(|v| (i as f64, v))
        })
        .collect();
    let lim = pts
        .iter()
        .fold(if panel.after { panel.spec } else { 0.0 }, |m, (_, v)| {
            m.max(v.abs())
        })
        .max(1e-6)
        * 1.15;
    let (x0, x1) = (-0.5, n as f64 - 0.5);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("{} — {}", r.probe_id, panel.label),
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(62)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, -lim..lim)
        .map_err(plot_error)?;
    let names = |x: &f64| position_name(r, *x);
    chart
        .configure_mesh()
        .x_labels(n.clamp(1, 40))
        .x_label_formatter(&names)
        .x_label_style(
            ("sans-serif", 11)
                .into_font()
                .transform(FontTransform::Rotate90),
        )
        .axis_desc_style(("sans-serif", 13))
        .x_desc("stand position")
        .y_desc(panel.label)
        .draw()
        .map_err(plot_error)?;
    chart
        .draw_series(
            pts.iter()
                .map(|&(x, y)| Circle::new((x, y), 4, panel.color.filled())),
        )
        .map_err(plot_error)?;
    if panel.spec < lim {
        draw_spec(&mut chart, panel, lim, (x0, x1))?;
    }
    Ok(())
}

/// The plot as an SVG document.
pub fn svg(r: &FitReport) -> Result<String> {
    let inc: ErrorPick = |e| Some(e.inc);
    let azi: ErrorPick = |e| e.azi;
    let (inc_spec, azi_spec) = (r.summary.spec.inc_deg, r.summary.spec.azi_deg);
    let panels = [
        ("inclination error before (°)", false, inc, inc_spec, RED),
        ("inclination error after (°)", true, inc, inc_spec, BLUE),
        ("azimuth error before (°)", false, azi, azi_spec, RED),
        ("azimuth error after (°)", true, azi, azi_spec, BLUE),
    ]
    .map(|(label, after, get, spec, color)| Panel {
        label,
        after,
        get,
        spec,
        color,
    });
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 760)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let areas = root.split_evenly((2, 2));
        for (area, panel) in areas.iter().zip(&panels) {
            draw_panel(area, r, panel)?;
        }
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}
