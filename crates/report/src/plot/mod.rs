//! Small, dependency-free SVG figures: line plots on linear or log axes and heat maps with
//! contour lines, a colour bar and markers. Text is written as SVG `<text>` (generic
//! `sans-serif` family), so nothing here needs fonts at build or run time.
//!
//! ```text
//! Axis (label with unit, range, Linear | Log10) ─┐
//! LinePlot { series (polylines), markers, legend } ─┼─▶ to_svg() ─▶ String (write with std::fs)
//! HeatMap  { xs, ys, values, mask, contours }  ─────┘
//!            values ──contour_segments (marching squares)──▶ segments at a level
//! ```
//!
//! Points outside an axis range are clipped by the plot area; points that cannot be placed
//! (non-finite, or ≤ 0 on a log axis) break a polyline instead of being joined.

mod heatmap;

pub use heatmap::{Contour, HeatMap, contour_lines, contour_segments, viridis};

use std::fmt::Write as _;

/// A figure that cannot be drawn from the data given.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum PlotError {
    /// An axis range is empty, not finite, or not positive on a log axis.
    #[error("axis `{axis}`: range [{min}, {max}] is invalid: {allowed}")]
    Axis {
        /// The axis label.
        axis: String,
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The data do not fit the figure (wrong lengths, nothing to draw).
    #[error("{what}")]
    Data {
        /// What is wrong.
        what: String,
    },
}

/// Result of the plotting functions.
pub type Result<T> = std::result::Result<T, PlotError>;

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear, with 1-2-5 ticks.
    Linear,
    /// Base-10 logarithmic, with decade ticks.
    Log10,
}

/// One axis: its label (with the unit), range and scale.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Label, e.g. `"Td (s)"`.
    pub label: String,
    /// Lower end of the range (> 0 on a log axis).
    pub min: f64,
    /// Upper end of the range (> `min`).
    pub max: f64,
    /// Scale.
    pub scale: Scale,
}

impl Axis {
    /// A linear axis.
    #[must_use]
    pub fn linear(label: impl Into<String>, min: f64, max: f64) -> Self {
        Self {
            label: label.into(),
            min,
            max,
            scale: Scale::Linear,
        }
    }

    /// A base-10 log axis.
    #[must_use]
    pub fn log10(label: impl Into<String>, min: f64, max: f64) -> Self {
        Self {
            label: label.into(),
            min,
            max,
            scale: Scale::Log10,
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |allowed| {
            Err(PlotError::Axis {
                axis: self.label.clone(),
                min: self.min,
                max: self.max,
                allowed,
            })
        };
        if !(self.min.is_finite() && self.max.is_finite() && self.max > self.min) {
            return bad("finite with max > min");
        }
        if self.scale == Scale::Log10 && self.min <= 0.0 {
            return bad("min > 0 on a log axis");
        }
        Ok(())
    }

    /// Position in [0, 1] along the axis (`None` where the value cannot be placed).
    fn unit(&self, v: f64) -> Option<f64> {
        let t = match self.scale {
            Scale::Linear => (v - self.min) / (self.max - self.min),
            Scale::Log10 => {
                if v <= 0.0 {
                    return None;
                }
                (v.log10() - self.min.log10()) / (self.max.log10() - self.min.log10())
            }
        };
        t.is_finite().then_some(t)
    }

    /// Tick positions and their labels (SVG text content, already escaped).
    fn ticks(&self) -> Vec<(f64, String)> {
        match self.scale {
            Scale::Linear => {
                let step = nice_step((self.max - self.min) / 6.0);
                let first = (self.min / step - 1e-9).ceil() as i64;
                let last = (self.max / step + 1e-9).floor() as i64;
                let decimals = (-step.log10().floor()).max(0.0) as usize;
                (first..=last)
                    .map(|k| {
                        let v = k as f64 * step;
                        let v = if v.abs() < 1e-12 * step { 0.0 } else { v };
                        (v, format!("{v:.decimals$}"))
                    })
                    .collect()
            }
            Scale::Log10 => {
                let first = (self.min.log10() - 1e-9).ceil() as i32;
                let last = (self.max.log10() + 1e-9).floor() as i32;
                (first..=last)
                    .map(|k| {
                        (
                            10f64.powi(k),
                            format!("10<tspan dy=\"-6\" font-size=\"9\">{k}</tspan>"),
                        )
                    })
                    .collect()
            }
        }
    }
}

/// The 1-2-5 step nearest above `raw`.
fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let k = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    k * p
}

