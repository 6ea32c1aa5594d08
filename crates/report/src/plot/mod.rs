//! Small, dependency-free SVG figures: line plots on linear, log or degree axes and heat maps
//! with contour lines, a colour bar and markers. Text is written as SVG `<text>` (generic
//! `sans-serif` family), so nothing here needs fonts at build or run time.
//!
//! ```text
//! Axis (label with unit, range, Linear | Log10 | Degrees) ─┐
//! LinePlot { series, bands, markers, legend } ──────────────┼─▶ to_svg() ─▶ String
//! HeatMap  { xs, ys, values, mask, contours, markers } ─────┘
//!            values ──contour_segments (marching squares)──▶ segments at a level
//! text: text_width / TextBox (extent estimate) ─▶ tick thinning, title fitting, label
//!       placement (8 directions × growing distances, least curve covered, leader lines;
//!       a numbered marker with its text in the legend when no place is free)
//! ```
//!
//! Layout rules, so that a figure stays readable: the title shrinks and then wraps onto a
//! second line until it fits the width; tick labels are thinned until they do not touch;
//! the left margin grows with the widest tick label; marker labels never overlap another
//! text, the legend or a marker (see [`text`]); curves are clipped to the plot area in the
//! path data itself (a curve that leaves the axes is broken there, not drawn outside).
//! The plot area is a `<rect class="frame">` carrying its axes as `data-*` attributes and
//! every curve is a `<path class="series">`, so tests can read a figure back.

mod axis;
mod heatmap;
mod legend;
mod line;
pub mod text;

pub use axis::{Axis, Scale};
pub use heatmap::{Contour, HeatMap, contour_lines, contour_segments, viridis};
pub use line::{Band, LegendPos, LinePlot, Marker, Series};
pub use text::{Anchor, TextBox, text_width};

use std::fmt::Write as _;

pub(crate) use legend::{LegendLayout, Swatch, legend, legend_layout};
use text::{DESCENT_EM, Placer};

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

/// `x` rounded to `digits` significant digits without trailing zeros (`20.000003692852992`
/// → `20`, `0.41234` → `0.412` for 3), a typographic minus for negatives, `—` when not finite.
#[must_use]
pub fn fmt_sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let digits = digits.max(1) as i32;
    // Round first, so that 9.9996 → 10 counts its digits after rounding.
    let mag = x.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits - 1 - mag);
    let r = (x * scale).round() / scale;
    let mag = if r == 0.0 {
        mag
    } else {
        r.abs().log10().floor() as i32
    };
    if !(-4..=6).contains(&mag) {
        let s = format!("{:.*e}", (digits - 1) as usize, r);
        return s.replace('-', "−");
    }
    let decimals = (digits - 1 - mag).clamp(0, 12) as usize;
    let s = format!("{r:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    s.replace('-', "−")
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

/// Width of a figure without an outside legend (px).
pub(crate) const WIDTH: f64 = 820.0;
/// Height of the plot area (px).
const PLOT_H: f64 = 452.0;
/// Font sizes (px).
pub(crate) const TITLE_FONT: f64 = 17.0;
pub(crate) const TICK_FONT: f64 = 13.0;
pub(crate) const LABEL_FONT: f64 = 15.0;
pub(crate) const LEGEND_FONT: f64 = 13.0;
pub(crate) const MARKER_FONT: f64 = 13.0;
pub(crate) const FONT: &str = "font-family=\"sans-serif\"";
/// Baseline of the x-axis label below the plot area (px).
const X_LABEL_DY: f64 = 44.0;
/// Space below the plot area taken by the x ticks and label (px).
pub(crate) const BELOW_AXIS: f64 = 54.0;

/// The plot area in pixels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub x0: f64,
    pub y0: f64,
    pub w: f64,
    pub h: f64,
}

