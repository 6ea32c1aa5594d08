//! The vector-margin map over a (K, Td) grid (the paper's Fig. 7).
//!
//! ```text
//! controller C fixed; plant K/s · R0 · e^{-Td s} with K, Td varied
//!   G(jω) = K · A(jω) · e^{-jωTd},   A = (1/s)·R0·C = N1/D      (precomputed per ω)
//!   χ(jω) = D(jω) + K · N1(jω) · e^{-jωTd}                       (closed-loop characteristic)
//!   e^{-jωTd} advanced by recurrence over the (uniform) Td grid: one complex product per ω
//! frequencies: the log grid + seeds beside every zero of D on (or next to) the axis that
//!   the grid does not resolve (module `extrema`: D is the same in every cell)
//! per (K, Td):  |1 + G|² = |χ|² / |D|²  → the sampled minimum
//!               winding of the χ samples (ω = 0, grid…, ω_end) by counting signed crossings
//!               of the negative real axis, plus the analytic tail beyond ω_end
//!               → unstable poles = n/2 − Δarg/π;  VM := 0 where unstable
//!               stable: every sampled local minimum that may be deeper refined by Brent's
//!               method on the exact |1 + G(jω)| (module `vm_refine`) → VM
//! ```
//! The tail is exact because `ω_end` is checked to lie where the delay-free highest-degree
//! term of `χ` dominates every other term for all `K ≤ K_max` (see `stability`). The sampled
//! winding assumes the grid resolves `χ` below `ω_end` (each step turns `χ` by less than π);
//! the tests check it against the adaptive verdict [`super::rhp_zeros`].

use std::f64::consts::PI;
use std::sync::atomic::{AtomicBool, Ordering};

use num_complex::Complex64;

use super::jw::JwQuasi;
use super::stability::Retarded;
use super::{FreqGrid, OpenLoop, extrema};
use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::plant_model::PlantModel;
use crate::quasi::DelayTf;

/// The (K, Td) grid and the frequencies of a VM map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VmMapSpec {
    /// Smallest plant gain K (> 0; paper: 1).
    pub gain_min: f64,
    /// Largest plant gain K (≥ `gain_min`; paper: 60).
    pub gain_max: f64,
    /// Number of gains, uniformly spaced (≥ 1; paper figure: 200).
    pub gain_points: usize,
    /// Smallest plant delay Td (s, ≥ 0; paper: 0).
    pub delay_min_s: f64,
    /// Largest plant delay Td (s, ≥ `delay_min_s`; paper: 0.55).
    pub delay_max_s: f64,
    /// Number of delays, uniformly spaced (≥ 1; paper figure: 200).
    pub delay_points: usize,
    /// Frequencies of the VM minimum and the winding (paper figure: 2000 points, 1e-3…3e3).
    pub freqs: FreqGrid,
}