/// A minimal XML well-formedness check of an SVG document: it starts with `<svg`, tags
/// balance and every element is closed (`<?…?>` and `<!…>` are not elements).
///
/// # Errors
/// What is wrong, e.g. "closing `g` where `text` is open".
pub fn well_formed(svg: &str) -> std::result::Result<(), String> {
    if !svg.trim_start().starts_with("<svg") {
        return Err("not an SVG document (does not start with `<svg`)".into());
    }
    let mut stack: Vec<&str> = Vec::new();
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        let Some(len) = rest[start..].find('>') else {
            return Err("a tag is not closed by `>`".into());
        };
        let end = start + len;
        let tag = &rest[start + 1..end];
        if let Some(n) = tag.strip_prefix('/') {
            let open = stack.pop();
            if open != Some(n.trim()) {
                return Err(format!("closing `{}` where {open:?} is open", n.trim()));
            }
        } else if !tag.ends_with('/') && !tag.starts_with('?') && !tag.starts_with('!') {
            let Some(n) = tag.split_whitespace().next() else {
                return Err("an empty tag".into());
            };
            stack.push(n);
        }
        rest = &rest[end + 1..];
    }
    if stack.is_empty() {
        Ok(())
    } else {
        Err(format!("unclosed elements {stack:?}"))
    }
}

/// Escapes `&`, `<`, `>` and `"` for SVG text and attributes.
#[must_use]
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

/// A polyline in data coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry (`None`: not listed).
    pub label: Option<String>,
    /// Points `(x, y)` in data coordinates, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Stroke colour (any SVG colour, e.g. `"#1f77b4"`).
    pub color: String,
    /// Stroke width (px).
    pub width: f64,
    /// SVG `stroke-dasharray` (e.g. `"6 3"`), `None` for solid.
    pub dash: Option<String>,
}

/// A marked point with a label.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Text next to the point and in the legend.
    pub label: String,
    /// Data coordinates.
    pub x: f64,
    /// Data coordinates.
    pub y: f64,
    /// Fill colour.
    pub color: String,
}

/// Corner of the plot area that holds the legend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPos {
    /// Top left.
    TopLeft,
    /// Top right.
    TopRight,
    /// Bottom left.
    BottomLeft,
    /// Bottom right.
    BottomRight,
    /// Right of the plot area (the figure grows wider).
    Outside,
}

/// A line plot.
#[derive(Debug, Clone, PartialEq)]
pub struct LinePlot {
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Curves, drawn in order.
    pub series: Vec<Series>,
    /// Marked points, drawn over the curves.
    pub markers: Vec<Marker>,
    /// Where the legend goes.
    pub legend: LegendPos,
}

const WIDTH: f64 = 820.0;
const HEIGHT: f64 = 560.0;
const LEFT: f64 = 80.0;
const TOP: f64 = 44.0;
const BOTTOM: f64 = 64.0;
const FONT: &str = "font-family=\"sans-serif\"";

/// The plot area in pixels.
#[derive(Debug, Clone, Copy)]
struct Frame {
    x0: f64,
    y0: f64,
    w: f64,
    h: f64,
}

impl Frame {
    fn new(right: f64) -> Self {
        Self {
            x0: LEFT,
            y0: TOP,
            w: WIDTH - LEFT - right,
            h: HEIGHT - TOP - BOTTOM,
        }
    }

