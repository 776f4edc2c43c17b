//! The calibration certificate as an A4 PDF, made here without a browser: krilla
//! writes the PDF (fonts subset and embedded with their Unicode maps, so the text
//! can be searched and extracted), krilla-svg draws the HTML's own SVG plots
//! (parsed by usvg), and the DejaVu fonts are compiled in (the `dejavu` crate), so
//! the output does not depend on the fonts a machine has. Same sections, numbers
//! and formatting as the HTML (`certificate_html`), all from [`Certificate`].
//!
//! Layout is a flow of boxes: headings, key–value tables and tables whose cells wrap
//! at word boundaries, measured with the fonts' advance widths (ttf-parser); a row
//! that does not fit starts a new page and a table repeats its header there.

use super::cells::{self as ct, deltas, num, sci, source, SECTIONS, THERMAL_SECTIONS};
use super::svg::{drift_svgs, plot_svgs};
use anyhow::{anyhow, Result};
use krilla::color::rgb;
use krilla::geom::{PathBuilder, Point, Size};
use krilla::metadata::Metadata;
use krilla::num::NormalizedF32;
use krilla::page::PageSettings;
use krilla::paint::{Fill, Stroke};
use krilla::text::{Font, TextDirection};
use krilla::Document;
use krilla_svg::{SurfaceExt, SvgSettings};
use mwd_calib::certificate::{Certificate, Thermal};

/// A4 in PostScript points, and the margin (12.7 mm).
const PAGE: (f32, f32) = (595.28, 841.89);

const MARGIN: f32 = 36.0;

const WIDTH: f32 = PAGE.0 - 2.0 * MARGIN;

/// Room kept at the foot of a page for its footer line.
const FOOT: f32 = 22.0;

type Rgb = (u8, u8, u8);

const INK: Rgb = (17, 17, 17);

const GREY: Rgb = (85, 85, 85);

const RULE: Rgb = (34, 51, 68);

const HEAD_FILL: Rgb = (232, 237, 242);

const KEY_FILL: Rgb = (245, 247, 249);

const BORDER: Rgb = (187, 187, 187);

const PASS: Rgb = (26, 127, 55);

const FAIL: Rgb = (179, 38, 30);

const WARN: Rgb = (138, 75, 0);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Style {
    Regular,
    Bold,
    Mono,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Align {
    Left,
    Right,
}

/// One thing drawn on a page, in points from the top-left corner.
enum Op {
    Text {
        x: f32,
        baseline: f32,
        size: f32,
        style: Style,
        color: Rgb,
        text: String,
    },
    Rect {
        x: f32,
        y: f32,
        w: f32,
        h: f32,
        fill: Option<Rgb>,
        stroke: Option<Rgb>,
    },
    Line {
        x1: f32,
        y1: f32,
        x2: f32,
        y2: f32,
        width: f32,
        color: Rgb,
    },
    Svg {
        x: f32,
        y: f32,
        w: f32,
        h: f32,
        tree: usize,
    },
}

/// The compiled-in fonts, for drawing (krilla) and measuring (ttf-parser).
struct Fonts {
    regular: Font,
    bold: Font,
    mono: Font,
    faces: [ttf_parser::Face<'static>; 3],
}

impl Fonts {
    fn new() -> Result<Self> {
        let data = [
            dejavu::sans::regular(),
            dejavu::sans::bold(),
            dejavu::sans_mono::regular(),
        ];
        let font = |d: &'static [u8]| {
            Font::new(d.into(), 0).ok_or_else(|| anyhow!("the compiled-in DejaVu font"))
        };
        let face = |d: &'static [u8]| {
            ttf_parser::Face::parse(d, 0).map_err(|e| anyhow!("the compiled-in DejaVu font: {e}"))
        };
        Ok(Self {
            regular: font(data[0])?,
            bold: font(data[1])?,
            mono: font(data[2])?,
            faces: [face(data[0])?, face(data[1])?, face(data[2])?],
        })
    }

    fn face(&self, s: Style) -> &ttf_parser::Face<'static> {
        let [r, b, m] = &self.faces;
        match s {
            Style::Regular => r,
            Style::Bold => b,
            Style::Mono => m,
        }
    }

    fn font(&self, s: Style) -> Font {
        match s {
            Style::Regular => self.regular.clone(),
            Style::Bold => self.bold.clone(),
            Style::Mono => self.mono.clone(),
        }
        .clone()
    }

    /// The advance width of `text` at `size`, points.
    fn width(&self, text: &str, size: f32, s: Style) -> f32 {
        let f = self.face(s);
        let upem = f32::from(f.units_per_em()).max(1.0);
        let units: f32 = text
            .chars()
            .map(|c| {
                f.glyph_index(c)
                    .and_then(|g| f.glyph_hor_advance(g))
                    .map_or(upem * 0.6, f32::from)
            })
            .sum();
        units / upem * size
    }

    /// `text` broken into lines no wider than `w` at word boundaries; a word wider
    /// than a line is broken between characters.
    fn wrap(&self, text: &str, size: f32, s: Style, w: f32) -> Vec<String> {
        let mut lines = Vec::new();
        let mut line = String::new();
        for word in text.split(' ') {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if self.width(&candidate, size, s) <= w {
                line = candidate;
                continue;
            }
            if !line.is_empty() {
                lines.push(std::mem::take(&mut line));
            }
            for c in word.chars() {
                let mut next = line.clone();
                next.push(c);
                if self.width(&next, size, s) > w && !line.is_empty() {
                    lines.push(std::mem::take(&mut line));
                    line.push(c);
                } else {
                    line = next;
                }
            }
        }
        if !line.is_empty() || lines.is_empty() {
            lines.push(line);
        }
        lines
    }
}

