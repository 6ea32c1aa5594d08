//! `flexarm analyze uncertainty`: multiplicative perturbations against `1/|T0|` and the
//! robust-stability test (23) (the paper's Figs. 10 and 12).
//!
//! ```text
//! P0 = K̂/s · R0 · e^{-T̂d s} (the controller's model), G = P0·C1, T0 = G/(1 + G)
//! for each parameter p of (K, Td, ω0, ζ0, ω̃1, ζ̃1, ω1, ζ1), for p·(1 − v) and p·(1 + v)
//!   (and --random N mixes, every parameter × (1 + v·u), u uniform in [−1, 1], seeded):
//!   Δm(jω) = P(jω)/P0(jω) − 1, evaluated factor by factor (ω̃1 > ω1 is allowed)
//!   robust_stability_with(G, Δm) → passed, min (1/|T0|)/|Δm|, worst ω
//! Fig. 12: P0 = K̂/s · e^{-T̂d s} (modes unmodelled), P = K̂(1+m)/s · R0 · e^{-T̂d(1+m) s}
//!   proposed C1 (R̂ε = 1) and the baseline: robust_stability(P0·C, P0, P)
//! ```

use flexarm_control::SplitMix64;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use num_complex::Complex64;
use serde_json::{Value, json};

use flexarm_control::analysis::{
    FreqGrid, OpenLoop, RobustStability, plant_tf, rigid_plant_tf, robust_stability,
    robust_stability_with,
};
use flexarm_control::{BaselineTuning, PlantModel};

use super::{ControllerArgs, num, write_file};
use crate::cli::EXIT_OK;
use crate::plot::{Axis, LegendPos, LinePlot, Marker, Series};

/// The 8 plant parameters: (key, symbol for figures).
pub const PARAMETERS: [(&str, &str); 8] = [
    ("gain", "K"),
    ("delay_s", "Td"),
    ("motor.freq_rad_s", "ω0"),
    ("motor.damping", "ζ0"),
    ("modes[0].antiresonance_rad_s", "ω̃1"),
    ("modes[0].antiresonance_damping", "ζ̃1"),
    ("modes[0].resonance_rad_s", "ω1"),
    ("modes[0].resonance_damping", "ζ1"),
];

