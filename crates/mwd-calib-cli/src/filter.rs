//! `mwd-calib filter design` and `filter apply`: the probe's §2.2 filters on the host.

use crate::input::{InputError, Location};
use anyhow::{anyhow, bail, Context, Result};
use mwd_calib::read::csv::Table;
use mwd_core::filter::{
    magnitude_response, FirCoefficients, FirPlan, FirSpec, LimitConfig, LimitOutcome, Window,
    WindowFamily,
};
use mwd_core::pipeline::ChannelFilter;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// The design as reported by `filter design --json`.
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    /// Window name.
    pub window: &'static str,
    /// Kaiser β, when Kaiser.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kaiser_beta: Option<f64>,
    /// Sampling rate, Hz.
    pub sample_rate_hz: f64,
    /// Number of taps N.
    pub num_taps: usize,
    /// Group delay, samples.
    pub delay_samples: usize,
    /// Group delay, seconds.
    pub delay_s: f64,
    /// Cutoff, Hz.
    pub cutoff_hz: f64,
    /// Cutoff, rad/sample.
    pub omega_c: f64,
    /// Pass edge, Hz (paper design).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pass_edge_hz: Option<f64>,
    /// Stop edge, Hz (paper design).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_edge_hz: Option<f64>,
    /// Transition width Δω, rad/sample (paper design).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transition_rad: Option<f64>,
    /// The window's predicted minimum stopband attenuation, dB.
    pub predicted_attenuation_db: f64,
    /// Minimum attenuation computed from the taps at and beyond the stop edge, dB.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured_attenuation_db: Option<f64>,
    /// A plain (taps + cutoff) design's nominal stop edge, Hz: the cutoff plus half
    /// the window's transition width at this tap count; `None` for a paper design
    /// (its stop edge is `stop_edge_hz`) or when it lies beyond Nyquist.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nominal_stop_edge_hz: Option<f64>,
    /// Largest |gain| in dB up to the pass edge, computed from the taps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub passband_deviation_db: Option<f64>,
    /// The coefficients h[0..N].
    pub taps: Vec<f64>,
}

fn db(x: f64) -> f64 {
    20.0 * x.max(1e-300).log10()
}

/// A plain design's nominal stop edge, Hz (see [`DesignReport::nominal_stop_edge_hz`]).
fn nominal_stop_edge(plan: &FirPlan) -> Option<f64> {
    if plan.edges.is_some() || plan.taps < 2 {
        return None;
    }
    let n = plan.taps as f64;
    let width = match plan.window {
        // Kaiser's order formula, solved for the width at this order.
        Window::Kaiser { .. } => (plan.predicted_attenuation_db - 8.0) / (2.285 * (n - 1.0)),
        w => w.transition_factor()? * std::f64::consts::PI / n,
    };
    let stop = plan.cutoff_hz + width / 2.0 * plan.sample_rate / (2.0 * std::f64::consts::PI);
    (stop.is_finite() && stop < plan.sample_rate / 2.0).then_some(stop)
}

