//! The design, its margins and the stability verdict work for any valid model: the drive pair
//! below, between or above two flexible modes. Checked against an independent evaluation of
//! the loop written here: `G(jω) = P0(jω)·C1(jω)` from the model's factors and eq. (2) with
//! `C0` from eq. (13), crossings found by bisection on a dense grid.

use flexarm_control::analysis::{FreqGrid, OpenLoop};
use flexarm_control::design::{DesignParams, SmithDesign};
use flexarm_control::{FlexMode, PlantModel, PolePair};
use num_complex::Complex64;

fn model(drive_rad_s: f64) -> PlantModel {
    PlantModel {
        gain: 20.0,
        delay_s: 0.2,
        motor: PolePair {
            freq_rad_s: drive_rad_s,
            damping: 0.2,
        },
        modes: vec![
            FlexMode {
                antiresonance_rad_s: 60.0,
                antiresonance_damping: 0.05,
                resonance_rad_s: 80.0,
                resonance_damping: 0.04,
            },
            FlexMode {
                antiresonance_rad_s: 200.0,
                antiresonance_damping: 0.03,
                resonance_rad_s: 260.0,
                resonance_damping: 0.02,
            },
        ],
    }
}

/// `1 + 2ζ s/ω + (s/ω)²` at `s = jw`.
fn factor(w0: f64, z: f64, w: f64) -> Complex64 {
    let x = Complex64::new(0.0, w / w0);
    1.0 + 2.0 * z * x + x * x
}

fn r0(m: &PlantModel, w: f64) -> Complex64 {
    let mut r = 1.0 / factor(m.motor.freq_rad_s, m.motor.damping, w);
    for f in &m.modes {
        r *= factor(f.antiresonance_rad_s, f.antiresonance_damping, w)
            / factor(f.resonance_rad_s, f.resonance_damping, w);
    }
    r
}

/// The loop written out from the paper's formulas, independently of the crate's algebra.
fn loop_by_hand(
    plant: &PlantModel,
    design_model: &PlantModel,
    d: &SmithDesign,
    eps: f64,
    w: f64,
) -> Complex64 {
    let s = Complex64::new(0.0, w);
    let p = d.params();
    let (a, e, f) = (p.a, p.e, p.f);
    let nq = d.b() * s * s + d.c() * s + d.d();
    let dq = s * s + e * s + f;
    let c0 = (a * (s + a) * dq + s * nq) / ((s + a) * dq - nq);
    let t = design_model.delay_s;
    let pred = c0 / (1.0 + c0 * (1.0 - (-s * t).exp()) / s);
    let r_inv = 1.0 / (r0(design_model, w) * (1.0 + eps * s).powi(2));
    let c1 = r_inv / design_model.gain * pred;
    let p0 = plant.gain / s * r0(plant, w) * (-s * plant.delay_s).exp();
    p0 * c1
}

/// Phase margin (deg) of the first gain crossing, by bisection on ln|G|.
fn pm_by_hand(g: &dyn Fn(f64) -> Complex64) -> (f64, f64) {
    let n = 20_000;
    let ws: Vec<f64> = (0..n)
        .map(|i| 1e-2 * 1e5f64.powf(i as f64 / (n - 1) as f64))
        .collect();
    for pair in ws.windows(2) {
        let (l0, l1) = (g(pair[0]).norm().ln(), g(pair[1]).norm().ln());
        if l0 > 0.0 && l1 <= 0.0 {
            let (mut lo, mut hi) = (pair[0], pair[1]);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if g(mid).norm() > 1.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let w = 0.5 * (lo + hi);
            let mut pm = 180.0 + g(w).arg().to_degrees();
            while pm > 180.0 {
                pm -= 360.0;
            }
            return (w, pm);
        }
    }
    panic!("no gain crossing");
}

/// Gain margin of the first phase crossing (Im G changes sign with Re G < 0).
fn gm_by_hand(g: &dyn Fn(f64) -> Complex64) -> (f64, f64) {
    let n = 40_000;
    let ws: Vec<f64> = (0..n)
        .map(|i| 1e-2 * 1e5f64.powf(i as f64 / (n - 1) as f64))
        .collect();
    for pair in ws.windows(2) {
        let (g0, g1) = (g(pair[0]), g(pair[1]));
        if g0.im.signum() != g1.im.signum() && g0.re < 0.0 && g1.re < 0.0 {
            let (mut lo, mut hi) = (pair[0], pair[1]);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if g(mid).im.signum() == g0.im.signum() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let w = 0.5 * (lo + hi);
            return (w, 1.0 / g(w).norm());
        }
    }
    panic!("no phase crossing");
}

#[test]
fn design_and_margins_with_the_drive_pair_anywhere() {
    for drive in [30.0, 120.0, 500.0] {
        let m = model(drive);
        m.validate().expect("valid model");
        let eps = 0.05 / m.max_freq_rad_s();
        let mut params = DesignParams::for_plant(&m);
        params.epsilon_s = eps;
        let d = SmithDesign::new(&params).expect("design");
        let ol = OpenLoop::from_plant(&m, &d.c1()).expect("loop");
        for w in [0.1, 1.2, 3.0, 9.5, 60.0, 80.0, drive, 200.0, 1000.0] {
            let a = ol.freq_response(w);
            let b = loop_by_hand(&m, &m, &d, eps, w);
            assert!(
                (a - b).norm() <= 1e-9 * b.norm(),
                "drive {drive}, ω = {w}: {a} vs {b}"
            );
        }
        let g = |w: f64| loop_by_hand(&m, &m, &d, eps, w);
        let margins = ol.margins(&FreqGrid::default()).expect("margins");
        let (wc, pm) = pm_by_hand(&g);
        let got = margins.phase_margin.expect("gain crossing");
        assert!(
            (got.freq_rad_s - wc).abs() < 1e-6 * wc,
            "drive {drive}: ωc {} vs {wc}",
            got.freq_rad_s
        );
        assert!(
            (got.phase_margin_deg - pm).abs() < 1e-4,
            "drive {drive}: PM {} vs {pm}",
            got.phase_margin_deg
        );
        let (w180, gm) = gm_by_hand(&g);
        let got = margins.gain_margin.expect("phase crossing");
        assert!((got.freq_rad_s - w180).abs() < 1e-6 * w180, "drive {drive}");
        assert!(
            (got.gain_margin - gm).abs() < 1e-6 * gm,
            "drive {drive}: GM {} vs {gm}",
            got.gain_margin
        );
        // R0·R̂ε⁻¹ = 1/(1 + εs)²: the loop is the paper's nominal one, wherever the drive sits.
        assert!((gm - 2.996).abs() < 0.02 * 2.996, "drive {drive}: GM {gm}");
        assert!((pm - 46.92).abs() < 0.6, "drive {drive}: PM {pm}");
        let verdict = ol.stability().expect("verdict");
        assert!(verdict.is_stable(), "drive {drive}: {verdict:?}");
        // Past the gain margin the verdict turns: K̂ = K/(1.2·GM) makes the loop gain 1.2·GM.
        let mut detuned = params.clone();
        detuned.gain_hat = m.gain / (1.2 * gm);
        let dd = SmithDesign::new(&detuned).expect("design");
        let v = OpenLoop::from_plant(&m, &dd.c1())
            .expect("loop")
            .stability()
            .expect("verdict");
        assert!(
            !v.is_stable(),
            "drive {drive}: loop gain 1.2·GM still stable"
        );
    }
}
