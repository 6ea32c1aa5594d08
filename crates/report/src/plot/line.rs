//! Line plots: curves, shaded bands, labelled markers and a legend.

use std::fmt::Write as _;

use super::text::Placer;
use super::{
    Axis, Doc, LegendLayout, PlotError, Result, Scale, Swatch, WIDTH, axes, clip, escape,
    fit_title, frame, header, legend, legend_layout, marker_rows, markers, numbered_fates,
    path_data, stroke_attrs,
};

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
    /// Text next to the point (placed where it overlaps nothing; when no place is free the
    /// point gets its number and the text goes to the legend).
    pub label: String,
    /// Data coordinates.
    pub x: f64,
    /// Data coordinates.
    pub y: f64,
    /// Fill colour.
    pub color: String,
}

/// A shaded rectangle in data coordinates (e.g. the ±2 % band of a step response), drawn
/// under the curves and clipped to the plot area.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Legend entry (`None`: not listed).
    pub label: Option<String>,
    /// Left end (data).
    pub x_min: f64,
    /// Right end (data).
    pub x_max: f64,
    /// Lower end (data).
    pub y_min: f64,
    /// Upper end (data).
    pub y_max: f64,
    /// Fill colour.
    pub color: String,
    /// Fill opacity in [0, 1].
    pub opacity: f64,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPos {
    /// Top left of the plot area.
    TopLeft,
    /// Top right of the plot area.
    TopRight,
    /// Bottom left of the plot area.
    BottomLeft,
    /// Bottom right of the plot area.
    BottomRight,
    /// Right of the plot area (the figure grows wider).
    Outside,
    /// Below the x-axis label, in columns (the figure grows taller, not wider: the choice
    /// for narrow screens).
    Below,
}

impl LegendPos {
    /// Whether the legend lies inside the plot area (then markers are numbered and named
    /// in the legend, so that the legend size does not depend on their placement).
    #[must_use]
    pub fn inside(self) -> bool {
        !matches!(self, Self::Outside | Self::Below)
    }
}

/// A line plot.
#[derive(Debug, Clone, PartialEq)]
pub struct LinePlot {
    /// Title above the plot (shrunk, then wrapped onto two lines, to fit the width).
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Curves, drawn in order.
    pub series: Vec<Series>,
    /// Shaded bands, drawn under the curves.
    pub bands: Vec<Band>,
    /// Marked points, drawn over the curves.
    pub markers: Vec<Marker>,
    /// Where the legend goes.
    pub legend: LegendPos,
    /// Equal pixel scales on both (linear) axes: the shorter range is widened about its
    /// centre (e.g. a Nyquist plot, where circles must stay round).
    pub equal_scales: bool,
}

impl LinePlot {
    /// A plot with no curves yet, the legend below, unequal scales.
    #[must_use]
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Self {
        Self {
            title: title.into(),
            x,
            y,
            series: Vec::new(),
            bands: Vec::new(),
            markers: Vec::new(),
            legend: LegendPos::Below,
            equal_scales: false,
        }
    }

