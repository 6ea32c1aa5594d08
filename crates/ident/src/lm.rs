//! A small Levenberg–Marquardt least-squares solver on nalgebra (the workspace's one
//! nalgebra version).
//!
//! ```text
//! x0 ─▶ r(x), J(x) (central differences) ─▶ (JᵀJ + λ·diag JᵀJ) δ = −Jᵀr  (Cholesky)
//!      accept if Σr² decreases (λ ÷ 3) else λ × 4 ─▶ stop on small relative decrease,
//!      small step, small scaled gradient, or when no step can decrease the cost any more
//! ```
//! The residual function writes into a buffer and returns `false` for a point where the
//! model cannot be evaluated (the solver then treats the step as rejected).

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// Stopping rules of [`minimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Most outer iterations. Default `300`.
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than `ftol` relative. Default `1e-13`.
    pub ftol: f64,
    /// Stop when the step is shorter than `xtol·(|x| + xtol)`. Default `1e-11`.
    pub xtol: f64,
    /// Stop when the scaled gradient `max |g_i|/√(A_ii · cost)` is below `gtol`. Default `1e-10`.
    pub gtol: f64,
    /// Initial damping λ. Default `1e-3`.
    pub initial_lambda: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 300,
            ftol: 1e-13,
            xtol: 1e-11,
            gtol: 1e-10,
            initial_lambda: 1e-3,
        }
    }
}

/// The optimum and what the solver saw there.
#[derive(Debug, Clone, PartialEq)]
pub struct LmReport {
    /// Parameters at the optimum.
    pub x: DVector<f64>,
    /// Residual vector at the optimum.
    pub residual: DVector<f64>,
    /// Jacobian of the residual at the optimum.
    pub jacobian: DMatrix<f64>,
    /// `Σ r²` at the optimum.
    pub cost: f64,
    /// Outer iterations used.
    pub iterations: usize,
    /// Residual evaluations used.
    pub evaluations: usize,
}

