//! Coverage: every design the mathematics allows is produced, over the documented ranges.
//!
//! 10 000 seeded random designs (four chunks of 2 500, seeds `SEED + k`) draw `a`, `e`, `f`, `ωd`, `K̂`, `T̂d` log-uniformly over the
//! documented ranges of `flexarm_control::design` (`T̂d` a whole number of 1 ms samples), the
//! controller's model of the flexible modes (the paper's `R̂0` with `ε ∈ [0.1, 1] ms`, or
//! none) and a plant mismatch `K/K̂`, `Td/T̂d` over the documented ranges (plant: the
//! paper's `R0`). For every one (the interpolation (10)–(11) always has a solution: its
//! determinant is `−ωd³`):
//! - [`SmithDesign::new`] and the 1 ms [`DiscreteSmith`] are produced (0 refusals);
//! - `b, c, d` agree with the closed-form solution of (10)–(11) written here;
//! - GM, PM, DM and VM over the analysis band `[1e-3, 3e3]` rad/s, and the stability verdict,
//!   agree with an independent evaluation written here from the paper's formulas (exact
//!   `e^{−jωT}`, `C0` of eq. 13 from this test's `b, c, d`, the paper's `R0` of eq. 18, and
//!   the argument principle on `Φ(s)/(s + 1)⁴`, see [`unstable_count`]) to 1e-6 relative.
//!
//! **Discrete residual.** On a seeded subset (every 25th design of each chunk: 400) the
//! discrete closed loop on the nominal plant (`K = K̂`, `Td = T̂d`, the paper's `R0`) is
//! simulated at 1 ms with a unit sinusoidal input disturbance at ωd; whenever that loop is
//! stable (crate verdict, confirmed independently) `|y|` is at most 1e-9 over the final
//! stretch of the run. The nominal discrete loop is not exactly the designed one (the
//! unmodelled roll-off `(1 + εs)⁻²`, or the ignored flexible modes, move its poles; its
//! slowest pole can decay several times slower than the slowest designed one), so the run
//! length is measured, not predicted: the run goes on in blocks of two periods until the
//! response has converged or its envelope stops decreasing (see [`sine_run`]). No design
//! with a stable nominal loop is left out.
//!
//! **Tiers.** The 10 000 designs are the long tier (`coverage_chunk_*`, `#[ignore]`d; `.ci/run`
//! runs them with `-- --ignored`); the normal tier's `coverage_sample` checks every
//! [`SAMPLE_STRIDE`]-th design of each chunk (1 000, the same draws).

use std::f64::consts::PI;

use num_complex::Complex64;

use flexarm_control::analysis::{FreqGrid, OpenLoop};
use flexarm_control::design::{
    A_RANGE, DELAY_HAT_RANGE_S, DISTURBANCE_FREQ_RANGE_RAD_S, DesignParams, E_RANGE, F_RANGE,
    GAIN_HAT_RANGE, PLANT_DELAY_RATIO_RANGE, PLANT_GAIN_RATIO_RANGE, Prefilter, R0Hat, SmithDesign,
};
use flexarm_control::realtime::{DiscreteSmith, RealTimeController};
use flexarm_control::sim::{LinearLoop, Scenario};
use flexarm_control::{PlantModel, SplitMix64};

/// Designs per test function (four functions, run in parallel by the test harness).
const DESIGNS: usize = 2_500;
/// The normal tier's coverage sample: design `i` of each chunk when `i % SAMPLE_STRIDE == 0`
/// (the long tier, `#[ignore]`d, checks every design).
const SAMPLE_STRIDE: usize = 10;
const RESIDUAL_EVERY: usize = 25;
const DT_S: f64 = 1e-3;
const SEED: u64 = 0x5EED_C0DE;
const BAND: [f64; 2] = [1e-3, 3e3];