    fn px(&self, x: &Axis, y: &Axis, p: (f64, f64)) -> Option<(f64, f64)> {
        let (u, v) = (x.unit(p.0)?, y.unit(p.1)?);
        // Far outside points are clamped so that clipping still draws the line towards them.
        let u = u.clamp(-10.0, 11.0);
        let v = v.clamp(-10.0, 11.0);
        Some((self.x0 + u * self.w, self.y0 + (1.0 - v) * self.h))
    }
}

fn header(out: &mut String, title: &str, width: f64) {
    let _ = write!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{HEIGHT}\" \
         viewBox=\"0 0 {width} {HEIGHT}\">\n<title>{t}</title>\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{cx}\" y=\"26\" text-anchor=\"middle\" font-size=\"16\" {FONT}>{t}</text>\n",
        t = escape(title),
        cx = width / 2.0,
    );
}

fn clip(out: &mut String, f: &Frame) {
    let _ = writeln!(
        out,
        "<defs><clipPath id=\"plot-area\"><rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" \
         height=\"{:.2}\"/></clipPath></defs>",
        f.x0, f.y0, f.w, f.h
    );
}

/// Frame, grid, ticks and axis labels.
fn axes(out: &mut String, f: &Frame, x: &Axis, y: &Axis, grid: bool) {
    let _ = writeln!(
        out,
        "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"none\" \
         stroke=\"black\"/>",
        f.x0, f.y0, f.w, f.h
    );
    for (v, label) in x.ticks() {
        let Some(u) = x.unit(v) else { continue };
        let px = f.x0 + u * f.w;
        let yb = f.y0 + f.h;
        if grid {
            let _ = writeln!(
                out,
                "<line x1=\"{px:.2}\" y1=\"{:.2}\" x2=\"{px:.2}\" y2=\"{yb:.2}\" stroke=\"#dddddd\"/>",
                f.y0
            );
        }
        let _ = writeln!(
            out,
            "<line x1=\"{px:.2}\" y1=\"{yb:.2}\" x2=\"{px:.2}\" y2=\"{:.2}\" stroke=\"black\"/>\n\
             <text x=\"{px:.2}\" y=\"{:.2}\" text-anchor=\"middle\" font-size=\"12\" {FONT}>{label}</text>",
            yb + 5.0,
            yb + 19.0
        );
    }
    for (v, label) in y.ticks() {
        let Some(u) = y.unit(v) else { continue };
        let py = f.y0 + (1.0 - u) * f.h;
        if grid {
            let _ = writeln!(
                out,
                "<line x1=\"{:.2}\" y1=\"{py:.2}\" x2=\"{:.2}\" y2=\"{py:.2}\" stroke=\"#dddddd\"/>",
                f.x0,
                f.x0 + f.w
            );
        }
        let _ = writeln!(
            out,
            "<line x1=\"{:.2}\" y1=\"{py:.2}\" x2=\"{:.2}\" y2=\"{py:.2}\" stroke=\"black\"/>\n\
             <text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"end\" font-size=\"12\" {FONT}>{label}</text>",
            f.x0 - 5.0,
            f.x0,
            f.x0 - 8.0,
            py + 4.0
        );
    }
    let _ = writeln!(
        out,
        "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"middle\" font-size=\"14\" {FONT}>{}</text>",
        f.x0 + f.w / 2.0,
        f.y0 + f.h + 44.0,
        escape(&x.label)
    );
    let (lx, ly) = (22.0, f.y0 + f.h / 2.0);
    let _ = writeln!(
        out,
        "<text x=\"{lx:.2}\" y=\"{ly:.2}\" text-anchor=\"middle\" font-size=\"14\" {FONT} \
         transform=\"rotate(-90 {lx:.2} {ly:.2})\">{}</text>",
        escape(&y.label)
    );
}

