//! Steps one plant many times, for instruction counting under callgrind:
//! `step_profile <rapier|twin> <segments> <steps>`.
//!
//! ```text
//! valgrind --tool=callgrind target/release/examples/step_profile rapier 1 20000
//! ```

use std::hint::black_box;

use flexarm_plant::{ArmParams, BeamTargets, LinearTwin, Plant, PlantParams, RapierPlant};

fn params(segments: usize) -> flexarm_plant::Result<PlantParams> {
    let arm = if segments == 1 {
        ArmParams::default()
    } else {
        ArmParams::from_beam_targets(&BeamTargets::paper_sized(segments))?
    };
    Ok(PlantParams {
        arm,
        ..PlantParams::default()
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let backend = args.get(1).map_or("rapier", String::as_str);
    let n: usize = args.get(2).map_or(Ok(1), |s| s.parse())?;
    let steps: u64 = args.get(3).map_or(Ok(20_000), |s| s.parse())?;
    let p = params(n)?;
    let mut plant: Box<dyn Plant> = match backend {
        "twin" => Box::new(LinearTwin::new(&p)?),
        _ => Box::new(RapierPlant::new(&p)?),
    };
    let mut sum = 0.0;
    for k in 0..steps {
        let u = if (k / 500).is_multiple_of(2) {
            0.05
        } else {
            -0.05
        };
        sum += plant.step(black_box(u));
    }
    println!("{backend} n={n} steps={steps} sum={sum:.17e}");
    Ok(())
}
