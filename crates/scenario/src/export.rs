//! `flexarm export`: the discrete controller a run would use, as JSON (any language) and as
//! dependency-free C99 (`NAME.h`, `NAME.c`: `NAME_init`, `NAME_step`, no allocation).
//!
//! ```text
//! ControllerDesign ─ discrete_spec(dt) ─▶ ExportSpec ─┬─ to_json ──▶ NAME.json ─ from_json ─▶ same controller
//!                                                     └─ to_c ────▶ NAME.h + NAME.c
//! ```
//!
//! The JSON holds `format` (= [`FORMAT`]), the controller's name and kind, `dt_s`, the
//! discrete controller (`pid`: the parameters and the discrete coefficients; `lti`: every
//! block's matrices or `z⁻¹` polynomials, the delay and the limit), the model it was
//! designed on (the plant's nominal model for these kinds) and the margins on it.
//! The C code performs the same floating-point operations in the same order as the Rust
//! `step` (compile without `-ffast-math`; `-std=c99` keeps contractions off), so both agree
//! to rounding (a test requires 1e-9 over 60 s at 1 kHz).

use std::fmt::Write as _;

use flexarm_control::realtime::{
    DiscreteBlock, DiscreteLti, DiscretePid, LtiSpec, PidCoefficients, PidSpec, RealTimeController,
};
use serde_json::{Value, json};

use crate::design::{ControllerDesign, ExportSpec};
use crate::error::{Error, Result};

/// The export format's name and version.
pub const FORMAT: &str = "flexarm-controller-export/1";

fn invalid(message: impl Into<String>) -> Error {
    Error::Export {
        message: message.into(),
    }
}

/// The JSON document of a designed controller at `dt_s`.
///
/// # Errors
/// [`Error::Export`] for a controller kind that cannot be exported (the built-in designs
/// and external programs); the discretisation's errors.
pub fn to_json(design: &ControllerDesign, dt_s: f64) -> Result<Value> {
    let spec = design.discrete_spec(dt_s)?.ok_or_else(|| {
        invalid(format!(
            "controller `{}` is kind \"{}\": export writes pid, transfer_function and state_space controllers",
            design.name,
            design.kind.name()
        ))
    })?;
    let controller = match &spec {
        ExportSpec::Pid(p) => {
            let k = p
                .coefficients(dt_s)
                .map_err(|e| Error::control("export", e))?;
            json!({ "kind": "pid", "parameters": to_value(p)?, "coefficients": to_value(&k)? })
        }
        ExportSpec::Lti(l) => json!({ "kind": "lti", "lti": to_value(l)? }),
    };
    Ok(json!({
        "format": FORMAT,
        "name": design.name,
        "dt_s": dt_s,
        "controller": controller,
        "model": to_value(&design.model)?,
        "margins": design.analysis.as_ref().map(|a| to_value(&a.margins.summary())).transpose()?,
        "stable": design.analysis.as_ref().map(|a| a.stability.is_stable()),
    }))
}

fn to_value<T: serde::Serialize>(v: &T) -> Result<Value> {
    serde_json::to_value(v).map_err(|e| invalid(format!("cannot serialise: {e}")))
}

/// The discrete controller of an exported JSON document.
///
/// # Errors
/// [`Error::Export`] for another format, a missing or malformed field, or a controller the
/// control crate refuses.
pub fn spec_from_json(v: &Value) -> Result<(ExportSpec, f64)> {
    if v.get("format").and_then(Value::as_str) != Some(FORMAT) {
        return Err(invalid(format!("not a {FORMAT} document (field `format`)")));
    }
    let dt_s = v
        .get("dt_s")
        .and_then(Value::as_f64)
        .ok_or_else(|| invalid("field `dt_s` missing"))?;
    let c = v
        .get("controller")
        .ok_or_else(|| invalid("field `controller` missing"))?;
    let parse = |key: &str| -> Result<Value> {
        c.get(key)
            .cloned()
            .ok_or_else(|| invalid(format!("field `controller.{key}` missing")))
    };
    let spec = match c.get("kind").and_then(Value::as_str) {
        Some("pid") => ExportSpec::Pid(
            serde_json::from_value::<PidSpec>(parse("parameters")?)
                .map_err(|e| invalid(format!("`controller.parameters`: {e}")))?,
        ),
        Some("lti") => ExportSpec::Lti(
            serde_json::from_value::<LtiSpec>(parse("lti")?)
                .map_err(|e| invalid(format!("`controller.lti`: {e}")))?,
        ),
        other => return Err(invalid(format!("unknown controller kind {other:?}"))),
    };
    Ok((spec, dt_s))
}