/// A table column: title, share of the width, alignment.
struct Column<'a> {
    title: &'a str,
    share: f32,
    align: Align,
}

const fn col(title: &str, share: f32, align: Align) -> Column<'_> {
    Column {
        title,
        share,
        align,
    }
}

/// A cell: text, style, colour.
struct Cell {
    text: String,
    style: Style,
    color: Rgb,
}

fn cell(text: impl Into<String>) -> Cell {
    Cell {
        text: text.into(),
        style: Style::Regular,
        color: INK,
    }
}

/// The pages being laid out.
struct Flow<'f> {
    fonts: &'f Fonts,
    pages: Vec<Vec<Op>>,
    y: f32,
}

impl<'f> Flow<'f> {
    fn new(fonts: &'f Fonts) -> Self {
        Self {
            fonts,
            pages: vec![Vec::new()],
            y: MARGIN,
        }
    }

    fn push(&mut self, op: Op) {
        if let Some(p) = self.pages.last_mut() {
            p.push(op);
        }
    }

    fn new_page(&mut self) {
        self.pages.push(Vec::new());
        self.y = MARGIN;
    }

    /// Starts a new page unless `h` more points fit on this one.
    fn ensure(&mut self, h: f32) -> bool {
        if self.y + h > PAGE.1 - MARGIN - FOOT {
            self.new_page();
            true
        } else {
            false
        }
    }

    fn text(&mut self, x: f32, baseline: f32, size: f32, style: Style, color: Rgb, text: &str) {
        self.push(Op::Text {
            x,
            baseline,
            size,
            style,
            color,
            text: text.to_string(),
        });
    }

    /// A paragraph, wrapped to the width.
    fn para(&mut self, text: &str, size: f32, style: Style, color: Rgb) {
        let lead = size * 1.35;
        for line in self.fonts.wrap(text, size, style, WIDTH) {
            self.ensure(lead);
            self.text(MARGIN, self.y + size, size, style, color, &line);
            self.y += lead;
        }
    }

    /// A section heading with its rule; kept with at least `keep` points of what
    /// follows.
    fn heading(&mut self, title: &str, keep: f32) {
        self.ensure(30.0 + keep);
        self.y += 8.0;
        self.text(MARGIN, self.y + 11.0, 11.0, Style::Bold, INK, title);
        self.y += 14.0;
        self.push(Op::Line {
            x1: MARGIN,
            y1: self.y,
            x2: MARGIN + WIDTH,
            y2: self.y,
            width: 1.5,
            color: RULE,
        });
        self.y += 5.0;
    }