impl Frame {
    /// Pixel position of a data point (`None` where it cannot be placed); not clamped.
    pub fn px(&self, x: &Axis, y: &Axis, p: (f64, f64)) -> Option<(f64, f64)> {
        let (u, v) = (x.unit(p.0)?, y.unit(p.1)?);
        // Far outside points are limited so that the clipping stays well conditioned.
        let u = u.clamp(-1e4, 1e4);
        let v = v.clamp(-1e4, 1e4);
        Some((self.x0 + u * self.w, self.y0 + (1.0 - v) * self.h))
    }

    pub fn rect(&self) -> TextBox {
        TextBox::new(self.x0, self.y0, self.w, self.h)
    }

    pub fn bottom(&self) -> f64 {
        self.y0 + self.h
    }
}

/// The SVG text being written and the box of every `<text>` in it.
#[derive(Debug, Default)]
pub(crate) struct Doc {
    pub out: String,
    pub boxes: Vec<TextBox>,
}

impl Doc {
    /// A `<text>` with its baseline at `(x, y)`; `extra` are further attributes.
    pub fn text(&mut self, x: f64, y: f64, anchor: Anchor, size: f64, content: &str, extra: &str) {
        let _ = writeln!(
            self.out,
            "<text x=\"{x:.2}\" y=\"{y:.2}\" text-anchor=\"{}\" font-size=\"{size}\" {FONT}{}{extra}>{}</text>",
            anchor.as_str(),
            if extra.is_empty() { "" } else { " " },
            escape(content)
        );
        self.boxes
            .push(TextBox::of_text(x, y, anchor, content, size));
    }

    /// A middle-anchored `<text>` turned by −90° about its baseline point.
    pub fn text_up(&mut self, x: f64, y: f64, size: f64, content: &str) {
        let _ = writeln!(
            self.out,
            "<text x=\"{x:.2}\" y=\"{y:.2}\" text-anchor=\"middle\" font-size=\"{size}\" {FONT} \
             transform=\"rotate(-90 {x:.2} {y:.2})\">{}</text>",
            escape(content)
        );
        self.boxes
            .push(TextBox::of_text(x, y, Anchor::Middle, content, size).rotated_minus_90(x, y));
    }
}

/// The title as one or two lines and their font size, fitting `width − 16` px.
pub(crate) fn fit_title(title: &str, width: f64) -> (Vec<String>, f64) {
    let avail = width - 16.0;
    let mut size = TITLE_FONT;
    while size >= 13.0 {
        if text_width(title, size) <= avail {
            return (vec![title.to_string()], size);
        }
        size -= 1.0;
    }
    // Two lines, split at the space that makes the longer line shortest.
    let spaces: Vec<usize> = title.match_indices(' ').map(|(i, _)| i).collect();
    let split = spaces.iter().copied().min_by(|&a, &b| {
        let wa = text_width(&title[..a], 1.0).max(text_width(&title[a + 1..], 1.0));
        let wb = text_width(&title[..b], 1.0).max(text_width(&title[b + 1..], 1.0));
        wa.total_cmp(&wb)
    });
    let lines = match split {
        Some(i) => vec![title[..i].to_string(), title[i + 1..].to_string()],
        None => vec![title.to_string()],
    };
    let widest = lines
        .iter()
        .map(|l| text_width(l, 1.0))
        .fold(0.0, f64::max)
        .max(1e-9);
    let size = (avail / widest).min(15.0).floor().max(1.0);
    (lines, size)
}

/// Top of the plot area below a title of these lines.
pub(crate) fn frame_top(lines: &[String], size: f64) -> f64 {
    24.0 + (lines.len().saturating_sub(1)) as f64 * 1.25 * size + DESCENT_EM * size + 16.0
}

/// Left margin that fits the y tick labels and the rotated y label.
pub(crate) fn left_margin(y: &Axis) -> f64 {
    let widest = y
        .ticks()
        .iter()
        .map(|t| text_width(&t.1, TICK_FONT))
        .fold(0.0, f64::max);
    (40.0 + widest).max(72.0)
}

