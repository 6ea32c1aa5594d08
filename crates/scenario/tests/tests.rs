//! The integration tests of `flexarm-scenario` in one test binary (one link, one set of shared
//! helpers). Each module is a behaviour-test file that stays at `tests/<module>.rs`; run one
//! with `cargo test -p flexarm-scenario --test tests <module>::`.

mod common;

mod arm_damping_and_ties;
mod budget_limits;
mod custom_controllers;
mod export;
mod fuzz_findings;
mod identification_table;
mod interrupts;
mod log_stream;
mod mutated_scenes;
mod noisy_sensor_metrics;
mod scene_files;
mod scene_schema;
