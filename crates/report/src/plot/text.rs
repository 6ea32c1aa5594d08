//! Text extents and collision-free label placement.
//!
//! The figures are plain SVG `<text>` in the generic `sans-serif` family, so the browser
//! picks the font. The extent estimator below uses the advance widths of DejaVu Sans (the
//! default sans-serif face on Debian and most Linux desktops, and wider than Arial/Helvetica
//! or Liberation Sans, so the estimate errs on the large side there): ASCII from the font's
//! table (units per em 2048), combining marks zero, other characters 0.8 em. A box spans
//! 0.8 em above the baseline (ascenders, accents such as the hat of K̂) and 0.25 em below
//! (descenders).
//!
//! Every `<text>` the plot module writes is placed from these boxes, and the report's tests
//! recompute the same boxes from the written SVG ([`TextBox::of_text`]) to check that no two
//! overlap.

/// Advance widths of ASCII 32..=126 in DejaVu Sans (font units, 2048 per em).
const DEJAVU_SANS_ASCII: [u16; 95] = [
    651, 821, 942, 1716, 1303, 1946, 1597, 563, 799, 799, 1024, 1716, 651, 739, 651,
    690, // ' '../
    1303, 1303, 1303, 1303, 1303, 1303, 1303, 1303, 1303, 1303, // 0-9
    690, 690, 1716, 1716, 1716, 1087, 2048, // :;<=>?@
    1401, 1405, 1430, 1577, 1294, 1178, 1587, 1540, 604, 604, 1343, 1141, 1767, 1532, 1612, 1235,
    1612, 1423, 1300, 1251, 1499, 1401, 2025, 1403, 1251, 1403, // A-Z
    799, 690, 799, 1716, 1024, 1024, // [\]^_`
    1255, 1300, 1126, 1300, 1260, 721, 1300, 1298, 569, 569, 1186, 569, 1995, 1298, 1253, 1300,
    1300, 842, 1067, 803, 1298, 1212, 1675, 1212, 1212, 1075, // a-z
    1303, 690, 1303, 1716, // {|}~
];

/// Part of the font size above the baseline that a text box covers.
pub const ASCENT_EM: f64 = 0.8;
/// Part of the font size below the baseline that a text box covers.
pub const DESCENT_EM: f64 = 0.25;

/// Estimated advance width (px) of `text` at `size` px (see the module docs).
#[must_use]
pub fn text_width(text: &str, size: f64) -> f64 {
    let em: f64 = text
        .chars()
        .map(|c| {
            let u = c as u32;
            if (32..=126).contains(&u) {
                f64::from(DEJAVU_SANS_ASCII[(u - 32) as usize]) / 2048.0
            } else if (0x300..0x370).contains(&u) {
                0.0 // combining marks (the hat of K̂) add no width
            } else if matches!(c, '⁰' | '¹' | '²' | '³' | '⁴'..='⁹' | '⁻') {
                0.45
            } else {
                0.8
            }
        })
        .sum();
    em * size
}

/// Horizontal anchor of a text (SVG `text-anchor`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// `start`: `x` is the left end.
    Start,
    /// `middle`: `x` is the centre.
    Middle,
    /// `end`: `x` is the right end.
    End,
}

impl Anchor {
    /// The SVG attribute value.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Start => "start",
            Self::Middle => "middle",
            Self::End => "end",
        }
    }

    /// Parses an SVG `text-anchor` value (missing or unknown: `start`, as SVG does).
    #[must_use]
    pub fn parse(s: Option<&str>) -> Self {
        match s {
            Some("middle") => Self::Middle,
            Some("end") => Self::End,
            _ => Self::Start,
        }
    }
}

/// An axis-aligned box in SVG pixels (`x0 ≤ x1`, `y0 ≤ y1`, y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextBox {
    /// Left.
    pub x0: f64,
    /// Top.
    pub y0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y1: f64,
}

impl TextBox {
    /// The box of `text` at `size` px with its baseline point `(x, y)` and `anchor`.
    #[must_use]
    pub fn of_text(x: f64, y: f64, anchor: Anchor, text: &str, size: f64) -> Self {
        let w = text_width(text, size);
        let x0 = match anchor {
            Anchor::Start => x,
            Anchor::Middle => x - 0.5 * w,
            Anchor::End => x - w,
        };
        Self {
            x0,
            y0: y - ASCENT_EM * size,
            x1: x0 + w,
            y1: y + DESCENT_EM * size,
        }
    }