/// Largest number of random combinations accepted.
const MAX_RANDOM: usize = 10_000;
/// Frequencies of the figures (rad/s) and their number.
const PLOT_FREQ: (f64, f64, usize) = (1e-2, 1e3, 1200);
/// One colour per parameter.
const COLORS: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// Flags of `flexarm analyze uncertainty`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct UncertaintyArgs {
    /// Relative variation v of each parameter, applied as ×(1 − v) and ×(1 + v) (in (0, 1)).
    #[arg(long, default_value_t = 0.2)]
    pub variation: f64,
    /// Number of random combinations (every parameter × (1 + v·u), u uniform in [−1, 1]).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub random: usize,
    /// Seed of the random combinations.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Relative increase m of K and Td in the Fig. 12 check (≥ 0; paper: 0.25).
    #[arg(long, default_value_t = 0.25)]
    pub mismatch: f64,
    /// Number of log-spaced frequencies of test (23) in [1e-3, 3e3] rad/s (≥ 100; the grid
    /// is refined where a delay turns Δm quickly).
    #[arg(long = "freq-points", default_value_t = 20_000)]
    pub freq_points: usize,
    /// The controller (its model K̂, T̂d with the paper's R0 is the nominal plant P0).
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Write the Fig. 10 figure (every |Δm| and 1/|T0|) to this SVG file.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Write the Fig. 12 figure to this SVG file (default with --svg: FILE's stem +
    /// `-mismatch.svg`).
    #[arg(long = "svg-mismatch", value_name = "FILE")]
    pub svg_mismatch: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One perturbed plant and its test (23).
#[derive(Debug, Clone, PartialEq)]
pub struct Perturbation {
    /// `"gain ×0.8"`, `"random 3"`, …
    pub name: String,
    /// Index into [`PARAMETERS`] for single-parameter cases.
    pub parameter: Option<usize>,
    /// The factor on each of the 8 parameters.
    pub factors: [f64; 8],
    /// The perturbed plant.
    pub plant: PlantModel,
    /// Outcome of test (23).
    pub test: RobustStability,
}

/// One controller in the Fig. 12 check.
#[derive(Debug, Clone, PartialEq)]
pub struct MismatchCase {
    /// `"proposed"` or `"baseline"`.
    pub controller: String,
    /// Nominal loop `P0·C`.
    pub open_loop: OpenLoop,
    /// Outcome of test (23).
    pub test: RobustStability,
}

/// Everything `uncertainty` computes.
#[derive(Debug)]
pub struct UncertaintyReport {
    /// Nominal plant `P0` (the controller's model).
    pub nominal: PlantModel,
    /// Nominal loop `P0·C1`.
    pub open_loop: OpenLoop,
    /// Single-parameter cases (2 per parameter), then the random ones.
    pub perturbations: Vec<Perturbation>,
    /// The Fig. 12 perturbed plant.
    pub mismatch_plant: PlantModel,
    /// Fig. 12: proposed, then baseline.
    pub mismatch: Vec<MismatchCase>,
}

/// Runs `flexarm analyze uncertainty`.
///
/// # Errors
/// See [`super::run`].
pub fn run(args: &UncertaintyArgs) -> Result<u8> {
    let report = compute(args)?;
    let mismatch_svg = args.svg_mismatch.clone().or_else(|| {
        args.svg.as_deref().map(|p| {
            let stem = p.file_stem().map_or_else(
                || "uncertainty".to_string(),
                |s| s.to_string_lossy().into_owned(),
            );
            p.with_file_name(format!("{stem}-mismatch.svg"))
        })
    });
    if let Some(path) = &args.svg {
        write_file("--svg", path, &fig10_svg(args, &report)?)?;
    }
    if let Some(path) = &mismatch_svg {
        write_file("--svg-mismatch", path, &fig12_svg(args, &report)?)?;
    }
    if args.json {
        let v = to_json(args, &report, args.svg.as_deref(), mismatch_svg.as_deref());
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(args, &report);
    }
    Ok(EXIT_OK)
}

/// The model with each of the 8 parameters multiplied by its factor.
#[must_use]
pub fn perturbed(nominal: &PlantModel, factors: &[f64; 8]) -> PlantModel {
    let mut p = nominal.clone();
    p.gain *= factors[0];
    p.delay_s *= factors[1];
    p.motor.freq_rad_s *= factors[2];
    p.motor.damping *= factors[3];
    if let Some(m) = p.modes.first_mut() {
        m.antiresonance_rad_s *= factors[4];
        m.antiresonance_damping *= factors[5];
        m.resonance_rad_s *= factors[6];
        m.resonance_damping *= factors[7];
    }
    p
}

/// `Δm(jω) = P(jω)/P0(jω) − 1`, factor by factor (no ordering of ω̃1, ω1 needed).
#[must_use]
pub fn delta_m(p: &PlantModel, p0: &PlantModel, freq_rad_s: f64) -> Complex64 {
    p.freq_response(freq_rad_s) / p0.freq_response(freq_rad_s) - 1.0
}

/// Validates the flags and runs every test (23).
///
/// # Errors
/// See [`super::run`].
pub fn compute(args: &UncertaintyArgs) -> Result<UncertaintyReport> {
    let v = args.variation;
    if !(v.is_finite() && v > 0.0 && v < 1.0) {
        bail!(
            "--variation = {v}: must be in (0, 1) (a relative change that keeps every parameter positive)"
        );
    }
    if args.random > MAX_RANDOM {
        bail!("--random = {}: must be in 0 ..= {MAX_RANDOM}", args.random);
    }
    let m = args.mismatch;
    if !(m.is_finite() && (0.0..=10.0).contains(&m)) {
        bail!("--mismatch = {m}: must be in [0, 10]");
    }
    if !(100..=1_000_000).contains(&args.freq_points) {
        bail!(
            "--freq-points = {}: must be in 100 ..= 1000000",
            args.freq_points
        );
    }
    let grid = FreqGrid {
        points: args.freq_points,
        ..FreqGrid::default()
    };
    let c = &args.controller;
    let design = c.design(true)?;
    let nominal = PlantModel {
        gain: c.gain_hat,
        delay_s: c.delay_hat_s,
        ..PlantModel::paper()
    };
    let open_loop = OpenLoop::from_plant(&nominal, &design.c1()).context("nominal loop")?;

    let mut cases: Vec<(String, Option<usize>, [f64; 8])> = Vec::new();
    for (k, (key, _)) in PARAMETERS.iter().enumerate() {
        for factor in [1.0 - v, 1.0 + v] {
            let mut f = [1.0; 8];
            f[k] = factor;
            cases.push((format!("{key} ×{factor}"), Some(k), f));
        }
    }
    let mut rng = SplitMix64::new(args.seed);
    for n in 0..args.random {
        let mut f = [1.0; 8];
        for x in &mut f {
            *x = 1.0 + v * (2.0 * rng.next_f64() - 1.0);
        }
        cases.push((format!("random {n}"), None, f));
    }
    let mut perturbations = Vec::with_capacity(cases.len());
    for (name, parameter, factors) in cases {
        let plant = perturbed(&nominal, &factors);
        let test = robust_stability_with(
            &open_loop,
            |w| delta_m(&plant, &nominal, w),
            &grid,
            plant.delay_s.max(nominal.delay_s),
        )
        .with_context(|| format!("test (23) for {name}"))?;
        perturbations.push(Perturbation {
            name,
            parameter,
            factors,
            plant,
            test,
        });
    }

    // Fig. 12.
    let p0 = rigid_plant_tf(c.gain_hat, c.delay_hat_s).context("rigid model")?;
    let mismatch_plant = PlantModel {
        gain: c.gain_hat * (1.0 + m),
        delay_s: c.delay_hat_s * (1.0 + m),
        ..PlantModel::paper()
    };
    let p = plant_tf(&mismatch_plant).context("--mismatch plant")?;
    let rigid = c.design(false)?;
    let baseline = BaselineTuning::default_for(c.gain_hat, c.delay_hat_s)
        .and_then(|b| b.feedback_controller())
        .context("baseline controller")?;
    let mut mismatch = Vec::new();
    for (name, ctrl) in [("proposed", rigid.c1()), ("baseline", baseline)] {
        let ol = OpenLoop::series(&p0, &ctrl).with_context(|| format!("{name} loop"))?;
        let test = robust_stability(&ol, &p0, &p, &grid)
            .with_context(|| format!("test (23), Fig. 12, {name}"))?;
        mismatch.push(MismatchCase {
            controller: name.to_string(),
            open_loop: ol,
            test,
        });
    }
    Ok(UncertaintyReport {
        nominal,
        open_loop,
        perturbations,
        mismatch_plant,
        mismatch,
    })
}

fn test_json(t: &RobustStability) -> Value {
    json!({"passed": t.passed, "min_ratio": num(t.min_ratio), "worst_freq_rad_s": t.worst_freq_rad_s})
}

/// The JSON report.
#[must_use]
pub fn to_json(
    args: &UncertaintyArgs,
    r: &UncertaintyReport,
    svg: Option<&Path>,
    svg_mismatch: Option<&Path>,
) -> Value {
    let singles = r.perturbations.iter().filter(|p| p.parameter.is_some());
    let randoms = r.perturbations.iter().filter(|p| p.parameter.is_none());
    let single_json: Vec<Value> = singles
        .clone()
        .map(|p| {
            let k = p.parameter.unwrap_or(0);
            json!({
                "parameter": PARAMETERS[k].0, "symbol": PARAMETERS[k].1,
                "factor": p.factors[k],
                "test": test_json(&p.test),
            })
        })
        .collect();
    let random_json: Vec<Value> = randoms
        .clone()
        .map(|p| {
            let factors: serde_json::Map<String, Value> = PARAMETERS
                .iter()
                .zip(p.factors)
                .map(|((key, _), f)| ((*key).to_string(), json!(f)))
                .collect();
            json!({"name": p.name, "factors": factors, "test": test_json(&p.test)})
        })
        .collect();
    json!({
        "controller": args.controller.to_json(true),
        "variation": args.variation,
        "nominal_plant": {"gain": r.nominal.gain, "delay_s": r.nominal.delay_s},
        "single": single_json,
        "all_single_passed": singles.clone().all(|p| p.test.passed),
        "random": {"seed": args.seed, "count": random_json.len(), "cases": random_json,
                   "all_passed": randoms.clone().all(|p| p.test.passed)},
        "mismatch": {
            "relative_increase": args.mismatch,
            "plant": {"gain": r.mismatch_plant.gain, "delay_s": r.mismatch_plant.delay_s},
            "cases": r.mismatch.iter().map(|c| json!({"controller": c.controller, "test": test_json(&c.test)})).collect::<Vec<_>>(),
        },
        "svg": svg.map(|p| p.display().to_string()),
        "svg_mismatch": svg_mismatch.map(|p| p.display().to_string()),
    })
}

fn verdict(t: &RobustStability) -> &'static str {
    if t.passed { "pass" } else { "FAIL" }
}

