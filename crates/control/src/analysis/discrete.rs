//! The loop of a **discrete** controller on the plant's model, sampled: margins and the
//! stability verdict of the sampled-data loop, exact at the sampling instants.
//!
//! ```text
//! P(s) = K N_R0/(s D_R0) e^{−Td s}  ─ exact ZOH at dt ─▶  Pd(q) = q^{dp} Np(q)/Dp(q)   (q = z⁻¹)
//! C(q) = q^{dc} Nc(q)/Dc(q)           (a z⁻¹ transfer function or a discrete state space)
//! verdict:  analysis::sampled — the closed-loop state matrix (ZOH realisation, delay line,
//!           controller) and its eigenvalues, certified, with the spectral radius
//! margins:  G(s) = P(s) · (1 − e^{−s dt})/(s dt) · C(e^{s dt})   (q^i = e^{−i·dt·s} exact)
//! ```
//!
//! The margins are those of `G`, the plant with the hold and the discrete controller's
//! frequency response: the fundamental term of the sampled loop's response (its aliases
//! `P(j(ω + k·2π/dt))` are neglected, far below `|P(jω)|` for a plant that rolls off).
//!
//! The plant's delay must be a whole number of samples (as the simulated plant's are), so
//! `Pd` is the exact ZOH equivalent of `P`. `L(e^{jω dt})` is periodic in ω: the margins are
//! searched below the Nyquist frequency `π/dt`. The verdict does not use the expanded
//! polynomials `Np`, `Dp` of [`plant_zoh`] (their coefficients cannot resolve lightly damped
//! poles near `|z| = 1`; see [`super::sampled`]).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::sampled::{DiscreteController, sampled_stability};
use super::{FreqGrid, OpenLoop, Stability};
use crate::error::{Error, Result};
use crate::plant_model::PlantModel;
use crate::poly::Poly;
use crate::quasi::{DelayTf, QuasiPoly};
use crate::realtime::DiscreteBlock;
use crate::realtime::sections::realise_series;
use crate::tf::Tf;

/// A discrete transfer function in `q = z⁻¹`: `q^delay · num(q)/den(q)` (ascending powers).
#[derive(Debug, Clone, PartialEq)]
pub struct QTf {
    /// Numerator, ascending powers of `q`.
    pub num: Vec<f64>,
    /// Denominator, ascending powers of `q`, `den[0] ≠ 0`.
    pub den: Vec<f64>,
    /// Whole samples of delay.
    pub delay_samples: usize,
}

impl QTf {
    /// The `q`-form of a discrete block (a state space through its characteristic
    /// polynomials, `C (zI − A)⁻¹ B + D = (det(zI − A + BC) − det(zI − A))/det(zI − A) + D`).
    ///
    /// # Errors
    /// [`Error::Numerical`] when the eigenvalues do not converge.
    pub fn from_block(block: &DiscreteBlock, delay_samples: usize) -> Result<Self> {
        match block {
            DiscreteBlock::TransferFunction { num, den } => Ok(Self {
                num: num.clone(),
                den: den.clone(),
                delay_samples,
            }),
            DiscreteBlock::StateSpace { a, b, c, d } => {
                let n = b.len();
                let a = DMatrix::from_row_slice(n, n, a);
                let bv = DVector::from_column_slice(b);
                let cv = DVector::from_column_slice(c);
                Self::from_ss(&a, &bv, &cv, *d, delay_samples)
            }
        }
    }

    fn from_ss(
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        c: &DVector<f64>,
        d: f64,
        delay_samples: usize,
    ) -> Result<Self> {
        let n = a.nrows();
        let den = char_poly(a)?;
        let closed = char_poly(&(a - b * c.transpose()))?;
        let num = &(&closed - &den) + &den.scale(d);
        // In z: degree n over degree n; in q multiply by q^n, i.e. reverse.
        let rev = |p: &Poly| {
            let mut v = p.coeffs().to_vec();
            v.resize(n + 1, 0.0);
            v.reverse();
            v
        };
        Ok(Self {
            num: rev(&num),
            den: rev(&den),
            delay_samples,
        })
    }

    /// Value at `q = e^{−jω dt}`.
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64, dt_s: f64) -> Complex64 {
        let q = Complex64::from_polar(1.0, -freq_rad_s * dt_s);
        horner(&self.num, q) / horner(&self.den, q) * q.powu(self.delay_samples as u32)
    }
}

/// `det(xI − M)` from the eigenvalues of `M`.
pub(crate) fn char_poly(m: &DMatrix<f64>) -> Result<Poly> {
    if m.nrows() == 0 {
        return Ok(Poly::one());
    }
    let eig = m
        .clone()
        .try_schur(1e-14, 100_000)
        .ok_or_else(|| Error::Numerical {
            what: "eigenvalues of a state matrix".into(),
        })?
        .complex_eigenvalues();
    let roots: Vec<Complex64> = eig.iter().copied().collect();
    Ok(Poly::from_roots(&roots))
}

