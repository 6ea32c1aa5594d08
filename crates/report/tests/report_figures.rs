//! Every figure the report writes, read back as XML: for `scenes/paper.toml` and the
//! multi-segment `scenes/four_segments.toml` (both on the linear backend) every SVG parses,
//! no two text boxes overlap and each lies inside the figure, every curve lies inside its
//! axes, no number carries more than 4 significant digits, and the identification phase
//! plot shows the whole excited band (the drive pair and the modes) without leaving its axis.
//!
//! Text boxes come from the same estimator the placement uses
//! ([`flexarm_report::plot::TextBox::of_text`], DejaVu Sans advance widths, 0.8 em above
//! and 0.25 em below the baseline), applied to the `x`, `y`, `text-anchor`, `font-size` and
//! `transform` attributes written in the file.

use std::path::Path;

use flexarm_plant::Backend;
use flexarm_report::figures;
use flexarm_report::html::index_html;
use flexarm_report::plot::{Anchor, TextBox};
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{self, RunOptions, SceneRun};

fn run(scene: &str) -> (LoadedScene, SceneRun) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(scene);
    let loaded = LoadedScene::load(&path).expect("shipped scene loads");
    let report = pipeline::run_scene(
        &loaded.plan,
        &RunOptions {
            backend: Some(Backend::Linear),
            threads: 2,
            ..RunOptions::default()
        },
    )
    .expect("scene runs");
    (loaded, report)
}

fn num(n: roxmltree::Node<'_, '_>, attr: &str) -> f64 {
    n.attribute(attr)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("<{}> without numeric {attr}", n.tag_name().name()))
}

/// The box of a `<text>` element as written.
fn text_box(n: roxmltree::Node<'_, '_>) -> (String, TextBox) {
    let content: String = n
        .descendants()
        .filter(|d| d.is_text())
        .filter_map(|d| d.text())
        .collect();
    let b = TextBox::of_text(
        num(n, "x"),
        num(n, "y"),
        Anchor::parse(n.attribute("text-anchor")),
        &content,
        num(n, "font-size"),
    );
    let b = match n.attribute("transform") {
        None => b,
        Some(t) => {
            let args: Vec<f64> = t
                .strip_prefix("rotate(")
                .and_then(|r| r.strip_suffix(')'))
                .unwrap_or_else(|| panic!("unexpected transform {t}"))
                .split_whitespace()
                .map(|v| v.parse().expect("number"))
                .collect();
            assert_eq!(args[0], -90.0, "only −90° rotations are written");
            b.rotated_minus_90(args[1], args[2])
        }
    };
    (content, b)
}

/// Points of an `M x y L x y …` path and the number of sub-paths.
fn path_points(d: &str) -> (Vec<(f64, f64)>, usize) {
    let mut pts = Vec::new();
    let mut moves = 0;
    for cmd in d.split(['M', 'L']).filter(|s| !s.trim().is_empty()) {
        let v: Vec<f64> = cmd
            .split_whitespace()
            .map(|x| x.parse().expect("path number"))
            .collect();
        assert_eq!(v.len(), 2, "path command `{cmd}`");
        pts.push((v[0], v[1]));
    }
    moves += d.matches('M').count();
    (pts, moves)
}

/// Significant digits of every number in `s` (leading zeros and an integer's trailing zeros
/// not counted).
fn long_numbers(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for c in s.chars().chain(std::iter::once(' ')) {
        if c.is_ascii_digit() || (c == '.' && !cur.is_empty()) {
            cur.push(c);
            continue;
        }
        let t = cur.trim_end_matches('.');
        if !t.is_empty() {
            let digits: String = t.chars().filter(char::is_ascii_digit).collect();
            let digits = digits.trim_start_matches('0');
            let digits = if t.contains('.') {
                digits
            } else {
                digits.trim_end_matches('0')
            };
            if digits.len() > 4 {
                out.push(t.to_string());
            }
        }
        cur.clear();
    }
    out
}

struct Frame {
    rect: TextBox,
    x_min: f64,
    x_max: f64,
    log_x: bool,
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        let u = if self.log_x {
            (x.log10() - self.x_min.log10()) / (self.x_max.log10() - self.x_min.log10())
        } else {
            (x - self.x_min) / (self.x_max - self.x_min)
        };
        self.rect.x0 + u * self.rect.width()
    }
}