/// A running controller from an exported JSON document.
///
/// # Errors
/// As [`spec_from_json`].
pub fn controller_from_json(v: &Value) -> Result<Box<dyn RealTimeController + Send>> {
    let (spec, dt_s) = spec_from_json(v)?;
    Ok(match spec {
        ExportSpec::Pid(p) => {
            Box::new(DiscretePid::new(&p, dt_s).map_err(|e| Error::control("export", e))?)
        }
        ExportSpec::Lti(l) => {
            if (l.dt_s - dt_s).abs() > 1e-12 * dt_s {
                return Err(invalid("`dt_s` differs from `controller.lti.dt_s`"));
            }
            Box::new(DiscreteLti::new(&l).map_err(|e| Error::control("export", e))?)
        }
    })
}

/// Whether `name` is a C identifier that can prefix the generated symbols.
fn c_identifier(name: &str) -> Result<()> {
    let ok = name
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(invalid(format!(
            "controller name `{name}` is not a C identifier (letters, digits, `_`); rename it to export C"
        )))
    }
}

fn lit(v: f64) -> String {
    // Shortest round-trip form: the C compiler reads back the same double.
    format!("{v:e}")
}

fn array(out: &mut String, name: &str, v: &[f64]) {
    let _ = write!(out, "static const double {name}[{}] = {{", v.len().max(1));
    if v.is_empty() {
        out.push_str("0.0");
    }
    for (i, x) in v.iter().enumerate() {
        if i % 4 == 0 {
            out.push_str("\n    ");
        }
        let _ = write!(out, "{}, ", lit(*x));
    }
    out.push_str("\n};\n");
}

const SS_STEP: &str = r"
/* x+ = A x + B u, y = C x + D u (A row-major); the same operation order as flexarm. */
static double ss_step(const double *a, const double *b, const double *c, double d, int n,
                      double *x, double *scratch, double u)
{
    double y = 0.0;
    int i, j;
    for (i = 0; i < n; ++i) {
        y += c[i] * x[i];
    }
    y += d * u;
    for (i = 0; i < n; ++i) {
        double acc = 0.0;
        for (j = 0; j < n; ++j) {
            acc += a[i * n + j] * x[j];
        }
        scratch[i] = acc + b[i] * u;
    }
    for (i = 0; i < n; ++i) {
        x[i] = scratch[i];
    }
    return y;
}
";

const TF_STEP: &str = r"
/* (num[0] + num[1] q + ...)/(1 + den[1] q + ...), q = 1/z: transposed direct form II. */
static double tf_step(const double *num, const double *den, int n, double *x, double u)
{
    double y = n > 0 ? num[0] * u + x[0] : num[0] * u;
    int i;
    for (i = 0; i < n; ++i) {
        double next = i + 1 < n ? x[i + 1] : 0.0;
        x[i] = next + num[i + 1] * u - den[i + 1] * y;
    }
    return y;
}
";

struct BlockC {
    state: usize,
    scratch: usize,
    call: String,
}

fn block_c(out: &mut String, prefix: &str, field: &str, b: &DiscreteBlock) -> BlockC {
    match b {
        DiscreteBlock::StateSpace { a, b, c, d } => {
            array(out, &format!("{prefix}_a"), a);
            array(out, &format!("{prefix}_b"), b);
            array(out, &format!("{prefix}_c"), c);
            let n = b.len();
            BlockC {
                state: n,
                scratch: n,
                call: format!(
                    "ss_step({prefix}_a, {prefix}_b, {prefix}_c, {}, {n}, s->{field}_x, s->{field}_scratch, ",
                    lit(*d)
                ),
            }
        }
        DiscreteBlock::TransferFunction { num, den } => {
            array(out, &format!("{prefix}_num"), num);
            array(out, &format!("{prefix}_den"), den);
            let n = den.len().saturating_sub(1);
            BlockC {
                state: n,
                scratch: 0,
                call: format!("tf_step({prefix}_num, {prefix}_den, {n}, s->{field}_x, "),
            }
        }
    }
}