/// SVG path data of a polyline, broken where a point cannot be placed.
fn path_data(f: &Frame, x: &Axis, y: &Axis, points: &[(f64, f64)]) -> String {
    let mut d = String::new();
    let mut pen_down = false;
    for &p in points {
        match f.px(x, y, p) {
            Some((px, py)) => {
                let _ = write!(d, "{}{px:.2} {py:.2} ", if pen_down { "L" } else { "M" });
                pen_down = true;
            }
            None => pen_down = false,
        }
    }
    d.trim_end().to_string()
}

fn stroke_attrs(color: &str, width: f64, dash: Option<&str>) -> String {
    let mut s = format!(
        "fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\" stroke-linejoin=\"round\"",
        escape(color)
    );
    if let Some(d) = dash {
        let _ = write!(s, " stroke-dasharray=\"{}\"", escape(d));
    }
    s
}

fn markers(out: &mut String, f: &Frame, x: &Axis, y: &Axis, list: &[Marker]) {
    for m in list {
        let Some((px, py)) = f.px(x, y, (m.x, m.y)) else {
            continue;
        };
        if !(f.x0..=f.x0 + f.w).contains(&px) || !(f.y0..=f.y0 + f.h).contains(&py) {
            continue;
        }
        // Labels of points in the right part of the plot go to their left.
        let (tx, anchor) = if px > f.x0 + 0.6 * f.w {
            (px - 8.0, "end")
        } else {
            (px + 8.0, "start")
        };
        let _ = writeln!(
            out,
            "<circle cx=\"{px:.2}\" cy=\"{py:.2}\" r=\"5\" fill=\"{}\" stroke=\"black\" \
             stroke-width=\"1.5\"/>\n<text x=\"{tx:.2}\" y=\"{:.2}\" text-anchor=\"{anchor}\" \
             font-size=\"12\" {FONT} stroke=\"white\" stroke-width=\"3\" \
             paint-order=\"stroke\">{}</text>",
            escape(&m.color),
            py - 8.0,
            escape(&m.label)
        );
    }
}

