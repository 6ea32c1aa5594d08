//! `flexarm analyze vm-map`: the vector margin over a (K, Td) grid (the paper's Fig. 7).
//!
//! ```text
//! flags ─▶ SmithDesign (fixed) ─▶ vm_map(R0 of the paper, C1, K × Td × ω grid)
//!            │                        └─▶ points with a neighbour of the other verdict:
//!            │                            OpenLoop::stability (adaptive) must agree
//!            └─▶ nominal plant (--plant-gain, --plant-delay): OpenLoop::margins (the VM of
//!                `flexarm design`) and the map's own VM at that point (grid resolution)
//! ```

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use serde_json::{Value, json};

use flexarm_control::analysis::{FreqGrid, OpenLoop, VmMap, VmMapSpec, vm_map};
use flexarm_control::{Error, PlantModel};

use super::{ControllerArgs, flag_error, num, write_file};
use crate::cli::{EXIT_EXPECTATION_FAILED, EXIT_OK};
use crate::plot::{Axis, Contour, HeatMap, Marker};

/// Largest number of gains or delays accepted (memory and time stay bounded).
const MAX_AXIS_POINTS: usize = 2000;
/// Largest number of frequencies accepted.
const MAX_FREQ_POINTS: usize = 200_000;
/// Default highest frequency of the map (rad/s), the paper's figure.
const DEFAULT_FREQ_MAX_RAD_S: f64 = 3e3;
/// The automatic highest frequency stops growing here (rad/s).
const MAX_AUTO_FREQ_RAD_S: f64 = 1e9;
/// VM levels drawn as contour lines.
const CONTOUR_LEVELS: [f64; 3] = [0.2, 0.4, 0.6];

/// Flags of `flexarm analyze vm-map`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct VmMapArgs {
    /// Smallest plant gain K of the grid (> 0).
    #[arg(long = "k-min", default_value_t = 1.0)]
    pub k_min: f64,
    /// Largest plant gain K of the grid (≥ --k-min).
    #[arg(long = "k-max", default_value_t = 60.0)]
    pub k_max: f64,
    /// Number of gains (1 ..= 2000).
    #[arg(long = "k-points", default_value_t = 200)]
    pub k_points: usize,
    /// Smallest plant delay Td of the grid (s, ≥ 0).
    #[arg(long = "td-min", value_name = "TD_S", default_value_t = 0.0)]
    pub td_min_s: f64,
    /// Largest plant delay Td of the grid (s, ≥ --td-min).
    #[arg(long = "td-max", value_name = "TD_S", default_value_t = 0.55)]
    pub td_max_s: f64,
    /// Number of delays (1 ..= 2000).
    #[arg(long = "td-points", default_value_t = 200)]
    pub td_points: usize,
    /// Number of log-spaced frequencies of the map (2 ..= 200000).
    #[arg(long = "freq-points", default_value_t = 2000)]
    pub freq_points: usize,
    /// Lowest frequency of the map (rad/s, > 0).
    #[arg(long = "freq-min", value_name = "RAD_S", default_value_t = 1e-3)]
    pub freq_min_rad_s: f64,
    /// Highest frequency of the map (rad/s, > --freq-min). Default: 3000, doubled until the
    /// delay-free term of the closed loop's characteristic dominates there (needed for an
    /// exact winding tail; with ε > 0 the roll-off pushes it to about 2/ε).
    #[arg(long = "freq-max", value_name = "RAD_S")]
    pub freq_max_rad_s: Option<f64>,
    /// Gain K of the nominal plant marked on the map (> 0).
    #[arg(long = "plant-gain", default_value_t = 20.0)]
    pub plant_gain: f64,
    /// Delay Td of the nominal plant marked on the map (s, ≥ 0).
    #[arg(long = "plant-delay", value_name = "TD_S", default_value_t = 0.2)]
    pub plant_delay_s: f64,
    /// The controller.
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Ignore the flexible modes in the controller (R̂ε = 1); the plants keep the paper's R0.
    #[arg(long)]
    pub ignore_flexible_modes: bool,
    /// Write the map as CSV (gain, delay_s, vm, unstable_poles, stable) to this file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the SVG heat map to this file.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// A map point next to the stability boundary whose verdict was re-checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryCheck {
    /// Plant gain K.
    pub gain: f64,
    /// Plant delay Td (s).
    pub delay_s: f64,
    /// Unstable poles according to the map.
    pub map_unstable_poles: u32,
    /// Unstable poles according to [`OpenLoop::stability`]; `None` when the point is on the
    /// boundary itself (a closed-loop pole numerically on the imaginary axis).
    pub verdict_unstable_poles: Option<u32>,
}

