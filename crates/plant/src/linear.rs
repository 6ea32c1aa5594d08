//! The analytic linear model of the arm, linearised about the straight configuration.
//!
//! ```text
//! ArmParams ──chain_matrices──▶ M, C, K  (coordinates q = [θ_hub, φ_1 … φ_n], relative joint angles)
//!     │            M q̈ + C q̇ + K q = e0 τ,   y = q̇_0 (hub rate)
//!     │
//!     ├─ free eigenproblem (hub free, hub dof condensed)   → resonances  (ωk, ζk)
//!     ├─ clamped eigenproblem (hub row/column removed)      → anti-resonances (ω̃k, ζ̃k)
//!     │      G(s) = [M⁻¹]₀₀ · Π(s² + 2ζ̃ω̃ s + ω̃²) / (s · Π(s² + 2ζω s + ω²))
//!     │
//!     └─ LinearModel: motor · G(s) · e^{-Td s}
//!            ├─ nominal_model()   → flexarm_control::PlantModel (K, Td, motor pair, modes)
//!            ├─ freq_response(ω)  exact (complex solve, exact delay)
//!            └─ state_space()     motor + chain → StateSpace::zoh → DiscreteSs (the twin)
//! ```
//! The mass matrix is `Tᵀ M_abs T` with `T` the map from relative to absolute angles and
//! `M_abs` the kinetic energy of the hub and the rigid segments in absolute angles at the
//! straight configuration; `K = diag(0, k1 … kn)`, `C = diag(c_hub, c1 … cn)`.

use flexarm_control::{FlexMode, PolePair, Poly, StateSpace, Tf, plant_model::PlantModel};
use nalgebra::{DMatrix, DVector, Schur};
use num_complex::Complex64;

use crate::error::{Error, Result, check_non_negative};
use crate::params::{ArmParams, DelayParams, MotorParams, PlantParams};

mod simulated;
pub use simulated::SimulatedArm;

/// Mass, damping and stiffness matrices of the chain in relative joint coordinates
/// `q = [θ_hub, φ_1 … φ_n]` (size `n + 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainMatrices {
    /// Mass matrix `M` (kg·m²), symmetric positive definite.
    pub mass: DMatrix<f64>,
    /// Damping matrix `C` (N·m·s/rad), diagonal.
    pub damping: DMatrix<f64>,
    /// Stiffness matrix `K` (N·m/rad), diagonal with `K₀₀ = 0`.
    pub stiffness: DMatrix<f64>,
}

/// The chain matrices of `arm` at the straight configuration.
#[must_use]
pub fn chain_matrices(arm: &ArmParams) -> ChainMatrices {
    let n = arm.segments.len() + 1;
    let mut m_abs = DMatrix::<f64>::zeros(n, n);
    m_abs[(0, 0)] = arm.hub_inertia_kg_m2;
    for (j0, s) in arm.segments.iter().enumerate() {
        let j = j0 + 1;
        // Transverse velocity of the centre of mass: Σ lever_i · α̇_i.
        let mut a = DVector::<f64>::zeros(n);
        a[0] += arm.hub_radius_m;
        for (i, prev) in arm.segments.iter().enumerate().take(j0) {
            a[i + 1] += prev.length_m;
        }
        a[j] += s.com_m;
        m_abs += (&a * a.transpose()) * s.mass_kg;
        m_abs[(j, j)] += s.inertia_kg_m2;
    }
    // α = T q, T lower triangular of ones.
    let t = DMatrix::<f64>::from_fn(n, n, |r, c| if c <= r { 1.0 } else { 0.0 });
    let mass = t.transpose() * m_abs * &t;
    let mut damping = DMatrix::<f64>::zeros(n, n);
    let mut stiffness = DMatrix::<f64>::zeros(n, n);
    damping[(0, 0)] = arm.hub_friction_nms_per_rad;
    for (j0, s) in arm.segments.iter().enumerate() {
        damping[(j0 + 1, j0 + 1)] = s.joint_damping_nms_per_rad;
        stiffness[(j0 + 1, j0 + 1)] = s.joint_stiffness_nm_per_rad;
    }
    ChainMatrices {
        mass,
        damping,
        stiffness,
    }
}

/// The flexible-joint sub-blocks (rows/columns 1..): `(M_rr, M_r0)`.
fn blocks(m: &DMatrix<f64>) -> (DMatrix<f64>, DVector<f64>) {
    let n = m.nrows();
    let m_rr = m.view((1, 1), (n - 1, n - 1)).into_owned();
    let m_r0 = m.view((1, 0), (n - 1, 1)).column(0).into_owned();
    (m_rr, m_r0)
}

/// Mass matrix of the flexible coordinates with the free hub condensed out
/// (`M_rr − M_r0 M_0r / M_00`; exact for the free hub without friction).
fn condensed_mass(m: &DMatrix<f64>) -> DMatrix<f64> {
    let (m_rr, m_r0) = blocks(m);
    &m_rr - (&m_r0 * m_r0.transpose()) / m[(0, 0)]
}

/// Undamped natural frequencies (rad/s, ascending) of the free chain (hub free).
///
/// # Errors
/// [`Error::NotRepresentable`] when the condensed mass matrix is not positive definite
/// (invalid parameters).
pub fn free_undamped_frequencies(arm: &ArmParams) -> Result<Vec<f64>> {
    let cm = chain_matrices(arm);
    let n = cm.mass.nrows();
    let k_rr = cm.stiffness.view((1, 1), (n - 1, n - 1)).into_owned();
    undamped_frequencies(&condensed_mass(&cm.mass), &k_rr)
}

