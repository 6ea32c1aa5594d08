//! Heat maps with contour lines (marching squares), a colour bar and markers.

use std::fmt::Write as _;

use super::text::Placer;
use super::{
    Anchor, Axis, Doc, Frame, LegendPos, Marker, PlotError, Result, Swatch, TICK_FONT, WIDTH, axes,
    clip, escape, fit_title, frame, header, legend, legend_layout, marker_rows, markers, path_data,
    stroke_attrs,
};

/// A contour line of a heat map.
#[derive(Debug, Clone, PartialEq)]
pub struct Contour {
    /// Level of the field (in the units of the field given with it).
    pub level: f64,
    /// Legend entry and label.
    pub label: String,
    /// Stroke colour.
    pub color: String,
    /// Stroke width (px).
    pub width: f64,
    /// SVG `stroke-dasharray`, `None` for solid.
    pub dash: Option<String>,
    /// The field to contour (row-major like [`HeatMap::values`]); `None`: the heat map's values.
    pub field: Option<Vec<f64>>,
}

/// A heat map of values on a rectilinear grid, with a colour bar.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis (linear).
    pub x: Axis,
    /// Vertical axis (linear).
    pub y: Axis,
    /// Grid abscissae, increasing (cell centres).
    pub xs: Vec<f64>,
    /// Grid ordinates, increasing (cell centres).
    pub ys: Vec<f64>,
    /// Values, row-major over `ys`: `values[j * xs.len() + i]` at `(xs[i], ys[j])`.
    pub values: Vec<f64>,
    /// Colour-scale range `(low, high)`; values are clamped into it.
    pub color_range: (f64, f64),
    /// Label of the colour bar.
    pub color_label: String,
    /// Cells drawn in `mask_color` instead of the colour scale (same layout as `values`).
    pub mask: Option<Vec<bool>>,
    /// Colour of masked cells.
    pub mask_color: String,
    /// Legend entry of masked cells.
    pub mask_label: String,
    /// Contour lines.
    pub contours: Vec<Contour>,
    /// Marked points.
    pub markers: Vec<Marker>,
}

/// Viridis-like colour of `t` in [0, 1] (clamped), as `#rrggbb`.
#[must_use]
pub fn viridis(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 6] = [
        (68.0, 1.0, 84.0),
        (65.0, 68.0, 135.0),
        (42.0, 120.0, 142.0),
        (34.0, 168.0, 132.0),
        (122.0, 209.0, 81.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let r = x - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * r).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

/// Number of colour levels of a heat map (runs of equal level are merged into one `<rect>`).
const COLOR_LEVELS: usize = 64;

/// Marching squares: the segments where the bilinear interpolation of `field` on the grid
/// `xs × ys` (row-major over `ys`) crosses `level`, in data coordinates. Non-finite corners
/// skip their cell; saddles are resolved by the cell's mean.
///
/// # Errors
/// [`PlotError::Data`] when `field.len() != xs.len() * ys.len()`.
pub fn contour_segments(
    xs: &[f64],
    ys: &[f64],
    field: &[f64],
    level: f64,
) -> Result<Vec<[(f64, f64); 2]>> {
    let nx = xs.len();
    if field.len() != nx * ys.len() {
        return Err(PlotError::Data {
            what: format!(
                "contour: field has {} values for a {} × {} grid",
                field.len(),
                nx,
                ys.len()
            ),
        });
    }
    let mut segments = Vec::new();
    for j in 0..ys.len().saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            // Corners counter-clockwise from (i, j).
            let c = [
                (xs[i], ys[j], field[j * nx + i]),
                (xs[i + 1], ys[j], field[j * nx + i + 1]),
                (xs[i + 1], ys[j + 1], field[(j + 1) * nx + i + 1]),
                (xs[i], ys[j + 1], field[(j + 1) * nx + i]),
            ];
            if c.iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            let above: Vec<bool> = c.iter().map(|p| p.2 >= level).collect();
            // Crossing points on the edges (edge k joins corner k and k + 1).
            let mut cross: Vec<(usize, (f64, f64))> = Vec::with_capacity(4);
            for k in 0..4 {
                let (a, b) = (c[k], c[(k + 1) % 4]);
                // Interpolate from the lower corner, so that the two cells sharing an edge
                // compute bit-identical points (the lines can then be chained).
                let (a, b) = if (a.0, a.1) <= (b.0, b.1) {
                    (a, b)
                } else {
                    (b, a)
                };
                if above[k] != above[(k + 1) % 4] {
                    let t = (level - a.2) / (b.2 - a.2);
                    cross.push((k, (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))));
                }
            }
            match cross.len() {
                2 => segments.push([cross[0].1, cross[1].1]),
                4 => {
                    let mean = c.iter().map(|p| p.2).sum::<f64>() / 4.0;
                    // Corner 0's region joins edges 3 and 0 unless the centre is on its side.
                    let centre_like_corner0 = (mean >= level) == above[0];
                    if centre_like_corner0 {
                        segments.push([cross[0].1, cross[1].1]);
                        segments.push([cross[2].1, cross[3].1]);
                    } else {
                        segments.push([cross[3].1, cross[0].1]);
                        segments.push([cross[1].1, cross[2].1]);
                    }
                }
                _ => {}
            }
        }
    }
    Ok(segments)
}