/// Minimises `Σ r(x)²`.
///
/// `residual(x, r)` fills `r` (of length `m`) and returns `false` where it cannot be
/// evaluated. `fd_step[i]` is the central-difference step of parameter `i`.
///
/// # Errors
/// [`Error::NotConverged`] when the iteration limit is reached or the start point cannot be
/// evaluated; [`Error::Inconsistent`] for mismatched sizes.
pub fn minimize<F>(
    mut residual: F,
    x0: DVector<f64>,
    m: usize,
    fd_step: &DVector<f64>,
    options: &LmOptions,
) -> Result<LmReport>
where
    F: FnMut(&DVector<f64>, &mut DVector<f64>) -> bool,
{
    let n = x0.len();
    if fd_step.len() != n || m < n || n == 0 {
        return Err(Error::Inconsistent {
            what: format!(
                "LM with {n} parameters, {} steps and {m} residuals",
                fd_step.len()
            ),
        });
    }
    let mut evaluations = 0usize;
    let mut x = x0;
    let mut r = DVector::zeros(m);
    evaluations += 1;
    if !residual(&x, &mut r) || !r.iter().all(|v| v.is_finite()) {
        return Err(Error::NotConverged {
            iterations: 0,
            cost: f64::NAN,
            reason: "the residual cannot be evaluated at the start point".into(),
        });
    }
    let mut cost = r.norm_squared();
    let mut lambda = options.initial_lambda;
    let mut jac = DMatrix::zeros(m, n);
    let mut r_plus = DVector::zeros(m);
    let mut r_minus = DVector::zeros(m);
    let mut r_new = DVector::zeros(m);
    if !jacobian(
        &mut residual,
        &x,
        fd_step,
        &mut jac,
        &mut r_plus,
        &mut r_minus,
        &mut evaluations,
    ) {
        return Err(Error::NotConverged {
            iterations: 0,
            cost,
            reason: "the Jacobian cannot be evaluated at the start point".into(),
        });
    }
    for iteration in 1..=options.max_iterations {
        let g = jac.transpose() * &r;
        let a = jac.transpose() * &jac;
        let scaled_grad = (0..n)
            .map(|i| g[i].abs() / (a[(i, i)] * cost).sqrt().max(f64::MIN_POSITIVE))
            .fold(0.0f64, f64::max);
        if cost == 0.0 || scaled_grad < options.gtol {
            return Ok(report(x, r, jac, cost, iteration - 1, evaluations));
        }
        let mut accepted = false;
        let mut done = false;
        while lambda < 1e16 {
            let mut mat = a.clone();
            for i in 0..n {
                mat[(i, i)] += lambda * a[(i, i)].max(1e-300);
            }
            let Some(chol) = mat.cholesky() else {
                lambda *= 4.0;
                continue;
            };
            let delta = -chol.solve(&g);
            let x_new = &x + &delta;
            evaluations += 1;
            if residual(&x_new, &mut r_new) && r_new.iter().all(|v| v.is_finite()) {
                let c_new = r_new.norm_squared();
                if c_new < cost {
                    let rel = (cost - c_new) / cost;
                    let small_step = delta.norm() <= options.xtol * (x.norm() + options.xtol);
                    x = x_new;
                    std::mem::swap(&mut r, &mut r_new);
                    cost = c_new;
                    lambda = (lambda / 3.0).max(1e-12);
                    accepted = true;
                    done = rel < options.ftol || small_step;
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !accepted {
            // No step lowers the cost, not even a tiny gradient step: a numerical minimum.
            return Ok(report(x, r, jac, cost, iteration, evaluations));
        }
        if !jacobian(
            &mut residual,
            &x,
            fd_step,
            &mut jac,
            &mut r_plus,
            &mut r_minus,
            &mut evaluations,
        ) {
            return Err(Error::NotConverged {
                iterations: iteration,
                cost,
                reason: "the Jacobian cannot be evaluated".into(),
            });
        }
        if done {
            return Ok(report(x, r, jac, cost, iteration, evaluations));
        }
    }
    Err(Error::NotConverged {
        iterations: options.max_iterations,
        cost,
        reason: "iteration limit reached".into(),
    })
}

fn jacobian<F>(
    residual: &mut F,
    x: &DVector<f64>,
    fd_step: &DVector<f64>,
    jac: &mut DMatrix<f64>,
    r_plus: &mut DVector<f64>,
    r_minus: &mut DVector<f64>,
    evals: &mut usize,
) -> bool
where
    F: FnMut(&DVector<f64>, &mut DVector<f64>) -> bool,
{
    let mut xp = x.clone();
    for j in 0..x.len() {
        let h = fd_step[j];
        xp[j] = x[j] + h;
        let ok_p = residual(&xp, r_plus);
        xp[j] = x[j] - h;
        let ok_m = residual(&xp, r_minus);
        xp[j] = x[j];
        *evals += 2;
        if !(ok_p && ok_m) {
            return false;
        }
        let mut col = jac.column_mut(j);
        for i in 0..r_plus.len() {
            col[i] = (r_plus[i] - r_minus[i]) / (2.0 * h);
        }
    }
    jac.iter().all(|v| v.is_finite())
}

fn report(
    x: DVector<f64>,
    residual: DVector<f64>,
    jacobian: DMatrix<f64>,
    cost: f64,
    iterations: usize,
    evaluations: usize,
) -> LmReport {
    LmReport {
        x,
        residual,
        jacobian,
        cost,
        iterations,
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rosenbrock_as_least_squares() {
        let f = |x: &DVector<f64>, r: &mut DVector<f64>| {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
            true
        };
        let rep = minimize(
            f,
            DVector::from_vec(vec![-1.2, 1.0]),
            2,
            &DVector::from_element(2, 1e-7),
            &LmOptions::default(),
        )
        .expect("converges");
        assert!((rep.x[0] - 1.0).abs() < 1e-8 && (rep.x[1] - 1.0).abs() < 1e-8);
    }

    #[test]
    fn exponential_fit_recovers_parameters() {
        let t: Vec<f64> = (0..30).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.5 * (-1.3 * t).exp() + 0.4).collect();
        let f = |x: &DVector<f64>, r: &mut DVector<f64>| {
            for (i, (t, y)) in t.iter().zip(&y).enumerate() {
                r[i] = x[0] * (-x[1] * t).exp() + x[2] - y;
            }
            true
        };
        let rep = minimize(
            f,
            DVector::from_vec(vec![1.0, 0.5, 0.0]),
            30,
            &DVector::from_element(3, 1e-7),
            &LmOptions::default(),
        )
        .expect("converges");
        assert!((rep.x[0] - 2.5).abs() < 1e-7, "{}", rep.x);
        assert!((rep.x[1] - 1.3).abs() < 1e-7);
        assert!(rep.cost < 1e-18);
    }

    #[test]
    fn iteration_limit_is_an_error() {
        let f = |x: &DVector<f64>, r: &mut DVector<f64>| {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
            true
        };
        let e = minimize(
            f,
            DVector::from_vec(vec![-1.2, 1.0]),
            2,
            &DVector::from_element(2, 1e-7),
            &LmOptions {
                max_iterations: 2,
                ..LmOptions::default()
            },
        )
        .expect_err("two iterations are not enough");
        assert!(matches!(e, Error::NotConverged { .. }));
    }
}
