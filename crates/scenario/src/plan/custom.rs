//! The user's own controllers, `kind = "pid"`, `"transfer_function"`, `"state_space"` and
//! `"external"`: their fields checked (each refused for the other kinds) and turned into a
//! [`Tuning`].
//!
//! ```text
//! pid                 kp ki kd tf_s b c tt_s torque_limit_nm   → PidSpec
//! transfer_function   num den [prefilter_num prefilter_den] [delay_s] discrete discretisation
//! state_space         a b c d [prefilter_num prefilter_den] [delay_s] discrete discretisation
//!                     continuous → ContinuousLti (discretised at the run's dt)
//!                     discrete   → LtiSpec at sim.dt_s (z⁻¹ coefficients, discrete matrices)
//! external            command [timeout_s]                          → ExternalPlan
//! ```

use flexarm_control::realtime::{ContinuousBlock, ContinuousLti, DiscreteBlock, LtiSpec, PidSpec};
use flexarm_control::{Poly, StateSpace, Tf};
use nalgebra::{DMatrix, DVector};

use super::checks::{in_range, non_negative, opt, positive, whole_samples};
use super::controllers::{LtiPlan, Tuning};
use crate::scene::{Controller, ControllerKind, FieldPath, Issue, Numbers, Prefilter};
use flexarm_external::shown_command;

/// Default time the program has to answer one sample (s).
pub const DEFAULT_SAMPLE_TIMEOUT_S: f64 = 1.0;

/// Largest allowed sample timeout (s): every failure is reported within 5 s.
pub const MAX_SAMPLE_TIMEOUT_S: f64 = 4.0;

/// An external controller's command and timeout.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalPlan {
    /// Program and arguments.
    pub command: Vec<String>,
    /// Time the program has to answer one sample (s).
    pub timeout_s: f64,
}

impl ExternalPlan {
    /// The command as it is shown to the user: plain words as they are, any other argument
    /// in single quotes with control characters and non-ASCII escaped, so a carriage return
    /// or a terminal escape in a scene cannot hide part of the command (or anything else)
    /// on the terminal that prints it.
    #[must_use]
    pub fn command_line(&self) -> String {
        shown_command(&self.command)
    }
}

/// The largest state-space order or polynomial length a scene may give.
const MAX_ORDER: usize = flexarm_control::realtime::lti::MAX_BLOCK_ORDER;

fn kind_name(k: ControllerKind) -> &'static str {
    match k {
        ControllerKind::Proposed => "proposed",
        ControllerKind::Baseline => "baseline",
        ControllerKind::Pid => "pid",
        ControllerKind::TransferFunction => "transfer_function",
        ControllerKind::StateSpace => "state_space",
        ControllerKind::External => "external",
    }
}