/// [`contour_segments`] chained into polylines (segments sharing an end point are joined),
/// so that dashes run along a line instead of restarting in every cell.
///
/// # Errors
/// See [`contour_segments`].
pub fn contour_lines(
    xs: &[f64],
    ys: &[f64],
    field: &[f64],
    level: f64,
) -> Result<Vec<Vec<(f64, f64)>>> {
    use std::collections::HashMap;
    let segs = contour_segments(xs, ys, field, level)?;
    let key = |p: (f64, f64)| (p.0.to_bits(), p.1.to_bits());
    let mut at: HashMap<(u64, u64), Vec<usize>> = HashMap::new();
    for (k, s) in segs.iter().enumerate() {
        at.entry(key(s[0])).or_default().push(k);
        at.entry(key(s[1])).or_default().push(k);
    }
    let mut used = vec![false; segs.len()];
    let mut lines = Vec::new();
    for start in 0..segs.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let mut line = std::collections::VecDeque::from(vec![segs[start][0], segs[start][1]]);
        // Grow at the back, then at the front.
        for front in [false, true] {
            loop {
                let end = if front { line[0] } else { line[line.len() - 1] };
                let next = at
                    .get(&key(end))
                    .and_then(|ks| ks.iter().copied().find(|&k| !used[k]));
                let Some(k) = next else { break };
                used[k] = true;
                let s = segs[k];
                let other = if key(s[0]) == key(end) { s[1] } else { s[0] };
                if front {
                    line.push_front(other);
                } else {
                    line.push_back(other);
                }
            }
        }
        lines.push(line.into_iter().collect());
    }
    Ok(lines)
}

/// Cell edges around increasing centres (midpoints, half a step beyond the ends).
fn edges(c: &[f64]) -> Vec<f64> {
    match c.len() {
        0 => Vec::new(),
        1 => vec![c[0] - 0.5, c[0] + 0.5],
        n => {
            let mut e = Vec::with_capacity(n + 1);
            e.push(c[0] - 0.5 * (c[1] - c[0]));
            e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
            e
        }
    }
}

