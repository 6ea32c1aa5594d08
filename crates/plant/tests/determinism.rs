//! Same parameters and seed → bit-identical trajectories, across instances and after reset;
//! a different seed gives a different noise sequence.

use flexarm_plant::{AnyPlant, Backend, Plant, PlantParams, SensorParams};

fn trajectory(plant: &mut dyn Plant) -> Vec<u64> {
    (0..1500)
        .map(|k| {
            plant
                .step(if (k / 100) % 2 == 0 { 0.3 } else { -0.2 })
                .to_bits()
        })
        .collect()
}

#[test]
fn same_seed_gives_bit_identical_trajectories() {
    let params = PlantParams {
        sensor: SensorParams {
            noise_std_rad_s: 0.01,
            quantum_rad_s: 1e-4,
            seed: 11,
        },
        ..PlantParams::default()
    };
    for backend in [Backend::Rapier, Backend::Linear] {
        let mut a = AnyPlant::new(&params, backend).expect("valid");
        let mut b = AnyPlant::new(&params, backend).expect("valid");
        let ta = trajectory(&mut a);
        assert_eq!(ta, trajectory(&mut b), "{backend:?}: two instances");
        a.reset();
        assert_eq!(a.time_s(), 0.0);
        assert_eq!(ta, trajectory(&mut a), "{backend:?}: after reset");
        let other = PlantParams {
            sensor: SensorParams {
                seed: 12,
                ..params.sensor
            },
            ..params.clone()
        };
        let mut c = AnyPlant::new(&other, backend).expect("valid");
        assert_ne!(ta, trajectory(&mut c), "{backend:?}: another seed");
        // The true state and poses are available and finite.
        let s = a.true_state();
        assert!(s.hub_rate_rad_s.is_finite() && s.joint_angles_rad.len() == 1);
        assert_eq!(a.world_from_bodies().len(), 2);
    }
}
