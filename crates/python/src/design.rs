//! `design`, `margins`, `stable`: the paper's design and the exact-delay analysis of any
//! rational loop, as `flexarm design` computes them.
//!
//! ```text
//! design(K̂, T̂d, a, e, f, ωd, modes, τ, ε, K, Td) ─ DesignParams ─ SmithDesign::new ─▶ Design
//!   Design.margins()   OpenLoop::from_plant(plant, C1).margins_adaptive(FreqGrid::adaptive())
//!   Design.stability() OpenLoop::stability()   (exact e^{-jωTd}: no Padé)
//! margins(num, den, Td) / stable(num, den, Td): OpenLoop::new(num·e^{-Td s}/den), the same calls
//! ```

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use flexarm_control::analysis::{FreqGrid, Margins, OpenLoop, Stability};
use flexarm_control::design::{DesignParams, Prefilter, R0Hat, SmithDesign};
use flexarm_control::poly::Poly;
use flexarm_control::quasi::{DelayTf, QuasiPoly};
use flexarm_control::{FlexMode, PlantModel};

use crate::{check_finite, guarded};

/// Registers the functions and classes of this module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Design>()?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(margins, m)?)?;
    m.add_function(wrap_pyfunction!(stable, m)?)?;
    Ok(())
}

/// Names the Python argument of a design parameter in its error (as the CLI names its flag).
fn argument_error(e: &flexarm_control::Error) -> String {
    let arg = match e {
        flexarm_control::Error::InvalidParameter { name, .. } => match name.as_str() {
            "gain_hat" => "gain",
            "delay_hat_s" => "delay_s",
            "a" => "a",
            "e" => "e",
            "f" => "f",
            "disturbance_freq_rad_s" => "disturbance_freq_rad_s",
            "epsilon_s" => "epsilon_s",
            "prefilter.tau_s" => "prefilter_tau_s",
            n if n.starts_with("r0_hat.") => "modes",
            _ => "design",
        },
        _ => "design",
    };
    format!("{arg}: {e}")
}

/// A computed design and the plant it is analysed on.
#[pyclass(module = "flexarm._flexarm", frozen)]
pub struct Design {
    design: SmithDesign,
    plant: PlantModel,
}

/// The paper's design (`flexarm design`'s computation): see `flexarm.design`.
#[pyfunction]
#[pyo3(signature = (gain, delay_s, a, e, f, disturbance_freq_rad_s, modes, ignore_modes,
                    prefilter_tau_s, prefilter, epsilon_s, plant_gain, plant_delay_s))]
#[allow(clippy::too_many_arguments)]
fn design(
    py: Python<'_>,
    gain: f64,
    delay_s: f64,
    a: f64,
    e: f64,
    f: f64,
    disturbance_freq_rad_s: f64,
    modes: Option<Vec<[f64; 4]>>,
    ignore_modes: bool,
    prefilter_tau_s: Option<f64>,
    prefilter: bool,
    epsilon_s: f64,
    plant_gain: Option<f64>,
    plant_delay_s: Option<f64>,
) -> PyResult<Design> {
    guarded(py, move || {
        let mut nominal = PlantModel::paper();
        if let Some(modes) = modes {
            nominal.modes = modes
                .iter()
                .map(|m| FlexMode {
                    antiresonance_rad_s: m[0],
                    antiresonance_damping: m[1],
                    resonance_rad_s: m[2],
                    resonance_damping: m[3],
                })
                .collect();
        }
        let r0_hat = (!ignore_modes).then(|| R0Hat::from_model(&nominal));
        if r0_hat.is_some() && epsilon_s <= 0.0 {
            return Err(format!(
                "epsilon_s = {epsilon_s}: must be > 0 when the controller models the flexible \
                 modes (the discrete controller needs a proper approximate inverse)"
            ));
        }
        let prefilter = match (prefilter, prefilter_tau_s) {
            (false, Some(_)) => {
                return Err(
                    "prefilter_tau_s: given with prefilter=False (no prefilter, H = 1); \
                            give one or the other"
                        .into(),
                );
            }
            (false, None) => Prefilter::None,
            (true, Some(tau_s)) => Prefilter::TimeConstant { tau_s },
            (true, None) => Prefilter::Auto,
        };
        let params = DesignParams {
            a,
            e,
            f,
            disturbance_freq_rad_s,
            gain_hat: gain,
            delay_hat_s: delay_s,
            r0_hat,
            epsilon_s,
            prefilter,
        };
        let design = SmithDesign::new(&params).map_err(|e| argument_error(&e))?;
        let plant = PlantModel {
            gain: plant_gain.unwrap_or(gain),
            delay_s: plant_delay_s.unwrap_or(delay_s),
            ..nominal
        };
        plant.validate().map_err(|e| match &e {
            flexarm_control::Error::InvalidParameter { name, .. } if name == "gain" => {
                format!("plant_gain: {e}")
            }
            flexarm_control::Error::InvalidParameter { name, .. } if name == "delay_s" => {
                format!("plant_delay_s: {e}")
            }
            _ => format!("modes: {e}"),
        })?;
        Ok(Design { design, plant })
    })
}

