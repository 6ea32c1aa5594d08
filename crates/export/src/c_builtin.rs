//! C99 code of the built-in designs: the proposed controller (prefilter, `C0_d`, `R̂ε⁻¹`
//! as state spaces, the FIR window as a fixed-size ring buffer with the running sum
//! re-summed once per window, the conditioning under a torque limit) and the baseline
//! (`M` as a state space, the model accumulator, the window). Every operation in the
//! order of `DiscreteSmith::step` / `DiscreteBaseline::step` (sums from `-0.0` in index
//! order, as `Iterator::sum`), so C and Rust agree to rounding.

use std::fmt::Write as _;

use flexarm_control::realtime::{BaselineDiscrete, DiscreteBlock, SmithDiscrete, WindowTaps};

use super::c::{array, clamp_code, lit};
use super::invalid;
use crate::error::Result;

/// The state-space helpers (`static`: each exported file has its own).
const SS_FNS: &str = r"
/* C x, summed from -0.0 in index order (as flexarm). */
static double ss_free(const double *c, const double *x, long n)
{
    double y = -0.0;
    long i;
    for (i = 0; i < n; ++i) {
        y += c[i] * x[i];
    }
    return y;
}

/* x <- A x + B u (A row-major, n x n). */
static void ss_advance(const double *a, const double *b, long n, double *x, double *scratch,
                       double u)
{
    long i, j;
    for (i = 0; i < n; ++i) {
        double acc = -0.0;
        for (j = 0; j < n; ++j) {
            acc += a[i * n + j] * x[j];
        }
        scratch[i] = acc + b[i] * u;
    }
    for (i = 0; i < n; ++i) {
        x[i] = scratch[i];
    }
}
";

/// A literal in parentheses (safe in any expression).
fn p(v: f64) -> String {
    format!("({})", lit(v))
}

/// One state-space block's arrays, state members and the expressions that use it.
struct Ss {
    n: usize,
    d: f64,
    /// Prefix of its arrays (`NAME_c0`).
    arrays: String,
    /// Prefix of its state members (`c0`).
    field: String,
}

impl Ss {
    fn new(
        out: &mut String,
        name: &str,
        field: &str,
        what: &str,
        block: &DiscreteBlock,
    ) -> Result<Self> {
        let DiscreteBlock::StateSpace { a, b, c, d } = block else {
            return Err(invalid(format!(
                "`{what}` is not a state-space block: the built-in designs export state spaces"
            )));
        };
        block
            .validate()
            .map_err(|e| invalid(format!("`{what}`: {e}")))?;
        let arrays = format!("{name}_{field}");
        array(out, &format!("{arrays}_a"), a);
        array(out, &format!("{arrays}_b"), b);
        array(out, &format!("{arrays}_c"), c);
        Ok(Self {
            n: b.len(),
            d: *d,
            arrays,
            field: field.to_owned(),
        })
    }

    fn members(&self, out: &mut String) {
        let n = self.n.max(1);
        let _ = writeln!(
            out,
            "    double {f}_x[{n}];\n    double {f}_scratch[{n}];",
            f = self.field
        );
    }

    fn init(&self, out: &mut String) {
        let _ = writeln!(
            out,
            "    for (i = 0; i < {n}; ++i) {{\n        s->{f}_x[i] = 0.0;\n        s->{f}_scratch[i] = 0.0;\n    }}",
            n = self.n.max(1),
            f = self.field
        );
    }

    /// `C x` (the output without the input's share).
    fn free(&self) -> String {
        format!(
            "ss_free({a}_c, s->{f}_x, {n})",
            a = self.arrays,
            f = self.field,
            n = self.n
        )
    }

    /// `C x + D u`.
    fn output(&self, u: &str) -> String {
        format!("{} + {} * {u}", self.free(), p(self.d))
    }

    fn advance(&self, u: &str) -> String {
        format!(
            "    ss_advance({a}_a, {a}_b, {n}, s->{f}_x, s->{f}_scratch, {u});\n",
            a = self.arrays,
            f = self.field,
            n = self.n
        )
    }
}