/// Undamped natural frequencies (rad/s, ascending) of `M q̈ + K q = 0`.
fn undamped_frequencies(m: &DMatrix<f64>, k: &DMatrix<f64>) -> Result<Vec<f64>> {
    let chol = m
        .clone()
        .cholesky()
        .ok_or_else(|| Error::NotRepresentable {
            what: "mass matrix is not positive definite".into(),
        })?;
    let l_inv = chol
        .l()
        .try_inverse()
        .ok_or_else(|| Error::NotRepresentable {
            what: "singular Cholesky factor of the mass matrix".into(),
        })?;
    let s = &l_inv * k * l_inv.transpose();
    let s = (&s + s.transpose()) * 0.5;
    let mut w: Vec<f64> = s
        .symmetric_eigenvalues()
        .iter()
        .map(|l| l.max(0.0).sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    Ok(w)
}

/// Eigenvalues of `M s² + C s + K` (via the first-order companion form).
fn quadratic_eigenvalues(
    m: &DMatrix<f64>,
    c: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Result<Vec<Complex64>> {
    let n = m.nrows();
    let m_inv = m
        .clone()
        .try_inverse()
        .ok_or_else(|| Error::NotRepresentable {
            what: "singular mass matrix".into(),
        })?;
    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    a.view_mut((0, n), (n, n))
        .copy_from(&DMatrix::identity(n, n));
    a.view_mut((n, 0), (n, n)).copy_from(&(-&m_inv * k));
    a.view_mut((n, n), (n, n)).copy_from(&(-&m_inv * c));
    eigenvalues(a)
}

fn eigenvalues(a: DMatrix<f64>) -> Result<Vec<Complex64>> {
    let schur = Schur::try_new(a, 1e-15, 100_000).ok_or_else(|| Error::NotRepresentable {
        what: "eigenvalue iteration did not converge".into(),
    })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Groups eigenvalues into second-order pairs `s² + 2ζωs + ω²`, sorted by ω.
///
/// Complex conjugates form one pair each. Real roots (overdamped modes, ζ ≥ 1) are paired
/// greedily so that their products match the undamped frequencies `undamped` (rad/s) left
/// over by the complex pairs, highest first (exact for stiffness-proportional damping, where
/// `λ1 λ2 = ω²`; without such a reference the pairing of real roots is not unique).
///
/// A real part within [`DAMPING_ROUNDOFF`]` · max|λ|` of zero is round-off and gives a damping
/// of exactly 0: the chain is passive (`C ⪰ 0`), so no root lies right of the imaginary axis,
/// and an undamped chain's roots come out of the eigenvalue iteration with real parts of
/// either sign (the nominal model of an undamped arm had dampings of −0 and −1e-12).
fn pole_pairs(eigs: &[Complex64], undamped: &[f64]) -> Result<Vec<PolePair>> {
    let scale = eigs.iter().map(|e| e.norm()).fold(1.0, f64::max);
    let tol = 1e-9 * scale;
    let tol_re = DAMPING_ROUNDOFF * scale;
    let mut pairs = Vec::new();
    let mut reals = Vec::new();
    let mut targets: Vec<f64> = undamped.to_vec();
    for e in eigs {
        if e.im > tol {
            let w = e.norm();
            pairs.push(PolePair {
                freq_rad_s: w,
                damping: if e.re.abs() <= tol_re { 0.0 } else { -e.re / w },
            });
            // Remove the undamped frequency closest to this mode.
            if let Some((i, _)) = targets
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - w).abs().total_cmp(&(b.1 - w).abs()))
            {
                targets.remove(i);
            }
        } else if e.im.abs() <= tol {
            reals.push(e.re);
        }
    }
    if reals.len() % 2 != 0 {
        return Err(Error::NotRepresentable {
            what: format!(
                "odd number ({}) of real eigenvalues in a mode set",
                reals.len()
            ),
        });
    }
    targets.sort_by(|a, b| b.total_cmp(a));
    while reals.len() >= 2 {
        let target = targets.first().copied().unwrap_or(0.0);
        if !targets.is_empty() {
            targets.remove(0);
        }
        let mut best = (0, 1, f64::INFINITY);
        for i in 0..reals.len() {
            for j in i + 1..reals.len() {
                let w2 = reals[i] * reals[j];
                let cost = if target > 0.0 && w2 > 0.0 {
                    (w2.ln() - 2.0 * target.ln()).abs()
                } else {
                    (w2 - target * target).abs()
                };
                if cost < best.2 {
                    best = (i, j, cost);
                }
            }
        }
        let (r1, r0) = (reals.remove(best.1), reals.remove(best.0));
        let w = (r0 * r1).max(0.0).sqrt();
        pairs.push(PolePair {
            freq_rad_s: w,
            damping: if w > 0.0 { -(r0 + r1) / (2.0 * w) } else { 1.0 },
        });
    }
    pairs.sort_by(|a, b| a.freq_rad_s.total_cmp(&b.freq_rad_s));
    Ok(pairs)
}

/// Relative tolerance under which joint dampings count as stiffness-proportional,
/// `|c_j/k_j − β| ≤ tol · β` (see [`LinearModel::proportional_damping_s`]).
pub const PROPORTIONAL_DAMPING_TOLERANCE: f64 = 1e-9;

/// Relative size (of the largest root magnitude) below which the real part of a chain root is
/// round-off: its damping is then exactly 0 (the chain is passive, `C ⪰ 0`: no root lies right
/// of the imaginary axis, and an undamped chain's roots come out with real parts of either sign).
pub const DAMPING_ROUNDOFF: f64 = 1e-10;

/// Relative tolerance under which an anti-resonance and a resonance of the chain cancel and
/// are left out of the nominal model ([`NominalModes::model_modes`]).
///
/// A mode in which the hub (almost) does not move has the same root with the hub clamped and
/// free: its zero pair and pole pair coincide, and its factor of `R0` is 1 (it cannot be
/// seen from, nor driven by, the hub). Computed, the two agree only to round-off, and in
/// either order (a 5-segment chain gave ω̃5 = 1786.1833046988518 > ω5 = 1786.1833046969332;
/// the paper arm in 20 to 64 equal segments has such high modes too), which no interlaced
/// model can hold. The factors `s² + 2ζ̃ω̃ s + ω̃²` and `s² + 2ζω s + ω²` cancel when their
/// coefficients agree to `tol`, each relative to itself: `|ω̃² − ω²| ≤ tol · max(ω̃², ω²)` and
/// `|2ζ̃ω̃ − 2ζω| ≤ tol · max(2ζ̃ω̃, 2ζω)` (relative to the damping term, not to `ω`: an
/// over-damped pair's `2ζω` is far above `ω`, and a lightly damped pair's far below); the
/// factor left out then differs from 1 by at most about `tol · (1 + 1/(2ζ))`. Gaps of percent (a
/// genuinely non-interlaced, heavily and non-proportionally damped chain) stay in the model
/// and are refused by [`PlantModel::validate`].
pub const CANCELLING_PAIR_TOLERANCE: f64 = 1e-6;

/// Whether the zero pair `z` and the pole pair `p` cancel (see [`CANCELLING_PAIR_TOLERANCE`]):
/// the coefficients `ω²` and `2ζω` of their factors agree to the tolerance, each relative to
/// itself.
fn cancels(z: &PolePair, p: &PolePair) -> bool {
    let (a0z, a0p) = (z.freq_rad_s * z.freq_rad_s, p.freq_rad_s * p.freq_rad_s);
    let (a1z, a1p) = (
        2.0 * z.damping * z.freq_rad_s,
        2.0 * p.damping * p.freq_rad_s,
    );
    (a0z - a0p).abs() <= CANCELLING_PAIR_TOLERANCE * a0z.max(a0p)
        && (a1z - a1p).abs() <= CANCELLING_PAIR_TOLERANCE * a1z.abs().max(a1p.abs())
}

/// The nominal flexible modes of the chain (the paper's `ω̃k, ζ̃k, ωk, ζk`).
#[derive(Debug, Clone, PartialEq)]
pub struct NominalModes {
    /// Resonances (free hub), ascending.
    pub resonances: Vec<PolePair>,
    /// Anti-resonances (hub clamped), ascending.
    pub antiresonances: Vec<PolePair>,
}

impl NominalModes {
    /// The flexible modes of the model `R0`: every anti-resonance that cancels a resonance
    /// (the two factors agree to [`CANCELLING_PAIR_TOLERANCE`]) is left out with it, and the
    /// rest are paired in increasing frequency (the k-th anti-resonance with the k-th
    /// resonance).
    ///
    /// # Errors
    /// [`Error::NotRepresentable`] if the numbers of resonances and anti-resonances differ.
    pub fn model_modes(&self) -> Result<Vec<FlexMode>> {
        if self.resonances.len() != self.antiresonances.len() {
            return Err(Error::NotRepresentable {
                what: "unequal numbers of resonances and anti-resonances".into(),
            });
        }
        let mut used = vec![false; self.resonances.len()];
        let mut zeros = Vec::with_capacity(self.antiresonances.len());
        for z in &self.antiresonances {
            let partner = self
                .resonances
                .iter()
                .enumerate()
                .filter(|&(j, p)| !used[j] && cancels(z, p))
                .min_by(|a, b| {
                    (a.1.freq_rad_s - z.freq_rad_s)
                        .abs()
                        .total_cmp(&(b.1.freq_rad_s - z.freq_rad_s).abs())
                })
                .map(|(j, _)| j);
            match partner {
                Some(j) => used[j] = true,
                None => zeros.push(*z),
            }
        }
        let poles = self
            .resonances
            .iter()
            .zip(&used)
            .filter(|&(_, &u)| !u)
            .map(|(p, _)| p);
        Ok(zeros
            .iter()
            .zip(poles)
            .map(|(a, r)| FlexMode {
                antiresonance_rad_s: a.freq_rad_s,
                antiresonance_damping: a.damping,
                resonance_rad_s: r.freq_rad_s,
                resonance_damping: r.damping,
            })
            .collect())
    }
}

/// The analytic linear model of a plant: motor · arm · delay.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    arm: ArmParams,
    motor: MotorParams,
    delay: DelayParams,
    matrices: ChainMatrices,
}

