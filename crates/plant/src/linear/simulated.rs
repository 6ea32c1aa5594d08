//! The modes the *simulated* rapier arm has: its integrator's discrete-time map, as an
//! equivalent continuous model (computed, not fitted).
//!
//! rapier steps the multibody `substeps` times per sample with `h = dt/substeps`. The joint
//! spring is implicit in position (`set_spring`: `K(q + h v⁺)`) and the joint's generalised
//! damping is set to `c − k h` (see [`crate::arm`]), so over one substep, with the hub torque
//! `τ` held over the sample,
//!
//! ```text
//! (M + hC) v⁺ = M v − h K q + h e0 τ          (the k·h of the spring and the −k·h cancel)
//!        q⁺ = q + h v⁺                        symplectic Euler with an implicit damper
//! ```
//! With the hub angle dropped (no stiffness acts on it) the state is `x = [φ (n), v (n+1)]`,
//! `x⁺ = Φ x + Γ τ`, `y = v0⁺` (the hub rate at the end of the step). The continuous system
//! whose zero-order-hold at `h` is `(Φ, Γ)` has poles `s_i = ln(λ_i)/h` and residues
//! `r_i = ρ_i s_i/(λ_i − 1)` (`ρ_i` the residues of `c(zI − Φ)⁻¹Γ`, `r = ρ/h` at `λ = 1`); its
//! zero-order hold at `dt = substeps·h` is then exactly the sampled rapier arm. Its poles
//! give the resonances, the zeros of `Σ r_i Π_{j≠i}(s − s_j)` the anti-resonances, the residue
//! at `s = 0` the gain. For one mode `(ω, ζ)` the resonance comes out lower by
//! ≈ `ζωh/2` relative, halving with each doubling of substeps (−8.95e-4 for the paper arm
//! at 1 ms, 4 substeps).

use flexarm_control::{PolePair, Poly, plant_model::PlantModel};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::{LinearModel, NominalModes, pole_pairs, undamped_frequencies};
use crate::error::{Error, Result, check_positive};
use crate::params::SimParams;

/// The equivalent continuous model of the arm as rapier integrates it.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedArm {
    /// Integrator gain `K` of the discrete arm (equal to `1/J_total`: the rigid mode is exact).
    pub gain: f64,
    /// Resonances and anti-resonances of the discrete arm, as continuous `(ω, ζ)`.
    pub modes: NominalModes,
}

fn not_representable(what: &str) -> Error {
    Error::NotRepresentable { what: what.into() }
}

/// One substep of the integrator: `(Φ, Γ)` on `x = [φ (n), v (n+1)]`, output index of `v0`.
fn substep_map(lm: &LinearModel, h: f64) -> Result<(DMatrix<f64>, DVector<f64>)> {
    let m = &lm.matrices;
    let nq = m.mass.nrows();
    let n = nq - 1;
    let s = (&m.mass + &m.damping * h)
        .try_inverse()
        .ok_or_else(|| not_representable("M + hC is singular"))?;
    let sm = &s * &m.mass;
    let sk = &s * m.stiffness.columns(1, n);
    let se0 = s.column(0).into_owned();
    let dim = n + nq;
    let mut phi = DMatrix::<f64>::zeros(dim, dim);
    let mut gamma = DVector::<f64>::zeros(dim);
    // v⁺ = SM v − h SK φ + h S e0 τ
    for r in 0..nq {
        for c in 0..n {
            phi[(n + r, c)] = -h * sk[(r, c)];
        }
        for c in 0..nq {
            phi[(n + r, n + c)] = sm[(r, c)];
        }
        gamma[n + r] = h * se0[r];
    }
    // φ⁺ = φ + h v⁺[1..]
    for j in 0..n {
        for c in 0..dim {
            phi[(j, c)] = h * phi[(n + 1 + j, c)];
        }
        phi[(j, j)] += 1.0;
        gamma[j] = h * gamma[n + 1 + j];
    }
    Ok((phi, gamma))
}

