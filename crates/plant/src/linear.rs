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
mod tests;
