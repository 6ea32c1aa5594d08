//! The README's main job as library calls, stage by stage: plan `scenes/paper.toml`,
//! identify the simulated arm, design the proposed and the baseline controller from the
//! identified model, close the loop for every case, check the expectations and write the
//! MCAP log.
//!
//! ```sh
//! cargo run --release -p flexarm --example main_job -- [SCENE] [OUT.mcap] [--linear]
//! ```

use std::path::PathBuf;

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{
    RunOptions, SceneRun, check_expectations, design_all, identify, run_case,
};

fn main() -> anyhow::Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let linear = args.iter().any(|a| a == "--linear");
    args.retain(|a| a != "--linear");
    let scene = PathBuf::from(args.first().map_or("scenes/paper.toml", String::as_str));
    let out = PathBuf::from(args.get(1).map_or("out/main_job.mcap", String::as_str));

    // 1. Read, parse and check the scene: the typed plan every stage consumes.
    let loaded = LoadedScene::load(&scene)?;
    let plan = &loaded.plan;
    let backend = if linear {
        Backend::Linear
    } else {
        plan.sim.backend
    };

    // 2. Identify K, Td and R0 on a fresh simulated arm (or take the nominal model).
    let ident = identify(plan, backend, None)?.ok_or_else(|| anyhow::anyhow!("stopped"))?;
    if let Some(cmp) = &ident.comparison {
        print!("{cmp}");
    }

    // 3. Design every controller from its model; margins on the nominal model.
    let designs = design_all(plan, &ident, &loaded.designs, None)?
        .ok_or_else(|| anyhow::anyhow!("stopped"))?;
    for d in &designs {
        if let Some(a) = &d.analysis {
            println!(
                "{}: GM {:?}, PM {:?}°, VM {:.4}, stable {}",
                d.name,
                a.margins.gm(),
                a.margins.pm_deg(),
                a.margins.vector_margin,
                a.stability.is_stable()
            );
        }
    }

    // 4. Close the loop for every (controller, case) on a fresh plant.
    let options = RunOptions::default();
    let mut runs = Vec::new();
    for d in &designs {
        for case in &plan.cases {
            let run = run_case(plan, backend, d, case, &options)?;
            println!(
                "{}/{}: stable {}, settling {:?} s, residual {:?}",
                run.controller,
                run.case,
                run.stable,
                run.metrics.settling_time_s,
                run.metrics.residual
            );
            runs.push(run);
        }
    }

    // 5. Expectations and the log.
    let expectations = check_expectations(plan, &runs);
    let failed = expectations.iter().filter(|e| !e.ok).count();
    let report = SceneRun {
        ident,
        designs,
        runs,
        expectations,
        backend,
        interrupted: false,
    };
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let log = flexarm_scenario::logging::write(&out, &loaded, &report, None)?;
    println!(
        "{} expectation(s) failed; MCAP {} ({} messages)",
        failed,
        log.path.display(),
        log.message_count
    );
    Ok(())
}