/// Refuses every field of the user kinds that `c.kind` does not use.
pub(super) fn refuse_foreign_fields(c: &Controller, i: usize) -> Result<(), Issue> {
    use ControllerKind as K;
    let p = |f: &str| FieldPath::key("controller").index(i).then(f);
    let lti = [K::TransferFunction, K::StateSpace];
    let fields: [(&str, bool, &[K]); 17] = [
        ("kp", c.kp.is_some(), &[K::Pid]),
        ("ki", c.ki.is_some(), &[K::Pid]),
        ("kd", c.kd.is_some(), &[K::Pid]),
        ("tf_s", c.tf_s.is_some(), &[K::Pid]),
        ("tt_s", c.tt_s.is_some(), &[K::Pid]),
        ("b", c.b.is_some(), &[K::Pid, K::StateSpace]),
        ("c", c.c.is_some(), &[K::Pid, K::StateSpace]),
        ("d", c.d.is_some(), &[K::StateSpace]),
        ("num", c.num.is_some(), &[K::TransferFunction]),
        ("den", c.den.is_some(), &[K::TransferFunction]),
        ("prefilter_num", c.prefilter_num.is_some(), &lti),
        ("prefilter_den", c.prefilter_den.is_some(), &lti),
        ("delay_s", c.delay_s.is_some(), &lti),
        ("discrete", c.discrete, &lti),
        ("discretisation", c.discretisation.is_some(), &lti),
        ("command", c.command.is_some(), &[K::External]),
        ("timeout_s", c.timeout_s.is_some(), &[K::External]),
    ];
    for (field, set, kinds) in fields {
        if set && !kinds.contains(&c.kind) {
            let names: Vec<String> = kinds
                .iter()
                .map(|k| format!("\"{}\"", kind_name(*k)))
                .collect();
            return Err(Issue::new(
                p(field),
                format!("applies to kind = {} only", names.join(" or ")),
            ));
        }
    }
    if c.a.is_some() && !matches!(c.kind, K::Proposed | K::StateSpace) {
        return Err(Issue::new(
            p("a"),
            "applies to kind = \"proposed\" or \"state_space\" only",
        ));
    }
    if !matches!(c.kind, K::Proposed | K::Baseline) {
        let builtin = [
            ("e", c.e.is_some()),
            ("f", c.f.is_some()),
            ("disturbance_freq_rad_s", c.disturbance_freq_rad_s.is_some()),
            ("epsilon_s", c.epsilon_s.is_some()),
            ("tr_s", c.tr_s.is_some()),
            ("k0", c.k0.is_some()),
            ("td_s", c.td_s.is_some()),
            ("n", c.n.is_some()),
            ("prefilter", c.prefilter != Prefilter::Auto),
            ("ignore_flexible_modes", c.ignore_flexible_modes),
        ];
        for (field, set) in builtin {
            if set {
                return Err(Issue::new(
                    p(field),
                    "applies to kind = \"proposed\" or \"baseline\" only",
                ));
            }
        }
    }
    if c.kind == K::External && c.torque_limit_nm.is_some() {
        return Err(Issue::new(
            p("torque_limit_nm"),
            "does not apply to kind = \"external\" (the program limits its own output)",
        ));
    }
    Ok(())
}

fn scalar(v: Option<&Numbers>, field: FieldPath) -> Result<Option<f64>, Issue> {
    match v {
        None => Ok(None),
        Some(Numbers::Scalar(x)) => Ok(Some(*x)),
        Some(_) => Err(Issue::new(field, "must be a number for this kind")),
    }
}

/// The proposed design's pole `a` as a number.
pub(super) fn proposed_a(c: &Controller, i: usize) -> Result<Option<f64>, Issue> {
    scalar(
        c.a.as_ref(),
        FieldPath::key("controller").index(i).then("a"),
    )
}