impl VmMapSpec {
    /// The paper's Fig. 7: K ∈ [1, 60], Td ∈ [0, 0.55] s, 200 × 200, 2000 frequencies in
    /// `[1e-3, 3e3]` rad/s.
    #[must_use]
    pub fn paper() -> Self {
        Self {
            gain_min: 1.0,
            gain_max: 60.0,
            gain_points: 200,
            delay_min_s: 0.0,
            delay_max_s: 0.55,
            delay_points: 200,
            freqs: FreqGrid {
                min_rad_s: 1e-3,
                max_rad_s: 3e3,
                points: 2000,
            },
        }
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the offending field.
    pub fn validate(&self) -> Result<()> {
        check_positive("gain_min", self.gain_min)?;
        check_positive("gain_max", self.gain_max)?;
        if self.gain_max < self.gain_min {
            return Err(Error::invalid(
                "gain_max",
                self.gain_max,
                format!(">= gain_min = {}", self.gain_min),
            ));
        }
        check_non_negative("delay_min_s", self.delay_min_s)?;
        check_non_negative("delay_max_s", self.delay_max_s)?;
        if self.delay_max_s < self.delay_min_s {
            return Err(Error::invalid(
                "delay_max_s",
                self.delay_max_s,
                format!(">= delay_min_s = {}", self.delay_min_s),
            ));
        }
        if self.gain_points == 0 {
            return Err(Error::invalid("gain_points", 0.0, ">= 1"));
        }
        if self.delay_points == 0 {
            return Err(Error::invalid("delay_points", 0.0, ">= 1"));
        }
        self.freqs.validate()
    }

    /// The gains, increasing.
    #[must_use]
    pub fn gains(&self) -> Vec<f64> {
        linspace(self.gain_min, self.gain_max, self.gain_points)
    }

    /// The delays (s), increasing.
    #[must_use]
    pub fn delays_s(&self) -> Vec<f64> {
        linspace(self.delay_min_s, self.delay_max_s, self.delay_points)
    }
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![a];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

/// A computed VM map. Indices: `i` over gains, `j` over delays.
#[derive(Debug, Clone, PartialEq)]
pub struct VmMap {
    gains: Vec<f64>,
    delays_s: Vec<f64>,
    vm: Vec<f64>,
    unstable_poles: Vec<u32>,
}

impl VmMap {
    /// The plant gains K.
    #[must_use]
    pub fn gains(&self) -> &[f64] {
        &self.gains
    }

    /// The plant delays Td (s).
    #[must_use]
    pub fn delays_s(&self) -> &[f64] {
        &self.delays_s
    }

    fn index(&self, i_gain: usize, j_delay: usize) -> Option<usize> {
        (i_gain < self.gains.len() && j_delay < self.delays_s.len())
            .then_some(j_delay * self.gains.len() + i_gain)
    }

    /// VM at `(gains[i_gain], delays_s[j_delay])` (0 where the loop is unstable); `None` out
    /// of range.
    #[must_use]
    pub fn vm(&self, i_gain: usize, j_delay: usize) -> Option<f64> {
        self.index(i_gain, j_delay).map(|k| self.vm[k])
    }

    /// Number of unstable closed-loop poles at the point; `None` out of range.
    #[must_use]
    pub fn unstable_poles(&self, i_gain: usize, j_delay: usize) -> Option<u32> {
        self.index(i_gain, j_delay).map(|k| self.unstable_poles[k])
    }

    /// Whether the closed loop is stable at the point; `None` out of range.
    #[must_use]
    pub fn is_stable(&self, i_gain: usize, j_delay: usize) -> Option<bool> {
        self.unstable_poles(i_gain, j_delay).map(|u| u == 0)
    }

    /// The VM values, delay-major (`vm[j * gains.len() + i]`).
    #[must_use]
    pub fn values(&self) -> &[f64] {
        &self.vm
    }
}

/// Per-frequency data shared by every map point.
pub(super) struct Precomputed {
    /// `D(jω)` (index 0 is ω = 0).
    pub(super) d: Vec<Complex64>,
    /// `1/|D(jω)|²` (∞ where `D = 0`: `G` infinite there, not a VM minimum).
    pub(super) inv_d2: Vec<f64>,
    /// `N1(jω)`.
    pub(super) n1: Vec<Complex64>,
    /// Frequencies, with 0 prepended.
    pub(super) w: Vec<f64>,
    /// Degree of the principal term of `χ`.
    pub(super) degree: usize,
    /// `Δarg p0` from the last frequency to ∞.
    pub(super) principal_tail: f64,
    /// `p0(jω_end)`.
    pub(super) p0_end: Complex64,
    /// `D`, prepared for the refinement of the minima between the samples.
    pub(super) den: JwQuasi,
    /// `N1`, likewise.
    pub(super) num: JwQuasi,
}

/// The VM map of Fig. 7: the controller is fixed, the plant is `K/s · R0 · e^{-Td s}` with
/// `R0` of `plant` (its own gain and delay are ignored) and `(K, Td)` over the grid of `spec`.
///
/// # Errors
/// [`Error::InvalidParameter`] for an invalid spec or plant model; [`Error::Infeasible`] for a
/// non-retarded loop or when the highest frequency of the spec is below the frequency from
/// which the delay-free term of `χ` provably dominates (extend `spec.freqs.max_rad_s`).
pub fn vm_map(plant: &PlantModel, controller: &DelayTf, spec: &VmMapSpec) -> Result<VmMap> {
    map_with(plant, controller, spec, Kernel::Pruned, None)
}

/// [`vm_map`], looking at `stop` before every row and every [`STOP_POLL_FREQS`]
/// frequencies of a row.
///
/// # Errors
/// As [`vm_map`]; [`Error::Interrupted`] once `stop` is raised.
pub fn vm_map_with_stop(
    plant: &PlantModel,
    controller: &DelayTf,
    spec: &VmMapSpec,
    stop: Option<&AtomicBool>,
) -> Result<VmMap> {
    map_with(plant, controller, spec, Kernel::Pruned, stop)
}

/// How many frequencies of a row are visited between two looks at the stop flag.
pub const STOP_POLL_FREQS: usize = 4096;

/// Whether the stop flag (if any) is raised.
pub(super) fn stopped(stop: Option<&AtomicBool>) -> bool {
    stop.is_some_and(|s| s.load(Ordering::Relaxed))
}

/// [`vm_map`] evaluated directly at every (K, Td, ω): the reference of the pruned kernel
/// (same unstable-pole counts bit for bit, the same VM up to the pruning's 1e-6 relative
/// slack, in practice identical) and the baseline of its benchmark.
///
/// # Errors
/// As [`vm_map`].
pub fn vm_map_direct(plant: &PlantModel, controller: &DelayTf, spec: &VmMapSpec) -> Result<VmMap> {
    map_with(plant, controller, spec, Kernel::Direct, None)
}

/// Which per-row kernel fills the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kernel {
    /// Every (K, ω) evaluated.
    Direct,
    /// Sign events by bisection over K, VM only for stable gains, frequencies skipped where
    /// a lower bound over a block of gains cannot lower the block's minimum.
    Pruned,
}

fn map_with(
    plant: &PlantModel,
    controller: &DelayTf,
    spec: &VmMapSpec,
    kernel: Kernel,
    stop: Option<&AtomicBool>,
) -> Result<VmMap> {
    spec.validate()?;
    let unit = PlantModel {
        gain: 1.0,
        delay_s: 0.0,
        ..plant.clone()
    };
    let a = OpenLoop::from_plant(&unit, controller)?;
    let pre = precompute(a.transfer(), spec)?;
    let gains = spec.gains();
    let delays = spec.delays_s();
    let threads = std::thread::available_parallelism()
        .map_or(1, std::num::NonZeroUsize::get)
        .clamp(1, 8)
        .min(delays.len());
    let rows_per_thread = delays.len().div_ceil(threads);
    let mut vm = vec![0.0; gains.len() * delays.len()];
    let mut unstable = vec![0u32; gains.len() * delays.len()];
    std::thread::scope(|scope| {
        let chunk = rows_per_thread * gains.len();
        for (t, (vm_chunk, un_chunk)) in vm
            .chunks_mut(chunk)
            .zip(unstable.chunks_mut(chunk))
            .enumerate()
        {
            let rows =
                &delays[t * rows_per_thread..(t * rows_per_thread + vm_chunk.len() / gains.len())];
            let pre = &pre;
            let gains = &gains;
            let step_s = if delays.len() > 1 {
                delays[1] - delays[0]
            } else {
                0.0
            };
            scope.spawn(move || match kernel {
                Kernel::Direct => fill_rows(pre, gains, rows, step_s, vm_chunk, un_chunk),
                Kernel::Pruned => {
                    let out = (vm_chunk, un_chunk);
                    super::vm_rows::fill_rows_pruned(pre, gains, rows, step_s, out, stop);
                }
            });
        }
    });
    if stopped(stop) {
        return Err(Error::Interrupted {
            what: "the VM map".into(),
        });
    }
    Ok(VmMap {
        gains,
        delays_s: delays,
        vm,
        unstable_poles: unstable,
    })
}

pub(super) fn precompute(a: &DelayTf, spec: &VmMapSpec) -> Result<Precomputed> {
    let rt = Retarded::new(&a.den)?;
    if a.den.min_delay_s() != 0.0 {
        return Err(Error::Infeasible {
            reason: "VM map: the loop denominator must have a delay-free term".into(),
        });
    }
    let n = rt.principal.degree();
    if let Some(t) = a.num.terms().iter().find(|t| t.poly.degree() >= n) {
        return Err(Error::Infeasible {
            reason: format!(
                "VM map: loop numerator term of degree {} >= {} (the denominator's principal \
                 degree); the closed loop would not be retarded",
                t.poly.degree(),
                n
            ),
        });
    }
    let num_polys: Vec<_> = a.num.terms().iter().map(|t| &t.poly).collect();
    let w_dom = rt.dominance_freq(&num_polys, spec.gain_max)?;
    let w_end = spec.freqs.max_rad_s;
    if w_dom > w_end {
        return Err(Error::Infeasible {
            reason: format!(
                "VM map: max_rad_s = {w_end} is below {w_dom} rad/s, where the delay-free term \
                 of χ starts to dominate; extend the frequency grid"
            ),
        });
    }
    let (den, num) = (JwQuasi::new(&a.den), JwQuasi::new(&a.num));
    // The grid, and seeds on both sides of every pole of the loop (zero of D) on or next to
    // the axis that the grid does not resolve (module `extrema`): D is the same in every cell.
    let grid = spec.freqs.frequencies();
    let ln_d: Vec<f64> = grid.iter().map(|&x| den.eval(x).norm().ln()).collect();
    let (zeros, _) = extrema::unresolved_zeros(&|x: f64| den.eval(x).norm().ln(), &grid, &ln_d);
    let seeds = extrema::pole_seeds(&zeros, grid[0], grid[grid.len() - 1]);
    let (grid, _) = extrema::merge(&grid, &grid, &seeds, &seeds);
    let mut w = vec![0.0];
    w.extend(grid);
    let d: Vec<Complex64> = w.iter().map(|&x| a.den.freq_response(x)).collect();
    let n1: Vec<Complex64> = w.iter().map(|&x| a.num.freq_response(x)).collect();
    let inv_d2 = d
        .iter()
        .map(|z| {
            let m = z.norm_sqr();
            if m > 0.0 { 1.0 / m } else { f64::INFINITY }
        })
        .collect();
    Ok(Precomputed {
        d,
        inv_d2,
        n1,
        degree: n,
        principal_tail: rt.principal_tail(w_end),
        p0_end: rt.principal.eval(Complex64::new(0.0, w_end)),
        w,
        den,
        num,
    })
}

fn fill_rows(
    pre: &Precomputed,
    gains: &[f64],
    rows: &[f64],
    step_s: f64,
    vm: &mut [f64],
    unstable: &mut [u32],
) {
    let Some(&first) = rows.first() else {
        return;
    };
    let m = pre.w.len();
    // Structure of arrays, so that the per-point loops vectorise.
    let dr: Vec<f64> = pre.d.iter().map(|z| z.re).collect();
    let di: Vec<f64> = pre.d.iter().map(|z| z.im).collect();
    // e^{-jω Td} for the first row, and its per-row multiplier.
    let mut rot: Vec<Complex64> = pre
        .w
        .iter()
        .map(|&w| Complex64::from_polar(1.0, -w * first))
        .collect();
    let step: Vec<Complex64> = pre
        .w
        .iter()
        .map(|&w| Complex64::from_polar(1.0, -w * step_s))
        .collect();
    let (mut br, mut bi) = (vec![0.0; m], vec![0.0; m]);
    let mut row_min = vec![f64::INFINITY; gains.len()];
    let mut row_stable = vec![false; gains.len()];
    for (r, &delay_s) in rows.iter().enumerate() {
        for k in 0..m {
            let b = pre.n1[k] * rot[k];
            br[k] = b.re;
            bi[k] = b.im;
        }
        for (k, &gain) in gains.iter().enumerate() {
            // χ(jω) = D + K·N1·e^{-jωTd} and min |1 + G|² = min |χ|²/|D|²; signed
            // crossings of the negative real axis: +1 for upper → lower half-plane turning
            // counter-clockwise (cross product > 0), −1 for the reverse.
            let (x0, y0) = (dr[0] + gain * br[0], di[0] + gain * bi[0]);
            let mut min_d2 = (x0 * x0 + y0 * y0) * pre.inv_d2[0];
            let (mut xp, mut yp) = (x0, y0);
            let mut crossings: i64 = 0;
            for i in 1..m {
                let (x, y) = (dr[i] + gain * br[i], di[i] + gain * bi[i]);
                let d2 = (x * x + y * y) * pre.inv_d2[i];
                if d2 < min_d2 {
                    min_d2 = d2;
                }
                if (yp >= 0.0) != (y >= 0.0) {
                    let cross = xp * y - yp * x;
                    if yp >= 0.0 && cross > 0.0 {
                        crossings += 1;
                    } else if yp < 0.0 && cross < 0.0 {
                        crossings -= 1;
                    }
                }
                xp = x;
                yp = y;
            }
            let count = unstable_count(pre, (x0, y0), (xp, yp), crossings);
            unstable[r * gains.len() + k] = count;
            row_min[k] = min_d2;
            row_stable[k] = count == 0;
        }
        let row = super::vm_refine::Row {
            delay_s,
            dr: &dr,
            di: &di,
            br: &br,
            bi: &bi,
        };
        let out = &mut vm[r * gains.len()..(r + 1) * gains.len()];
        super::vm_refine::refine_row(pre, gains, &row, &row_stable, &row_min, out);
        for (rot, step) in rot.iter_mut().zip(&step) {
            *rot *= step;
        }
    }
}

/// Unstable poles from the first and last samples of `χ` and the signed crossings of the
/// negative real axis between them: `n/2 − Δarg/π` with the analytic tail beyond `ω_end`.
pub(super) fn unstable_count(
    pre: &Precomputed,
    first: (f64, f64),
    last: (f64, f64),
    crossings: i64,
) -> u32 {
    let z_first = Complex64::new(first.0, first.1);
    let z_last = Complex64::new(last.0, last.1);
    let delta = z_last.arg() - z_first.arg() + 2.0 * PI * crossings as f64 + pre.principal_tail
        - (z_last / pre.p0_end).arg();
    (pre.degree as f64 / 2.0 - delta / PI).round().max(0.0) as u32
}