/// The frame of a figure `width` wide with this title, y axis and right margin.
pub(crate) fn frame(width: f64, title: &(Vec<String>, f64), y: &Axis, right: f64) -> Frame {
    let x0 = left_margin(y);
    Frame {
        x0,
        y0: frame_top(&title.0, title.1),
        w: width - x0 - right,
        h: PLOT_H,
    }
}

/// The opening of the SVG document with its title lines.
pub(crate) fn header(doc: &mut Doc, title: &str, lines: &(Vec<String>, f64), w: f64, h: f64) {
    let _ = write!(
        doc.out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h:.0}\" \
         viewBox=\"0 0 {w} {h:.0}\">\n<title>{t}</title>\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
        t = escape(title),
    );
    for (k, l) in lines.0.iter().enumerate() {
        doc.text(
            w / 2.0,
            24.0 + k as f64 * 1.25 * lines.1,
            Anchor::Middle,
            lines.1,
            l,
            "",
        );
    }
}

pub(crate) fn clip(out: &mut String, f: &Frame) {
    let _ = writeln!(
        out,
        "<defs><clipPath id=\"plot-area\"><rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" \
         height=\"{:.2}\"/></clipPath></defs>",
        f.x0, f.y0, f.w, f.h
    );
}

fn scale_name(s: Scale) -> &'static str {
    match s {
        Scale::Linear => "linear",
        Scale::Log10 => "log10",
        Scale::Degrees => "degrees",
    }
}

/// Every `k`-th label so that no two tick labels touch (`boxes` in axis order).
fn thin_step(boxes: &[TextBox]) -> usize {
    let mut k = 1;
    while k < boxes.len() {
        let kept: Vec<&TextBox> = boxes.iter().step_by(k).collect();
        if kept.windows(2).all(|w| !w[0].inflate(2.0).overlaps(w[1])) {
            return k;
        }
        k += 1;
    }
    k.max(1)
}

/// Frame (with the axes as data attributes), grid, ticks and axis labels.
pub(crate) fn axes(doc: &mut Doc, f: &Frame, x: &Axis, y: &Axis, grid: bool) {
    let _ = writeln!(
        doc.out,
        "<rect class=\"frame\" x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" \
         fill=\"none\" stroke=\"black\" data-x-min=\"{}\" data-x-max=\"{}\" data-x-scale=\"{}\" \
         data-y-min=\"{}\" data-y-max=\"{}\" data-y-scale=\"{}\"/>",
        f.x0,
        f.y0,
        f.w,
        f.h,
        x.min,
        x.max,
        scale_name(x.scale),
        y.min,
        y.max,
        scale_name(y.scale)
    );
    let yb = f.bottom();
    let xt: Vec<(f64, String)> = x
        .ticks()
        .into_iter()
        .filter_map(|(v, l)| x.unit(v).map(|u| (f.x0 + u * f.w, l)))
        .collect();
    let xb: Vec<TextBox> = xt
        .iter()
        .map(|(px, l)| TextBox::of_text(*px, yb + 20.0, Anchor::Middle, l, TICK_FONT))
        .collect();
    let step = thin_step(&xb);
    for (k, (px, label)) in xt.iter().enumerate() {
        if grid {
            let _ = writeln!(
                doc.out,
                "<line x1=\"{px:.2}\" y1=\"{:.2}\" x2=\"{px:.2}\" y2=\"{yb:.2}\" stroke=\"#dddddd\"/>",
                f.y0
            );
        }
        let _ = writeln!(
            doc.out,
            "<line x1=\"{px:.2}\" y1=\"{yb:.2}\" x2=\"{px:.2}\" y2=\"{:.2}\" stroke=\"black\"/>",
            yb + 5.0
        );
        if k % step == 0 {
            doc.text(*px, yb + 20.0, Anchor::Middle, TICK_FONT, label, "");
        }
    }
    let yt: Vec<(f64, String)> = y
        .ticks()
        .into_iter()
        .filter_map(|(v, l)| y.unit(v).map(|u| (f.y0 + (1.0 - u) * f.h, l)))
        .collect();
    let ybx: Vec<TextBox> = yt
        .iter()
        .map(|(py, l)| TextBox::of_text(f.x0 - 8.0, py + 4.5, Anchor::End, l, TICK_FONT))
        .collect();
    let step = thin_step(&ybx);
    for (k, (py, label)) in yt.iter().enumerate() {
        if grid {
            let _ = writeln!(
                doc.out,
                "<line x1=\"{:.2}\" y1=\"{py:.2}\" x2=\"{:.2}\" y2=\"{py:.2}\" stroke=\"#dddddd\"/>",
                f.x0,
                f.x0 + f.w
            );
        }
        let _ = writeln!(
            doc.out,
            "<line x1=\"{:.2}\" y1=\"{py:.2}\" x2=\"{:.2}\" y2=\"{py:.2}\" stroke=\"black\"/>",
            f.x0 - 5.0,
            f.x0
        );
        if k % step == 0 {
            doc.text(f.x0 - 8.0, py + 4.5, Anchor::End, TICK_FONT, label, "");
        }
    }
    let xs = LABEL_FONT.min(f.w / text_width(&x.label, 1.0).max(1e-9));
    doc.text(
        f.x0 + f.w / 2.0,
        yb + X_LABEL_DY,
        Anchor::Middle,
        xs,
        &x.label,
        "",
    );
    let ys = LABEL_FONT.min(f.h / text_width(&y.label, 1.0).max(1e-9));
    doc.text_up(20.0, f.y0 + f.h / 2.0, ys, &y.label);
}