/// The C99 header and source of a controller named `name` (see the module docs).
///
/// # Errors
/// [`Error::Export`] when `name` is not a C identifier.
pub fn to_c(name: &str, spec: &ExportSpec, dt_s: f64) -> Result<(String, String)> {
    c_identifier(name)?;
    let guard = format!("FLEXARM_{}_H", name.to_ascii_uppercase());
    let mut h = format!(
        "/* {name}: discrete controller exported by flexarm ({FORMAT}); C99, no allocation.\n \
         * Call {name}_init once, then {name}_step(r, y) once per sample of {dt} s:\n \
         * r = reference, y = measurement (rad/s), returns the torque u (N·m) to hold. */\n\
         #ifndef {guard}\n#define {guard}\n\n#define {upper}_DT_S {dt}\n\n",
        dt = lit(dt_s),
        upper = name.to_ascii_uppercase(),
    );
    let mut c =
        format!("/* {name}: generated by flexarm export ({FORMAT}). */\n#include \"{name}.h\"\n");
    match spec {
        ExportSpec::Pid(p) => {
            let k: PidCoefficients = p
                .coefficients(dt_s)
                .map_err(|e| Error::control("export", e))?;
            let _ = write!(
                h,
                "typedef struct {{\n    double integral;\n    double derivative;\n    double w_prev;\n}} {name}_state;\n\n"
            );
            let limit = p.torque_limit_nm.map_or_else(
                || "    u = v;\n".to_owned(),
                |l| {
                    format!(
                        "    u = v > {l} ? {l} : (v < -{l} ? -{l} : v);\n",
                        l = lit(l)
                    )
                },
            );
            let _ = write!(
                c,
                "\nvoid {name}_init({name}_state *s)\n{{\n    s->integral = 0.0;\n    s->derivative = 0.0;\n    s->w_prev = 0.0;\n}}\n\n\
                 /* PID, Astrom-Hagglund form: forward-difference integral with back-calculation,\n * backward-difference filtered derivative (see flexarm's realtime::pid). */\n\
                 double {name}_step({name}_state *s, double r, double y)\n{{\n\
                 \x20   const double e = r - y;\n\
                 \x20   const double p = {kp_b} * r - {kp} * y;\n\
                 \x20   const double w = {cc} * r - y;\n\
                 \x20   const double d = {ad} * s->derivative + {bd} * (w - s->w_prev);\n\
                 \x20   const double v = p + s->integral + d;\n\
                 \x20   double u;\n{limit}\
                 \x20   s->integral = s->integral + {ki_dt} * e + {aw} * (u - v);\n\
                 \x20   s->derivative = d;\n\
                 \x20   s->w_prev = w;\n\
                 \x20   return u;\n}}\n",
                kp_b = lit(k.kp_b),
                kp = lit(k.kp),
                cc = lit(k.c),
                ad = lit(k.ad),
                bd = lit(k.bd),
                ki_dt = lit(k.ki_dt),
                aw = lit(k.aw),
            );
        }
        ExportSpec::Lti(l) => {
            let blocks = std::iter::once(&l.feedback).chain(l.prefilter.as_ref());
            let (mut ss, mut tf) = (false, false);
            for b in blocks {
                match b {
                    DiscreteBlock::StateSpace { .. } => ss = true,
                    DiscreteBlock::TransferFunction { .. } => tf = true,
                }
            }
            if ss {
                c.push_str(SS_STEP);
            }
            if tf {
                c.push_str(TF_STEP);
            }
            c.push('\n');
            let fb = block_c(&mut c, &format!("{name}_fb"), "fb", &l.feedback);
            let pf = l
                .prefilter
                .as_ref()
                .map(|b| block_c(&mut c, &format!("{name}_pf"), "pf", b));
            let mut fields = String::new();
            let mut init = String::new();
            let mut member = |f: &str, n: usize| {
                let _ = writeln!(fields, "    double {f}[{}];", n.max(1));
                let _ = writeln!(
                    init,
                    "    for (i = 0; i < {}; ++i) {{\n        s->{f}[i] = 0.0;\n    }}",
                    n.max(1)
                );
            };
            member("fb_x", fb.state);
            member("fb_scratch", fb.scratch);
            if let Some(pf) = &pf {
                member("pf_x", pf.state);
                member("pf_scratch", pf.scratch);
            }
            member("ring", l.delay_samples);
            let _ = write!(
                h,
                "typedef struct {{\n{fields}    int head;\n}} {name}_state;\n\n"
            );
            let rf = pf.as_ref().map_or_else(
                || "    const double rf = r;\n".to_owned(),
                |pf| format!("    const double rf = {}r);\n", pf.call),
            );
            let delayed = if l.delay_samples == 0 {
                "    const double delayed = e;\n".to_owned()
            } else {
                format!(
                    "    const double delayed = s->ring[s->head];\n    s->ring[s->head] = e;\n    s->head = (s->head + 1) % {};\n",
                    l.delay_samples
                )
            };
            let limit = l.torque_limit_nm.map_or_else(
                || "    return v;\n".to_owned(),
                |x| {
                    format!(
                        "    return v > {x} ? {x} : (v < -{x} ? -{x} : v);\n",
                        x = lit(x)
                    )
                },
            );
            let _ = write!(
                c,
                "\nvoid {name}_init({name}_state *s)\n{{\n    int i;\n{init}    s->head = 0;\n}}\n\n\
                 /* u = sat(C z^-d (F r - y)). */\n\
                 double {name}_step({name}_state *s, double r, double y)\n{{\n{rf}\
                 \x20   const double e = rf - y;\n{delayed}\
                 \x20   const double v = {}delayed);\n{limit}}}\n",
                fb.call
            );
        }
    }
    let _ = write!(
        h,
        "void {name}_init({name}_state *s);\ndouble {name}_step({name}_state *s, double r, double y);\n\n#endif\n"
    );
    Ok((h, c))
}
