//! Plots as SVG, drawn by hand (lines, bands, markers, axes, legend), then turned into a PNG
//! and an SVG whose text is outlined, both with the embedded DejaVu Sans font, so they render
//! the same on a machine without fonts.

use std::fmt::Write;
use std::sync::Arc;

use crate::escape::escape as esc;
use crate::format::tick as fmt_tick;
use tb_results::ResultsError;

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// A line with an optional band (e.g. a confidence interval).
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Legend label; empty: not in the legend.
    pub label: String,
    /// CSS colour.
    pub color: String,
    /// Line width in pixels.
    pub width: f64,
    /// SVG dash array, e.g. `6 4`; empty: solid.
    pub dash: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Band (x, low, high), drawn under the line.
    pub band: Vec<(f64, f64, f64)>,
    /// Marker at the last point (`x` for a divergence).
    pub end_marker: Option<char>,
    /// Draw a dot at every point.
    pub dots: bool,
    /// One hover text per point (an SVG `<title>` on a dot); empty: none.
    pub titles: Vec<String>,
    /// CSS class of the series' group (`seed`: hidden until the page shows each seed).
    pub class: String,
}

/// A vertical or horizontal reference line.
#[derive(Debug, Clone)]
pub struct Rule {
    /// x (vertical) or y (horizontal) position.
    pub at: f64,
    /// Label written next to it.
    pub label: String,
    /// CSS colour.
    pub color: String,
}

/// One set of axes.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above the axes.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Vertical lines (e.g. the transfer point).
    pub vlines: Vec<Rule>,
    /// Horizontal lines (e.g. thresholds).
    pub hlines: Vec<Rule>,
    /// Labels of y = 0, 1, 2, ... instead of numeric ticks (a forest plot).
    pub y_categories: Vec<String>,
}

/// A figure of panels side by side.
#[derive(Debug, Clone, Default)]
pub struct Figure {
    /// Title over all panels.
    pub title: String,
    /// Panels, left to right.
    pub panels: Vec<Panel>,
}

/// A colour per index, readable on white and for common colour blindness (Okabe-Ito).
pub fn color(i: usize) -> String {
    const C: [&str; 8] =
        ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442"];
    C[i % C.len()].to_string()
}

/// About five round tick values covering [lo, hi].
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span {
        out.push(if t.abs() < 1e-12 * span { 0.0 } else { t });
        t += step;
    }
    out
}

// Panels two to a row: a figure is at most 1200 px wide, the report page's content width, so
// it is shown unscaled and its text (12 px and up) is as large as the page's small text.
const PW: f64 = 500.0;
const PW_CATEGORIES: f64 = 400.0;
const PH: f64 = 320.0;
const ML: f64 = 72.0;
const ML_CATEGORIES: f64 = 180.0;
const MR: f64 = 20.0;
const MT: f64 = 60.0;
const MB: f64 = 60.0;
const COLUMNS: usize = 2;
/// Font sizes: ticks, rule labels and legend are never below `SMALL`.
const SMALL: f64 = 12.0;

/// Approximate width of `text` at `size` px in DejaVu Sans (for layout and label collisions).
fn text_width(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * size * 0.6
}

/// A label's box (x, y of the baseline, width, height), for collision checks.
#[derive(Clone, Copy)]
struct LabelBox {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl LabelBox {
    fn overlaps(&self, o: &LabelBox) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y - self.h < o.y && o.y - o.h < self.y
    }
}

