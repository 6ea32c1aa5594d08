//! Linear controllers given by the user: a transfer function or a state space, continuous
//! or discrete, in the feedback path, with an optional prefilter and a whole-sample delay.
//!
//! ```text
//! r ─▶ F ─▶(+)─ e ─▶ z^{−d} ─▶ C ─▶ v ─▶ [±limit] ─▶ u        u = sat(C · z^{−d} (F r − y))
//!          −│
//!           y
//! ```
//!
//! [`LtiSpec`] is the **discrete** controller, exactly what runs and what `flexarm export`
//! writes: each block a [`DiscreteBlock`] — a state space `x⁺ = A x + B u, y = C x + D u`
//! (A row-major), or a transfer function in `z⁻¹` realised in transposed direct form II
//! (`den[0] = 1`, O(n) per sample, suited to long FIR-like polynomials) — the delay `d` a
//! ring of past `e`, and the limit a clip of the output (no anti-windup; use the PID for
//! that).
//!
//! [`ContinuousLti`] turns the continuous forms into an [`LtiSpec`]: the rational parts
//! realised in series form ([`super::sections`]) and discretised by exact zero-order hold
//! or by Tustin (the `method`), the delay `delay_s` as `d = delay_s/dt` whole samples. The
//! continuous form is also what the loop analysis sees ([`ContinuousLti::feedback`]: the
//! feedback block with its exact delay `e^{−delay_s·s}`); the prefilter does not enter the
//! loop.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::poly::Poly;
use crate::quasi::{DelayTf, QuasiPoly};
use crate::ss::{DiscreteSs, StateSpace};
use crate::tf::Tf;

use super::sections::realise_series;
use super::{RealTimeController, check_limit, copy_signals, saturate};

/// Names of [`DiscreteLti`]'s internal signals.
pub const LTI_SIGNALS: [&str; 4] = ["r_filtered", "error", "u_unlimited", "u"];

/// Largest order of a block (states or polynomial degree): far above any controller that
/// runs at 1 kHz, and it keeps a dense `A` under 100 MB.
pub const MAX_BLOCK_ORDER: usize = 2_000;

/// One discrete SISO block.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(tag = "form", rename_all = "snake_case"))]
pub enum DiscreteBlock {
    /// `x[k+1] = A x[k] + B u[k]`, `y[k] = C x[k] + D u[k]`.
    StateSpace {
        /// `A`, row-major (n·n).
        a: Vec<f64>,
        /// `B` (n).
        b: Vec<f64>,
        /// `C` (n).
        c: Vec<f64>,
        /// `D`.
        d: f64,
    },
    /// `(num[0] + num[1] z⁻¹ + …)/(1 + den[1] z⁻¹ + …)`, transposed direct form II.
    TransferFunction {
        /// Numerator in ascending powers of `z⁻¹`.
        num: Vec<f64>,
        /// Denominator in ascending powers of `z⁻¹`, `den[0] = 1`.
        den: Vec<f64>,
    },
}

