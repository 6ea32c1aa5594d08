//! The stability verdict of sampled loops (`analysis::discrete_loop` /
//! `discrete_block_loop`) against the truth computed here, independently: the closed-loop
//! state matrix assembled in this file (its own continuous realisation of
//! `K/s · R0(s)` in frequency-scaled sections, its own ZOH by the matrix exponential, its
//! own shift registers for the plant's and the controller's delays, its own
//! interconnection) and its dense eigenvalues (nalgebra), `stable ⇔ max |eig| < 1`.
//!
//! Random loops (seeded): 1–4 lightly or well damped flexible modes, the drive pair below,
//! between or above them, 1–500 samples of plant delay (log-uniform) plus 0–2 in the
//! controller, dt of 0.5, 1 or 2 ms; discrete PI, lead/lag transfer functions and
//! state-space controllers (a PI with a low-pass, in a random basis), their gain spread
//! around the loop's critical gain so that both verdicts are common. A case whose true
//! spectral radius lies within [`AMBIGUOUS`] of 1 is excluded (counted, and the count must
//! stay small): floating point cannot decide it.
//!
//! The normal tier checks [`NORMAL_CASES`] = 500 loops (≈ 11 s of CPU, almost all of it the
//! dense eigenvalues of the truth); a larger campaign of [`FULL_CASES`] with another seed is
//! `#[ignore]`d, the long tier
//! (`cargo test -p flexarm-control --test tests analysis_sampled_verdict -- --ignored`).

use flexarm_control::analysis::{QTf, discrete_block_loop, discrete_loop};
use flexarm_control::realtime::DiscreteBlock;
use flexarm_control::{FlexMode, PlantModel, PolePair, SplitMix64};
use nalgebra::{DMatrix, DVector};

/// Cases of the normal tier.
const NORMAL_CASES: usize = 500;
/// Cases of the full (ignored) campaign.
const FULL_CASES: usize = 2000;
/// `|ρ − 1|` below which a case is excluded as undecidable.
const AMBIGUOUS: f64 = 1e-9;

/// A discrete controller in the form this test interconnects: a state space.
struct Ctrl {
    a: DMatrix<f64>,
    b: DVector<f64>,
    c: DVector<f64>,
    d: f64,
}

enum Kind {
    Pi { num: [f64; 2] },
    LeadLag { num: [f64; 2], den: [f64; 2] },
    StateSpace(Ctrl),
}

struct Case {
    plant: PlantModel,
    dt_s: f64,
    plant_delay: usize,
    controller_delay: usize,
    kind: Kind,
}

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_f64()
}

fn log_uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    (lo.ln() + (hi.ln() - lo.ln()) * rng.next_f64()).exp()
}

fn damping(rng: &mut SplitMix64) -> f64 {
    if rng.next_f64() < 0.7 {
        log_uniform(rng, 0.005, 0.1)
    } else {
        uniform(rng, 0.1, 0.7)
    }
}