impl Figure {
    /// The figure as SVG text (with `<text>` elements in DejaVu Sans).
    pub fn to_svg(&self) -> String {
        let n = self.panels.len().max(1);
        let categories = self.panels.iter().any(|p| !p.y_categories.is_empty());
        let (ml, pw) = if categories { (ML_CATEGORIES, PW_CATEGORIES) } else { (ML, PW) };
        let cols = n.min(COLUMNS);
        let rows = n.div_ceil(COLUMNS);
        let w = cols as f64 * (ml + pw + MR);
        let mut legend: Vec<&Series> = Vec::new();
        for p in &self.panels {
            for se in &p.series {
                if !se.label.is_empty() && !legend.iter().any(|l| l.label == se.label) {
                    legend.push(se);
                }
            }
        }
        // The legend under the panels, in rows that fit the width.
        let mut places = Vec::new();
        let (mut lx, mut ly) = (10.0, 0.0);
        for se in &legend {
            let item = 40.0 + text_width(&se.label, 13.0) + 24.0;
            if lx + item > w && lx > 10.0 {
                (lx, ly) = (10.0, ly + 22.0);
            }
            places.push((lx, ly));
            lx += item;
        }
        let legend_h = if legend.is_empty() { 0.0 } else { ly + 34.0 };
        let panels_h = rows as f64 * (MT + PH + MB);
        let h = panels_h + legend_h + 10.0;
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans" font-size="14">"#
        );
        let _ = write!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
        let _ = write!(
            s,
            r#"<text x="{}" y="24" font-size="17" text-anchor="middle" font-weight="bold">{}</text>"#,
            w / 2.0,
            esc(&self.title)
        );
        for (i, p) in self.panels.iter().enumerate() {
            let (c, r) = (i % COLUMNS, i / COLUMNS);
            let x0 = c as f64 * (ml + pw + MR) + ml;
            let y0 = r as f64 * (MT + PH + MB) + MT;
            draw_panel(&mut s, p, x0, y0, pw);
        }
        for (se, (lx, ly)) in legend.iter().zip(places) {
            let y = panels_h + 14.0 + ly;
            let _ = write!(
                s,
                r#"<line x1="{lx}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-width="{}" stroke-dasharray="{}"/>"#,
                lx + 30.0,
                se.color,
                se.width.max(1.5),
                se.dash
            );
            let _ = write!(
                s,
                r#"<text class="legend" x="{}" y="{}" font-size="13">{}</text>"#,
                lx + 36.0,
                y + 4.5,
                esc(&se.label)
            );
        }
        s.push_str("</svg>");
        s
    }

    /// PNG bytes and an SVG with outlined text, rendered with the embedded font.
    pub fn render(&self) -> Result<(Vec<u8>, String), ResultsError> {
        let svg = self.to_svg();
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(FONT.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        let opt = usvg::Options { fontdb: Arc::new(db), ..Default::default() };
        let tree = usvg::Tree::from_str(&svg, &opt)
            .map_err(|e| ResultsError::invalid(format!("plot SVG: {e}")))?;
        let size = tree.size().to_int_size();
        let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
            .ok_or_else(|| ResultsError::invalid("plot has zero size"))?;
        resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
        let png = pixmap.encode_png().map_err(|e| ResultsError::invalid(format!("PNG: {e}")))?;
        let outlined = tree.to_string(&usvg::WriteOptions::default());
        Ok((png, outlined))
    }
}

/// Where a panel sits and what data range it shows: the scales from data to SVG coordinates.
#[derive(Clone, Copy)]
struct Frame {
    x0: f64,
    y0: f64,
    pw: f64,
    xlo: f64,
    xhi: f64,
    ylo: f64,
    yhi: f64,
}