/// Checks one SVG; returns its frame and its series paths `(label, d)`.
fn check_svg(name: &str, svg: &str) -> (Frame, Vec<(String, String)>) {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("{name}: {e}"));
    let root = doc.root_element();
    let (w, h) = (num(root, "width"), num(root, "height"));
    let page = TextBox::new(0.0, 0.0, w, h);
    // Text: inside the figure, no two overlapping, short numbers.
    let texts: Vec<(String, TextBox)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(text_box)
        .collect();
    assert!(texts.len() > 5, "{name}: only {} texts", texts.len());
    for (i, (t, b)) in texts.iter().enumerate() {
        assert!(
            page.contains(b),
            "{name}: text `{t}` {b:?} leaves the {w}×{h} figure"
        );
        for (u, c) in &texts[i + 1..] {
            assert!(!b.overlaps(c), "{name}: `{t}` {b:?} overlaps `{u}` {c:?}");
        }
        assert!(long_numbers(t).is_empty(), "{name}: long number in `{t}`");
    }
    let title = doc
        .descendants()
        .find(|n| n.has_tag_name("title"))
        .and_then(|n| n.text())
        .unwrap_or("");
    assert!(
        long_numbers(title).is_empty(),
        "{name}: long number in `{title}`"
    );
    // The plot area and its axes.
    let f = doc
        .descendants()
        .find(|n| n.has_tag_name("rect") && n.attribute("class") == Some("frame"))
        .unwrap_or_else(|| panic!("{name}: no frame"));
    let frame = Frame {
        rect: TextBox::new(num(f, "x"), num(f, "y"), num(f, "width"), num(f, "height")),
        x_min: num(f, "data-x-min"),
        x_max: num(f, "data-x-max"),
        log_x: f.attribute("data-x-scale") == Some("log10"),
    };
    let inside = frame.rect.inflate(0.011);
    let mut series = Vec::new();
    for n in doc.descendants().filter(|n| {
        n.has_tag_name("path") && matches!(n.attribute("class"), Some("series" | "contour"))
    }) {
        let d = n.attribute("d").unwrap_or("");
        let (pts, _) = path_points(d);
        for p in &pts {
            assert!(
                inside.contains(&TextBox::new(p.0, p.1, 0.0, 0.0)),
                "{name}: curve point {p:?} outside the axes {:?}",
                frame.rect
            );
        }
        if n.attribute("class") == Some("series") {
            series.push((
                n.attribute("data-label").unwrap_or("").to_string(),
                d.to_string(),
            ));
        }
    }
    for c in doc
        .descendants()
        .filter(|n| n.has_tag_name("circle") && n.attribute("class") == Some("marker"))
    {
        let p = TextBox::new(num(c, "cx"), num(c, "cy"), 0.0, 0.0);
        assert!(inside.contains(&p), "{name}: marker {p:?} outside the axes");
    }
    (frame, series)
}