    /// A table; its header is repeated on every page it spans.
    fn table(&mut self, cols: &[Column<'_>], rows: &[Vec<Cell>], size: f32) {
        let total: f32 = cols.iter().map(|c| c.share).sum::<f32>().max(1e-6);
        let widths: Vec<f32> = cols.iter().map(|c| c.share / total * WIDTH).collect();
        let header: Vec<Cell> = cols
            .iter()
            .map(|c| Cell {
                text: c.title.to_string(),
                style: Style::Bold,
                color: INK,
            })
            .collect();
        let aligns: Vec<Align> = cols.iter().map(|c| c.align).collect();
        self.ensure(3.0 * size * 1.3 + 6.0);
        self.row(&widths, &aligns, &header, size, Some(HEAD_FILL));
        for r in rows {
            let h = self.row_height(&widths, r, size);
            if self.ensure(h) {
                self.row(&widths, &aligns, &header, size, Some(HEAD_FILL));
            }
            self.row(&widths, &aligns, r, size, None);
        }
        self.y += 6.0;
    }

    fn row_height(&self, widths: &[f32], cells: &[Cell], size: f32) -> f32 {
        let lines = cells
            .iter()
            .zip(widths)
            .map(|(c, w)| self.fonts.wrap(&c.text, size, c.style, w - 5.0).len())
            .max()
            .unwrap_or(1);
        lines as f32 * size * 1.25 + 3.0
    }

    fn row(
        &mut self,
        widths: &[f32],
        aligns: &[Align],
        cells: &[Cell],
        size: f32,
        fill: Option<Rgb>,
    ) {
        let h = self.row_height(widths, cells, size);
        let mut x = MARGIN;
        for ((c, w), a) in cells.iter().zip(widths).zip(aligns) {
            self.push(Op::Rect {
                x,
                y: self.y,
                w: *w,
                h,
                fill,
                stroke: Some(BORDER),
            });
            for (i, line) in self
                .fonts
                .wrap(&c.text, size, c.style, w - 5.0)
                .iter()
                .enumerate()
            {
                let lw = self.fonts.width(line, size, c.style);
                let tx = match a {
                    Align::Left => x + 2.5,
                    Align::Right => x + w - 2.5 - lw,
                };
                let baseline = self.y + 1.5 + size * (1.0 + 1.25 * i as f32) - size * 0.12;
                self.text(tx, baseline, size, c.style, c.color, line);
            }
            x += w;
        }
        self.y += h;
    }

    /// Two-column key–value table.
    fn kv(&mut self, rows: Vec<(String, Cell)>) {
        let key = 0.3 * WIDTH;
        let widths = [key, WIDTH - key];
        let aligns = [Align::Left, Align::Left];
        for (k, v) in rows {
            let cells = [cell(k), v];
            let h = self.row_height(&widths, &cells, 8.0);
            self.ensure(h);
            // The key column's shading; `row` draws the borders and the text.
            self.push(Op::Rect {
                x: MARGIN,
                y: self.y,
                w: key,
                h,
                fill: Some(KEY_FILL),
                stroke: None,
            });
            self.row(&widths, &aligns, &cells, 8.0, None);
        }
        self.y += 6.0;
    }
}

fn opt(v: &Option<String>) -> String {
    v.as_deref().map_or("—".into(), str::to_string)
}

fn title(i: usize) -> &'static str {
    SECTIONS.get(i).map_or("", |s| s.1)
}