/// The window's state members, its init and its two functions (after the state type).
fn window(out: &mut String, name: &str, w: WindowTaps, dt_s: f64, fields: &mut String) {
    let len = w.ring_len();
    let _ = writeln!(
        fields,
        "    double win[{}];\n    double win_sum;\n    long win_head;\n    long win_pushes;",
        len.max(1)
    );
    let partial = if w.fraction > 0.0 {
        format!("{} * s->win[s->win_head]", p(w.fraction))
    } else {
        "0.0".to_owned()
    };
    let _ = write!(
        out,
        "\n/* The window (1 - e^(-T s))/s, T = ({n} + {frac}) dt: dt times the sum of the newest\n \
         * {n} samples plus {frac} times the one before (strictly causal, ZOH-exact). */\n\
         static double win_value(const {name}_state *s)\n{{\n    return {dt} * (s->win_sum + {partial});\n}}\n",
        n = w.full_taps,
        frac = w.fraction,
        dt = p(dt_s),
    );
    if len == 0 {
        let _ = write!(
            out,
            "\nstatic void win_push({name}_state *s, double v)\n{{\n    (void)s;\n    (void)v;\n}}\n"
        );
        return;
    }
    let leave = if w.full_taps > 0 {
        format!(
            "    s->win_sum += v - s->win[(s->win_head + {len} - {full}) % {len}];\n",
            full = w.full_taps
        )
    } else {
        String::new()
    };
    let _ = write!(
        out,
        "\n/* Appends the sample held over the interval that just ended; the running sum is\n \
         * re-summed from the ring once per {len} pushes so that rounding cannot accumulate. */\n\
         static void win_push({name}_state *s, double v)\n{{\n{leave}\
         \x20   s->win[s->win_head] = v;\n\
         \x20   s->win_head = (s->win_head + 1) % {len};\n\
         \x20   s->win_pushes += 1;\n\
         \x20   if (s->win_pushes >= {len}) {{\n\
         \x20       double acc = -0.0;\n\
         \x20       long i;\n\
         \x20       for (i = {skip}; i < {len}; ++i) {{\n\
         \x20           acc += s->win[(s->win_head + i) % {len}];\n\
         \x20       }}\n\
         \x20       s->win_sum = acc;\n\
         \x20       s->win_pushes = 0;\n\
         \x20   }}\n}}\n",
        skip = len - w.full_taps,
    );
}

fn window_init(w: WindowTaps) -> String {
    let len = w.ring_len();
    format!(
        "    for (i = 0; i < {}; ++i) {{\n        s->win[i] = 0.0;\n    }}\n    s->win_sum = 0.0;\n    s->win_head = 0;\n    s->win_pushes = 0;\n",
        len.max(1)
    )
}

fn state_type(h: &mut String, name: &str, fields: &str) {
    let _ = write!(h, "typedef struct {{\n{fields}}} {name}_state;\n\n");
}

