//! Legends: rows of a swatch (line, fill or dot) and a text, laid out in columns.

use std::fmt::Write as _;

use super::text::{ASCENT_EM, DESCENT_EM};
use super::{
    Anchor, BELOW_AXIS, Doc, Frame, LEGEND_FONT, LegendPos, TextBox, escape, stroke_attrs,
    text_width,
};

/// One legend row: a line sample, a filled square or a dot.
pub(crate) enum Swatch<'a> {
    Line {
        color: &'a str,
        width: f64,
        dash: Option<&'a str>,
    },
    Fill(&'a str, f64),
    Dot(&'a str),
}

const LEGEND_ROW_H: f64 = 19.0;
const SWATCH_W: f64 = 38.0;

/// Where a legend goes and how its rows are laid out.
pub(crate) struct LegendLayout {
    pub bbox: TextBox,
    cols: usize,
    col_w: f64,
    font: f64,
}

/// Lays out a legend of these rows at `pos` (`Below`: under the x label, in as many columns
/// as fit `width`).
pub(crate) fn legend_layout(
    rows: &[(Swatch<'_>, String)],
    pos: LegendPos,
    f: &Frame,
    width: f64,
) -> Option<LegendLayout> {
    if rows.is_empty() {
        return None;
    }
    let avail = match pos {
        LegendPos::Below => width - f.x0 - 12.0,
        _ => f.w - 16.0,
    };
    let widest = |font: f64| {
        rows.iter()
            .map(|r| text_width(&r.1, font))
            .fold(0.0, f64::max)
    };
    let mut font = LEGEND_FONT;
    while font > 9.0 && SWATCH_W + widest(font) + 12.0 > avail {
        font -= 1.0;
    }
    let col_w = SWATCH_W + widest(font) + 18.0;
    let cols = if pos == LegendPos::Below {
        ((avail / col_w).floor() as usize).clamp(1, rows.len())
    } else {
        1
    };
    let nrows = rows.len().div_ceil(cols);
    let (w, h) = (cols as f64 * col_w, 8.0 + LEGEND_ROW_H * nrows as f64);
    let (bx, by) = match pos {
        LegendPos::Below => (f.x0, f.bottom() + BELOW_AXIS + 4.0),
        LegendPos::Outside => (f.x0 + f.w + 16.0, f.y0),
        LegendPos::TopLeft => (f.x0 + 8.0, f.y0 + 8.0),
        LegendPos::TopRight => (f.x0 + f.w - w - 8.0, f.y0 + 8.0),
        LegendPos::BottomLeft => (f.x0 + 8.0, f.y0 + f.h - h - 8.0),
        LegendPos::BottomRight => (f.x0 + f.w - w - 8.0, f.y0 + f.h - h - 8.0),
    };
    Some(LegendLayout {
        bbox: TextBox::new(bx, by, w, h),
        cols,
        col_w,
        font,
    })
}

pub(crate) fn legend(doc: &mut Doc, l: &LegendLayout, rows: &[(Swatch<'_>, String)]) {
    let b = l.bbox;
    let _ = writeln!(
        doc.out,
        "<g class=\"legend\"><rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" \
         fill=\"white\" fill-opacity=\"0.9\" stroke=\"#888888\"/>",
        b.x0,
        b.y0,
        b.width(),
        b.height()
    );
    for (k, (swatch, text)) in rows.iter().enumerate() {
        let (col, row) = (k % l.cols, k / l.cols);
        let bx = b.x0 + col as f64 * l.col_w;
        let cy = b.y0 + 4.0 + LEGEND_ROW_H * (row as f64 + 0.5);
        match swatch {
            Swatch::Line { color, width, dash } => {
                // A dark underlay keeps light (e.g. white) lines visible on the light box.
                let _ = writeln!(
                    doc.out,
                    "<path d=\"M{x0:.2} {cy:.2} L{x1:.2} {cy:.2}\" {}/>\n\
                     <path d=\"M{x0:.2} {cy:.2} L{x1:.2} {cy:.2}\" {}/>",
                    stroke_attrs("#555555", width + 1.6, *dash),
                    stroke_attrs(color, *width, *dash),
                    x0 = bx + 6.0,
                    x1 = bx + 32.0,
                );
            }
            Swatch::Fill(color, opacity) => {
                let _ = writeln!(
                    doc.out,
                    "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"26\" height=\"10\" fill=\"{}\" \
                     fill-opacity=\"{opacity}\" stroke=\"#444444\"/>",
                    bx + 6.0,
                    cy - 5.0,
                    escape(color)
                );
            }
            Swatch::Dot(color) => {
                let _ = writeln!(
                    doc.out,
                    "<circle cx=\"{:.2}\" cy=\"{cy:.2}\" r=\"5\" fill=\"{}\" stroke=\"black\"/>",
                    bx + 19.0,
                    escape(color)
                );
            }
        }
        let baseline = cy + 0.5 * (ASCENT_EM - DESCENT_EM) * l.font;
        doc.text(bx + SWATCH_W, baseline, Anchor::Start, l.font, text, "");
    }
    doc.out.push_str("</g>\n");
}