    /// This box turned by −90° (SVG `rotate(-90 cx cy)`, counter-clockwise on screen) about
    /// `(cx, cy)`.
    #[must_use]
    pub fn rotated_minus_90(&self, cx: f64, cy: f64) -> Self {
        // (dx, dy) ↦ (dy, −dx)
        Self {
            x0: cx + (self.y0 - cy),
            x1: cx + (self.y1 - cy),
            y0: cy - (self.x1 - cx),
            y1: cy - (self.x0 - cx),
        }
    }

    /// A box from its corner and size.
    #[must_use]
    pub fn new(x0: f64, y0: f64, w: f64, h: f64) -> Self {
        Self {
            x0,
            y0,
            x1: x0 + w,
            y1: y0 + h,
        }
    }

    /// Width.
    #[must_use]
    pub fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    /// Height.
    #[must_use]
    pub fn height(&self) -> f64 {
        self.y1 - self.y0
    }

    /// Whether the interiors of the two boxes intersect.
    #[must_use]
    pub fn overlaps(&self, o: &Self) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// The box grown by `d` on every side.
    #[must_use]
    pub fn inflate(&self, d: f64) -> Self {
        Self {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }

    /// Whether `o` lies inside this box.
    #[must_use]
    pub fn contains(&self, o: &Self) -> bool {
        o.x0 >= self.x0 && o.x1 <= self.x1 && o.y0 >= self.y0 && o.y1 <= self.y1
    }

    /// The part of the segment `a → b` inside the box as parameters `(t0, t1)` in [0, 1]
    /// (Liang–Barsky), `None` when it misses the box.
    #[must_use]
    pub fn clip_segment(&self, a: (f64, f64), b: (f64, f64)) -> Option<(f64, f64)> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let mut t0: f64 = 0.0;
        let mut t1: f64 = 1.0;
        for (p, q) in [
            (-dx, a.0 - self.x0),
            (dx, self.x1 - a.0),
            (-dy, a.1 - self.y0),
            (dy, self.y1 - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        (t0 <= t1).then_some((t0, t1))
    }
}

/// Where labels may go and what they must avoid: the region, the boxes already taken, and
/// the curves (polylines in pixels) they should rather not cover.
#[derive(Debug, Clone)]
pub(crate) struct Placer {
    /// Labels must lie inside this box.
    pub region: TextBox,
    /// Taken boxes (texts, legend boxes, marker dots).
    pub taken: Vec<TextBox>,
    /// Curves in pixels (polylines).
    pub curves: Vec<Vec<(f64, f64)>>,
}

/// Clear space kept between a placed label and anything taken (px).
const GAP: f64 = 2.0;
/// Distances of a label from its point that are tried, nearest first (px).
const DISTANCES: [f64; 6] = [8.0, 18.0, 32.0, 52.0, 80.0, 120.0];

/// A placed label: its text position (start-anchored baseline point) and box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Placed {
    pub x: f64,
    pub y: f64,
    pub bbox: TextBox,
    /// Whether a leader line should join the point and the label (a far label).
    pub leader: bool,
}

impl Placer {
    /// Length (px) of the curves inside `b`.
    fn ink(&self, b: &TextBox) -> f64 {
        let mut len = 0.0;
        for c in &self.curves {
            for w in c.windows(2) {
                let (a, z) = (w[0], w[1]);
                // Cheap reject before clipping.
                if a.0.max(z.0) < b.x0
                    || a.0.min(z.0) > b.x1
                    || a.1.max(z.1) < b.y0
                    || a.1.min(z.1) > b.y1
                {
                    continue;
                }
                if let Some((t0, t1)) = b.clip_segment(a, z) {
                    len += (t1 - t0) * (z.0 - a.0).hypot(z.1 - a.1);
                }
            }
        }
        len
    }

    fn free(&self, b: &TextBox) -> bool {
        self.region.contains(b) && self.taken.iter().all(|t| !t.inflate(GAP).overlaps(b))
    }

