//! The vector-margin map (the paper's Fig. 7): the VM of a fixed feedback controller over a
//! grid of plants `K/s · R0 · e^{-Td s}` (gain × delay, the plant family's own `R0`), with
//! every point next to the stability boundary re-checked by the closed-loop stability verdict.
//!
//! ```text
//! VmMapStudy { family (R0, motor), controller C, nominal point, grid } ─ compute
//!   ├ control::analysis::vm_map (grid × frequencies; the highest frequency doubled until
//!   │                            the delay-free term dominates, unless fixed)
//!   ├ the nominal loop: OpenLoop::margins (the VM of the run / `flexarm design`)
//!   └ boundary points (a 4-neighbour of the other verdict): OpenLoop::stability must agree
//! ```

use std::sync::atomic::AtomicBool;

use flexarm_control::analysis::{
    FreqGrid, OpenLoop, VmMap, VmMapSpec, vm_map, vm_map_checked_with_stop,
};
use flexarm_control::{DelayTf, Error as ControlError, PlantModel};

use crate::error::{Error, Result};
use crate::plot::{Axis, Contour, HeatMap, Marker, fmt_sig};

/// Default highest frequency of the map (rad/s), the paper's figure.
pub const DEFAULT_FREQ_MAX_RAD_S: f64 = 3e3;
/// The automatic highest frequency stops growing here (rad/s).
pub const MAX_AUTO_FREQ_RAD_S: f64 = 1e9;
/// VM levels drawn as contour lines.
const CONTOUR_LEVELS: [f64; 3] = [0.2, 0.4, 0.6];

/// What to map.
#[derive(Debug, Clone)]
pub struct VmMapStudy {
    /// The plant family: its motor pair and flexible modes are kept, gain and delay vary.
    pub family: PlantModel,
    /// The nominal plant marked on the map (its VM is the run's).
    pub nominal: PlantModel,
    /// The feedback controller `C(s)` (fixed over the map).
    pub controller: DelayTf,
    /// The grid; with `auto_freq_max` its highest frequency is doubled until the map's
    /// winding tail is exact.
    pub spec: VmMapSpec,
    /// Whether the highest frequency may grow (the user did not fix it).
    pub auto_freq_max: bool,
    /// Title suffix naming the controller in the figure.
    pub label: String,
    /// When set (a signal handler's flag), the map stops early and [`compute`] returns
    /// [`Error::Interrupted`].
    pub stop: Option<&'static AtomicBool>,
}

/// A map cell next to the stability boundary whose verdict was re-checked (the control
/// crate's type: gain and delay, their indices, the map's and the verdict's unstable poles).
pub use flexarm_control::analysis::BoundaryCheck;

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
    /// VM at the nominal point from the map's frequencies (refined as every cell).
    pub nominal_vm_map: f64,
    /// Unstable closed-loop poles of the nominal loop.
    pub nominal_unstable_poles: usize,
    /// Grid point nearest to the nominal point: (i_gain, j_delay).
    pub nearest: (usize, usize),
    /// Every point with a 4-neighbour of the other verdict, re-checked.
    pub boundary: Vec<BoundaryCheck>,
    /// Names the controller in the figure's title.
    pub label: String,
}

impl VmMapReport {
    /// Boundary points where the map and the adaptive verdict disagree.
    #[must_use]
    pub fn disagreements(&self) -> Vec<BoundaryCheck> {
        self.boundary
            .iter()
            .filter(|b| b.disagrees())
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

/// Computes the map, the nominal point and the boundary checks.
///
/// # Errors
/// [`Error::Control`] naming the parameter: an invalid grid or plant, a map whose highest
/// frequency is too low, a failed verdict; [`Error::Interrupted`] once the study's stop
/// flag is raised.
pub fn compute(study: &VmMapStudy) -> Result<VmMapReport> {
    let ctl = |what: &'static str| move |e: ControlError| Error::control(what, e);
    study.spec.validate().map_err(ctl("grid"))?;
    study.nominal.validate().map_err(ctl("nominal plant"))?;
    let c = &study.controller;
    let mut spec = study.spec;
    // The map and the re-check of every boundary cell by the full verdict, in one pass that
    // shares the roots of χ's terms.
    let checked = loop {
        match vm_map_checked_with_stop(&study.family, c, &spec, study.stop) {
            Ok(checked) => break checked,
            Err(ControlError::Interrupted { .. }) => return Err(Error::Interrupted),
            Err(ControlError::Infeasible { .. })
                if study.auto_freq_max && spec.freqs.max_rad_s < MAX_AUTO_FREQ_RAD_S =>
            {
                spec.freqs.max_rad_s *= 2.0;
            }
            Err(e) => return Err(Error::control("VM map (highest frequency)", e)),
        }
    };
    let ol = OpenLoop::from_plant(&study.nominal, c).map_err(ctl("nominal loop"))?;
    let margins = ol
        .margins(&FreqGrid::default())
        .map_err(ctl("nominal margins"))?;
    let nominal_unstable_poles = ol
        .stability()
        .map_err(ctl("stability verdict of the nominal loop"))?
        .unstable_poles;
    let point = VmMapSpec {
        gain_min: study.nominal.gain,
        gain_max: study.nominal.gain,
        gain_points: 1,
        delay_min_s: study.nominal.delay_s,
        delay_max_s: study.nominal.delay_s,
        delay_points: 1,
        ..spec
    };
    let nominal_vm_map = vm_map(&study.nominal, c, &point)
        .ok()
        .and_then(|m| m.vm(0, 0))
        .unwrap_or(f64::NAN);
    let (map, boundary) = (checked.map, checked.boundary);
    let nearest = (
        nearest_index(map.gains(), study.nominal.gain),
        nearest_index(map.delays_s(), study.nominal.delay_s),
    );
    Ok(VmMapReport {
        spec,
        map,
        nominal: study.nominal.clone(),
        nominal_vm: margins.vector_margin,
        nominal_vm_freq_rad_s: margins.vector_margin_freq_rad_s,
        nominal_vm_map,
        nominal_unstable_poles,
        nearest,
        boundary,
        label: study.label.clone(),
    })
}

fn nearest_index(values: &[f64], x: f64) -> usize {
    values
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - x).abs().total_cmp(&(b.1 - x).abs()))
        .map_or(0, |(k, _)| k)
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

/// The heat map: VM colour scale, unstable region in grey, contours at 0.2/0.4/0.6 and the
/// stability boundary (from the verdicts), the nominal point.
///
/// # Errors
/// A figure that cannot be drawn (a degenerate grid axis of one point is widened).
pub fn to_svg(r: &VmMapReport) -> Result<String> {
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
        title: format!("Vector margin over plant gain and delay ({})", r.label),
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
                "nominal K = {}, Td = {} s, VM = {}",
                fmt_sig(r.nominal.gain, 4),
                fmt_sig(r.nominal.delay_s, 4),
                flexarm_scenario::verdict::LoopVerdict::continuous(Some(r.nominal_unstable_poles))
                    .margin_or_note(Some(r.nominal_vm), |v| fmt_sig(v, 3))
            ),
            x: r.nominal.gain,
            y: r.nominal.delay_s,
            color: "#ff7f0e".into(),
        }],
    };
    Ok(hm.to_svg()?)
}