fn log_uniform(rng: &mut SplitMix64, range: [f64; 2]) -> f64 {
    (range[0].ln() + (range[1].ln() - range[0].ln()) * rng.next_f64()).exp()
}

/// One random draw.
#[derive(Debug, Clone, Copy)]
struct Draw {
    a: f64,
    e: f64,
    f: f64,
    wd: f64,
    k_hat: f64,
    td_hat: f64,
    epsilon: Option<f64>,
    k: f64,
    td: f64,
}

fn whole_samples(t: f64) -> f64 {
    ((t / DT_S).round().max(1.0)) * DT_S
}

fn draw(rng: &mut SplitMix64) -> Draw {
    let k_hat = log_uniform(rng, GAIN_HAT_RANGE);
    let td_hat = whole_samples(log_uniform(rng, DELAY_HAT_RANGE_S));
    Draw {
        a: log_uniform(rng, A_RANGE),
        e: log_uniform(rng, E_RANGE),
        f: log_uniform(rng, F_RANGE),
        wd: log_uniform(rng, DISTURBANCE_FREQ_RANGE_RAD_S),
        k_hat,
        td_hat,
        epsilon: (rng.next_f64() < 0.75).then(|| log_uniform(rng, [1e-4, 1e-3])),
        k: k_hat * log_uniform(rng, PLANT_GAIN_RATIO_RANGE),
        td: whole_samples(td_hat * log_uniform(rng, PLANT_DELAY_RATIO_RANGE)),
    }
}

fn params(d: &Draw) -> DesignParams {
    DesignParams {
        a: d.a,
        e: d.e,
        f: d.f,
        disturbance_freq_rad_s: d.wd,
        gain_hat: d.k_hat,
        delay_hat_s: d.td_hat,
        r0_hat: d.epsilon.map(|_| R0Hat::from_model(&PlantModel::paper())),
        epsilon_s: d.epsilon.unwrap_or(0.0),
        prefilter: Prefilter::Auto,
    }
}

// ---------------------------------------------------------------- independent evaluation

/// `(b, c, d)` of (10)–(11) in closed form: `d = f·a(1 + aT̂d)`,
/// `b(jω)² + c(jω) + d = Q(jωd)(f − ωd² + jeωd)`.
fn interpolation(d: &Draw) -> (f64, f64, f64) {
    let (a, w, t) = (d.a, d.wd, d.td_hat);
    let jw = Complex64::new(0.0, w);
    let z = Complex64::from_polar(1.0, -w * t);
    let q = (jw + a - a * z) * (jw + a) / (jw * z);
    let rhs = q * Complex64::new(d.f - w * w, d.e * w);
    let dd = d.f * a * (1.0 + a * t);
    ((dd - rhs.re) / (w * w), rhs.im / w, dd)
}

fn horner(c: &[f64], s: Complex64) -> Complex64 {
    c.iter()
        .rev()
        .fold(Complex64::new(0.0, 0.0), |acc, &x| acc * s + x)
}

/// The loop of the paper, eq. (20), built from this file's formulas only.
struct Loop {
    /// `N0`, `D0` of eq. (13), ascending powers.
    n0: [f64; 4],
    d0: [f64; 4],
    k_ratio: f64,
    td: f64,
    td_hat: f64,
    epsilon: Option<f64>,
}

/// The paper's `R0(s)`, eq. (18).
fn r0(s: Complex64) -> Complex64 {
    let quad = |w: f64, z: f64| (s / w) * (s / w) + 2.0 * z * s / w + 1.0;
    quad(115.0, 0.22) / (quad(125.0, 0.06) * quad(95.0, 0.15))
}

impl Loop {
    fn new(d: &Draw, (b, c, dd): (f64, f64, f64)) -> Self {
        let (a, e, f) = (d.a, d.e, d.f);
        let (l1, l2, l3) = (e + a, f + a * e, a * f);
        Self {
            n0: [a * l3, l2 * a + dd, l1 * a + c, a + b],
            d0: [l3 - dd, l2 - c, l1 - b, 1.0],
            k_ratio: d.k / d.k_hat,
            td: d.td,
            td_hat: d.td_hat,
            epsilon: d.epsilon,
        }
    }