/// Everything `vm-map` computes.
#[derive(Debug)]
pub struct VmMapReport {
    /// The grid.
    pub spec: VmMapSpec,
    /// The map.
    pub map: VmMap,
    /// The nominal plant.
    pub nominal: PlantModel,
    /// VM of the nominal loop by [`OpenLoop::margins`] (the VM of `flexarm design`).
    pub nominal_vm: f64,
    /// Frequency of that minimum (rad/s).
    pub nominal_vm_freq_rad_s: f64,
    /// VM at the nominal point on the map's frequency grid (the map's resolution).
    pub nominal_vm_map: f64,
    /// Unstable closed-loop poles of the nominal loop.
    pub nominal_unstable_poles: usize,
    /// Grid point nearest to the nominal point: (i_gain, j_delay).
    pub nearest: (usize, usize),
    /// Every point with a 4-neighbour of the other verdict, re-checked.
    pub boundary: Vec<BoundaryCheck>,
}

impl VmMapReport {
    /// Boundary points where the map and the adaptive verdict disagree.
    #[must_use]
    pub fn disagreements(&self) -> Vec<BoundaryCheck> {
        self.boundary
            .iter()
            .filter(|b| {
                b.verdict_unstable_poles
                    .is_some_and(|v| v != b.map_unstable_poles)
            })
            .copied()
            .collect()
    }

    /// Fraction of grid points with a stable closed loop.
    #[must_use]
    pub fn stable_fraction(&self) -> f64 {
        let (ng, nd) = (self.map.gains().len(), self.map.delays_s().len());
        let stable = (0..nd)
            .flat_map(|j| (0..ng).map(move |i| (i, j)))
            .filter(|&(i, j)| self.map.is_stable(i, j) == Some(true))
            .count();
        stable as f64 / (ng * nd) as f64
    }
}

/// Runs `flexarm analyze vm-map`; exit 1 when a boundary point's verdict disagrees.
///
/// # Errors
/// See [`super::run`].
pub fn run(args: &VmMapArgs) -> Result<u8> {
    let report = compute(args)?;
    if let Some(path) = &args.csv {
        write_file("--csv", path, &to_csv(&report.map))?;
    }
    if let Some(path) = &args.svg {
        write_file("--svg", path, &to_svg(args, &report)?)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&to_json(args, &report))?);
    } else {
        print_table(args, &report);
    }
    Ok(if report.disagreements().is_empty() {
        EXIT_OK
    } else {
        EXIT_EXPECTATION_FAILED
    })
}

fn check_points(flag: &str, n: usize, min: usize, max: usize) -> Result<()> {
    if !(min..=max).contains(&n) {
        bail!("{flag} = {n}: must be in {min} ..= {max}");
    }
    Ok(())
}

