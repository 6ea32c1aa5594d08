//! `flexarm analyze vm-map`: the vector margin over a (K, Td) grid (the paper's Fig. 7), for
//! the controller the flags describe, over plants with the paper's R0. The study itself is
//! [`flexarm_report::study::vm_map`].
//!
//! ```text
//! flags ─▶ SmithDesign (fixed) ─ C1 ─▶ VmMapStudy { family: paper's R0, nominal: --plant-*, grid }
//!        ─▶ compute ─▶ table | --json, --csv, --svg; exit 1 when a boundary point disagrees
//! ```

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use serde_json::{Value, json};

use flexarm_control::PlantModel;
use flexarm_control::analysis::{FreqGrid, VmMapSpec};
use flexarm_report::study::vm_map::{
    DEFAULT_FREQ_MAX_RAD_S, VmMapReport, VmMapStudy, compute, to_csv, to_svg,
};

use super::{ControllerArgs, flag_error, num, write_file};
use crate::exit::{EXIT_EXPECTATION_FAILED, EXIT_OK};

/// Largest number of gains or delays accepted (memory and time stay bounded).
const MAX_AXIS_POINTS: usize = 2000;
/// Largest number of frequencies accepted.
const MAX_FREQ_POINTS: usize = 200_000;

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

/// Runs `flexarm analyze vm-map`; exit 1 when a boundary point's verdict disagrees.
///
/// # Errors
/// See [`super::run`].
pub fn run(args: &VmMapArgs) -> Result<u8> {
    let study = study(args)?;
    // The map honours the stop flag (a grid within the flags' ranges can take hours); an
    // interrupted map writes nothing.
    let report = match compute(&study) {
        Err(flexarm_report::Error::Interrupted) => {
            bail!("interrupted: the VM map was stopped; nothing was written")
        }
        r => r?,
    };
    if let Some(path) = &args.csv {
        write_file("--csv", path, &to_csv(&report.map))?;
    }
    if let Some(path) = &args.svg {
        write_file("--svg", path, &to_svg(&report)?)?;
    }
    if args.json {
        let mut v = to_json(args, &report);
        v["loop"] = loop_json(&study)?;
        crate::outln!("{}", serde_json::to_string(&v)?);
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

/// Validates the flags and builds the study.
///
/// # Errors
/// A flag out of range, named.
pub fn study(args: &VmMapArgs) -> Result<VmMapStudy> {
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
    let paper = PlantModel::paper();
    let nominal = PlantModel {
        gain: args.plant_gain,
        delay_s: args.plant_delay_s,
        ..paper.clone()
    };
    nominal.validate().map_err(|e| flag_error(&e))?;
    Ok(VmMapStudy {
        family: paper,
        nominal,
        controller: design.c1(),
        spec,
        auto_freq_max: args.freq_max_rad_s.is_none(),
        stop: Some(crate::commands::stop_flag()),
        label: format!(
            "controller K̂ = {}, T̂d = {} s{}",
            args.controller.gain_hat,
            args.controller.delay_hat_s,
            if args.ignore_flexible_modes {
                ", R̂ε = 1"
            } else {
                ""
            }
        ),
    })
}

/// The loop `A = N1/D` of the unit plant (K = 1, Td = 0) with the controller, whose map
/// `χ = D + K·N1·e^{-Td s}` is computed: each term's coefficients (ascending) and delay, so
/// that a peer (`benches/peers/vm_map_numpy.py`) maps the same loop.
///
/// # Errors
/// A loop that cannot be formed.
pub fn loop_json(study: &VmMapStudy) -> Result<Value> {
    let unit = PlantModel {
        gain: 1.0,
        delay_s: 0.0,
        ..study.family.clone()
    };
    let a = flexarm_control::analysis::OpenLoop::from_plant(&unit, &study.controller)
        .map_err(|e| flag_error(&e))?;
    let terms = |q: &flexarm_control::QuasiPoly| -> Value {
        q.terms()
            .iter()
            .map(|t| json!({"coeffs": t.poly.coeffs(), "delay_s": t.delay_s}))
            .collect()
    };
    Ok(json!({"num": terms(&a.transfer().num), "den": terms(&a.transfer().den)}))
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
            "closed_loop_stable": r.nominal_unstable_poles == 0,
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
    crate::outln!(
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
    crate::outln!(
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
    // An unstable nominal loop's VM reads "— (unstable: …)" (flexarm_scenario::verdict).
    let v = flexarm_scenario::verdict::LoopVerdict::continuous(Some(r.nominal_unstable_poles));
    let vm = |x: f64| v.margin_or_note(Some(x), |x| format!("{x:.4}"));
    crate::outln!(
        "  nominal K = {}, Td = {} s: VM {} at {:.3} rad/s (margins), {} on the map's \
         frequency grid, {}",
        r.nominal.gain,
        r.nominal.delay_s,
        vm(r.nominal_vm),
        r.nominal_vm_freq_rad_s,
        vm(r.nominal_vm_map),
        v.verdict_text()
    );
    crate::outln!(
        "  stable fraction {:.4} of {} points",
        r.stable_fraction(),
        r.map.values().len()
    );
    let d = r.disagreements();
    crate::outln!(
        "  boundary: {} points next to it re-checked by the stability verdict, {} disagree",
        r.boundary.len(),
        d.len()
    );
    for b in d {
        crate::outln!(
            "    K = {}, Td = {} s: map {} unstable poles, verdict {:?}",
            b.gain,
            b.delay_s,
            b.map_unstable_poles,
            b.verdict_unstable_poles
        );
    }
}