impl HeatMap {
    fn check(&self) -> Result<()> {
        self.x.validate()?;
        self.y.validate()?;
        let n = self.xs.len() * self.ys.len();
        if n == 0 || self.values.len() != n {
            return Err(PlotError::Data {
                what: format!(
                    "heat map `{}`: {} values for a {} × {} grid (need a non-empty grid)",
                    self.title,
                    self.values.len(),
                    self.xs.len(),
                    self.ys.len()
                ),
            });
        }
        if self.mask.as_ref().is_some_and(|m| m.len() != n) {
            return Err(PlotError::Data {
                what: format!(
                    "heat map `{}`: mask length differs from the grid",
                    self.title
                ),
            });
        }
        let (lo, hi) = self.color_range;
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(PlotError::Data {
                what: format!(
                    "heat map `{}`: colour range [{lo}, {hi}] is empty",
                    self.title
                ),
            });
        }
        let increasing = |v: &[f64]| v.windows(2).all(|w| w[1] > w[0]);
        if !(increasing(&self.xs) && increasing(&self.ys)) {
            return Err(PlotError::Data {
                what: format!("heat map `{}`: grid must be increasing", self.title),
            });
        }
        Ok(())
    }

    fn level_of(&self, v: f64) -> usize {
        let (lo, hi) = self.color_range;
        let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
        ((t * COLOR_LEVELS as f64) as usize).min(COLOR_LEVELS - 1)
    }

    /// The figure as an SVG document.
    ///
    /// # Errors
    /// [`PlotError::Axis`] for an invalid axis; [`PlotError::Data`] when the grid, values,
    /// mask or a contour field do not match.
    pub fn to_svg(&self) -> Result<String> {
        self.check()?;
        let title = fit_title(&self.title, WIDTH);
        let f = frame(WIDTH, &title, &self.y, 120.0);
        let (x, y) = (&self.x, &self.y);
        let mut doc = Doc::default();
        clip(&mut doc.out, &f);
        doc.out
            .push_str("<g clip-path=\"url(#plot-area)\" shape-rendering=\"crispEdges\">\n");
        let (ex, ey) = (edges(&self.xs), edges(&self.ys));
        let nx = self.xs.len();
        // `None` is a masked cell.
        let class = |k: usize| -> Option<usize> {
            if self.mask.as_ref().is_some_and(|m| m[k]) {
                None
            } else {
                Some(self.level_of(self.values[k]))
            }
        };
        let area = f.rect();
        for j in 0..self.ys.len() {
            let mut i = 0;
            while i < nx {
                let c = class(j * nx + i);
                let mut end = i + 1;
                while end < nx && class(j * nx + end) == c {
                    end += 1;
                }
                let (Some(p0), Some(p1)) =
                    (f.px(x, y, (ex[i], ey[j])), f.px(x, y, (ex[end], ey[j + 1])))
                else {
                    i = end;
                    continue;
                };
                let fill = match c {
                    Some(l) => viridis((l as f64 + 0.5) / COLOR_LEVELS as f64),
                    None => self.mask_color.clone(),
                };
                // Half a pixel of overlap hides the seams between cells; cells are cut to
                // the plot area.
                let x0 = p0.0.min(p1.0).max(area.x0);
                let y0 = p0.1.min(p1.1).max(area.y0);
                let x1 = (p0.0.max(p1.0) + 0.5).min(area.x1);
                let y1 = (p0.1.max(p1.1) + 0.5).min(area.y1);
                if x1 > x0 && y1 > y0 {
                    let _ = writeln!(
                        doc.out,
                        "<rect x=\"{x0:.2}\" y=\"{y0:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{}\"/>",
                        x1 - x0,
                        y1 - y0,
                        escape(&fill)
                    );
                }
                i = end;
            }
        }
        doc.out
            .push_str("</g>\n<g clip-path=\"url(#plot-area)\">\n");
        let mut curves = Vec::new();
        for c in &self.contours {
            let field = c.field.as_deref().unwrap_or(&self.values);
            let mut d = String::new();
            for line in contour_lines(&self.xs, &self.ys, field, c.level)? {
                let (p, pieces) = path_data(&f, x, y, &line);
                if !p.is_empty() {
                    let _ = write!(d, "{p} ");
                }
                curves.extend(pieces);
            }
            if !d.trim().is_empty() {
                let _ = writeln!(
                    doc.out,
                    "<path class=\"contour\" data-level=\"{}\" d=\"{}\" {} stroke-linecap=\"round\"/>",
                    c.level,
                    d.trim_end(),
                    stroke_attrs(&c.color, c.width, c.dash.as_deref())
                );
            }
        }
        doc.out.push_str("</g>\n");
        axes(&mut doc, &f, x, y, false);
        self.color_bar(&mut doc, &f);
        let mut placer = Placer {
            region: area.inflate(-2.0),
            taken: Vec::new(),
            curves,
        };
        let fates = markers(&mut doc, &f, x, y, &self.markers, &mut placer, false);
        let mut rows: Vec<(Swatch<'_>, String)> = self
            .contours
            .iter()
            .map(|c| {
                (
                    Swatch::Line {
                        color: &c.color,
                        width: c.width,
                        dash: c.dash.as_deref(),
                    },
                    c.label.clone(),
                )
            })
            .collect();
        if self.mask.as_ref().is_some_and(|m| m.iter().any(|&b| b)) {
            rows.push((Swatch::Fill(&self.mask_color, 1.0), self.mask_label.clone()));
        }
        rows.extend(marker_rows(&self.markers, &fates));
        let layout = legend_layout(&rows, LegendPos::Below, &f, WIDTH);
        if let Some(l) = &layout {
            legend(&mut doc, l, &rows);
        }
        let below = layout.as_ref().map_or(0.0, |l| l.bbox.height() + 8.0);
        let height = f.bottom() + super::BELOW_AXIS + 6.0 + below;
        let mut top = Doc::default();
        header(&mut top, &self.title, &title, WIDTH, height);
        top.out.push_str(&doc.out);
        top.out.push_str("</svg>\n");
        Ok(top.out)
    }

    fn color_bar(&self, doc: &mut Doc, f: &Frame) {
        let (bx, bw) = (f.x0 + f.w + 24.0, 18.0);
        let (lo, hi) = self.color_range;
        let seg_h = f.h / COLOR_LEVELS as f64;
        for l in 0..COLOR_LEVELS {
            let top = f.y0 + f.h - (l as f64 + 1.0) * seg_h;
            let _ = writeln!(
                doc.out,
                "<rect x=\"{bx:.2}\" y=\"{top:.2}\" width=\"{bw}\" height=\"{:.2}\" fill=\"{}\"/>",
                seg_h + if l + 1 < COLOR_LEVELS { 0.5 } else { 0.0 },
                viridis((l as f64 + 0.5) / COLOR_LEVELS as f64)
            );
        }
        let _ = writeln!(
            doc.out,
            "<rect x=\"{bx:.2}\" y=\"{:.2}\" width=\"{bw}\" height=\"{:.2}\" fill=\"none\" \
             stroke=\"black\"/>",
            f.y0, f.h
        );
        let bar = Axis::linear(self.color_label.clone(), lo, hi);
        for (v, label) in bar.ticks() {
            let Some(u) = bar.unit(v) else { continue };
            let py = f.y0 + (1.0 - u) * f.h;
            let _ = writeln!(
                doc.out,
                "<line x1=\"{:.2}\" y1=\"{py:.2}\" x2=\"{:.2}\" y2=\"{py:.2}\" stroke=\"black\"/>",
                bx + bw,
                bx + bw + 4.0,
            );
            doc.text(
                bx + bw + 6.0,
                py + 4.5,
                Anchor::Start,
                TICK_FONT,
                &label,
                "",
            );
        }
        let size = super::LABEL_FONT.min(f.h / super::text_width(&self.color_label, 1.0).max(1e-9));
        doc.text_up(bx + bw + 56.0, f.y0 + f.h / 2.0, size, &self.color_label);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