/// Validates the flags and computes the map, the nominal point and the boundary checks.
///
/// # Errors
/// See [`super::run`].
pub fn compute(args: &VmMapArgs) -> Result<VmMapReport> {
    check_points("--k-points", args.k_points, 1, MAX_AXIS_POINTS)?;
    check_points("--td-points", args.td_points, 1, MAX_AXIS_POINTS)?;
    check_points("--freq-points", args.freq_points, 2, MAX_FREQ_POINTS)?;
    let spec = VmMapSpec {
        gain_min: args.k_min,
        gain_max: args.k_max,
        gain_points: args.k_points,
        delay_min_s: args.td_min_s,
        delay_max_s: args.td_max_s,
        delay_points: args.td_points,
        freqs: FreqGrid {
            min_rad_s: args.freq_min_rad_s,
            max_rad_s: args.freq_max_rad_s.unwrap_or(DEFAULT_FREQ_MAX_RAD_S),
            points: args.freq_points,
        },
    };
    spec.validate().map_err(|e| flag_error(&e))?;
    let design = args.controller.design(!args.ignore_flexible_modes)?;
    let c1 = design.c1();
    let paper = PlantModel::paper();
    let nominal = PlantModel {
        gain: args.plant_gain,
        delay_s: args.plant_delay_s,
        ..paper.clone()
    };
    nominal.validate().map_err(|e| flag_error(&e))?;

    let mut spec = spec;
    let map = loop {
        match vm_map(&paper, &c1, &spec) {
            Ok(map) => break map,
            Err(Error::Infeasible { .. })
                if args.freq_max_rad_s.is_none() && spec.freqs.max_rad_s < MAX_AUTO_FREQ_RAD_S =>
            {
                spec.freqs.max_rad_s *= 2.0;
            }
            Err(Error::Infeasible { reason }) => bail!("--freq-max: {reason}"),
            Err(e) => return Err(flag_error(&e)),
        }
    };

    let ol = OpenLoop::from_plant(&nominal, &c1).context("nominal loop")?;
    let margins = ol
        .margins(&FreqGrid::default())
        .context("nominal margins")?;
    let nominal_unstable_poles = ol
        .stability()
        .context("stability verdict of the nominal loop")?
        .unstable_poles;
    let point = VmMapSpec {
        gain_min: nominal.gain,
        gain_max: nominal.gain,
        gain_points: 1,
        delay_min_s: nominal.delay_s,
        delay_max_s: nominal.delay_s,
        delay_points: 1,
        ..spec
    };
    let nominal_vm_map = vm_map(&paper, &c1, &point)
        .ok()
        .and_then(|m| m.vm(0, 0))
        .unwrap_or(f64::NAN);
    let nearest = (
        nearest_index(map.gains(), nominal.gain),
        nearest_index(map.delays_s(), nominal.delay_s),
    );
    let boundary = check_boundary(&map, &paper, &c1)?;
    Ok(VmMapReport {
        spec,
        map,
        nominal,
        nominal_vm: margins.vector_margin,
        nominal_vm_freq_rad_s: margins.vector_margin_freq_rad_s,
        nominal_vm_map,
        nominal_unstable_poles,
        nearest,
        boundary,
    })
}

fn nearest_index(values: &[f64], x: f64) -> usize {
    values
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - x).abs().total_cmp(&(b.1 - x).abs()))
        .map_or(0, |(k, _)| k)
}

/// Re-checks every point that has a 4-neighbour of the other verdict with the adaptive
/// argument-principle verdict (spread over the available threads).
fn check_boundary(
    map: &VmMap,
    paper: &PlantModel,
    c1: &flexarm_control::DelayTf,
) -> Result<Vec<BoundaryCheck>> {
    let (ng, nd) = (map.gains().len(), map.delays_s().len());
    let stable = |i: usize, j: usize| map.is_stable(i, j) == Some(true);
    let mut points = Vec::new();
    for j in 0..nd {
        for i in 0..ng {
            let s = stable(i, j);
            let differs = (i > 0 && stable(i - 1, j) != s)
                || (i + 1 < ng && stable(i + 1, j) != s)
                || (j > 0 && stable(i, j - 1) != s)
                || (j + 1 < nd && stable(i, j + 1) != s);
            if differs {
                points.push((i, j));
            }
        }
    }
    let threads = std::thread::available_parallelism()
        .map_or(1, std::num::NonZeroUsize::get)
        .clamp(1, 8);
    let chunk = points.len().div_ceil(threads).max(1);
    let results: Vec<Result<Vec<BoundaryCheck>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = points
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    part.iter()
                        .map(|&(i, j)| {
                            let (gain, delay_s) = (map.gains()[i], map.delays_s()[j]);
                            let plant = PlantModel {
                                gain,
                                delay_s,
                                ..paper.clone()
                            };
                            let ol = OpenLoop::from_plant(&plant, c1)?;
                            let verdict = match ol.stability() {
                                Ok(v) => Some(u32::try_from(v.unstable_poles).unwrap_or(u32::MAX)),
                                Err(Error::Numerical { .. }) => None,
                                Err(e) => return Err(e.into()),
                            };
                            Ok(BoundaryCheck {
                                gain,
                                delay_s,
                                map_unstable_poles: map.unstable_poles(i, j).unwrap_or(0),
                                verdict_unstable_poles: verdict,
                            })
                        })
                        .collect()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("boundary check thread panicked")))
            })
            .collect()
    });
    let mut out = Vec::with_capacity(points.len());
    for r in results {
        out.extend(r.context("stability verdict at the boundary")?);
    }
    Ok(out)
}

