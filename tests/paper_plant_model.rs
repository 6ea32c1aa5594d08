//! The paper's plant (eqs. 17–18) as the workspace models it: valid, unit-DC `R0`, and the
//! delay contributing exactly `−ωTd` of phase. A mismatch means the common plant-model type
//! that every crate exchanges has drifted from the paper.

use flexarm_control::PlantModel;
use flexarm_regression::rel_err;

#[test]
fn paper_plant_low_frequency_behaves_like_integrator_with_delay() {
    let p = PlantModel::paper();
    p.validate()
        .expect("the paper's plant satisfies its own assumptions");
    // Well below ω0 = 95 rad/s, P0(jω) ≈ K/(jω) e^{-jωTd}.
    let w = 0.05;
    let g = p.freq_response(w);
    assert!(rel_err(g.norm(), 20.0 / w) < 1e-3, "|P0| = {}", g.norm());
    let phase = g.arg();
    let want = -std::f64::consts::FRAC_PI_2 - w * 0.2;
    assert!((phase - want).abs() < 1e-3, "phase {phase} vs {want}");
}