fn random_case(rng: &mut SplitMix64) -> Case {
    let dt_s = [5e-4, 1e-3, 2e-3][(rng.next_u64() % 3) as usize];
    let modes_n = 1 + (rng.next_u64() % 4) as usize;
    // Interlaced modes from 20 rad/s up to ≈ 0.4 × Nyquist.
    let top = 0.4 * std::f64::consts::PI / dt_s;
    let mut f = log_uniform(rng, 15.0, 150.0);
    let mut modes = Vec::new();
    for _ in 0..modes_n {
        let anti = f * uniform(rng, 1.02, 1.6);
        let res = anti * uniform(rng, 1.02, 1.5);
        modes.push(FlexMode {
            antiresonance_rad_s: anti,
            antiresonance_damping: damping(rng),
            resonance_rad_s: res,
            resonance_damping: damping(rng),
        });
        f = (res * uniform(rng, 1.3, 3.0)).min(top);
        if f >= top {
            break;
        }
    }
    // The drive pair below, between or above the modes.
    let lowest = modes[0].antiresonance_rad_s;
    let highest = modes.last().map_or(lowest, |m| m.resonance_rad_s);
    let motor_freq = match rng.next_u64() % 3 {
        0 => lowest * uniform(rng, 0.2, 0.9),
        1 => log_uniform(rng, lowest, highest),
        _ => (highest * uniform(rng, 1.1, 3.0)).min(2.0 * top),
    };
    let plant_delay = log_uniform(rng, 1.0, 500.999).floor() as usize;
    let controller_delay = (rng.next_u64() % 3) as usize;
    let gain = log_uniform(rng, 1.0, 50.0);
    let plant = PlantModel {
        gain,
        delay_s: plant_delay as f64 * dt_s,
        motor: PolePair {
            freq_rad_s: motor_freq,
            damping: uniform(rng, 0.1, 1.2),
        },
        modes,
    };
    // Proportional gain around the critical one of K/s with the loop's whole delay.
    let delay_s = (plant_delay + controller_delay) as f64 * dt_s + 0.5 * dt_s;
    let kp = log_uniform(rng, 0.04, 1.6) * std::f64::consts::FRAC_PI_2 / (gain * delay_s);
    let ti = log_uniform(rng, 2.0, 30.0) * delay_s;
    let ki = kp * dt_s / ti;
    let kind = match rng.next_u64() % 3 {
        0 => Kind::Pi {
            num: [kp + ki, -kp],
        },
        1 => {
            // kp · (1 − β q)/(1 − α q) · (1 − α)/(1 − β): unit DC gain, pole α, zero β.
            let alpha = uniform(rng, -0.3, 0.995);
            let beta = uniform(rng, 0.0, 0.95);
            let k = kp * (1.0 - alpha) / (1.0 - beta);
            Kind::LeadLag {
                num: [k, -k * beta],
                den: [1.0, -alpha],
            }
        }
        _ => {
            // PI on a low-passed error: x1 integrates e, x2 = first-order filter of e;
            // u = kp x2 + ki x1 + small feedthrough; then a random change of basis.
            let alpha = uniform(rng, 0.0, 0.99);
            let feed = kp * uniform(rng, 0.0, 0.2);
            let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, alpha]);
            let b = DVector::from_column_slice(&[1.0, 1.0 - alpha]);
            let c = DVector::from_column_slice(&[ki, kp - feed]);
            let t = DMatrix::from_row_slice(
                2,
                2,
                &[
                    uniform(rng, 0.5, 2.0),
                    uniform(rng, -1.0, 1.0),
                    uniform(rng, -1.0, 1.0),
                    uniform(rng, 0.5, 2.0),
                ],
            );
            let ti_ = t.clone().try_inverse().expect("invertible basis");
            Kind::StateSpace(Ctrl {
                a: &t * a * &ti_,
                b: &t * b,
                c: (c.transpose() * &ti_).transpose(),
                d: feed,
            })
        }
    };
    Case {
        plant,
        dt_s,
        plant_delay,
        controller_delay,
        kind,
    }
}

/// A second-order section `ω² (c2 s² + c1 s + c0)/(s² + 2ζωs + ω²)` in frequency-scaled
/// states (`x1' = ω x2`, `x2' = −ω x1 − 2ζω x2 + ω u`), as `(A, B, C, D)`.
fn section(w: f64, z: f64, num: [f64; 3]) -> (DMatrix<f64>, DVector<f64>, DVector<f64>, f64) {
    let [c2, c1, c0] = num;
    // ω²(c2 s² + c1 s + c0)/den = ω² c2 + ω² ((c1 − 2ζω c2) s + (c0 − ω² c2))/den, and
    // x1 = ω²/den · u, x2 = ω s/den · u.
    let a = DMatrix::from_row_slice(2, 2, &[0.0, w, -w, -2.0 * z * w]);
    let b = DVector::from_column_slice(&[0.0, w]);
    let c = DVector::from_column_slice(&[c0 - w * w * c2, w * (c1 - 2.0 * z * w * c2)]);
    (a, b, c, w * w * c2)
}

type Ss = (DMatrix<f64>, DVector<f64>, DVector<f64>, f64);

/// `second` after `first`.
fn series(first: &Ss, second: &Ss) -> Ss {
    let (a1, b1, c1, d1) = first;
    let (a2, b2, c2, d2) = second;
    let (n1, n2) = (a1.nrows(), a2.nrows());
    let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
    a.view_mut((0, 0), (n1, n1)).copy_from(a1);
    a.view_mut((n1, n1), (n2, n2)).copy_from(a2);
    a.view_mut((n1, 0), (n2, n1))
        .copy_from(&(b2 * c1.transpose()));
    let mut b = DVector::zeros(n1 + n2);
    b.rows_mut(0, n1).copy_from(b1);
    b.rows_mut(n1, n2).copy_from(&(b2 * *d1));
    let mut c = DVector::zeros(n1 + n2);
    c.rows_mut(0, n1).copy_from(&(c1 * *d2));
    c.rows_mut(n1, n2).copy_from(c2);
    (a, b, c, d1 * d2)
}