fn print_table(args: &UncertaintyArgs, r: &UncertaintyReport) {
    let c = &args.controller;
    println!(
        "Test (23) |Δm(jω)| < 1/|T0(jω)|  controller K̂ = {}, T̂d = {} s (paper's R0 modelled), \
         variation ±{} %",
        c.gain_hat,
        c.delay_hat_s,
        100.0 * args.variation
    );
    println!();
    println!(
        "  {:<34} {:>8} {:>12} {:>16}",
        "perturbation", "verdict", "min ratio", "worst ω (rad/s)"
    );
    for p in &r.perturbations {
        let name = match p.parameter {
            Some(k) => format!("{} ×{:.3}", PARAMETERS[k].1, p.factors[k]),
            None => p.name.clone(),
        };
        println!(
            "  {:<34} {:>8} {:>12.4} {:>16.4}",
            name,
            verdict(&p.test),
            p.test.min_ratio,
            p.test.worst_freq_rad_s
        );
    }
    println!();
    println!(
        "  Fig. 12: flexible modes unmodelled (P0 = K̂/s·e^(-T̂d s)), plant K = {}, Td = {} s with R0",
        r.mismatch_plant.gain, r.mismatch_plant.delay_s
    );
    for m in &r.mismatch {
        println!(
            "  {:<34} {:>8} {:>12.4} {:>16.4}",
            m.controller,
            verdict(&m.test),
            m.test.min_ratio,
            m.test.worst_freq_rad_s
        );
    }
}