    /// The figure as an SVG document.
    ///
    /// # Errors
    /// [`PlotError::Axis`] for an invalid axis range (or `equal_scales` on a log axis),
    /// [`PlotError::Data`] when no series has a point that can be placed.
    pub fn to_svg(&self) -> Result<String> {
        self.x.validate()?;
        self.y.validate()?;
        let linear = |a: &Axis| a.scale != Scale::Log10;
        if self.equal_scales && !(linear(&self.x) && linear(&self.y)) {
            return Err(PlotError::Axis {
                axis: self.x.label.clone(),
                min: self.x.min,
                max: self.x.max,
                allowed: "linear axes for equal scales",
            });
        }
        let series_rows = || {
            self.series
                .iter()
                .filter_map(|s| {
                    s.label.as_ref().map(|l| {
                        (
                            Swatch::Line {
                                color: &s.color,
                                width: s.width,
                                dash: s.dash.as_deref(),
                            },
                            l.clone(),
                        )
                    })
                })
                .chain(self.bands.iter().filter_map(|b| {
                    b.label
                        .as_ref()
                        .map(|l| (Swatch::Fill(&b.color, b.opacity), l.clone()))
                }))
                .collect::<Vec<_>>()
        };
        // The width: an outside legend widens the figure by its own width, which does not
        // depend on the frame.
        let width = if self.legend == LegendPos::Outside {
            let mut rows = series_rows();
            // As wide as if every marker were named in it.
            let all = vec![super::Fate::Numbered(self.markers.len()); self.markers.len()];
            rows.extend(marker_rows(&self.markers, &all));
            let probe = super::Frame {
                x0: 0.0,
                y0: 0.0,
                w: 1e6,
                h: 1.0,
            };
            WIDTH
                + legend_layout(&rows, self.legend, &probe, 1e6).map_or(0.0, |l| l.bbox.width())
                + 8.0
        } else {
            WIDTH
        };
        let title = fit_title(&self.title, width);
        let (mut x, mut y) = (self.x.clone(), self.y.clone());
        let plot_w = if self.legend == LegendPos::Outside {
            WIDTH
        } else {
            width
        };
        let f = frame(plot_w, &title, &y, 30.0);
        if self.equal_scales {
            let (sx, sy) = (f.w / (x.max - x.min), f.h / (y.max - y.min));
            if sx > sy {
                x = x.widened(sx / sy);
            } else {
                y = y.widened(sy / sx);
            }
        }
        let mut doc = Doc::default();
        clip(&mut doc.out, &f);
        axes(&mut doc, &f, &x, &y, true);
        doc.out.push_str("<g clip-path=\"url(#plot-area)\">\n");
        let frame_rect = f.rect();
        for b in &self.bands {
            let (Some(p0), Some(p1)) = (
                f.px(&x, &y, (b.x_min, b.y_min)),
                f.px(&x, &y, (b.x_max, b.y_max)),
            ) else {
                continue;
            };
            let x0 = p0.0.min(p1.0).max(frame_rect.x0);
            let x1 = p0.0.max(p1.0).min(frame_rect.x1);
            let y0 = p0.1.min(p1.1).max(frame_rect.y0);
            let y1 = p0.1.max(p1.1).min(frame_rect.y1);
            if x1 > x0 && y1 > y0 {
                let _ = writeln!(
                    doc.out,
                    "<rect class=\"band\" x=\"{x0:.2}\" y=\"{y0:.2}\" width=\"{:.2}\" \
                     height=\"{:.2}\" fill=\"{}\" fill-opacity=\"{}\"/>",
                    x1 - x0,
                    y1 - y0,
                    escape(&b.color),
                    b.opacity
                );
            }
        }
        let mut drawn = 0;
        let mut curves = Vec::new();
        for (k, s) in self.series.iter().enumerate() {
            let (d, pieces) = path_data(&f, &x, &y, &s.points);
            if d.is_empty() {
                continue;
            }
            drawn += 1;
            curves.extend(pieces);
            let _ = writeln!(
                doc.out,
                "<path class=\"series\" data-series=\"{k}\" data-label=\"{}\" d=\"{d}\" {}/>",
                escape(s.label.as_deref().unwrap_or("")),
                stroke_attrs(&s.color, s.width, s.dash.as_deref())
            );
        }
        doc.out.push_str("</g>\n");
        if drawn == 0 {
            return Err(PlotError::Data {
                what: format!("line plot `{}`: no series has a point to draw", self.title),
            });
        }
        let inside = self.legend.inside();
        let mut rows = series_rows();
        let mut placer = Placer {
            region: frame_rect.inflate(-2.0),
            taken: Vec::new(),
            curves,
        };
        let layout: Option<LegendLayout> = if inside {
            rows.extend(marker_rows(
                &self.markers,
                &numbered_fates(&f, &x, &y, &self.markers),
            ));
            let l = legend_layout(&rows, self.legend, &f, plot_w);
            if let Some(l) = &l {
                placer.taken.push(l.bbox);
            }
            l
        } else {
            None
        };
        let fates = markers(&mut doc, &f, &x, &y, &self.markers, &mut placer, inside);
        let layout = match layout {
            Some(l) => Some(l),
            None => {
                rows.extend(marker_rows(&self.markers, &fates));
                legend_layout(&rows, self.legend, &f, plot_w)
            }
        };
        if let Some(l) = &layout {
            legend(&mut doc, l, &rows);
        }
        let below = layout
            .as_ref()
            .filter(|_| self.legend == LegendPos::Below)
            .map_or(0.0, |l| l.bbox.height() + 8.0);
        let height = f.bottom() + super::BELOW_AXIS + 6.0 + below;
        let mut top = Doc::default();
        header(&mut top, &self.title, &title, width, height);
        top.out.push_str(&doc.out);
        top.out.push_str("</svg>\n");
        Ok(top.out)
    }
}