impl DiscreteBlock {
    /// A state-space block from matrices.
    #[must_use]
    pub fn from_ss(a: &DMatrix<f64>, b: &DVector<f64>, c: &DVector<f64>, d: f64) -> Self {
        let n = a.nrows();
        let mut rows = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                rows.push(a[(i, j)]);
            }
        }
        Self::StateSpace {
            a: rows,
            b: b.iter().copied().collect(),
            c: c.iter().copied().collect(),
            d,
        }
    }

    /// The state-space block of a discrete system (its matrices exactly).
    #[must_use]
    pub fn from_discrete_ss(ss: &DiscreteSs) -> Self {
        Self::StateSpace {
            a: ss.ad_row_major().to_vec(),
            b: ss.bd().to_vec(),
            c: ss.cd().to_vec(),
            d: ss.feedthrough(),
        }
    }

    /// The discrete system of a state-space block at `dt_s` (its matrices exactly, state
    /// zero); `what` names the block in errors.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`what`) for a transfer-function block; as
    /// [`Self::validate`].
    pub fn to_discrete_ss(&self, what: &str, dt_s: f64) -> Result<DiscreteSs> {
        self.validate()?;
        match self {
            Self::StateSpace { a, b, c, d } => {
                let n = b.len();
                Ok(DiscreteSs::new(
                    DMatrix::from_row_slice(n, n, a),
                    DVector::from_column_slice(b),
                    DVector::from_column_slice(c),
                    *d,
                    dt_s,
                ))
            }
            Self::TransferFunction { den, .. } => {
                // The value reported: the order of the transfer function given instead.
                let order = den.len().saturating_sub(1);
                Err(Error::invalid(
                    what,
                    order as f64,
                    format!(
                        "a state-space block (form = \"state_space\"), not the z⁻¹ transfer function of order {order} given"
                    ),
                ))
            }
        }
    }

    /// A `z⁻¹` transfer function, normalised so that `den[0] = 1` and padded so that
    /// `num` and `den` have the same length.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`den`) when `den[0]` is zero or a coefficient is not
    /// finite; longer than [`MAX_BLOCK_ORDER`].
    pub fn from_z_inverse(num: &[f64], den: &[f64]) -> Result<Self> {
        let d0 = den.first().copied().unwrap_or(0.0);
        if !(d0.is_finite() && d0 != 0.0) {
            return Err(Error::invalid(
                "den",
                d0,
                "a first coefficient (of z⁰) that is finite and non-zero (a causal controller)",
            ));
        }
        for (name, p) in [("num", num), ("den", den)] {
            if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                return Err(Error::invalid(name, *v, "finite coefficients"));
            }
            if p.len() > MAX_BLOCK_ORDER + 1 {
                return Err(Error::invalid(
                    name,
                    p.len() as f64,
                    format!("at most {} coefficients", MAX_BLOCK_ORDER + 1),
                ));
            }
        }
        if num.is_empty() {
            return Err(Error::invalid("num", 0.0, "at least one coefficient"));
        }
        let len = num.len().max(den.len());
        let mut n: Vec<f64> = num.iter().map(|v| v / d0).collect();
        let mut d: Vec<f64> = den.iter().map(|v| v / d0).collect();
        n.resize(len, 0.0);
        d.resize(len, 0.0);
        d[0] = 1.0;
        Ok(Self::TransferFunction { num: n, den: d })
    }

    /// Number of states (state-space order, or polynomial length − 1).
    #[must_use]
    pub fn order(&self) -> usize {
        match self {
            Self::StateSpace { b, .. } => b.len(),
            Self::TransferFunction { den, .. } => den.len().saturating_sub(1),
        }
    }

    /// The feed-through (`D`, or `num[0]`).
    #[must_use]
    pub fn feedthrough(&self) -> f64 {
        match self {
            Self::StateSpace { d, .. } => *d,
            Self::TransferFunction { num, .. } => num.first().copied().unwrap_or(0.0),
        }
    }

    /// Checks the dimensions and that every number is finite.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the matrix.
    pub fn validate(&self) -> Result<()> {
        let finite = |name: &str, v: &[f64]| match v.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(Error::invalid(name, *x, "finite")),
            None => Ok(()),
        };
        match self {
            Self::StateSpace { a, b, c, d } => {
                let n = b.len();
                if n > MAX_BLOCK_ORDER || a.len() != n * n || c.len() != n {
                    return Err(Error::invalid(
                        "a",
                        a.len() as f64,
                        format!(
                            "n×n entries with b and c of length n ≤ {MAX_BLOCK_ORDER} (b has {n}, c {})",
                            c.len()
                        ),
                    ));
                }
                finite("a", a)?;
                finite("b", b)?;
                finite("c", c)?;
                finite("d", &[*d])
            }
            Self::TransferFunction { num, den } => {
                if num.len() != den.len() || den.first() != Some(&1.0) {
                    return Err(Error::invalid(
                        "den",
                        den.first().copied().unwrap_or(f64::NAN),
                        "den[0] = 1 and num, den of the same length",
                    ));
                }
                finite("num", num)?;
                finite("den", den)
            }
        }
    }

    /// The frequency response at `z = e^{jω dt}`.
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64, dt_s: f64) -> Complex64 {
        let q = Complex64::from_polar(1.0, -freq_rad_s * dt_s); // z⁻¹
        match self {
            Self::TransferFunction { num, den } => {
                let h = |p: &[f64]| {
                    p.iter()
                        .rev()
                        .fold(Complex64::new(0.0, 0.0), |a, &c| a * q + c)
                };
                h(num) / h(den)
            }
            Self::StateSpace { a, b, c, d } => {
                let n = b.len();
                let z = q.inv();
                let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
                    let v = Complex64::new(a[i * n + j], 0.0);
                    if i == j { z - v } else { -v }
                });
                let rhs = DVector::<Complex64>::from_iterator(
                    n,
                    b.iter().map(|&v| Complex64::new(v, 0.0)),
                );
                match m.lu().solve(&rhs) {
                    Some(x) => {
                        c.iter()
                            .zip(x.iter())
                            .map(|(&ci, xi)| xi * ci)
                            .sum::<Complex64>()
                            + *d
                    }
                    None => Complex64::new(f64::INFINITY, 0.0),
                }
            }
        }
    }
}

