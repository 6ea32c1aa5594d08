//! Margins of the paper's loops against `docs/paper-reference.md` (exact delays, dense grid).
//! A mismatch means a crossing was missed, refined badly or a margin definition is wrong.

use flexarm_control::analysis::{FreqGrid, Margins, OpenLoop, plant_tf, rigid_plant_tf};
use flexarm_control::design::{DesignParams, Prefilter, SmithDesign};
use flexarm_control::{BaselineTuning, PlantModel};

fn margins(ol: &OpenLoop) -> Margins {
    ol.margins(&FreqGrid::default()).expect("margins")
}

fn close(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got} vs {want} (±{tol})"
    );
}

fn nominal_loop(gain_hat: f64) -> OpenLoop {
    let mut p = DesignParams::paper();
    p.gain_hat = gain_hat;
    let d = SmithDesign::new(&p).expect("valid design");
    OpenLoop::from_plant(&PlantModel::paper(), &d.c1()).expect("loop")
}

#[test]
fn nominal_design_margins() {
    let ol = nominal_loop(20.0);
    let dense = margins(&ol);
    let (m, _) = ol
        .margins_adaptive(&FreqGrid::adaptive())
        .expect("adaptive margins");
    // The adaptive grid gives the paper's numbers too, equal to the dense grid's to 1e-6.
    for (a, b) in [
        (m.gm().expect("gm"), dense.gm().expect("gm")),
        (m.pm_deg().expect("pm"), dense.pm_deg().expect("pm")),
        (m.dm_s().expect("dm"), dense.dm_s().expect("dm")),
        (m.vector_margin, dense.vector_margin),
    ] {
        close(a, b, 1e-6 * b.abs(), "adaptive vs dense");
    }
    let gm = m.gain_margin.expect("phase crossing");
    close(gm.gain_margin, 2.996, 0.01 * 2.996, "GM");
    close(gm.freq_rad_s, 9.53, 0.01, "GM frequency");
    close(m.gm_db().expect("gm"), 9.53, 0.1, "GM dB");
    let pm = m.phase_margin.expect("gain crossing");
    close(pm.phase_margin_deg, 46.92, 0.3, "PM");
    close(pm.freq_rad_s, 3.094, 0.005, "PM frequency");
    close(m.dm_s().expect("dm"), 0.2647, 0.002, "DM");
    close(m.vector_margin, 0.6263, 0.002, "VM");
    close(m.vector_margin_freq_rad_s, 6.34, 0.02, "VM frequency");
    assert_eq!(m.gain_crossings.len(), 1);
}

#[test]
fn detuned_gain_margins() {
    let m = margins(&nominal_loop(28.5));
    close(m.vector_margin, 0.7161, 0.002, "VM");
    close(m.gm().expect("gm"), 4.269, 0.01 * 4.269, "GM");
    close(m.pm_deg().expect("pm"), 47.37, 0.3, "PM");
    close(m.dm_s().expect("dm"), 0.3365, 0.002, "DM");
    // Lowering the loop gain makes |G| cross 1 below ωd too: three crossings, the low ones
    // with large margins (they must not hide the summary values).
    assert_eq!(m.gain_crossings.len(), 3, "{:?}", m.gain_crossings);
}

#[test]
fn three_crossing_example() {
    let p = DesignParams {
        a: 0.5,
        e: 1.2,
        f: 0.6,
        disturbance_freq_rad_s: 0.8,
        gain_hat: 5.0,
        delay_hat_s: 0.5,
        r0_hat: None,
        epsilon_s: 0.0,
        prefilter: Prefilter::None,
    };
    let d = SmithDesign::new(&p).expect("valid design");
    close(d.b(), 2.32679, 1e-4 * 2.32679, "b");
    close(d.c(), 0.21992, 1e-4 * 0.21992, "c");
    close(d.d(), 0.375, 1e-12, "d");
    let ol = OpenLoop::series(&rigid_plant_tf(5.0, 0.5).expect("plant"), &d.c1()).expect("loop");
    let m = margins(&ol);
    let w: Vec<f64> = m.gain_crossings.iter().map(|c| c.freq_rad_s).collect();
    assert_eq!(w.len(), 3, "{w:?}");
    for (got, want) in w.iter().zip([0.442, 0.594, 1.558]) {
        close(*got, want, 1e-3, "crossing");
    }
    close(m.pm_deg().expect("pm"), 43.27, 0.3, "PM");
    close(m.dm_s().expect("dm"), 0.4846, 0.002, "DM");
    close(m.gm().expect("gm"), 2.488, 0.01 * 2.488, "GM");
    close(m.vector_margin, 0.565, 0.002, "VM");
    // DM is the minimum over the crossings, not PM/ω at the PM crossing.
    for c in &m.gain_crossings {
        assert!(c.delay_margin_s >= m.dm_s().expect("dm"));
    }
    assert!(ol.stability().expect("verdict").is_stable());
}