impl LinearModel {
    /// The linear model of `params` (delays need not be whole samples here).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for invalid arm or motor parameters or negative delays.
    pub fn new(params: &PlantParams) -> Result<Self> {
        params.arm.validate()?;
        params.motor.validate()?;
        check_non_negative("delay.input_delay_s", params.delay.input_delay_s)?;
        check_non_negative("delay.output_delay_s", params.delay.output_delay_s)?;
        Ok(Self {
            arm: params.arm.clone(),
            motor: params.motor,
            delay: params.delay,
            matrices: chain_matrices(&params.arm),
        })
    }

    /// The chain matrices.
    #[must_use]
    pub fn matrices(&self) -> &ChainMatrices {
        &self.matrices
    }

    /// Number of generalised coordinates (`n + 1`).
    #[must_use]
    pub fn dofs(&self) -> usize {
        self.matrices.mass.nrows()
    }

    /// Integrator gain `K = 1 / J_total` (rad/s² per N·m).
    #[must_use]
    pub fn gain(&self) -> f64 {
        1.0 / self.matrices.mass[(0, 0)]
    }

    /// The `β` (s) of stiffness-proportional joint damping `c_j = β k_j` (every joint to a
    /// relative [`PROPORTIONAL_DAMPING_TOLERANCE`]; `β = 0` for an undamped chain), `None`
    /// otherwise.
    #[must_use]
    pub fn proportional_damping_s(&self) -> Option<f64> {
        let ratios: Vec<f64> = self
            .arm
            .segments
            .iter()
            .map(|s| s.joint_damping_nms_per_rad / s.joint_stiffness_nm_per_rad)
            .collect();
        let beta = ratios.iter().copied().fold(0.0, f64::max);
        ratios
            .iter()
            .all(|r| (r - beta).abs() <= PROPORTIONAL_DAMPING_TOLERANCE * beta)
            .then_some(beta)
    }

