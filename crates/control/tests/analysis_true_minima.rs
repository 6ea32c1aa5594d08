//! Issue 25, item 2: every margin is the true extremum, not the grid's reading.
//!
//! The truth is computed here, independently of the analysis code: the loop
//! `L(jω) = K/(jω) · R0(jω) · e^{-jωTd} · C1(jω)` is evaluated from the physical parameters
//! (the plant's pole pairs, eq. (13) for `C0` with the design's `b, c, d`, eq. (2) for `C1`,
//! `e^{-jωT}` exact), on a 200,000-point log grid, then refined locally (golden section around
//! every low local minimum and a fine geometric scan on both sides of the controller's poles
//! `±jωd`, where the dip of `|1 + L|` can be far narrower than any grid).

use flexarm_control::PlantModel;
use flexarm_control::SplitMix64;
use flexarm_control::analysis::{VmMapSpec, vm_map};
use flexarm_control::design::{DesignParams, SmithDesign};
use num_complex::Complex64;

type C = Complex64;

/// `s²/ω² + 2ζ s/ω + 1` at `s`.
fn pair(s: C, w: f64, z: f64) -> C {
    s * s / (w * w) + s * (2.0 * z / w) + 1.0
}

/// `R0(s)` of a plant model, factor by factor.
fn r0(p: &PlantModel, s: C) -> C {
    let mut r = 1.0 / pair(s, p.motor.freq_rad_s, p.motor.damping);
    for m in &p.modes {
        r *= pair(s, m.antiresonance_rad_s, m.antiresonance_damping)
            / pair(s, m.resonance_rad_s, m.resonance_damping);
    }
    r
}

/// The controller `C1(jω)` of eq. (2) from its parameters, with `R̂0` the model `model`
/// (`None`: `R̂ε⁻¹ = 1`).
struct Controller {
    a: f64,
    e: f64,
    f: f64,
    b: f64,
    c: f64,
    d: f64,
    gain_hat: f64,
    delay_hat_s: f64,
    epsilon_s: f64,
    model: Option<PlantModel>,
}

impl Controller {
    fn new(p: &DesignParams, model: Option<PlantModel>) -> Self {
        let d = SmithDesign::new(p).expect("design");
        Self {
            a: p.a,
            e: p.e,
            f: p.f,
            b: d.b(),
            c: d.c(),
            d: d.d(),
            gain_hat: p.gain_hat,
            delay_hat_s: p.delay_hat_s,
            epsilon_s: p.epsilon_s,
            model,
        }
    }

    fn eval(&self, w: f64) -> C {
        let s = C::new(0.0, w);
        let (a, e, f) = (self.a, self.e, self.f);
        let q = self.b * s * s + self.c * s + self.d;
        let c0 = (a * (s + a) * (s * s + e * s + f) + s * q) / ((s + a) * (s * s + e * s + f) - q);
        let delay = C::from_polar(1.0, -w * self.delay_hat_s);
        let inner = c0 / (1.0 + c0 * (1.0 - delay) / s);
        let r_inv = match &self.model {
            Some(m) => 1.0 / (r0(m, s) * (1.0 + self.epsilon_s * s).powi(2)),
            None => C::new(1.0, 0.0),
        };
        r_inv / self.gain_hat * inner
    }
}

fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (l0, l1) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| (l0 + (l1 - l0) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

fn golden(f: &impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (hi - r * (hi - lo), lo + r * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    while hi - lo > 1e-13 * hi {
        if f1 < f2 {
            (hi, x2, f2) = (x2, x1, f1);
            x1 = hi - r * (hi - lo);
            f1 = f(x1);
        } else {
            (lo, x1, f1) = (x1, x2, f2);
            x2 = lo + r * (hi - lo);
            f2 = f(x2);
        }
    }
    f1.min(f2)
}

/// The true `min |1 + L|` over `[ws[0], ws[last]]`: the grid's minimum, golden section
/// around every grid local minimum within 0.05 of it, and a geometric scan (offsets from
/// 1e-12 to 1e-2 relative, 60 per decade) on both sides of each pole in `poles` with golden
/// section around its lowest point.
fn true_min(f: &impl Fn(f64) -> f64, ws: &[f64], vals: &[f64], poles: &[f64]) -> f64 {
    let grid_min = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let mut best = grid_min;
    for i in 1..ws.len() - 1 {
        if vals[i] <= vals[i - 1] && vals[i] <= vals[i + 1] && vals[i] <= grid_min + 0.05 {
            best = best.min(golden(f, ws[i - 1], ws[i + 1]));
        }
    }
    for &wp in poles {
        for side in [-1.0, 1.0] {
            let offsets: Vec<f64> = (0..=600)
                .map(|k| 10f64.powf(-12.0 + k as f64 / 60.0))
                .collect();
            let pts: Vec<f64> = offsets.iter().map(|&d| wp * (1.0 + side * d)).collect();
            let v: Vec<f64> = pts.iter().map(|&w| f(w)).collect();
            let (k, &vk) = v
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .expect("points");
            best = best.min(vk);
            let (a, b) = (pts[k.saturating_sub(1)], pts[(k + 1).min(pts.len() - 1)]);
            best = best.min(golden(f, a.min(b), a.max(b)));
        }
    }
    best
}

/// The paper's controller (K̂ = 20, T̂d = 0.2 s, a = 1, e = 2, f = 2, ωd = 1.5 rad/s, its
/// flexible modes) with roll-off `eps`, and its VM map over the paper's ranges (200 × 200,
/// 2000 frequencies up to `max_rad_s`).
fn paper_map(eps: f64, max_rad_s: f64) -> (Controller, flexarm_control::analysis::VmMap, f64) {
    let mut p = DesignParams::paper();
    p.epsilon_s = eps;
    let c1 = SmithDesign::new(&p).expect("design").c1();
    let mut spec = VmMapSpec::paper();
    spec.freqs.max_rad_s = max_rad_s;
    let map = vm_map(&PlantModel::paper(), &c1, &spec).expect("map");
    (
        Controller::new(&p, Some(PlantModel::paper())),
        map,
        p.disturbance_freq_rad_s,
    )
}

/// `A(jω) = R0(jω)/(jω) · C1(jω)` on the grid (the plant with K = 1, Td = 0).
fn unit_loop(ctl: &Controller, ws: &[f64]) -> Vec<C> {
    let paper = PlantModel::paper();
    ws.iter()
        .map(|&w| {
            let s = C::new(0.0, w);
            r0(&paper, s) / s * ctl.eval(w)
        })
        .collect()
}

fn cell_truth(ctl: &Controller, ws: &[f64], a: &[C], wd: f64, k: f64, td: f64) -> f64 {
    let paper = PlantModel::paper();
    let f = |w: f64| {
        let s = C::new(0.0, w);
        (1.0 + k * r0(&paper, s) / s * ctl.eval(w) * C::from_polar(1.0, -w * td)).norm()
    };
    let vals: Vec<f64> = ws
        .iter()
        .zip(a)
        .map(|(&w, &x)| (1.0 + k * x * C::from_polar(1.0, -w * td)).norm())
        .collect();
    true_min(&f, ws, &vals, &[wd])
}

#[test]
fn the_issue_cell_has_its_true_vector_margin() {
    // K = 1, Td = 0.539 s (grid row 195): the map read 0.1524 off its 2000 frequencies; the
    // dip beside the pole at ωd = 1.5 rad/s reaches 0.0630.
    for (eps, max_rad_s) in [(1e-4, 4.8e4), (0.0, 6e3)] {
        let (ctl, map, wd) = paper_map(eps, max_rad_s);
        let (k, td) = (map.gains()[0], map.delays_s()[195]);
        assert!((td - 0.539).abs() < 1e-3);
        assert_eq!(map.is_stable(0, 195), Some(true));
        let ws = log_grid(1e-3, max_rad_s, 200_000);
        let a = unit_loop(&ctl, &ws);
        let truth = cell_truth(&ctl, &ws, &a, wd, k, td);
        let vm = map.vm(0, 195).expect("cell");
        assert!((truth - 0.0630).abs() < 5e-4, "ε = {eps}: truth {truth}");
        assert!(
            (vm - truth).abs() <= 1e-4 * truth,
            "ε = {eps}: map {vm}, truth {truth}"
        );
    }
}

/// `n` seeded cells of the paper's Fig. 7 map (ε = 0, the command's doubled 6e3 rad/s):
/// every stable cell's VM equals the refined 200,000-point truth to 1e-3.
fn map_cells_match_the_truth(n: usize, seed: u64) {
    let max_rad_s = 6e3;
    let (ctl, map, wd) = paper_map(0.0, max_rad_s);
    let ws = log_grid(1e-3, max_rad_s, 200_000);
    let a = unit_loop(&ctl, &ws);
    let mut rng = SplitMix64::new(seed);
    let (ng, nd) = (map.gains().len(), map.delays_s().len());
    let (mut stable, mut worst) = (0, 0.0f64);
    for _ in 0..n {
        let i = (rng.next_f64() * ng as f64) as usize % ng;
        let j = (rng.next_f64() * nd as f64) as usize % nd;
        if map.is_stable(i, j) != Some(true) {
            assert_eq!(map.vm(i, j), Some(0.0));
            continue;
        }
        stable += 1;
        let (k, td) = (map.gains()[i], map.delays_s()[j]);
        let truth = cell_truth(&ctl, &ws, &a, wd, k, td);
        let vm = map.vm(i, j).expect("cell");
        worst = worst.max((vm - truth).abs());
        assert!(
            (vm - truth).abs() <= 1e-3,
            "K = {k}, Td = {td}: map {vm}, truth {truth}"
        );
    }
    assert!(stable > n / 5, "{stable} stable cells");
    eprintln!("{stable} stable cells of {n}, largest |map − truth| = {worst:.3e}");
}

/// 200 seeded cells (≈ 140 stable), in the normal tier.
#[test]
fn map_cells_have_their_true_vector_margin() {
    map_cells_match_the_truth(200, 0x25_0200);
}

/// The issue's 2,000 seeded cells (≈ 1,400 stable; ≈ 15–35 s): `cargo test -- --ignored`.
#[test]
#[ignore = "long campaign: 2,000 map cells"]
fn two_thousand_map_cells_have_their_true_vector_margin() {
    map_cells_match_the_truth(2000, 0x25_0002);
}

/// The summary margins computed here: (GM, PM in degrees, DM in seconds, VM).
#[derive(Debug, Clone, Copy)]
struct Truth {
    gm: Option<f64>,
    pm_deg: Option<f64>,
    dm_s: Option<f64>,
    vm: f64,
}

fn bisect(f: &impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let f_lo = f(lo) >= 0.0;
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) >= 0.0) == f_lo {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// GM, PM, DM and VM of `l` over `[1e-3, 3e3]` rad/s (the band of the design margins): a
/// 200,000-point log grid merged with the geometric scan beside the pole at `wd`; crossings
/// by sign change and bisection; VM by [`true_min`].
fn truth(l: &impl Fn(f64) -> C, wd: f64) -> Truth {
    let mut ws = log_grid(1e-3, 3e3, 200_000);
    for side in [-1.0, 1.0] {
        ws.extend((0..=600).map(|k| wd * (1.0 + side * 10f64.powf(-12.0 + k as f64 / 60.0))));
    }
    ws.sort_by(f64::total_cmp);
    ws.dedup();
    let ls: Vec<C> = ws.iter().map(|&w| l(w)).collect();
    let log_mag = |w: f64| l(w).norm().ln();
    let (mut pm, mut dm, mut gm) = (None::<f64>, None::<f64>, None::<f64>);
    for i in 0..ws.len() - 1 {
        let (a, b) = (ls[i], ls[i + 1]);
        if (a.norm() >= 1.0) != (b.norm() >= 1.0) && a.norm().is_finite() && b.norm().is_finite() {
            let w = bisect(&log_mag, ws[i], ws[i + 1]);
            let phi = l(w).arg();
            let mut p = phi + std::f64::consts::PI;
            if p > std::f64::consts::PI {
                p -= 2.0 * std::f64::consts::PI;
            }
            let p = p.to_degrees();
            if pm.is_none_or(|q| p.abs() < q.abs()) {
                pm = Some(p);
            }
            let lag = (phi + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) / w;
            dm = Some(dm.map_or(lag, |d| d.min(lag)));
        }
        if (a.im > 0.0) != (b.im > 0.0) && (a.re < 0.0 || b.re < 0.0) {
            let w = bisect(&|w: f64| l(w).im, ws[i], ws[i + 1]);
            let z = l(w);
            if z.re < 0.0 && z.norm() < 1e12 && z.im.abs() <= 1e-6 * z.norm() {
                let g = 1.0 / z.norm();
                if gm.is_none_or(|q| g.ln().abs() < q.ln().abs()) {
                    gm = Some(g);
                }
            }
        }
    }
    let vals: Vec<f64> = ls.iter().map(|z| (1.0 + z).norm()).collect();
    let vm = true_min(&|w: f64| (1.0 + l(w)).norm(), &ws, &vals, &[wd]);
    Truth {
        gm,
        pm_deg: pm,
        dm_s: dm,
        vm,
    }
}

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_f64()
}

fn log_uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    uniform(rng, lo.ln(), hi.ln()).exp()
}