/// The map as CSV: one line per grid point, delay-major.
#[must_use]
pub fn to_csv(map: &VmMap) -> String {
    let mut out = String::from("gain,delay_s,vm,unstable_poles,stable\n");
    for (j, &td) in map.delays_s().iter().enumerate() {
        for (i, &k) in map.gains().iter().enumerate() {
            let vm = map.vm(i, j).unwrap_or(f64::NAN);
            let u = map.unstable_poles(i, j).unwrap_or(0);
            out.push_str(&format!("{k},{td},{vm},{u},{}\n", u == 0));
        }
    }
    out
}

/// The JSON summary.
#[must_use]
pub fn to_json(args: &VmMapArgs, r: &VmMapReport) -> Value {
    let (ni, nj) = r.nearest;
    let disagree: Vec<Value> = r
        .disagreements()
        .iter()
        .map(|b| {
            json!({"gain": b.gain, "delay_s": b.delay_s, "map_unstable_poles": b.map_unstable_poles,
                   "verdict_unstable_poles": b.verdict_unstable_poles})
        })
        .collect();
    let on_axis = r
        .boundary
        .iter()
        .filter(|b| b.verdict_unstable_poles.is_none())
        .count();
    let vm_max = r.map.values().iter().copied().fold(0.0, f64::max);
    json!({
        "controller": args.controller.to_json(!args.ignore_flexible_modes),
        "grid": {
            "k_min": r.spec.gain_min, "k_max": r.spec.gain_max, "k_points": r.spec.gain_points,
            "td_min_s": r.spec.delay_min_s, "td_max_s": r.spec.delay_max_s,
            "td_points": r.spec.delay_points,
            "freq_min_rad_s": r.spec.freqs.min_rad_s, "freq_max_rad_s": r.spec.freqs.max_rad_s,
            "freq_points": r.spec.freqs.points,
        },
        "nominal": {
            "gain": r.nominal.gain,
            "delay_s": r.nominal.delay_s,
            "vm": r.nominal_vm,
            "vm_freq_rad_s": r.nominal_vm_freq_rad_s,
            "vm_map_grid": num(r.nominal_vm_map),
            "stable": r.nominal_unstable_poles == 0,
            "unstable_poles": r.nominal_unstable_poles,
            "nearest_grid_point": {
                "gain": r.map.gains()[ni], "delay_s": r.map.delays_s()[nj],
                "vm": num(r.map.vm(ni, nj).unwrap_or(f64::NAN)),
            },
        },
        "points": r.map.values().len(),
        "stable_fraction": r.stable_fraction(),
        "vm_max": vm_max,
        "boundary": {
            "points_checked": r.boundary.len(),
            "agree": r.boundary.len() - disagree.len() - on_axis,
            "on_imaginary_axis": on_axis,
            "disagree": disagree,
        },
        "csv": args.csv.as_ref().map(|p| p.display().to_string()),
        "svg": args.svg.as_ref().map(|p| p.display().to_string()),
    })
}