/// The running state of one [`DiscreteBlock`].
#[derive(Debug, Clone, PartialEq)]
struct Block {
    spec: DiscreteBlock,
    x: Vec<f64>,
    scratch: Vec<f64>,
}

impl Block {
    fn new(spec: DiscreteBlock) -> Self {
        let n = spec.order();
        Self {
            spec,
            x: vec![0.0; n],
            scratch: vec![0.0; n],
        }
    }

    /// One sample: output for input `u`, state advanced (no allocation).
    fn step(&mut self, u: f64) -> f64 {
        match &self.spec {
            DiscreteBlock::StateSpace { a, b, c, d } => {
                let n = self.x.len();
                let mut y = 0.0;
                for (ci, xi) in c.iter().zip(&self.x) {
                    y += ci * xi;
                }
                y += d * u;
                if n > 0 {
                    for ((next, row), bi) in self.scratch.iter_mut().zip(a.chunks_exact(n)).zip(b) {
                        let mut acc = 0.0;
                        for (aij, xj) in row.iter().zip(&self.x) {
                            acc += aij * xj;
                        }
                        *next = acc + bi * u;
                    }
                    std::mem::swap(&mut self.x, &mut self.scratch);
                }
                y
            }
            DiscreteBlock::TransferFunction { num, den } => {
                let n = self.x.len();
                let y = if n > 0 {
                    num[0] * u + self.x[0]
                } else {
                    num[0] * u
                };
                for i in 0..n {
                    let next = if i + 1 < n { self.x[i + 1] } else { 0.0 };
                    self.x[i] = next + num[i + 1] * u - den[i + 1] * y;
                }
                y
            }
        }
    }

    fn reset(&mut self) {
        self.x.iter_mut().for_each(|v| *v = 0.0);
    }
}

/// A discrete linear controller: `u = sat(C · z^{−d} (F r − y))` (see the module docs).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LtiSpec {
    /// Sample time (s).
    pub dt_s: f64,
    /// The prefilter `F` on the reference (none: `F = 1`).
    pub prefilter: Option<DiscreteBlock>,
    /// The feedback block `C`.
    pub feedback: DiscreteBlock,
    /// Whole samples of delay in front of `C`.
    pub delay_samples: usize,
    /// Symmetric output limit (N·m).
    pub torque_limit_nm: Option<f64>,
}

impl LtiSpec {
    /// Checks every block, `dt_s > 0` and the limit.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_positive("dt_s", self.dt_s)?;
        check_limit(self.torque_limit_nm)?;
        if self.delay_samples > 100_000_000 {
            return Err(Error::invalid(
                "delay_s",
                self.delay_samples as f64 * self.dt_s,
                "at most 1e8 samples",
            ));
        }
        if let Some(f) = &self.prefilter {
            f.validate()?;
        }
        self.feedback.validate()
    }

    /// The discrete feedback path `C(e^{jωdt})·e^{−jω d dt}` at `freq_rad_s`.
    #[must_use]
    pub fn feedback_response(&self, freq_rad_s: f64) -> Complex64 {
        self.feedback.freq_response(freq_rad_s, self.dt_s)
            * Complex64::from_polar(1.0, -freq_rad_s * self.dt_s * self.delay_samples as f64)
    }
}

/// The running controller of an [`LtiSpec`].
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteLti {
    spec: LtiSpec,
    prefilter: Option<Block>,
    feedback: Block,
    ring: Vec<f64>,
    head: usize,
    last: [f64; 4],
}