/// Path data of a polyline clipped to the plot area (broken where a point cannot be placed
/// or the line leaves the area), and the drawn pieces in pixels.
pub(crate) fn path_data(
    f: &Frame,
    x: &Axis,
    y: &Axis,
    points: &[(f64, f64)],
) -> (String, Vec<Vec<(f64, f64)>>) {
    let rect = f.rect();
    let mut d = String::new();
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    // Whether the pen is at the (unclipped) previous point.
    let mut pen_at_prev = false;
    for &p in points {
        let Some(q) = f.px(x, y, p) else {
            prev = None;
            pen_at_prev = false;
            continue;
        };
        if let Some(a) = prev {
            match rect.clip_segment(a, q) {
                Some((t0, t1)) => {
                    let lerp = |t: f64| (a.0 + t * (q.0 - a.0), a.1 + t * (q.1 - a.1));
                    let (s, e) = (lerp(t0), lerp(t1));
                    if !(pen_at_prev && t0 == 0.0) {
                        let _ = write!(d, "M{:.2} {:.2} ", s.0, s.1);
                        pieces.push(vec![s]);
                    }
                    let _ = write!(d, "L{:.2} {:.2} ", e.0, e.1);
                    if let Some(last) = pieces.last_mut() {
                        last.push(e);
                    }
                    pen_at_prev = t1 == 1.0;
                }
                None => pen_at_prev = false,
            }
        } else if points.len() == 1 && rect.contains(&TextBox::new(q.0, q.1, 0.0, 0.0)) {
            let _ = write!(d, "M{:.2} {:.2} ", q.0, q.1);
        }
        prev = Some(q);
    }
    (d.trim_end().to_string(), pieces)
}

pub(crate) fn stroke_attrs(color: &str, width: f64, dash: Option<&str>) -> String {
    let mut s = format!(
        "fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\" stroke-linejoin=\"round\"",
        escape(color)
    );
    if let Some(d) = dash {
        let _ = write!(s, " stroke-dasharray=\"{}\"", escape(d));
    }
    s
}

/// What became of a marker's label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Fate {
    /// Its full label is in the plot.
    Labelled,
    /// It carries this number in the plot; the legend names it.
    Numbered(usize),
    /// Its point is outside the axes; the legend names it.
    Outside,
}

