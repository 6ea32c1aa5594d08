//! `index.html` of a report: every figure with its caption, and the metric tables.

use flexarm_scenario::pipeline::SceneRun;
use flexarm_scenario::plan::ScenePlan;

use std::fmt::Write as _;
use std::path::Path;

use crate::figures::{Figure, fmt_opt};
use crate::plot::escape;

fn html_table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table>\n<tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", escape(c));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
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
         <title>{t}</title>\n<style>\n\
         body {{ font-family: sans-serif; margin: 24px; max-width: 1300px; }}\n\
         figure {{ margin: 16px 0 32px 0; }}\n\
         figure img {{ max-width: 100%; border: 1px solid #ddd; }}\n\
         figcaption {{ font-size: 14px; color: #333; max-width: 1100px; }}\n\
         table {{ border-collapse: collapse; font-size: 13px; margin-bottom: 16px; }}\n\
         td, th {{ border: 1px solid #ccc; padding: 3px 8px; text-align: right; }}\n\
         .ok {{ color: #2ca02c; }} .fail {{ color: #d62728; }}\n\
         </style>\n</head>\n<body>\n<h1>{t}</h1>\n",
        t = escape(&title)
    );
    if let Some(d) = &plan.description {
        let _ = writeln!(s, "<p>{}</p>", escape(d));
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
            vec![
                d.name.clone(),
                d.kind.name().into(),
                format!("{:.4}", d.model.gain),
                format!("{:.4}", d.model.delay_s),
                fmt_opt(m.and_then(|m| m.gm()), 3, ""),
                fmt_opt(m.and_then(|m| m.pm_deg()), 2, ""),
                fmt_opt(m.and_then(|m| m.dm_s()), 4, ""),
                fmt_opt(m.map(|m| m.vector_margin), 4, ""),
                match a {
                    None => "not analysed".into(),
                    Some(a) if a.stability.is_stable() => "stable".into(),
                    Some(_) => "UNSTABLE".into(),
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
    let rows: Vec<Vec<String>> = report
        .runs
        .iter()
        .map(|r| {
            let m = &r.metrics;
            vec![
                r.controller.clone(),
                r.case.clone(),
                if r.stable { "yes".into() } else { "NO".into() },
                fmt_opt(m.settling_time_s, 3, ""),
                fmt_opt(m.overshoot_pct, 2, ""),
                fmt_opt(m.iae, 4, ""),
                fmt_opt(m.disturbance_peak, 4, ""),
                fmt_opt(m.recovery_time_s, 2, ""),
                m.residual
                    .map_or_else(|| "—".into(), |v| format!("{v:.3e}")),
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
                escape(&e.name),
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
            let _ = writeln!(s, "<h2>{}</h2>", escape(section));
        }
        let _ = writeln!(
            s,
            "<figure>\n<img src=\"{file}\" alt=\"{file}\">\n<figcaption>Figure {n}. {c}</figcaption>\n</figure>",
            file = escape(&f.file),
            n = i + 1,
            c = escape(&f.caption)
        );
    }
    s.push_str("</body>\n</html>\n");
    s
}