#[pymethods]
impl Design {
    /// `{a, e, f, disturbance_freq_rad_s, gain_hat, delay_hat_s, epsilon_s, b, c, d,
    /// prefilter_tau_s, prefilter_rule, plant_gain, plant_delay_s, models_flexible_modes}`.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.design.summary();
        let out = PyDict::new(py);
        out.set_item("a", s.a)?;
        out.set_item("e", s.e)?;
        out.set_item("f", s.f)?;
        out.set_item("disturbance_freq_rad_s", s.disturbance_freq_rad_s)?;
        out.set_item("gain_hat", self.design.gain_hat())?;
        out.set_item("delay_hat_s", self.design.delay_hat_s())?;
        out.set_item("epsilon_s", s.epsilon_s)?;
        out.set_item("b", s.b)?;
        out.set_item("c", s.c)?;
        out.set_item("d", s.d)?;
        out.set_item("prefilter_tau_s", s.prefilter_tau_s)?;
        out.set_item("prefilter_rule", self.design.prefilter_rule().as_str())?;
        out.set_item("plant_gain", self.plant.gain)?;
        out.set_item("plant_delay_s", self.plant.delay_s)?;
        out.set_item(
            "models_flexible_modes",
            self.design.params().r0_hat.is_some(),
        )?;
        Ok(out)
    }

    /// One transfer function of the design as `(num_terms, den_terms)`, each term
    /// `(descending coefficients, delay_s)`: `q`, `c0`, `c1`, `t0`, `h` (the prefilter),
    /// `r_eps_inv`, `plant` or `loop` (plant · C1, the analysed open loop).
    fn transfer<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let g = match name {
            "q" => DelayTf::from_tf(&self.design.q()),
            "c0" => DelayTf::from_tf(&self.design.c0()),
            "c1" => self.design.c1(),
            "t0" => self.design.t0(),
            "h" => DelayTf::from_tf(&self.design.prefilter()),
            "r_eps_inv" => DelayTf::from_tf(&self.design.r_eps_inv()),
            "plant" => flexarm_control::analysis::plant_tf(&self.plant)
                .map_err(|e| crate::FlexarmError::new_err(format!("plant: {e}")))?,
            "loop" => self.open_loop()?.transfer().clone(),
            other => {
                return Err(crate::FlexarmError::new_err(format!(
                    "transfer function `{other}`: must be one of q, c0, c1, t0, h, r_eps_inv, \
                     plant, loop"
                )));
            }
        };
        delay_tf_terms(py, &g)
    }

    /// Margins of the loop plant · C1 with the exact delay (every crossing).
    fn margins<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let open_loop = self.open_loop()?;
        let m = guarded(py, || compute_margins(&open_loop))?;
        margins_dict(py, &m)
    }

    /// The closed-loop verdict of plant · C1 (exact delay).
    fn stability<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let open_loop = self.open_loop()?;
        let s = guarded(py, || compute_stability(&open_loop))?;
        stability_dict(py, &s)
    }
}

impl Design {
    fn open_loop(&self) -> PyResult<OpenLoop> {
        OpenLoop::from_plant(&self.plant, &self.design.c1())
            .map_err(|e| crate::FlexarmError::new_err(format!("open loop: {e}")))
    }
}

/// The adaptive grid of `flexarm design` (crossings and values to 1e-6 relative of the dense
/// grid's).
fn compute_margins(open_loop: &OpenLoop) -> Result<Margins, String> {
    open_loop
        .margins_adaptive(&FreqGrid::adaptive())
        .map(|(m, _)| m)
        .map_err(|e| format!("margins: {e}"))
}

fn compute_stability(open_loop: &OpenLoop) -> Result<Stability, String> {
    open_loop
        .stability()
        .map_err(|e| format!("stability verdict: {e}"))
}