impl Frame {
    /// The frame of panel `p` at `(x0, y0)`, `pw` wide: its data's finite range, padded.
    fn fit(p: &Panel, x0: f64, y0: f64, pw: f64) -> Frame {
        let mut xs: Vec<f64> = Vec::new();
        let mut ys: Vec<f64> = Vec::new();
        for se in &p.series {
            xs.extend(se.points.iter().map(|q| q.0));
            ys.extend(se.points.iter().map(|q| q.1));
            ys.extend(se.band.iter().flat_map(|b| [b.1, b.2]));
        }
        xs.extend(p.vlines.iter().map(|r| r.at));
        ys.extend(p.hlines.iter().map(|r| r.at));
        let finite = |v: &Vec<f64>| v.iter().copied().filter(|x| x.is_finite()).collect::<Vec<_>>();
        let (xs, ys) = (finite(&xs), finite(&ys));
        let (mut xlo, mut xhi) = (
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let (mut ylo, mut yhi) = (
            ys.iter().copied().fold(f64::INFINITY, f64::min),
            ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        // Empty or non-finite data (a panel with only NaN values) gets a unit range.
        if !xlo.is_finite() {
            (xlo, xhi) = (0.0, 1.0);
        }
        if !ylo.is_finite() || !yhi.is_finite() {
            (ylo, yhi) = (0.0, 1.0);
        }
        if xhi <= xlo {
            xhi = xlo + 1.0;
        }
        if yhi <= ylo {
            (ylo, yhi) = (ylo - 1.0, yhi + 1.0);
        }
        let pad = 0.05 * (yhi - ylo);
        let (ylo, yhi) = if p.y_categories.is_empty() {
            (ylo - pad, yhi + pad)
        } else {
            (-0.6, p.y_categories.len() as f64 - 0.4)
        };
        if !p.y_categories.is_empty() {
            // Forest plots: room around the dots.
            let xpad = 0.06 * (xhi - xlo).max(1e-9);
            (xlo, xhi) = (xlo - xpad, xhi + xpad);
        }
        Frame { x0, y0, pw, xlo, xhi, ylo, yhi }
    }

    fn sx(&self, x: f64) -> f64 {
        self.x0 + (x - self.xlo) / (self.xhi - self.xlo) * self.pw
    }

    fn sy(&self, y: f64) -> f64 {
        self.y0 + PH - (y.clamp(self.ylo, self.yhi) - self.ylo) / (self.yhi - self.ylo) * PH
    }
}

fn draw_panel(s: &mut String, p: &Panel, x0: f64, y0: f64, pw: f64) {
    let f = Frame::fit(p, x0, y0, pw);
    draw_axes(s, p, &f);
    draw_bands(s, p, &f);
    draw_rules(s, p, &f);
    for se in &p.series {
        draw_series(s, se, &f);
    }
}

/// Title, frame, grid lines with their tick or category labels, and the axis labels.
fn draw_axes(s: &mut String, p: &Panel, f: &Frame) {
    let Frame { x0, y0, pw, xlo, xhi, ylo, yhi } = *f;
    let (sx, sy) = (|x| f.sx(x), |y| f.sy(y));
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" font-size="14" text-anchor="middle">{}</text>"#,
        x0 + pw / 2.0,
        y0 - 12.0,
        esc(&p.title)
    );
    let _ = write!(
        s,
        r##"<rect x="{x0}" y="{y0}" width="{pw}" height="{PH}" fill="none" stroke="#444"/>"##
    );
    for t in ticks(xlo, xhi) {
        let x = sx(t);
        let _ = write!(
            s,
            r##"<line x1="{x}" y1="{y0}" x2="{x}" y2="{}" stroke="#e6e6e6"/><text x="{x}" y="{}" text-anchor="middle" font-size="{SMALL}">{}</text>"##,
            y0 + PH,
            y0 + PH + 16.0,
            fmt_tick(t)
        );
    }
    // Grid lines with labels: the categories of a categorical axis, else numeric ticks.
    let y_labels: Vec<(f64, String)> = if p.y_categories.is_empty() {
        ticks(ylo, yhi).into_iter().map(|t| (sy(t), fmt_tick(t))).collect()
    } else {
        p.y_categories.iter().enumerate().map(|(i, l)| (sy(i as f64), esc(l))).collect()
    };
    for (y, label) in y_labels {
        let _ = write!(
            s,
            r##"<line x1="{x0}" y1="{y}" x2="{}" y2="{y}" stroke="#e6e6e6"/><text x="{}" y="{}" text-anchor="end" font-size="{SMALL}">{label}</text>"##,
            x0 + pw,
            x0 - 6.0,
            y + 4.0,
        );
    }
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        x0 + pw / 2.0,
        y0 + PH + 40.0,
        esc(&p.x_label)
    );
    if p.y_categories.is_empty() {
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle" transform="rotate(-90 {} {})">{}</text>"#,
            x0 - 52.0,
            y0 + PH / 2.0,
            x0 - 52.0,
            y0 + PH / 2.0,
            esc(&p.y_label)
        );
    }
}

