//! `index.html` of a report: every figure with its caption, and the metric tables.
//!
//! The page is responsive: a viewport meta tag, images that shrink to the page width on wide
//! screens, tables that scroll sideways inside their own box, and on narrow screens (phones,
//! below 700 px) figures shown at a readable 680 px inside a box that scrolls sideways, each
//! a link to its SVG at full size. Text from the scene (names, the description) is escaped;
//! `code` spans written with backticks become `<code>`, so no raw Markdown reaches the page.

use flexarm_scenario::pipeline::SceneRun;
use flexarm_scenario::plan::ScenePlan;
use flexarm_scenario::verdict::LoopVerdict;

use std::fmt::Write as _;
use std::path::Path;

use crate::figures::Figure;
use crate::plot::escape;
use crate::plot::fmt_sig;

/// Escaped text in which `` `code` `` spans become `<code>` elements (an unpaired backtick
/// stays a plain character).
#[must_use]
pub fn inline_text(text: &str) -> String {
    let parts: Vec<&str> = text.split('`').collect();
    let mut out = String::new();
    let pairs = (parts.len() - 1) / 2;
    for (k, p) in parts.iter().enumerate() {
        if k > 0 && k <= 2 * pairs {
            out.push_str(if k % 2 == 1 { "<code>" } else { "</code>" });
        } else if k > 0 {
            out.push('`');
        }
        out.push_str(&escape(p));
    }
    out
}

/// 4 significant digits, `—` for none.
fn num(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map_or_else(|| "—".into(), |v| fmt_sig(v, 4))
}

fn html_table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<div class=\"scroll\"><table>\n<tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", inline_text(c));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table></div>\n");
    s
}