fn check_report(scene: &str) {
    let (loaded, report) = run(scene);
    let (figs, _) = figures(&loaded.plan, &report).expect("figures");
    assert!(figs.len() >= 10, "{scene}: {} figures", figs.len());
    let mut phase = None;
    for f in &figs {
        let checked = check_svg(&format!("{scene}/{}", f.file), &f.svg);
        assert!(
            long_numbers(&f.caption).is_empty(),
            "{scene}/{}: long number in the caption `{}`",
            f.file,
            f.caption
        );
        assert!(
            !f.caption.contains('`') && !f.section.contains('`'),
            "{}: Markdown",
            f.file
        );
        if f.file == "ident-phase.svg" {
            phase = Some(checked);
        }
    }
    // The identification phase plot covers the excited band: every FRF estimate (a cross of
    // two strokes) is drawn whole, the model curves never leave the axis, and the drive pair
    // and the modes lie inside the drawn band.
    let (frame, series) = phase.unwrap_or_else(|| panic!("{scene}: no ident-phase.svg"));
    let record = report.ident.record.as_ref().expect("an experiment ran");
    let frf = flexarm_ident::estimate(record, &flexarm_ident::FrfOptions::default())
        .expect("FRF estimate");
    let (lo, hi) = (frf.freq_rad_s[0], frf.freq_rad_s[frf.len() - 1]);
    let nominal = &report.ident.nominal;
    let mut modes = vec![nominal.motor.freq_rad_s];
    for m in &nominal.modes {
        modes.extend([m.antiresonance_rad_s, m.resonance_rad_s]);
    }
    // The drive pair and at least the first mode pair are excited (higher modes of a long
    // arm may lie above the band and are then not part of the check).
    let in_band: Vec<f64> = modes.into_iter().filter(|w| *w > lo && *w < hi).collect();
    assert!(
        in_band.len() >= 3,
        "{scene}: {in_band:?} in the band {lo}–{hi}"
    );
    for w in &in_band {
        let x = frame.px(*w);
        assert!(
            x > frame.rect.x0 && x < frame.rect.x1,
            "{scene}: {w} rad/s is not on the phase plot's axis"
        );
    }
    for label in ["nominal model", "identified model"] {
        let (_, d) = series
            .iter()
            .find(|s| s.0 == label)
            .unwrap_or_else(|| panic!("{scene}: no `{label}` curve"));
        let (pts, moves) = path_points(d);
        assert_eq!(moves, 1, "{scene}: the {label} phase leaves the axis");
        let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.0), a.1.max(p.0))
        });
        assert!(
            x0 <= frame.px(lo) && x1 >= frame.px(hi),
            "{scene}: the {label} phase does not span {lo}–{hi} rad/s"
        );
    }
    let (_, crosses) = series
        .iter()
        .find(|s| s.0.starts_with("FRF estimate"))
        .expect("FRF estimates drawn");
    let (_, strokes) = path_points(crosses);
    assert_eq!(
        strokes,
        2 * frf.len(),
        "{scene}: an estimate is cut by the axis"
    );

    let html = index_html(&loaded.plan, &loaded.path, &report, &figs);
    assert!(html.contains("<meta name=\"viewport\" content=\"width=device-width"));
    assert!(html.contains("max-width: 100%") && html.contains("@media (max-width: 700px)"));
    assert!(!html.contains('`'), "{scene}: raw Markdown in index.html");
    for f in &figs {
        assert!(html.contains(&format!("src=\"{}\"", f.file)));
    }
}

#[test]
fn paper_report_figures_are_readable() {
    check_report("paper.toml");
}

#[test]
fn four_segment_report_figures_are_readable() {
    check_report("four_segments.toml");
}

/// Every `<text>` of an SVG.
fn svg_texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("svg parses");
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| {
            n.descendants()
                .filter(|d| d.is_text())
                .filter_map(|d| d.text())
                .collect()
        })
        .collect()
}

/// Frequencies in `lo..hi` where `f` changes sign, each refined by bisection, scanning
/// `points` log-spaced samples (the truth of the crossings, computed here from the loop's
/// frequency response alone).
fn sign_changes(f: impl Fn(f64) -> f64, lo: f64, hi: f64, points: usize) -> Vec<f64> {
    let w = |i: usize| lo * (hi / lo).powf(i as f64 / (points - 1) as f64);
    let mut out = Vec::new();
    for i in 1..points {
        let (mut a, mut b) = (w(i - 1), w(i));
        if f(a).signum() == f(b).signum() {
            continue;
        }
        for _ in 0..80 {
            let m = (a * b).sqrt();
            if f(m).signum() == f(a).signum() {
                a = m;
            } else {
                b = m;
            }
        }
        out.push((a * b).sqrt());
    }
    out
}

/// The numbers following `prefix` in any of `texts` (e.g. "baseline: ωc " → 3.162).
fn labelled(texts: &[String], prefix: &str) -> Vec<f64> {
    texts
        .iter()
        .filter_map(|t| t.split(prefix).nth(1))
        .filter_map(|rest| rest.split(' ').next()?.parse().ok())
        .collect()
}