fn horner(p: &[f64], q: Complex64) -> Complex64 {
    p.iter()
        .rev()
        .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * q + c)
}

/// The exact ZOH equivalent at `dt_s` of a plant model, in `q`.
///
/// # Errors
/// [`Error::InvalidParameter`] (`delay_s`) when the model's delay is not a whole number of
/// samples; the realisation's errors.
pub fn plant_zoh(plant: &PlantModel, dt_s: f64) -> Result<QTf> {
    plant.validate()?;
    let dp = crate::samples::whole_samples(plant.delay_s, dt_s)
        .map_err(|e| Error::from(e.invalid_parameter("delay_s")))?;
    let r0 = plant.r0();
    let rational = Tf {
        num: r0.num.scale(plant.gain),
        den: &Poly::s() * &r0.den,
    };
    let d = realise_series(&rational)?.zoh(dt_s)?;
    QTf::from_ss(
        &d.ad(),
        &DVector::from_column_slice(d.bd()),
        &DVector::from_column_slice(d.cd()),
        d.feedthrough(),
        dp,
    )
}

/// A `q`-polynomial times `q^shift` as a quasi-polynomial in `s` (`q^i = e^{−i dt s}`).
fn quasi_of(p: &[f64], shift: usize, dt_s: f64) -> Result<QuasiPoly> {
    let terms: Vec<(Poly, f64)> = p
        .iter()
        .enumerate()
        .filter(|(_, c)| **c != 0.0)
        .map(|(i, &c)| (Poly::constant(c), (i + shift) as f64 * dt_s))
        .collect();
    if terms.is_empty() {
        return Ok(QuasiPoly::zero());
    }
    QuasiPoly::new(terms)
}

/// The sampled loop of a discrete controller on a plant model: the open loop (for the
/// margins and the figures), the margin seeds below Nyquist, and the stability verdict
/// ([`super::sampled_stability`] on the controller realised from its `q`-form).
///
/// # Errors
/// As [`plant_zoh`] and [`super::sampled_stability`]; [`Error::Singular`] for an
/// identically zero loop.
pub fn discrete_loop(
    plant: &PlantModel,
    controller: &QTf,
    dt_s: f64,
) -> Result<(OpenLoop, FreqGrid, Stability)> {
    let realised =
        DiscreteController::from_q_tf(&controller.num, &controller.den, controller.delay_samples)?;
    discrete_loop_with(plant, controller, &realised, dt_s)
}

/// [`discrete_loop`] of a controller block as the scene gives it (a state space keeps its
/// own realisation for the verdict; the margins use its `q`-form).
///
/// # Errors
/// As [`discrete_loop`]; [`QTf::from_block`]'s.
pub fn discrete_block_loop(
    plant: &PlantModel,
    block: &DiscreteBlock,
    delay_samples: usize,
    dt_s: f64,
) -> Result<(OpenLoop, FreqGrid, Stability)> {
    let q = QTf::from_block(block, delay_samples)?;
    let realised = DiscreteController::from_block(block, delay_samples)?;
    discrete_loop_with(plant, &q, &realised, dt_s)
}

fn discrete_loop_with(
    plant: &PlantModel,
    controller: &QTf,
    realised: &DiscreteController,
    dt_s: f64,
) -> Result<(OpenLoop, FreqGrid, Stability)> {
    // The margins' loop: the continuous plant (exact delay), the hold and the controller's
    // z⁻¹ polynomials in factored form (multiplying out Dp·Dc puts two poles at q = 1 in
    // one polynomial, whose value near ω = 0 would drown in rounding).
    let c = DelayTf::new(
        quasi_of(&controller.num, controller.delay_samples, dt_s)?,
        quasi_of(&controller.den, 0, dt_s)?,
    )?;
    let hold = DelayTf::fir_integral(dt_s)?.scale(1.0 / dt_s);
    let open_loop = OpenLoop::new(&(&super::plant_tf(plant)? * &hold) * &c)?;
    let nyquist = std::f64::consts::PI / dt_s;
    let grid = FreqGrid::log(1e-3, (0.999 * nyquist).min(3e3), 60)?;
    let stability = sampled_stability(plant, realised, dt_s)?;
    Ok((open_loop, grid, stability))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrator_with_gain_sampled() {
        // The paper's plant (K = 20, Td = 0.2 s), dt = 1 ms: a small gain is stable, a large
        // one is not.
        let plant = PlantModel::paper();
        for (gain, stable) in [(0.05, true), (2.0, false)] {
            let c = QTf {
                num: vec![gain],
                den: vec![1.0],
                delay_samples: 0,
            };
            let (_, _, s) = discrete_loop(&plant, &c, 1e-3).expect("loop");
            assert_eq!(s.is_stable(), stable, "gain {gain}: {s:?}");
        }
    }
}