impl DiscreteLti {
    /// The controller, state zero.
    ///
    /// # Errors
    /// As [`LtiSpec::validate`].
    pub fn new(spec: &LtiSpec) -> Result<Self> {
        spec.validate()?;
        Ok(Self {
            prefilter: spec.prefilter.clone().map(Block::new),
            feedback: Block::new(spec.feedback.clone()),
            ring: vec![0.0; spec.delay_samples],
            head: 0,
            spec: spec.clone(),
            last: [0.0; 4],
        })
    }

    /// The discrete specification (what `export` writes).
    #[must_use]
    pub fn spec(&self) -> &LtiSpec {
        &self.spec
    }
}

impl RealTimeController for DiscreteLti {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let rf = match &mut self.prefilter {
            Some(f) => f.step(r),
            None => r,
        };
        let e = rf - y;
        let delayed = if self.ring.is_empty() {
            e
        } else {
            let old = self.ring[self.head];
            self.ring[self.head] = e;
            self.head = (self.head + 1) % self.ring.len();
            old
        };
        let v = self.feedback.step(delayed);
        let u = saturate(v, self.spec.torque_limit_nm);
        self.last = [rf, e, v, u];
        u
    }

    fn reset(&mut self) {
        if let Some(f) = &mut self.prefilter {
            f.reset();
        }
        self.feedback.reset();
        self.ring.iter_mut().for_each(|v| *v = 0.0);
        self.head = 0;
        self.last = [0.0; 4];
    }

    fn dt_s(&self) -> f64 {
        self.spec.dt_s
    }

    fn signal_names(&self) -> &'static [&'static str] {
        &LTI_SIGNALS
    }

    fn signals(&self, out: &mut [f64]) {
        copy_signals(&self.last, out);
    }
}

/// How a continuous block is discretised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Discretisation {
    /// Exact zero-order hold (default).
    #[default]
    Zoh,
    /// Bilinear (Tustin), no pre-warping.
    Tustin,
}

/// A continuous block: a transfer function or a state space.
#[derive(Debug, Clone, PartialEq)]
pub enum ContinuousBlock {
    /// `num(s)/den(s)`.
    Tf(Tf),
    /// `x' = A x + B u`, `y = C x + D u`.
    Ss(StateSpace),
}

impl ContinuousBlock {
    /// The block as a rational function (a state space through its characteristic
    /// polynomial: `C (sI − A)⁻¹ B + D = (det(sI − A + B C) − det(sI − A))/det(sI − A) + D`).
    ///
    /// # Errors
    /// [`Error::Numerical`] when the eigenvalues do not converge.
    pub fn tf(&self) -> Result<Tf> {
        match self {
            Self::Tf(t) => Ok(t.clone()),
            Self::Ss(s) => {
                let den = char_poly(&s.a)?;
                let closed = char_poly(&(&s.a - &s.b * s.c.transpose()))?;
                let num = &(&closed - &den) + &den.scale(s.d);
                Ok(Tf { num, den })
            }
        }
    }

    fn discretise(&self, dt_s: f64, method: Discretisation) -> Result<DiscreteBlock> {
        let ss = match self {
            Self::Tf(t) => realise_series(t)?,
            Self::Ss(s) => s.clone(),
        };
        if ss.order() > MAX_BLOCK_ORDER {
            return Err(Error::invalid(
                "a",
                ss.order() as f64,
                format!("of order ≤ {MAX_BLOCK_ORDER}"),
            ));
        }
        let d = match method {
            Discretisation::Zoh => ss.zoh(dt_s)?,
            Discretisation::Tustin => ss.tustin(dt_s, None)?,
        };
        Ok(DiscreteBlock::from_ss(
            &d.ad(),
            &DVector::from_column_slice(d.bd()),
            &DVector::from_column_slice(d.cd()),
            d.feedthrough(),
        ))
    }
}

/// The characteristic polynomial `det(sI − M)` from the eigenvalues of `M`.
fn char_poly(m: &DMatrix<f64>) -> Result<Poly> {
    if m.nrows() == 0 {
        return Ok(Poly::one());
    }
    let eig = m
        .clone()
        .try_schur(1e-14, 100_000)
        .ok_or_else(|| Error::Numerical {
            what: "eigenvalues of the state matrix".into(),
        })?
        .complex_eigenvalues();
    let roots: Vec<Complex64> = eig.iter().copied().collect();
    Ok(Poly::from_roots(&roots))
}

