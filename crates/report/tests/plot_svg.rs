//! The SVG plot module on small figures: documents are well-formed, curves and contours have
//! path data, axis labels and tick labels are present as text, points that cannot be placed
//! break a line, and bad input is an error rather than a broken file.

use flexarm_report::plot::{
    Axis, Contour, HeatMap, LegendPos, LinePlot, Marker, PlotError, Series,
};

fn assert_well_formed_svg(name: &str, svg: &str) {
    if let Err(e) = flexarm_report::plot::well_formed(svg) {
        panic!("{name}: {e}");
    }
}

fn line_plot(legend: LegendPos) -> LinePlot {
    let w: Vec<f64> = (0..200)
        .map(|i| 10f64.powf(-2.0 + 5.0 * i as f64 / 199.0))
        .collect();
    LinePlot {
        title: "Bode <test> & co".into(),
        x: Axis::log10("frequency ω (rad/s)", 1e-2, 1e3),
        y: Axis::log10("magnitude (1)", 1e-3, 1e3),
        series: vec![
            Series {
                label: Some("1/s".into()),
                points: w.iter().map(|&x| (x, 1.0 / x)).collect(),
                color: "black".into(),
                width: 2.0,
                dash: None,
            },
            Series {
                label: None,
                points: w.iter().map(|&x| (x, x - 1.0)).collect(), // ≤ 0 below 1 rad/s
                color: "#1f77b4".into(),
                width: 1.0,
                dash: Some("4 2".into()),
            },
        ],
        markers: vec![Marker {
            label: "crossing".into(),
            x: 1.0,
            y: 1.0,
            color: "red".into(),
        }],
        legend,
        bands: Vec::new(),
        equal_scales: false,
    }
}

#[test]
fn line_plot_is_well_formed_with_labels_and_paths() {
    for legend in [
        LegendPos::TopLeft,
        LegendPos::Outside,
        LegendPos::BottomRight,
        LegendPos::Below,
    ] {
        let svg = line_plot(legend).to_svg().expect("drawable");
        assert!(svg.starts_with("<svg"));
        assert_well_formed_svg("plot", &svg);
        assert!(svg.contains("frequency ω (rad/s)") && svg.contains("magnitude (1)"));
        assert!(svg.contains("Bode &lt;test&gt; &amp; co"), "title escaped");
        assert!(
            svg.contains(">10⁻²</text>") && svg.contains(">10³</text>"),
            "decade ticks"
        );
        assert!(
            svg.contains("<text") && svg.contains(">1/s</text>"),
            "legend"
        );
        let curves: Vec<&str> = svg
            .lines()
            .filter(|l| l.starts_with("<path class=\"series\"") && l.matches('L').count() > 50)
            .collect();
        assert_eq!(curves.len(), 2);
        assert!(curves[1].contains("stroke-dasharray=\"4 2\""));
        // The second curve starts only where x − 1 > 0: one sub-path.
        assert_eq!(curves[1].matches('M').count(), 1);
    }
    let wide = line_plot(LegendPos::Outside).to_svg().expect("drawable");
    let narrow = line_plot(LegendPos::TopLeft).to_svg().expect("drawable");
    assert!(
        !wide.starts_with(&narrow[..60]),
        "an outside legend widens the figure"
    );
}

#[test]
fn heat_map_draws_cells_colour_bar_contours_and_mask() {
    let xs: Vec<f64> = (0..30).map(f64::from).collect();
    let ys: Vec<f64> = (0..20).map(|j| f64::from(j) * 0.05).collect();
    // A radial bump; cells far out are masked.
    let mut values = Vec::new();
    let mut mask = Vec::new();
    for &y in &ys {
        for &x in &xs {
            let r2 = ((x - 15.0) / 10.0).powi(2) + ((y - 0.5) / 0.35).powi(2);
            values.push((1.0 - r2).max(0.0));
            mask.push(r2 > 1.5);
        }
    }
    let hm = HeatMap {
        title: "bump".into(),
        x: Axis::linear("K (1)", -0.5, 29.5),
        y: Axis::linear("Td (s)", -0.025, 0.975),
        xs,
        ys,
        values,
        color_range: (0.0, 1.0),
        color_label: "value (1)".into(),
        mask: Some(mask),
        mask_color: "#999999".into(),
        mask_label: "masked".into(),
        contours: vec![Contour {
            level: 0.5,
            label: "level 0.5".into(),
            color: "white".into(),
            width: 1.0,
            dash: Some("3 2".into()),
            field: None,
        }],
        markers: vec![Marker {
            label: "centre".into(),
            x: 15.0,
            y: 0.5,
            color: "orange".into(),
        }],
    };
    let svg = hm.to_svg().expect("drawable");
    assert_well_formed_svg("plot", &svg);
    for label in [
        "K (1)",
        "Td (s)",
        "value (1)",
        "level 0.5",
        "masked",
        "centre",
    ] {
        assert!(svg.contains(label), "missing {label}");
    }
    let contour = svg
        .lines()
        .find(|l| l.contains("class=\"contour\""))
        .expect("contour drawn");
    // One closed ring around the bump, chained into a single sub-path.
    assert_eq!(contour.matches('M').count(), 1, "{contour}");
    assert!(contour.matches('L').count() > 20);
    assert!(svg.contains("fill=\"#999999\""), "masked cells");
    assert!(svg.matches("<rect").count() > 64, "cells and colour bar");

    let mut bad = hm.clone();
    bad.values.pop();
    assert!(matches!(bad.to_svg(), Err(PlotError::Data { .. })));
    let mut bad = hm;
    bad.color_range = (1.0, 1.0);
    assert!(matches!(bad.to_svg(), Err(PlotError::Data { .. })));
}

#[test]
fn nothing_to_draw_is_an_error() {
    let mut p = line_plot(LegendPos::TopLeft);
    for s in &mut p.series {
        s.points = vec![(0.0, 1.0), (-1.0, 2.0)]; // not placeable on a log x axis
    }
    assert!(matches!(p.to_svg(), Err(PlotError::Data { .. })));
    let mut p = line_plot(LegendPos::TopLeft);
    p.y = Axis::linear("y", 1.0, 1.0);
    assert!(matches!(p.to_svg(), Err(PlotError::Axis { .. })));
}