#[test]
fn mismatch_case_of_fig_11() {
    // Controller ignores the flexible modes; plant has R0, K = 25, Td = 0.25 s.
    let mut plant = PlantModel::paper();
    plant.gain = 25.0;
    plant.delay_s = 0.25;
    let mut p = DesignParams::paper();
    p.r0_hat = None;
    let proposed = SmithDesign::new(&p).expect("valid design");
    let ol = OpenLoop::from_plant(&plant, &proposed.c1()).expect("loop");
    let m = margins(&ol);
    close(m.vector_margin, 0.422, 0.002, "proposed VM");
    close(m.gm().expect("gm"), 1.92, 0.01 * 1.92, "proposed GM");
    close(m.pm_deg().expect("pm"), 33.9, 0.3, "proposed PM");
    close(m.dm_s().expect("dm"), 0.160, 0.002, "proposed DM");
    assert_eq!(ol.stability().expect("verdict").unstable_poles, 0);

    let baseline = BaselineTuning::default_for(20.0, 0.2)
        .expect("valid")
        .feedback_controller()
        .expect("valid");
    let ol = OpenLoop::from_plant(&plant, &baseline).expect("loop");
    let m = margins(&ol);
    close(m.gm().expect("gm"), 0.985, 0.01 * 0.985, "baseline GM");
    assert!(m.gm().expect("gm") < 1.0);
    let v = ol.stability().expect("verdict");
    assert!(!v.is_stable(), "{v:?}");
    assert_eq!(v.unstable_poles, 2, "one growing oscillation");
}

#[test]
fn baseline_nominal_margins() {
    // The reconstruction's nominal margins are those of the loop on its own model
    // K̂/s·e^{-θs} (the flexible modes are unmodelled for the baseline).
    let c = BaselineTuning::default_for(20.0, 0.2)
        .expect("valid")
        .feedback_controller()
        .expect("valid");
    let ol = OpenLoop::series(&rigid_plant_tf(20.0, 0.2).expect("plant"), &c).expect("loop");
    let m = margins(&ol);
    close(m.vector_margin, 0.648, 0.002, "VM");
    close(m.gm().expect("gm"), 2.90, 0.01 * 2.90, "GM");
    close(m.pm_deg().expect("pm"), 66.1, 0.3, "PM");
    assert!(ol.stability().expect("verdict").is_stable());
    // On the plant with R0 it stays stable, but the resonance eats most of the VM.
    let ol = OpenLoop::from_plant(&PlantModel::paper(), &c).expect("loop");
    assert!(ol.stability().expect("verdict").is_stable());
    assert!(margins(&ol).vector_margin < 0.3);
}

#[test]
fn every_reported_crossing_is_a_crossing() {
    let ol = nominal_loop(28.5);
    let m = margins(&ol);
    for c in &m.gain_crossings {
        let g = ol.freq_response(c.freq_rad_s);
        assert!((g.norm() - 1.0).abs() < 1e-9, "{c:?}");
        // Adding the delay margin puts G exactly on −1.
        let rot = num_complex::Complex64::from_polar(1.0, -c.freq_rad_s * c.delay_margin_s);
        assert!((g * rot + 1.0).norm() < 1e-8, "{c:?}");
    }
    for c in &m.phase_crossings {
        let g = ol.freq_response(c.freq_rad_s);
        assert!(g.re < 0.0 && g.im.abs() < 1e-8 * g.norm(), "{c:?}");
        assert!((1.0 / g.norm() - c.gain_margin).abs() < 1e-9 * c.gain_margin);
    }
    // No phase "crossing" is reported at the imaginary-axis pole ωd = 1.5 rad/s.
    assert!(
        m.phase_crossings
            .iter()
            .all(|c| (c.freq_rad_s - 1.5).abs() > 1e-3)
    );
    // And the grid is honoured: VM agrees with a brute-force scan.
    let brute = (0..200_000)
        .map(|i| 1e-2 * (1e5f64).powf(i as f64 / 199_999.0))
        .map(|w| (1.0 + ol.freq_response(w)).norm())
        .fold(f64::INFINITY, f64::min);
    assert!(m.vector_margin <= brute + 1e-9 && m.vector_margin > brute - 1e-4);
    let _ = plant_tf(&PlantModel::paper()).expect("valid");
}
