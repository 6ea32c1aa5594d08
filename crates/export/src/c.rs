//! C99 code of an exported controller: a header with the state type and the prototypes, a
//! source with the coefficients as `static const` arrays and `NAME_init`, `NAME_reset` and
//! `NAME_step` (plain C99: no allocation, no include beyond its own header). The PID and the
//! linear (`lti`) kinds here, the built-in designs in [`super::c_builtin`].

use std::fmt::Write as _;

use flexarm_control::realtime::{DiscreteBlock, PidCoefficients};

use super::{FORMAT, invalid};
use crate::design::ExportSpec;
use crate::error::{Error, Result};

/// Whether `name` is a C identifier that can prefix the generated symbols.
pub(super) fn c_identifier(name: &str) -> Result<()> {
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

pub(super) fn lit(v: f64) -> String {
    // Shortest round-trip form: the C compiler reads back the same double.
    format!("{v:e}")
}

/// One C statement `{lhs}` the value `v` limited to `±limit_nm` (or `v` itself without a
/// limit), as the Rust controllers saturate: NaN passes through, as it does `f64::clamp`.
pub(super) fn clamp_code(lhs: &str, v: &str, limit_nm: Option<f64>) -> String {
    match limit_nm {
        Some(l) => format!(
            "    {lhs}{v} < {m} ? {m} : ({v} > {l} ? {l} : {v});\n",
            m = format_args!("({})", lit(-l)),
            l = format_args!("({})", lit(l)),
        ),
        None => format!("    {lhs}{v};\n"),
    }
}

pub(super) fn array(out: &mut String, name: &str, v: &[f64]) {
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
static double ss_step(const double *a, const double *b, const double *c, double d, long n,
                      double *x, double *scratch, double u)
{
    double y = 0.0;
    long i, j;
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
static double tf_step(const double *num, const double *den, long n, double *x, double u)
{
    double y = n > 0 ? num[0] * u + x[0] : num[0] * u;
    long i;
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
/// [`Error::Export`] when `name` is not a C identifier; a PID whose coefficients cannot be
/// formed at `dt_s`.
pub fn to_c(name: &str, spec: &ExportSpec, dt_s: f64) -> Result<(String, String)> {
    c_identifier(name)?;
    let guard = format!("FLEXARM_{}_H", name.to_ascii_uppercase());
    let mut h = format!(
        "/* {name}: discrete controller exported by flexarm ({FORMAT}); C99, no allocation.\n \
         * Call {name}_init once, then {name}_step(r, y) once per sample of {dt} s:\n \
         * r = reference, y = measurement (rad/s), returns the torque u (N·m) to hold;\n \
         * {name}_reset returns to the state after {name}_init (all zero). */\n\
         #ifndef {guard}\n#define {guard}\n\n#define {upper}_DT_S {dt}\n\n",
        dt = lit(dt_s),
        upper = name.to_ascii_uppercase(),
    );
    let mut c =
        format!("/* {name}: generated by flexarm export ({FORMAT}). */\n#include \"{name}.h\"\n");
    match spec {
        ExportSpec::Proposed(p) => super::c_builtin::proposed(&mut h, &mut c, name, p)?,
        ExportSpec::Baseline(b) => super::c_builtin::baseline(&mut h, &mut c, name, b)?,
        ExportSpec::Pid(p) => {
            let k: PidCoefficients = p
                .coefficients(dt_s)
                .map_err(|e| Error::control("export", e))?;
            let _ = write!(
                h,
                "typedef struct {{\n    double integral;\n    double derivative;\n    double w_prev;\n}} {name}_state;\n\n"
            );
            let limit = clamp_code("u = ", "v", p.torque_limit_nm);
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
                "typedef struct {{\n{fields}    long head;\n}} {name}_state;\n\n"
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
            let limit = clamp_code("return ", "v", l.torque_limit_nm);
            let _ = write!(
                c,
                "\nvoid {name}_init({name}_state *s)\n{{\n    long i;\n{init}    s->head = 0;\n}}\n\n\
                 /* u = sat(C z^-d (F r - y)). */\n\
                 double {name}_step({name}_state *s, double r, double y)\n{{\n{rf}\
                 \x20   const double e = rf - y;\n{delayed}\
                 \x20   const double v = {}delayed);\n{limit}}}\n",
                fb.call
            );
        }
    }
    let _ = write!(
        c,
        "\n/* Back to the state at construction (all zero), e.g. after a fault. */\nvoid {name}_reset({name}_state *s)\n{{\n    {name}_init(s);\n}}\n"
    );
    let _ = write!(
        h,
        "void {name}_init({name}_state *s);\nvoid {name}_reset({name}_state *s);\ndouble {name}_step({name}_state *s, double r, double y);\n\n#endif\n"
    );
    Ok((h, c))
}