    /// `R0(s)·R̂ε⁻¹(s)` (the plant's flexible part times the controller's inverse).
    fn flex(&self, s: Complex64) -> Complex64 {
        match self.epsilon {
            None => r0(s),
            Some(eps) => {
                let roll = 1.0 + eps * s;
                1.0 / (roll * roll)
            }
        }
    }

    /// `G(jω) = (K/K̂)·R0·R̂ε⁻¹·C0 e^{−jωTd} / (jω + C0 (1 − e^{−jωT̂d}))`.
    fn g(&self, w: f64) -> Complex64 {
        let s = Complex64::new(0.0, w);
        let c0 = horner(&self.n0, s) / horner(&self.d0, s);
        let num = c0 * Complex64::from_polar(self.k_ratio, -w * self.td) * self.flex(s);
        num / (s + c0 * (1.0 - Complex64::from_polar(1.0, -w * self.td_hat)))
    }

    /// `Φ(s)/(s + 1)⁴` with `Φ = s·D0 + N0 − N0 e^{−T̂d s} + (K/K̂) R0 R̂ε⁻¹ N0 e^{−Td s}`:
    /// the closed-loop characteristic function divided by the stable `D_R0·K̂·D_r` (see
    /// [`unstable_count`]).
    fn phi_normalised(&self, w: f64) -> Complex64 {
        let s = Complex64::new(0.0, w);
        let (n0, d0) = (horner(&self.n0, s), horner(&self.d0, s));
        let delayed = Complex64::from_polar(1.0, -w * self.td_hat);
        let plant = Complex64::from_polar(self.k_ratio, -w * self.td) * self.flex(s);
        let phi = s * d0 + n0 - n0 * delayed + plant * n0;
        phi / (s + 1.0).powi(4)
    }

    fn max_delay(&self) -> f64 {
        self.td.max(self.td_hat)
    }
}

/// The frequencies `lo … hi`: relative steps of 0.4 % and no step rotating a delay of `tau`
/// by more than 0.25 rad.
fn sweep(lo: f64, hi: f64, tau: f64) -> Vec<f64> {
    let mut out = vec![lo];
    let mut w = lo;
    while w < hi {
        w = (w + (4e-3 * w).min(0.25 / tau)).min(hi);
        out.push(w);
    }
    out
}