/// Designs the filter and measures its response from the taps.
pub fn design(spec: &FirSpec) -> Result<(FirPlan, DesignReport)> {
    let plan = spec
        .plan()
        .map_err(|e| anyhow!("cannot design the filter: {e}"))?;
    let mut taps = vec![0.0; plan.taps];
    plan.taps_into(&mut taps).map_err(|e| anyhow!("{e}"))?;
    let fs = plan.sample_rate;
    let grid = |lo: f64, hi: f64, n: u32| {
        (0..=n).map(move |k| lo + (hi - lo) * f64::from(k) / f64::from(n))
    };
    let (measured, passband) = match plan.edges {
        Some(e) => (
            Some(
                grid(e.stop_hz, fs / 2.0, 8000)
                    .map(|f| -db(magnitude_response(&taps, f, fs)))
                    .fold(f64::INFINITY, f64::min),
            ),
            Some(
                grid(0.0, e.pass_hz, 2000)
                    .map(|f| db(magnitude_response(&taps, f, fs)).abs())
                    .fold(0.0, f64::max),
            ),
        ),
        None => (None, None),
    };
    // A plain design has no stop edge of its own: measure from the window's
    // nominal one, so the report never states an attenuation the taps do not reach.
    let nominal = nominal_stop_edge(&plan);
    let measured = measured.or_else(|| {
        nominal.map(|stop| {
            grid(stop, fs / 2.0, 8000)
                .map(|f| -db(magnitude_response(&taps, f, fs)))
                .fold(f64::INFINITY, f64::min)
        })
    });
    let report = DesignReport {
        window: plan.window.name(),
        kaiser_beta: match plan.window {
            Window::Kaiser { beta } => Some(beta),
            _ => None,
        },
        sample_rate_hz: fs,
        num_taps: plan.taps,
        delay_samples: plan.delay_samples(),
        delay_s: plan.delay_seconds(),
        cutoff_hz: plan.cutoff_hz,
        omega_c: plan.omega_c(),
        pass_edge_hz: plan.edges.map(|e| e.pass_hz),
        stop_edge_hz: plan.edges.map(|e| e.stop_hz),
        transition_rad: plan.edges.map(|e| e.transition),
        predicted_attenuation_db: plan.predicted_attenuation_db,
        measured_attenuation_db: measured,
        nominal_stop_edge_hz: nominal,
        passband_deviation_db: passband,
        taps,
    };
    Ok((plan, report))
}

/// The design as text for the terminal.
pub fn design_text(plan: &FirPlan, r: &DesignReport) -> String {
    let mut s = String::new();
    let beta = r
        .kaiser_beta
        .map(|b| format!(", β {b:.4}"))
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "window-method FIR low-pass: {} window{beta}, sampling {} Hz",
        r.window, r.sample_rate_hz
    );
    if let Some(e) = plan.edges {
        let _ = writeln!(
            s,
            "  pass edge fpass {:.4} Hz   ωp {:.4} rad/sample",
            e.pass_hz, e.omega_p
        );
        let _ = writeln!(
            s,
            "  stop edge fstop {:.4} Hz   ωs {:.4} rad/sample",
            e.stop_hz, e.omega_s
        );
        let _ = writeln!(s, "  transition Δω   {:.4} rad/sample", e.transition);
    }
    let _ = writeln!(
        s,
        "  cutoff fc       {:.4} Hz   ωc {:.4} rad/sample",
        r.cutoff_hz, r.omega_c
    );
    let _ = writeln!(s, "  taps N          {}", r.num_taps);
    let _ = writeln!(
        s,
        "  delay           {} samples ({:.3} s)",
        r.delay_samples, r.delay_s
    );
    let _ = writeln!(
        s,
        "  attenuation     {:.1} dB predicted by the window",
        r.predicted_attenuation_db
    );
    match (
        r.measured_attenuation_db,
        plan.edges,
        r.nominal_stop_edge_hz,
    ) {
        (Some(m), Some(e), _) => {
            let _ = writeln!(
                s,
                "                  {m:.2} dB computed from the taps at and beyond {:.4} Hz",
                e.stop_hz
            );
        }
        (Some(m), None, Some(stop)) => {
            let _ = writeln!(
                s,
                "                  {m:.2} dB computed from the taps at and beyond {stop:.4} Hz (the window's nominal stop edge)"
            );
        }
        _ => {
            let _ = writeln!(
                s,
                "                  not reached: with {} taps the window's transition band runs past Nyquist, so the taps have no stopband",
                r.num_taps
            );
        }
    }
    if let (Some(p), Some(e)) = (r.passband_deviation_db, plan.edges) {
        let _ = writeln!(
            s,
            "  passband        {p:.4} dB largest deviation up to {:.4} Hz",
            e.pass_hz
        );
    }
    s
}

/// The taps as CSV (`k,h`).
pub fn taps_csv(taps: &[f64]) -> String {
    let mut s = String::from("k,h\n");
    for (k, h) in taps.iter().enumerate() {
        let _ = writeln!(s, "{k},{h:e}");
    }
    s
}