/// The shaded intervals behind the lines.
fn draw_bands(s: &mut String, p: &Panel, f: &Frame) {
    let (sx, sy) = (|x| f.sx(x), |y| f.sy(y));
    for se in &p.series {
        if se.band.len() > 1 {
            let mut d = String::new();
            for (i, b) in se.band.iter().enumerate() {
                let _ =
                    write!(d, "{}{:.2},{:.2}", if i == 0 { "M" } else { " L" }, sx(b.0), sy(b.2));
            }
            for b in se.band.iter().rev() {
                let _ = write!(d, " L{:.2},{:.2}", sx(b.0), sy(b.1));
            }
            let _ = write!(
                s,
                r#"<path d="{d} Z" fill="{}" fill-opacity="0.18" stroke="none"/>"#,
                se.color
            );
        }
    }
}

/// The vertical and horizontal rules with their labels.
fn draw_rules(s: &mut String, p: &Panel, f: &Frame) {
    let Frame { x0, y0, pw, .. } = *f;
    let (sx, sy) = (|x| f.sx(x), |y| f.sy(y));
    // Rule labels never overlap each other, nor cross a rule: a vertical line's label goes at
    // the top beside the line (at the bottom when a horizontal line passes there); a
    // horizontal line's label goes at the first free place among: right end, beside a vertical
    // line, left end, each above or below its line.
    let hband = |y: f64| LabelBox { x: x0, y: y + 2.0, w: pw, h: 4.0 };
    let vband = |x: f64| LabelBox { x: x - 2.0, y: y0 + PH, w: 4.0, h: PH };
    let mut obstacles: Vec<LabelBox> = p.hlines.iter().map(|r| hband(sy(r.at))).collect();
    obstacles.extend(p.vlines.iter().map(|r| vband(sx(r.at))));
    for r in &p.vlines {
        let x = sx(r.at);
        let w = text_width(&r.label, SMALL);
        let right = x + 4.0 + w <= x0 + pw;
        let bx = if right { x + 4.0 } else { x - 4.0 - w };
        let top = LabelBox { x: bx, y: y0 + 15.0, w, h: SMALL };
        let bottom = LabelBox { x: bx, y: y0 + PH - 6.0, w, h: SMALL };
        let b = [top, bottom]
            .into_iter()
            .find(|b| !obstacles.iter().any(|o| o.overlaps(b)))
            .unwrap_or(top);
        obstacles.push(b);
        let (lx, anchor) = if right { (b.x, "start") } else { (b.x + w, "end") };
        let _ = write!(
            s,
            r#"<line x1="{x}" y1="{y0}" x2="{x}" y2="{}" stroke="{}" stroke-dasharray="5 3"/><text class="label" x="{lx}" y="{}" font-size="{SMALL}" text-anchor="{anchor}" fill="{}">{}</text>"#,
            y0 + PH,
            r.color,
            b.y,
            r.color,
            esc(&r.label)
        );
    }
    for (k, r) in p.hlines.iter().enumerate() {
        let y = sy(r.at);
        let w = text_width(&r.label, SMALL);
        let mut xs = vec![x0 + pw - 4.0 - w];
        xs.extend(p.vlines.iter().map(|v| sx(v.at) + 6.0));
        xs.extend(p.vlines.iter().map(|v| sx(v.at) - 6.0 - w));
        xs.push(x0 + 4.0);
        let inside =
            |b: &LabelBox| b.y - b.h >= y0 && b.y <= y0 + PH && b.x >= x0 && b.x + b.w <= x0 + pw;
        // Its own line is not an obstacle.
        let others: Vec<LabelBox> =
            obstacles.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, o)| *o).collect();
        let choice = xs
            .iter()
            .flat_map(|&x| [(x, y - 4.0), (x, y + 4.0 + SMALL)])
            .map(|(x, ly)| LabelBox { x, y: ly, w, h: SMALL })
            .find(|b| inside(b) && !others.iter().any(|o| o.overlaps(b)))
            .unwrap_or(LabelBox { x: x0 + pw - 4.0 - w, y: y - 4.0, w, h: SMALL });
        obstacles.push(choice);
        let _ = write!(
            s,
            r#"<line x1="{x0}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-dasharray="2 3" stroke-width="1.5"/><text class="label" x="{}" y="{}" font-size="{SMALL}" fill="{}">{}</text>"#,
            x0 + pw,
            r.color,
            choice.x,
            choice.y,
            r.color,
            esc(&r.label)
        );
    }
}

