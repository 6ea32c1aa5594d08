//! On the rapier arm: with one segment, frequencies within 1 % of the analytic nominal,
//! dampings within 10 %, K within 0.5 %, delay within 1 ms; with four segments fitting one
//! mode, the first resonance and anti-resonance within 2 %. A controller designed from the
//! identified one-segment model has margins within 5 % of the one designed from the nominal.

use crate::common;

use flexarm_control::PlantModel;
use flexarm_control::analysis::{FreqGrid, OpenLoop};
use flexarm_control::design::{DesignParams, SmithDesign};
use flexarm_ident::{
    Comparison, DenseBand, FitOptions, FrfOptions, Identified, Multisine, MultisineSpec, estimate,
    fit, run,
};
use flexarm_plant::{ArmParams, BeamTargets, LinearModel, PlantParams, RapierPlant};

fn identify(params: &PlantParams, ms: &Multisine) -> (Identified, PlantModel) {
    let nominal = LinearModel::new(params)
        .expect("linear model")
        .nominal_model()
        .expect("nominal");
    let mut arm = RapierPlant::new(params).expect("rapier arm");
    let record = run(&mut arm, ms).expect("experiment");
    let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
    let id = fit(&frf, &FitOptions::default()).expect("fit");
    (id, nominal)
}

#[test]
fn one_segment_arm_matches_the_analytic_modes() {
    let params = PlantParams::default();
    let (id, nominal) = identify(&params, &common::paper_excitation());
    let cmp = Comparison::new(&id, &nominal);
    println!("{cmp}\n{:?}", id.quality);
    common::acceptance::assert_within(&cmp, "one segment");

    // Margins of the loop closed on the nominal plant, controller from each model.
    let grid = FreqGrid::default();
    let margins = |model: &PlantModel| {
        let design = SmithDesign::new(&DesignParams::for_plant(model)).expect("design");
        OpenLoop::from_plant(&nominal, &design.c1())
            .expect("open loop")
            .margins(&grid)
            .expect("margins")
    };
    let from_nominal = margins(&nominal);
    let from_ident = margins(&id.model);
    let pairs = [
        ("GM", from_nominal.gm(), from_ident.gm()),
        ("PM", from_nominal.pm_deg(), from_ident.pm_deg()),
        ("DM", from_nominal.dm_s(), from_ident.dm_s()),
        (
            "VM",
            Some(from_nominal.vector_margin),
            Some(from_ident.vector_margin),
        ),
    ];
    for (name, a, b) in pairs {
        let (a, b) = (a.expect("margin exists"), b.expect("margin exists"));
        println!("{name}: nominal design {a:.5}, identified design {b:.5}");
        assert!(((b - a) / a).abs() < 0.05, "{name}: {a} vs {b}");
    }
}

#[test]
fn four_segment_arm_first_mode_with_a_one_mode_fit() {
    let params = PlantParams {
        arm: ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("beam"),
        ..PlantParams::default()
    };
    let nominal = LinearModel::new(&params)
        .expect("linear model")
        .nominal_model()
        .expect("nominal");
    println!("nominal (4 segments): {nominal:?}");
    let m0 = nominal.modes[0];
    let second = nominal.modes[1].antiresonance_rad_s;
    // Excite up to halfway between the first resonance and the second anti-resonance.
    let ms = Multisine::new(MultisineSpec {
        band_hi_rad_s: 0.5 * (m0.resonance_rad_s + second),
        dense: vec![
            DenseBand {
                center_rad_s: nominal.motor.freq_rad_s,
                half_width_rel: 0.25,
                n_lines: 40,
            },
            DenseBand {
                center_rad_s: 0.5 * (m0.antiresonance_rad_s + m0.resonance_rad_s),
                half_width_rel: 0.15,
                n_lines: 40,
            },
        ],
        ..MultisineSpec::default()
    })
    .expect("excitation");
    let (id, nominal) = identify(&params, &ms);
    let cmp = Comparison::new(&id, &nominal);
    println!("{cmp}\n{:?}", id.quality);
    for name in ["modes[0].antiresonance_rad_s", "modes[0].resonance_rad_s"] {
        let r = cmp.row(name).expect("row");
        assert!(r.rel_err.abs() < 0.02, "{name} off by {}", r.rel_err);
    }
}