/// `num(s) e^{-delay_s s} / den(s)` from descending coefficients, checked.
fn rational_loop(num: &[f64], den: &[f64], delay_s: f64) -> Result<OpenLoop, String> {
    check_finite("num", num)?;
    check_finite("den", den)?;
    if !(delay_s.is_finite() && delay_s >= 0.0) {
        return Err(format!("delay_s = {delay_s}: must be finite and >= 0"));
    }
    if den.iter().all(|&c| c == 0.0) {
        return Err("den: is zero (no coefficient is non-zero)".into());
    }
    if num.iter().all(|&c| c == 0.0) {
        return Err("num: is zero (the loop is identically zero)".into());
    }
    let num = Poly::from_descending(num);
    let den = Poly::from_descending(den);
    if num.degree() > den.degree() {
        return Err(format!(
            "num: degree {} > den's degree {}: the loop must be proper",
            num.degree(),
            den.degree()
        ));
    }
    let num = QuasiPoly::delayed(num, delay_s).map_err(|e| format!("delay_s: {e}"))?;
    let g = DelayTf::new(num, QuasiPoly::from_poly(den)).map_err(|e| format!("loop: {e}"))?;
    OpenLoop::new(g).map_err(|e| format!("loop: {e}"))
}

/// Margins of `num e^{-delay_s s}/den` (exact delay): see `flexarm.margins`.
#[pyfunction]
fn margins<'py>(
    py: Python<'py>,
    num: PyReadonlyArray1<'py, f64>,
    den: PyReadonlyArray1<'py, f64>,
    delay_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (num, den) = (num.as_slice()?.to_vec(), den.as_slice()?.to_vec());
    let m = guarded(py, move || {
        let open_loop = rational_loop(&num, &den, delay_s)?;
        compute_margins(&open_loop)
    })?;
    margins_dict(py, &m)
}

/// The closed-loop verdict of `num e^{-delay_s s}/den` (exact delay): see `flexarm.stable`.
#[pyfunction]
fn stable<'py>(
    py: Python<'py>,
    num: PyReadonlyArray1<'py, f64>,
    den: PyReadonlyArray1<'py, f64>,
    delay_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (num, den) = (num.as_slice()?.to_vec(), den.as_slice()?.to_vec());
    let s = guarded(py, move || {
        let open_loop = rational_loop(&num, &den, delay_s)?;
        compute_stability(&open_loop)
    })?;
    stability_dict(py, &s)
}

fn margins_dict<'py>(py: Python<'py>, m: &Margins) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("gm", m.gm())?;
    out.set_item("gm_db", m.gm_db())?;
    out.set_item("gm_freq_rad_s", m.gain_margin.map(|c| c.freq_rad_s))?;
    out.set_item("pm_deg", m.pm_deg())?;
    out.set_item("pm_freq_rad_s", m.phase_margin.map(|c| c.freq_rad_s))?;
    out.set_item("dm_s", m.dm_s())?;
    out.set_item("dm_freq_rad_s", m.delay_margin.map(|c| c.freq_rad_s))?;
    out.set_item("vm", m.vector_margin)?;
    out.set_item("vm_freq_rad_s", m.vector_margin_freq_rad_s)?;
    let gains = PyList::empty(py);
    for c in &m.gain_crossings {
        gains.append((c.freq_rad_s, c.phase_margin_deg, c.delay_margin_s))?;
    }
    out.set_item("gain_crossings", gains)?;
    let phases = PyList::empty(py);
    for c in &m.phase_crossings {
        phases.append((c.freq_rad_s, c.gain_margin))?;
    }
    out.set_item("phase_crossings", phases)?;
    Ok(out)
}

fn stability_dict<'py>(py: Python<'py>, s: &Stability) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("stable", s.is_stable())?;
    out.set_item("unstable_poles", s.unstable_poles)?;
    out.set_item("degree", s.degree)?;
    out.set_item("swept_to_rad_s", s.swept_to_rad_s)?;
    out.set_item("evaluations", s.evaluations)?;
    Ok(out)
}

/// Descending coefficients of a polynomial (the highest power first).
fn descending(p: &Poly) -> Vec<f64> {
    p.coeffs().iter().rev().copied().collect()
}

fn quasi_terms<'py>(py: Python<'py>, q: &QuasiPoly) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for t in q.terms() {
        out.append((PyArray1::from_vec(py, descending(&t.poly)), t.delay_s))?;
    }
    Ok(out)
}

/// `(num_terms, den_terms)` of a transfer function with delays.
pub(crate) fn delay_tf_terms<'py>(py: Python<'py>, g: &DelayTf) -> PyResult<Bound<'py, PyAny>> {
    let pair = (quasi_terms(py, &g.num)?, quasi_terms(py, &g.den)?);
    Ok(pair.into_pyobject(py)?.into_any())
}