/// Lays out the certificate's pages; returns them with the plots' SVG sources.
fn layout<'f>(c: &Certificate, fonts: &'f Fonts) -> (Flow<'f>, Vec<String>) {
    let mut f = Flow::new(fonts);
    let id = &c.identity;
    f.para(
        &format!("Calibration certificate — probe {}", id.probe_id),
        15.0,
        Style::Bold,
        INK,
    );
    f.para(
        &format!(
            "{} {} · certificate format {} · fit {}",
            id.software.name, id.software.version, c.version, id.fit_time
        ),
        8.5,
        Style::Regular,
        GREY,
    );

    f.heading(title(0), 60.0);
    let mono = |t: String| Cell {
        text: t,
        style: Style::Mono,
        color: INK,
    };
    let mut rows = vec![
        ("Probe".to_string(), cell(id.probe_id.clone())),
        ("Stand".into(), cell(opt(&id.stand_id))),
        ("Operator".into(), cell(opt(&id.operator))),
        (
            "Fit time".into(),
            cell(format!("{} (Unix {})", id.fit_time, id.fit_time_unix)),
        ),
        (
            "Software".into(),
            cell(format!("{} {}", id.software.name, id.software.version)),
        ),
        (
            "Fit".into(),
            cell(format!("order {}, method {}", id.order, id.method)),
        ),
    ];
    for i in &id.inputs {
        rows.push((
            format!("Input {}", i.name),
            mono(format!("SHA-256 {} ({} bytes)", i.sha256, i.bytes)),
        ));
    }
    rows.push((
        format!("Blob {}", id.blob.name),
        mono(format!(
            "SHA-256 {} ({} bytes, {})",
            id.blob.sha256,
            id.blob.bytes,
            if id.blob_written {
                "written"
            } else {
                "not written"
            }
        )),
    ));
    f.kv(rows);

    let rf = &c.reference_field;
    f.heading(title(1), 50.0);
    f.kv(vec![
        (
            "Total field".into(),
            cell(format!(
                "{} nT ({})",
                num(Some(rf.total_nt), 1),
                source(rf.total_source)
            )),
        ),
        (
            "Dip".into(),
            cell(format!(
                "{}° ({})",
                num(Some(rf.dip_deg), 3),
                source(rf.dip_source)
            )),
        ),
        (
            "Declination".into(),
            cell(format!(
                "{}° ({})",
                num(rf.declination_deg, 3),
                source(rf.declination_source)
            )),
        ),
        (
            "Dip from the stand data".into(),
            cell(format!("{}°", num(Some(rf.fitted_dip_deg), 3))),
        ),
    ]);
    let d = &c.stand_design;
    f.heading(title(2), 40.0);
    let q: Vec<String> = d
        .toolface_quadrants
        .iter()
        .map(|q| {
            let a = u32::from(*q) * 90;
            format!("{a}–{}°", a + 90)
        })
        .collect();
    f.kv(vec![
        (
            "Positions".into(),
            cell(format!("{} ({} rows)", d.positions, d.rows)),
        ),
        (
            "Inclination range".into(),
            cell(format!(
                "{}° … {}°",
                num(Some(d.inc_min_deg), 1),
                num(Some(d.inc_max_deg), 1)
            )),
        ),
        (
            "Toolface quadrants".into(),
            cell(format!(
                "{} of 4: {}",
                d.toolface_quadrants.len(),
                q.join(", ")
            )),
        ),
    ]);

    let v = &c.verdict;
    f.heading(title(3), 60.0);
    let word = if v.pass { "PASS" } else { "FAIL" };
    let ww = fonts.width(word, 13.0, Style::Bold);
    f.ensure(24.0);
    f.push(Op::Rect {
        x: MARGIN,
        y: f.y,
        w: ww + 16.0,
        h: 19.0,
        fill: Some(if v.pass { PASS } else { FAIL }),
        stroke: None,
    });
    let base = f.y + 14.5;
    f.text(MARGIN + 8.0, base, 13.0, Style::Bold, (255, 255, 255), word);
    f.text(
        MARGIN + ww + 24.0,
        base,
        10.0,
        Style::Regular,
        INK,
        &format!(
            "against the spec |ΔINC| ≤ {}°, |ΔAZ| ≤ {}°",
            num(Some(v.spec_inc_deg), 3),
            num(Some(v.spec_azi_deg), 3)
        ),
    );
    f.y += 25.0;
    let at = |p: &Option<String>| opt(p);
    let mut rows = vec![
        (
            "Max |ΔINC| after".to_string(),
            cell(format!(
                "{}° at {} (RMS {}°)",
                num(Some(v.max_inc_deg), 4),
                at(&v.max_inc_position),
                num(Some(v.rms_inc_deg), 4)
            )),
        ),
        (
            "Max |ΔAZ| after".into(),
            cell(format!(
                "{}° at {} (RMS {}°)",
                num(Some(v.max_azi_deg), 4),
                at(&v.max_azi_position),
                num(Some(v.rms_azi_deg), 4)
            )),
        ),
        (
            "Positions failing QC".into(),
            cell(v.qc_failures.to_string()),
        ),
    ];
    if let Some(t) = &c.thermal {
        rows.push((
            "Set by".into(),
            cell(format!(
                "|ΔINC|: plateau {}; |ΔAZ|: plateau {} (the temperature model at each position's temperature)",
                ct::plateau_label(t, t.max_inc_plateau),
                ct::plateau_label(t, t.max_azi_plateau)
            )),
        ));
    }
    for ff in &v.field_failures {
        rows.push((
            "Reference field".into(),
            Cell {
                text: ff.clone(),
                style: Style::Regular,
                color: WARN,
            },
        ));
    }
    f.kv(rows);

    // As in the HTML: a thermal certificate's model before the per-position table.
    let mut sources = Vec::new();
    if let Some(t) = &c.thermal {
        thermal(&mut f, c, t, &mut sources);
    }

    f.heading(title(4), 80.0);
    let r = Align::Right;
    let cols = [
        col("pos", 1.1, Align::Left),
        col("INC ref (°)", 1.0, r),
        col("AZ ref (°)", 1.0, r),
        col("HS ref (°)", 1.0, r),
        col("ΔINC before (°)", 1.05, r),
        col("ΔAZ before (°)", 1.05, r),
        col("ΔGTF before (°)", 1.05, r),
        col("ΔINC after (°)", 1.0, r),
        col("ΔAZ after (°)", 1.0, r),
        col("ΔGTF after (°)", 1.0, r),
        col("ΔG (mg)", 0.9, r),
        col("ΔB (nT)", 0.9, r),
        col("Δdip (°)", 0.95, r),
        col("QC", 0.7, Align::Left),
    ];
    let rows: Vec<Vec<Cell>> = c
        .positions
        .iter()
        .map(|p| {
            let [bi, ba, bg] = deltas(p.before);
            let [ai, aa, ag] = deltas(p.after);
            let mut row: Vec<Cell> = [
                ct::position_label_text(p),
                num(Some(p.inc_ref_deg), 2),
                num(Some(p.azi_ref_deg), 2),
                num(Some(p.hs_ref_deg), 2),
                bi,
                ba,
                bg,
                ai,
                aa,
                ag,
                num(p.dg_mg, 3),
                num(p.db_nt, 1),
                num(p.ddip_deg, 4),
            ]
            .into_iter()
            .map(cell)
            .collect();
            row.push(if p.qc_pass {
                cell("pass")
            } else {
                Cell {
                    text: "fail".into(),
                    style: Style::Bold,
                    color: FAIL,
                }
            });
            row
        })
        .collect();
    f.table(&cols, &rows, 6.5);

    // The plots, two a row, from the HTML's own SVG.
    let plots = plot_svgs(c);
    f.heading(title(5), 140.0);
    let (pw, gap) = ((WIDTH - 10.0) / 2.0, 10.0);
    let ph = pw * 220.0 / 560.0;
    for pair in plots.chunks(2) {
        let cap_lines = pair
            .iter()
            .map(|(cap, _)| fonts.wrap(cap, 7.5, Style::Regular, pw).len())
            .max()
            .unwrap_or(1);
        let cap_h = cap_lines as f32 * 7.5 * 1.3;
        f.ensure(cap_h + ph + 10.0);
        for (k, (cap, svg)) in pair.iter().enumerate() {
            let x = MARGIN + k as f32 * (pw + gap);
            for (i, line) in fonts.wrap(cap, 7.5, Style::Regular, pw).iter().enumerate() {
                f.text(
                    x,
                    f.y + 7.5 * (1.0 + 1.3 * i as f32),
                    7.5,
                    Style::Regular,
                    GREY,
                    line,
                );
            }
            f.push(Op::Svg {
                x,
                y: f.y + cap_h + 2.0,
                w: pw,
                h: ph,
                tree: sources.len(),
            });
            sources.push(svg.clone());
        }
        f.y += cap_h + ph + 10.0;
    }

    f.heading(title(6), 80.0);
    for t in &c.triads {
        let [fx, fy, fz] = t.full_scale;
        f.ensure(60.0);
        f.para(&t.sensor, 9.5, Style::Bold, INK);
        f.para(
            &format!(
                "full scale x, y, z: {}, {}, {} (raw units)",
                sci(Some(fx)),
                sci(Some(fy)),
                sci(Some(fz))
            ),
            8.0,
            Style::Regular,
            GREY,
        );
        let cols = [
            col("parameter", 1.0, Align::Left),
            col("meaning", 3.2, Align::Left),
            col("value", 1.4, r),
            col("1σ", 1.3, r),
            col("unit", 0.9, Align::Left),
        ];
        let rows: Vec<Vec<Cell>> = t
            .coefficients
            .iter()
            .map(|k| {
                vec![
                    cell(k.name.clone()),
                    cell(k.meaning.clone()),
                    cell(sci(Some(k.value))),
                    cell(sci(k.sigma)),
                    cell(k.unit.clone()),
                ]
            })
            .collect();
        f.table(&cols, &rows, 7.5);
    }

    f.heading(title(7), 80.0);
    f.para(
        "The probe's predicted 1σ residual sensor errors after this calibration (from the fit's \
         parameter uncertainties), beside the ISCWSA MWD model's standard magnitudes.",
        8.0,
        Style::Regular,
        GREY,
    );
    let cols = [
        col("term", 0.8, Align::Left),
        col("what", 2.2, Align::Left),
        col("predicted 1σ", 1.3, r),
        col("ISCWSA standard", 1.3, r),
        col("unit", 0.7, Align::Left),
        col("derived as", 3.4, Align::Left),
    ];
    let rows: Vec<Vec<Cell>> = c
        .error_terms
        .iter()
        .map(|t| {
            vec![
                cell(t.name.clone()),
                cell(t.description.clone()),
                cell(sci(t.predicted)),
                cell(sci(Some(t.standard))),
                cell(t.unit.clone()),
                cell(t.derivation.clone()),
            ]
        })
        .collect();
    f.table(&cols, &rows, 7.5);

    if !c.warnings.is_empty() {
        f.heading("Warnings", 30.0);
        for w in &c.warnings {
            f.para(&format!("• {w}"), 8.0, Style::Regular, WARN);
        }
    }
    (f, sources)
}

