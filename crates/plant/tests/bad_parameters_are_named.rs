//! Bad parameters give a typed error naming the field and the allowed range.

use flexarm_plant::{
    ArmParams, BeamTargets, DelayParams, Error, LinearTwin, OneSegmentTargets, PlantParams,
    RapierPlant,
};

fn field_of(params: &PlantParams) -> String {
    let a = RapierPlant::new(params).expect_err("invalid");
    let b = LinearTwin::new(params).expect_err("invalid");
    assert_eq!(a, b);
    match a {
        Error::InvalidParameter { name, allowed, .. } => {
            assert!(!allowed.is_empty());
            name
        }
        other => panic!("expected InvalidParameter, got {other}"),
    }
}

#[test]
fn non_positive_physical_values_are_rejected_by_name() {
    let mut p = PlantParams::default();
    p.arm.hub_inertia_kg_m2 = 0.0;
    assert_eq!(field_of(&p), "arm.hub_inertia_kg_m2");
    let mut p = PlantParams::default();
    p.arm.segments[0].inertia_kg_m2 = -1.0;
    assert_eq!(field_of(&p), "arm.segments[0].inertia_kg_m2");
    let mut p = PlantParams::default();
    p.arm.segments[0].joint_stiffness_nm_per_rad = 0.0;
    assert_eq!(field_of(&p), "arm.segments[0].joint_stiffness_nm_per_rad");
    let mut p = PlantParams::default();
    p.sim.dt_s = 0.0;
    assert_eq!(field_of(&p), "sim.dt_s");
    let mut p = PlantParams::default();
    p.sim.substeps = 0;
    assert_eq!(field_of(&p), "sim.substeps");
    let mut p = PlantParams::default();
    p.motor.freq_rad_s = -95.0;
    assert_eq!(field_of(&p), "motor.freq_rad_s");
    let mut p = PlantParams::default();
    p.arm.segments.clear();
    assert_eq!(field_of(&p), "arm.segments (count)");
}

#[test]
fn delays_must_be_whole_samples_of_at_least_one_sample() {
    let mut p = PlantParams {
        delay: DelayParams {
            input_delay_s: 0.0004,
            output_delay_s: 0.0,
        },
        ..PlantParams::default()
    };
    assert_eq!(field_of(&p), "delay.input_delay_s");
    p.delay = DelayParams {
        input_delay_s: 0.0,
        output_delay_s: 0.0105,
    };
    let e = RapierPlant::new(&p).expect_err("fractional");
    assert!(
        e.to_string().contains("delay.output_delay_s") && e.to_string().contains("whole number"),
        "{e}"
    );
    p.delay = DelayParams {
        input_delay_s: 0.05,
        output_delay_s: 0.15,
    };
    RapierPlant::new(&p).expect("whole samples are fine");
}

#[test]
fn unphysical_targets_are_rejected() {
    let t = OneSegmentTargets {
        antiresonance_rad_s: 125.0,
        resonance_rad_s: 115.0,
        ..OneSegmentTargets::paper()
    };
    let e = ArmParams::from_one_segment_targets(&t).expect_err("ω̃ ≥ ω");
    assert!(
        matches!(&e, Error::InvalidParameter { name, .. } if name == "targets.resonance_rad_s"),
        "{e}"
    );
    let t = OneSegmentTargets {
        gain: -1.0,
        ..OneSegmentTargets::paper()
    };
    assert!(ArmParams::from_one_segment_targets(&t).is_err());
    let t = OneSegmentTargets {
        resonance_damping: 1.5,
        ..OneSegmentTargets::paper()
    };
    assert!(ArmParams::from_one_segment_targets(&t).is_err());
    let b = BeamTargets {
        hub_fraction: 1.0,
        ..BeamTargets::paper_sized(3)
    };
    assert!(ArmParams::from_beam_targets(&b).is_err());
    let b = BeamTargets {
        segments: 0,
        ..BeamTargets::paper_sized(3)
    };
    assert!(ArmParams::from_beam_targets(&b).is_err());
    // The valid paper targets reproduce the default arm.
    let a = ArmParams::from_one_segment_targets(&OneSegmentTargets::paper()).expect("valid");
    assert_eq!(a, ArmParams::default());
}