/// One legend row: a line sample, a filled square or a dot.
enum Swatch<'a> {
    Line {
        color: &'a str,
        width: f64,
        dash: Option<&'a str>,
    },
    Fill(&'a str),
    Dot(&'a str),
}

const LEGEND_ROW_H: f64 = 17.0;

/// Width and height of a legend box with these rows (px).
fn legend_size(rows: &[&str]) -> (f64, f64) {
    let longest = rows.iter().map(|t| t.chars().count()).max().unwrap_or(0) as f64;
    (44.0 + 6.6 * longest, 8.0 + LEGEND_ROW_H * rows.len() as f64)
}

fn legend(out: &mut String, f: &Frame, pos: LegendPos, rows: &[(Swatch<'_>, &str)]) {
    if rows.is_empty() {
        return;
    }
    let row_h = LEGEND_ROW_H;
    let texts: Vec<&str> = rows.iter().map(|r| r.1).collect();
    let (w, h) = legend_size(&texts);
    let (bx, by) = match pos {
        LegendPos::Outside => (f.x0 + f.w + 16.0, f.y0),
        LegendPos::TopLeft => (f.x0 + 8.0, f.y0 + 8.0),
        LegendPos::TopRight => (f.x0 + f.w - w - 8.0, f.y0 + 8.0),
        LegendPos::BottomLeft => (f.x0 + 8.0, f.y0 + f.h - h - 8.0),
        LegendPos::BottomRight => (f.x0 + f.w - w - 8.0, f.y0 + f.h - h - 8.0),
    };
    let _ = writeln!(
        out,
        "<g class=\"legend\"><rect x=\"{bx:.2}\" y=\"{by:.2}\" width=\"{w:.2}\" height=\"{h:.2}\" \
         fill=\"white\" fill-opacity=\"0.85\" stroke=\"#888888\"/>"
    );
    for (k, (swatch, text)) in rows.iter().enumerate() {
        let cy = by + 4.0 + row_h * (k as f64 + 0.5);
        match swatch {
            Swatch::Line { color, width, dash } => {
                // A dark underlay keeps light (e.g. white) lines visible on the light box.
                let _ = writeln!(
                    out,
                    "<path d=\"M{x0:.2} {cy:.2} L{x1:.2} {cy:.2}\" {}/>\n\
                     <path d=\"M{x0:.2} {cy:.2} L{x1:.2} {cy:.2}\" {}/>",
                    stroke_attrs("#555555", width + 1.6, *dash),
                    stroke_attrs(color, *width, *dash),
                    x0 = bx + 6.0,
                    x1 = bx + 32.0,
                );
            }
            Swatch::Fill(color) => {
                let _ = writeln!(
                    out,
                    "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"26\" height=\"10\" fill=\"{}\" \
                     stroke=\"#444444\"/>",
                    bx + 6.0,
                    cy - 5.0,
                    escape(color)
                );
            }
            Swatch::Dot(color) => {
                let _ = writeln!(
                    out,
                    "<circle cx=\"{:.2}\" cy=\"{cy:.2}\" r=\"5\" fill=\"{}\" stroke=\"black\"/>",
                    bx + 19.0,
                    escape(color)
                );
            }
        }
        let _ = writeln!(
            out,
            "<text x=\"{:.2}\" y=\"{:.2}\" font-size=\"12\" {FONT}>{}</text>",
            bx + 38.0,
            cy + 4.0,
            escape(text)
        );
    }
    out.push_str("</g>\n");
}

impl LinePlot {
    /// The figure as an SVG document.
    ///
    /// # Errors
    /// [`PlotError::Axis`] for an invalid axis range, [`PlotError::Data`] when no series has
    /// a point that can be placed.
    pub fn to_svg(&self) -> Result<String> {
        self.x.validate()?;
        self.y.validate()?;
        let f = Frame::new(30.0);
        let width = if self.legend == LegendPos::Outside {
            let rows: Vec<&str> = self
                .series
                .iter()
                .filter_map(|s| s.label.as_deref())
                .chain(self.markers.iter().map(|m| m.label.as_str()))
                .collect();
            WIDTH + legend_size(&rows).0 + 8.0
        } else {
            WIDTH
        };
        let mut out = String::new();
        header(&mut out, &self.title, width);
        clip(&mut out, &f);
        axes(&mut out, &f, &self.x, &self.y, true);
        out.push_str("<g clip-path=\"url(#plot-area)\">\n");
        let mut drawn = 0;
        for s in &self.series {
            let d = path_data(&f, &self.x, &self.y, &s.points);
            if d.is_empty() {
                continue;
            }
            drawn += 1;
            let _ = writeln!(
                out,
                "<path d=\"{d}\" {}/>",
                stroke_attrs(&s.color, s.width, s.dash.as_deref())
            );
        }
        out.push_str("</g>\n");
        markers(&mut out, &f, &self.x, &self.y, &self.markers);
        if drawn == 0 {
            return Err(PlotError::Data {
                what: format!("line plot `{}`: no series has a point to draw", self.title),
            });
        }
        let rows: Vec<(Swatch<'_>, &str)> = self
            .series
            .iter()
            .filter_map(|s| {
                s.label.as_deref().map(|l| {
                    (
                        Swatch::Line {
                            color: &s.color,
                            width: s.width,
                            dash: s.dash.as_deref(),
                        },
                        l,
                    )
                })
            })
            .chain(
                self.markers
                    .iter()
                    .map(|m| (Swatch::Dot(&m.color), m.label.as_str())),
            )
            .collect();
        legend(&mut out, &f, self.legend, &rows);
        out.push_str("</svg>\n");
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_1_2_5() {
        assert_eq!(nice_step(0.09), 0.1);
        assert_eq!(nice_step(0.11), 0.2);
        assert_eq!(nice_step(3.0), 5.0);
        assert_eq!(nice_step(7.0), 10.0);
    }

    #[test]
    fn linear_ticks_cover_the_range() {
        let t = Axis::linear("K", 1.0, 60.0).ticks();
        let v: Vec<f64> = t.iter().map(|p| p.0).collect();
        assert_eq!(v, vec![10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
        let t = Axis::linear("Td (s)", 0.0, 0.55).ticks();
        assert_eq!(t[0].1, "0.0");
        assert_eq!(t.last().map(|p| p.1.as_str()), Some("0.5"));
    }

    #[test]
    fn log_ticks_are_decades() {
        let t = Axis::log10("ω (rad/s)", 1e-2, 3e3).ticks();
        assert_eq!(t.len(), 6);
        assert!((t[0].0 - 0.01).abs() < 1e-15);
        assert!(t[0].1.contains(">-2<"));
    }

    #[test]
    fn contour_of_a_plane_is_a_straight_line() {
        // f = x on a 3 × 3 grid: the level 0.5 contour is x = 0.5, two segments.
        let xs = [0.0, 1.0, 2.0];
        let ys = [0.0, 1.0, 2.0];
        let field: Vec<f64> = (0..9).map(|k| xs[k % 3]).collect();
        let segs = contour_segments(&xs, &ys, &field, 0.5).expect("sizes match");
        assert_eq!(segs.len(), 2);
        for s in segs {
            for p in s {
                assert!((p.0 - 0.5).abs() < 1e-12, "{p:?}");
            }
        }
        assert!(contour_segments(&xs, &ys, &field[1..], 0.5).is_err());
    }

    #[test]
    fn contour_segments_chain_into_one_line() {
        // f = x + y on a 5 × 4 grid: the level 3 contour is one straight polyline.
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
        let ys = [0.0, 1.0, 2.0, 3.0];
        let field: Vec<f64> = (0..20).map(|k| xs[k % 5] + ys[k / 5] + 0.1).collect();
        let lines = contour_lines(&xs, &ys, &field, 3.0).expect("sizes match");
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(lines[0].len() >= 4);
        for p in &lines[0] {
            assert!((p.0 + p.1 + 0.1 - 3.0).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn saddle_gives_two_segments() {
        let xs = [0.0, 1.0];
        let ys = [0.0, 1.0];
        let segs = contour_segments(&xs, &ys, &[1.0, 0.0, 0.0, 1.0], 0.5).expect("ok");
        assert_eq!(segs.len(), 2);
    }

    #[test]
    fn escape_and_viridis() {
        assert_eq!(escape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        assert_eq!(viridis(0.0), "#440154");
        assert_eq!(viridis(1.0), "#fde725");
        assert_eq!(viridis(f64::NAN), "#440154");
    }

    #[test]
    fn invalid_axes_are_errors() {
        let p = LinePlot {
            title: "t".into(),
            x: Axis::log10("ω", 0.0, 1.0),
            y: Axis::linear("y", 0.0, 1.0),
            series: vec![],
            markers: vec![],
            legend: LegendPos::TopLeft,
        };
        assert!(matches!(p.to_svg(), Err(PlotError::Axis { .. })));
    }

    #[test]
    fn unplaceable_points_break_the_line() {
        let f = Frame::new(30.0);
        let x = Axis::log10("x", 1.0, 100.0);
        let y = Axis::log10("y", 1.0, 100.0);
        let d = path_data(
            &f,
            &x,
            &y,
            &[(1.0, 1.0), (2.0, 0.0), (3.0, 3.0), (4.0, 4.0)],
        );
        assert_eq!(d.matches('M').count(), 2, "{d}");
        assert_eq!(d.matches('L').count(), 1, "{d}");
    }
}
