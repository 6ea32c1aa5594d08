//! The integration tests of `flexarm-control` in one test binary (one link, one set of shared
//! helpers). Each module is a behaviour-test file that stays at `tests/<module>.rs`; run one
//! with `cargo test -p flexarm-control --test tests <module>::`.

mod analysis_adaptive_margins;
mod analysis_paper_margins;
mod analysis_robust_stability;
mod analysis_sampled_verdict;
mod analysis_stability_verdict;
mod analysis_terminates;
mod analysis_true_minima;
mod analysis_vm_map;
mod design_any_drive_pair;
mod design_coverage;
mod design_errors;
mod design_paper_reference;
mod design_properties;
mod design_reproducers;
mod realtime_discrete_parts;
mod realtime_errors;
mod realtime_reset_and_signals;
mod realtime_torque_limit;
mod sim_divergence_and_errors;
mod sim_paper_reference;