    /// Resonances (hub free) and anti-resonances (hub clamped) with their dampings.
    ///
    /// With stiffness-proportional joint damping ([`Self::proportional_damping_s`]: the target
    /// and beam forms, and an undamped chain) every mode is `s² + βω² s + ω²` with `ω` from
    /// the undamped problems (exact: `C = βK` decouples); otherwise from the damped quadratic
    /// problems, over-damped modes' real roots grouped by the undamped frequencies.
    ///
    /// # Errors
    /// [`Error::NotRepresentable`] with hub friction (no free rigid-body mode to condense)
    /// or when an eigenvalue iteration fails.
    pub fn nominal_modes(&self) -> Result<NominalModes> {
        if self.arm.hub_friction_nms_per_rad != 0.0 {
            return Err(Error::NotRepresentable {
                what: "nominal modes with hub friction (the integrator becomes a real pole, not part of K/s·R0)".into(),
            });
        }
        let n = self.dofs();
        let c_rr = self
            .matrices
            .damping
            .view((1, 1), (n - 1, n - 1))
            .into_owned();
        let k_rr = self
            .matrices
            .stiffness
            .view((1, 1), (n - 1, n - 1))
            .into_owned();
        let (m_rr, _) = blocks(&self.matrices.mass);
        let m_c = condensed_mass(&self.matrices.mass);
        if let Some(beta_s) = self.proportional_damping_s() {
            // C = βK: the quadratic problem decouples into the undamped modes, each
            // `s² + βω² s + ω²` (ζ = βω/2). The symmetric undamped problems give the
            // frequencies to round-off, with no grouping of real roots (an over-damped chain's
            // slow roots all cluster near −1/β, where grouping them by products is
            // ill-conditioned: a 40-segment chain had a mode off by 0.6 %).
            let pairs = |w: Vec<f64>| -> Vec<PolePair> {
                w.into_iter()
                    .map(|freq_rad_s| PolePair {
                        freq_rad_s,
                        damping: 0.5 * beta_s * freq_rad_s,
                    })
                    .collect()
            };
            return Ok(NominalModes {
                resonances: pairs(undamped_frequencies(&m_c, &k_rr)?),
                antiresonances: pairs(undamped_frequencies(&m_rr, &k_rr)?),
            });
        }
        let free = quadratic_eigenvalues(&m_c, &c_rr, &k_rr)?;
        let clamped = quadratic_eigenvalues(&m_rr, &c_rr, &k_rr)?;
        Ok(NominalModes {
            resonances: pole_pairs(&free, &undamped_frequencies(&m_c, &k_rr)?)?,
            antiresonances: pole_pairs(&clamped, &undamped_frequencies(&m_rr, &k_rr)?)?,
        })
    }

    /// The nominal plant model `K/s · R0(s) · e^{-Td s}` with `Td` = input + output delay and
    /// the modes of [`NominalModes::model_modes`] (a mode whose anti-resonance and resonance
    /// cancel, unobservable from the hub, is left out: the model may have fewer modes than
    /// the chain has segments).
    ///
    /// # Errors
    /// As [`Self::nominal_modes`]; [`Error::NotRepresentable`] if the numbers of resonances
    /// and anti-resonances differ.
    pub fn nominal_model(&self) -> Result<PlantModel> {
        let modes = self.nominal_modes()?.model_modes()?;
        Ok(PlantModel {
            gain: self.gain(),
            delay_s: self.delay.total_s(),
            motor: PolePair {
                freq_rad_s: self.motor.freq_rad_s,
                damping: self.motor.damping,
            },
            modes,
        })
    }

    /// Torque → hub rate of the arm alone (no motor, no delay), exactly, by a complex solve.
    #[must_use]
    pub fn arm_freq_response(&self, freq_rad_s: f64) -> Complex64 {
        let s = Complex64::new(0.0, freq_rad_s);
        let m = &self.matrices;
        let z =
            m.mass.map(|v| s * s * v) + m.damping.map(|v| s * v) + m.stiffness.map(Complex64::from);
        let mut rhs = DVector::<Complex64>::zeros(self.dofs());
        rhs[0] = Complex64::new(1.0, 0.0);
        match z.lu().solve(&rhs) {
            Some(x) => s * x[0],
            None => Complex64::new(f64::INFINITY, 0.0),
        }
    }