/// A unit null vector of a (numerically) singular complex matrix.
fn null_vector(a: &DMatrix<Complex64>) -> Result<DVector<Complex64>> {
    let svd = a.clone().svd(false, true);
    let v_t = svd
        .v_t
        .ok_or_else(|| not_representable("SVD without right singular vectors"))?;
    let (i, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .ok_or_else(|| not_representable("empty matrix"))?;
    Ok(v_t.row(i).transpose().map(|z| z.conj()))
}

fn poly_mul_root(p: &[Complex64], root: Complex64) -> Vec<Complex64> {
    // p(s)·(s − root), ascending coefficients.
    let mut out = vec![Complex64::new(0.0, 0.0); p.len() + 1];
    for (k, &c) in p.iter().enumerate() {
        out[k + 1] += c;
        out[k] -= c * root;
    }
    out
}

impl LinearModel {
    /// The arm (torque → hub rate, no drive, no delay) as rapier integrates it at `dt_s` with
    /// `substeps`, as an equivalent continuous model (see the module doc).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for `dt_s ≤ 0` or zero substeps;
    /// [`Error::NotRepresentable`] with hub friction (no integrator), when the step is too
    /// long for the fastest mode (`|Im s| h ≥ π`), or when an eigen-iteration fails.
    pub fn simulated_arm(&self, dt_s: f64, substeps: usize) -> Result<SimulatedArm> {
        check_positive("sim.dt_s", dt_s)?;
        if substeps == 0 {
            return Err(Error::invalid("sim.substeps", 0.0, ">= 1"));
        }
        if self.arm.hub_friction_nms_per_rad != 0.0 {
            return Err(not_representable(
                "simulated modes with hub friction (the integrator becomes a real pole)",
            ));
        }
        let h = dt_s / substeps as f64;
        let (phi, gamma) = substep_map(self, h)?;
        let dim = phi.nrows();
        let n = (dim - 1) / 2;
        let out = n; // index of v0
        let lambdas = super::eigenvalues(phi.clone())?;
        let phi_c = phi.map(Complex64::from);
        let phi_t = phi_c.transpose();
        let gamma_c = gamma.map(Complex64::from);
        let mut poles = Vec::with_capacity(dim);
        let mut residues = Vec::with_capacity(dim);
        for &lam in &lambdas {
            let shift = DMatrix::<Complex64>::identity(dim, dim) * lam;
            let v = null_vector(&(&phi_c - &shift))?;
            let w = null_vector(&(&phi_t - &shift))?;
            let wv = w.dot(&v); // wᵀv (dot does not conjugate)
            if wv.norm() < 1e-12 {
                return Err(not_representable("defective integrator map"));
            }
            let rho = v[out] * w.dot(&gamma_c) / wv;
            let d = lam - 1.0;
            let (s, r) = if d.norm() < 1e-9 {
                (Complex64::new(0.0, 0.0), rho * (1.0 - d / 2.0) / h)
            } else {
                let s = lam.ln() / h;
                (s, rho * s / d)
            };
            if s.im.abs() * h >= std::f64::consts::PI * (1.0 - 1e-9) {
                return Err(not_representable(
                    "a mode rotates by π or more per substep: add substeps",
                ));
            }
            poles.push(s);
            residues.push(r);
        }
        // The rigid mode: the pole nearest the origin.
        let (i0, _) = poles
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
            .ok_or_else(|| not_representable("no poles"))?;
        let gain = residues[i0].re;
        // Numerator Σ r_i Π_{j≠i}(s − s_j).
        let mut num = vec![Complex64::new(0.0, 0.0); dim];
        for (i, &r) in residues.iter().enumerate() {
            let mut p = vec![r];
            for (j, &sj) in poles.iter().enumerate() {
                if j != i {
                    p = poly_mul_root(&p, sj);
                }
            }
            for (acc, c) in num.iter_mut().zip(&p) {
                *acc += c;
            }
        }
        // Relative degree one: drop the (round-off) leading coefficient.
        let scale = num.iter().map(|c| c.norm()).fold(0.0, f64::max);
        let mut coeffs: Vec<f64> = num.iter().map(|c| c.re).collect();
        while coeffs.len() > 2 * n + 1 {
            if let Some(last) = coeffs.last()
                && last.abs() > 1e-6 * scale
            {
                break;
            }
            coeffs.pop();
        }
        let zeros = Poly::new(coeffs)
            .roots()
            .map_err(|e| not_representable(&format!("zeros of the simulated arm: {e}")))?;
        let flex: Vec<Complex64> = poles
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != i0)
            .map(|(_, &s)| s)
            .collect();
        let mm = &self.matrices;
        let nq = mm.mass.nrows();
        let k_rr = mm.stiffness.view((1, 1), (nq - 1, nq - 1)).into_owned();
        let (m_rr, _) = super::blocks(&mm.mass);
        let m_c = super::condensed_mass(&mm.mass);
        Ok(SimulatedArm {
            gain,
            modes: NominalModes {
                resonances: pole_pairs(&flex, &undamped_frequencies(&m_c, &k_rr)?)?,
                antiresonances: pole_pairs(&zeros, &undamped_frequencies(&m_rr, &k_rr)?)?,
            },
        })
    }

    /// The exact sampled frequency response of the rapier plant at the excitation
    /// frequencies `freq_rad_s` (each below π/dt): the drive's mean-torque hand-over
    /// ([`crate::motor`]) times the arm as its integrator steps it (`substeps` substep maps
    /// per sample, the hub rate at the end of the step), times the delay lines
    /// `z^{-(d_in + d_out)}`: what a noise-free experiment on the rapier backend measures,
    /// computed from the matrices, without simulation. In the timing of
    /// [`flexarm_control::Plant::step`] (`y[k]` at the end of the step).
    ///
    /// # Errors
    /// As [`Self::simulated_arm`]; [`Error::InvalidParameter`] for delays that are not whole
    /// samples.
    pub fn simulated_response(
        &self,
        sim: &SimParams,
        freq_rad_s: &[f64],
    ) -> Result<Vec<Complex64>> {
        check_positive("sim.dt_s", sim.dt_s)?;
        if sim.substeps == 0 {
            return Err(Error::invalid("sim.substeps", 0.0, ">= 1"));
        }
        let dt = sim.dt_s;
        let h = dt / sim.substeps as f64;
        let (phi, gamma) = substep_map(self, h)?;
        let dim = phi.nrows();
        let mut phi_dt = DMatrix::<f64>::identity(dim, dim);
        let mut gamma_dt = DVector::<f64>::zeros(dim);
        for _ in 0..sim.substeps {
            gamma_dt = &phi * gamma_dt + &gamma;
            phi_dt = &phi * phi_dt;
        }
        let out = (dim - 1) / 2;
        let motor = crate::motor::Motor::new(&self.motor, dt)?;
        let (d_in, d_out) = self.delay.samples(dt)?;
        let delay = (d_in + d_out) as f64;
        let phi_c = phi_dt.map(Complex64::from);
        let gamma_c = gamma_dt.map(Complex64::from);
        Ok(freq_rad_s
            .iter()
            .map(|&w| {
                let z = Complex64::from_polar(1.0, w * dt);
                let m = DMatrix::<Complex64>::identity(dim, dim) * z - &phi_c;
                let arm = m
                    .lu()
                    .solve(&gamma_c)
                    .map_or(Complex64::new(f64::INFINITY, 0.0), |x| x[out] * z);
                arm * motor.mean_torque_response(w) * Complex64::from_polar(1.0, -w * dt * delay)
            })
            .collect())
    }

    /// The modes the simulated rapier arm has at `dt_s` / `substeps` (see
    /// [`Self::simulated_arm`]): resonances and anti-resonances as equivalent continuous
    /// `(ω, ζ)`.
    ///
    /// # Errors
    /// As [`Self::simulated_arm`].
    pub fn simulated_modes(&self, dt_s: f64, substeps: usize) -> Result<NominalModes> {
        Ok(self.simulated_arm(dt_s, substeps)?.modes)
    }

    /// The plant model of the simulated arm at `sim`: gain and modes of
    /// [`Self::simulated_arm`], the drive pair and the total delay as given. This is what an
    /// identification on the rapier backend should find (up to the drive's mean-torque
    /// hand-over, a magnitude factor `sinc²(ω dt/2)`, see [`crate::motor`]).
    ///
    /// # Errors
    /// As [`Self::simulated_arm`]; [`Error::NotRepresentable`] for unequal numbers of
    /// resonances and anti-resonances. Cancelling pairs are left out as in
    /// [`LinearModel::nominal_model`] ([`NominalModes::model_modes`]).
    pub fn simulated_model(&self, sim: &SimParams) -> Result<PlantModel> {
        let arm = self.simulated_arm(sim.dt_s, sim.substeps)?;
        Ok(PlantModel {
            gain: arm.gain,
            delay_s: self.delay.total_s(),
            motor: PolePair {
                freq_rad_s: self.motor.freq_rad_s,
                damping: self.motor.damping,
            },
            modes: arm.modes.model_modes()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{ArmParams, PlantParams};
    use crate::sizing::BeamTargets;
    use flexarm_control::StateSpace;

    /// The issue's measured shifts of the paper arm's resonance at dt = 1 ms.
    #[test]
    fn paper_arm_resonance_shift_matches_the_measured_halving() {
        let lm = LinearModel::new(&PlantParams::default()).expect("valid");
        let nominal = lm.nominal_modes().expect("modes").resonances[0];
        for (substeps, want) in [
            (1, -3.08e-3),
            (2, -1.71e-3),
            (4, -8.95e-4),
            (8, -4.58e-4),
            (16, -2.32e-4),
        ] {
            let sim = lm.simulated_modes(1e-3, substeps).expect("sim").resonances[0];
            let shift = sim.freq_rad_s / nominal.freq_rad_s - 1.0;
            assert!(
                (shift / want - 1.0).abs() < 5e-3,
                "{substeps} substeps: {shift:e} vs {want:e}"
            );
        }
        let sim = lm.simulated_modes(1e-3, 4).expect("sim").resonances[0];
        let dz = sim.damping / nominal.damping - 1.0;
        assert!((dz / -9.8e-4 - 1.0).abs() < 0.01, "ζ shift {dz:e}");
    }

    /// The zero-order hold at dt of the equivalent continuous arm is the substep map applied
    /// `substeps` times, to round-off.
    #[test]
    fn zoh_of_equivalent_model_is_the_integrator() {
        for (arm, substeps) in [
            (ArmParams::default(), 4),
            (
                ArmParams::from_beam_targets(&BeamTargets::paper_sized(3)).expect("beam"),
                2,
            ),
        ] {
            let p = PlantParams {
                arm,
                ..PlantParams::default()
            };
            let lm = LinearModel::new(&p).expect("valid");
            let dt = 1e-3;
            let h = dt / substeps as f64;
            let (phi, gamma) = substep_map(&lm, h).expect("map");
            let dim = phi.nrows();
            let mut phi_dt = DMatrix::<f64>::identity(dim, dim);
            let mut gamma_dt = DVector::<f64>::zeros(dim);
            for _ in 0..substeps {
                gamma_dt = &phi * gamma_dt + &gamma;
                phi_dt = &phi * phi_dt;
            }
            let out = (dim - 1) / 2;
            let mut c = DVector::<f64>::zeros(dim);
            c[out] = 1.0;
            let arm = lm.simulated_arm(dt, substeps).expect("sim");
            let mut num = Poly::constant(arm.gain);
            let mut den = Poly::s();
            for (a, r) in arm.modes.antiresonances.iter().zip(&arm.modes.resonances) {
                num = &num * &Poly::second_order_normalised(a.freq_rad_s, a.damping);
                den = &den * &Poly::second_order_normalised(r.freq_rad_s, r.damping);
            }
            let tf = flexarm_control::Tf::new(num, den).expect("tf");
            let d = StateSpace::realise(&tf).expect("ss").zoh(dt).expect("zoh");
            for w in [0.5, 30.0, 118.0, 125.0, 400.0, 1500.0] {
                let z = Complex64::from_polar(1.0, w * dt);
                let m = DMatrix::<Complex64>::identity(dim, dim) * z - phi_dt.map(Complex64::from);
                let x = m
                    .lu()
                    .solve(&gamma_dt.map(Complex64::from))
                    .expect("regular");
                // y[k] is v0 after the step: H = z · c (zI − Φ)⁻¹ Γ; the ZOH realisation's
                // output is the state before the step, so compare z·ZOH.
                let want = x[out] * z;
                let got = super::super::discrete_freq_response(&d, w) * z;
                assert!(
                    (got - want).norm() < 1e-7 * want.norm(),
                    "ω = {w}: {got} vs {want}"
                );
            }
        }
    }
}