/// `scenes/two_segments.toml`: the baseline, which ignores the first mode below the drive
/// pair, is unstable on this arm. Its Bode and Nyquist figures say UNSTABLE in the title,
/// draw no margin for it, and mark every gain crossing |G| = 1 and every phase crossing
/// (G real and negative) in the plotted band, found here by scanning G(jω) itself.
#[test]
fn unstable_baseline_figures_say_so_and_mark_every_crossing() {
    let (loaded, report) = run("two_segments.toml");
    let baseline = report
        .designs
        .iter()
        .find(|d| d.name == "baseline")
        .expect("baseline design");
    let a = baseline.analysis.as_ref().expect("analysed");
    assert!(!a.stability.is_stable(), "the baseline is unstable here");
    // The instability is real: the baseline's runs do not stay bounded.
    assert!(
        report
            .runs
            .iter()
            .filter(|r| r.controller == "baseline")
            .all(|r| !r.stable),
        "baseline runs"
    );
    let (figs, _) = figures(&loaded.plan, &report).expect("figures");
    let fig = |file: &str| {
        figs.iter()
            .find(|f| f.file == file)
            .unwrap_or_else(|| panic!("no {file}"))
    };
    let g = |w: f64| a.open_loop.freq_response(w);
    let (lo, hi) = (1e-2, 1e3);
    let gains = sign_changes(|w| g(w).norm() - 1.0, lo, hi, 400_000);
    let phases: Vec<f64> = sign_changes(|w| g(w).im, lo, hi, 400_000)
        .into_iter()
        .filter(|&w| g(w).re < 0.0)
        .collect();
    assert!(
        !gains.is_empty() && !phases.is_empty(),
        "{gains:?} {phases:?}"
    );
    // Every crossing has its label, to the 4 significant digits of the label.
    let matches = |found: &[f64], truth: &[f64], what: &str| {
        assert_eq!(found.len(), truth.len(), "{what}: {found:?} vs {truth:?}");
        for w in truth {
            assert!(
                found.iter().any(|x| (x - w).abs() <= 1e-3 * w),
                "{what}: crossing at {w} rad/s not marked ({found:?})"
            );
        }
    };
    let mag = fig("bode-magnitude.svg");
    let phase = fig("bode-phase.svg");
    let nyquist = fig("nyquist.svg");
    for f in [mag, phase, nyquist] {
        check_svg(&f.file, &f.svg);
        let texts = svg_texts(&f.svg);
        assert!(
            texts
                .iter()
                .any(|t| t.contains("UNSTABLE") && t.contains("“baseline”")),
            "{}: no UNSTABLE in the title: {texts:?}",
            f.file
        );
        // The baseline's margins are not shown as margins.
        assert!(
            !texts.iter().any(|t| t.starts_with("baseline: GM")
                || t.starts_with("baseline: PM")
                || t.starts_with("baseline: VM")),
            "{}: a margin of the unstable loop: {texts:?}",
            f.file
        );
    }
    assert!(
        mag.caption.contains("baseline: closed loop UNSTABLE"),
        "{}",
        mag.caption
    );
    matches(
        &labelled(&svg_texts(&mag.svg), "baseline: ωc "),
        &gains,
        "gain crossings",
    );
    matches(
        &labelled(&svg_texts(&phase.svg), "baseline: ω180 "),
        &phases,
        "phase crossings",
    );
    // The Nyquist plot marks those of its crossings inside its window [−3, 1] × [−1.8, 1.8],
    // the phase crossings from |G| ≥ 0.1 (the smaller ones crowd the origin).
    let inside = |w: &f64| {
        let v = g(*w);
        (-3.0..=1.0).contains(&v.re) && v.im.abs() <= 1.8
    };
    let texts = svg_texts(&nyquist.svg);
    let g_in: Vec<f64> = gains.iter().copied().filter(inside).collect();
    let p_in: Vec<f64> = phases
        .iter()
        .copied()
        .filter(|w| inside(w) && g(*w).norm() >= 0.1)
        .collect();
    assert!(!g_in.is_empty() && !p_in.is_empty(), "{g_in:?} {p_in:?}");
    matches(
        &labelled(&texts, "baseline: ωc "),
        &g_in,
        "Nyquist gain crossings",
    );
    matches(
        &labelled(&texts, "baseline: ω180 "),
        &p_in,
        "Nyquist phase crossings",
    );
    // The stable proposed design keeps its margins.
    assert!(
        svg_texts(&phase.svg)
            .iter()
            .any(|t| t.starts_with("proposed: PM")),
        "the proposed design's PM"
    );
}

#[test]
fn long_numbers_are_found() {
    assert_eq!(
        long_numbers("K̂ = 20.000003692852992"),
        vec!["20.000003692852992"]
    );
    assert!(long_numbers("K = 20, 1500 points, 0.0123, 123000, 10⁻²").is_empty());
    assert_eq!(long_numbers("x 2.75194 y"), vec!["2.75194"]);
}