/// The magnitude response as an SVG plot (dB against Hz), band edges marked.
pub fn response_svg(plan: &FirPlan, taps: &[f64]) -> Result<String> {
    use plotters::prelude::*;
    let fs = plan.sample_rate;
    let pts: Vec<(f64, f64)> = (0..=2000)
        .map(|k| {
            let f = fs / 2.0 * f64::from(k) / 2000.0;
            (f, db(magnitude_response(taps, f, fs)).max(-120.0))
        })
        .collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        let title = format!(
            "{}-tap {} low-pass, fc {:.3} Hz",
            plan.taps,
            plan.window.name(),
            plan.cutoff_hz
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..fs / 2.0, -120.0..10.0)
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .configure_mesh()
            .x_desc("frequency (Hz)")
            .y_desc("gain (dB)")
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .draw_series(LineSeries::new(pts, BLUE.stroke_width(2)))
            .map_err(|e| anyhow!("plot: {e}"))?
            .label("|H(f)|")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        let mut marks = vec![(plan.cutoff_hz, "cutoff fc", BLACK.mix(0.5))];
        if let Some(e) = plan.edges {
            marks.push((e.pass_hz, "pass edge fpass", GREEN.mix(1.0)));
            marks.push((e.stop_hz, "stop edge fstop", RED.mix(1.0)));
            let a = -plan.predicted_attenuation_db;
            chart
                .draw_series(LineSeries::new(
                    vec![(e.stop_hz, a), (fs / 2.0, a)],
                    RED.mix(0.5),
                ))
                .map_err(|e| anyhow!("plot: {e}"))?
                .label("predicted attenuation")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.mix(0.5)));
        }
        for (f, name, color) in marks {
            chart
                .draw_series(LineSeries::new(
                    vec![(f, -120.0), (f, 10.0)],
                    color.stroke_width(1),
                ))
                .map_err(|e| anyhow!("plot: {e}"))?
                .label(format!("{name} {f:.3} Hz"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    Ok(svg)
}

/// Limit-filter settings for `filter apply`.
#[derive(Debug, Clone, Copy)]
pub struct ApplyLimits {
    /// Deviation for every filtered column (overridden below).
    pub all: Option<f64>,
    /// Deviation for gx, gy, gz.
    pub gravity: Option<f64>,
    /// Deviation for bx, by, bz.
    pub field: Option<f64>,
    /// Consecutive consistent rejections before a new level is accepted.
    pub reacquire_after: u16,
}

impl ApplyLimits {
    fn for_column(&self, column: &str) -> Option<f64> {
        let triad = match column {
            "gx" | "gy" | "gz" => self.gravity,
            "bx" | "by" | "bz" => self.field,
            _ => None,
        };
        triad.or(self.all)
    }
}

/// Filters `columns` of `table` through limit → FIR; other columns pass through.
/// Returns the output CSV and, per filtered column, how many samples were held.
pub fn apply(
    table: &Table,
    columns: &[String],
    plan: &FirPlan,
    limits: &ApplyLimits,
) -> Result<(String, Vec<(String, usize)>)> {
    // The tap capacity is a compile-time constant: pick the smallest that fits.
    match plan.taps {
        0..=127 => apply_n::<127>(table, columns, plan, limits),
        128..=255 => apply_n::<255>(table, columns, plan, limits),
        256..=511 => apply_n::<511>(table, columns, plan, limits),
        512..=1023 => apply_n::<1023>(table, columns, plan, limits),
        _ => apply_n::<{ mwd_core::filter::MAX_DESIGN_TAPS }>(table, columns, plan, limits),
    }
}

fn apply_n<const N: usize>(
    table: &Table,
    columns: &[String],
    plan: &FirPlan,
    limits: &ApplyLimits,
) -> Result<(String, Vec<(String, usize)>)> {
    let mut taps = vec![0.0; plan.taps];
    plan.taps_into(&mut taps).map_err(|e| anyhow!("{e}"))?;
    let fir = FirCoefficients::<f64, N>::new(&taps).map_err(|e| anyhow!("{e}"))?;
    let mut index = Vec::new();
    for (k, c) in columns.iter().enumerate() {
        if columns.get(..k).is_some_and(|before| before.contains(c)) {
            bail!("--columns names '{c}' twice");
        }
        let i = table.columns().iter().position(|h| h == c).ok_or_else(|| {
            InputError::new(
                Location::file(table.path()),
                format!(
                    "no column '{c}' to filter (header has: {})",
                    table.columns().join(",")
                ),
            )
        })?;
        let cfg = match limits.for_column(c) {
            Some(v) => LimitConfig::new(v, limits.reacquire_after)
                .map_err(|e| anyhow!("column '{c}': {e}"))?,
            None => LimitConfig::disabled(),
        };
        index.push((i, c.clone(), cfg));
    }
    // Each column is one channel of the probe's pipeline: limit filter, then FIR
    // (boxed: a channel's state is 2·N values), and how often it held.
    let mut states: Vec<(Box<ChannelFilter<f64, N>>, usize)> = index
        .iter()
        .map(|_| (Box::new(ChannelFilter::new()), 0))
        .collect();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(table.columns())
        .context("cannot write CSV")?;
    for row in table.rows() {
        let mut cells: Vec<String> = row.cells().map(str::to_string).collect();
        for ((i, name, cfg), (channel, held)) in index.iter().zip(states.iter_mut()) {
            let x = row.number(name)?;
            let (out, outcome) = channel.process(cfg, &fir, x).ok_or_else(|| {
                InputError::new(
                    Location::line(table.path(), row.line()),
                    format!("column '{name}': not a finite number"),
                )
            })?;
            if outcome == LimitOutcome::Held {
                *held += 1;
            }
            if let Some(c) = cells.get_mut(*i) {
                *c = format!("{out}");
            }
        }
        w.write_record(&cells).context("cannot write CSV")?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| anyhow!("cannot write CSV: {e}"))?;
    let held = index
        .iter()
        .zip(&states)
        .map(|((_, n, _), (_, h))| (n.clone(), *h))
        .collect();
    Ok((
        String::from_utf8(bytes).context("CSV output is not UTF-8")?,
        held,
    ))
}

/// Parses a window name for the paper parameterization.
pub fn window_family(name: &str) -> Result<WindowFamily> {
    Ok(match name.to_ascii_lowercase().as_str() {
        "rectangular" | "boxcar" | "rect" => WindowFamily::Rectangular,
        "hann" | "hanning" => WindowFamily::Hann,
        "hamming" => WindowFamily::Hamming,
        "blackman" => WindowFamily::Blackman,
        "kaiser" => WindowFamily::Kaiser,
        other => bail!("unknown window '{other}' (rectangular, hann, hamming, blackman, kaiser)"),
    })
}

/// Checks the `t` column, when present, against the design's sampling rate.
pub fn sampling_warning(table: &Table, sample_rate: f64) -> Option<String> {
    if !table.has("t") {
        return None;
    }
    let t: Vec<f64> = table
        .rows()
        .filter_map(|r| r.optional_number("t").ok().flatten())
        .collect();
    let mut dt: Vec<f64> = t
        .windows(2)
        .filter_map(|w| w.get(1).zip(w.first()).map(|(b, a)| b - a))
        .collect();
    if dt.is_empty() {
        return None;
    }
    dt.sort_by(f64::total_cmp);
    let median = dt.get(dt.len() / 2).copied()?;
    let expected = 1.0 / sample_rate;
    ((median - expected).abs() > 0.01 * expected).then(|| {
        format!(
            "{}: the t column steps by {median} s (median) but the filter is designed for {sample_rate} Hz ({expected} s); pass --fs",
            table.path().display()
        )
    })
}

/// Reads the input table for `filter apply`.
pub fn read_table(path: &Path, columns: &[String]) -> Result<Table, InputError> {
    let required: Vec<&str> = columns.iter().map(String::as_str).collect();
    Ok(Table::read(path, &required)?)
}