/// One series: its line, dots, hover values and end marker.
fn draw_series(s: &mut String, se: &Series, f: &Frame) {
    let (sx, sy) = (|x| f.sx(x), |y| f.sy(y));
    if !se.class.is_empty() {
        let _ = write!(s, r#"<g class="{}">"#, esc(&se.class));
    }
    let pts: Vec<String> = se
        .points
        .iter()
        .filter(|q| q.1.is_finite())
        .map(|q| format!("{:.2},{:.2}", sx(q.0), sy(q.1)))
        .collect();
    if !pts.is_empty() {
        let _ = write!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{}" stroke-dasharray="{}" stroke-linejoin="round"/>"#,
            pts.join(" "),
            se.color,
            se.width,
            se.dash
        );
    }
    if se.dots {
        for q in se.points.iter().filter(|q| q.1.is_finite() && q.0.is_finite()) {
            let _ = write!(
                s,
                r#"<circle cx="{:.2}" cy="{:.2}" r="4" fill="{}"/>"#,
                sx(q.0),
                sy(q.1),
                se.color
            );
        }
    }
    // Hover values: a small dot per point with its `<title>`.
    if se.titles.len() == se.points.len() {
        for (q, t) in
            se.points.iter().zip(&se.titles).filter(|(q, _)| q.0.is_finite() && q.1.is_finite())
        {
            let _ = write!(
                s,
                r#"<circle cx="{:.2}" cy="{:.2}" r="{}" fill="{}" fill-opacity="0.7"><title>{}</title></circle>"#,
                sx(q.0),
                sy(q.1),
                (se.width * 0.9).clamp(1.6, 3.0),
                se.color,
                esc(t)
            );
        }
    }
    if let (Some('x'), Some(last)) =
        (se.end_marker, se.points.iter().rev().find(|q| q.1.is_finite()))
    {
        let (x, y) = (sx(last.0), sy(last.1));
        let _ = write!(
            s,
            r#"<path d="M{},{} L{},{} M{},{} L{},{}" stroke="{}" stroke-width="2.5"/>"#,
            x - 6.0,
            y - 6.0,
            x + 6.0,
            y + 6.0,
            x - 6.0,
            y + 6.0,
            x + 6.0,
            y - 6.0,
            se.color
        );
    }
    if !se.class.is_empty() {
        s.push_str("</g>");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panel_with_only_nan_values_still_renders() {
        let fig = Figure {
            title: "t".into(),
            panels: vec![Panel {
                series: vec![Series {
                    points: vec![(0.0, f64::NAN), (1.0, f64::NAN)],
                    ..Default::default()
                }],
                vlines: vec![Rule { at: 0.5, label: "change".into(), color: "#555".into() }],
                hlines: vec![Rule {
                    at: f64::NAN,
                    label: "threshold".into(),
                    color: "#555".into(),
                }],
                ..Default::default()
            }],
        };
        assert!(fig.render().is_ok());
    }

    #[test]
    fn ticks_are_round() {
        assert_eq!(ticks(0.0, 100.0), vec![0.0, 20.0, 40.0, 60.0, 80.0, 100.0]);
        assert_eq!(ticks(0.0, 150_000.0).len(), 7);
        assert_eq!(fmt_tick(150_000.0), "150k");
    }

    #[test]
    fn renders_png_and_outlined_svg() {
        let fig = Figure {
            title: "t".into(),
            panels: vec![Panel {
                title: "p".into(),
                x_label: "steps".into(),
                y_label: "return".into(),
                series: vec![Series {
                    label: "a".into(),
                    color: color(0),
                    width: 2.0,
                    points: vec![(0.0, 1.0), (1.0, 2.0)],
                    band: vec![(0.0, 0.5, 1.5), (1.0, 1.5, 2.5)],
                    end_marker: Some('x'),
                    ..Default::default()
                }],
                vlines: vec![Rule { at: 0.5, label: "transfer".into(), color: "#555".into() }],
                hlines: vec![Rule { at: 1.8, label: "threshold".into(), color: "#555".into() }],
                y_categories: Vec::new(),
            }],
        };
        let (png, svg) = fig.render().unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert!(!svg.contains("<text"), "text is outlined as paths");
        assert!(svg.contains("<path"));
    }
}