    /// The motor `ω0² / (s² + 2ζ0ω0 s + ω0²)` at `jω`.
    #[must_use]
    pub fn motor_freq_response(&self, freq_rad_s: f64) -> Complex64 {
        let s = Complex64::new(0.0, freq_rad_s);
        let w0 = self.motor.freq_rad_s;
        w0 * w0 / (s * s + 2.0 * self.motor.damping * w0 * s + w0 * w0)
    }

    /// Command → hub rate without the delay (motor · arm).
    #[must_use]
    pub fn delay_free_freq_response(&self, freq_rad_s: f64) -> Complex64 {
        self.motor_freq_response(freq_rad_s) * self.arm_freq_response(freq_rad_s)
    }

    /// Command → hub rate with the exact delay `e^{-jω Td}`.
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64) -> Complex64 {
        self.delay_free_freq_response(freq_rad_s)
            * Complex64::from_polar(1.0, -freq_rad_s * self.delay.total_s())
    }

    /// Torque → hub rate of the arm as a rational transfer function (with hub friction too).
    ///
    /// # Errors
    /// [`Error::NotRepresentable`] when an eigenvalue iteration fails.
    pub fn arm_transfer_function(&self) -> Result<Tf> {
        let n = self.dofs();
        let m = &self.matrices;
        let c_rr = m.damping.view((1, 1), (n - 1, n - 1)).into_owned();
        let k_rr = m.stiffness.view((1, 1), (n - 1, n - 1)).into_owned();
        let (m_rr, _) = blocks(&m.mass);
        let zeros = quadratic_eigenvalues(&m_rr, &c_rr, &k_rr)?;
        let m_inv = m
            .mass
            .clone()
            .try_inverse()
            .ok_or_else(|| Error::NotRepresentable {
                what: "singular mass matrix".into(),
            })?;
        let hf_gain = m_inv[(0, 0)];
        let den = if self.arm.hub_friction_nms_per_rad == 0.0 {
            let free = quadratic_eigenvalues(&condensed_mass(&m.mass), &c_rr, &k_rr)?;
            &Poly::s() * &Poly::from_roots(&free)
        } else {
            // Velocity-level system: states [φ (n−1), q̇ (n)]; the hub angle does not act.
            let a = self.velocity_state_matrix(&m_inv);
            Poly::from_roots(&eigenvalues(a)?)
        };
        Ok(Tf::new(Poly::from_roots(&zeros).scale(hf_gain), den)?)
    }

    fn velocity_state_matrix(&self, m_inv: &DMatrix<f64>) -> DMatrix<f64> {
        let n = self.dofs();
        let m = &self.matrices;
        let dim = 2 * n - 1;
        let mut a = DMatrix::<f64>::zeros(dim, dim);
        for i in 0..n - 1 {
            a[(i, n - 1 + i + 1)] = 1.0;
        }
        let mk = -m_inv * &m.stiffness;
        let mc = -m_inv * &m.damping;
        for r in 0..n {
            for c in 1..n {
                a[(n - 1 + r, c - 1)] = mk[(r, c)];
            }
            for c in 0..n {
                a[(n - 1 + r, n - 1 + c)] = mc[(r, c)];
            }
        }
        a
    }

    /// Command → hub rate (motor · arm), delay excluded.
    ///
    /// # Errors
    /// As [`Self::arm_transfer_function`].
    pub fn transfer_function(&self) -> Result<Tf> {
        let w0 = self.motor.freq_rad_s;
        let motor = Tf::new(
            Poly::constant(w0 * w0),
            Poly::second_order(w0, self.motor.damping),
        )?;
        Ok(&motor * &self.arm_transfer_function()?)
    }

    /// State-space form of the arm alone: states `[q (n+1), q̇ (n+1)]`, input torque (N·m),
    /// output hub rate.
    ///
    /// # Errors
    /// [`Error::NotRepresentable`] for a singular mass matrix.
    pub fn arm_state_space(&self) -> Result<StateSpace> {
        let n = self.dofs();
        let m = &self.matrices;
        let m_inv = m
            .mass
            .clone()
            .try_inverse()
            .ok_or_else(|| Error::NotRepresentable {
                what: "singular mass matrix".into(),
            })?;
        let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
        a.view_mut((0, n), (n, n))
            .copy_from(&DMatrix::identity(n, n));
        a.view_mut((n, 0), (n, n))
            .copy_from(&(-&m_inv * &m.stiffness));
        a.view_mut((n, n), (n, n))
            .copy_from(&(-&m_inv * &m.damping));
        let mut b = DVector::<f64>::zeros(2 * n);
        for r in 0..n {
            b[n + r] = m_inv[(r, 0)];
        }
        let mut c = DVector::<f64>::zeros(2 * n);
        c[n] = 1.0;
        Ok(StateSpace::new(a, b, c, 0.0)?)
    }

    /// State-space form of motor + arm: states `[x_m, ẋ_m, q (n+1), q̇ (n+1)]` where the
    /// applied torque is `ω0² x_m`; input torque command, output hub rate. See
    /// [`StateLayout`].
    ///
    /// # Errors
    /// As [`Self::arm_state_space`].
    pub fn state_space(&self) -> Result<StateSpace> {
        let arm = self.arm_state_space()?;
        let na = arm.order();
        let w0 = self.motor.freq_rad_s;
        let dim = na + 2;
        let mut a = DMatrix::<f64>::zeros(dim, dim);
        a[(0, 1)] = 1.0;
        a[(1, 0)] = -w0 * w0;
        a[(1, 1)] = -2.0 * self.motor.damping * w0;
        a.view_mut((2, 2), (na, na)).copy_from(&arm.a);
        for r in 0..na {
            a[(2 + r, 0)] = arm.b[r] * w0 * w0;
        }
        let mut b = DVector::<f64>::zeros(dim);
        b[1] = 1.0;
        let mut c = DVector::<f64>::zeros(dim);
        c.rows_mut(2, na).copy_from(&arm.c);
        Ok(StateSpace::new(a, b, c, 0.0)?)
    }

    /// Where the quantities live in the state of [`Self::state_space`].
    #[must_use]
    pub fn state_layout(&self) -> StateLayout {
        let n = self.dofs();
        StateLayout {
            dofs: n,
            motor_gain: self.motor.freq_rad_s * self.motor.freq_rad_s,
        }
    }
}