fn print_table(args: &VmMapArgs, r: &VmMapReport) {
    let c = &args.controller;
    println!(
        "VM map  controller K̂ = {}, T̂d = {} s, a = {}, e = {}, f = {}, ωd = {} rad/s, R̂0: {}",
        c.gain_hat,
        c.delay_hat_s,
        c.a,
        c.e,
        c.f,
        c.disturbance_freq_rad_s,
        if args.ignore_flexible_modes {
            "ignored"
        } else {
            "paper's modes"
        }
    );
    println!(
        "  grid    K ∈ [{}, {}] × {}, Td ∈ [{}, {}] s × {}, {} frequencies in [{}, {}] rad/s",
        r.spec.gain_min,
        r.spec.gain_max,
        r.spec.gain_points,
        r.spec.delay_min_s,
        r.spec.delay_max_s,
        r.spec.delay_points,
        r.spec.freqs.points,
        r.spec.freqs.min_rad_s,
        r.spec.freqs.max_rad_s
    );
    println!(
        "  nominal K = {}, Td = {} s: VM {:.4} at {:.3} rad/s (margins), {:.4} on the map's \
         frequency grid, {}",
        r.nominal.gain,
        r.nominal.delay_s,
        r.nominal_vm,
        r.nominal_vm_freq_rad_s,
        r.nominal_vm_map,
        if r.nominal_unstable_poles == 0 {
            "stable".to_string()
        } else {
            format!("UNSTABLE ({} poles)", r.nominal_unstable_poles)
        }
    );
    println!(
        "  stable fraction {:.4} of {} points",
        r.stable_fraction(),
        r.map.values().len()
    );
    let d = r.disagreements();
    println!(
        "  boundary: {} points next to it re-checked by the stability verdict, {} disagree",
        r.boundary.len(),
        d.len()
    );
    for b in d {
        println!(
            "    K = {}, Td = {} s: map {} unstable poles, verdict {:?}",
            b.gain, b.delay_s, b.map_unstable_poles, b.verdict_unstable_poles
        );
    }
}

/// The heat map: VM colour scale, unstable region in grey, contours at 0.2/0.4/0.6 and the
/// stability boundary (from the verdicts), the nominal point.
///
/// # Errors
/// A figure that cannot be drawn (a degenerate grid axis of one point is widened).
pub fn to_svg(args: &VmMapArgs, r: &VmMapReport) -> Result<String> {
    let (gains, delays) = (r.map.gains(), r.map.delays_s());
    let widen = |v: &[f64], pad: f64| {
        let (lo, hi) = (v[0], v[v.len() - 1]);
        if hi > lo {
            let step = if v.len() > 1 {
                (hi - lo) / (v.len() - 1) as f64
            } else {
                0.0
            };
            (lo - 0.5 * step, hi + 0.5 * step)
        } else {
            (lo - pad, hi + pad)
        }
    };
    let (x0, x1) = widen(gains, 0.5);
    let (y0, y1) = widen(delays, 0.005);
    let stable_field: Vec<f64> = (0..delays.len())
        .flat_map(|j| (0..gains.len()).map(move |i| (i, j)))
        .map(|(i, j)| {
            if r.map.is_stable(i, j) == Some(true) {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    let mask: Vec<bool> = stable_field.iter().map(|&s| s == 0.0).collect();
    let mut contours: Vec<Contour> = CONTOUR_LEVELS
        .iter()
        .map(|&level| Contour {
            level,
            label: format!("VM = {level}"),
            color: "white".into(),
            width: 1.2,
            dash: (level != 0.4).then(|| "5 3".to_string()),
            field: None,
        })
        .collect();
    contours.push(Contour {
        level: 0.5,
        label: "stability boundary (VM = 0)".into(),
        color: "#d62728".into(),
        width: 2.5,
        dash: None,
        field: Some(stable_field),
    });
    let hm = HeatMap {
        title: format!(
            "Vector margin over plant gain and delay (controller K̂ = {}, T̂d = {} s{})",
            args.controller.gain_hat,
            args.controller.delay_hat_s,
            if args.ignore_flexible_modes {
                ", R̂ε = 1"
            } else {
                ""
            }
        ),
        x: Axis::linear("plant gain K (rad/s² per N·m)", x0, x1),
        y: Axis::linear("plant delay Td (s)", y0, y1),
        xs: gains.to_vec(),
        ys: delays.to_vec(),
        values: r.map.values().to_vec(),
        color_range: (0.0, 1.0),
        color_label: "vector margin min |1 + G(jω)|".into(),
        mask: Some(mask),
        mask_color: "#9e9e9e".into(),
        mask_label: "unstable".into(),
        contours,
        markers: vec![Marker {
            label: format!(
                "nominal K = {}, Td = {} s, VM = {:.3}",
                r.nominal.gain, r.nominal.delay_s, r.nominal_vm
            ),
            x: r.nominal.gain,
            y: r.nominal.delay_s,
            color: "#ff7f0e".into(),
        }],
    };
    Ok(hm.to_svg()?)
}