/// The sign change of `f` between `lo` and `hi` (`f(lo)`, `f(hi)` of opposite signs) by the
/// Illinois variant of regula falsi, to 1e-14 relative.
fn bisect(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let (mut a, mut b) = (lo, hi);
    let (mut fa, mut fb) = (f(a), f(b));
    let mut side = 0;
    for _ in 0..300 {
        if (b - a).abs() <= 1e-14 * b.abs() {
            break;
        }
        let mut x = (a * fb - b * fa) / (fb - fa);
        if !(x > a && x < b) {
            x = 0.5 * (a + b);
        }
        let fx = f(x);
        if fx == 0.0 {
            return x;
        }
        if (fx >= 0.0) == (fa >= 0.0) {
            (a, fa) = (x, fx);
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            (b, fb) = (x, fx);
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
        if !(fa.is_finite() && fb.is_finite()) {
            // Across a pole: plain bisection from here on.
            return bisect_plain(f, a, b);
        }
    }
    0.5 * (a + b)
}

fn bisect_plain(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let flo = f(lo) >= 0.0;
    while hi - lo > 1e-14 * hi {
        let mid = 0.5 * (lo + hi);
        if (f(mid) >= 0.0) == flo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn golden_min(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> (f64, f64) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - r * (hi - lo), lo + r * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if f1 < f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - r * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + r * (hi - lo);
            f2 = f(x2);
        }
        if hi - lo <= 1e-13 * hi {
            break;
        }
    }
    if f1 < f2 { (x1, f1) } else { (x2, f2) }
}

/// Summary margins (definitions as the analysis module documents them: PM smallest in
/// magnitude, GM with the smallest |ln GM|, DM the minimum over gain crossings, VM).
#[derive(Debug)]
struct Summary {
    gm: Option<f64>,
    pm_deg: Option<f64>,
    dm_s: Option<f64>,
    vm: f64,
}

fn margins(lp: &Loop) -> Summary {
    let freqs = sweep(BAND[0], BAND[1], lp.td + lp.td_hat);
    let gs: Vec<Complex64> = freqs.iter().map(|&w| lp.g(w)).collect();
    let lms: Vec<f64> = gs.iter().map(|g| g.norm().ln()).collect();
    let lm = |w: f64| lp.g(w).norm().ln();
    let im = |w: f64| lp.g(w).im;
    let mut gain_w = Vec::new();
    // Phase-crossing brackets with a lower estimate of |ln GM| over the bracket (the smaller
    // end value minus twice the change across it).
    let mut phase_brackets = Vec::new();
    for i in 0..freqs.len() - 1 {
        let (g0, g1) = (gs[i], gs[i + 1]);
        if (lms[i] >= 0.0) != (lms[i + 1] >= 0.0) {
            gain_w.push(bisect(&lm, freqs[i], freqs[i + 1]));
        }
        if (g0.im >= 0.0) != (g1.im >= 0.0) && (g0.re < 0.0 || g1.re < 0.0) {
            let low = lms[i].abs().min(lms[i + 1].abs()) - 2.0 * (lms[i + 1] - lms[i]).abs();
            phase_brackets.push((low, i));
        }
        if i > 0 {
            // A pair of gain crossings between two samples.
            let (ln_l, ln_m, ln_r) = (lms[i - 1], lms[i], lms[i + 1]);
            // Refined only if the extremum can reach 0 dB: within twice the larger change to
            // a neighbour (a sampled parabola's apex is within a quarter of it, a V's within
            // one).
            let reach = 2.0 * (ln_m - ln_l).abs().max((ln_m - ln_r).abs());
            let peak = ln_m > ln_l && ln_m > ln_r && ln_l < 0.0 && ln_m < 0.0 && ln_r < 0.0;
            let notch = ln_m < ln_l && ln_m < ln_r && ln_l > 0.0 && ln_m > 0.0 && ln_r > 0.0;
            if (peak && ln_m + reach >= 0.0) || (notch && ln_m - reach <= 0.0) {
                let sign = if peak { 1.0 } else { -1.0 };
                let (we, ve) = golden_min(&|w| -sign * lm(w), freqs[i - 1], freqs[i + 1]);
                let ext = -sign * ve;
                if (peak && ext > 0.0) || (notch && ext < 0.0) {
                    gain_w.push(bisect(&lm, freqs[i - 1], we));
                    gain_w.push(bisect(&lm, we, freqs[i + 1]));
                }
            }
        }
    }
    // GM: the phase crossing with the smallest |ln GM|; brackets in increasing order of their
    // lower estimate, until no remaining one can beat the best.
    phase_brackets.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut gm: Option<f64> = None;
    for &(low, i) in &phase_brackets {
        if gm.is_some_and(|g| low > g.ln().abs()) {
            break;
        }
        let w = bisect(&im, freqs[i], freqs[i + 1]);
        let g = lp.g(w);
        // A sign flip through an imaginary-axis pole is not a crossing.
        if g.re < 0.0 && g.im.abs() <= 1e-6 * g.norm() {
            let margin = 1.0 / g.norm();
            if gm.is_none_or(|b| margin.ln().abs() < b.ln().abs()) {
                gm = Some(margin);
            }
        }
    }
    // VM: the sampled minimum, and every sampled local minimum that could hide a deeper dip
    // (its value minus twice the larger change of G to a neighbour) refined.
    let dist: Vec<f64> = gs.iter().map(|g| (g + 1.0).norm()).collect();
    let grid_min = dist.iter().copied().fold(f64::INFINITY, f64::min);
    let mut vm = grid_min;
    for i in 1..freqs.len() - 1 {
        let (l, m, r) = (dist[i - 1], dist[i], dist[i + 1]);
        let change = (gs[i] - gs[i - 1]).norm().max((gs[i + 1] - gs[i]).norm());
        if m <= l && m <= r && m - 2.0 * change <= grid_min {
            let (_, v) = golden_min(&|w| (lp.g(w) + 1.0).norm(), freqs[i - 1], freqs[i + 1]);
            vm = vm.min(v);
        }
    }
    let mut pm: Option<f64> = None;
    let mut dm: Option<f64> = None;
    for &w in &gain_w {
        let phi = lp.g(w).arg();
        let mut p = phi + PI;
        if p > PI {
            p -= 2.0 * PI;
        }
        let lag = (phi + PI).rem_euclid(2.0 * PI) / w;
        if pm.is_none_or(|q| p.abs() < q.abs()) {
            pm = Some(p);
        }
        dm = Some(dm.map_or(lag, |d| d.min(lag)));
    }
    Summary {
        gm,
        pm_deg: pm.map(f64::to_degrees),
        dm_s: dm,
        vm,
    }
}

/// Right-half-plane zeros of the closed loop, independently: `χ/s = D_R0·K̂·D_r·Φ` with
/// `D_R0`, `D_r` stable, so the count is that of `Φ`. `F = Φ/(s + 1)⁴` has no right-half-plane
/// pole and tends to 1 on the large semicircle (the loop is retarded), and `F(0) > 0`; by the
/// argument principle `Z = −Δ_{ω: 0 → ∞} arg F(jω)/π`. The phase is tracked with steps that
/// rotate no delay by more than 0.1 rad (halved while the phase moves by more than 0.3 rad)
/// up to the frequency beyond which `|F − 1| < 1/2` is guaranteed.
fn unstable_count(lp: &Loop) -> i64 {
    // |F − 1| ≤ Σ|coefficients|·ω³/ω⁴ for ω ≥ 1 (numerator of degree ≤ 3 after removing s⁴).
    let mut rest = [0.0; 4];
    let binom = [1.0, 4.0, 6.0, 4.0];
    for k in 0..4 {
        let s_d0 = if k == 0 { 0.0 } else { lp.d0[k - 1] };
        rest[k] = s_d0 - binom[k];
    }
    let flex_max = if lp.epsilon.is_some() {
        1.0
    } else {
        // |R0(jω)| on a fine grid, with a margin.
        1.5 * sweep(1.0, 1e4, 1e-3)
            .iter()
            .map(|&w| r0(Complex64::new(0.0, w)).norm())
            .fold(1.0, f64::max)
    };
    let bound: f64 = rest.iter().map(|c| c.abs()).sum::<f64>()
        + (2.0 + lp.k_ratio * flex_max) * lp.n0.iter().map(|c| c.abs()).sum::<f64>();
    let w_end = (4.0 * bound).max(10.0);
    let tau = lp.max_delay();
    // |delayed terms of F| ≤ bound_d/ω for ω ≥ 1: a step of h rotates them by τh and moves F
    // by at most (bound_d/ω)·τh.
    let bound_d = (1.0 + lp.k_ratio * flex_max) * lp.n0.iter().map(|c| c.abs()).sum::<f64>();
    let mut w = 0.0;
    let mut prev = lp.phi_normalised(0.0);
    assert!(
        prev.re > 0.0 && prev.im.abs() < 1e-12 * prev.re,
        "F(0) = {prev}"
    );
    let mut total = 0.0;
    while w < w_end {
        let rho = (bound_d / w.max(1.0)).min(1.0);
        let mut h = (2e-3 * w).max(1e-3).min(0.1 / (tau * rho)).min(w_end - w);
        loop {
            let next = lp.phi_normalised(w + h);
            let d = (next / prev).arg();
            if d.abs() <= 0.3 || h < 1e-12 * (w + 1.0) {
                total += d;
                prev = next;
                w += h;
                break;
            }
            h *= 0.5;
        }
    }
    total += (Complex64::new(1.0, 0.0) / prev).arg();
    let z = -total / PI;
    assert!((z - z.round()).abs() < 1e-3, "Z = {z}");
    z.round() as i64
}

fn rel_close(x: f64, y: f64, tol: f64) -> bool {
    (x - y).abs() <= tol * x.abs().max(y.abs()).max(1e-300)
}

fn check_option(name: &str, i: usize, ours: Option<f64>, crate_value: Option<f64>) {
    match (ours, crate_value) {
        (Some(x), Some(y)) => assert!(rel_close(x, y, 1e-6), "design {i}: {name} {x} vs {y}"),
        (None, None) => {}
        _ => panic!("design {i}: {name} {ours:?} vs {crate_value:?}"),
    }
}

// ---------------------------------------------------------------- the test

/// The normal tier: every [`SAMPLE_STRIDE`]-th design of the four chunks.
#[test]
fn coverage_sample() {
    for k in 0..4 {
        coverage_chunk(k, SAMPLE_STRIDE);
    }
}

#[test]
#[ignore = "long tier: 2,500 designs (cargo test -- --ignored)"]
fn coverage_chunk_0() {
    coverage_chunk(0, 1);
}

#[test]
#[ignore = "long tier: 2,500 designs (cargo test -- --ignored)"]
fn coverage_chunk_1() {
    coverage_chunk(1, 1);
}

#[test]
#[ignore = "long tier: 2,500 designs (cargo test -- --ignored)"]
fn coverage_chunk_2() {
    coverage_chunk(2, 1);
}

#[test]
#[ignore = "long tier: 2,500 designs (cargo test -- --ignored)"]
fn coverage_chunk_3() {
    coverage_chunk(3, 1);
}

/// Every `stride`-th design of chunk `k` (seed `SEED + k`; all of them drawn) is produced and
/// agrees with the independent evaluation; see the module docs.
fn coverage_chunk(k: u64, stride: usize) {
    let mut rng = SplitMix64::new(SEED + k);
    let mut stable = 0;
    for i in 0..DESIGNS {
        let dr = draw(&mut rng);
        if i % stride != 0 {
            continue;
        }
        let p = params(&dr);
        let design = SmithDesign::new(&p).unwrap_or_else(|e| panic!("design {i} {dr:?}: {e}"));
        let dt_ok = DiscreteSmith::from_design(&design, DT_S, None);
        assert!(dt_ok.is_ok(), "design {i} {dr:?}: {:?}", dt_ok.err());

        let (b, c, d) = interpolation(&dr);
        let scale = b.abs().max(c.abs()).max(d.abs());
        for (name, ours, theirs) in [
            ("b", b, design.b()),
            ("c", c, design.c()),
            ("d", d, design.d()),
        ] {
            assert!(
                (ours - theirs).abs() <= 1e-9 * scale,
                "design {i}: {name} {ours} vs {theirs}"
            );
        }

        let plant = PlantModel {
            gain: dr.k,
            delay_s: dr.td,
            ..PlantModel::paper()
        };
        let ol = OpenLoop::from_plant(&plant, &design.c1()).expect("open loop");
        let m = ol
            .margins(&FreqGrid::log(BAND[0], BAND[1], 20_000).expect("grid"))
            .expect("margins");
        let verdict = ol.stability().expect("verdict");
        let lp = Loop::new(&dr, (b, c, d));
        let ours = margins(&lp);
        check_option("GM", i, ours.gm, m.gm());
        check_option("PM", i, ours.pm_deg, m.pm_deg());
        check_option("DM", i, ours.dm_s, m.dm_s());
        assert!(
            rel_close(ours.vm, m.vector_margin, 1e-6),
            "design {i} {dr:?}: VM {} vs {} at {} rad/s",
            ours.vm,
            m.vector_margin,
            m.vector_margin_freq_rad_s
        );
        let z = unstable_count(&lp);
        assert_eq!(
            z, verdict.unstable_poles as i64,
            "design {i} {dr:?}: unstable poles"
        );
        stable += usize::from(z == 0);
    }
    eprintln!(
        "chunk {k}: {} designs, {stable} stable on their plant",
        DESIGNS.div_ceil(stride)
    );
}

// ---------------------------------------------------------------- discrete residual

/// Largest `|y|` allowed over the final stretch of the sinusoid run.
const RESIDUAL_BOUND: f64 = 1e-9;
/// The final stretch (fraction of the run) over which `|y| ≤ RESIDUAL_BOUND` must hold.
const FINAL_FRACTION: f64 = 0.2;
/// No run is longer than this (s); reaching it fails the test.
const RUN_CAP_S: f64 = 20_000.0;

/// How the sinusoid run on the nominal plant ended.
#[derive(Debug)]
struct SineRun {
    /// `max |y|` over the final stretch (the last `FINAL_FRACTION` of the run, at least two
    /// periods).
    final_max: f64,
    /// Simulated time (s).
    duration_s: f64,
    /// `max |y|` of each block of two periods, in order.
    blocks: Vec<f64>,
    /// Why the run stopped.
    stop: &'static str,
}

fn max_of(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

/// Runs the discrete loop (1 ms `DiscreteSmith` on the exact-ZOH nominal plant) with a unit
/// sinusoidal input disturbance at ωd, in blocks of two periods, **until the measured
/// response has converged**: the transient decays at the rate of the slowest pole of the
/// *actual* discrete closed loop (the unmodelled roll-off `(1 + εs)⁻²` or the ignored flexible
/// modes move it away from the designed poles, and it can be several times slower), so the
/// length is read off the response instead of being sized from the design. Stops when
/// - `|y| ≤ RESIDUAL_BOUND` over the final stretch (the last `FINAL_FRACTION` of the run, at
///   least two periods) after at least `T̂d` plus two periods: converged;
/// - after `40/σ` (σ the slowest designed decay rate) the largest `|y|` over the last quarter
///   of the run is at least 0.9 × that of the quarter before: the envelope has stopped
///   decreasing (a persistent residual);
/// - `RUN_CAP_S` is reached.
fn sine_run(design: &SmithDesign, nominal: &PlantModel, dr: &Draw, sigma: f64) -> SineRun {
    let mut ctrl = DiscreteSmith::from_design(design, DT_S, None).expect("controller");
    let mut lin = LinearLoop::new(nominal, DT_S).expect("linear plant");
    let disturbance = Scenario::input_sine(0.0, 1.0, dr.wd).disturbance;
    let period = 2.0 * PI / dr.wd;
    let block = ((2.0 * period / DT_S).ceil()) as usize;
    let settle_s = dr.td_hat + 2.0 * period;
    let mut blocks = Vec::new();
    let mut k = 0usize;
    loop {
        let mut peak: f64 = 0.0;
        for _ in 0..block {
            let y = lin.output();
            let u = ctrl.step(0.0, y);
            assert!(y.is_finite() && u.is_finite(), "design {dr:?}: not finite");
            peak = peak.max(y.abs());
            lin.advance(u + disturbance.eval(k as f64 * DT_S));
            k += 1;
        }
        blocks.push(peak);
        let duration_s = k as f64 * DT_S;
        let n = blocks.len();
        let tail = ((FINAL_FRACTION * n as f64).ceil() as usize).max(1);
        let final_max = max_of(&blocks[n - tail..]);
        let stop = if duration_s >= settle_s && final_max <= RESIDUAL_BOUND {
            Some("converged")
        } else if duration_s >= 40.0 / sigma
            && n >= 8
            && max_of(&blocks[n - n / 4..]) >= 0.9 * max_of(&blocks[n / 2..n - n / 4])
        {
            Some("envelope stopped decreasing")
        } else if duration_s >= RUN_CAP_S {
            Some("run cap reached")
        } else {
            None
        };
        if let Some(stop) = stop {
            return SineRun {
                final_max,
                duration_s,
                blocks,
                stop,
            };
        }
    }
}

/// The slowest decay rate of the designed closed-loop poles `−a` (double) and the roots of
/// `s² + es + f`.
fn designed_decay_rate(dr: &Draw) -> f64 {
    dr.a.min(if dr.e * dr.e >= 4.0 * dr.f {
        (dr.e - (dr.e * dr.e - 4.0 * dr.f).sqrt()) / 2.0
    } else {
        dr.e / 2.0
    })
}

#[test]
fn residual_chunk_0() {
    residual_chunk(0);
}

#[test]
fn residual_chunk_1() {
    residual_chunk(1);
}

#[test]
fn residual_chunk_2() {
    residual_chunk(2);
}

#[test]
fn residual_chunk_3() {
    residual_chunk(3);
}

/// Every `RESIDUAL_EVERY`-th design of chunk `k`: when its discrete loop on the nominal plant
/// (`K = K̂`, `Td = T̂d`, the paper's `R0`) is stable (crate verdict, confirmed by
/// [`unstable_count`]), the sinusoid at ωd is rejected to `RESIDUAL_BOUND` once the measured
/// transient has died out (see [`sine_run`]). None is left out.
fn residual_chunk(k: u64) {
    let mut rng = SplitMix64::new(SEED + k);
    let (mut checked, mut unstable) = (0, 0);
    let (mut longest_s, mut worst): (f64, f64) = (0.0, 0.0);
    for i in 0..DESIGNS {
        let dr = draw(&mut rng);
        if i % RESIDUAL_EVERY != 0 {
            continue;
        }
        let design = SmithDesign::new(&params(&dr)).unwrap_or_else(|e| panic!("design {i}: {e}"));
        let nominal = PlantModel {
            gain: dr.k_hat,
            delay_s: dr.td_hat,
            ..PlantModel::paper()
        };
        let verdict = OpenLoop::from_plant(&nominal, &design.c1())
            .and_then(|o| o.stability())
            .expect("verdict");
        let nominal_draw = Draw {
            k: dr.k_hat,
            td: dr.td_hat,
            ..dr
        };
        let ours = unstable_count(&Loop::new(&nominal_draw, interpolation(&dr)));
        assert_eq!(ours, verdict.unstable_poles as i64, "design {i} {dr:?}");
        if !verdict.is_stable() {
            unstable += 1;
            continue;
        }
        let run = sine_run(&design, &nominal, &dr, designed_decay_rate(&dr));
        let n = run.blocks.len();
        assert!(
            run.final_max <= RESIDUAL_BOUND,
            "design {i} {dr:?}: {} after {} s, residual {:.3e}; block maxima from {:.3e} to {:.3e}",
            run.stop,
            run.duration_s,
            run.final_max,
            run.blocks[0],
            run.blocks[n - 1]
        );
        longest_s = longest_s.max(run.duration_s);
        worst = worst.max(run.final_max);
        checked += 1;
    }
    eprintln!(
        "chunk {k}: residual checked on {checked} designs with a stable nominal loop (worst \
         {worst:.2e}, longest run {longest_s:.0} s), {unstable} nominal loops unstable"
    );
    assert!(checked >= 50, "{checked}");
}