/// Indexing of the motor + arm state `[x_m, ẋ_m, q (dofs), q̇ (dofs)]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateLayout {
    /// Number of generalised coordinates (`n + 1`).
    pub dofs: usize,
    /// Applied torque = `motor_gain · x_m` (= ω0²).
    pub motor_gain: f64,
}

impl StateLayout {
    /// Index of coordinate `i` (0 = hub angle, `j ≥ 1` = joint `j` angle).
    #[must_use]
    pub fn coord(&self, i: usize) -> usize {
        2 + i
    }

    /// Index of the rate of coordinate `i`.
    #[must_use]
    pub fn rate(&self, i: usize) -> usize {
        2 + self.dofs + i
    }
}

/// `Cd (zI − Ad)⁻¹ Bd + Dd` at `z = e^{jω dt}`: the exact response of a discrete system.
#[must_use]
pub fn discrete_freq_response(sys: &flexarm_control::DiscreteSs, freq_rad_s: f64) -> Complex64 {
    let n = sys.order();
    let z = Complex64::from_polar(1.0, freq_rad_s * sys.dt_s());
    let m = DMatrix::<Complex64>::identity(n, n) * z - sys.ad().map(Complex64::from);
    let b = DVector::from_column_slice(sys.bd()).map(Complex64::from);
    let c = DVector::from_column_slice(sys.cd()).map(Complex64::from);
    match m.lu().solve(&b) {
        Some(x) => c.dot(&x) + sys.feedthrough(),
        None => Complex64::new(f64::INFINITY, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SegmentParams;
    use crate::sizing::{BeamTargets, OneSegmentTargets};

    fn paper() -> PlantParams {
        PlantParams::default()
    }

    #[test]
    fn one_segment_targets_come_out_exactly() {
        let lm = LinearModel::new(&paper()).expect("valid");
        let pm = lm.nominal_model().expect("representable");
        assert!((pm.gain - 20.0).abs() < 1e-10);
        assert!((pm.delay_s - 0.2).abs() < 1e-12);
        let m = pm.modes[0];
        assert!((m.antiresonance_rad_s - 115.0).abs() < 1e-8, "{m:?}");
        assert!((m.resonance_rad_s - 125.0).abs() < 1e-8, "{m:?}");
        assert!((m.resonance_damping - 0.06).abs() < 1e-10, "{m:?}");
        let zt = OneSegmentTargets::paper().antiresonance_damping();
        assert!((m.antiresonance_damping - zt).abs() < 1e-10, "{m:?}");
        assert!((zt - 0.06 * 115.0 / 125.0).abs() < 1e-15);
    }

    #[test]
    fn transfer_function_and_modal_form_and_complex_solve_agree() {
        for arm in [
            ArmParams::default(),
            ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid"),
        ] {
            let p = PlantParams { arm, ..paper() };
            let lm = LinearModel::new(&p).expect("valid");
            let tf = lm.transfer_function().expect("tf");
            let pm = lm.nominal_model().expect("pm");
            for w in [0.5, 3.0, 50.0, 95.0, 115.0, 125.0, 300.0, 1000.0, 3000.0] {
                let exact = lm.delay_free_freq_response(w);
                let a = tf.freq_response(w);
                let b = pm.freq_response(w) * Complex64::from_polar(1.0, w * pm.delay_s);
                assert!(
                    (a - exact).norm() < 1e-7 * exact.norm(),
                    "tf ω={w}: {a} vs {exact}"
                );
                assert!(
                    (b - exact).norm() < 1e-7 * exact.norm(),
                    "pm ω={w}: {b} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn beam_targets_set_first_resonance_and_damping() {
        let arm = ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid");
        assert!((arm.total_inertia_kg_m2() - 0.05).abs() < 1e-12);
        let p = PlantParams { arm, ..paper() };
        let modes = LinearModel::new(&p)
            .expect("valid")
            .nominal_modes()
            .expect("modes");
        assert_eq!(modes.resonances.len(), 4);
        assert!(
            (modes.resonances[0].freq_rad_s - 125.0).abs() < 1e-6,
            "{modes:?}"
        );
        assert!((modes.resonances[0].damping - 0.06).abs() < 1e-8);
        // Stiffness-proportional damping: ζ ∝ ω, interlacing ω̃k < ωk < ω̃k+1.
        let undamped = free_undamped_frequencies(&p.arm).expect("undamped");
        for ((a, r), w) in modes
            .antiresonances
            .iter()
            .zip(&modes.resonances)
            .zip(&undamped)
        {
            assert!(a.freq_rad_s < r.freq_rad_s, "{modes:?}");
            assert!((r.freq_rad_s / w - 1.0).abs() < 1e-6, "{r:?} vs {w}");
            assert!(
                (r.damping / r.freq_rad_s / (0.06 / 125.0) - 1.0).abs() < 1e-6,
                "{r:?}"
            );
        }
    }

    /// The nominal model of a chain keeps every mode, over-damped ones as real pole/zero
    /// pairs (damping ≥ 1), and is a valid model (interlaced).
    #[test]
    fn four_segment_nominal_keeps_overdamped_modes() {
        let arm = ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid");
        let p = PlantParams { arm, ..paper() };
        let pm = LinearModel::new(&p)
            .expect("valid")
            .nominal_model()
            .expect("nominal");
        assert_eq!(pm.modes.len(), 4, "{pm:?}");
        pm.validate().expect("interlaced");
        assert!(
            pm.modes[2].is_overdamped() && pm.modes[3].is_overdamped(),
            "{pm:?}"
        );
        let (slow, fast) = pm.modes[3].resonance().real_roots().expect("real");
        assert!(slow < 0.0 && fast < slow, "{slow} {fast}");
    }

    /// The hub-rate response of the nominal model against the chain's own complex solve
    /// (motor · arm, delay excluded), relative, at frequencies across and between the modes.
    fn model_vs_chain_error(lm: &LinearModel, pm: &PlantModel) -> f64 {
        let mut freqs: Vec<f64> = vec![0.5, 3.0, 50.0, 95.0, 300.0, 1000.0, 3000.0, 1e4];
        for m in &pm.modes {
            freqs.extend([m.antiresonance_rad_s, m.resonance_rad_s]);
        }
        freqs
            .iter()
            .map(|&w| {
                let exact = lm.delay_free_freq_response(w);
                let model = pm.freq_response(w) * Complex64::from_polar(1.0, w * pm.delay_s);
                (model - exact).norm() / exact.norm()
            })
            .fold(0.0, f64::max)
    }

    /// An undamped arm (ζ = 0, every joint damper 0) has dampings of exactly +0 in its
    /// nominal model, not the −0 or −1e-12 of round-off.
    #[test]
    fn undamped_arms_have_exactly_zero_damping() {
        let one = ArmParams::from_one_segment_targets(&OneSegmentTargets {
            resonance_damping: 0.0,
            ..OneSegmentTargets::paper()
        })
        .expect("valid");
        let mut three = ArmParams {
            hub_inertia_kg_m2: 0.0047,
            hub_radius_m: 0.0,
            hub_friction_nms_per_rad: 0.0,
            segments: vec![
                SegmentParams::uniform_rod(0.076, 0.11, 88.1, 0.0),
                SegmentParams::uniform_rod(0.338, 0.34, 8.5, 0.0),
                SegmentParams::uniform_rod(0.199, 0.25, 28.7, 0.0),
            ],
        };
        for (s, inertia) in three.segments.iter_mut().zip([7.7e-5, 3.256e-3, 1.036e-3]) {
            s.inertia_kg_m2 = inertia;
        }
        let beam = ArmParams::from_beam_targets(&BeamTargets {
            first_resonance_damping: 0.0,
            ..BeamTargets::paper_sized(6)
        })
        .expect("valid");
        for arm in [one, three, beam] {
            let p = PlantParams { arm, ..paper() };
            let pm = LinearModel::new(&p)
                .expect("valid")
                .nominal_model()
                .expect("nominal");
            assert!(!pm.modes.is_empty());
            for m in &pm.modes {
                for z in [m.antiresonance_damping, m.resonance_damping] {
                    assert!(z == 0.0 && z.is_sign_positive(), "{pm:?}");
                }
            }
        }
    }

    /// The paper arm in 20, 24, 32, 40 and 64 equal segments: high modes in which the hub does
    /// not move have an anti-resonance and a resonance equal to round-off (in either order);
    /// they are left out, the model is valid and its response is the chain's.
    #[test]
    fn many_segment_targets_give_a_valid_model_of_the_chain() {
        for n in [16, 20, 24, 32, 40, 64] {
            let arm = ArmParams::from_beam_targets(&BeamTargets::paper_sized(n)).expect("valid");
            let p = PlantParams { arm, ..paper() };
            let lm = LinearModel::new(&p).expect("valid");
            let all = lm.nominal_modes().expect("modes");
            let pm = lm.nominal_model().expect("nominal");
            pm.validate()
                .unwrap_or_else(|e| panic!("{n} segments: {e}"));
            let err = model_vs_chain_error(&lm, &pm);
            eprintln!(
                "{n} segments: {} of {} modes kept, model vs chain {err:.1e}",
                pm.modes.len(),
                all.resonances.len()
            );
            assert!(err < 1e-6, "{n} segments: {err}");
        }
    }

    /// The 5-segment physical arm the fuzzer found refused (ω̃5 above ω5 by 1.1e-12
    /// relative): the tie is left out and the model matches the chain.
    #[test]
    fn physical_round_off_tie_is_left_out() {
        let seg = |mass_kg, length_m, com_m, inertia_kg_m2, k: f64| SegmentParams {
            mass_kg,
            length_m,
            com_m,
            inertia_kg_m2,
            joint_stiffness_nm_per_rad: k,
            joint_damping_nms_per_rad: 1e-3 * k,
        };
        let arm = ArmParams {
            hub_inertia_kg_m2: 0.004_746_196_101_420_485,
            hub_radius_m: 0.002_201_195_777_590_076,
            hub_friction_nms_per_rad: 0.0,
            segments: vec![
                seg(
                    0.331_918_670_800_397_5,
                    0.304_258_708_657_628_05,
                    0.304_258_708_657_628_05,
                    0.003_549_816_755_331_472_6,
                    14.441_829_946_986_422,
                ),
                seg(
                    0.083_560_653_686_426_73,
                    0.040_049_491_132_782_65,
                    0.040_049_491_132_782_65,
                    1.128_502_149_931_018_8e-5,
                    7.207_895_964_199_385,
                ),
                seg(
                    0.214_792_309_817_693_43,
                    0.089_399_115_836_307_58,
                    0.5 * 0.089_399_115_836_307_58,
                    0.000_183_295_440_294_856_14,
                    14.805_926_857_076_999,
                ),
                seg(
                    0.200_814_816_880_918_3,
                    0.127_053_155_271_744_04,
                    0.5 * 0.127_053_155_271_744_04,
                    0.000_255_451_435_798_877,
                    96.679_518_873_416_6,
                ),
                seg(
                    0.017_924_127_915_323_242,
                    0.145_300_561_676_723_5,
                    0.5 * 0.145_300_561_676_723_5,
                    3.990_085_327_504_345e-5,
                    211.120_494_325_708_25,
                ),
            ],
        };
        let p = PlantParams { arm, ..paper() };
        let lm = LinearModel::new(&p).expect("valid");
        let pm = lm.nominal_model().expect("nominal");
        pm.validate().expect("interlaced");
        assert_eq!(pm.modes.len(), 3, "{pm:?}");
        let err = model_vs_chain_error(&lm, &pm);
        eprintln!("5-segment repro: model vs chain {err:.1e}");
        assert!(err < 1e-6, "{err}");
    }

    /// The rule itself: a pair equal to 1e-12 is left out whichever is higher; a pair 1 %
    /// apart in the wrong order (not round-off) is kept, and the model refuses it.
    #[test]
    fn only_round_off_ties_are_left_out() {
        let pair = |freq_rad_s, damping| PolePair {
            freq_rad_s,
            damping,
        };
        let low_z = pair(100.0, 0.01);
        let low_p = pair(110.0, 0.011);
        for tie in [1.0 + 1e-12, 1.0 - 1e-12] {
            let modes = NominalModes {
                antiresonances: vec![low_z, pair(1786.0 * tie, 0.2)],
                resonances: vec![low_p, pair(1786.0, 0.2)],
            };
            let kept = modes.model_modes().expect("equal counts");
            assert_eq!(kept.len(), 1, "{kept:?}");
            assert_eq!(kept[0].antiresonance_rad_s, 100.0);
            assert_eq!(kept[0].resonance_rad_s, 110.0);
        }
        let crossed = NominalModes {
            antiresonances: vec![low_z, pair(1786.0 * 1.01, 0.2)],
            resonances: vec![low_p, pair(1786.0, 0.2)],
        };
        let kept = crossed.model_modes().expect("equal counts");
        assert_eq!(kept.len(), 2);
        let pm = PlantModel {
            modes: kept,
            ..PlantModel::paper()
        };
        let e = pm.validate().expect_err("not interlaced");
        assert!(e.to_string().contains("modes[1].resonance_rad_s"), "{e}");
        // Equal frequencies, dampings 0.2 and 0.3: not a cancellation either.
        let damped = NominalModes {
            antiresonances: vec![pair(1786.0, 0.3)],
            resonances: vec![pair(1786.0, 0.2)],
        };
        assert_eq!(damped.model_modes().expect("equal counts").len(), 1);
    }

    #[test]
    fn hub_friction_turns_the_integrator_into_a_pole() {
        let mut p = paper();
        p.arm.hub_friction_nms_per_rad = 0.01;
        let lm = LinearModel::new(&p).expect("valid");
        assert!(matches!(
            lm.nominal_model(),
            Err(Error::NotRepresentable { .. })
        ));
        let tf = lm.transfer_function().expect("tf");
        for w in [0.01, 1.0, 120.0, 500.0] {
            let exact = lm.delay_free_freq_response(w);
            assert!(
                (tf.freq_response(w) - exact).norm() < 1e-7 * exact.norm(),
                "ω={w}"
            );
        }
        // DC gain 1/c_hub.
        assert!((lm.arm_freq_response(1e-6).re - 100.0).abs() < 1e-3);
    }

    #[test]
    fn zoh_of_state_space_matches_continuous_at_low_frequency() {
        let lm = LinearModel::new(&paper()).expect("valid");
        let d = lm.state_space().expect("ss").zoh(1e-3).expect("zoh");
        for w in [0.5, 5.0, 50.0] {
            let hz = discrete_freq_response(&d, w);
            // ZOH ≈ G(jω) e^{-jω dt/2}.
            let want = lm.delay_free_freq_response(w) * Complex64::from_polar(1.0, -w * 5e-4);
            assert!(
                (hz - want).norm() < 2e-3 * want.norm(),
                "ω={w}: {hz} vs {want}"
            );
        }
    }
}