fn plot_freqs() -> Vec<f64> {
    let (lo, hi, n) = PLOT_FREQ;
    (0..n)
        .map(|i| (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// `1/|T0(jω)| = |1 + G|/|G|`.
fn inv_t0(ol: &OpenLoop, w: f64) -> f64 {
    let g = ol.freq_response(w);
    (1.0 + g).norm() / g.norm()
}

/// Decade range covering the finite positive values, clamped to [1e-4, 1e4].
fn decade_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !(lo.is_finite() && hi > 0.0) {
        return (1e-2, 1e2);
    }
    let lo = 10f64.powf(lo.log10().floor()).clamp(1e-4, 1e3);
    let hi = 10f64.powf(hi.log10().ceil()).clamp(lo * 10.0, 1e4);
    (lo, hi)
}

/// Fig. 10 in kind: every |Δm| (solid +v, dashed −v, thin grey for random mixes) and 1/|T0|.
///
/// # Errors
/// A figure that cannot be drawn.
pub fn fig10_svg(args: &UncertaintyArgs, r: &UncertaintyReport) -> Result<String> {
    let w = plot_freqs();
    let mut series = Vec::new();
    let mut random_labelled = false;
    for p in &r.perturbations {
        let points: Vec<(f64, f64)> = w
            .iter()
            .map(|&x| (x, delta_m(&p.plant, &r.nominal, x).norm()))
            .collect();
        match p.parameter {
            Some(k) => {
                let plus = p.factors[k] > 1.0;
                series.push(Series {
                    label: plus.then(|| {
                        format!("|Δm|, {} ±{} %", PARAMETERS[k].1, 100.0 * args.variation)
                    }),
                    points,
                    color: COLORS[k].into(),
                    width: 1.4,
                    dash: (!plus).then(|| "6 3".to_string()),
                });
            }
            None => {
                series.insert(
                    0,
                    Series {
                        label: (!random_labelled).then(|| "|Δm|, random combinations".into()),
                        points,
                        color: "#bbbbbb".into(),
                        width: 0.8,
                        dash: None,
                    },
                );
                random_labelled = true;
            }
        }
    }
    series.push(Series {
        label: Some("1/|T0(jω)|".into()),
        points: w.iter().map(|&x| (x, inv_t0(&r.open_loop, x))).collect(),
        color: "black".into(),
        width: 2.6,
        dash: None,
    });
    let (y0, y1) = decade_range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let worst = r
        .perturbations
        .iter()
        .min_by(|a, b| a.test.min_ratio.total_cmp(&b.test.min_ratio));
    let markers = worst
        .map(|p| {
            let x = p.test.worst_freq_rad_s;
            vec![Marker {
                label: format!(
                    "closest: {} (ratio {:.2} at {:.1} rad/s)",
                    p.parameter.map_or(p.name.clone(), |k| format!(
                        "{} ×{:.2}",
                        PARAMETERS[k].1, p.factors[k]
                    )),
                    p.test.min_ratio,
                    x
                ),
                x,
                y: delta_m(&p.plant, &r.nominal, x).norm(),
                color: "#ffdd00".into(),
            }]
        })
        .unwrap_or_default();
    let plot = LinePlot {
        title: format!(
            "Multiplicative perturbations vs 1/|T0| (±{} % per parameter; dashed: −)",
            100.0 * args.variation
        ),
        x: Axis::log10("frequency ω (rad/s)", PLOT_FREQ.0, PLOT_FREQ.1),
        y: Axis::log10("magnitude (1)", y0, y1),
        series,
        markers,
        legend: LegendPos::Outside,
    };
    Ok(plot.to_svg()?)
}

/// Fig. 12 in kind: |Δm| of the mismatch against 1/|T0| of the proposed and baseline loops.
///
/// # Errors
/// A figure that cannot be drawn.
pub fn fig12_svg(args: &UncertaintyArgs, r: &UncertaintyReport) -> Result<String> {
    let w = plot_freqs();
    let rigid = PlantModel {
        modes: Vec::new(),
        ..r.nominal.clone()
    };
    // P0 here has no R0 at all: K̂/s · e^{-T̂d s}.
    let p0 = |x: f64| {
        Complex64::new(rigid.gain, 0.0) / Complex64::new(0.0, x)
            * Complex64::from_polar(1.0, -x * rigid.delay_s)
    };
    let dm: Vec<(f64, f64)> = w
        .iter()
        .map(|&x| (x, (r.mismatch_plant.freq_response(x) / p0(x) - 1.0).norm()))
        .collect();
    let colors = ["#1f77b4", "#ff7f0e"];
    let mut series = vec![Series {
        label: Some(format!(
            "|Δm|: K, Td +{} %, R0 unmodelled",
            100.0 * args.mismatch
        )),
        points: dm,
        color: "black".into(),
        width: 2.2,
        dash: None,
    }];
    let mut markers = Vec::new();
    for (case, color) in r.mismatch.iter().zip(colors) {
        series.push(Series {
            label: Some(format!(
                "1/|T0|, {} ({})",
                case.controller,
                verdict(&case.test)
            )),
            points: w.iter().map(|&x| (x, inv_t0(&case.open_loop, x))).collect(),
            color: color.into(),
            width: 2.0,
            dash: (case.controller == "baseline").then(|| "7 3".to_string()),
        });
        let x = case.test.worst_freq_rad_s;
        markers.push(Marker {
            label: format!(
                "{}: min ratio {:.2} at {:.1} rad/s",
                case.controller, case.test.min_ratio, x
            ),
            x,
            y: inv_t0(&case.open_loop, x),
            color: color.into(),
        });
    }
    let (y0, y1) = decade_range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let plot = LinePlot {
        title: format!(
            "Robust stability with unmodelled modes (K = {}, Td = {} s vs K̂ = {}, T̂d = {} s)",
            r.mismatch_plant.gain, r.mismatch_plant.delay_s, r.nominal.gain, r.nominal.delay_s
        ),
        x: Axis::log10("frequency ω (rad/s)", PLOT_FREQ.0, PLOT_FREQ.1),
        y: Axis::log10("magnitude (1)", y0, y1),
        series,
        markers,
        legend: LegendPos::TopLeft,
    };
    Ok(plot.to_svg()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_factors_give_zero_perturbation() {
        let p0 = PlantModel::paper();
        let p = perturbed(&p0, &[1.0; 8]);
        assert_eq!(p, p0);
        assert!(delta_m(&p, &p0, 3.0).norm() < 1e-15);
        // A gain change alone is a constant Δm = k − 1.
        let mut f = [1.0; 8];
        f[0] = 1.2;
        let p = perturbed(&p0, &f);
        for w in [0.01, 1.0, 100.0] {
            assert!((delta_m(&p, &p0, w) - Complex64::new(0.2, 0.0)).norm() < 1e-12);
        }
    }

    #[test]
    fn decade_range_rounds_outwards() {
        assert_eq!(decade_range([0.03, 40.0].into_iter()), (1e-2, 1e2));
        assert_eq!(decade_range([f64::NAN].into_iter()), (1e-2, 1e2));
    }
}