    /// Places `text` at `size` px near the point `p` (px): the free candidate (8 directions
    /// at growing distances) that covers the least curve, nearer candidates preferred; the
    /// chosen box is then taken. `None` when no candidate is free.
    pub fn place(&mut self, p: (f64, f64), text: &str, size: f64) -> Option<Placed> {
        let w = text_width(text, size);
        let h = (ASCENT_EM + DESCENT_EM) * size;
        let mut best: Option<(f64, Placed)> = None;
        for (k, &d) in DISTANCES.iter().enumerate() {
            let diag = d * std::f64::consts::FRAC_1_SQRT_2;
            let candidates = [
                (p.0 + d, p.1 - 0.5 * h),         // E
                (p.0 - d - w, p.1 - 0.5 * h),     // W
                (p.0 - 0.5 * w, p.1 - d - h),     // N
                (p.0 - 0.5 * w, p.1 + d),         // S
                (p.0 + diag, p.1 - diag - h),     // NE
                (p.0 - diag - w, p.1 - diag - h), // NW
                (p.0 + diag, p.1 + diag),         // SE
                (p.0 - diag - w, p.1 + diag),     // SW
            ];
            for (j, &(x0, y0)) in candidates.iter().enumerate() {
                let b = TextBox::new(x0, y0, w, h);
                if !self.free(&b) {
                    continue;
                }
                let leader = d > 20.0;
                // A leader line must not cross a taken box either.
                if leader && self.leader_blocked(p, &b) {
                    continue;
                }
                let cost = self.ink(&b) * 4.0 + d + 0.5 * j as f64 + 10.0 * k as f64;
                if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                    best = Some((
                        cost,
                        Placed {
                            x: x0,
                            y: y0 + ASCENT_EM * size,
                            bbox: b,
                            leader,
                        },
                    ));
                }
            }
            // A candidate that covers no curve at this distance beats anything farther.
            if best
                .as_ref()
                .is_some_and(|(c, _)| *c < d + 10.0 * k as f64 + 4.0)
            {
                break;
            }
        }
        let (_, placed) = best?;
        self.taken.push(placed.bbox);
        Some(placed)
    }

    fn leader_blocked(&self, p: (f64, f64), b: &TextBox) -> bool {
        let q = nearest_point(b, p);
        self.taken.iter().any(|t| {
            // The point's own dot is taken too; skip boxes that contain the point.
            let inside = p.0 >= t.x0 && p.0 <= t.x1 && p.1 >= t.y0 && p.1 <= t.y1;
            !inside && t.clip_segment(p, q).is_some()
        })
    }
}

/// The point of `b` nearest `p`.
pub(crate) fn nearest_point(b: &TextBox, p: (f64, f64)) -> (f64, f64) {
    (p.0.clamp(b.x0, b.x1), p.1.clamp(b.y0, b.y1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths_follow_the_font_table() {
        assert!((text_width("0", 2048.0) - 1303.0).abs() < 1e-9);
        assert_eq!(text_width("K̂", 10.0), text_width("K", 10.0));
        assert!(text_width("mmm", 12.0) > text_width("iii", 12.0));
    }

    #[test]
    fn boxes_rotate_and_overlap() {
        let b = TextBox::of_text(100.0, 50.0, Anchor::Middle, "abcd", 10.0);
        let r = b.rotated_minus_90(100.0, 50.0);
        assert!((r.width() - b.height()).abs() < 1e-12);
        assert!((r.height() - b.width()).abs() < 1e-12);
        assert!(b.overlaps(&r));
        assert!(
            !b.overlaps(&TextBox::new(b.x1, b.y0, 5.0, 5.0)),
            "touching is no overlap"
        );
    }

    #[test]
    fn clipping_a_segment() {
        let b = TextBox::new(0.0, 0.0, 10.0, 10.0);
        let (t0, t1) = b.clip_segment((-5.0, 5.0), (15.0, 5.0)).expect("crosses");
        assert!((t0 - 0.25).abs() < 1e-12 && (t1 - 0.75).abs() < 1e-12);
        assert!(b.clip_segment((-5.0, -5.0), (-1.0, 20.0)).is_none());
    }

    #[test]
    fn placed_labels_never_overlap() {
        let mut p = Placer {
            region: TextBox::new(0.0, 0.0, 400.0, 300.0),
            taken: Vec::new(),
            curves: vec![vec![(0.0, 150.0), (400.0, 150.0)]],
        };
        // Ten labels at the same point: the first four around it, the rest only where a
        // leader line would cross no label; none over another.
        let mut boxes = Vec::new();
        for k in 0..10 {
            let placed = p.place((200.0, 150.0), &format!("label number {k}"), 12.0);
            if k < 4 {
                assert!(placed.is_some(), "label {k}");
            }
            if let Some(pl) = placed {
                boxes.push(pl.bbox);
            }
        }
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                assert!(!a.overlaps(b));
            }
        }
        // The first label avoids the horizontal curve through its point.
        assert!(
            boxes[0].y1 <= 150.0 || boxes[0].y0 >= 150.0,
            "{:?}",
            boxes[0]
        );
    }
}