fn coefficients(v: &[f64], field: FieldPath) -> Result<(), Issue> {
    if v.is_empty() || v.len() > MAX_ORDER + 1 {
        return Err(Issue::new(
            field,
            format!("must have 1 to {} coefficients", MAX_ORDER + 1),
        ));
    }
    if let Some((k, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(Issue::new(
            field.index(k),
            format!("is {x}; must be finite"),
        ));
    }
    if let Some((k, x)) = v
        .iter()
        .enumerate()
        .find(|(_, x)| x.abs() > MAX_COEFFICIENT)
    {
        return Err(Issue::new(field.index(k), too_large(*x)));
    }
    Ok(())
}

/// Largest magnitude of a controller coefficient or matrix entry. Far beyond any realisable
/// controller; above it the analysis's products and polynomial values overflow `f64` and
/// the loop's verdict would be a slow refusal instead of a clear one.
pub const MAX_COEFFICIENT: f64 = 1e100;

fn too_large(x: f64) -> String {
    format!(
        "is {x:e}; coefficients must be at most {MAX_COEFFICIENT:e} in magnitude (the \
         analysis's products would overflow)"
    )
}

/// A continuous transfer function from descending coefficients, proper and with a
/// non-zero denominator.
fn continuous_tf(
    num: &[f64],
    den: &[f64],
    p: &dyn Fn(&str) -> FieldPath,
    names: [&str; 2],
) -> Result<Tf, Issue> {
    coefficients(num, p(names[0]))?;
    coefficients(den, p(names[1]))?;
    let tf = Tf {
        num: Poly::from_descending(num),
        den: Poly::from_descending(den),
    };
    if tf.den.is_zero() {
        return Err(Issue::new(p(names[1]), "must not be zero"));
    }
    if !tf.is_proper() {
        return Err(Issue::new(
            p(names[0]),
            format!(
                "has degree {} above the denominator's {}; the controller must be proper",
                tf.num.degree(),
                tf.den.degree()
            ),
        ));
    }
    Ok(tf)
}

fn discrete_tf(
    num: &[f64],
    den: &[f64],
    p: &dyn Fn(&str) -> FieldPath,
    names: [&str; 2],
) -> Result<DiscreteBlock, Issue> {
    coefficients(num, p(names[0]))?;
    coefficients(den, p(names[1]))?;
    if den[0] == 0.0 {
        return Err(Issue::new(
            p(names[1]).index(0),
            "is 0; the z⁰ coefficient must be non-zero (a causal controller)",
        ));
    }
    DiscreteBlock::from_z_inverse(num, den).map_err(|e| Issue::new(p(names[1]), e.to_string()))
}

fn matrix(v: Option<&Numbers>, field: FieldPath) -> Result<DMatrix<f64>, Issue> {
    let Some(Numbers::Matrix(rows)) = v else {
        return Err(Issue::new(
            field,
            "is required: the square matrix A, row by row (a = [[…], …])",
        ));
    };
    let n = rows.len();
    if n == 0 || n > MAX_ORDER {
        return Err(Issue::new(
            field,
            format!("must have 1 to {MAX_ORDER} rows"),
        ));
    }
    let mut m = DMatrix::zeros(n, n);
    for (i, row) in rows.iter().enumerate() {
        if row.len() != n {
            return Err(Issue::new(
                field.clone().index(i),
                format!("has {} entries; A is {n}×{n}", row.len()),
            ));
        }
        for (j, x) in row.iter().enumerate() {
            if !x.is_finite() {
                return Err(Issue::new(
                    field.clone().index(i).index(j),
                    "must be finite",
                ));
            }
            if x.abs() > MAX_COEFFICIENT {
                return Err(Issue::new(field.clone().index(i).index(j), too_large(*x)));
            }
            m[(i, j)] = *x;
        }
    }
    Ok(m)
}

/// A vector of length `n`, written `[x, …]`, `[[x], …]` (a column) or `[[x, …]]` (a row).
fn vector(v: Option<&Numbers>, n: usize, field: FieldPath) -> Result<DVector<f64>, Issue> {
    let flat: Vec<f64> = match v {
        Some(Numbers::Vector(x)) => x.clone(),
        Some(Numbers::Matrix(rows)) if rows.len() == 1 => rows[0].clone(),
        Some(Numbers::Matrix(rows)) if rows.iter().all(|r| r.len() == 1) => {
            rows.iter().map(|r| r[0]).collect()
        }
        Some(Numbers::Scalar(x)) if n == 1 => vec![*x],
        None => {
            return Err(Issue::new(
                field,
                format!("is required: a vector of {n} numbers"),
            ));
        }
        Some(_) => {
            return Err(Issue::new(
                field,
                format!("must be a vector of {n} numbers"),
            ));
        }
    };
    if flat.len() != n {
        return Err(Issue::new(
            field,
            format!("has {} entries; must have {n} (the order of A)", flat.len()),
        ));
    }
    if flat.iter().any(|x| !x.is_finite()) {
        return Err(Issue::new(field, "must be finite"));
    }
    if let Some(x) = flat.iter().find(|x| x.abs() > MAX_COEFFICIENT) {
        return Err(Issue::new(field, too_large(*x)));
    }
    Ok(DVector::from_vec(flat))
}

/// The [`Tuning`] of a user kind.
pub(super) fn tuning(c: &Controller, i: usize, dt_s: f64) -> Result<Tuning, Issue> {
    let p = |f: &str| FieldPath::key("controller").index(i).then(f);
    match c.kind {
        ControllerKind::Pid => {
            let kp = c.kp.unwrap_or(0.0);
            let ki = c.ki.unwrap_or(0.0);
            let kd = c.kd.unwrap_or(0.0);
            for (f, v) in [("kp", c.kp), ("ki", c.ki), ("kd", c.kd)] {
                opt(v, p(f), non_negative)?;
            }
            if kp == 0.0 && ki == 0.0 && kd == 0.0 {
                return Err(Issue::new(p("kp"), "kp, ki or kd must be > 0"));
            }
            opt(c.tf_s, p("tf_s"), non_negative)?;
            opt(c.tt_s, p("tt_s"), positive)?;
            let tf_s = match c.tf_s {
                Some(v) => v,
                None if kd == 0.0 => 0.0,
                None if kp > 0.0 => kd / (10.0 * kp),
                None => {
                    return Err(Issue::new(
                        p("tf_s"),
                        "is required with kd > 0 and kp = 0 (the default kd/(10 kp) needs kp)",
                    ));
                }
            };
            if kd > 0.0 && tf_s == 0.0 {
                return Err(Issue::new(
                    p("tf_s"),
                    "is 0 with kd > 0; the derivative needs a filter tf_s > 0 (the loop analysis needs a proper controller)",
                ));
            }
            let spec = PidSpec {
                kp,
                ki,
                kd,
                tf_s,
                b: scalar(c.b.as_ref(), p("b"))?.unwrap_or(1.0),
                c: scalar(c.c.as_ref(), p("c"))?.unwrap_or(0.0),
                torque_limit_nm: c.torque_limit_nm,
                tt_s: c.tt_s,
            };
            for (f, v) in [("b", spec.b), ("c", spec.c)] {
                if !v.is_finite() {
                    return Err(Issue::new(p(f), "must be finite"));
                }
            }
            spec.coefficients(dt_s)
                .map_err(|e| Issue::new(p("tt_s"), e.to_string()))?;
            Ok(Tuning::Pid(spec))
        }
        ControllerKind::TransferFunction | ControllerKind::StateSpace => lti(c, i, dt_s, &p),
        ControllerKind::External => {
            let command = c.command.clone().ok_or_else(|| {
                Issue::new(p("command"), "is required: [\"program\", \"arg\", …]")
            })?;
            if command.first().is_none_or(|s| s.trim().is_empty()) {
                return Err(Issue::new(p("command"), "must name a program first"));
            }
            let timeout_s = c.timeout_s.unwrap_or(DEFAULT_SAMPLE_TIMEOUT_S);
            in_range(
                timeout_s,
                f64::MIN_POSITIVE,
                MAX_SAMPLE_TIMEOUT_S,
                p("timeout_s"),
                &format!("in (0, {MAX_SAMPLE_TIMEOUT_S}] s"),
            )?;
            Ok(Tuning::External(ExternalPlan { command, timeout_s }))
        }
        ControllerKind::Proposed | ControllerKind::Baseline => Err(Issue::new(
            p("kind"),
            "is a built-in kind (internal error: not a user kind)",
        )),
    }
}

fn lti(
    c: &Controller,
    i: usize,
    dt_s: f64,
    p: &dyn Fn(&str) -> FieldPath,
) -> Result<Tuning, Issue> {
    let delay_s = c.delay_s.unwrap_or(0.0);
    opt(c.delay_s, p("delay_s"), non_negative)?;
    whole_samples(delay_s, dt_s, p("delay_s"))?;
    let prefilter = match (&c.prefilter_num, &c.prefilter_den) {
        (None, None) => None,
        (Some(n), Some(d)) => Some((n.clone(), d.clone())),
        (Some(_), None) => {
            return Err(Issue::new(
                p("prefilter_den"),
                "is required with prefilter_num",
            ));
        }
        (None, Some(_)) => {
            return Err(Issue::new(
                p("prefilter_num"),
                "is required with prefilter_den",
            ));
        }
    };
    let names = ["prefilter_num", "prefilter_den"];
    let ss = if c.kind == ControllerKind::StateSpace {
        let a = matrix(c.a.as_ref(), p("a"))?;
        let n = a.nrows();
        let b = vector(c.b.as_ref(), n, p("b"))?;
        let cv = vector(c.c.as_ref(), n, p("c"))?;
        let d = c.d.unwrap_or(0.0);
        if !d.is_finite() {
            return Err(Issue::new(p("d"), "must be finite"));
        }
        if d.abs() > MAX_COEFFICIENT {
            return Err(Issue::new(p("d"), too_large(d)));
        }
        Some((a, b, cv, d))
    } else {
        None
    };
    if c.discrete {
        if c.discretisation.is_some() {
            return Err(Issue::new(
                p("discretisation"),
                "applies to continuous coefficients only (discrete = false)",
            ));
        }
        let feedback = match ss {
            Some((a, b, cv, d)) => DiscreteBlock::from_ss(&a, &b, &cv, d),
            None => discrete_tf(
                c.num.as_deref().unwrap_or_default(),
                c.den.as_deref().unwrap_or_default(),
                p,
                ["num", "den"],
            )?,
        };
        let prefilter = prefilter
            .map(|(n, d)| discrete_tf(&n, &d, p, names))
            .transpose()?;
        let delay_samples = flexarm_control::samples::whole_samples(delay_s, dt_s)
            .map_err(|e| Issue::new(p("delay_s"), e.to_string()))?;
        let spec = LtiSpec {
            dt_s,
            prefilter,
            feedback,
            delay_samples,
            torque_limit_nm: c.torque_limit_nm,
        };
        spec.validate()
            .map_err(|e| Issue::new(FieldPath::key("controller").index(i), e.to_string()))?;
        Ok(Tuning::Lti(LtiPlan::Discrete(spec)))
    } else {
        let feedback = match ss {
            Some((a, b, cv, d)) => ContinuousBlock::Ss(
                StateSpace::new(a, b, cv, d).map_err(|e| Issue::new(p("a"), e.to_string()))?,
            ),
            None => ContinuousBlock::Tf(continuous_tf(
                c.num
                    .as_deref()
                    .ok_or_else(|| Issue::new(p("num"), "is required"))?,
                c.den
                    .as_deref()
                    .ok_or_else(|| Issue::new(p("den"), "is required"))?,
                p,
                ["num", "den"],
            )?),
        };
        let prefilter = prefilter
            .map(|(n, d)| continuous_tf(&n, &d, p, names).map(ContinuousBlock::Tf))
            .transpose()?;
        Ok(Tuning::Lti(LtiPlan::Continuous(ContinuousLti {
            feedback,
            prefilter,
            delay_s,
            method: c.discretisation.unwrap_or_default(),
            torque_limit_nm: c.torque_limit_nm,
        })))
    }
}

#[cfg(test)]
mod command_line_tests {
    use super::ExternalPlan;

    #[test]
    fn a_shown_command_hides_nothing() {
        let x = ExternalPlan {
            command: vec![
                "sh".into(),
                "-c".into(),
                "touch PWNED; exec python3 pi.py\r\u{1b}[2K python3 pi.py".into(),
                "--kp=0.1".into(),
            ],
            timeout_s: 1.0,
        };
        let shown = x.command_line();
        assert_eq!(
            shown,
            "sh -c 'touch PWNED; exec python3 pi.py\\r\\u{1b}[2K python3 pi.py' --kp=0.1"
        );
        assert!(!shown.contains('\r') && !shown.contains('\u{1b}'));
    }
}