/// The temperature model's sections (as the HTML's, from the same rows and SVG).
fn thermal(f: &mut Flow<'_>, c: &Certificate, t: &Thermal, sources: &mut Vec<String>) {
    let fonts = f.fonts;
    let title = |i: usize| THERMAL_SECTIONS.get(i).map_or("", |s| s.1);
    f.heading(title(0), 80.0);
    f.kv(ct::summary_rows(c, t)
        .into_iter()
        .map(|(k, v)| (k, cell(v)))
        .collect());
    let r = Align::Right;
    for tt in &t.triads {
        f.ensure(60.0);
        f.para(
            &format!("{} drift terms (unit per τ^k)", tt.sensor),
            9.5,
            Style::Bold,
            INK,
        );
        let cols = [
            col("parameter", 0.9, Align::Left),
            col("degree", 0.75, r),
            col("τ⁰ ± σ", 2.0, r),
            col("τ¹ ± σ", 2.0, r),
            col("τ² ± σ", 2.0, r),
            col("τ³ ± σ", 2.0, r),
            col("unit", 0.9, Align::Left),
        ];
        let rows: Vec<Vec<Cell>> = tt
            .coefficients
            .iter()
            .map(|k| {
                let mut row = vec![cell(k.name.clone()), cell(k.degree.to_string())];
                row.extend(ct::terms_text(k).into_iter().map(cell));
                row.push(cell(k.unit.clone()));
                row
            })
            .collect();
        f.table(&cols, &rows, 6.5);
    }
    f.heading(title(1), 60.0);
    f.para(
        "Max |ΔINC| and |ΔAZ| (°) of each plateau's positions: uncorrected, by the plateau's own \
         single-temperature fit, and by the temperature model at each position's temperature.",
        8.0,
        Style::Regular,
        GREY,
    );
    let cols = [
        col("plateau (°C)", 1.0, r),
        col("span (°C)", 1.4, r),
        col("positions", 0.9, r),
        col("before |ΔINC|", 1.0, r),
        col("before |ΔAZ|", 1.0, r),
        col("own fit |ΔINC|", 1.0, r),
        col("own fit |ΔAZ|", 1.0, r),
        col("model |ΔINC|", 1.0, r),
        col("model |ΔAZ|", 1.0, r),
    ];
    let rows: Vec<Vec<Cell>> = ct::plateau_rows(t)
        .into_iter()
        .map(|row| row.into_iter().map(cell).collect())
        .collect();
    f.table(&cols, &rows, 7.5);
    f.heading(title(2), 60.0);
    if t.cross_validation.is_empty() {
        f.para(
            "No cross-validation: it was skipped, or the plateaus cannot test a degree (a degree-d \
             model needs d + 2 plateaus to be tested between them).",
            8.0,
            Style::Regular,
            GREY,
        );
    } else {
        f.para(
            "Each plateau in turn left out, the model fitted on the others and surveyed at its \
             positions (°; RMS pointing = √(ΔINC² + (sin INC·ΔAZ)²)). The interior plateaus' score \
             justifies the degree.",
            8.0,
            Style::Regular,
            GREY,
        );
        let cols = [
            col("degree", 0.6, r),
            col("left out", 1.3, Align::Left),
            col("max |ΔINC|", 1.0, r),
            col("max |ΔAZ|", 1.0, r),
            col("RMS pointing", 1.0, r),
            col("note", 3.0, Align::Left),
        ];
        let rows: Vec<Vec<Cell>> = ct::cross_validation_rows(t)
            .into_iter()
            .map(|row| row.into_iter().map(cell).collect())
            .collect();
        f.table(&cols, &rows, 7.5);
    }
    f.heading(title(3), 120.0);
    for (cap, svg, aspect) in drift_svgs(t) {
        let w = WIDTH * 0.8;
        let h = w * aspect;
        let lines = fonts.wrap(&cap, 7.5, Style::Regular, WIDTH);
        let cap_h = lines.len() as f32 * 7.5 * 1.3;
        f.ensure(cap_h + h + 10.0);
        for (i, line) in lines.iter().enumerate() {
            f.text(
                MARGIN,
                f.y + 7.5 * (1.0 + 1.3 * i as f32),
                7.5,
                Style::Regular,
                GREY,
                line,
            );
        }
        f.push(Op::Svg {
            x: MARGIN,
            y: f.y + cap_h + 2.0,
            w,
            h,
            tree: sources.len(),
        });
        sources.push(svg);
        f.y += cap_h + h + 10.0;
    }
}