/// `K/s · R0(s)` realised here, then its ZOH `(Ad, Bd, Cd)` at `dt` by `exp([A B; 0 0] dt)`.
fn plant_zoh(p: &PlantModel, dt: f64) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
    let integrator: Ss = (
        DMatrix::zeros(1, 1),
        DVector::from_element(1, 1.0),
        DVector::from_element(1, p.gain),
        0.0,
    );
    let wm = p.motor.freq_rad_s;
    let mut ss = series(&integrator, &section(wm, p.motor.damping, [0.0, 0.0, 1.0]));
    for m in &p.modes {
        // (s²/ωa² + 2ζa s/ωa + 1)/(s²/ωr² + 2ζr s/ωr + 1) = ωr²(s²/ωa² + 2ζa s/ωa + 1)/den.
        let wa = m.antiresonance_rad_s;
        let num = [1.0 / (wa * wa), 2.0 * m.antiresonance_damping / wa, 1.0];
        ss = series(&ss, &section(m.resonance_rad_s, m.resonance_damping, num));
    }
    let (a, b, c, d) = ss;
    assert_eq!(d, 0.0, "K/s·R0 is strictly proper");
    let n = a.nrows();
    let mut aug = DMatrix::zeros(n + 1, n + 1);
    aug.view_mut((0, 0), (n, n)).copy_from(&(&a * dt));
    aug.view_mut((0, n), (n, 1)).copy_from(&(&b * dt));
    let e = aug.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, 1)).column(0).into_owned(),
        c,
    )
}

/// The controller of a case as a state space in `z` (the test's own realisations).
fn controller_ss(kind: &Kind) -> Ctrl {
    match kind {
        // (n0 + n1 q)/(1 − q): x⁺ = x + e, u = (n0 + n1) x + n0 e.
        Kind::Pi { num } => Ctrl {
            a: DMatrix::from_element(1, 1, 1.0),
            b: DVector::from_element(1, 1.0),
            c: DVector::from_element(1, num[0] + num[1]),
            d: num[0],
        },
        // (n0 + n1 q)/(1 + d1 q) = n0 + (n1 − n0 d1) q/(1 + d1 q): x⁺ = −d1 x + e,
        // u = (n1 − n0 d1) x + n0 e.
        Kind::LeadLag { num, den } => Ctrl {
            a: DMatrix::from_element(1, 1, -den[1]),
            b: DVector::from_element(1, 1.0),
            c: DVector::from_element(1, num[1] - num[0] * den[1]),
            d: num[0],
        },
        Kind::StateSpace(c) => Ctrl {
            a: c.a.clone(),
            b: c.b.clone(),
            c: c.c.clone(),
            d: c.d,
        },
    }
}

/// The closed loop's state matrix: states [plant | plant-output register | controller |
/// controller-output register]; `e = −(plant output, `plant_delay` samples late)`.
fn closed_loop(case: &Case) -> DMatrix<f64> {
    let (ad, bd, cd) = plant_zoh(&case.plant, case.dt_s);
    let k = controller_ss(&case.kind);
    let (np, dp, nc, dc) = (
        ad.nrows(),
        case.plant_delay,
        k.a.nrows(),
        case.controller_delay,
    );
    assert!(dp >= 1);
    let (op, oy, oc, ou) = (0, np, np + dp, np + dp + nc);
    let n = ou + dc;
    let mut a = DMatrix::zeros(n, n);
    let measured = oy + dp - 1; // e = −a[measured]
    // Plant: xp⁺ = Ad xp + Bd u_applied.
    a.view_mut((op, op), (np, np)).copy_from(&ad);
    for i in 0..np {
        if dc == 0 {
            // u = Cc xc + Dc e
            for j in 0..nc {
                a[(op + i, oc + j)] += bd[i] * k.c[j];
            }
            a[(op + i, measured)] -= bd[i] * k.d;
        } else {
            a[(op + i, ou + dc - 1)] += bd[i];
        }
    }
    // Plant-output register.
    for j in 0..np {
        a[(oy, op + j)] = cd[j];
    }
    for r in 1..dp {
        a[(oy + r, oy + r - 1)] = 1.0;
    }
    // Controller: xc⁺ = Ac xc + Bc e.
    a.view_mut((oc, oc), (nc, nc)).copy_from(&k.a);
    for i in 0..nc {
        a[(oc + i, measured)] -= k.b[i];
    }
    // Controller-output register.
    if dc > 0 {
        for j in 0..nc {
            a[(ou, oc + j)] += k.c[j];
        }
        a[(ou, measured)] -= k.d;
        for r in 1..dc {
            a[(ou + r, ou + r - 1)] = 1.0;
        }
    }
    a
}