/// A continuous controller `u = sat(C(s) e^{−delay_s·s} (F(s) r − y))`, to be discretised.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousLti {
    /// The feedback block `C(s)`.
    pub feedback: ContinuousBlock,
    /// The prefilter `F(s)` (none: 1).
    pub prefilter: Option<ContinuousBlock>,
    /// Delay in front of `C` (s), ≥ 0, a whole number of samples at the run's `dt`.
    pub delay_s: f64,
    /// How both blocks are discretised.
    pub method: Discretisation,
    /// Symmetric output limit (N·m).
    pub torque_limit_nm: Option<f64>,
}

impl ContinuousLti {
    /// The feedback path `C(s)·e^{−delay_s·s}` with its exact delay (for the loop analysis).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a negative delay; [`Error::Numerical`] for a state
    /// space whose eigenvalues do not converge.
    pub fn feedback(&self) -> Result<DelayTf> {
        check_non_negative("delay_s", self.delay_s)?;
        let c = self.feedback.tf()?;
        DelayTf::new(
            QuasiPoly::delayed(c.num, self.delay_s)?,
            QuasiPoly::from_poly(c.den),
        )
    }

    /// The discrete controller at `dt_s` (see the module docs).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`delay_s`) for a delay that is not a whole number of
    /// samples; [`Error::Improper`] for an improper block; the discretisation's errors.
    pub fn discretise(&self, dt_s: f64) -> Result<LtiSpec> {
        check_positive("dt_s", dt_s)?;
        check_limit(self.torque_limit_nm)?;
        let delay_samples = crate::samples::whole_samples(self.delay_s, dt_s)
            .map_err(|e| Error::from(e.invalid_parameter("delay_s")))?;
        let spec = LtiSpec {
            dt_s,
            prefilter: self
                .prefilter
                .as_ref()
                .map(|f| f.discretise(dt_s, self.method))
                .transpose()?,
            feedback: self.feedback.discretise(dt_s, self.method)?,
            delay_samples,
            torque_limit_nm: self.torque_limit_nm,
        };
        spec.validate()?;
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direct_form_matches_its_frequency_response_and_impulse() {
        // (0.5 + 0.2 q)/(1 − 0.9 q): impulse response 0.5, 0.65, 0.585, …
        let b = DiscreteBlock::from_z_inverse(&[1.0, 0.4], &[2.0, -1.8]).expect("valid");
        let mut blk = Block::new(b.clone());
        let h: Vec<f64> = (0..4)
            .map(|k| blk.step(if k == 0 { 1.0 } else { 0.0 }))
            .collect();
        let want = [0.5, 0.65, 0.585, 0.5265];
        for (g, w) in h.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{h:?}");
        }
        let dc = b.freq_response(0.0, 0.1);
        assert!((dc.re - 0.7 / 0.1).abs() < 1e-12);
    }

    #[test]
    fn state_space_block_equals_its_transfer_function() {
        let tf = Tf {
            num: Poly::new(vec![6.0, 2.0]),
            den: Poly::new(vec![4.0, 0.4, 1.0]),
        };
        let ss = StateSpace::realise(&tf).expect("proper");
        let back = ContinuousBlock::Ss(ss).tf().expect("eig");
        for w in [0.1, 2.0, 30.0] {
            let (a, b) = (tf.freq_response(w), back.freq_response(w));
            assert!((a - b).norm() < 1e-12 * a.norm(), "{a} vs {b}");
        }
    }

    #[test]
    fn delay_and_prefilter() {
        let c = ContinuousLti {
            feedback: ContinuousBlock::Tf(Tf::constant(2.0)),
            prefilter: Some(ContinuousBlock::Tf(Tf::constant(0.5))),
            delay_s: 0.003,
            method: Discretisation::Zoh,
            torque_limit_nm: None,
        };
        let spec = c.discretise(0.001).expect("whole");
        assert_eq!(spec.delay_samples, 3);
        let mut k = DiscreteLti::new(&spec).expect("valid");
        let u: Vec<f64> = (0..5).map(|_| k.step(1.0, 0.25)).collect();
        assert_eq!(u, vec![0.0, 0.0, 0.0, 0.5, 0.5]);
        assert!(c.discretise(0.0007).is_err());
    }
}
