//! `Plant::true_output` is the sample the measurement was taken of without the sensor: on
//! both backends, with noise and quantisation, it equals bit for bit what the same plant
//! with an exact sensor measures under the same commands (the output delay included), and
//! it differs from the noisy measurement by the noise.

use flexarm_plant::{AnyPlant, Backend, Plant, PlantParams, SensorParams};

fn command(k: usize) -> f64 {
    if (k / 150).is_multiple_of(2) {
        0.3
    } else {
        -0.2
    }
}

#[test]
fn true_output_equals_an_exact_sensors_measurement() {
    let noisy = PlantParams {
        sensor: SensorParams {
            noise_std_rad_s: 0.005,
            quantum_rad_s: 1e-4,
            seed: 3,
        },
        ..PlantParams::default()
    };
    let exact = PlantParams {
        sensor: SensorParams::default(),
        ..noisy.clone()
    };
    assert!(exact.sensor.is_exact() && !noisy.sensor.is_exact());
    for backend in [Backend::Linear, Backend::Rapier] {
        let mut a = AnyPlant::new(&noisy, backend).expect("valid");
        let mut b = AnyPlant::new(&exact, backend).expect("valid");
        assert_eq!(a.true_output(), Some(0.0), "{backend:?}: at rest");
        let mut largest_noise = 0.0f64;
        for k in 0..1200 {
            let u = command(k);
            let y_noisy = a.step(u);
            let y_exact = b.step(u);
            let t = a.true_output().expect("the arm models its sensor");
            assert_eq!(t.to_bits(), y_exact.to_bits(), "{backend:?}: sample {k}");
            // The exact sensor's plant reports its measurement as its true output.
            assert_eq!(b.true_output().map(f64::to_bits), Some(y_exact.to_bits()));
            largest_noise = largest_noise.max((y_noisy - t).abs());
        }
        // Gaussian noise of σ = 0.005 over 1200 samples (less the delayed start): well
        // above 2σ somewhere, and bounded by ~6σ plus a quantum.
        assert!(
            largest_noise > 0.01 && largest_noise < 0.035,
            "{backend:?}: noise {largest_noise}"
        );
        a.reset();
        assert_eq!(a.true_output(), Some(0.0), "{backend:?}: after reset");
    }
}