fn random_plant(rng: &mut SplitMix64) -> PlantModel {
    use flexarm_control::{FlexMode, PolePair};
    let motor = log_uniform(rng, 20.0, 200.0);
    let anti = motor * uniform(rng, 1.05, 1.6);
    let res = anti * uniform(rng, 1.03, 1.5);
    PlantModel {
        gain: log_uniform(rng, 2.0, 60.0),
        delay_s: uniform(rng, 0.0, 0.6),
        motor: PolePair {
            freq_rad_s: motor,
            damping: uniform(rng, 0.05, 0.7),
        },
        modes: vec![FlexMode {
            antiresonance_rad_s: anti,
            antiresonance_damping: uniform(rng, 0.02, 0.4),
            resonance_rad_s: res,
            resonance_damping: uniform(rng, 0.02, 0.4),
        }],
    }
}

fn same(what: &str, got: Option<f64>, want: Option<f64>, tol: f64) {
    match (got, want) {
        (None, None) => {}
        (Some(a), Some(b)) => assert!(
            (a - b).abs() <= tol * a.abs().max(b.abs()) + 1e-12,
            "{what}: {a} vs the truth {b}"
        ),
        _ => panic!("{what}: {got:?} vs the truth {want:?}"),
    }
}

/// `n` seeded random designs (the coverage of `analysis_adaptive_margins`: random plants,
/// models, design parameters, ε ∈ {0, 1e-3}): GM, PM, DM and VM of the adaptive and of the
/// dense margins equal the truth to 1e-4 relative.
fn random_designs_match_the_truth(n: usize, seed: u64) {
    use flexarm_control::analysis::{FreqGrid, OpenLoop};
    use flexarm_control::design::{Prefilter, R0Hat};
    let mut rng = SplitMix64::new(seed);
    let mut checked = 0;
    while checked < n {
        let plant = random_plant(&mut rng);
        let model = if rng.next_f64() < 0.5 {
            plant.clone()
        } else {
            random_plant(&mut rng)
        };
        let with_model = rng.next_f64() < 0.7;
        let params = DesignParams {
            a: log_uniform(&mut rng, 0.3, 5.0),
            e: log_uniform(&mut rng, 0.5, 6.0),
            f: log_uniform(&mut rng, 0.3, 8.0),
            disturbance_freq_rad_s: log_uniform(&mut rng, 0.2, 5.0),
            gain_hat: model.gain,
            delay_hat_s: model.delay_s.max(0.01),
            r0_hat: with_model.then(|| R0Hat::from_model(&model)),
            epsilon_s: if rng.next_f64() < 0.5 { 0.0 } else { 1e-3 },
            prefilter: Prefilter::None,
        };
        let Ok(d) = SmithDesign::new(&params) else {
            continue;
        };
        let Ok(ol) = OpenLoop::from_plant(&plant, &d.c1()) else {
            continue;
        };
        let ctl = Controller::new(&params, with_model.then(|| model.clone()));
        let l = |w: f64| {
            let s = C::new(0.0, w);
            plant.gain / s * r0(&plant, s) * C::from_polar(1.0, -w * plant.delay_s) * ctl.eval(w)
        };
        let t = truth(&l, params.disturbance_freq_rad_s);
        let (adaptive, _) = ol
            .margins_adaptive(&FreqGrid::adaptive())
            .expect("adaptive margins");
        let dense = ol.margins(&FreqGrid::default()).expect("dense margins");
        for (name, m) in [("adaptive", &adaptive), ("dense", &dense)] {
            let what = format!("design {checked} ({name}): {params:?} {plant:?}");
            same(&format!("{what} GM"), m.gm(), t.gm, 1e-4);
            same(&format!("{what} PM"), m.pm_deg(), t.pm_deg, 1e-4);
            same(&format!("{what} DM"), m.dm_s(), t.dm_s, 1e-4);
            same(
                &format!("{what} VM"),
                Some(m.vector_margin),
                Some(t.vm),
                1e-4,
            );
        }
        checked += 1;
    }
}

#[test]
fn random_design_margins_are_the_true_extrema() {
    random_designs_match_the_truth(30, 0x25_0001);
}

/// The long campaign (1,000 designs, ≈ 2–5 min): `cargo test -- --ignored`.
#[test]
#[ignore = "long campaign: 1,000 designs"]
fn a_thousand_random_design_margins_are_the_true_extrema() {
    random_designs_match_the_truth(1000, 0x25_1000);
}