fn color(c: Rgb) -> rgb::Color {
    rgb::Color::new(c.0, c.1, c.2)
}

/// The certificate as PDF bytes.
pub fn pdf(c: &Certificate, seal: &super::Seal) -> Result<Vec<u8>> {
    let fonts = Fonts::new()?;
    let (flow, sources) = layout(c, &fonts);
    let mut options = usvg::Options {
        font_family: "DejaVu Sans".into(),
        ..usvg::Options::default()
    };
    for data in [dejavu::sans::regular(), dejavu::sans::bold()] {
        options.fontdb_mut().load_font_data(data.to_vec());
    }
    let trees = sources
        .iter()
        .map(|s| usvg::Tree::from_str(s, &options).map_err(|e| anyhow!("certificate plot: {e}")))
        .collect::<Result<Vec<_>>>()?;
    let mut doc = Document::new();
    doc.set_metadata(
        Metadata::new()
            .title(format!(
                "Calibration certificate — probe {}",
                c.identity.probe_id
            ))
            .creator(format!(
                "{} {}",
                c.identity.software.name, c.identity.software.version
            )),
    );
    let settings = PageSettings::from_wh(PAGE.0, PAGE.1).ok_or_else(|| anyhow!("A4 page size"))?;
    let n = flow.pages.len();
    for (i, ops) in flow.pages.iter().enumerate() {
        let mut page = doc.start_page_with(settings.clone());
        let mut s = page.surface();
        let footer = format!(
            "Calibration certificate — probe {} — page {} of {n}",
            c.identity.probe_id,
            i + 1
        );
        let foot = [
            Op::Text {
                x: MARGIN,
                baseline: PAGE.1 - MARGIN + 4.0,
                size: 7.0,
                style: Style::Regular,
                color: GREY,
                text: footer,
            },
            // The signature's standing, in the top margin of every page.
            Op::Text {
                x: MARGIN,
                baseline: MARGIN - 14.0,
                size: 8.0,
                style: Style::Bold,
                color: match seal {
                    super::Seal::Signed(_) => PASS,
                    super::Seal::Unsigned(_) => FAIL,
                },
                text: seal.line(),
            },
        ];
        for op in ops.iter().chain(foot.iter()) {
            match op {
                Op::Text {
                    x,
                    baseline,
                    size,
                    style,
                    color: c,
                    text,
                } => {
                    s.set_fill(Some(Fill {
                        paint: color(*c).into(),
                        opacity: NormalizedF32::ONE,
                        rule: Default::default(),
                    }));
                    s.set_stroke(None);
                    s.draw_text(
                        Point::from_xy(*x, *baseline),
                        fonts.font(*style),
                        *size,
                        text,
                        false,
                        TextDirection::Auto,
                    );
                }
                Op::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                } => {
                    let mut pb = PathBuilder::new();
                    pb.move_to(*x, *y);
                    pb.line_to(x + w, *y);
                    pb.line_to(x + w, y + h);
                    pb.line_to(*x, y + h);
                    pb.close();
                    if let Some(path) = pb.finish() {
                        s.set_fill(fill.map(|f| Fill {
                            paint: color(f).into(),
                            opacity: NormalizedF32::ONE,
                            rule: Default::default(),
                        }));
                        s.set_stroke(stroke.map(|st| Stroke {
                            paint: color(st).into(),
                            width: 0.5,
                            ..Stroke::default()
                        }));
                        s.draw_path(&path);
                    }
                }
                Op::Line {
                    x1,
                    y1,
                    x2,
                    y2,
                    width,
                    color: c,
                } => {
                    let mut pb = PathBuilder::new();
                    pb.move_to(*x1, *y1);
                    pb.line_to(*x2, *y2);
                    if let Some(path) = pb.finish() {
                        s.set_fill(None);
                        s.set_stroke(Some(Stroke {
                            paint: color(*c).into(),
                            width: *width,
                            ..Stroke::default()
                        }));
                        s.draw_path(&path);
                    }
                }
                Op::Svg { x, y, w, h, tree } => {
                    if let (Some(t), Some(size)) = (trees.get(*tree), Size::from_wh(*w, *h)) {
                        s.push_transform(&krilla::geom::Transform::from_translate(*x, *y));
                        s.draw_svg(t, size, SvgSettings::default());
                        s.pop();
                    }
                }
            }
        }
        s.finish();
        page.finish();
    }
    doc.finish()
        .map_err(|e| anyhow!("cannot make the PDF: {e:?}"))
}