fn true_spectral_radius(case: &Case) -> f64 {
    closed_loop(case)
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// The verdict of the code under test: `(stable, spectral radius)`, or its error.
fn verdict(case: &Case) -> Result<(bool, f64), String> {
    let r = match &case.kind {
        Kind::Pi { num } => discrete_loop(
            &case.plant,
            &QTf {
                num: num.to_vec(),
                den: vec![1.0, -1.0],
                delay_samples: case.controller_delay,
            },
            case.dt_s,
        ),
        Kind::LeadLag { num, den } => discrete_block_loop(
            &case.plant,
            &DiscreteBlock::TransferFunction {
                num: num.to_vec(),
                den: den.to_vec(),
            },
            case.controller_delay,
            case.dt_s,
        ),
        Kind::StateSpace(c) => discrete_block_loop(
            &case.plant,
            &DiscreteBlock::from_ss(&c.a, &c.b, &c.c, c.d),
            case.controller_delay,
            case.dt_s,
        ),
    };
    let (_, _, s) = r.map_err(|e| e.to_string())?;
    let rho = s.spectral_radius.ok_or("no spectral radius")?;
    Ok((s.is_stable(), rho))
}

fn campaign(cases: usize, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let (mut stable, mut unstable, mut excluded) = (0usize, 0usize, 0usize);
    let mut kinds = [0usize; 3];
    for i in 0..cases {
        let case = random_case(&mut rng);
        let truth = true_spectral_radius(&case);
        if (truth - 1.0).abs() < AMBIGUOUS {
            excluded += 1;
            continue;
        }
        kinds[match case.kind {
            Kind::Pi { .. } => 0,
            Kind::LeadLag { .. } => 1,
            Kind::StateSpace(_) => 2,
        }] += 1;
        let describe = || {
            format!(
                "case {i}: {} modes, motor {:.1} rad/s, dt {}, delays {}+{}, true ρ = {truth:.12}",
                case.plant.modes.len(),
                case.plant.motor.freq_rad_s,
                case.dt_s,
                case.plant_delay,
                case.controller_delay
            )
        };
        let (ok, rho) = verdict(&case).unwrap_or_else(|e| panic!("{}: refused: {e}", describe()));
        assert_eq!(ok, truth < 1.0, "{}: verdict ρ = {rho:.12}", describe());
        assert!(
            (rho - truth).abs() <= 1e-7 * truth.max(1.0),
            "{}: spectral radius {rho:.12}",
            describe()
        );
        if ok {
            stable += 1;
        } else {
            unstable += 1;
        }
    }
    let decided = stable + unstable;
    eprintln!(
        "{cases} loops: {stable} stable, {unstable} unstable, {excluded} excluded; PI / TF / SS: {kinds:?}"
    );
    assert!(
        excluded * 100 <= cases,
        "{excluded} of {cases} cases excluded as ambiguous"
    );
    assert!(
        stable * 4 >= decided && unstable * 4 >= decided,
        "stable {stable}, unstable {unstable}: both verdicts must be common"
    );
    assert!(
        kinds.iter().all(|k| k * 6 >= decided),
        "controller kinds {kinds:?}"
    );
}

#[test]
fn sampled_verdict_equals_the_eigenvalues_of_the_closed_loop() {
    campaign(NORMAL_CASES, 0x5a3f_1e25);
}

#[test]
#[ignore = "larger campaign (2000 loops, ≈ 1 min CPU): cargo test -- --ignored"]
fn sampled_verdict_equals_the_eigenvalues_full_campaign() {
    campaign(FULL_CASES, 0x25_0001);
}

#[test]
fn the_issue_reproducer_is_stable_with_its_spectral_radius() {
    // scenes/four_segments.toml's nominal model is the paper's arm with the 4-segment
    // chain's modes; here the paper's plant (K = 20, modes 115/125 rad/s, motor 95 rad/s,
    // ζ 0.15, Td = 0.2 s) and the issue's discrete PI at dt = 1 ms.
    let case = Case {
        plant: PlantModel::paper(),
        dt_s: 1e-3,
        plant_delay: 200,
        controller_delay: 0,
        kind: Kind::Pi {
            num: [0.0500125, -0.05],
        },
    };
    let truth = true_spectral_radius(&case);
    let (ok, rho) = verdict(&case).expect("decided");
    assert!(truth < 1.0 && ok, "true ρ {truth}, verdict ρ {rho}");
    assert!((rho - truth).abs() < 1e-9, "{rho} vs {truth}");
}