/// Pixel positions of the markers inside the plot area (`None`: outside the axes).
fn marker_points(f: &Frame, x: &Axis, y: &Axis, list: &[Marker]) -> Vec<Option<(f64, f64)>> {
    let inside =
        |p: (f64, f64)| (f.x0..=f.x0 + f.w).contains(&p.0) && (f.y0..=f.y0 + f.h).contains(&p.1);
    list.iter()
        .map(|m| f.px(x, y, (m.x, m.y)).filter(|&p| inside(p)))
        .collect()
}

/// The fates when every marker in the axes is numbered (in order).
pub(crate) fn numbered_fates(f: &Frame, x: &Axis, y: &Axis, list: &[Marker]) -> Vec<Fate> {
    let mut n = 0;
    marker_points(f, x, y, list)
        .iter()
        .map(|p| match p {
            Some(_) => {
                n += 1;
                Fate::Numbered(n)
            }
            None => Fate::Outside,
        })
        .collect()
}

/// The legend rows of the markers the plot does not label in full.
pub(crate) fn marker_rows<'a>(list: &'a [Marker], fates: &[Fate]) -> Vec<(Swatch<'a>, String)> {
    list.iter()
        .zip(fates)
        .filter_map(|(m, fate)| {
            let text = match fate {
                Fate::Labelled => return None,
                Fate::Numbered(n) => format!("{n}: {}", m.label),
                Fate::Outside => format!("{} (outside the axes)", m.label),
            };
            Some((Swatch::Dot(m.color.as_str()), text))
        })
        .collect()
}

/// Draws the markers that lie in the plot area and their labels: the full label where a
/// free place is found (with a leader line when it is far), else a number (the legend then
/// names it). With `numbers_only`, every marker gets its number, in order.
pub(crate) fn markers(
    doc: &mut Doc,
    f: &Frame,
    x: &Axis,
    y: &Axis,
    list: &[Marker],
    placer: &mut Placer,
    numbers_only: bool,
) -> Vec<Fate> {
    let pts = marker_points(f, x, y, list);
    // Every dot is taken before any label is placed.
    for p in pts.iter().flatten() {
        placer
            .taken
            .push(TextBox::new(p.0 - 6.0, p.1 - 6.0, 12.0, 12.0));
    }
    let mut fates = vec![Fate::Outside; list.len()];
    let mut count = 0;
    let mut labels = String::new();
    for (k, (m, p)) in list.iter().zip(&pts).enumerate() {
        let Some(p) = *p else { continue };
        let _ = writeln!(
            doc.out,
            "<circle class=\"marker\" cx=\"{:.2}\" cy=\"{:.2}\" r=\"5\" fill=\"{}\" \
             stroke=\"black\" stroke-width=\"1.5\"/>",
            p.0,
            p.1,
            escape(&m.color),
        );
        let full = if numbers_only {
            None
        } else {
            placer.place(p, &m.label, MARKER_FONT)
        };
        let (placed, text) = match full {
            Some(pl) => {
                fates[k] = Fate::Labelled;
                (Some(pl), m.label.clone())
            }
            None => {
                count += 1;
                fates[k] = Fate::Numbered(count);
                let n = count.to_string();
                (placer.place(p, &n, MARKER_FONT), n)
            }
        };
        let Some(pl) = placed else { continue };
        if pl.leader {
            let q = text::nearest_point(&pl.bbox, p);
            let _ = writeln!(
                labels,
                "<line class=\"leader\" x1=\"{:.2}\" y1=\"{:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" \
                 stroke=\"#555555\" stroke-width=\"0.8\"/>",
                p.0, p.1, q.0, q.1
            );
        }
        let weight = if fates[k] == Fate::Labelled {
            ""
        } else {
            " font-weight=\"bold\""
        };
        let mut sub = Doc::default();
        sub.text(
            pl.x,
            pl.y,
            Anchor::Start,
            MARKER_FONT,
            &text,
            &format!(
                "fill=\"{}\" stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\"{weight}",
                escape(&darker(&m.color))
            ),
        );
        labels.push_str(&sub.out);
        doc.boxes.extend(sub.boxes);
    }
    doc.out.push_str(&labels);
    fates
}