/// The proposed controller's C (appends to the header `h` and the source `c`).
pub(super) fn proposed(
    h: &mut String,
    c: &mut String,
    name: &str,
    d: &SmithDiscrete,
) -> Result<()> {
    c.push_str(SS_FNS);
    c.push('\n');
    let pf = d
        .prefilter
        .as_ref()
        .map(|b| Ss::new(c, name, "h", "prefilter", b))
        .transpose()?;
    let c0 = Ss::new(c, name, "c0", "c0", &d.c0)?;
    let ri = Ss::new(c, name, "r", "r_eps_inv", &d.r_eps_inv)?;
    let mut fields = String::new();
    let mut init = String::new();
    for b in pf.iter().chain([&c0, &ri]) {
        b.members(&mut fields);
        b.init(&mut init);
    }
    let mut win = String::new();
    window(&mut win, name, d.window, d.dt_s, &mut fields);
    state_type(h, name, &fields);
    c.push_str(&win);
    let k = p(d.k_hat);
    let rf = pf.as_ref().map_or_else(
        || "    rf = r;\n".to_owned(),
        |h| format!("    rf = {};\n{}", h.output("r"), h.advance("r")),
    );
    let v_eff = if ri.d != 0.0 {
        format!("({k} * u - {}) / {}", ri.free(), p(ri.d))
    } else {
        "v".to_owned()
    };
    let x_eff = if c0.d != 0.0 {
        format!("x + (v_eff - v) / {}", p(c0.d))
    } else {
        "x".to_owned()
    };
    let _ = write!(
        c,
        "\nvoid {name}_init({name}_state *s)\n{{\n    long i;\n{init}{win_init}}}\n\n\
         /* u = R^eps^-1/K^ . C0/(1 + C0 W) . (H r - y), W the window; under the limit the\n \
         * blocks are conditioned on the applied torque (see flexarm's realtime::smith). */\n\
         double {name}_step({name}_state *s, double r, double y)\n{{\n\
         \x20   double rf, e, w, x, v, u_pre, u, x_eff, v_eff;\n{rf}\
         \x20   e = rf - y;\n\
         \x20   w = win_value(s);\n\
         \x20   x = e - w;\n\
         \x20   v = {v};\n\
         \x20   u_pre = ({r_out}) / {k};\n{limit}\
         \x20   if (u == u_pre) {{\n        x_eff = x;\n        v_eff = v;\n    }} else {{\n\
         \x20       v_eff = {v_eff};\n        x_eff = {x_eff};\n    }}\n\
         {adv_c0}{adv_r}\
         \x20   win_push(s, v_eff);\n\
         \x20   return u;\n}}\n",
        win_init = window_init(d.window),
        v = c0.output("x"),
        r_out = ri.output("v"),
        limit = clamp_code("u = ", "u_pre", d.torque_limit_nm),
        adv_c0 = c0.advance("x_eff"),
        adv_r = ri.advance("v_eff"),
    );
    Ok(())
}

/// The baseline's C (appends to the header `h` and the source `c`).
pub(super) fn baseline(
    h: &mut String,
    c: &mut String,
    name: &str,
    d: &BaselineDiscrete,
) -> Result<()> {
    c.push_str(SS_FNS);
    c.push('\n');
    let m = Ss::new(c, name, "m", "m", &d.m)?;
    let mut fields = String::new();
    let mut init = String::new();
    m.members(&mut fields);
    m.init(&mut init);
    fields.push_str("    double ym0;\n");
    let mut win = String::new();
    window(&mut win, name, d.window, d.dt_s, &mut fields);
    state_type(h, name, &fields);
    c.push_str(&win);
    let kv = p(d.tuning.kv);
    let _ = write!(
        c,
        "\nvoid {name}_init({name}_state *s)\n{{\n    long i;\n{init}    s->ym0 = 0.0;\n{win_init}}}\n\n\
         /* Matausek-Micic modified Smith predictor (flexarm's reconstruction, realtime::baseline):\n \
         * model ym0 = (Kv/s) ur, delayed model ym0 - Kv W(ur), u = ur - M e. */\n\
         double {name}_step({name}_state *s, double r, double y)\n{{\n\
         \x20   double ym0, ym0_delayed, e, ur, m_out, u_pre, u, ur_eff;\n\
         \x20   ym0 = s->ym0;\n\
         \x20   ym0_delayed = ym0 - {kv} * win_value(s);\n\
         \x20   e = y - ym0_delayed;\n\
         \x20   ur = {kr} * (r - ym0 - e);\n\
         \x20   m_out = {m_out};\n\
         \x20   u_pre = ur - m_out;\n{limit}\
         \x20   ur_eff = ur + (u - u_pre);\n\
         {adv_m}\
         \x20   s->ym0 += {kv} * {dt} * ur_eff;\n\
         \x20   win_push(s, ur_eff);\n\
         \x20   return u;\n}}\n",
        win_init = window_init(d.window),
        kr = p(d.kr),
        m_out = m.output("e"),
        limit = clamp_code("u = ", "u_pre", d.torque_limit_nm),
        adv_m = m.advance("e"),
        dt = p(d.dt_s),
    );
    Ok(())
}