/// The `index.html` of a report: metric tables, then every figure with its caption.
#[must_use]
pub fn index_html(
    plan: &ScenePlan,
    scene_path: &Path,
    report: &SceneRun,
    figures: &[Figure],
) -> String {
    let title = format!("flexarm report — {}", scene_path.display());
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{t}</title>\n<style>\n\
         html {{ -webkit-text-size-adjust: 100%; text-size-adjust: 100%; }}\n\
         body {{ font-family: sans-serif; line-height: 1.45; margin: 0 auto; padding: 16px 24px; \
         max-width: 1100px; color: #222; }}\n\
         h1 {{ font-size: 1.6em; overflow-wrap: anywhere; }}\n\
         h2 {{ font-size: 1.3em; margin-top: 1.6em; }}\n\
         code {{ font-family: monospace; background: #f2f2f2; padding: 0 3px; }}\n\
         figure {{ margin: 16px 0 32px 0; }}\n\
         figure .fig {{ display: block; }}\n\
         figure img {{ display: block; width: 100%; max-width: 1000px; height: auto; \
         border: 1px solid #ddd; }}\n\
         figcaption {{ font-size: 15px; color: #333; margin-top: 6px; }}\n\
         .scroll {{ overflow-x: auto; -webkit-overflow-scrolling: touch; max-width: 100%; }}\n\
         table {{ border-collapse: collapse; font-size: 14px; margin-bottom: 16px; }}\n\
         td, th {{ border: 1px solid #ccc; padding: 3px 8px; text-align: right; \
         white-space: nowrap; }}\n\
         .ok {{ color: #2ca02c; }} .fail {{ color: #d62728; }}\n\
         .hint {{ display: none; font-size: 13px; color: #666; }}\n\
         @media (max-width: 700px) {{\n\
         body {{ padding: 10px 12px; }}\n\
         h1 {{ font-size: 1.3em; }}\n\
         figure {{ margin: 12px 0 28px 0; }}\n\
         figure .fig {{ overflow-x: auto; -webkit-overflow-scrolling: touch; }}\n\
         figure img {{ width: 680px; max-width: none; }}\n\
         .hint {{ display: block; }}\n\
         }}\n\
         </style>\n</head>\n<body>\n<h1>{t}</h1>\n",
        t = escape(&title)
    );
    if let Some(d) = &plan.description {
        let _ = writeln!(s, "<p>{}</p>", inline_text(d));
    }
    let _ = writeln!(
        s,
        "<p>Backend {}, dt {} s, seed {}. {}</p>",
        report.backend.as_str(),
        plan.sim.dt_s,
        plan.sim.seed,
        if report.all_ok() {
            "<span class=\"ok\">Every expectation holds.</span>"
        } else {
            "<span class=\"fail\">An expectation failed.</span>"
        }
    );
    s.push_str("<h2>Controllers (margins on the nominal plant model)</h2>\n");
    let rows: Vec<Vec<String>> = report
        .designs
        .iter()
        .map(|d| {
            let a = d.analysis.as_ref();
            let m = a.map(|a| &a.margins);
            // An unstable loop's margins read "—", the verdict says why.
            let v = a.map_or(LoopVerdict::continuous(None), LoopVerdict::of_analysis);
            let cell = |x: Option<f64>| v.margin(x, |x| num(Some(x)));
            vec![
                d.name.clone(),
                d.kind.name().into(),
                num(Some(d.model.gain)),
                num(Some(d.model.delay_s)),
                cell(m.and_then(|m| m.gm())),
                cell(m.and_then(|m| m.pm_deg())),
                cell(m.and_then(|m| m.dm_s())),
                cell(m.map(|m| m.vector_margin)),
                match a.and_then(|a| a.spectral_radius_text()) {
                    Some(r) => format!("{} (largest closed-loop |z| {r})", v.verdict_text()),
                    None => v.verdict_text(),
                },
            ]
        })
        .collect();
    s.push_str(&html_table(
        &[
            "name", "kind", "K̂", "T̂d (s)", "GM", "PM (°)", "DM (s)", "VM", "verdict",
        ],
        &rows,
    ));
    s.push_str("<h2>Runs</h2>\n");
    if !plan.plant.sensor.is_exact() {
        s.push_str(
            "<p>Metrics of the true hub rate (before the sensor's noise and quantisation); \
             those of the measured output are in report.json (<code>runs[].measured</code>).</p>\n",
        );
    }
    let rows: Vec<Vec<String>> = report
        .runs
        .iter()
        .map(|r| {
            let m = &r.metrics;
            vec![
                r.controller.clone(),
                r.case.clone(),
                if r.stable { "yes".into() } else { "NO".into() },
                num(m.settling_time_s),
                num(m.overshoot_pct),
                num(m.iae),
                num(m.disturbance_peak),
                num(m.recovery_time_s),
                num(m.residual),
            ]
        })
        .collect();
    s.push_str(&html_table(
        &[
            "controller",
            "case",
            "stable",
            "settling (s)",
            "overshoot (%)",
            "IAE",
            "peak (rad/s)",
            "recovery (s)",
            "residual",
        ],
        &rows,
    ));
    if !report.expectations.is_empty() {
        s.push_str("<h2>Expectations</h2>\n<ul>\n");
        for e in &report.expectations {
            let _ = writeln!(
                s,
                "<li class=\"{}\">{} {} (value {}, limit {})</li>",
                if e.ok { "ok" } else { "fail" },
                if e.ok { "ok" } else { "FAIL" },
                inline_text(&e.name),
                escape(&e.value_text()),
                escape(&e.limit_text())
            );
        }
        s.push_str("</ul>\n");
    }
    let mut section = "";
    for (i, f) in figures.iter().enumerate() {
        if f.section != section {
            section = &f.section;
            let _ = writeln!(s, "<h2>{}</h2>", inline_text(section));
        }
        let _ = writeln!(
            s,
            "<figure id=\"fig-{n}\">\n<div class=\"fig\"><a href=\"{file}\"><img src=\"{file}\" \
             alt=\"Figure {n}: {file}\"></a></div>\n<span class=\"hint\">Scroll the figure \
             sideways, or tap it for the full-size SVG.</span>\n<figcaption>Figure {n}. {c}\
             </figcaption>\n</figure>",
            file = escape(&f.file),
            n = i + 1,
            c = inline_text(&f.caption)
        );
    }
    s.push_str("</body>\n</html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::inline_text;

    #[test]
    fn backticks_become_code() {
        assert_eq!(
            inline_text("Case `step` <x>"),
            "Case <code>step</code> &lt;x&gt;"
        );
        assert_eq!(inline_text("a `b` c `d"), "a <code>b</code> c `d");
        assert_eq!(inline_text("plain"), "plain");
    }
}
