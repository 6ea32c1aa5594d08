//! The linear twin and the rapier arm agree on a 5 s closed-loop-like run (seeded random
//! reference steps, proportional rate feedback through the default 0.1 + 0.1 s delay line):
//! the RMS difference of the measured rates is within 2 % of their RMS.

use flexarm_control::SplitMix64;
use flexarm_plant::{ArmParams, BeamTargets, LinearTwin, Plant, PlantParams, RapierPlant};

fn run(plant: &mut dyn Plant, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64::new(seed);
    let mut y = 0.0;
    let mut r = 0.0;
    let mut out = Vec::with_capacity(5000);
    for k in 0..5000 {
        if k % 50 == 0 {
            r = 0.2 * rng.next_normal();
        }
        let u = r - 0.02 * y + 0.05 * rng.next_normal();
        y = plant.step(u);
        out.push(y);
    }
    out
}

#[test]
fn twin_and_rapier_agree_within_2_percent_rms() {
    for (arm, label) in [
        (ArmParams::default(), "n=1"),
        (
            ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid"),
            "n=4",
        ),
    ] {
        let params = PlantParams {
            arm,
            ..PlantParams::default()
        };
        let a = run(&mut RapierPlant::new(&params).expect("valid"), 7);
        let b = run(&mut LinearTwin::new(&params).expect("valid"), 7);
        let rms = |v: &mut dyn Iterator<Item = f64>| {
            let (s, n) = v.fold((0.0, 0.0), |(s, n), x| (s + x * x, n + 1.0));
            (s / n).sqrt()
        };
        let scale = rms(&mut b.iter().copied());
        let diff = rms(&mut a.iter().zip(&b).map(|(x, y)| x - y));
        println!(
            "{label}: RMS rate {scale:.4} rad/s, RMS difference {:.4} %",
            100.0 * diff / scale
        );
        assert!(scale > 0.1, "{label}: the run must move the arm");
        assert!(diff < 0.02 * scale, "{label}: {diff} vs {scale}");
    }
}