/// Label text colour for a marker colour: black for light colours.
fn darker(color: &str) -> String {
    let hex = color.trim_start_matches('#');
    if hex.len() == 6
        && let Ok(v) = u32::from_str_radix(hex, 16)
    {
        let (r, g, b) = ((v >> 16) & 255, (v >> 8) & 255, v & 255);
        let luma = 0.299 * f64::from(r) + 0.587 * f64::from(g) + 0.114 * f64::from(b);
        if luma < 150.0 {
            return color.to_string();
        }
    }
    "#000000".into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(fmt_sig(20.000003692852992, 4), "20");
        assert_eq!(fmt_sig(0.41234, 3), "0.412");
        assert_eq!(fmt_sig(2.7519, 4), "2.752");
        assert_eq!(fmt_sig(9.99996, 4), "10");
        assert_eq!(fmt_sig(-0.2, 4), "−0.2");
        assert_eq!(fmt_sig(123456.0, 3), "123000");
        assert_eq!(fmt_sig(1.5e-7, 3), "1.50e−7");
        assert_eq!(fmt_sig(f64::NAN, 3), "—");
    }

    #[test]
    fn escape_and_viridis() {
        assert_eq!(escape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        assert_eq!(viridis(0.0), "#440154");
        assert_eq!(viridis(1.0), "#fde725");
        assert_eq!(viridis(f64::NAN), "#440154");
    }

    #[test]
    fn long_titles_fit() {
        let t = "Robust stability with unmodelled modes (K = 25, Td = 0.25 s vs K̂ = 20, \
                 T̂d = 0.2 s) and a good many more words to make it far too long for one line";
        let (lines, size) = fit_title(t, WIDTH);
        assert!(lines.len() == 2, "{lines:?}");
        assert!(size >= 12.0, "{size}");
        for l in &lines {
            assert!(text_width(l, size) <= WIDTH - 16.0);
        }
        let (lines, size) = fit_title("short", WIDTH);
        assert_eq!((lines.len(), size), (1, TITLE_FONT));
    }

    #[test]
    fn paths_are_clipped_to_the_frame() {
        let f = Frame {
            x0: 10.0,
            y0: 10.0,
            w: 100.0,
            h: 100.0,
        };
        let x = Axis::linear("x", 0.0, 1.0);
        let y = Axis::linear("y", 0.0, 1.0);
        // In, far out above, back in: two pieces, every point inside.
        let (d, pieces) = path_data(&f, &x, &y, &[(0.1, 0.5), (0.5, 5.0), (0.9, 0.5)]);
        assert_eq!(pieces.len(), 2, "{d}");
        for p in pieces.iter().flatten() {
            assert!(
                f.rect()
                    .inflate(1e-9)
                    .contains(&TextBox::new(p.0, p.1, 0.0, 0.0))
            );
        }
        assert_eq!(d.matches('M').count(), 2);
    }

    #[test]
    fn unplaceable_points_break_the_line() {
        let f = Frame {
            x0: 80.0,
            y0: 44.0,
            w: 710.0,
            h: 452.0,
        };
        let x = Axis::log10("x", 1.0, 100.0);
        let y = Axis::log10("y", 1.0, 100.0);
        let (d, _) = path_data(
            &f,
            &x,
            &y,
            &[(1.0, 1.0), (2.0, 0.0), (3.0, 3.0), (4.0, 4.0)],
        );
        assert_eq!(d.matches('M').count(), 1, "{d}");
        assert_eq!(d.matches('L').count(), 1, "{d}");
    }

    #[test]
    fn thin_ticks_until_apart() {
        let b: Vec<TextBox> = (0..10)
            .map(|k| TextBox::new(k as f64 * 10.0, 0.0, 25.0, 10.0))
            .collect();
        assert_eq!(thin_step(&b), 3);
    }
}
